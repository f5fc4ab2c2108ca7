"""rosbags helpers: vibration bags in both storages, real rosbag2 bags, the metadata quirk."""

from pathlib import Path
import shutil

from bearing_health import bags, chunks
from bearing_health.bearing import preset
from bearing_health.errors import InputFormatError, ParameterError
from bearing_health.recording import Recording
import numpy as np
import pytest

DATA = Path(__file__).resolve().parents[1].parent / 'shared' / 'data' / 'rosbag2'


def _real_bag(name):
    path = DATA / name
    if not path.is_dir():
        pytest.skip('rosbag2 data folder absent')
    return path


def _recording(n=30_000, seed=3):
    signal = np.random.default_rng(seed).normal(size=n)
    return Recording(signal, 25600.0, shaft_hz=29.5, load_n=1500.0, start_time_s=12.25)


@pytest.mark.parametrize('storage', bags.STORAGES)
def test_vibration_bag_round_trip(tmp_path, storage):
    recording = _recording()
    path = tmp_path / f'bag_{storage}'
    assert bags.write_vibration_bag(recording, path, storage=storage, chunk_samples=4096) == 8
    assert any(item.suffix == ('.mcap' if storage == 'mcap' else '.db3')
               for item in path.iterdir())
    back = bags.read_vibration_bag(path)
    np.testing.assert_array_equal(back.signal, recording.signal)
    assert back.fs_hz == recording.fs_hz and back.shaft_hz == 29.5 and back.load_n == 1500.0
    assert back.bearing is None  # (none was given)
    # The bearing rides in the bag's custom data (the chunks carry none).
    recording.bearing = preset('nu209')
    bags.write_vibration_bag(recording, tmp_path / f'roller_{storage}', storage=storage)
    assert bags.read_vibration_bag(tmp_path / f'roller_{storage}').bearing == preset('nu209')
    assert back.start_time_s == pytest.approx(12.25)
    stamps = [message.timestamp_ns for message in bags.iter_raw_messages(path)]
    assert stamps == sorted(stamps) and len(stamps) == 8
    # Stored at the time the chunk's last sample was taken.
    assert stamps[0] == round((12.25 + 4096 / 25600.0) * 1e9)


@pytest.mark.parametrize('units, stored', [('g', 'g'), ('m/s^2', 'm/s^2'), (None, 'other')])
def test_a_bag_carries_the_recordings_units_and_never_guesses_them(tmp_path, units, stored):
    # A recording in g had been written as m/s^2 (every chunk's units code 0).
    rec = Recording(np.sin(np.arange(5000.0)), 10000.0, units=units)
    bags.write_vibration_bag(rec, tmp_path / 'u', chunk_samples=1000)
    back = bags.read_vibration_bag(tmp_path / 'u')
    assert back.units == stored and f'({stored})' in back.channel


def test_storages_hold_the_same_messages(tmp_path):
    recording = _recording(n=10_000)
    for storage in bags.STORAGES:
        bags.write_vibration_bag(recording, tmp_path / storage, storage=storage,
                                 chunk_samples=1000)
    mcap, sqlite = ([(m.topic, m.timestamp_ns, m.data) for m in
                     bags.iter_raw_messages(tmp_path / storage)] for storage in bags.STORAGES)
    assert len(mcap) == 10 and mcap == sqlite


def _write_messages(path, topic, messages, empty_topics=()):
    """Write raw chunk messages on ``topic`` into a new bag (after topics left empty)."""
    writer = bags.open_writer(path, 'mcap')
    for name in empty_topics:
        bags.add_topic(writer, name, chunks.MSGTYPE)
    connection = bags.add_topic(writer, topic, chunks.MSGTYPE)
    for message in messages:
        writer.write(connection, message.timestamp_ns, message.data)
    writer.close()


