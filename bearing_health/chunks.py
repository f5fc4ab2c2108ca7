"""
The vibration-chunk convention: ``std_msgs/Float64MultiArray`` with a versioned header.

Only common_interfaces are used, so any ROS 2 driver can publish into the estimator. A chunk is
a ``std_msgs/msg/Float64MultiArray`` whose ``data`` holds a metadata header followed by the
samples; ``layout.data_offset`` is the header length ``H`` and ``layout.dim`` is exactly one
``MultiArrayDimension(label='samples', size=N, stride=N)``. Header version 1 (``H = 10``), every
element a float64:

====  =====================  ===========================================================
idx   field                  meaning
====  =====================  ===========================================================
0     ``format_version``     1
1     ``sequence``           chunk counter of the sensor, 0, 1, 2, ... (exact up to 2**53)
2     ``start_time_sec``     time of the FIRST sample, whole seconds (sensor clock)
3     ``start_time_nanosec`` nanoseconds part of that time, 0 <= x < 1e9
4     ``fs_hz``              sample rate, hertz (> 0)
5     ``shaft_hz``           shaft speed, hertz; NaN when unknown
6     ``radial_load_n``      radial load, newtons; NaN when unknown
7     ``sensor_id``          integer id of the sensor / channel (>= 0)
8     ``n_samples``          N, repeated so that a truncated message is detected
9     ``units``              0 = m/s^2, 1 = g (standard gravity), 2 = other
====  =====================  ===========================================================

``data[H:H + N]`` are the N samples. A reader must use ``data_offset`` (not ``10``) to find the
samples; a later version only appends header fields. Filling and reading is a memory copy
(``array.array`` / ``numpy.frombuffer``), never a per-element Python loop.

:func:`encode_chunk` / :func:`decode_chunk` work with rclpy's generated classes (pass the
``std_msgs.msg`` module) and with rosbags typestore classes (the default), so bags and nodes
share one code path. :class:`ChunkAssembler` turns a stream of decoded chunks into a window of
contiguous samples while counting gaps, duplicates, reordering and sample-rate changes.
"""

import array
from collections import deque
from dataclasses import dataclass
import math

from bearing_health.bearing import MAX_SHAFT_HZ
from bearing_health.errors import InputFormatError, require_range
from bearing_health.sizing import MAX_LOAD_N
import numpy as np

FORMAT_VERSION = 1
HEADER_LENGTH = 10
SAMPLES_LABEL = 'samples'
MSGTYPE = 'std_msgs/msg/Float64MultiArray'
UNITS = {0: 'm/s^2', 1: 'g', 2: 'other'}
DEFAULT_MAX_SAMPLES = 1 << 20
MAX_SEQUENCE = 2 ** 53
MAX_TIME_SEC = 1e12
# The fastest sample rate a chunk may carry, Hz (a 10 MHz DAQ; a window of seconds beyond it
# would not fit in memory).
MAX_FS_HZ = 1e7
# The least hole in consecutive chunks' start times read as lost samples, ns (arrival stamps
# jitter by about a millisecond).
TIME_GAP_FLOOR_NS = 5_000_000
# Relative difference under which two chunks' rates are one rate. A driver reporting its
# measured rate jitters by ~1e-7 (51200 +- 0.01 Hz) and crystal clocks err by < 100 ppm, while
# a real change of rate is percents; 1e-4 moves a 100 Hz fault line by 0.01 Hz, far below the
# bin of a 1 s window.
FS_TOLERANCE = 1e-4

(I_VERSION, I_SEQUENCE, I_SEC, I_NANOSEC, I_FS, I_SHAFT, I_LOAD, I_SENSOR, I_COUNT,
 I_UNITS) = range(HEADER_LENGTH)

# Reasons a chunk is rejected (MalformedChunkError.reason).
WRONG_LAYOUT = 'wrong_layout'
WRONG_VERSION = 'wrong_version'
EMPTY = 'empty'
OVERSIZED = 'oversized'
NON_FINITE = 'non_finite'
BAD_HEADER = 'bad_header'
REASONS = (WRONG_LAYOUT, WRONG_VERSION, EMPTY, OVERSIZED, NON_FINITE, BAD_HEADER)


class MalformedChunkError(InputFormatError):
    """A message is not a valid vibration chunk; ``reason`` is one of :data:`REASONS`."""

    def __init__(self, reason, detail):
        self.reason = reason
        self.detail = detail
        super().__init__(f'malformed vibration chunk ({reason}): {detail}')


