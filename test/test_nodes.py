"""
The ROS 2 nodes over real DDS between separate processes (private ROS_DOMAIN_ID).

Multi-process tests are marked ``slow`` and ``ros``; they share one listener node in this
process and start the console scripts of the venv. In-process parameter tests are fast.
"""

import contextlib
import os
from pathlib import Path
import random
import signal
import subprocess
import sys
import threading
import time

from bearing_health import bags, chunks
from bearing_health.bearing import preset
from bearing_health.commands.demo import executable, stop_processes
from bearing_health.diagnostics import ERROR, OK, parse_value, STALE, WARN
from bearing_health.estimator import estimate_recording
from bearing_health.recording import Recording
import numpy as np
import pytest

rclpy = pytest.importorskip('rclpy')


def private_domain():
    """Use the run's ROS_DOMAIN_ID (the Makefile sets one) or a random private one."""
    os.environ.setdefault('ROS_DOMAIN_ID', str(random.randint(120, 200)))
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')


FS = 51200.0
CHUNK = 4096
DATA = Path(__file__).resolve().parents[1].parent / 'shared' / 'data'
CWRU_RELAY = {'channel': 'DE', 'input_fs_hz': 48000.0, 'relay_shaft_rpm': 1797.0, 'units': 'g'}
BEARING = preset('6205')


def simulate(seconds, defect_mm, seed=0):
    dynamics = pytest.importorskip('bearing_health.dynamics')
    from bearing_health.defect import OuterRaceDefect
    defect = OuterRaceDefect.from_mm(defect_mm, 0.3) if defect_mm else None
    from bearing_health.dynamics.params import SENSOR_NOISE_FLOOR_M_S2
    params = dynamics.SimulationParams(bearing=BEARING, defect=defect, shaft_rpm=1800.0,
                                       radial_load_n=2000.0, fs_hz=FS, seed=seed,
                                       noise_rms_m_s2=SENSOR_NOISE_FLOOR_M_S2)
    return dynamics.Simulator(params), params


def simulated_recording(seconds, defect_mm, seed=0):
    simulator, params = simulate(seconds, defect_mm, seed)
    signal_ = np.concatenate([simulator.next_chunk(CHUNK).signal
                              for _ in range(int(np.ceil(seconds * FS / CHUNK)))])
    return Recording(signal_[:int(seconds * FS)], FS, shaft_hz=params.shaft_hz,
                     load_n=params.radial_load_n, bearing=BEARING)


def offline(signal_, fs_hz=FS, shaft_hz=30.0, load_n=2000.0):
    """Estimate ``signal_`` as the node does (same window, same operating point)."""
    return estimate_recording(Recording(np.asarray(signal_, dtype=float), fs_hz,
                                        shaft_hz=shaft_hz,
                                        load_n=load_n, bearing=BEARING), bearing=BEARING,
                              shaft_hz=shaft_hz, load_n=load_n).to_dict()


def window_of(signal_, status):
    """Return the samples of the window a status was estimated from (chunks from sample 0)."""
    values = status.as_dict()
    last = int(values['last_sequence'])
    size = int(values['window_samples'])
    end = min((last + 1) * CHUNK, len(signal_))
    return signal_[end - size:end]