def test_gaps_give_longest_contiguous_run(tmp_path):
    recording = _recording(n=10_000)
    full = tmp_path / 'full'
    bags.write_vibration_bag(recording, full, chunk_samples=1000)
    holed = tmp_path / 'holed'
    kept = [message for index, message in enumerate(bags.iter_raw_messages(full))
            if index != 2]
    _write_messages(holed, '/line1/vibration', kept + kept[-2:])
    back = bags.read_vibration_bag(holed)
    np.testing.assert_array_equal(back.signal, recording.signal[3000:])
    assert 'longest contiguous run' in back.source


def test_the_first_vibration_topic_with_chunks_is_read_and_the_others_named(tmp_path):
    recording = _recording(n=4000)
    full = tmp_path / 'full'
    bags.write_vibration_bag(recording, full, chunk_samples=1000)
    two = tmp_path / 'two'
    _write_messages(two, '/a/accel', bags.iter_raw_messages(full),
                    empty_topics=['/b/vibration'])  # named ...vibration, but empty
    back = bags.read_vibration_bag(two)
    np.testing.assert_array_equal(back.signal, recording.signal)
    assert back.source.startswith(f'{two}:/a/accel') and '/b/vibration' in back.source
    with pytest.raises(InputFormatError, match='no valid vibration chunk'):
        bags.read_vibration_bag(two, topic='/b/vibration')


@pytest.mark.parametrize('name', ['talker_sqlite3', 'talker_mcap'])
def test_real_rosbag2_bags_read_all_messages(name):
    path = _real_bag(name)
    counts = bags.count_messages(path)
    assert counts == {'/topic': 10, '/rosout': 10}
    texts = [bags.deserialize(message).data for message in
             bags.iter_raw_messages(path, ['/topic'])]
    assert texts == [f'Hello, world! {index}' for index in range(10)]
    declared = {info.topic: info.message_count for info in bags.bag_topics(path)}
    assert declared['/topic'] == 10 and declared['/parameter_events'] == 0
    with pytest.raises(InputFormatError, match='no std_msgs/msg/Float64MultiArray'):
        bags.read_vibration_bag(path)


def test_storage_file_directly(tmp_path):
    path = _real_bag('talker_mcap')
    assert bags.count_messages(path / 'talker.mcap') == {'/topic': 10, '/rosout': 10}


def test_unreadable_bag_never_reports_zero(tmp_path):
    path = _real_bag('talker_sqlite3')
    broken = tmp_path / 'broken'
    broken.mkdir()
    shutil.copy(path / 'metadata.yaml', broken / 'metadata.yaml')
    (broken / 'talker.db3').write_bytes(b'not a database')
    with pytest.raises(InputFormatError):
        list(bags.iter_raw_messages(broken))
    with pytest.raises(InputFormatError, match='no such bag'):
        list(bags.iter_raw_messages(tmp_path / 'missing'))


def test_writer_refuses_bad_arguments(tmp_path):
    with pytest.raises(ParameterError, match='storage'):
        bags.open_writer(tmp_path / 'x', 'rosbag1')
    (tmp_path / 'exists').mkdir()
    with pytest.raises(ParameterError, match='must not exist'):
        bags.open_writer(tmp_path / 'exists', 'mcap')


def _write_chunks(path, pieces, topic='/vibration', fs=25600.0, storage='mcap'):
    """
    Write chunks ``(samples, sequence, start_ns, extra)``, stored when their last sample is.

    ``extra`` holds further :func:`chunks.encode_chunk` arguments and ``delay_ns``, added to the
    receive time.
    """
    store = bags.typestore()
    writer = bags.open_writer(path, storage)
    connection = bags.add_topic(writer, topic, chunks.MSGTYPE)
    for samples, sequence, start_ns, extra in pieces:
        options = {'fs_hz': fs, 'shaft_hz': 29.5, **extra}
        delay_ns = options.pop('delay_ns', 0)
        msg = chunks.encode_chunk(samples, start_time_ns=start_ns, sequence=sequence,
                                  types=store, **options)
        stamp = start_ns + round(len(samples) * 1e9 / options['fs_hz']) + delay_ns
        writer.write(connection, stamp, store.serialize_cdr(msg, chunks.MSGTYPE))
    writer.close()
    return path


