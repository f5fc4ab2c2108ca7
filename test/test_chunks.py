"""The vibration-chunk convention: encode/decode round trips, validation, stream assembly."""

import array
import math

from bearing_health import chunks
from bearing_health.bags import typestore
from bearing_health.chunks import ChunkAssembler, decode_chunk, encode_chunk, MalformedChunkError
import numpy as np
import pytest

FS = 51200.0


def make_chunk(sequence, n=100, fs=FS, start_ns=None, value=None):
    start_ns = round(sequence * n * 1e9 / fs) if start_ns is None else start_ns
    samples = np.full(n, float(sequence) if value is None else value)
    return decode_chunk(encode_chunk(samples, fs, start_time_ns=start_ns, sequence=sequence,
                                     shaft_hz=30.0))


def test_round_trip_rosbags_classes():
    samples = np.random.default_rng(1).normal(size=4096)
    msg = encode_chunk(samples, FS, start_time_s=1234.5678901, sequence=42, shaft_hz=29.95,
                       sensor_id=3, load_n=2000.0, units=1)
    assert msg.layout.data_offset == chunks.HEADER_LENGTH
    assert [(d.label, d.size, d.stride) for d in msg.layout.dim] == [('samples', 4096, 4096)]
    raw = typestore().serialize_cdr(msg, chunks.MSGTYPE)
    chunk = decode_chunk(typestore().deserialize_cdr(raw, chunks.MSGTYPE))
    np.testing.assert_array_equal(chunk.samples, samples)
    assert chunk.sequence == 42 and chunk.sensor_id == 3 and chunk.units == 1
    assert chunk.fs_hz == FS and chunk.shaft_hz == 29.95 and chunk.load_n == 2000.0
    assert chunk.start_time_ns == round(1234.5678901 * 1e9)
    assert chunk.end_time_ns - chunk.start_time_ns == round(4096 / FS * 1e9)


def test_round_trip_rclpy_classes():
    std_msgs = pytest.importorskip('std_msgs.msg')
    samples = np.linspace(-1.0, 1.0, 1000)
    msg = encode_chunk(samples, 20000.0, start_time_ns=7_000_000_123, sequence=5,
                       types=std_msgs)
    assert isinstance(msg, std_msgs.Float64MultiArray)
    assert isinstance(msg.data, array.array) and msg.data.typecode == 'd'
    chunk = decode_chunk(msg)
    np.testing.assert_array_equal(chunk.samples, samples)
    assert chunk.start_time_ns == 7_000_000_123 and chunk.shaft_hz is None
    serialization = pytest.importorskip('rclpy.serialization')
    raw = bytes(serialization.serialize_message(msg))
    # The same bytes whichever library serializes: bags and nodes interoperate.
    again = typestore().serialize_cdr(typestore().deserialize_cdr(raw, chunks.MSGTYPE),
                                      chunks.MSGTYPE)
    assert bytes(again) == raw


def _tamper(header=None, offset=None, dims=None, data=None):
    msg = encode_chunk(np.ones(64), FS, sequence=1)
    values = np.array(msg.data, dtype=float)
    for index, value in (header or {}).items():
        values[index] = value
    msg.data = values if data is None else np.asarray(data, dtype=float)
    if offset is not None:
        msg.layout.data_offset = offset
    if dims is not None:
        msg.layout.dim = dims
    return msg


@pytest.mark.parametrize('change, reason', [
    ({'header': {chunks.I_VERSION: 2.0}}, chunks.WRONG_VERSION),
    ({'offset': 0}, chunks.WRONG_LAYOUT),
    ({'offset': 3}, chunks.WRONG_LAYOUT),
    ({'offset': 500}, chunks.WRONG_LAYOUT),
    ({'dims': []}, chunks.WRONG_LAYOUT),
    ({'header': {chunks.I_COUNT: 63.0}}, chunks.WRONG_LAYOUT),
    ({'header': {chunks.I_FS: 0.0}}, chunks.BAD_HEADER),
    ({'header': {chunks.I_FS: math.nan}}, chunks.BAD_HEADER),
    ({'header': {chunks.I_SEQUENCE: -1.0}}, chunks.BAD_HEADER),
    ({'header': {chunks.I_SEQUENCE: 1.5}}, chunks.BAD_HEADER),
    ({'header': {chunks.I_NANOSEC: 1e9}}, chunks.BAD_HEADER),
    # (beyond what the estimator takes: a window of seconds at 1 GHz would not fit in memory,
    # a shaft over 2 kHz or a load of zero would fail every estimate)
    ({'header': {chunks.I_FS: 1e9}}, chunks.BAD_HEADER),
    ({'header': {chunks.I_SHAFT: 5000.0}}, chunks.BAD_HEADER),
    ({'header': {chunks.I_LOAD: 0.0}}, chunks.BAD_HEADER),
    ({'header': {chunks.I_LOAD: -2000.0}}, chunks.BAD_HEADER),
    ({'header': {chunks.HEADER_LENGTH + 7: math.nan}}, chunks.NON_FINITE),
    ({'header': {chunks.HEADER_LENGTH: math.inf}}, chunks.NON_FINITE),
])
def test_malformed_chunks_have_a_reason(change, reason):
    with pytest.raises(MalformedChunkError) as caught:
        decode_chunk(_tamper(**change))
    assert caught.value.reason == reason
    assert reason in str(caught.value)


