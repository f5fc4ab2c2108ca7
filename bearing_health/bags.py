"""
rosbag2 bags (sqlite3 and mcap) through rosbags: vibration bags and raw message iteration.

Pure Python, no rclpy: :func:`write_vibration_bag` turns a :class:`Recording` into chunk
messages (see :mod:`bearing_health.chunks`), :func:`read_vibration_bag` turns them back, and
:func:`iter_raw_messages` yields the serialized CDR of any bag, including bags written by real
rosbag2 that read 0 messages when opened by directory (their metadata QoS differs from the
storage file's): such bags are re-read through their storage files, and a bag whose metadata
promises messages that cannot be read raises instead of reporting 0.
"""

import bisect
from dataclasses import dataclass
import functools
from pathlib import Path

from bearing_health import chunks
from bearing_health.bearing import BearingGeometry
from bearing_health.errors import InputFormatError, ParameterError, require_range
from bearing_health.recording import Recording
import numpy as np

STORAGES = ('mcap', 'sqlite3')
DEFAULT_TOPIC = '/vibration'
# The bag's custom-data key of the bearing geometry (JSON) of its vibration.
BEARING_KEY = 'bearing_health.bearing'
STORAGE_SUFFIXES = {'.mcap': 'mcap', '.db3': 'sqlite3'}


@functools.lru_cache(maxsize=1)
def typestore():
    """Return the rosbags type store of ROS 2 Jazzy (common_interfaces included)."""
    from rosbags.typesys import get_typestore, Stores
    return get_typestore(Stores.ROS2_JAZZY)


def default_qos(reliable=True, depth=100):
    """Return a rosbags Qos record (KEEP_LAST, volatile) for a bag connection."""
    from rosbags.interfaces import (Qos, QosDurability, QosHistory, QosLiveliness,
                                    QosReliability, QosTime)
    zero = QosTime(sec=0, nsec=0)
    return Qos(history=QosHistory.KEEP_LAST, depth=depth,
               reliability=QosReliability.RELIABLE if reliable else QosReliability.BEST_EFFORT,
               durability=QosDurability.VOLATILE, deadline=zero, lifespan=zero,
               liveliness=QosLiveliness.AUTOMATIC, liveliness_lease_duration=zero,
               avoid_ros_namespace_conventions=False)


def open_writer(path, storage='mcap'):
    """
    Return an opened rosbags ``Writer`` (metadata version 9) for a new bag folder.

    ``storage`` is ``'mcap'`` or ``'sqlite3'``; the folder must not exist yet.
    """
    from rosbags.rosbag2 import StoragePlugin, Writer, WriterError
    if storage not in STORAGES:
        raise ParameterError('storage', storage, f'must be one of {", ".join(STORAGES)}')
    path = Path(path)
    if path.exists():
        raise ParameterError('out', str(path), 'must not exist yet (rosbag2 creates the folder)')
    plugin = StoragePlugin.MCAP if storage == 'mcap' else StoragePlugin.SQLITE3
    writer = Writer(path, version=9, storage_plugin=plugin)
    try:
        writer.open()
    except WriterError as error:
        raise InputFormatError(f'{path}: cannot create the bag ({error})') from None
    return writer


def add_topic(writer, topic, msgtype, qos=None):
    """Add a connection to an opened writer; return it."""
    return writer.add_connection(topic, msgtype, typestore=typestore(),
                                 offered_qos_profiles=[qos or default_qos()])


@dataclass(frozen=True)
class RawMessage:
    """
    One serialized message of a bag.

    Attributes
    ----------
    topic : str
        Topic name.
    msgtype : str
        ROS type name, e.g. ``'std_msgs/msg/String'``.
    timestamp_ns : int
        Receive time stored in the bag, nanoseconds.
    data : bytes
        The CDR bytes (what ``Publisher.publish(bytes)`` sends).

    """

    topic: str
    msgtype: str
    timestamp_ns: int
    data: bytes


@dataclass(frozen=True)
class TopicInfo:
    """
    A topic of a bag.

    Attributes
    ----------
    topic : str
        Topic name.
    msgtype : str
        ROS type name.
    message_count : int
        Messages the metadata declares.
    reliable : bool
        Whether the recorded publisher offered reliable QoS (True when unknown).

    """

    topic: str
    msgtype: str
    message_count: int
    reliable: bool = True