class Harness:
    """One rclpy listener in the test process, plus the node processes it starts."""

    def __init__(self):
        from bearing_health.nodes.tools import DiagnosticsListener
        from rclpy.executors import SingleThreadedExecutor
        private_domain()
        self.statuses = []
        self.lock = threading.Lock()
        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.listener = DiagnosticsListener(self._on_status, node_name='test_listener',
                                            context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.listener)
        self.thread = threading.Thread(target=self._spin, daemon=True)
        self.thread.start()
        self.processes = []

    def _spin(self):
        while self.context.ok():
            try:
                self.executor.spin_once(timeout_sec=0.1)
            except Exception:  # noqa: B902 - shutting down
                break

    def _on_status(self, status, now):
        with self.lock:
            self.statuses.append((now, status))

    def start(self, name, namespace, **parameters):
        command = executable(name) + ['--ros-args', '-r', f'__ns:={namespace}']
        for key, value in parameters.items():
            command += ['-p', f'{key}:={value}']
        process = subprocess.Popen(command, env=dict(os.environ), stdout=subprocess.DEVNULL,
                                   stderr=subprocess.PIPE, text=True)
        self.processes.append(process)
        return process

    def run_cli(self, *args, timeout=60):
        return subprocess.Popen([str(Path(sys.executable).parent / 'bearing-health'), *args],
                                env=dict(os.environ), stdout=subprocess.PIPE,
                                stderr=subprocess.PIPE, text=True)

    def wait_for(self, predicate, timeout_s, since=0.0):
        """Return the first (time, status) after ``since`` satisfying ``predicate``."""
        deadline = time.monotonic() + timeout_s
        seen = 0
        while time.monotonic() < deadline:
            with self.lock:
                items = self.statuses[seen:]
                seen = len(self.statuses)
            for stamp, status in items:
                if stamp >= since and predicate(status):
                    return stamp, status
            time.sleep(0.05)
        with self.lock:
            last = [status.one_line() for _, status in self.statuses[-6:]]
        errors = [process.stderr.read() if process.poll() is not None else 'running'
                  for process in self.processes]
        raise AssertionError(f'no matching status in {timeout_s} s; last: {last}; '
                             f'processes: {errors}')

    def close(self):
        stop_processes(self.processes)
        self.executor.shutdown(timeout_sec=1.0)
        self.listener.destroy_node()
        rclpy.try_shutdown(context=self.context)
        self.thread.join(timeout=2.0)


@pytest.fixture
def harness():
    made = Harness()
    yield made
    made.close()


def named(prefix):
    return lambda status: status.name.startswith(prefix)


def has_estimate(prefix):
    return lambda status: (status.name.startswith(prefix) and
                           'last_sequence' in status.as_dict())


def value(status, key):
    return parse_value(status.as_dict()[key])


@pytest.mark.slow
@pytest.mark.ros
def test_simulated_pair_reports_the_offline_estimate_then_stale(harness):
    stale_timeout_s = 2.0
    harness.start('defect_estimator', '/sim', window_s=1.0, period_s=1.0,
                  stale_timeout_s=stale_timeout_s, bearing_id='de')
    source = harness.start('vibration_source', '/sim', mode='simulate',
                           defect_length_mm=2.0, defect_depth_mm=0.3, shaft_rpm=1800.0,
                           radial_load_n=2000.0, chunk_samples=CHUNK, seed=0)
    _, status = harness.wait_for(has_estimate('sim/defect_estimator: de'), 120)
    assert status.level in (WARN, ERROR)
    assert status.hardware_id and 'estimator_message' in status.as_dict()
    # Re-simulate the same stream offline and estimate the same window.
    simulator, _ = simulate(0, 2.0)
    last = value(status, 'last_sequence')
    stream = np.concatenate([simulator.next_chunk(CHUNK).signal for _ in range(last + 1)])
    expected = offline(window_of(stream, status))
    assert expected['fault_detected'] and value(status, 'fault_detected')
    assert value(status, 'defect_size_mm') == pytest.approx(expected['defect_size_mm'],
                                                            rel=1e-9)
    assert value(status, 'chunks_lost') == 0
    # Stop the source cleanly; the status turns STALE within stale_timeout_s.
    stopped = time.monotonic()
    source.send_signal(signal.SIGINT)
    assert source.wait(timeout=10) == 0
    stamp, _ = harness.wait_for(lambda s: s.name.startswith('sim/') and s.level == STALE,
                                stale_timeout_s + 3.0, since=stopped)
    assert stamp - stopped <= stale_timeout_s + 1.5


