"""
Estimate -> ``diagnostic_msgs/DiagnosticStatus`` contents, as plain data (no rclpy).

Follows diagnostic_updater's conventions: one status per monitored bearing named
``"<node name>: <bearing id>"``, ``hardware_id`` set, "Node starting up" until data arrive, a
short human message and machine-readable KeyValues whose keys carry their units. Levels:

- OK: no defect detected and size below ``warn_size_mm``;
- WARN: a defect detected, or a size >= ``warn_size_mm``;
- ERROR: a size >= ``error_size_mm``, or a spall longer than one element spacing (the size is
  then aliased, see physics.md);
- STALE: no vibration data for ``stale_timeout_s``;
- ERROR as well when the estimator could not analyse the data (its own level ERROR, no size).

:class:`BearingMonitor` is the small diagnostic_updater equivalent the node calls about once a
second; the node only copies :class:`StatusData` into the ROS message.
"""

from dataclasses import dataclass, field
import math

from bearing_health.errors import finite_or_none, ParameterError, require_range

OK = 0
WARN = 1
ERROR = 2
STALE = 3
LEVEL_NAMES = {OK: 'OK', WARN: 'WARN', ERROR: 'ERROR', STALE: 'STALE'}


def level_number(level):
    """Return a DiagnosticStatus level as an int: rclpy gives a byte, rosbags an int."""
    if isinstance(level, (bytes, bytearray)):
        return level[0] if level else OK
    return int(level)


STARTING_UP = 'Node starting up'

# Estimate keys copied into KeyValues, in this order (units are in the names).
ESTIMATE_KEYS = (
    'fault_detected', 'fault_type', 'defect_size_mm', 'uncertainty_mm',
    'defect_size_mm_baseline', 'beyond_one_spacing', 'one_spacing_decided',
    'defect_size_mm_corrected_long', 'detection_confidence', 'shaft_hz', 'bpfo_hz',
    'passes_used', 'entry_exit_angle_deg', 'defect_angle_deg', 'element_spacing_deg')
STREAM_KEYS = ('chunks_received', 'chunks_used', 'chunks_lost', 'gaps', 'duplicates',
               'out_of_order', 'fs_changes', 'restarts', 'time_gaps', 'unit_changes',
               'malformed', 'other_sensor')


@dataclass(frozen=True)
class DiagnosticThresholds:
    """
    Level rules of a monitored bearing.

    Attributes
    ----------
    warn_size_mm : float
        Defect size from which the status is WARN, mm (> 0).
    error_size_mm : float
        Defect size from which the status is ERROR, mm (> warn_size_mm).
    stale_timeout_s : float
        Without data for this long the status is STALE, seconds (> 0).
    size_hold_s : float
        A window that finds the same fault but cannot size it keeps the level of the last
        sized one for this long, seconds (0: off). A steady spall whose size some windows
        miss (a weak impact train in them) would otherwise flap between levels.

    """

    warn_size_mm: float = 1.0
    error_size_mm: float = 3.0
    stale_timeout_s: float = 3.0
    size_hold_s: float = 10.0

    def __post_init__(self):
        require_range('warn_size_mm', self.warn_size_mm, 0.0, 100.0, low_inclusive=False)
        require_range('error_size_mm', self.error_size_mm, 0.0, 100.0, low_inclusive=False)
        require_range('stale_timeout_s', self.stale_timeout_s, 0.0, 3600.0,
                      low_inclusive=False)
        require_range('size_hold_s', self.size_hold_s, 0.0, 3600.0)
        if self.error_size_mm <= self.warn_size_mm:
            raise ParameterError('error_size_mm', self.error_size_mm,
                                 f'must be > warn_size_mm ({self.warn_size_mm:g})')