def _check_bag(path):
    path = Path(path)
    if not path.exists():
        raise InputFormatError(f'{path}: no such bag')
    return path


def _storage_files(path):
    if path.is_file():
        return [path]
    return sorted(item for item in path.iterdir() if item.suffix in STORAGE_SUFFIXES)


def _reader(path):
    from rosbags.rosbag2 import Reader
    return Reader(path)


def _reader_errors():
    from rosbags.rosbag2 import ReaderError
    return (ReaderError, OSError, ValueError, KeyError)


def _reliable(connection):
    try:
        profiles = connection.ext.offered_qos_profiles
        return all(profile.reliability.name != 'BEST_EFFORT' for profile in profiles)
    except AttributeError:
        return True


def bag_topics(path):
    """Return the :class:`TopicInfo` of every topic of a bag (folder or storage file)."""
    path = _check_bag(path)
    try:
        with _reader(path) as reader:
            found = {}
            for connection in reader.connections:
                known = found.get(connection.topic)
                count = connection.msgcount + (known.message_count if known else 0)
                found[connection.topic] = TopicInfo(connection.topic, connection.msgtype, count,
                                                    _reliable(connection))
            return list(found.values())
    except _reader_errors() as error:
        raise InputFormatError(f'{path}: not a readable rosbag2 bag ({error})') from None


def _iter_reader(path, topics):
    with _reader(path) as reader:
        selected = [connection for connection in reader.connections
                    if topics is None or connection.topic in topics]
        declared = sum(connection.msgcount for connection in selected)
        if not selected:
            return declared, iter(())

        def generate():
            with _reader(path) as again:
                wanted = [connection for connection in again.connections
                          if topics is None or connection.topic in topics]
                for connection, timestamp, data in again.messages(connections=wanted):
                    yield RawMessage(connection.topic, connection.msgtype, timestamp,
                                     bytes(data))
        return declared, generate()


def iter_raw_messages(path, topics=None):
    """
    Yield every message of a bag as :class:`RawMessage`, in time order per storage file.

    Parameters
    ----------
    path : str or Path
        Bag folder (with ``metadata.yaml``) or a single ``.db3`` / ``.mcap`` storage file.
    topics : collection of str or None
        Only these topics (default: all).

    Raises
    ------
    InputFormatError
        The bag cannot be read, or its metadata declares messages but none can be read.

    """
    path = _check_bag(path)
    topics = None if topics is None else set(topics)
    declared = 0
    produced = 0
    try:
        declared, messages = _iter_reader(path, topics)
        for message in messages:
            produced += 1
            yield message
    except _reader_errors() as error:
        if produced or not path.is_dir():
            raise InputFormatError(f'{path}: cannot read the bag ({error})') from None
    if produced == 0 and path.is_dir():
        # Third-party rosbag2 bags: metadata.yaml QoS differs from the storage file's and
        # rosbags reads 0 messages by directory; each storage file alone reads them all.
        for storage in _storage_files(path):
            try:
                file_declared, messages = _iter_reader(storage, topics)
                declared = max(declared, file_declared)
                for message in messages:
                    produced += 1
                    yield message
            except _reader_errors() as error:
                raise InputFormatError(f'{storage}: cannot read the storage file '
                                       f'({error})') from None
    if produced == 0 and declared > 0:
        raise InputFormatError(f'{path}: metadata declares {declared} messages on the selected '
                               'topics but none could be read')


def count_messages(path, topics=None):
    """Return ``{topic: messages actually read}`` for a bag."""
    counts = {}
    for message in iter_raw_messages(path, topics):
        counts[message.topic] = counts.get(message.topic, 0) + 1
    return counts


def deserialize(message):
    """Decode a :class:`RawMessage` into a rosbags typestore message."""
    return typestore().deserialize_cdr(message.data, message.msgtype)