@pytest.mark.slow
@pytest.mark.ros
def test_three_namespaced_pairs_report_independently(harness, tmp_path):
    cwru = DATA / 'cwru'
    if not cwru.is_dir():
        pytest.skip('CWRU data folder absent')
    from bearing_health.sources import read_input
    simulated = tmp_path / 'simulated.npz'
    simulated_recording(2.5, 2.0).save_npz(simulated)
    cases = {  # namespace: (input, relay parameters, fs, shaft_hz, faulty)
        '/line1/m1': (simulated, {}, FS, 30.0, True),
        '/line1/m2': (cwru / '1797_Normal.npz', CWRU_RELAY, 48000.0, 1797 / 60, False),
        '/line2/m1': (cwru / '1797_OR@6_21_DE48.npz', CWRU_RELAY, 48000.0, 1797 / 60, True),
    }
    for index, (namespace, case) in enumerate(cases.items()):
        harness.start('defect_estimator', namespace, window_s=1.0, period_s=0.5,
                      bearing_id=f'b{index}', stale_timeout_s=30.0)
        harness.start('vibration_source', namespace, mode='relay', input_path=str(case[0]),
                      chunk_samples=CHUNK, wait_for_subscribers=1, **case[1])
    for namespace, (path, relay, fs_hz, shaft_hz, faulty) in cases.items():
        prefix = namespace.lstrip('/') + '/defect_estimator: '
        _, status = harness.wait_for(has_estimate(prefix), 90)
        signal_ = read_input(path, channel='DE' if relay else None,
                             fs_hz=fs_hz if relay else None).signal
        expected = offline(window_of(signal_, status), fs_hz=fs_hz, shaft_hz=shaft_hz,
                           load_n=None if relay else 2000.0)
        assert bool(value(status, 'fault_detected')) == bool(expected['fault_detected'])
        assert value(status, 'defect_size_mm') == expected['defect_size_mm']
        assert status.level == (WARN if faulty else OK) or (faulty and status.level == ERROR)
        assert status.name.startswith(prefix) and namespace in status.hardware_id
        assert value(status, 'fs_hz') == fs_hz


def _publish_stream(node, publisher, messages, gap_s=0.01):
    deadline = time.monotonic() + 30
    while publisher.get_subscription_count() < 1 and time.monotonic() < deadline:
        time.sleep(0.05)
    for message in messages:
        publisher.publish(message)
        time.sleep(gap_s)


@pytest.mark.slow
@pytest.mark.ros
def test_malformed_dropped_and_reordered_chunks_are_counted(harness):
    import std_msgs.msg
    from std_msgs.msg import Float64MultiArray
    harness.start('defect_estimator', '/bad', window_s=1.0, period_s=0.5, min_window_s=0.5,
                  reorder_depth=2, max_chunk_samples=8192)
    recording = simulated_recording(2.0, 2.0)
    signal_ = recording.signal
    valid = {}
    for sequence, (start, stop) in enumerate(chunks.split_samples(signal_.size, CHUNK)):
        valid[sequence] = chunks.encode_chunk(
            signal_[start:stop], FS, start_time_ns=round(start * 1e9 / FS), sequence=sequence,
            shaft_hz=30.0, load_n=2000.0, types=std_msgs.msg)
    order = [0, 1, 2, 3, 4, 6, 7, 9, 8, 10, 11, 11] + list(range(12, len(valid)))
    bad = []
    wrong_version = chunks.encode_chunk(np.ones(16), FS, types=std_msgs.msg)
    wrong_version.data[chunks.I_VERSION] = 7.0
    nan = chunks.encode_chunk(np.r_[np.ones(8), np.nan], FS, types=std_msgs.msg)
    oversized = chunks.encode_chunk(np.ones(10_000), FS, types=std_msgs.msg)
    no_layout = Float64MultiArray(data=[1.0, 2.0, 3.0])
    bad = [wrong_version, nan, oversized, no_layout, Float64MultiArray()]
    stream = [valid[sequence] for sequence in order]
    for index, message in enumerate(bad):
        stream.insert(3 + 3 * index, message)
    node = rclpy.create_node('test_publisher', context=harness.context)
    try:
        from bearing_health.nodes._common import CHUNK_QOS
        publisher = node.create_publisher(Float64MultiArray, '/bad/vibration', CHUNK_QOS)
        _publish_stream(node, publisher, stream)
        _, status = harness.wait_for(
            lambda s: (s.name.startswith('bad/') and 'last_sequence' in s.as_dict() and
                       value(s, 'last_sequence') == len(valid) - 1), 60)
    finally:
        node.destroy_node()
    counters = {key: value(status, key) for key in ('chunks_received', 'chunks_used',
                                                    'chunks_lost', 'duplicates',
                                                    'out_of_order', 'malformed')}
    assert counters == {'chunks_received': len(order), 'chunks_used': len(valid) - 1,
                        'chunks_lost': 1, 'duplicates': 1, 'out_of_order': 1, 'malformed': 5}
    reasons = dict(item.split('=') for item in status.as_dict()['malformed_reasons'].split(','))
    assert reasons == {'wrong_version': '1', 'non_finite': '1', 'oversized': '1',
                       'wrong_layout': '1', 'empty': '1'}
    assert 'malformed' in status.message and 'lost' in status.message
    # The window holds only data after the gap, and its estimate equals the offline one.
    assert value(status, 'first_sequence') >= 6
    expected = offline(window_of(signal_, status))
    assert value(status, 'defect_size_mm') == pytest.approx(expected['defect_size_mm'],
                                                            rel=1e-9)