def test_empty_and_oversized():
    empty = encode_chunk(np.ones(1), FS)
    empty.data = np.array(empty.data[:chunks.HEADER_LENGTH])
    empty.data[chunks.I_COUNT] = 0
    empty.layout.dim[0].size = empty.layout.dim[0].stride = 0
    with pytest.raises(MalformedChunkError, match='empty'):
        decode_chunk(empty)
    bare = encode_chunk(np.ones(1), FS)
    bare.data = np.empty(0)
    bare.layout.data_offset = 0
    with pytest.raises(MalformedChunkError, match='empty'):
        decode_chunk(bare)
    with pytest.raises(MalformedChunkError, match='oversized'):
        decode_chunk(encode_chunk(np.ones(2000), FS), max_samples=1000)


def test_encode_rejects_bad_arguments():
    with pytest.raises(ValueError, match='fs_hz'):
        encode_chunk(np.ones(4), 0.0)
    with pytest.raises(ValueError, match='sequence'):
        encode_chunk(np.ones(4), FS, sequence=-1)


def test_assembler_contiguous_window_wraps():
    assembler = ChunkAssembler(window_samples=250)
    for sequence in range(7):
        assert assembler.push(make_chunk(sequence)) == 'appended'
    signal, start_s, shaft_hz, load_n = assembler.window()
    # Newest 250 samples: the last 50 of chunk 4, then chunks 5 and 6.
    np.testing.assert_array_equal(signal, np.r_[np.full(50, 4.0), np.full(100, 5.0),
                                                np.full(100, 6.0)])
    assert start_s == pytest.approx((450) / FS, abs=1e-9)
    assert shaft_hz == 30.0 and load_n is None
    assert assembler.first_sequence == 4 and assembler.last_sequence == 6
    assert assembler.counters.chunks_lost == 0 and assembler.counters.chunks_used == 7


def test_assembler_reorders_without_loss():
    assembler = ChunkAssembler(window_samples=10_000, reorder_depth=3)
    order = [0, 1, 3, 2, 4, 6, 5, 7]
    outcomes = [assembler.push(make_chunk(s)) for s in order]
    assert outcomes.count('buffered') == 2
    signal = assembler.window()[0]
    np.testing.assert_array_equal(signal, np.repeat(np.arange(8.0), 100))
    counters = assembler.counters
    assert counters.out_of_order == 2 and counters.chunks_lost == 0 and counters.gaps == 0


def test_assembler_gap_keeps_only_contiguous_data():
    assembler = ChunkAssembler(window_samples=10_000, reorder_depth=2)
    for sequence in [0, 1, 2, 5, 6, 7, 8]:
        assembler.push(make_chunk(sequence))
    counters = assembler.counters
    assert counters.gaps == 1 and counters.chunks_lost == 2
    np.testing.assert_array_equal(assembler.window()[0], np.repeat([5.0, 6.0, 7.0, 8.0], 100))
    assert assembler.first_sequence == 5
    # A missing chunk arriving after the gap was declared is late, and dropped.
    assert assembler.push(make_chunk(3)) == 'late'
    assert assembler.counters.out_of_order == 1


def test_assembler_duplicates_fs_change_and_restart():
    assembler = ChunkAssembler(window_samples=10_000, reorder_depth=0)
    assembler.push(make_chunk(0))
    assert assembler.push(make_chunk(0)) == 'duplicate'
    assembler.push(make_chunk(1))
    assembler.push(make_chunk(2, fs=25600.0, start_ns=round(200 / FS * 1e9)))
    assert assembler.counters.fs_changes == 1 and assembler.fs_hz == 25600.0
    np.testing.assert_array_equal(assembler.window()[0], np.full(100, 2.0))
    # The source restarts: sequence 0 again, later in time.
    assert assembler.push(make_chunk(0, start_ns=10**10)) == 'restart'
    assert assembler.counters.restarts == 1 and assembler.filled_samples == 100
    assert assembler.counters.duplicates == 1