def _stream(signal, n=1000, fs=25600.0, t0_ns=0, first=0, **extra):
    """Return the chunk pieces of a signal, one source run from ``t0_ns``."""
    return [(signal[start:stop], first + index, t0_ns + round(start * 1e9 / fs), dict(extra))
            for index, (start, stop) in enumerate(chunks.split_samples(signal.size, n))]


def test_two_sensors_on_one_topic_are_never_mixed(tmp_path):
    zero, one = _recording(n=8000).signal, _recording(n=8000, seed=4).signal
    pieces = []
    for mine, other in zip(_stream(zero, sensor_id=0), _stream(one, sensor_id=1)):
        pieces += [other, mine]  # (same sequence numbers and times, sensor 1 first)
    path = _write_chunks(tmp_path / 'two', pieces)
    with pytest.raises(InputFormatError, match=r'2 sensors on one topic \(sensor_id 0 \(8 '
                                               r'chunks\), 1 \(8 chunks\)\); choose one'):
        bags.read_vibration_bag(path)
    np.testing.assert_array_equal(bags.read_vibration_bag(path, sensor_id=0).signal, zero)
    back = bags.read_vibration_bag(path, sensor_id=1)
    np.testing.assert_array_equal(back.signal, one)
    assert back.channel == 'sensor1 (m/s^2)'
    with pytest.raises(ParameterError, match=r'sensor_id = 5: must be a sensor of .*0 \(8'):
        bags.read_vibration_bag(path, sensor_id=5)


def test_a_source_restart_is_read_as_its_own_run(tmp_path):
    first, second = _recording(n=6000).signal, _recording(n=10_000, seed=4).signal
    later = _write_chunks(tmp_path / 'later', _stream(first) + _stream(second, t0_ns=5 * 10**9))
    back = bags.read_vibration_bag(later)
    np.testing.assert_array_equal(back.signal, second)
    assert back.start_time_s == pytest.approx(5.0)
    assert 'left out 6 chunks (0.2344 s), split off by 1 restart' in back.source
    # A source that restarts its clock too: the same sequence numbers and start times again,
    # told apart by the times the bag received them.
    again = _write_chunks(tmp_path / 'again',
                          _stream(first) + _stream(second, delay_ns=5 * 10**9))
    back = bags.read_vibration_bag(again)
    np.testing.assert_array_equal(back.signal, second)
    assert 'split off by 1 restart' in back.source


def test_a_hole_in_the_start_times_is_not_spliced(tmp_path):
    signal = _recording(n=10_000).signal
    pieces = _stream(signal)
    # Contiguous sequence numbers, 0.25 s lost at the DAQ before chunk 4.
    pieces = pieces[:4] + [(samples, sequence, start + 250_000_000, extra)
                           for samples, sequence, start, extra in pieces[4:]]
    back = bags.read_vibration_bag(_write_chunks(tmp_path / 'hole', pieces))
    np.testing.assert_array_equal(back.signal, signal[4000:])
    assert 'left out 4 chunks (0.1562 s), split off by 1 time gap' in back.source
    # Exact repeats are dropped and said.
    back = bags.read_vibration_bag(_write_chunks(tmp_path / 'twice', pieces + pieces[6:]))
    np.testing.assert_array_equal(back.signal, signal[4000:])
    assert '4 repeated chunks dropped' in back.source


def test_a_measured_rate_that_jitters_is_one_rate(tmp_path):
    signal = _recording(n=20_000).signal
    rates = 51200.0 + np.random.default_rng(1).uniform(-0.01, 0.01, size=20)
    pieces = [(samples, sequence, round(sequence * 1000e9 / 51200.0), {'fs_hz': fs})
              for (samples, sequence, _, _), fs in zip(_stream(signal), rates)]
    back = bags.read_vibration_bag(_write_chunks(tmp_path / 'jitter', pieces))
    np.testing.assert_array_equal(back.signal, signal)
    assert back.fs_hz == pytest.approx(51200.0, abs=0.01)
    assert 'one rate within 0.0001' in back.source
    # A real change of rate still splits the stream.
    changed = pieces[:8] + [(samples, sequence, start, {'fs_hz': 48000.0})
                            for samples, sequence, start, _ in pieces[8:]]
    back = bags.read_vibration_bag(_write_chunks(tmp_path / 'changed', changed))
    assert back.fs_hz == 48000.0 and 'split off by 1 rate change' in back.source