@dataclass(frozen=True)
class StatusData:
    """
    Contents of one ``DiagnosticStatus``.

    Attributes
    ----------
    level : int
        OK 0, WARN 1, ERROR 2, STALE 3 (the node converts to the message's byte constants).
    name : str
        ``"<node name>: <bearing id>"``.
    message : str
        Short human summary.
    hardware_id : str
        The monitored hardware.
    values : tuple
        ``(key, value)`` string pairs.

    """

    level: int
    name: str
    message: str
    hardware_id: str
    values: tuple = field(default_factory=tuple)

    @property
    def level_name(self):
        """Return 'OK', 'WARN', 'ERROR' or 'STALE'."""
        return LEVEL_NAMES.get(self.level, str(self.level))

    def as_dict(self):
        """Return the KeyValues as a dict."""
        return dict(self.values)

    def one_line(self):
        """Return a readable single line: level, name, message and the main figures."""
        values = self.as_dict()
        figures = []
        for key in ('defect_size_mm', 'detection_confidence', 'shaft_rpm', 'chunks_lost',
                    'malformed'):
            value = parse_value(values.get(key, ''))
            if isinstance(value, float):
                figures.append(f'{key}={value:.3g}' if abs(value) < 1000 else
                               f'{key}={value:.0f}')
            elif value is not None:
                figures.append(f'{key}={value}')
        return f'[{self.level_name:5}] {self.name}: {self.message}' + (
            f' ({", ".join(figures)})' if figures else '')


def status_name(node_name, bearing_id):
    """Return the diagnostic_updater-style name ``"<node name>: <bearing id>"``."""
    return f'{node_name}: {bearing_id}'


def format_value(value):
    """Format a KeyValue value: exact floats (``repr``), ``true``/``false``, '' for unknown."""
    if value is None:
        return ''
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, float):
        return '' if math.isnan(value) else repr(value)
    if hasattr(value, 'item') and not isinstance(value, str):
        return format_value(value.item())
    if isinstance(value, (list, tuple)):
        return ','.join(format_value(item) for item in value)
    return str(value)


def parse_value(text):
    """Inverse of :func:`format_value` for numbers and booleans (None for '')."""
    if text == '':
        return None
    if text in ('true', 'false'):
        return text == 'true'
    try:
        number = float(text)
    except ValueError:
        return text
    return int(number) if number.is_integer() and '.' not in text and 'e' not in text else number


def classify(estimate, thresholds):
    """
    Return ``(level, message)`` for an estimate dict under the level rules.

    Parameters
    ----------
    estimate : dict
        ``Estimate.to_dict()``.
    thresholds : DiagnosticThresholds
        The level rules.

    """
    detected = bool(estimate.get('fault_detected'))
    size = finite_or_none(estimate.get('defect_size_mm'))
    uncertainty = finite_or_none(estimate.get('uncertainty_mm'))
    beyond = bool(estimate.get('beyond_one_spacing'))
    fault = str(estimate.get('fault_type') or 'outer-race')
    fault = fault.replace('_', '-')
    plus_minus = f' +/- {uncertainty:.2f}' if uncertainty is not None else ''
    sized = f'{size:.2f}{plus_minus} mm' if size is not None else 'size unknown'
    if beyond:
        return ERROR, (f'{fault} defect longer than one element spacing ({sized} is aliased; '
                       'the spall is at least one spacing long)')
    if size is not None and size >= thresholds.error_size_mm:
        return ERROR, f'{fault} defect {sized} (>= error {thresholds.error_size_mm:g} mm)'
    if size is not None and size >= thresholds.warn_size_mm:
        return WARN, f'{fault} defect {sized} (>= warn {thresholds.warn_size_mm:g} mm)'
    if detected:
        return WARN, f'{fault} defect detected, {sized}'
    reason = str(estimate.get('message') or '').strip()
    if size is None and estimate.get('level') == 'ERROR':
        # The estimator could not analyse the window (constant, clipped, non-finite, too short):
        # a dead or saturated sensor must not show as a healthy bearing.
        return ERROR, f'no estimate ({reason})'
    if size is None and estimate.get('level') == 'WARN':
        # Not assessed (no shaft speed, or a given speed its fault line contradicts): a bearing
        # that could not be judged must not show as healthy either.
        return WARN, f'not assessed ({reason})'
    return OK, 'no defect detected' + (f' ({reason})' if reason else '')


