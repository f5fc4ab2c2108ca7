"""
``defect_estimator`` node: vibration chunks in, ``/diagnostics`` and a numeric estimate out.

Subscribes to ``vibration`` (``std_msgs/Float64MultiArray`` chunks, see
:mod:`bearing_health.chunks`), keeps the latest ``window_s`` of contiguous samples
(:class:`~bearing_health.chunks.ChunkAssembler` counts gaps, duplicates, reordering, sample-rate
changes and malformed chunks), runs :func:`bearing_health.estimator.estimate_recording` every
``period_s`` on a worker thread (so the subscription callback only copies samples and no chunk
waits behind an estimate) and publishes ``diagnostic_msgs/DiagnosticArray`` on ``/diagnostics``
about once a second (:mod:`bearing_health.diagnostics`), plus ``~/estimate``
(``Float64MultiArray``, field names in ``layout.dim[0].label``) and ``~/defect_size_mm``
(``std_msgs/Float64``) for plotting.
"""

import math
import threading
import time

from bearing_health import bearing as bearing_module
from bearing_health import chunks, diagnostics
from bearing_health.bearing import MAX_SHAFT_HZ
from bearing_health.chunks import ChunkAssembler, MalformedChunkError, OVERSIZED
from bearing_health.diagnostics import BearingMonitor, DiagnosticThresholds
from bearing_health.errors import BearingHealthError
from bearing_health.estimator import estimate_recording, LEVEL_ERROR
from bearing_health.nodes._common import (accept_user_forms, accepted, check_choice,
                                          CHUNK_QOS, declare, DIAGNOSTICS_QOS, rejected,
                                          run_node)
from bearing_health.recording import Recording
from bearing_health.sizing import MAX_LOAD_N
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
import numpy as np
from rclpy.node import Node
from std_msgs.msg import Float64, Float64MultiArray, MultiArrayDimension

LEVEL_BYTES = {diagnostics.OK: DiagnosticStatus.OK, diagnostics.WARN: DiagnosticStatus.WARN,
               diagnostics.ERROR: DiagnosticStatus.ERROR,
               diagnostics.STALE: DiagnosticStatus.STALE}
# The most samples a window may hold (2**26: 512 MiB of float64; 120 s at 559 kHz).
MAX_WINDOW_SAMPLES = 1 << 26
ESTIMATE_FIELDS = ('defect_size_mm', 'uncertainty_mm', 'defect_size_mm_baseline',
                   'detection_confidence', 'shaft_hz', 'bpfo_hz', 'fault_detected',
                   'beyond_one_spacing', 'level', 'last_sequence')