@pytest.mark.slow
@pytest.mark.ros
def test_record_replay_estimate_equals_offline(harness, tmp_path):
    recording = simulated_recording(1.2, 2.0)
    npz = tmp_path / 'input.npz'
    recording.save_npz(npz)
    harness.start('defect_estimator', '/replayed', window_s=2.0, min_window_s=0.5,
                  period_s=0.5)
    n_chunks = len(chunks.split_samples(recording.signal.size, CHUNK))
    recorders = {storage: harness.run_cli('record', '--topic', '/rec/vibration', '--out',
                                          str(tmp_path / storage), '--storage', storage,
                                          '--count', str(n_chunks), '--quiet')
                 for storage in bags.STORAGES}
    harness.start('vibration_source', '/rec', mode='relay', input_path=str(npz),
                  chunk_samples=CHUNK, wait_for_subscribers=2, exit_when_done=True)
    for recorder in recorders.values():
        assert recorder.wait(timeout=90) == 0, recorder.stderr.read()
    mcap, sqlite = ([(m.topic, m.data) for m in bags.iter_raw_messages(tmp_path / storage)]
                    for storage in bags.STORAGES)
    assert len(mcap) == n_chunks and mcap == sqlite
    bag = tmp_path / 'sqlite3'
    replay = harness.run_cli('replay', str(bag), '--rate', '2.0', '--wait-for-subscribers',
                             '1', '--remap', '/rec/vibration:=/replayed/vibration', '--quiet')
    assert replay.wait(timeout=60) == 0, replay.stderr.read()
    _, status = harness.wait_for(
        lambda s: (s.name.startswith('replayed/') and 'last_sequence' in s.as_dict() and
                   value(s, 'last_sequence') == n_chunks - 1), 30)
    from_bag = bags.read_vibration_bag(bag)
    np.testing.assert_array_equal(from_bag.signal,
                                  recording.signal.astype(np.float32).astype(float))
    assert value(status, 'window_samples') == from_bag.signal.size
    expected = estimate_recording(from_bag, bearing=BEARING).to_dict()
    for key in ('defect_size_mm', 'detection_confidence', 'bpfo_hz', 'uncertainty_mm'):
        assert value(status, key) == expected[key], key


@pytest.fixture
def context():
    private_domain()
    made = rclpy.Context()
    rclpy.init(context=made)
    yield made
    rclpy.try_shutdown(context=made)


@contextlib.contextmanager
def in_process(node_class, context, **parameters):
    """Yield a node of ``node_class`` in this process with ``parameters``; close it after."""
    from rclpy.parameter import Parameter
    node = node_class(context=context, parameter_overrides=[
        Parameter(name, value=value) for name, value in parameters.items()])
    try:
        yield node
    finally:
        node.close()
        node.destroy_node()


@pytest.mark.ros
def test_a_parameter_file_reaches_nodes_in_a_namespace():
    # The README's fleet form: -r __ns:=/line1/motor3 --params-file ...; keys that named the
    # bare node matched no namespaced node, and the file was silently ignored.
    from bearing_health.nodes.defect_estimator import DefectEstimator
    from bearing_health.nodes.vibration_source import VibrationSource
    private_domain()
    path = Path(__file__).resolve().parents[1] / 'config' / 'roller_nu209.yaml'
    made = rclpy.Context()
    rclpy.init(args=['--ros-args', '-r', '__ns:=/line1/motor3', '--params-file', str(path)],
               context=made)
    try:
        for node_class, expected in ((VibrationSource, {'bearing': 'nu209',
                                                        'shaft_rpm': 1500.0}),
                                     (DefectEstimator, {'bearing': 'nu209',
                                                        'error_size_mm': 4.0})):
            node = node_class(context=made)
            try:
                assert node.get_namespace() == '/line1/motor3'
                for name, value in expected.items():
                    assert node.get_parameter(name).value == value
            finally:
                node.close()
                node.destroy_node()
    finally:
        rclpy.try_shutdown(context=made)