def stream_summary(counters):
    """Return a short text of the stream problems in a counters dict ('' when none)."""
    if not counters:
        return ''
    parts = [f'{counters[key]} {key.replace("_", " ")}' for key in
             ('chunks_lost', 'duplicates', 'out_of_order', 'fs_changes', 'restarts',
              'time_gaps', 'unit_changes')
             if counters.get(key)]
    if counters.get('malformed'):
        last = counters.get('last_malformed', '').split(':')[0]
        parts.append(f'{counters["malformed"]} malformed (last: {last})')
    late = counters.get('out_of_order', 0)
    if late >= 10 and late >= 0.2 * counters.get('chunks_received', 0):
        # (two sources on one topic and sensor id interleave their sequence numbers)
        parts.append('two publishers with one sensor_id? (set sensor_id on each)')
    return ', '.join(parts)


def _refused(counters):
    """Return what a counters dict shows arriving but refused ('' when nothing)."""
    if not counters:
        return ''
    parts = []
    if counters.get('malformed'):
        last = counters.get('last_malformed', '').split(':')[0]
        parts.append(f'{counters["malformed"]} chunks refused (last: {last})')
    if counters.get('other_sensor'):
        parts.append(f'{counters["other_sensor"]} chunks of other sensor ids (sensor_id '
                     'takes one)')
    return ', '.join(parts)


def _loses_data(counters):
    """Whether a counters dict shows chunks lost, rejected or cut off from the window."""
    return bool(counters) and any(counters.get(key) for key in (
        'chunks_lost', 'gaps', 'fs_changes', 'restarts', 'time_gaps', 'unit_changes',
        'malformed'))


def stream_values(counters):
    """Return the KeyValues of a :meth:`StreamCounters.as_dict` dict."""
    if not counters:
        return []
    values = [(key, format_value(counters.get(key, 0))) for key in STREAM_KEYS]
    reasons = counters.get('malformed_by_reason') or {}
    values.append(('malformed_reasons', ','.join(f'{reason}={count}' for reason, count
                                                 in sorted(reasons.items()))))
    values.append(('last_malformed', counters.get('last_malformed', '')))
    return values


def estimate_values(estimate, thresholds):
    """Return the KeyValues of an estimate dict (units in the keys)."""
    values = [(key, format_value(estimate.get(key))) for key in ESTIMATE_KEYS]
    shaft_hz = finite_or_none(estimate.get('shaft_hz'))
    values.append(('shaft_rpm', format_value(None if shaft_hz is None else shaft_hz * 60.0)))
    values.append(('warn_size_mm', format_value(float(thresholds.warn_size_mm))))
    values.append(('error_size_mm', format_value(float(thresholds.error_size_mm))))
    values.append(('estimator_message', str(estimate.get('message') or '')))
    return values


