"""
`bearing-health demo`: a simulated source and an estimator over real DDS, printing /diagnostics.

Starts ``vibration_source`` (simulated SKF 6205, 1800 rpm, 2 kN, 2 mm outer-race spall) and
``defect_estimator`` as two separate processes (the venv's console scripts, as
``ros2 run`` would), prints every ``/diagnostics`` status as it arrives on one line until
``--duration-s`` seconds after the data started to flow, then stops both with SIGINT (SIGTERM,
then SIGKILL if they hang).
"""

import os
from pathlib import Path
import signal
import subprocess
import sys
import time

from bearing_health.cli_args import number

NAME = 'demo'
HELP = ('simulate a 6205 bearing with a 2 mm outer-race spall (1800 rpm, 2 kN) in a '
        'vibration_source process, estimate it in a defect_estimator process, and print '
        'their /diagnostics for ~10 s')
CONFIG = 'default_6205.yaml'


def add_arguments(parser):
    """Declare the options."""
    parser.add_argument('--duration-s', type=number(1, 3600), default=10.0,
                        help='how long to listen to /diagnostics, seconds')
    parser.add_argument('--startup-timeout-s', type=number(1, 3600), default=180.0,
                        help='longest wait for the first estimate (a first run compiles the '
                             'simulator and the estimator with numba), seconds')
    parser.add_argument('--rpm', type=number(60, 30000), default=1800.0,
                        help='shaft speed, rpm')
    parser.add_argument('--load-n', type=number(1, 1e6), default=2000.0,
                        help='radial load, N')
    parser.add_argument('--defect-mm', type=number(0, 100), default=2.0,
                        help='outer-race spall length, mm (0 = healthy)')


def config_file(name):
    """Return the path of a parameter file (installed share folder, else the source tree)."""
    try:
        from ament_index_python.packages import get_package_share_directory
        candidate = Path(get_package_share_directory('bearing_health')) / 'config' / name
        if candidate.is_file():
            return candidate
    except (ImportError, LookupError, OSError, ValueError):
        pass
    return Path(__file__).resolve().parents[2] / 'config' / name


def executable(name):
    """Return the command starting a node: the venv console script, else ``python -m``."""
    script = Path(sys.executable).parent / name
    if script.exists():
        return [str(script)]
    return [sys.executable, '-m', f'bearing_health.nodes.{name}']


def node_command(name, config, parameters=(), namespace=None):
    """Return the argv of a node with a params file, ``-p`` overrides and a namespace."""
    command = executable(name) + ['--ros-args', '--params-file', str(config)]
    for key, value in parameters:
        command += ['-p', f'{key}:={value}']
    if namespace:
        command += ['-r', f'__ns:={namespace}']
    return command


def stop_processes(processes, timeout_s=5.0):
    """Stop processes with SIGINT, then SIGTERM, then SIGKILL; return their exit codes."""
    for process in processes:
        if process.poll() is None:
            process.send_signal(signal.SIGINT)
    for stage in (signal.SIGTERM, signal.SIGKILL):
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline and any(p.poll() is None for p in processes):
            time.sleep(0.05)
        for process in processes:
            if process.poll() is None:
                process.send_signal(stage)
    return [process.wait() for process in processes]


def run(args):
    """Run the pipeline, print each status as it arrives, stop cleanly, exit 0."""
    import rclpy
    from rclpy.executors import ExternalShutdownException

    from bearing_health.nodes.tools import DiagnosticsListener

    config = config_file(CONFIG)
    domain = os.environ.get('ROS_DOMAIN_ID', '0')
    print(f'bearing-health demo: simulated SKF 6205 at {args.rpm:g} rpm, {args.load_n:g} N, '
          f'{args.defect_mm:g} mm outer-race spall -> defect_estimator -> /diagnostics '
          f'(ROS_DOMAIN_ID {domain}, {config.name}); listening {args.duration_s:g} s from the '
          'first estimate', flush=True)
    source = node_command('vibration_source', config, [
        ('shaft_rpm', float(args.rpm)), ('radial_load_n', float(args.load_n)),
        ('defect_length_mm', float(args.defect_mm))])
    estimator = node_command('defect_estimator', config)
    processes = [subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                                  text=True) for command in (estimator, source)]
    received = []
    started = time.monotonic()
    flowing = []

    def show(status, now):
        received.append(status)
        # Count from the first estimate: a first run on a new machine compiles for a while.
        if not flowing and 'estimate_age_s' in status.as_dict():
            flowing.append(now)
        print(f'{now - started:5.1f} s  {status.one_line()}', flush=True)

    rclpy.init()
    listener = None
    try:
        listener = DiagnosticsListener(show, node_name='bearing_health_demo')
        while True:
            now = time.monotonic()
            if flowing and now - flowing[0] >= args.duration_s:
                break
            if not flowing and now - started >= args.startup_timeout_s:
                print(f'no estimate after {args.startup_timeout_s:g} s', flush=True)
                break
            rclpy.spin_once(listener, timeout_sec=0.1)
            if any(process.poll() is not None for process in processes):
                break
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if listener is not None:
            listener.destroy_node()
        rclpy.try_shutdown()
        codes = stop_processes(processes)
    failed = [(command[0], code, process.stderr.read())
              for command, code, process in zip((estimator, source), codes, processes)
              if code not in (0, -signal.SIGINT)]
    for name, code, errors in failed:
        last = errors.strip().splitlines()[-1:] or ['(no output)']
        print(f'{Path(name).name} exited with {code}: {last[0]}', file=sys.stderr)
    estimates = [status for status in received if 'defect_size_mm' in status.as_dict()]
    print(f'{len(received)} statuses received, {len(estimates)} with an estimate; both nodes '
          f'stopped', flush=True)
    return 1 if failed or not flowing else 0