def write_vibration_bag(recording, path, storage='mcap', chunk_samples=4096,
                        topic=DEFAULT_TOPIC, sensor_id=0, start_time_ns=None, sequence=0):
    """
    Write a recording as vibration chunks into a new bag.

    Parameters
    ----------
    recording : Recording
        Signal, sample rate, operating point (``shaft_hz``, ``load_n``) and ``units`` to carry.
    path : str or Path
        New bag folder.
    storage : str
        ``'mcap'`` or ``'sqlite3'``.
    chunk_samples : int
        Samples per chunk (the last one may be shorter).
    topic : str
        Topic name.
    sensor_id : int
        Sensor id written into every header.
    start_time_ns : int or None
        Time of the first sample, nanoseconds (default: ``recording.start_time_s``).
    sequence : int
        Sequence number of the first chunk.

    Returns
    -------
    int
        Number of messages written. Each is stored at the time its last sample was taken
        (first-sample time + chunk duration), as a live driver would publish it.

    """
    signal = np.asarray(recording.signal, dtype=np.float64).reshape(-1)
    if signal.size == 0:
        raise InputFormatError('recording has no samples')
    if start_time_ns is None:
        start_time_ns = round(float(recording.start_time_s) * 1e9)
    # (units not said, as most files: 'other', never a guess of m/s^2)
    units = {name: code for code, name in chunks.UNITS.items()}.get(recording.units, 2)
    store = typestore()
    writer = open_writer(path, storage)
    try:
        if recording.bearing is not None:  # (the chunks carry no bearing)
            writer.set_custom_data(BEARING_KEY, recording.bearing.to_json())
        connection = add_topic(writer, topic, chunks.MSGTYPE)
        ranges = chunks.split_samples(signal.size, chunk_samples)
        for index, (start, stop) in enumerate(ranges):
            first_ns = start_time_ns + round(start * 1e9 / recording.fs_hz)
            msg = chunks.encode_chunk(signal[start:stop], recording.fs_hz,
                                      start_time_ns=first_ns, sequence=sequence + index,
                                      shaft_hz=recording.shaft_hz, load_n=recording.load_n,
                                      sensor_id=sensor_id, units=units, types=store)
            stamp = start_time_ns + round(stop * 1e9 / recording.fs_hz)
            writer.write(connection, stamp, store.serialize_cdr(msg, chunks.MSGTYPE))
    finally:
        writer.close()
    return len(ranges)


def _stored_bearing(path):
    """Return the bearing a bag's custom data holds (:func:`write_vibration_bag`), or None."""
    with _reader(path) as reader:
        # (rosbags keeps metadata.yaml's custom_data on the storage; a bare .mcap has none)
        metadata = getattr(reader.storage, 'metadata', None)
        text = (getattr(metadata, 'custom', None) or {}).get(BEARING_KEY)
    return None if text is None else BearingGeometry.from_json(text)


def vibration_topics(path):
    """Return the topics of a bag that carry ``std_msgs/msg/Float64MultiArray``."""
    return [info.topic for info in bag_topics(path) if info.msgtype == chunks.MSGTYPE]


def _absolute(topic):
    # (a relative name resolves in the root namespace: 'line1/vibration' is '/line1/vibration')
    topic = str(topic).strip()
    return '/' + topic.strip('/') if topic else topic


def _describe_topics(infos, most=8):
    """Say a bag's topics with their types and message counts, on one line."""
    listed = [f'{info.topic} ({info.msgtype}, {info.message_count} messages)'
              for info in infos[:most]]
    if len(infos) > most:
        listed.append(f'and {len(infos) - most} more')
    return ', '.join(listed) or 'none'


def read_chunks(path, topic=None):
    """
    Decode the vibration chunks of a bag.

    ``topic`` may be given relative (``line1/vibration`` is ``/line1/vibration``).

    Returns
    -------
    tuple
        ``(topic, chunks, malformed)``: the topic read, the valid :class:`chunks.Chunk` in bag
        order and the list of :class:`chunks.MalformedChunkError` of the rejected messages.

    """
    infos = bag_topics(path)
    candidates = [info.topic for info in infos if info.msgtype == chunks.MSGTYPE]
    if topic is None:
        if not candidates:
            raise InputFormatError(f'{path}: no {chunks.MSGTYPE} topic (vibration chunks) in '
                                   f'this bag; it holds: {_describe_topics(infos)}')
        # Topics named ...vibration first; the first that holds valid chunks is read.
        named = [name for name in candidates if name.rstrip('/').endswith('vibration')]
        order = named + [name for name in candidates if name not in named]
    else:
        topic = _absolute(topic)
        if topic not in candidates:
            found = [info.msgtype for info in infos if info.topic == topic]
            what = (f'a {found[0]} topic of {path}, not {chunks.MSGTYPE} (vibration chunks)'
                    if found else f'not a topic of {path}')
            raise InputFormatError(f'topic = {topic!r}: {what}; vibration topics: '
                                   f'{", ".join(candidates) or "none"}; the bag holds: '
                                   f'{_describe_topics(infos)}')
        order = [topic]
    for name in order:
        good, bad = _decode_topic(path, name)
        if good:
            return name, good, bad
    detail = f' ({bad[0]})' if bad else ''
    raise InputFormatError(f'{path}: {", ".join(order)} hold(s) no valid vibration chunk{detail}')