@pytest.mark.ros
def test_estimator_parameters_reject_invalid_values_and_keep_old_ones(context):
    from rclpy.parameter import Parameter
    from bearing_health.nodes.defect_estimator import DefectEstimator
    with in_process(DefectEstimator, context, bearing_id='de', warn_size_mm=1.5) as node:
        assert node.status_name == 'defect_estimator: de'
        result = node.set_parameters([Parameter('warn_size_mm', value=5.0)])[0]
        assert not result.successful and 'error_size_mm' in result.reason
        assert node.get_parameter('warn_size_mm').value == 1.5
        assert node.thresholds.warn_size_mm == 1.5
        result = node.set_parameters([Parameter('window_s', value=1000.0)])[0]
        assert not result.successful and node.get_parameter('window_s').value == 1.0
        result = node.set_parameters([Parameter('bearing', value='no_such_bearing')])[0]
        assert not result.successful and 'one of' in result.reason
        result = node.set_parameters([Parameter('min_window_s', value=5.0)])[0]
        assert not result.successful and 'window_s' in result.reason
        assert node.set_parameters([Parameter('window_s', value=2.0)])[0].successful
        assert node.window_s == 2.0
        assert node.current_status().message == 'Node starting up'


@pytest.mark.ros
def test_estimator_node_reports_failures_as_error_and_survives_huge_windows(
        context, monkeypatch):
    from rclpy.parameter import Parameter
    from bearing_health.nodes import defect_estimator as module
    with in_process(module.DefectEstimator, context, window_s=120.0, period_s=600.0) as node:
        # One chunk at 5 MHz would need a 600-million-sample window: refused and counted
        # (it had raised MemoryError in the callback and killed the node).
        node._on_chunk(chunks.encode_chunk(np.ones(64), 5e6, types=_message_types()))
        counters = node.assembler.counters
        assert counters.malformed == 1 and 'lower window_s' in counters.last_malformed
        # Nor can a larger window_s at runtime allocate past the cap once the rate is known.
        assert node.set_parameters([Parameter('window_s', value=1.0)])[0].successful
        node._on_chunk(chunks.encode_chunk(np.ones(64), 1e6, types=_message_types()))
        result = node.set_parameters([Parameter('window_s', value=120.0)])[0]
        assert not result.successful and 'lower window_s' in result.reason
        # An estimate that fails is ERROR, not "no defect detected"; and a period lowered at
        # runtime applies at once, not after the old 600 s.

        def failing(recording, **kwargs):
            if recording.source == node.subscription.topic_name:
                raise ValueError('boom')
            return estimate_recording(recording, **kwargs)
        monkeypatch.setattr(module, 'estimate_recording', failing)
        assert node.set_parameters([Parameter('window_s', value=0.1),
                                    Parameter('period_s', value=0.05)])[0].successful
        for sequence in range(4):
            node._on_chunk(chunks.encode_chunk(np.random.default_rng(sequence).normal(size=2048),
                                               FS, start_time_ns=round(sequence * 2048e9 / FS),
                                               sequence=sequence, shaft_hz=30.0,
                                               types=_message_types()))
        deadline = time.monotonic() + 60.0
        while node.monitor.estimate is None and time.monotonic() < deadline:
            time.sleep(0.05)
        status = node.current_status()
        assert status.level == ERROR and 'estimator failed: boom' in status.message


@pytest.mark.ros
def test_estimator_thread_outlives_a_failure_outside_the_estimate(context, monkeypatch):
    from bearing_health.nodes import defect_estimator as module
    with in_process(module.DefectEstimator, context, window_s=0.1, period_s=0.05) as node:
        calls = []
        original = node._take_window

        def take_window_once_failing():
            calls.append(1)
            if len(calls) == 1:
                raise RuntimeError('window broke')
            return original()
        monkeypatch.setattr(node, '_take_window', take_window_once_failing)
        deadline = time.monotonic() + 30.0
        while node.monitor.estimate is None and time.monotonic() < deadline:
            time.sleep(0.02)
        assert node.monitor.estimate['level'] == 'ERROR'
        assert 'window or publishing failed: window broke' in node.monitor.estimate['message']
        # The thread goes on: it asks for windows again, and estimates the next one.
        for sequence in range(4):
            node._on_chunk(chunks.encode_chunk(np.random.default_rng(sequence).normal(size=2048),
                                               FS, start_time_ns=round(sequence * 2048e9 / FS),
                                               sequence=sequence, shaft_hz=30.0,
                                               types=_message_types()))
        while 'window broke' in node.monitor.estimate.get('message', '') and \
                time.monotonic() < deadline:
            time.sleep(0.05)
        assert node._worker.is_alive() and len(calls) > 1
        assert 'failed' not in node.monitor.estimate['message']