class DefectEstimator(Node):
    """Estimate outer-race spall size from a chunk stream; report on ``/diagnostics``."""

    def __init__(self, node_name='defect_estimator', **kwargs):
        super().__init__(node_name, **kwargs)
        presets = tuple(sorted(bearing_module.PRESETS))
        self._bearing_key = declare(self, 'bearing', bearing_module.DEFAULT_PRESET,
                                    'monitored bearing preset', choices=presets)
        geometry = declare(self, 'bearing_geometry', '',
                           'geometry overriding the preset\'s, catalogue units: "elements=16,'
                           'element_diameter_mm=8.4,pitch_diameter_mm=71.5,contact_angle_deg='
                           '15.17" (fields: ' + ', '.join(bearing_module.GEOMETRY_FIELDS) + ')',
                           read_only=True)
        self._geometry = bearing_module.parse_geometry(geometry)
        self.bearing = self._bearing_for(self._bearing_key)
        bearing_id = declare(self, 'bearing_id', '',
                             'bearing id in the status name (default: the preset name)',
                             read_only=True)
        hardware_id = declare(self, 'hardware_id', '',
                              'hardware_id of the status (default: bearing and namespace)',
                              read_only=True)
        self.window_s = declare(self, 'window_s', 1.0, 'analysis window, seconds', 0.05, 120.0)
        self.min_window_s = declare(self, 'min_window_s', 0.0,
                                    'contiguous data needed before estimating, seconds '
                                    '(0 = a full window)', 0.0, 120.0)
        self.period_s = declare(self, 'period_s', 1.0, 'estimation period, seconds', 0.05,
                                600.0)
        diag_period = declare(self, 'diagnostics_period_s', 1.0,
                              '/diagnostics publishing period, seconds', 0.1, 5.0,
                              read_only=True)
        warn = declare(self, 'warn_size_mm', 1.0, 'WARN from this defect size, mm', 0.01, 100.0)
        error = declare(self, 'error_size_mm', 3.0, 'ERROR from this defect size, mm', 0.01,
                        100.0)
        stale = declare(self, 'stale_timeout_s', 3.0, 'STALE without data for this long, s',
                        0.1, 600.0)
        hold = declare(self, 'size_hold_s', 10.0, 'an unsized window of the same fault keeps '
                       'the last sized level this long, s (0 = off)', 0.0, 3600.0)
        self.shaft_rpm = declare(self, 'shaft_rpm', 0.0,
                                 'shaft speed override, rpm (0 = from the chunks)', 0.0,
                                 60.0 * MAX_SHAFT_HZ)
        self.load_n = declare(self, 'radial_load_n', 0.0,
                              'radial load override, N (0 = from the chunks)', 0.0, MAX_LOAD_N)
        self.max_chunk_samples = declare(self, 'max_chunk_samples', 262144,
                                         'larger chunks are rejected (oversized)', 1, 1 << 24)
        reorder = declare(self, 'reorder_depth', 4,
                          'chunks held while waiting for a missing one', 0, 256,
                          read_only=True)
        self.sensor_id = declare(self, 'sensor_id', -1,
                                 'only chunks of this sensor id (-1 = any)', -1, 1 << 30)
        self.thresholds = DiagnosticThresholds(warn, error, stale, hold)
        self._given_ids = (bearing_id, hardware_id)
        self._lock = threading.Lock()
        self._publish_lock = threading.Lock()
        self.assembler = ChunkAssembler(window_samples=1, reorder_depth=reorder)
        self.monitor = BearingMonitor('', '', self.thresholds, time.monotonic())
        self._name_the_status()
        self.ignored_other_sensor = 0
        self._new_data = False
        self._last_level = None
        self._last_diag_s = 0.0
        self._last_estimate_diag_s = 0.0
        self.add_on_set_parameters_callback(self._on_parameters)
        accept_user_forms(self)
        self.diagnostics_pub = self.create_publisher(DiagnosticArray, '/diagnostics',
                                                     DIAGNOSTICS_QOS)
        self.estimate_pub = self.create_publisher(Float64MultiArray, '~/estimate', 10)
        self.size_pub = self.create_publisher(Float64, '~/defect_size_mm', 10)
        self.subscription = self.create_subscription(Float64MultiArray, 'vibration',
                                                     self._on_chunk, CHUNK_QOS)
        self._diag_period = diag_period
        self.timer = self.create_timer(0.1, self._heartbeat)
        self._stop = threading.Event()
        self._worker = threading.Thread(target=self._estimate_loop, name='estimator',
                                        daemon=True)
        self._worker.start()
        self.publish_diagnostics()
        self.get_logger().info(
            f'monitoring {self.bearing.name} as "{self.status_name}" on '
            f'{self.subscription.topic_name}: window {self.window_s:g} s, every '
            f'{self.period_s:g} s, WARN >= {warn:g} mm, ERROR >= {error:g} mm, STALE after '
            f'{stale:g} s')

    def _name_the_status(self):
        """Name the status after ``bearing_id`` / ``hardware_id``, or the bearing monitored."""
        bearing_id, hardware_id = self._given_ids
        self.bearing_id = bearing_id or self._bearing_key
        self.hardware_id = hardware_id or f'{self.bearing.name} @ {self.get_namespace()}'
        self.status_name = diagnostics.status_name(
            self.get_fully_qualified_name().lstrip('/'), self.bearing_id)
        self.monitor.name, self.monitor.hardware_id = self.status_name, self.hardware_id

    # -- parameters ---------------------------------------------------------------------
    def _bearing_for(self, key):
        return bearing_module.custom_geometry(bearing_module.preset(key), 'bearing_geometry',
                                              **self._geometry)

    def _on_parameters(self, parameters):
        values = {parameter.name: parameter.value for parameter in parameters}
        if 'bearing' in values:
            reason = check_choice('bearing', values['bearing'], tuple(bearing_module.PRESETS))
            if reason:
                return rejected(reason)
        warn = values.get('warn_size_mm', self.thresholds.warn_size_mm)
        error = values.get('error_size_mm', self.thresholds.error_size_mm)
        stale = values.get('stale_timeout_s', self.thresholds.stale_timeout_s)
        hold = values.get('size_hold_s', self.thresholds.size_hold_s)
        min_window = values.get('min_window_s', self.min_window_s)
        window = values.get('window_s', self.window_s)
        try:
            thresholds = DiagnosticThresholds(warn, error, stale, hold)
            monitored = self._bearing_for(values.get('bearing', self._bearing_key))
        except BearingHealthError as problem:
            return rejected(str(problem))
        if min_window > window:
            return rejected(f'min_window_s = {min_window:g}: must be <= window_s ({window:g})')
        if self.assembler.fs_hz and window * self.assembler.fs_hz > MAX_WINDOW_SAMPLES:
            return rejected(_window_too_large(self.assembler.fs_hz, window))
        with self._lock:
            self.thresholds = thresholds
            self.monitor.thresholds = thresholds
            if 'bearing' in values:  # (a status named after the bearing follows it)
                self._bearing_key = values['bearing']
                self.bearing = monitored
                self._name_the_status()
            self.window_s = window
            self.min_window_s = min_window
            self.period_s = values.get('period_s', self.period_s)
            self.shaft_rpm = values.get('shaft_rpm', self.shaft_rpm)
            self.load_n = values.get('radial_load_n', self.load_n)
            self.max_chunk_samples = values.get('max_chunk_samples', self.max_chunk_samples)
            self.sensor_id = values.get('sensor_id', self.sensor_id)
            if self.assembler.fs_hz:
                self.assembler.resize(max(1, round(window * self.assembler.fs_hz)))
        return accepted()

    # -- data path ----------------------------------------------------------------------
    def _on_chunk(self, msg):
        now = time.monotonic()
        try:
            chunk = chunks.decode_chunk(msg, max_samples=self.max_chunk_samples)
        except MalformedChunkError as error:
            with self._lock:
                self.assembler.reject(error)
            self.get_logger().warning(str(error), throttle_duration_sec=5.0)
            return
        if self.sensor_id >= 0 and chunk.sensor_id != self.sensor_id:
            self.ignored_other_sensor += 1
            return
        if self.window_s * chunk.fs_hz > MAX_WINDOW_SAMPLES:
            error = MalformedChunkError(OVERSIZED, _window_too_large(chunk.fs_hz, self.window_s))
            with self._lock:
                self.assembler.reject(error)
            self.get_logger().warning(str(error), throttle_duration_sec=5.0)
            return
        with self._lock:
            assembler = self.assembler
            if assembler.fs_hz is None:
                assembler.resize(max(1, round(self.window_s * chunk.fs_hz)))
            assembler.push(chunk)
            wanted = max(1, round(self.window_s * assembler.fs_hz))
            if assembler.window_samples != wanted:
                assembler.resize(wanted)
            self.monitor.data_received(now)
            self._new_data = True

    def _take_window(self):
        with self._lock:
            assembler = self.assembler
            needed = self.min_window_s or self.window_s
            if not self._new_data or assembler.fs_hz is None:
                return None
            if assembler.filled_samples < min(assembler.window_samples,
                                              round(needed * assembler.fs_hz)):
                return None
            self._new_data = False
            signal, start_s, shaft_hz, load_n = assembler.window()
            info = {'first_sequence': assembler.first_sequence,
                    'last_sequence': assembler.last_sequence,
                    'window_samples': signal.size, 'fs_hz': assembler.fs_hz}
            if self.shaft_rpm > 0:
                shaft_hz = self.shaft_rpm / 60.0
            if self.load_n > 0:
                load_n = self.load_n
            recording = Recording(signal=signal, fs_hz=assembler.fs_hz, shaft_hz=shaft_hz,
                                  load_n=load_n, bearing=self.bearing, start_time_s=start_s,
                                  source=self.subscription.topic_name)
            return recording, info

    def _estimate_loop(self):
        try:
            warm_up(estimate_recording, self.bearing)
        except Exception as error:  # noqa: B902 - a failed warm-up costs only the first window
            self.get_logger().warning(f'estimator warm-up failed: {error}')
        last = time.monotonic()
        while not self._stop.is_set():
            # (short waits: a period changed at runtime applies at once, not after the old one)
            if self._stop.wait(min(0.05, max(0.0, last + self.period_s - time.monotonic()))):
                break
            if time.monotonic() < last + self.period_s:
                continue
            last = max(last + self.period_s, time.monotonic() - self.period_s)
            try:
                self._estimate_next_window()
            except Exception as error:  # noqa: B902 - the thread outlives any one window
                result = self._failed(error, 'window or publishing')
                with self._lock:
                    self.monitor.estimate_ready(result, time.monotonic())

    def _failed(self, error, what='estimator'):
        """Log ``error`` (at most every 5 s) and return its ERROR result: no health known."""
        result = {'fault_detected': False, 'level': LEVEL_ERROR,
                  'message': f'{what} failed: {error}'}
        self.get_logger().error(result['message'], throttle_duration_sec=5.0)
        return result

    def _estimate_next_window(self):
        """Estimate on the newest full window, if any, and publish the result."""
        taken = self._take_window()
        if taken is None:
            return
        recording, info = taken
        started = time.perf_counter()
        try:
            result = estimate_recording(recording, bearing=recording.bearing,
                                        shaft_hz=recording.shaft_hz,
                                        load_n=recording.load_n).to_dict()
        except Exception as error:  # noqa: B902 - report, never die
            result = self._failed(error)
        info['estimate_time_ms'] = (time.perf_counter() - started) * 1e3
        with self._lock:
            self.monitor.estimate_ready(result, time.monotonic(), info)
        self._publish_estimate(result, info)
        if time.monotonic() - self._last_estimate_diag_s >= 0.5 * self._diag_period:
            self._last_estimate_diag_s = time.monotonic()
            self.publish_diagnostics()

    def _publish_estimate(self, result, info):
        level = diagnostics.classify(result, self.thresholds)[0]

        def number(key):
            value = level if key == 'level' else info.get(key, result.get(key))
            return float('nan') if value is None else float(value)
        values = [number(key) for key in ESTIMATE_FIELDS]
        msg = Float64MultiArray()
        msg.layout.dim = [MultiArrayDimension(label=','.join(ESTIMATE_FIELDS),
                                              size=len(values), stride=len(values))]
        msg.data = values
        self.estimate_pub.publish(msg)
        size = values[0]
        if not math.isnan(size):
            self.size_pub.publish(Float64(data=size))

    # -- diagnostics --------------------------------------------------------------------
    def _heartbeat(self):
        # At least one status per diagnostics_period_s (diagnostic_updater's rate); a fresh
        # estimate goes out at once (at most two per period), so latency stays low.
        if time.monotonic() - self._last_diag_s >= self._diag_period - 0.05:
            self.publish_diagnostics()

    def current_status(self):
        """Return the :class:`~bearing_health.diagnostics.StatusData` to publish now."""
        with self._lock:
            assembler = self.assembler
            counters = dict(assembler.counters.as_dict(),
                            other_sensor=self.ignored_other_sensor)
            return self.monitor.status(time.monotonic(), counters=counters,
                                       filled_s=assembler.filled_s, window_s=self.window_s)

    def publish_diagnostics(self):
        """Publish the bearing's status on ``/diagnostics`` now."""
        with self._publish_lock:
            self._publish_status(self.current_status())

    def _publish_status(self, status):
        self._last_diag_s = time.monotonic()
        message = DiagnosticStatus(level=LEVEL_BYTES[status.level], name=status.name,
                                   message=status.message, hardware_id=status.hardware_id,
                                   values=[KeyValue(key=key, value=value)
                                           for key, value in status.values])
        array = DiagnosticArray(status=[message])
        array.header.stamp = self.get_clock().now().to_msg()
        self.diagnostics_pub.publish(array)
        if status.level != self._last_level:
            self._last_level = status.level
            text = f'{status.level_name}: {status.message}'
            if status.level == diagnostics.OK:
                self.get_logger().info(text)
            else:
                self.get_logger().warning(text)

    def close(self):
        """Stop the estimation thread."""
        self._stop.set()
        self._worker.join(timeout=10.0)


