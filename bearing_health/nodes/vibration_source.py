"""
``vibration_source`` node: publish vibration chunks in real time, simulated or relayed.

``mode:=simulate`` streams :class:`bearing_health.dynamics.Simulator` with continuous state;
``shaft_rpm``, ``radial_load_n`` and the ``defect_*`` parameters change the running simulation
live. ``mode:=relay`` publishes a recorded signal (``.npz``, ``.wav``, ``.csv``, CWRU ``.mat``
through :func:`bearing_health.sources.read_input`, or a bag's vibration topic) at real-time
pace times ``rate_factor``, optionally looping (sequence numbers and time keep increasing).

Chunks go to ``vibration`` (``std_msgs/Float64MultiArray``, :mod:`bearing_health.chunks`),
each published when its last sample would have been acquired. The first-sample time is the
ROS clock at the start plus the sample count over the sample rate (a sample clock, not the
jittery publish time).
"""

from pathlib import Path
import threading
import time

from bearing_health import bearing as bearing_module
from bearing_health import chunks
from bearing_health.bearing import MAX_SHAFT_HZ
from bearing_health.defect import OuterRaceDefect
from bearing_health.dynamics.params import SENSOR_NOISE_FLOOR_M_S2
from bearing_health.errors import BearingHealthError, SimulationError
from bearing_health.nodes._common import (accept_user_forms, accepted, check_choice,
                                          CHUNK_QOS, declare, flush, rejected, run_node)
from bearing_health.sizing import MAX_LOAD_N
import numpy as np
from rclpy.node import Node
from rclpy.parameter import Parameter
import std_msgs.msg
from std_msgs.msg import Float64MultiArray

MODES = ('simulate', 'relay')
LIVE_SIMULATION = ('shaft_rpm', 'radial_load_n', 'defect_length_mm', 'defect_depth_mm',
                   'defect_angle_deg')