def _message_types():
    import std_msgs.msg
    return std_msgs.msg


@pytest.mark.ros
def test_a_bearing_changed_at_runtime_renames_a_status_named_after_it(context):
    from rclpy.parameter import Parameter
    from bearing_health.nodes.defect_estimator import DefectEstimator
    with in_process(DefectEstimator, context) as node:
        assert node.set_parameters([Parameter('bearing', value='6203')])[0].successful
        status = node.current_status()
        assert status.name.endswith(': 6203') and '6203' in status.hardware_id
    with in_process(DefectEstimator, context, bearing_id='motor3_de', hardware_id='M3') as node:
        assert node.set_parameters([Parameter('bearing', value='6203')])[0].successful
        status = node.current_status()
        assert status.name.endswith(': motor3_de') and status.hardware_id == 'M3'


@pytest.mark.ros
def test_estimator_node_monitors_a_bearing_that_is_no_preset(context):
    from rclpy.parameter import Parameter
    from bearing_health.nodes.defect_estimator import DefectEstimator
    geometry = 'elements=16, element_diameter_mm=8.4, pitch_diameter_mm=71.5'
    with in_process(DefectEstimator, context, bearing_geometry=geometry) as node:
        assert node.bearing.n_elements == 16 and node.bearing.name == 'custom'
        assert node.bearing.pitch_diameter_m == pytest.approx(0.0715)
        # The preset changes underneath; the geometry stays.
        assert node.set_parameters([Parameter('bearing', value='nu209')])[0].successful
        assert node.bearing.kind == 'cylindrical_roller' and node.bearing.n_elements == 16
    with pytest.raises(Exception, match='bearing_geometry'):
        DefectEstimator(context=context, parameter_overrides=[
            Parameter('bearing_geometry', value='elements=many')])


@pytest.mark.ros
def test_source_live_changes_reach_the_simulator(context):
    from rclpy.parameter import Parameter
    pytest.importorskip('bearing_health.dynamics')
    from bearing_health.nodes.vibration_source import VibrationSource
    with in_process(VibrationSource, context, chunk_samples=512, wait_for_subscribers=1) as node:
        assert node.set_parameters([Parameter('shaft_rpm', value=1200.0)])[0].successful
        assert node.simulator.params.shaft_rpm == 1200.0
        assert node.set_parameters([Parameter('defect_length_mm', value=0.0)])[0].successful
        assert node.simulator.params.defect is None
        result = node.set_parameters([Parameter('defect_length_mm', value=90.0)])[0]
        assert not result.successful and 'length_m' in result.reason
        assert node.get_parameter('defect_length_mm').value == 0.0
        result = node.set_parameters([Parameter('shaft_rpm', value=-5.0)])[0]
        assert not result.successful and node.simulator.params.shaft_rpm == 1200.0
        assert not node.set_parameters([Parameter('mode', value='relay')])[0].successful


@pytest.mark.ros
def test_source_goes_back_to_its_start_up_point_after_a_change_the_model_fails(context):
    from rclpy.parameter import Parameter
    pytest.importorskip('bearing_health.dynamics')
    from bearing_health.nodes.vibration_source import VibrationSource
    with in_process(VibrationSource, context, chunk_samples=1024, rate_factor=100.0) as node:
        deadline = time.monotonic() + 60.0
        while node.sequence < 2 and time.monotonic() < deadline:
            time.sleep(0.05)
        # Valid parameters, but the inner ring runs away in the model (a 60 mm spall 20 mm
        # deep at 30000 rpm): the stream had stopped for good while the node ran on and took
        # every later change. It goes back to its start-up point.
        assert node.set_parameters_atomically([
            Parameter('defect_length_mm', value=60.0), Parameter('defect_depth_mm', value=20.0),
            Parameter('shaft_rpm', value=30000.0)]).successful
        while node.get_parameter('shaft_rpm').value != 1800.0 and time.monotonic() < deadline:
            time.sleep(0.05)
        assert node.get_parameter('defect_length_mm').value == 2.0
        assert node.simulator.params.shaft_rpm == 1800.0
        published = node.sequence
        while node.sequence < published + 3 and time.monotonic() < deadline:
            time.sleep(0.05)
        assert node.sequence >= published + 3 and not node.finished.is_set()
        # duration_s applies at runtime (it had been read once, at the start).
        assert node.set_parameters([Parameter('rate_factor', value=1.0)])[0].successful
        target = node.samples_published + 16384  # (0.3 s ahead at real-time pace)
        assert node.set_parameters([Parameter('duration_s', value=target / FS)])[0].successful
        while not node.finished.is_set() and time.monotonic() < deadline:
            time.sleep(0.05)
        assert node.samples_published == target


