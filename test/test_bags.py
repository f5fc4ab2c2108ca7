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