@dataclass(frozen=True)
class Chunk:
    """
    One decoded vibration chunk.

    Attributes
    ----------
    samples : numpy.ndarray
        The samples, float64, shape (N,) (a read-only view of the message buffer).
    fs_hz : float
        Sample rate, hertz.
    start_time_ns : int
        Time of the first sample, integer nanoseconds (sensor clock).
    sequence : int
        Chunk counter of the sensor.
    shaft_hz : float or None
        Shaft speed, hertz, when known.
    load_n : float or None
        Radial load, newtons, when known.
    sensor_id : int
        Sensor / channel id.
    units : int
        0 m/s^2, 1 g, 2 other.
    version : int
        Header format version.

    """

    samples: np.ndarray
    fs_hz: float
    start_time_ns: int
    sequence: int
    shaft_hz: float = None
    load_n: float = None
    sensor_id: int = 0
    units: int = 0
    version: int = FORMAT_VERSION

    @property
    def start_time_s(self):
        """Return the time of the first sample, seconds."""
        return self.start_time_ns * 1e-9

    @property
    def n_samples(self):
        """Return the number of samples."""
        return len(self.samples)

    @property
    def duration_s(self):
        """Return the time covered by the chunk, seconds."""
        return len(self.samples) / self.fs_hz

    @property
    def end_time_ns(self):
        """Return the time just after the last sample (next chunk's start), integer ns."""
        return self.start_time_ns + round(len(self.samples) * 1e9 / self.fs_hz)


def _classes(types):
    """Return (Float64MultiArray, MultiArrayLayout, MultiArrayDimension, is_rclpy)."""
    if types is None:
        from bearing_health.bags import typestore
        types = typestore()
    if hasattr(types, 'types') and isinstance(types.types, dict):
        table = types.types
        return (table['std_msgs/msg/Float64MultiArray'], table['std_msgs/msg/MultiArrayLayout'],
                table['std_msgs/msg/MultiArrayDimension'], False)
    array_class = types.Float64MultiArray
    return (array_class, types.MultiArrayLayout, types.MultiArrayDimension,
            hasattr(array_class, 'get_fields_and_field_types'))


def _optional(value):
    return float('nan') if value is None else float(value)


def split_time_ns(time_ns):
    """Split integer nanoseconds into (whole seconds, nanoseconds)."""
    time_ns = int(time_ns)
    return time_ns // 1_000_000_000, time_ns % 1_000_000_000


def encode_chunk(samples, fs_hz, start_time_s=0.0, sequence=0, shaft_hz=None, sensor_id=0,
                 load_n=None, units=0, start_time_ns=None, types=None):
    """
    Build a chunk message (header + samples) without per-element Python work.

    Parameters
    ----------
    samples : array_like
        The samples, shape (N,), N >= 1.
    fs_hz : float
        Sample rate, hertz (> 0).
    start_time_s : float
        Time of the first sample, seconds (ignored when ``start_time_ns`` is given).
    sequence : int
        Chunk counter, >= 0.
    shaft_hz, load_n : float or None
        Shaft speed, hertz, and radial load, newtons; None when unknown.
    sensor_id : int
        Sensor / channel id, >= 0.
    units : int
        0 m/s^2, 1 g, 2 other.
    start_time_ns : int or None
        Time of the first sample as integer nanoseconds (exact; preferred by streaming code).
    types : module or rosbags Typestore or None
        Where the message classes come from: ``std_msgs.msg`` for rclpy, a rosbags typestore
        (default: the Jazzy typestore).

    Returns
    -------
    Float64MultiArray
        A message of the chosen class family.

    """
    array_class, layout_class, dim_class, is_rclpy = _classes(types)
    values = np.ascontiguousarray(samples, dtype=np.float64).reshape(-1)
    count = values.size
    require_range('fs_hz', fs_hz, 0.0, low_inclusive=False)
    require_range('sequence', sequence, 0, MAX_SEQUENCE)
    require_range('sensor_id', sensor_id, 0, MAX_SEQUENCE)
    if start_time_ns is None:
        start_time_ns = round(require_range('start_time_s', start_time_s) * 1e9)
    sec, nanosec = split_time_ns(start_time_ns)
    header = np.array([FORMAT_VERSION, int(sequence), sec, nanosec, float(fs_hz),
                       _optional(shaft_hz), _optional(load_n), int(sensor_id), count,
                       int(units)], dtype=np.float64)
    layout = layout_class(dim=[dim_class(label=SAMPLES_LABEL, size=count, stride=count)],
                          data_offset=HEADER_LENGTH)
    if is_rclpy:
        data = array.array('d')
        data.frombytes(header.tobytes())
        data.frombytes(values.tobytes())
    else:
        data = np.concatenate((header, values))
    return array_class(layout=layout, data=data)