class BearingMonitor:
    """
    The diagnostic_updater equivalent for one monitored bearing.

    Call :meth:`data_received` for each valid chunk, :meth:`estimate_ready` for each estimate
    and :meth:`status` about once a second to get the status to publish.

    Parameters
    ----------
    name : str
        Status name (see :func:`status_name`).
    hardware_id : str
        Hardware id of the status.
    thresholds : DiagnosticThresholds
        Level rules.
    start_time_s : float
        Monotonic time the node started, seconds.

    """

    def __init__(self, name, hardware_id, thresholds, start_time_s):
        self.name = name
        self.hardware_id = hardware_id
        self.thresholds = thresholds
        self.start_time_s = start_time_s
        self.last_data_s = None
        self.estimate = None
        self.estimate_info = {}
        self.estimate_time_s = None
        self.sized = None  # (estimate, time) of the last estimate with a size
        self._refused = (0, None)  # chunks refused so far, and when that count last grew

    def data_received(self, now_s):
        """Record that valid data arrived at ``now_s`` (monotonic seconds)."""
        self.last_data_s = now_s

    def estimate_ready(self, estimate, now_s, info=None):
        """
        Store the newest estimate.

        ``info`` holds extra KeyValues about the window it came from (``window_s``,
        ``first_sequence``, ``last_sequence``, ``estimate_time_ms``...).
        """
        self.estimate = dict(estimate)
        self.estimate_info = dict(info or {})
        self.estimate_time_s = now_s
        if estimate.get('fault_detected') and finite_or_none(
                estimate.get('defect_size_mm')) is not None:
            self.sized = (self.estimate, now_s)

    def _still_refused(self, counters, now_s):
        """Return :func:`_refused` of ``counters`` while refused chunks keep arriving, else ''."""
        count = sum(int((counters or {}).get(key, 0)) for key in ('malformed', 'other_sensor'))
        if count > self._refused[0]:
            self._refused = (count, now_s)
        at_s = self._refused[1]
        # (refusals since the last usable chunk, within the stale timeout: not an old one)
        if at_s is None or now_s - at_s >= self.thresholds.stale_timeout_s or (
                self.last_data_s is not None and at_s < self.last_data_s):
            return ''
        return _refused(counters)

    def _held(self, now_s):
        """Return the last sized estimate and its age when it holds the level now, or None."""
        if self.sized is None or not self.estimate.get('fault_detected'):
            return None
        sized, at_s = self.sized
        age_s = now_s - at_s
        if (finite_or_none(self.estimate.get('defect_size_mm')) is not None
                or sized.get('fault_type') != self.estimate.get('fault_type')
                or age_s > self.thresholds.size_hold_s):
            return None
        return sized, age_s

    def status(self, now_s, counters=None, filled_s=None, window_s=None):
        """
        Return the :class:`StatusData` to publish now.

        Parameters
        ----------
        now_s : float
            Monotonic time, seconds.
        counters : dict or None
            :meth:`StreamCounters.as_dict` of the chunk stream.
        filled_s, window_s : float or None
            Contiguous data held and window length, seconds (for "collecting data").

        """
        timeout = self.thresholds.stale_timeout_s
        values = []
        if self.estimate is not None:
            values += estimate_values(self.estimate, self.thresholds)
            values += [(key, format_value(value)) for key, value in self.estimate_info.items()]
            values.append(('estimate_age_s', format_value(now_s - self.estimate_time_s)))
        else:  # (the level rules are part of every status)
            values += [(key, format_value(float(getattr(self.thresholds, key))))
                       for key in ('warn_size_mm', 'error_size_mm')]
        if filled_s is not None:
            values.append(('data_held_s', format_value(float(filled_s))))
        if window_s is not None:
            values.append(('window_s', format_value(float(window_s))))
        values += stream_values(counters)
        values.append(('stale_timeout_s', format_value(float(timeout))))
        refused = self._still_refused(counters, now_s)
        if self.last_data_s is None:
            waited = now_s - self.start_time_s
            if waited < timeout:
                level, message = OK, STARTING_UP
            elif refused:
                # (chunks arrive but none is usable: a misconfigured stream, not a quiet one)
                level, message = ERROR, f'no usable vibration data in {waited:.1f} s: {refused}'
            else:
                level, message = STALE, f'no vibration data received in {waited:.1f} s'
        elif now_s - self.last_data_s >= timeout:
            level = STALE
            message = (f'no vibration data for {now_s - self.last_data_s:.1f} s '
                       f'(stale_timeout_s {timeout:g})')
            if refused:
                level, message = ERROR, f'no usable vibration data: {refused}'
        elif self.estimate is None:
            # (a stream that loses data may never fill a window: not a healthy-looking OK)
            level = WARN if _loses_data(counters) else OK
            message = 'collecting data'
            if filled_s is not None and window_s:
                message += f': {filled_s:.2f} of {window_s:.2f} s'
                if filled_s >= window_s * 0.999:
                    message = 'window full: first estimate pending'
        else:
            level, message = classify(self.estimate, self.thresholds)
            held = self._held(now_s)
            held_level, held_message = (classify(held[0], self.thresholds) if held
                                        else (level, message))
            if held_level > level:
                level = held_level
                message = (f'{held_message} (sized {held[1]:.0f} s ago; this window found '
                           'it, unsized)')
                values.append(('size_held_s', format_value(held[1])))
        if self.last_data_s is not None:
            values.append(('data_age_s', format_value(now_s - self.last_data_s)))
        summary = stream_summary(counters)
        if summary and level != STALE:
            message += f'; stream: {summary}'
        return StatusData(level=level, name=self.name, message=message,
                          hardware_id=self.hardware_id, values=tuple(values))
