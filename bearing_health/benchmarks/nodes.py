"""
Benchmark of the ROS pipeline: simulated 51.2 kHz through vibration_source -> defect_estimator.

Starts both nodes as separate processes (private namespace, the run's ROS_DOMAIN_ID), listens
to the chunks and to ``/diagnostics`` in this process and prints: chunks published / received
by the estimator / lost, the CPU use of each node process, the achieved sample rate, and the
latency from the arrival of the last chunk of an analysis window to the arrival of the
diagnostics status computed from it.
"""

import os
from pathlib import Path
import threading
import time

NAMESPACE = '/bench'


def _cpu_s(pid):
    """Return user + system CPU seconds of a process (Linux /proc)."""
    try:
        fields = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
    except OSError:
        return float('nan')
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


def run(args):
    """Run the pipeline for 60 s (10 s with ``--quick``) and print the figures."""
    import subprocess

    import numpy as np
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from std_msgs.msg import Float64MultiArray

    from bearing_health import chunks
    from bearing_health.commands.demo import executable, stop_processes
    from bearing_health.diagnostics import parse_value
    from bearing_health.nodes._common import CHUNK_QOS
    from bearing_health.nodes.tools import DiagnosticsListener

    duration_s = 10.0 if args.quick else 60.0
    os.environ.setdefault('ROS_DOMAIN_ID', str(150 + os.getpid() % 50))
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    common = ['--ros-args', '-r', f'__ns:={NAMESPACE}']
    estimator = subprocess.Popen(
        executable('defect_estimator') + common + ['-p', 'window_s:=1.0', '-p', 'period_s:=1.0',
                                                   '-p', 'stale_timeout_s:=5.0'],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    source = subprocess.Popen(
        executable('vibration_source') + common + ['-p', 'mode:=simulate', '-p',
                                                   'wait_for_subscribers:=2'],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    arrivals = {}
    latencies = {}
    last_status = []
    lock = threading.Lock()

    def on_chunk(msg):
        now = time.monotonic()
        chunk = chunks.decode_chunk(msg)
        with lock:
            arrivals[chunk.sequence] = (now, chunk.n_samples)

    def on_status(status, now):
        values = status.as_dict()
        if not status.name.startswith(NAMESPACE.lstrip('/')):
            return
        with lock:
            last_status[:] = [values]
            sequence = parse_value(values.get('last_sequence', ''))
            if sequence is not None and sequence not in latencies and sequence in arrivals:
                latencies[sequence] = now - arrivals[sequence][0]

    context = rclpy.Context()
    rclpy.init(context=context)
    listener = DiagnosticsListener(on_status, node_name='bench_listener', context=context)
    listener.create_subscription(Float64MultiArray, f'{NAMESPACE}/vibration', on_chunk,
                                 CHUNK_QOS)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(listener)
    started = time.monotonic()
    try:
        while not arrivals and time.monotonic() - started < 180:
            executor.spin_once(timeout_sec=0.1)
        begin = time.monotonic()
        cpu0 = {name: _cpu_s(p.pid) for name, p in (('source', source),
                                                    ('estimator', estimator))}
        while time.monotonic() - begin < duration_s:
            executor.spin_once(timeout_sec=0.1)
        wall = time.monotonic() - begin
        cpu = {name: (_cpu_s(p.pid) - cpu0[name]) / wall for name, p in
               (('source', source), ('estimator', estimator))}
        stop_processes([source])
        settle = time.monotonic()
        while time.monotonic() - settle < 2.5:
            executor.spin_once(timeout_sec=0.1)
    finally:
        stop_processes([source, estimator])
        executor.shutdown(timeout_sec=1.0)
        listener.destroy_node()
        rclpy.try_shutdown(context=context)
    with lock:
        received = len(arrivals)
        samples = sum(count for _, count in arrivals.values())
        times = sorted(stamp for stamp, _ in arrivals.values())
        values = last_status[0] if last_status else {}
        delays = np.array(sorted(latencies.values()))
    span = times[-1] - times[0] if len(times) > 1 else float('nan')
    published = max(arrivals) + 1 if arrivals else 0
    at_estimator = parse_value(values.get('chunks_received', '')) or 0
    print(f'nodes: {duration_s:g} s of simulated 51.2 kHz vibration (6205, 1800 rpm, 2 kN, 2 mm '
          'spall), 4096-sample chunks, 1 s window every 1 s')
    print(f'  chunks published {published}, seen by the benchmark {received}, received by the '
          f'estimator {at_estimator}, lost {published - at_estimator} (estimator counts: '
          f'chunks_lost {values.get("chunks_lost", "?")}, malformed '
          f'{values.get("malformed", "?")})')
    print(f'  achieved sample rate {samples / span if span else float("nan"):.0f} Hz '
          f'(real time 51200 Hz)')
    print(f'  CPU: vibration_source {cpu["source"] * 100:.0f} % of a core, defect_estimator '
          f'{cpu["estimator"] * 100:.0f} % of a core')
    if delays.size:
        print(f'  latency last chunk of window -> /diagnostics: median {np.median(delays):.3f} s, '
              f'95th percentile {np.percentile(delays, 95):.3f} s, max {delays.max():.3f} s '
              f'over {delays.size} estimates (estimate compute time '
              f'{values.get("estimate_time_ms", "?")[:6]} ms)')
    else:
        print('  latency: no estimate received')