def test_assembler_a_hole_in_the_start_times_restarts_the_window():
    # Contiguous sequence numbers, but 0.25 s missing between chunks 1 and 2 (samples lost
    # at the DAQ): the window holds only what follows the hole, nothing spliced.
    assembler = ChunkAssembler(window_samples=10_000, reorder_depth=0)
    step_ns = round(100 / FS * 1e9)
    assembler.push(make_chunk(0))
    assembler.push(make_chunk(1, start_ns=step_ns + 3000))  # (stamp jitter: no hole)
    assert assembler.counters.time_gaps == 0 and assembler.filled_samples == 200
    assembler.push(make_chunk(2, start_ns=2 * step_ns + 250_000_000))
    assembler.push(make_chunk(3, start_ns=3 * step_ns + 250_000_000))
    assert assembler.counters.time_gaps == 1 and assembler.counters.chunks_lost == 0
    np.testing.assert_array_equal(assembler.window()[0], np.repeat([2.0, 3.0], 100))
    # Small chunks stamped at arrival jitter by a millisecond or so: no hole under 5 ms.
    small = ChunkAssembler(window_samples=10_000, reorder_depth=0)
    for sequence in range(6):
        small.push(make_chunk(sequence, n=64, start_ns=round(sequence * 64e9 / FS)
                              + (2_000_000 if sequence % 2 else 0)))
    assert small.counters.time_gaps == 0 and small.filled_samples == 6 * 64


def test_assembler_rejects_count_reasons():
    assembler = ChunkAssembler(window_samples=100)
    for bad in (_tamper(header={chunks.I_VERSION: 9.0}), _tamper(offset=0)):
        try:
            decode_chunk(bad)
        except MalformedChunkError as error:
            assembler.reject(error)
    counters = assembler.counters.as_dict()
    assert counters['malformed'] == 2
    assert counters['malformed_by_reason'] == {'wrong_version': 1, 'wrong_layout': 1}
    assert counters['last_malformed'].startswith('wrong_layout')


def test_assembler_resize_keeps_newest():
    assembler = ChunkAssembler(window_samples=1000)
    for sequence in range(5):
        assembler.push(make_chunk(sequence))
    assembler.resize(150)
    np.testing.assert_array_equal(assembler.window()[0], np.r_[np.full(50, 3.0),
                                                               np.full(100, 4.0)])
    assert assembler.window()[1] == pytest.approx(350 / FS, abs=1e-9)


def test_operating_point_exact_or_weighted():
    assert chunks.operating_point([(10, 30.0, None), (20, 30.0, None)]) == (30.0, None)
    shaft, load = chunks.operating_point([(10, 30.0, 100.0), (30, 34.0, None)])
    assert shaft == pytest.approx(33.0) and load == 100.0


def test_split_samples_covers_everything():
    ranges = chunks.split_samples(10_000, 4096)
    assert ranges == [(0, 4096), (4096, 8192), (8192, 10_000)]


def test_assembler_a_measured_rate_that_jitters_is_one_rate():
    # A driver reporting its measured rate per chunk (51200 +- 0.01 Hz): one stream, the
    # window fills; a real change of rate still restarts it.
    rates = FS + np.random.default_rng(1).uniform(-0.01, 0.01, size=30)
    assembler = ChunkAssembler(window_samples=2000, reorder_depth=0)
    for sequence, fs in enumerate(rates):
        assembler.push(make_chunk(sequence, fs=fs, start_ns=round(sequence * 100e9 / FS)))
    assert assembler.counters.fs_changes == 0 and assembler.counters.time_gaps == 0
    assert assembler.filled_samples == 2000 and assembler.fs_hz == rates[0]
    assert chunks.same_rate(FS, FS * (1 + 0.9 * chunks.FS_TOLERANCE))
    assert not chunks.same_rate(FS, 48000.0)
    assembler.push(make_chunk(30, fs=48000.0, start_ns=round(30 * 100e9 / FS)))
    assert assembler.counters.fs_changes == 1 and assembler.fs_hz == 48000.0
    assert assembler.filled_samples == 100


def test_assembler_never_mixes_units_in_a_window():
    # A source switching from g to m/s^2 mid-stream had both units in one window (a x9.81 step).
    assembler = ChunkAssembler(window_samples=1000, reorder_depth=0)
    for sequence in range(5):
        units = 1 if sequence < 3 else 0
        assembler.push(decode_chunk(encode_chunk(np.full(100, 1.0), FS, sequence=sequence,
                                                 start_time_ns=round(sequence * 100e9 / FS),
                                                 units=units)))
    assert assembler.counters.unit_changes == 1 and assembler.filled_samples == 200