def _header_number(header, index, name, low, high, integer=False):
    value = float(header[index])
    if not math.isfinite(value) or value < low or value > high or (
            integer and value != int(value)):
        kind = 'an integer' if integer else 'a number'
        raise MalformedChunkError(BAD_HEADER, f'{name} = {value!r}: must be {kind} in '
                                              f'[{low:g}, {high:g}]')
    return int(value) if integer else value


def _header_optional(header, index):
    value = float(header[index])
    return value if math.isfinite(value) else None


def decode_chunk(msg, max_samples=DEFAULT_MAX_SAMPLES, check_finite=True):
    """
    Validate a chunk message and return a :class:`Chunk`.

    Parameters
    ----------
    msg : Float64MultiArray
        An rclpy or rosbags message.
    max_samples : int
        Largest accepted N (bigger chunks are ``oversized``).
    check_finite : bool
        Reject chunks with NaN or infinite samples (``non_finite``).

    Returns
    -------
    Chunk
        The decoded chunk; its samples are a read-only view of the message buffer.

    Raises
    ------
    MalformedChunkError
        With ``reason`` in :data:`REASONS` and a human ``detail``.

    """
    layout = msg.layout
    data = np.frombuffer(msg.data, dtype=np.float64) if len(msg.data) else np.empty(0)
    offset = int(layout.data_offset)
    if offset < 1 or offset > len(data):
        if offset == 0 and len(data) == 0:
            raise MalformedChunkError(EMPTY, 'no header and no samples')
        raise MalformedChunkError(
            WRONG_LAYOUT, f'layout.data_offset = {offset} with {len(data)} data elements: '
                          f'expected a {HEADER_LENGTH}-element header')
    version = float(data[I_VERSION])
    if version != FORMAT_VERSION:
        raise MalformedChunkError(WRONG_VERSION, f'format_version = {version!r}: this reader '
                                                 f'understands {FORMAT_VERSION}')
    if offset < HEADER_LENGTH:
        raise MalformedChunkError(WRONG_LAYOUT, f'layout.data_offset = {offset}: version '
                                                f'{FORMAT_VERSION} needs >= {HEADER_LENGTH}')
    dims = list(layout.dim)
    count = len(data) - offset
    if len(dims) != 1 or dims[0].label != SAMPLES_LABEL:
        labels = [dim.label for dim in dims]
        raise MalformedChunkError(WRONG_LAYOUT, f'layout.dim labels = {labels}: expected '
                                                f"exactly ['{SAMPLES_LABEL}']")
    header = data[:offset]
    declared = int(header[I_COUNT]) if math.isfinite(header[I_COUNT]) else -1
    if dims[0].size != count or dims[0].stride != count or declared != count:
        raise MalformedChunkError(
            WRONG_LAYOUT, f'dim size {dims[0].size} / stride {dims[0].stride} / header n_samples '
                          f'{header[I_COUNT]:g} do not match the {count} samples present')
    if count == 0:
        raise MalformedChunkError(EMPTY, 'the chunk has no samples')
    if count > max_samples:
        raise MalformedChunkError(OVERSIZED, f'{count} samples: at most {max_samples} accepted')
    sequence = _header_number(header, I_SEQUENCE, 'sequence', 0, MAX_SEQUENCE, integer=True)
    sec = _header_number(header, I_SEC, 'start_time_sec', -MAX_TIME_SEC, MAX_TIME_SEC,
                         integer=True)
    nanosec = _header_number(header, I_NANOSEC, 'start_time_nanosec', 0, 999_999_999,
                             integer=True)
    fs_hz = _header_number(header, I_FS, 'fs_hz', 1.0, MAX_FS_HZ)
    sensor_id = _header_number(header, I_SENSOR, 'sensor_id', 0, MAX_SEQUENCE, integer=True)
    units = _header_number(header, I_UNITS, 'units', 0, 2, integer=True)
    shaft_hz = _header_optional(header, I_SHAFT)
    if shaft_hz is not None and not 0.0 < shaft_hz <= MAX_SHAFT_HZ:
        raise MalformedChunkError(BAD_HEADER, f'shaft_hz = {shaft_hz!r}: must be in (0, '
                                  f'{MAX_SHAFT_HZ:g}] Hz, or NaN (unknown)')
    load_n = _header_optional(header, I_LOAD)
    if load_n is not None and not 0.0 < load_n <= MAX_LOAD_N:
        raise MalformedChunkError(BAD_HEADER, f'load_n = {load_n!r}: must be in (0, '
                                  f'{MAX_LOAD_N:g}] N, or NaN (unknown)')
    samples = data[offset:]
    if check_finite and not np.isfinite(samples).all():
        bad = int(np.count_nonzero(~np.isfinite(samples)))
        raise MalformedChunkError(NON_FINITE, f'{bad} of {count} samples are NaN or infinite')
    return Chunk(samples=samples, fs_hz=fs_hz, start_time_ns=sec * 1_000_000_000 + nanosec,
                 sequence=sequence, shaft_hz=shaft_hz, load_n=load_n,
                 sensor_id=sensor_id, units=units, version=int(version))