@pytest.mark.ros
@pytest.mark.parametrize('arguments', [['-p', 'shaft_rpm'], ['--params-file', 'no/such.yaml']])
def test_unreadable_ros_arguments_are_one_line_exit_2(arguments):
    # rclpy.init raised RCLError: a traceback for a typo or a relative path run elsewhere.
    private_domain()
    done = subprocess.run(executable('vibration_source') + ['--ros-args'] + arguments,
                          env=dict(os.environ), capture_output=True, text=True, timeout=60)
    assert done.returncode == 2
    assert 'vibration_source: error:' in done.stderr and 'Traceback' not in done.stderr


@pytest.mark.ros
def test_help_prints_usage_and_does_not_start_the_node():
    done = subprocess.run(executable('defect_estimator') + ['--help'], env=dict(os.environ),
                          capture_output=True, text=True, timeout=60)
    assert done.returncode == 0 and done.stdout.startswith('usage: defect_estimator')


@pytest.mark.ros
def test_relay_of_a_bag_topic_with_two_sensors_takes_the_one_chosen(context, tmp_path):
    from bearing_health.nodes.vibration_source import VibrationSource
    from test_bags import _stream, _write_chunks
    rng = np.random.default_rng(8)
    zero, one = rng.normal(size=8000), rng.normal(size=8000)
    pieces = [piece for pair in zip(_stream(zero, sensor_id=0), _stream(one, sensor_id=1))
              for piece in pair]
    path = _write_chunks(tmp_path / 'two', pieces)
    with in_process(VibrationSource, context, mode='relay', input_path=str(path),
                    bag_sensor_id=1) as node:
        np.testing.assert_array_equal(node.recording.signal, one)


@pytest.mark.ros
def test_a_looping_relay_wraps_a_recording_shorter_than_a_chunk(context, tmp_path):
    from bearing_health.nodes.vibration_source import VibrationSource
    path = tmp_path / 'short.npz'
    np.savez(path, signal=np.arange(1000.0), fs_hz=FS)
    with in_process(VibrationSource, context, mode='relay', input_path=str(path), loop=True,
                    chunk_samples=4096) as node:
        first, _, _ = node._next_samples(4096)
        second, _, _ = node._next_samples(4096)
    # Full chunks, each sample the next of the looped recording (it had come out 2000 long
    # and then restarted out of phase, stamped as continuous).
    # (The node's timer may have sent chunks already: count from where these start.)
    np.testing.assert_array_equal(np.concatenate((first, second)),
                                  (first[0] + np.arange(8192)) % 1000)


@pytest.mark.ros
def test_whole_numbers_and_numeric_preset_names_are_taken(context):
    # -p shaft_rpm:=1500 arrives as an integer and -p bearing:=6203 as one too: rclpy had
    # refused both (INTEGER for DOUBLE / STRING), at start-up and at runtime.
    from rclpy.parameter import Parameter
    from bearing_health.nodes.vibration_source import VibrationSource
    with in_process(VibrationSource, context, shaft_rpm=1500, bearing=6203) as node:
        assert node.get_parameter('shaft_rpm').value == 1500.0
        assert node.get_parameter('bearing').value == '6203'
        assert node.simulator.params.shaft_rpm == 1500.0
        result = node.set_parameters([Parameter('shaft_rpm', value=1200)])[0]
        assert result.successful and node.get_parameter('shaft_rpm').value == 1200.0
        result = node.set_parameters([Parameter('shaft_rpm', value='fast')])[0]
        assert not result.successful and node.get_parameter('shaft_rpm').value == 1200.0


@pytest.mark.ros
def test_bad_startup_parameter_is_one_line_exit_2():
    private_domain()
    command = executable('defect_estimator') + ['--ros-args', '-p', 'warn_size_mm:=500.0']
    done = subprocess.run(command, env=dict(os.environ), capture_output=True, text=True,
                          timeout=60)
    assert done.returncode == 2
    assert 'warn_size_mm' in done.stderr and 'Traceback' not in done.stderr