def _decode_topic(path, topic):
    """Return ``(valid chunks, malformed errors)`` of one topic."""
    good, bad = [], []
    for message in iter_raw_messages(path, [topic]):
        try:
            good.append(chunks.decode_chunk(deserialize(message)))
        except chunks.MalformedChunkError as error:
            bad.append(error)
    return good, bad


def drop_repeats(chunk_list):
    """
    Drop chunks that repeat an earlier one (sequence, start time, rate and samples).

    Returns ``(unique chunks in bag order, number dropped)``. Chunks that share a sequence number
    but not their start time or samples are kept: a restarted source reuses sequence numbers.
    """
    seen = {}
    unique = []
    for chunk in chunk_list:
        same = seen.setdefault((chunk.sequence, chunk.start_time_ns, chunk.fs_hz), [])
        if any(np.array_equal(other.samples, chunk.samples) for other in same):
            continue
        same.append(chunk)
        unique.append(chunk)
    return unique, len(chunk_list) - len(unique)


def contiguous_runs(chunk_list):
    """
    Split one sensor's chunks into stretches contiguous in sequence, time, rate and units.

    ``chunk_list`` holds no repeats (:func:`drop_repeats` first). A chunk continues the chunk
    of the previous sequence number that ends where it starts (:func:`chunks.leaves_time_gap`,
    as the node's assembler), at the stretch's rate (:func:`chunks.same_rate`) and in the same
    units; of several, the nearest before it in bag order (a source restarted with its clock).
    Returns the stretches (lists of chunks in sequence order) in time order.
    """
    unique = list(chunk_list)
    by_sequence = {}
    for index, chunk in enumerate(unique):
        by_sequence.setdefault(chunk.sequence, []).append(index)
    # The chunks of each sequence number by end time: a chunk's predecessors are looked up
    # near its start, not among every restart's (quadratic in the restarts).
    ends = {sequence: sorted((unique[index].end_time_ns, index) for index in indices)
            for sequence, indices in by_sequence.items()}
    run_of = {}
    continued = set()
    runs = []
    for sequence in sorted(by_sequence):
        before_ends = ends.get(sequence - 1, [])
        for index in by_sequence[sequence]:
            chunk = unique[index]
            reach = chunks.time_gap_slack_ns(chunk)
            lo = bisect.bisect_left(before_ends, (chunk.start_time_ns - reach, -1))
            hi = bisect.bisect_right(before_ends, (chunk.start_time_ns + reach, len(unique)))
            options = [before for _, before in before_ends[lo:hi]
                       if before not in continued and _continues(run_of[before], chunk)]
            if options:
                before = min(options, key=lambda item: (item > index, abs(item - index)))
                continued.add(before)
                run = run_of[before]
                run.append(chunk)
            else:
                run = [chunk]
                runs.append((index, run))
            run_of[index] = run
    runs.sort(key=lambda item: (item[1][0].start_time_ns, item[0]))
    return [run for _, run in runs]


def _continues(run, chunk):
    last = run[-1]
    # (against the stretch's first rate too, so that a rate cannot creep step by step)
    return (last.units == chunk.units and chunks.same_rate(run[0].fs_hz, chunk.fs_hz)
            and chunks.same_rate(last.fs_hz, chunk.fs_hz)
            and not chunks.leaves_time_gap(last.end_time_ns, chunk))


def _breaks(runs):
    """Say why consecutive stretches (in time order) are apart, e.g. ``'1 restart'``."""
    counts = {}
    for before, after in zip(runs, runs[1:]):
        last, first = before[-1], after[0]
        if first.sequence <= last.sequence:
            kind = 'restart'
        elif first.sequence > last.sequence + 1:
            kind = 'sequence gap'
        elif not chunks.same_rate(last.fs_hz, first.fs_hz):
            kind = 'rate change'
        elif last.units != first.units:
            kind = 'units change'
        else:
            kind = 'time gap'
        counts[kind] = counts.get(kind, 0) + 1
    return ', '.join(f'{count} {kind}{"s" if count > 1 else ""}'
                     for kind, count in counts.items())