def split_samples(n_total, chunk_samples):
    """Return the (start, stop) sample ranges of consecutive chunks covering ``n_total``."""
    chunk_samples = int(require_range('chunk_samples', chunk_samples, 1))
    return [(start, min(start + chunk_samples, n_total))
            for start in range(0, int(n_total), chunk_samples)]


def same_rate(fs_a, fs_b):
    """Return whether two sample rates are one rate (within :data:`FS_TOLERANCE`)."""
    return abs(fs_a - fs_b) <= FS_TOLERANCE * max(fs_a, fs_b)


def time_gap_slack_ns(chunk):
    """Return the hole (ns) before ``chunk`` read as jitter: half a chunk, 2 samples, 5 ms."""
    return max(0.5 * (chunk.end_time_ns - chunk.start_time_ns),
               2.0 * round(1e9 / chunk.fs_hz), TIME_GAP_FLOOR_NS)


def leaves_time_gap(end_ns, chunk):
    """
    Return whether ``chunk`` does not follow on from a stream that ended at ``end_ns``.

    A hole (or overlap) over :func:`time_gap_slack_ns` is lost samples at the source; less is
    stamp jitter and rounding.
    """
    return abs(chunk.start_time_ns - end_ns) > time_gap_slack_ns(chunk)


def operating_point(pieces):
    """
    Combine per-chunk operating points over a window.

    ``pieces`` is a sequence of ``(n_samples, shaft_hz, load_n)``; each value may be None. A
    value that is the same in every piece is returned exactly; otherwise the sample-weighted
    mean of the pieces that know it. Returns ``(shaft_hz, load_n)``.
    """
    result = []
    for index in (1, 2):
        known = [(piece[0], piece[index]) for piece in pieces if piece[index] is not None]
        if not known:
            result.append(None)
        elif all(value == known[0][1] for _, value in known):
            result.append(float(known[0][1]))
        else:
            weights = np.array([count for count, _ in known], dtype=float)
            values = np.array([value for _, value in known], dtype=float)
            result.append(float(np.dot(weights, values) / weights.sum()))
    return tuple(result)


@dataclass
class StreamCounters:
    """
    What happened to a chunk stream (all counts since start).

    Attributes
    ----------
    chunks_received : int
        Valid chunks that arrived (including duplicates and late ones).
    chunks_used : int
        Chunks appended to the window.
    chunks_lost : int
        Sequence numbers skipped at declared gaps (never arrived in time).
    gaps : int
        Gap events (each resets the window).
    duplicates : int
        Chunks whose sequence number was already received (dropped).
    out_of_order : int
        Chunks that arrived after a later one (re-ordered in the buffer, or dropped if late).
    fs_changes : int
        Changes of sample rate by more than :data:`FS_TOLERANCE` (each resets the window).
    restarts : int
        Sequence numbers that went far backwards (source restarted; the window resets).
    time_gaps : int
        Consecutive chunks whose start times leave a hole (or overlap) of over half a chunk,
        two samples and 5 ms, whichever is most: samples lost at the source (the window
        resets, nothing is spliced).
    unit_changes : int
        Changes of the ``units`` code (g <-> m/s^2): samples of two units are never mixed in
        one window (the window resets).
    malformed : int
        Messages rejected by :func:`decode_chunk`.
    malformed_by_reason : dict
        ``reason -> count``.
    last_malformed : str
        Detail of the last rejected message ('' if none).

    """

    chunks_received: int = 0
    chunks_used: int = 0
    chunks_lost: int = 0
    gaps: int = 0
    duplicates: int = 0
    out_of_order: int = 0
    fs_changes: int = 0
    restarts: int = 0
    time_gaps: int = 0
    unit_changes: int = 0
    malformed: int = 0
    malformed_by_reason: dict = None
    last_malformed: str = ''

    def __post_init__(self):
        if self.malformed_by_reason is None:
            self.malformed_by_reason = {}

    def as_dict(self):
        """Return a plain dict copy."""
        result = dict(vars(self))
        result['malformed_by_reason'] = dict(self.malformed_by_reason)
        return result