class VibrationSource(Node):
    """Publish simulated or recorded vibration as chunks at real-time pace."""

    def __init__(self, node_name='vibration_source', **kwargs):
        super().__init__(node_name, **kwargs)
        presets = tuple(sorted(bearing_module.PRESETS))
        self.mode = declare(self, 'mode', 'simulate', 'simulate or relay', read_only=True,
                            choices=MODES)
        self.sensor_id = declare(self, 'sensor_id', 0, 'sensor id in the chunk header', 0,
                                 1 << 30, read_only=True)
        self.chunk_samples = declare(self, 'chunk_samples', 4096, 'samples per chunk', 16,
                                     1 << 20)
        self.rate_factor = declare(self, 'rate_factor', 1.0,
                                   'publishing pace relative to real time', 0.01, 100.0)
        self.duration_s = declare(self, 'duration_s', 0.0,
                                  'stop after this much signal, seconds (0 = no limit)', 0.0,
                                  1e7)
        self.wait_for_subscribers = declare(self, 'wait_for_subscribers', 0,
                                            'wait for this many subscribers before starting',
                                            0, 1000, read_only=True)
        self.exit_when_done = declare(self, 'exit_when_done', False,
                                      'exit once the signal (or duration_s) is published',
                                      read_only=True)
        # Simulation.
        self.bearing_key = declare(self, 'bearing', bearing_module.DEFAULT_PRESET,
                                   'bearing preset (simulate)', read_only=True, choices=presets)
        self.shaft_rpm = declare(self, 'shaft_rpm', 1800.0, 'shaft speed, rpm (live)', 60.0,
                                 30000.0)
        self.radial_load_n = declare(self, 'radial_load_n', 2000.0, 'radial load, N (live)',
                                     1.0, 1e6)
        self.defect_length_mm = declare(self, 'defect_length_mm', 2.0,
                                        'outer-race spall length, mm; 0 = healthy (live)', 0.0,
                                        100.0)
        self.defect_depth_mm = declare(self, 'defect_depth_mm', 0.3,
                                       'spall depth, mm (live)', 0.001, 20.0)
        self.defect_angle_deg = declare(self, 'defect_angle_deg', 0.0,
                                        'spall centre from the load-zone centre, degrees '
                                        '(live)', -180.0, 180.0)
        self.fs_hz = declare(self, 'fs_hz', 51200.0, 'sample rate, Hz (simulate)', 1000.0,
                             1e6, read_only=True)
        self.snr_db = declare(self, 'snr_db', 0.0,
                              'added white noise, signal-to-noise dB (0 = use '
                              'noise_rms_m_s2 instead)', -40.0, 120.0, read_only=True)
        self.noise_rms_m_s2 = declare(self, 'noise_rms_m_s2', SENSOR_NOISE_FLOOR_M_S2,
                                      'sensor and background noise floor, m/s^2 RMS (used '
                                      'when snr_db is 0; 0 = none)', 0.0, 1e4, read_only=True)
        self.seed = declare(self, 'seed', 0, 'random seed of the simulation', 0, 1 << 31,
                            read_only=True)
        # Relay.
        self.input_path = declare(self, 'input_path', '',
                                  'recording or bag to relay (.npz .wav .csv .mat, bag)',
                                  read_only=True)
        self.channel = declare(self, 'channel', '', 'channel of the file (default: first)',
                               read_only=True)
        self.input_fs_hz = declare(self, 'input_fs_hz', 0.0,
                                   'sample rate of files without one, Hz (0 = from file)', 0.0,
                                   1e7, read_only=True)
        self.bag_topic = declare(self, 'bag_topic', '', 'vibration topic of a bag (default: '
                                 'its only one)', read_only=True)
        self.bag_sensor_id = declare(self, 'bag_sensor_id', -1, 'sensor of a bag topic that '
                                     'carries several (-1 = its only one)', -1, 1 << 30,
                                     read_only=True)
        self.loop = declare(self, 'loop', False, 'replay the recording forever')
        units = declare(self, 'units', '', "unit of the relayed samples ('' = the "
                        "recording's own: a bag's, else other)", read_only=True,
                        choices=('',) + tuple(chunks.UNITS.values()))
        self.relay_shaft_rpm = declare(self, 'relay_shaft_rpm', 0.0,
                                       'shaft speed of the relayed signal, rpm (0 = from '
                                       'the file)', 0.0, 60.0 * MAX_SHAFT_HZ)
        self.relay_load_n = declare(self, 'relay_load_n', 0.0,
                                    'radial load of the relayed signal, N (0 = from the file)',
                                    0.0, MAX_LOAD_N)
        self._lock = threading.Lock()
        self.bearing = bearing_module.preset(self.bearing_key)
        self.simulator = None
        self.recording = None
        self._relay_position = 0
        if self.mode == 'simulate':
            self.simulator = self._make_simulator()
        else:
            self.recording = self._load_recording()
        # (a simulation is in m/s^2; a file whose units are not said is 'other', no guess)
        codes = {name: code for code, name in chunks.UNITS.items()}
        self.units_code = codes.get(units or ('m/s^2' if self.simulator is not None else
                                              self.recording.units), 2)
        self._startup_point = self._live_point()  # (where to go back if the model fails)
        self.add_on_set_parameters_callback(self._on_parameters)
        accept_user_forms(self)
        self.publisher = self.create_publisher(Float64MultiArray, 'vibration', CHUNK_QOS)
        self.sequence = 0
        self.samples_published = 0
        self.behind_s = 0.0
        self.finished = threading.Event()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._publish_loop, name='publisher',
                                        daemon=True)
        self._thread.start()

    # -- sources ------------------------------------------------------------------------
    def _defect(self, length_mm, depth_mm, angle_deg):
        if length_mm <= 0:
            return None
        defect = OuterRaceDefect.from_mm(length_mm, depth_mm, angle_deg)
        return defect.validate_for(self.bearing)

    def _make_simulator(self):
        from bearing_health.dynamics import SimulationParams, Simulator
        params = SimulationParams(
            bearing=self.bearing,
            defect=self._defect(self.defect_length_mm, self.defect_depth_mm,
                                self.defect_angle_deg),
            shaft_rpm=self.shaft_rpm, radial_load_n=self.radial_load_n, fs_hz=self.fs_hz,
            snr_db=self.snr_db or None,
            noise_rms_m_s2=None if self.snr_db else (self.noise_rms_m_s2 or None),
            seed=self.seed)
        simulator = Simulator(params)
        self.get_logger().info(
            f'simulating {self.bearing.name} at {self.shaft_rpm:g} rpm, '
            f'{self.radial_load_n:g} N, spall {self.defect_length_mm:g} mm, '
            f'{self.fs_hz:g} Hz in chunks of {self.chunk_samples}')
        return simulator

    def _load_recording(self):
        if not self.input_path:
            raise BearingHealthError("input_path = '': relay mode needs a file or bag")
        path = Path(self.input_path)
        if path.is_dir() or path.suffix in ('.mcap', '.db3'):
            from bearing_health.bags import read_vibration_bag
            sensor_id = None if self.bag_sensor_id < 0 else self.bag_sensor_id
            recording = read_vibration_bag(path, self.bag_topic or None, sensor_id)
        else:
            from bearing_health.sources import read_input
            recording = read_input(path, channel=self.channel or None,
                                   fs_hz=self.input_fs_hz or None,
                                   sensor_id=None if self.bag_sensor_id < 0 else
                                   self.bag_sensor_id)
        self.get_logger().info(
            f'relaying {recording.duration_s:.2f} s of {recording.source} at '
            f'{recording.fs_hz:g} Hz x{self.rate_factor:g}{" (loop)" if self.loop else ""}')
        return recording

    def _next_samples(self, count):
        """Return ``(samples, shaft_hz, load_n)`` for the next chunk, or None at the end."""
        with self._lock:
            if self.simulator is not None:
                piece = self.simulator.next_chunk(count)
                shaft_hz = piece.shaft_hz if piece.shaft_hz else self.shaft_rpm / 60.0
                load_n = piece.load_n if piece.load_n is not None else self.radial_load_n
                return np.asarray(piece.signal, dtype=np.float64), shaft_hz, load_n
            signal = self.recording.signal
            if not self.loop and self._relay_position >= signal.size:
                return None
            start = self._relay_position
            if self.loop:  # (wraps as often as a chunk longer than the recording needs)
                samples = signal[(start + np.arange(count)) % signal.size]
                self._relay_position = (start + count) % signal.size
            else:
                samples = signal[start:start + count]
                self._relay_position = start + count
            # (the overrides are read per chunk: a change at runtime applies at once)
            shaft_hz = (self.relay_shaft_rpm / 60.0 if self.relay_shaft_rpm > 0
                        else self.recording.shaft_hz)
            load_n = self.relay_load_n if self.relay_load_n > 0 else self.recording.load_n
            return samples, shaft_hz, load_n

    @property
    def sample_rate_hz(self):
        """Return the sample rate of the published signal, Hz."""
        return self.fs_hz if self.simulator is not None else self.recording.fs_hz

    # -- publishing ---------------------------------------------------------------------
    def _wait_for_subscribers(self):
        while (self.wait_for_subscribers and not self._stop.is_set() and
               self.publisher.get_subscription_count() < self.wait_for_subscribers):
            self._stop.wait(0.05)

    def _publish_loop(self):
        try:
            self._wait_for_subscribers()
            fs_hz = self.sample_rate_hz
            produced = 0
            ready = None
            start_ns = wall0 = None
            paced_s = 0.0
            warned = False
            while not self._stop.is_set():
                count = self.chunk_samples
                if self.duration_s > 0:  # (read per chunk: a change at runtime applies)
                    count = min(count, round(self.duration_s * fs_hz) - produced)
                try:
                    ready = self._next_samples(count) if count > 0 else None
                except SimulationError as error:
                    self._recover(error)
                    continue
                if ready is None:
                    break
                produced += ready[0].size
                if wall0 is None:
                    # The clock starts once the first chunk exists (JIT compilation is over).
                    start_ns = self.get_clock().now().nanoseconds
                    wall0 = time.monotonic()
                samples, shaft_hz, load_n = ready
                # Publish when the chunk's last sample would have been acquired.
                paced_s += samples.size / fs_hz / self.rate_factor
                delay = wall0 + paced_s - time.monotonic()
                if delay > 0:
                    if self._stop.wait(delay):
                        break
                else:
                    self.behind_s = -delay
                    if -delay > 1.0 and not warned:
                        warned = True
                        self.get_logger().warning(
                            f'{-delay:.1f} s behind real time: the source cannot keep up')
                first_ns = start_ns + round(self.samples_published * 1e9 / fs_hz)
                msg = chunks.encode_chunk(samples, fs_hz, start_time_ns=first_ns,
                                          sequence=self.sequence, shaft_hz=shaft_hz,
                                          load_n=load_n, sensor_id=self.sensor_id,
                                          units=self.units_code, types=std_msgs.msg)
                self.publisher.publish(msg)
                self.sequence += 1
                self.samples_published += samples.size
        except BearingHealthError as error:
            self.get_logger().error(f'stopped: {error}')
        finally:
            self.finished.set()
        if not self._stop.is_set():
            self.get_logger().info(
                f'published {self.sequence} chunks ({self.samples_published} samples)')
            if self.exit_when_done:
                # Let reliable delivery finish, then end spin() in main().
                flush([self.publisher])
                self.context.try_shutdown()

    def _recover(self, error):
        """
        Go back to the start-up operating point when the model fails after live changes.

        The model's state is lost (it ran away): a fresh simulator starts at the point the
        node started with (it simulated then) and the parameters are set back, so the stream
        goes on (its time stamps stay continuous). At that point already, the error stands.
        """
        start = self._startup_point
        if start == self._live_point():
            raise error
        self.get_logger().error(f'stopped simulating after live changes ({error}); back to '
                                f'the start-up point {start}')
        with self._lock:
            for name, value in start.items():
                setattr(self, name, value)
            self.simulator = self._make_simulator()
        result = self.set_parameters_atomically([Parameter(name, value=value)
                                                 for name, value in start.items()])
        if not result.successful:  # (the model runs at the start-up point all the same)
            self.get_logger().error(f'parameters not set back: {result.reason}')

    def _live_point(self):
        return {name: getattr(self, name) for name in LIVE_SIMULATION}

    # -- parameters ---------------------------------------------------------------------
    def _on_parameters(self, parameters):
        values = {parameter.name: parameter.value for parameter in parameters}
        if 'mode' in values:
            reason = check_choice('mode', values['mode'], MODES)
            if reason:
                return rejected(reason)
        live = {name: values.get(name, getattr(self, name)) for name in LIVE_SIMULATION}
        if self.simulator is None and any(name in values for name in LIVE_SIMULATION):
            names = ', '.join(sorted(set(values) & set(LIVE_SIMULATION)))
            return rejected(f'{names}: simulate-mode parameters; in relay mode set '
                            'relay_shaft_rpm / relay_load_n')
        # (the attributes change with the model, under one lock: a chunk that fails at once
        # must see the point it failed at)
        with self._lock:
            if self.simulator is not None and any(name in values for name in LIVE_SIMULATION):
                try:
                    defect = self._defect(live['defect_length_mm'], live['defect_depth_mm'],
                                          live['defect_angle_deg'])
                    self.simulator.update(shaft_rpm=live['shaft_rpm'],
                                          radial_load_n=live['radial_load_n'], defect=defect)
                except BearingHealthError as error:
                    return rejected(str(error))
                self.get_logger().info(
                    f'live change: {live["shaft_rpm"]:g} rpm, {live["radial_load_n"]:g} N, '
                    f'spall {live["defect_length_mm"]:g} mm')
            for name, value in values.items():
                if hasattr(self, name) and name != 'mode':
                    setattr(self, name, value)
        return accepted()

    def close(self):
        """Stop the publishing thread."""
        self._stop.set()
        self._thread.join(timeout=10.0)


def main(args=None):
    """Run the node until Ctrl-C / SIGTERM (``ros2 run bearing_health vibration_source``)."""
    return run_node(VibrationSource, args)


if __name__ == '__main__':
    raise SystemExit(main())