def _one_sensor(path, topic, good, sensor_id):
    """Return the chunks of one sensor; refuse to guess when a topic carries several."""
    sensors = {}
    for chunk in good:
        sensors.setdefault(chunk.sensor_id, []).append(chunk)
    listing = ', '.join(f'{key} ({len(items)} chunks)' for key, items in sorted(sensors.items()))
    if sensor_id is None:
        if len(sensors) > 1:
            # Never mixed: two sensors' chunks share sequence numbers and times.
            raise InputFormatError(f'{path}:{topic}: chunks of {len(sensors)} sensors on one '
                                   f'topic (sensor_id {listing}); choose one with sensor_id '
                                   f'(bearing-health estimate --sensor-id N)')
        return next(iter(sensors.values()))
    number = require_range('sensor_id', sensor_id, 0)
    wanted = int(number)
    if wanted != number or wanted not in sensors:
        raise ParameterError('sensor_id', sensor_id, f'must be a sensor of {path}:{topic}: '
                                                     f'{listing}')
    return sensors[wanted]


def _run_rate(run):
    """Return the rate of a stretch: the reported one, or the mean over the stretch."""
    if all(chunk.fs_hz == run[0].fs_hz for chunk in run):
        return run[0].fs_hz
    # (samples over the time they span: each chunk lasts n / fs)
    return sum(chunk.n_samples for chunk in run) / sum(chunk.duration_s for chunk in run)


def read_vibration_bag(path, topic=None, sensor_id=None):
    """
    Read one sensor of a bag's vibration topic as one :class:`Recording`.

    Chunks are put in sequence order. If the stream has gaps, repeats, source restarts, holes in
    the start times, or changes of rate or units, the longest stretch contiguous in all of them
    is returned (see :func:`contiguous_runs`; ``source`` says what was left out). A topic that
    carries several sensors (``sensor_id`` of the header) needs ``sensor_id``. The operating
    point is combined over the run with :func:`chunks.operating_point`, exactly as the online
    estimator does.
    """
    topic, good, bad = read_chunks(path, topic)
    good = _one_sensor(path, topic, good, sensor_id)
    unique, repeats = drop_repeats(good)
    runs = contiguous_runs(unique)
    run = max(runs, key=lambda items: sum(chunk.n_samples for chunk in items))
    signal = np.concatenate([chunk.samples for chunk in run])
    fs_hz = _run_rate(run)
    shaft_hz, load_n = chunks.operating_point(
        [(chunk.n_samples, chunk.shaft_hz, chunk.load_n) for chunk in run])
    source = f'{path}:{topic}'
    others = [name for name in vibration_topics(path) if name != topic]
    if others:
        source += f' (other vibration topics: {", ".join(others)}; choose with --channel)'
    speeds = [chunk.shaft_hz for chunk in run if chunk.shaft_hz]
    if speeds and max(speeds) > 1.02 * min(speeds):
        source += (f' (shaft speed varies {min(speeds):.4g}-{max(speeds):.4g} Hz over the run: '
                   f'the estimate assumes one speed, {shaft_hz:.4g} Hz)')
    rates = [chunk.fs_hz for chunk in run]
    if max(rates) > min(rates):
        source += (f' (reported rate {min(rates):.10g}-{max(rates):.10g} Hz: one rate within '
                   f'{chunks.FS_TOLERANCE:g}, read as {fs_hz:.10g} Hz)')
    if len(runs) > 1:
        left = [chunk for other in runs if other is not run for chunk in other]
        source += (f' (chunks {run[0].sequence}..{run[-1].sequence} from '
                   f'{run[0].start_time_s:.6g} s: longest contiguous run of {len(runs)}; left '
                   f'out {len(left)} chunks ({sum(chunk.duration_s for chunk in left):.4g} s), '
                   f'split off by {_breaks(runs)})')
    if repeats or bad:
        source += f' ({repeats} repeated chunks dropped; {len(bad)} malformed)'
    units = chunks.UNITS.get(run[0].units, 'other')
    return Recording(signal=signal, fs_hz=fs_hz, shaft_hz=shaft_hz, load_n=load_n,
                     bearing=_stored_bearing(path), start_time_s=run[0].start_time_s,
                     channel=f'sensor{run[0].sensor_id} ({units})', source=source, units=units)