class ChunkAssembler:
    """
    Keep the latest window of contiguous samples of one chunk stream and count its problems.

    Chunks are ordered by sequence number. A chunk ahead of the next expected one waits in a
    small re-order buffer (``reorder_depth`` chunks) for the missing ones; when the buffer is
    full the missing chunks are declared lost (a gap), the window restarts at the oldest
    buffered chunk and only contiguous data is ever returned. Duplicates and chunks that come
    too late are dropped; a change of sample rate, or a hole in the start times of
    consecutive chunks, restarts the window.

    Parameters
    ----------
    window_samples : int
        Capacity of the window, samples.
    reorder_depth : int
        Chunks held while waiting for a missing one (0 declares a gap at once).
    restart_after : int
        A chunk whose sequence number is more than this below the expected one, or lies below
        it while its time moved on, means the source restarted (window reset). Within this
        horizon a repeated (sequence, start time) is a duplicate and an older one is late.

    """

    def __init__(self, window_samples, reorder_depth=4, restart_after=16):
        self.window_samples = int(require_range('window_samples', window_samples, 1))
        self.reorder_depth = int(require_range('reorder_depth', reorder_depth, 0, 1024))
        self.restart_after = int(require_range('restart_after', restart_after, 1))
        self.counters = StreamCounters()
        self._buffer = np.zeros(self.window_samples)
        self._pending = {}
        self._seen = {}
        self._reset_window()
        self._expected = None
        self._end_ns = 0
        self.fs_hz = None
        self.units = None
        self.last_sequence = None

    def _reset_window(self):
        self._write = 0
        self._filled = 0
        self._pieces = deque()
        self.contiguous_samples = 0
        self._window_start_ns = None
        self.first_sequence = None

    @property
    def filled_samples(self):
        """Return the number of contiguous samples held (at most ``window_samples``)."""
        return self._filled

    @property
    def filled_s(self):
        """Return the contiguous data held, seconds."""
        return self._filled / self.fs_hz if self.fs_hz else 0.0

    def resize(self, window_samples):
        """Change the window capacity (keeps the newest samples that fit)."""
        signal = self.window()[0] if self._filled else np.empty(0)
        pieces = list(self._pieces)
        start_ns = self._window_start_ns
        self.window_samples = int(require_range('window_samples', window_samples, 1))
        self._buffer = np.zeros(self.window_samples)
        self._write = self._filled = 0
        self._pieces = deque()
        if signal.size:
            keep = signal[-self.window_samples:]
            dropped = signal.size - keep.size
            self._append_samples(keep)
            self._filled = keep.size
            self._pieces = deque(pieces)
            self._window_start_ns = start_ns + round(dropped * 1e9 / self.fs_hz)
            self._trim_pieces()

    def reject(self, error):
        """Count a message that :func:`decode_chunk` rejected."""
        counters = self.counters
        counters.malformed += 1
        counters.malformed_by_reason[error.reason] = (
            counters.malformed_by_reason.get(error.reason, 0) + 1)
        counters.last_malformed = f'{error.reason}: {error.detail}'

    def push(self, chunk):
        """
        Add a decoded chunk; return what happened to it.

        Returns
        -------
        str
            ``'appended'``, ``'buffered'`` (waiting for a missing chunk), ``'duplicate'`` or
            ``'late'`` (both dropped), ``'restart'`` (the source restarted: window reset,
            chunk appended).

        """
        counters = self.counters
        counters.chunks_received += 1
        sequence = chunk.sequence
        pending = self._pending.get(sequence)
        if (self._seen.get(sequence, pending and pending.start_time_ns) ==
                chunk.start_time_ns):
            counters.duplicates += 1
            return 'duplicate'
        outcome = 'appended'
        if self._expected is not None and sequence < self._expected:
            moved_on = chunk.start_time_ns >= self._end_ns - self._tolerance_ns()
            if not moved_on and self._expected - sequence <= self.restart_after:
                counters.out_of_order += 1
                return 'late'
            counters.restarts += 1
            self._pending.clear()
            self._seen.clear()
            self._reset_window()
            self._expected = None
            outcome = 'restart'
        if self._expected is None or sequence == self._expected:
            if self._pending:
                counters.out_of_order += 1
            self._append(chunk)
            self._drain()
            return outcome
        if self._pending and sequence < max(self._pending):
            counters.out_of_order += 1
        self._pending[sequence] = chunk
        if len(self._pending) > self.reorder_depth:
            oldest = min(self._pending)
            counters.gaps += 1
            counters.chunks_lost += oldest - self._expected
            self._reset_window()
            self._expected = oldest
            self._drain()
            return 'appended' if sequence not in self._pending else 'buffered'
        return 'buffered'

    def _tolerance_ns(self):
        return round(1e9 / self.fs_hz) if self.fs_hz else 0

    def _drain(self):
        while self._expected in self._pending:
            self._append(self._pending.pop(self._expected))

    def _remember(self, chunk):
        self._seen[chunk.sequence] = chunk.start_time_ns
        while len(self._seen) > self.restart_after + self.reorder_depth + 1:
            del self._seen[next(iter(self._seen))]

    def _append(self, chunk):
        if self.fs_hz is not None and not same_rate(chunk.fs_hz, self.fs_hz):
            self.counters.fs_changes += 1
            self._reset_window()
        elif self._filled and leaves_time_gap(self._end_ns, chunk):
            self.counters.time_gaps += 1
            self._reset_window()
        elif self.units is not None and chunk.units != self.units:
            self.counters.unit_changes += 1
            self._reset_window()
        self.units = chunk.units
        if self._filled == 0:
            # (a window keeps the rate of its first chunk: reported rates that jitter within
            # FS_TOLERANCE neither creep nor resize the window)
            self.fs_hz = chunk.fs_hz
        self._remember(chunk)
        self._expected = chunk.sequence + 1
        self._end_ns = chunk.end_time_ns
        self.last_sequence = chunk.sequence
        self.counters.chunks_used += 1
        samples = chunk.samples
        if samples.size >= self.window_samples:
            dropped = samples.size - self.window_samples
            self._buffer[:] = samples[dropped:]
            self._write = 0
            self._filled = self.window_samples
            self._window_start_ns = chunk.start_time_ns + round(dropped * 1e9 / chunk.fs_hz)
            self._pieces = deque([[self.window_samples, chunk.shaft_hz, chunk.load_n,
                                   chunk.sequence]])
        else:
            if self._filled == 0:
                self._window_start_ns = chunk.start_time_ns
            overflow = max(0, self._filled + samples.size - self.window_samples)
            self._append_samples(samples)
            self._filled = min(self.window_samples, self._filled + samples.size)
            if overflow:
                self._window_start_ns += round(overflow * 1e9 / chunk.fs_hz)
            self._pieces.append([samples.size, chunk.shaft_hz, chunk.load_n, chunk.sequence])
            self._trim_pieces()
        self.contiguous_samples += samples.size
        self.first_sequence = self._pieces[0][3]

    def _append_samples(self, samples):
        count = samples.size
        end = self._write + count
        if end <= self.window_samples:
            self._buffer[self._write:end] = samples
        else:
            split = self.window_samples - self._write
            self._buffer[self._write:] = samples[:split]
            self._buffer[:count - split] = samples[split:]
        self._write = end % self.window_samples

    def _trim_pieces(self):
        excess = sum(piece[0] for piece in self._pieces) - self._filled
        while excess > 0 and self._pieces:
            head = self._pieces[0]
            if head[0] <= excess:
                excess -= head[0]
                self._pieces.popleft()
            else:
                head[0] -= excess
                excess = 0

    def window(self):
        """
        Return the contiguous window, oldest sample first.

        Returns
        -------
        tuple
            ``(signal, start_time_s, shaft_hz, load_n)``: a float64 copy of the samples, the
            time of its first sample, seconds, and the operating point over the window
            (see :func:`operating_point`).

        """
        if self._filled < self.window_samples:
            signal = self._buffer[:self._filled].copy()
        else:
            signal = np.concatenate((self._buffer[self._write:], self._buffer[:self._write]))
        shaft_hz, load_n = operating_point([piece[:3] for piece in self._pieces])
        start_s = (self._window_start_ns or 0) * 1e-9
        return signal, start_s, shaft_hz, load_n