def test_units_are_never_mixed(tmp_path):
    signal = _recording(n=10_000).signal
    pieces = _stream(signal[:4000]) + _stream(signal[4000:], first=4, units=1,
                                              t0_ns=round(4000e9 / 25600.0))
    back = bags.read_vibration_bag(_write_chunks(tmp_path / 'units', pieces))
    np.testing.assert_array_equal(back.signal, signal[4000:])
    assert back.channel == 'sensor0 (g)' and 'split off by 1 units change' in back.source


def test_topic_errors_name_what_the_bag_holds(tmp_path):
    store = bags.typestore()
    writer = bags.open_writer(tmp_path / 'imu', 'sqlite3')
    connection = bags.add_topic(writer, '/imu/data', 'sensor_msgs/msg/Imu')
    imu = store.types['sensor_msgs/msg/Imu']
    header = store.types['std_msgs/msg/Header']
    stamp = store.types['builtin_interfaces/msg/Time']
    vector = store.types['geometry_msgs/msg/Vector3']
    quaternion = store.types['geometry_msgs/msg/Quaternion']
    msg = imu(header=header(stamp=stamp(sec=0, nanosec=0), frame_id='imu'),
              orientation=quaternion(x=0.0, y=0.0, z=0.0, w=1.0),
              orientation_covariance=np.zeros(9), angular_velocity=vector(x=0.0, y=0.0, z=0.0),
              angular_velocity_covariance=np.zeros(9),
              linear_acceleration=vector(x=0.0, y=0.0, z=9.81),
              linear_acceleration_covariance=np.zeros(9))
    writer.write(connection, 1, store.serialize_cdr(msg, 'sensor_msgs/msg/Imu'))
    writer.close()
    with pytest.raises(InputFormatError, match=r'no std_msgs/msg/Float64MultiArray topic .*it '
                                               r'holds: /imu/data \(sensor_msgs/msg/Imu, 1 '):
        bags.read_vibration_bag(tmp_path / 'imu')
    with pytest.raises(InputFormatError, match=r"topic = '/imu/data': a sensor_msgs/msg/Imu "
                                               r'topic .*vibration topics: none; the bag holds'):
        bags.read_vibration_bag(tmp_path / 'imu', topic='/imu/data')
    with pytest.raises(InputFormatError, match=r"topic = '/nope': not a topic of"):
        bags.read_vibration_bag(tmp_path / 'imu', topic='nope')
    # A relative topic name is the absolute one.
    signal = _recording(n=3000).signal
    path = _write_chunks(tmp_path / 'line1', _stream(signal), topic='/line1/vibration')
    back = bags.read_vibration_bag(path, topic='line1/vibration')
    np.testing.assert_array_equal(back.signal, signal)
    assert back.source == f'{path}:/line1/vibration'


def test_the_cli_chooses_the_sensor_of_a_topic_that_carries_two(tmp_path, capsys):
    from bearing_health.cli import main
    zero, one = _recording(n=8000).signal, _recording(n=8000, seed=4).signal
    pieces = [piece for pair in zip(_stream(zero, sensor_id=0), _stream(one, sensor_id=1))
              for piece in pair]
    path = _write_chunks(tmp_path / 'two', pieces)
    assert main(['estimate', str(path), '--json']) == 2
    assert 'choose one with sensor_id' in capsys.readouterr().err
    assert main(['estimate', str(path), '--sensor-id', '1', '--json']) == 0
    assert 'sensor1' in capsys.readouterr().out