def _window_too_large(fs_hz, window_s):
    return (f'fs_hz = {fs_hz:g} Hz: a {window_s:g} s window would hold over '
            f'{MAX_WINDOW_SAMPLES} samples (lower window_s)')


def warm_up(estimate_recording, bearing, fs_hz=51200.0, shaft_hz=30.0):
    """
    Run the estimator once on a synthetic faulty signal, so JIT compilation is paid up front.

    The signal is 1 s of noise with decaying 15 kHz bursts at the bearing's BPFO (pairs of
    entry/exit impacts), enough to go through detection, events and sizing.
    """
    rng = np.random.default_rng(0)
    n = int(fs_hz)
    signal = 0.05 * rng.normal(size=n)
    bpfo_hz = bearing_module.fault_frequencies(bearing, shaft_hz).bpfo_hz
    burst_t = np.arange(int(fs_hz * 2e-3)) / fs_hz
    burst = np.exp(-burst_t / 3e-4) * np.sin(2 * np.pi * 15e3 * burst_t)
    for start_s in np.arange(0.001, 0.99, 1.0 / bpfo_hz):
        for offset_s, gain in ((0.0, 0.3), (1.5e-4, 1.0)):
            index = int((start_s + offset_s) * fs_hz)
            stop = min(n, index + burst.size)
            signal[index:stop] += gain * burst[:stop - index]
    try:
        estimate_recording(Recording(signal, fs_hz, shaft_hz=shaft_hz, load_n=1000.0),
                           bearing=bearing)
    except BearingHealthError:
        pass


def main(args=None):
    """Run the node until Ctrl-C / SIGTERM (``ros2 run bearing_health defect_estimator``)."""
    return run_node(DefectEstimator, args)


if __name__ == '__main__':
    raise SystemExit(main())
