"""Tests of bearing_health.sources: round trips through .npz/.wav/.csv, .mat, errors."""

from bearing_health import sources
from bearing_health.bearing import preset
from bearing_health.errors import InputFormatError, ParameterError
from bearing_health.recording import Recording
import numpy as np
import pytest
from scipy.io import savemat


def _recording():
    x = np.random.default_rng(0).normal(size=4000).astype(np.float32).astype(np.float64)
    return Recording(signal=x, fs_hz=12000.0, shaft_hz=29.5, load_n=1500.0,
                     bearing=preset('6205'), source='test')


@pytest.mark.parametrize('suffix', ['.npz', '.wav', '.csv'])
def test_round_trip(tmp_path, suffix):
    rec = _recording()
    path = sources.write_recording(rec, tmp_path / f'r{suffix}')
    back = sources.read_input(path)
    assert back.fs_hz == pytest.approx(rec.fs_hz)
    assert np.allclose(back.signal, rec.signal, rtol=1e-6, atol=1e-6)
    if suffix != '.wav':
        assert back.shaft_hz == pytest.approx(rec.shaft_hz)
        assert back.load_n == pytest.approx(rec.load_n)
    if suffix != '.wav':  # (a roller bearing's CSV read as a 6205 had come back healthy)
        assert back.bearing == rec.bearing
    rec.bearing = preset('nu209')
    if suffix != '.wav':
        path = sources.write_recording(rec, tmp_path / f'roller{suffix}')
        assert sources.read_input(path).bearing == preset('nu209')


def test_fs_override_and_cwru_style_npz(tmp_path):
    path = tmp_path / '1772_OR@6_21_DE12.npz'
    np.savez(path, DE=np.ones((100, 1)) * np.arange(100)[:, None], FE=np.zeros((100, 1)))
    rec = sources.read_input(path)
    assert rec.fs_hz == 12000.0 and rec.shaft_hz == pytest.approx(1772 / 60.0)
    assert rec.signal[5] == 5.0
    assert sources.read_input(path, channel='FE', fs_hz=48000.0).fs_hz == 48000.0
    with pytest.raises(InputFormatError, match='available channels'):
        sources.read_input(path, channel='BA')
    # An assumed rate is said (a wrong one moves every line), a given one is not.
    assert '12000 Hz assumed from its name' in rec.source
    assert 'Hz assumed' not in sources.read_input(path, fs_hz=12000.0).source
    plain = tmp_path / 'drive_end.npz'
    np.savez(plain, DE=np.arange(100.0))
    assert '48000 Hz assumed from its CWRU channel names' in sources.read_input(plain).source


def test_cwru_mat(tmp_path):
    path = tmp_path / '238.mat'
    x = np.arange(50.0)
    savemat(path, {'X238_DE_time': x[:, None], 'X238_FE_time': -x[:, None],
                   'X238RPM': np.array([[1796.0]])})
    rec = sources.read_input(path, fs_hz=48000.0)
    assert np.array_equal(rec.signal, x) and rec.shaft_hz == pytest.approx(1796 / 60.0)
    assert np.array_equal(sources.read_input(path, channel='FE', fs_hz=12000.0).signal, -x)
    with pytest.raises(InputFormatError, match='available'):
        sources.read_input(path, channel='BA')
    # No rate in the file or its name: refused. The data centre's .mat files come at 12 and
    # 48 kHz under number names (105.mat is 12 kHz): 48 kHz assumed would read 4 x off.
    with pytest.raises(InputFormatError, match='no sample rate.*--fs'):
        sources.read_input(path)
    savemat(tmp_path / 'plain.mat', {'vib': x[:, None]})
    with pytest.raises(InputFormatError, match='no sample rate.*--fs'):
        sources.read_input(tmp_path / 'plain.mat', channel='vib')
    # An RPM variable that is not one positive number counts as absent.
    for rpm in (np.zeros((0, 0)), np.array(['a', 1], dtype=object), np.array([[0.0]])):
        savemat(path, {'X238_DE_time': x[:, None], 'X238RPM': rpm})
        assert sources.read_input(path, fs_hz=48000.0).shaft_hz is None


def test_csv_with_time_column_and_errors(tmp_path):
    path = tmp_path / 'v.csv'
    t = np.arange(100) / 2000.0
    np.savetxt(path, np.column_stack([t, np.sin(t), np.cos(t)]), delimiter=',',
               header='time,a,b', comments='')
    rec = sources.read_input(path, channel='b')
    assert rec.fs_hz == pytest.approx(2000.0) and rec.signal[0] == pytest.approx(1.0)
    with pytest.raises(InputFormatError, match='unknown input format'):
        (tmp_path / 'x.xyz').write_text('1')
        sources.read_input(tmp_path / 'x.xyz')
    with pytest.raises(InputFormatError, match='no such file'):
        sources.read_input(tmp_path / 'missing.npz')
    bad = tmp_path / 'bad.csv'
    bad.write_text('a,b\n1,x\n')
    with pytest.raises(InputFormatError, match="non-numeric cell 'x' on line 2 of column b"):
        sources.read_input(bad, channel='b')


def test_a_stored_bearing_that_is_not_whole_is_one_clear_error(tmp_path):
    path = tmp_path / 'partial.csv'
    path.write_text('# fs_hz = 1000\n# bearing = {"name":"x","kind":"ball"}\n'
                    + '\n'.join(str(v) for v in range(20)) + '\n')
    with pytest.raises(ParameterError, match='missing fields'):
        sources.read_input(path)


@pytest.mark.parametrize('suffix', ['.npz', '.mat'])
def test_empty_or_truncated_file_is_a_format_error(tmp_path, suffix):
    full = tmp_path / f'full{suffix}'
    if suffix == '.npz':
        np.savez(full, signal=np.arange(1000.0), fs_hz=1000.0)
    else:
        savemat(full, {'X1_DE_time': np.arange(1000.0)[:, None]})
    empty = tmp_path / f'empty{suffix}'
    empty.write_bytes(b'')
    truncated = tmp_path / f'truncated{suffix}'
    truncated.write_bytes(full.read_bytes()[:len(full.read_bytes()) // 2])
    for path in (empty, truncated):
        with pytest.raises(InputFormatError, match=path.name):
            sources.read_input(path, fs_hz=1000.0)


def test_write_to_a_missing_folder_is_a_format_error(tmp_path):
    rec = Recording(signal=np.arange(100.0), fs_hz=1000.0)
    with pytest.raises(InputFormatError, match='does not exist'):
        sources.write_recording(rec, tmp_path / 'missing' / 'r.npz')
    (tmp_path / 'd.npz').mkdir()
    with pytest.raises(InputFormatError, match='folder'):
        sources.write_recording(rec, tmp_path / 'd.npz')
    assert sources.check_output_path(tmp_path / 'ok.npz') == tmp_path / 'ok.npz'
    # A file suffix that is no output format had named a bag folder 'y.txt'.
    with pytest.raises(ParameterError, match=r'\.txt is no output format'):
        sources.check_output_path(tmp_path / 'y.txt')
    assert sources.check_output_path(tmp_path / 'run_1.5mm') == tmp_path / 'run_1.5mm'


def test_multi_channel_array_is_refused_not_interleaved(tmp_path):
    x = np.arange(200.0)
    np.savez(tmp_path / 'two.npz', signal=np.column_stack([x, -x]), fs_hz=1000.0)
    savemat(tmp_path / 'two.mat', {'X1_DE_time': np.column_stack([x, -x])})
    for name in ('two.npz', 'two.mat'):
        with pytest.raises(InputFormatError, match=r'shape \(200, 2\)'):
            sources.read_input(tmp_path / name, fs_hz=1000.0)
    np.savez(tmp_path / 'row.npz', signal=x[None, :], fs_hz=1000.0)
    assert np.array_equal(sources.read_input(tmp_path / 'row.npz').signal, x)


@pytest.mark.parametrize('arrays', [
    {'signal': np.array([1.0, 'a'], dtype=object)},
    {'signal': np.arange(500.0), 'fs_hz': np.array('fast')},
    {'signal': np.arange(500.0), 'bearing_json': np.array('{not json')},
])
def test_unreadable_npz_content_is_a_format_error(tmp_path, arrays):
    path = tmp_path / 'bad.npz'
    np.savez(path, **arrays)
    with pytest.raises(InputFormatError, match='bad.npz|fs_hz = '):
        sources.read_input(path)


def test_folder_that_is_not_a_bag_says_so(tmp_path):
    (tmp_path / 'notes.txt').write_text('x')
    with pytest.raises(InputFormatError, match='not a rosbag2 bag'):
        sources.read_input(tmp_path)


def test_wav_channels_and_a_file_cut_short(tmp_path):
    from scipy.io import wavfile
    x = (np.sin(np.arange(4000) * 0.3) * 1e4).astype(np.int16)
    mono, stereo = tmp_path / 'm.wav', tmp_path / 's.wav'
    wavfile.write(mono, 8000, x)
    wavfile.write(stereo, 8000, np.column_stack([x, -x]))
    assert sources.read_input(stereo, channel='1').signal[1] < 0
    assert sources.read_input(stereo).channel == '0 of 2'
    with pytest.raises(InputFormatError, match='channels 0..0'):
        sources.read_input(mono, channel='DE')  # a mono file has no named channel
    cut = tmp_path / 'cut.wav'
    cut.write_bytes(mono.read_bytes()[:3000])
    rec = sources.read_input(cut)
    assert 0 < rec.signal.size < x.size and 'WAV:' in rec.source


def test_output_files_of_every_figure_kind_are_checked_the_same_way(tmp_path):
    from bearing_health.errors import require_output_file
    ok = require_output_file(tmp_path / 'a.PNG', ('.png',), '--out', 'trend')
    assert ok == tmp_path / 'a.PNG'
    with pytest.raises(InputFormatError, match=r"--out .*unknown trend format '.pdf'; use .png"):
        require_output_file(tmp_path / 'a.pdf', ('.png',), '--out', 'trend')
    with pytest.raises(InputFormatError, match='does not exist'):
        require_output_file(tmp_path / 'no' / 'a.png', ('.png', '.html'), '--out', 'report')
    assert not (tmp_path / 'no').exists()


@pytest.mark.parametrize('fs_hz, fmt, scale, name', [
    (51200.0, '%.6f', 1.0, 'time'), (51200.0, '%.3f', 1e3, 'time_ms'),
    (48000.0, '%.4f', 1e3, 'time_ms'), (48000.0, '%.7f', 1.0, 'timestamp')])
def test_csv_rate_from_rounded_time_stamps_is_the_span_rate(tmp_path, fs_hz, fmt, scale, name):
    # 1 / median(step) of %.6f s stamps read 51.2 kHz as 50 kHz (the steps are 19 or 20 us).
    t = np.arange(6000) / fs_hz + (1.7e9 if name == 'timestamp' else 0.0)
    path = tmp_path / 'r.csv'
    np.savetxt(path, np.column_stack([t * scale, np.sin(t)]), delimiter=',',
               fmt=[fmt, '%.9g'], header=f'{name},accel', comments='')
    rec = sources.read_input(path)
    assert rec.fs_hz == pytest.approx(fs_hz, rel=1e-6) and 'scatter' not in rec.source
    # Stamps that jitter by more than their rounding still give the span rate, and say so.
    t[1::2] += 0.3 / fs_hz
    np.savetxt(path, np.column_stack([t * scale, np.sin(t)]), delimiter=',',
               fmt=['%.9f', '%.9g'], header=f'{name},accel', comments='')
    rec = sources.read_input(path)
    assert rec.fs_hz == pytest.approx(fs_hz, rel=1e-4) and 'scatter' in rec.source


def test_a_date_in_the_file_name_is_no_shaft_speed_and_a_name_speed_is_said(tmp_path):
    for name in ('2024_03_15_pump.npz', '2024-03-15_pump.npz', '20240315_pump.npz'):
        np.savez(tmp_path / name, signal=np.arange(100.0), fs_hz=1000.0)
        assert sources.read_input(tmp_path / name).shaft_hz is None, name
    cwru = tmp_path / '1797_OR@6_21_DE48.npz'
    np.savez(cwru, DE=np.arange(100.0))
    rec = sources.read_input(cwru)
    assert rec.shaft_hz == pytest.approx(1797 / 60.0)
    assert '1797 rpm assumed from its name' in rec.source
    savemat(tmp_path / '1797_x.mat', {'X1_DE_time': np.arange(50.0)[:, None]})
    assert 'rpm assumed' in sources.read_input(tmp_path / '1797_x.mat', fs_hz=1e3).source
    np.savez(cwru, DE=np.arange(100.0), shaft_hz=29.0)  # a stored speed wins, unsaid
    assert 'rpm' not in sources.read_input(cwru).source


def test_wav_cut_in_its_header_or_never_finalised_is_one_clear_error(tmp_path):
    from scipy.io import wavfile
    full = tmp_path / 'full.wav'
    wavfile.write(full, 8000, np.arange(-500, 500, dtype=np.int16))
    raw = full.read_bytes()
    cases = {'cut.wav': (raw[:30], 'cut inside its header'),
             'zero.wav': (raw[:4] + bytes(4) + raw[8:40] + bytes(4) + raw[44:], 'RIFF size'),
             'small.wav': (raw[:4] + (4).to_bytes(4, 'little') + raw[8:], 'no fmt chunk')}
    for name, (data, message) in cases.items():
        (tmp_path / name).write_bytes(data)
        with pytest.raises(InputFormatError, match=f'{name}: .*{message}'):
            sources.read_input(tmp_path / name)


def test_wav_8_bit_offset_cut_frames_and_the_channel_used_are_handled(tmp_path):
    from scipy.io import wavfile
    x = np.sin(np.arange(2000) * 0.3)
    path = tmp_path / 'u8.wav'
    wavfile.write(path, 8000, np.round(x * 100 + 128).astype(np.uint8))
    assert sources.read_input(path).signal == pytest.approx(np.round(x * 100) / 128.0)
    stereo = tmp_path / 's.wav'
    wavfile.write(stereo, 8000, (np.column_stack([x, -x]) * 1e4).astype(np.int16))
    rec = sources.read_input(stereo)
    assert 'channel 0 of 2 used; --channel chooses' in rec.source
    cut = tmp_path / 'cut.wav'
    cut.write_bytes(stereo.read_bytes()[:44 + 4 * 1000 + 2])  # 1000 frames and a half
    rec = sources.read_input(cut, channel='1')
    assert rec.signal.size == 1000 and 'whole frames kept' in rec.source
    assert rec.signal[1] == pytest.approx(-x[1] * 1e4 / 32768, abs=1e-3)


def _csv(tmp_path, text, name='r.csv', encoding='utf-8'):
    path = tmp_path / name
    path.write_bytes(text.encode(encoding))
    return path


@pytest.mark.parametrize('fmt', ['%.6f', '%.9f'])
def test_csv_time_column_with_a_hole_is_never_spliced(tmp_path, fmt):
    # A 0.1 s hole in 48 kHz stamps had read 47083 Hz over the whole column (a wrong fault
    # type on CWRU data): the longest stretch without a hole is read, at its own rate.
    fs_hz = 48000.0
    t = np.arange(20000) / fs_hz
    t[12000:] += 0.1
    x = np.random.default_rng(0).normal(size=t.size)
    path = tmp_path / 'hole.csv'
    np.savetxt(path, np.column_stack([t, x]), delimiter=',', fmt=[fmt, '%.9g'],
               header='time,accel', comments='')
    rec = sources.read_input(path)
    assert rec.fs_hz == pytest.approx(fs_hz, rel=1e-5)
    np.testing.assert_allclose(rec.signal, x[:12000], rtol=1e-8)
    assert '1 hole (up to 0.1 s)' in rec.source and 'samples 0-11999 of 20000' in rec.source
    # Stamps that only jitter (0.3 of a step) have no hole: the whole column, at its rate.
    t = np.sort(np.arange(20000) / fs_hz
                + np.random.default_rng(1).normal(scale=0.3 / fs_hz, size=20000))
    np.savetxt(path, np.column_stack([t, x]), delimiter=',', fmt=['%.9f', '%.9g'],
               header='time,accel', comments='')
    rec = sources.read_input(path)
    assert rec.signal.size == 20000 and 'hole (' not in rec.source and 'scatter' in rec.source
    assert rec.fs_hz == pytest.approx(fs_hz, rel=1e-4)


def test_csv_rows_wider_than_the_header_and_a_missing_channel_is_one_clear_error(tmp_path):
    path = _csv(tmp_path, 'time,a\n' + ''.join(f'{i / 1e3},{i % 7},{i % 5}\n' for i in range(20)))
    with pytest.raises(InputFormatError, match=r"channel = 'z': .*available columns: a, 2"):
        sources.read_input(path, channel='z')
    assert sources.read_input(path, channel='2').signal[3] == 3.0


@pytest.mark.parametrize('name, scale', [
    ('Time (msec)', 1e3), ('time_msec', 1e3), ('Time (milliseconds)', 1e3), ('t [ms]', 1e3),
    ('Time (usec)', 1e6), ('microseconds', 1e6), ('Time [\u00b5s]', 1e6), ('time_ns', 1e9),
    ('Time (s)', 1.0)])
def test_csv_time_column_units_are_read_from_its_name(tmp_path, name, scale):
    t = np.arange(200) / 8000.0
    path = tmp_path / 'r.csv'
    np.savetxt(path, np.column_stack([t * scale, np.sin(t)]), delimiter=',', fmt='%.9g',
               header=f'{name},accel', comments='', encoding='utf-8')
    rec = sources.read_input(path)
    assert rec.channel == 'accel' and rec.fs_hz == pytest.approx(8000.0)


@pytest.mark.parametrize('head', [',accel', 'sample,accel', 'index,accel'])
def test_csv_sample_index_column_is_no_time_axis(tmp_path, head):
    path = _csv(tmp_path, head + '\n' + ''.join(f'{i},{np.sin(i):.6f}\n' for i in range(100)))
    with pytest.raises(InputFormatError, match='no sample rate.*--fs'):
        sources.read_input(path)  # (it was taken as seconds: fs = 1 Hz)
    rec = sources.read_input(path, fs_hz=8000.0)
    assert rec.channel == 'accel' and rec.signal[2] == pytest.approx(np.sin(2))
    assert 'sample index, not a time axis' in rec.source


def test_csv_one_column_with_decimal_commas_is_read_as_one_column_and_said(tmp_path):
    x = np.round(np.sin(np.arange(100) * 0.1), 6)
    path = _csv(tmp_path, 'accel\n' + ''.join(f'{v:.6f}\n'.replace('.', ',') for v in x))
    rec = sources.read_input(path, fs_hz=1000.0)
    assert rec.signal == pytest.approx(x) and 'decimal commas' in rec.source


def test_csv_separators_bom_units_row_cut_line_and_text_columns(tmp_path):
    t, x = np.arange(100) / 1000.0, np.round(np.sin(np.arange(100) * 0.1), 6)
    rows = [f'{a:.4f},{b:.6f}' for a, b in zip(t, x)]
    cases = {
        'semi.csv': 'time;accel\n' + ''.join(r.replace(',', ';') + '\n' for r in rows),
        'semidec.csv': 'time;accel\n' + ''.join(
            r.replace(',', ';').replace('.', ',') + '\n' for r in rows),
        'tab.csv': 'time\taccel\n' + ''.join(r.replace(',', '\t') + '\n' for r in rows),
        'bom.csv': '\ufefftime,accel\n' + ''.join(r + '\n' for r in rows),
        'units.csv': 'time,accel\ns,g\n' + ''.join(r + '\n' for r in rows),
        'unitsms.csv': 'time,accel\nms,g\n' + ''.join(
            f'{a * 1e3:.1f},{b:.6f}\n' for a, b in zip(t, x)),
        'cut.csv': 'time,accel\n' + ''.join(r + '\n' for r in rows) + '0.1000,',
        'text.csv': 'time,accel,status\n' + ''.join(r + ',OK\n' for r in rows),
    }
    notes = {'semidec.csv': 'decimal commas', 'units.csv': 'units row',
             'cut.csv': 'cut last line', 'text.csv': 'status not read'}
    for name, text in cases.items():
        rec = sources.read_input(_csv(tmp_path, text, name), channel='accel')
        assert rec.fs_hz == pytest.approx(1000.0) and rec.signal == pytest.approx(x), name
        assert notes.get(name, '') in rec.source, (name, rec.source)
    # A headerless BOM file keeps its first sample.
    rec = sources.read_input(_csv(tmp_path, '\ufeff' + ''.join(f'{v}\n' for v in x)),
                             fs_hz=1000.0)
    assert rec.signal == pytest.approx(x)
    # An empty cell is refused naming its line and column; so is a text column chosen.
    text = 'time,accel\n' + ''.join(r + '\n' for r in rows[:50]) + '0.05,\n' + rows[51] + '\n'
    with pytest.raises(InputFormatError, match='line 52: empty cell in column accel'):
        sources.read_input(_csv(tmp_path, text))
    with pytest.raises(InputFormatError, match="channel = 'status': .*non-numeric cell 'OK'"):
        sources.read_input(tmp_path / 'text.csv', channel='status')


def test_csv_is_parsed_into_arrays_not_python_lists(tmp_path):
    import tracemalloc
    n = 200000
    path = tmp_path / 'big.csv'
    np.savetxt(path, np.column_stack([np.arange(n) / 5e4, np.sin(np.arange(n) * 0.01)]),
               delimiter=',', fmt=['%.8f', '%.7g'], header='time_s,accel', comments='')
    tracemalloc.start()
    try:
        rec = sources.read_input(path)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert rec.signal.size == n and rec.fs_hz == pytest.approx(5e4)
    assert peak < 5 * rec.signal.nbytes  # (Python lists took about 50 times the array)


def test_npz_and_mat_metadata_names_shapes_and_cwru_keys(tmp_path):
    x = np.arange(100.0)
    for key, value in (('fs_hz', np.array([2000.0])), ('fs_hz', np.array([[2000.0]])),
                       ('fs', 2000.0), ('Fs', 2000.0), ('sample_rate', 2000),
                       ('sampling_rate_hz', np.array([2000.0]))):
        np.savez(tmp_path / 'a.npz', signal=x, **{key: value})
        savemat(tmp_path / 'a.mat', {'vib': x[:, None], key: value})
        assert sources.read_input(tmp_path / 'a.npz').fs_hz == 2000.0, key
        assert sources.read_input(tmp_path / 'a.mat', channel='vib').fs_hz == 2000.0, key
    np.savez(tmp_path / 'i.npz', acc=np.arange(100, dtype=np.int16))
    with pytest.raises(InputFormatError, match='available channels: acc'):
        sources.read_input(tmp_path / 'i.npz')
    np.savez(tmp_path / 'k.npz', X238_DE_time=x[:, None], X238_FE_time=-x[:, None])
    for channel, sign in ((None, 1), ('DE', 1), ('fe', -1)):
        rec = sources.read_input(tmp_path / 'k.npz', channel=channel, fs_hz=12000.0)
        assert rec.signal[3] == 3 * sign
    np.savez(tmp_path / 'l.npz', DE=x, FE=-x)
    assert sources.read_input(tmp_path / 'l.npz', channel='fe').signal[3] == -3
    savemat(tmp_path / 'l.mat', {'Vib': x[:, None]})
    assert sources.read_input(tmp_path / 'l.mat', channel='vib', fs_hz=1e3).channel == 'Vib'


def test_mat_with_two_records_takes_the_chosen_records_speed(tmp_path):
    x = np.arange(100.0)[:, None]
    path = tmp_path / '99.mat'
    savemat(path, {'X098_DE_time': -x, 'X099_DE_time': x, 'X099RPM': np.array([[1772.0]])})
    rec = sources.read_input(path, fs_hz=12000.0)  # (the record the name holds)
    assert rec.channel == 'X099_DE_time' and rec.shaft_hz == pytest.approx(1772 / 60.0)
    assert 'records X098, X099' in rec.source
    other = sources.read_input(path, channel='X098_DE_time', fs_hz=12000.0)
    assert other.signal[3] == -3 and other.shaft_hz is None  # (not X099's speed)


@pytest.mark.parametrize('speed_key', ['rpm', 'shaft_rpm', 'X238RPM'])
def test_npz_speed_stored_in_rpm_as_a_mat_has_it(tmp_path, speed_key):
    # (It had been ignored: "shaft speed unknown", while the same arrays in a .mat read it.)
    path = tmp_path / 'a.npz'
    np.savez(path, X238_DE_time=np.arange(100.0), fs_hz=12000.0, **{speed_key: 1772.0})
    assert sources.read_input(path).shaft_hz == pytest.approx(1772 / 60.0)
    np.savez(path, X098_DE_time=-np.arange(100.0), X099_DE_time=np.arange(100.0),
             X099RPM=1772.0, fs_hz=12000.0)
    assert sources.read_input(path, channel='X098_DE_time').shaft_hz is None


def test_npz_speed_keys_are_the_documented_ones(tmp_path):
    path = tmp_path / 'b.npz'
    np.savez(path, DE=np.arange(100.0), fs_hz=12000.0, max_rpm=3600.0)
    assert sources.read_input(path).shaft_hz is None  # (no speed of this shaft)


@pytest.mark.parametrize('stored, read', [('G', 'g'), ('m/s2', 'm/s^2'), ('volts', 'other'),
                                          (None, None)])
def test_npz_units_are_read_as_the_chunk_convention_names_them(tmp_path, stored, read):
    path = tmp_path / 'u.npz'
    extra = {} if stored is None else {'units': stored}
    np.savez(path, signal=np.arange(100.0), fs_hz=1000.0, **extra)
    assert sources.read_input(path).units == read
    # A simulation saved before units were stored is in the simulator's m/s^2.
    np.savez(path, signal=np.arange(100.0), fs_hz=1000.0, truth_exit_times_s=np.ones(3))
    assert sources.read_input(path).units == 'm/s^2'


def test_mat_v73_is_one_clear_error(tmp_path):
    path = tmp_path / 'v73.mat'
    path.write_bytes(b'MATLAB 7.3 MAT-file, Platform: GLNXA64'.ljust(512, b' ')
                     + b'\x89HDF\r\n\x1a\n' + bytes(100))
    with pytest.raises(InputFormatError, match=r"v73.mat: a MATLAB v7.3 .*'-v7'"):
        sources.read_input(path, fs_hz=1e3)


def test_the_simulators_truth_arrays_are_not_offered_as_channels(tmp_path):
    from bearing_health.dynamics import simulate, SimulationParams
    from bearing_health.defect import OuterRaceDefect
    path = tmp_path / 'sim.npz'
    sources.write_recording(simulate(SimulationParams(defect=OuterRaceDefect.from_mm(2.0, 0.3)),
                                     0.05), path)
    with pytest.raises(InputFormatError, match=r'available channels: signal$'):
        sources.read_input(path, channel='XX')


def test_a_sensor_id_for_a_file_is_refused_not_ignored(tmp_path):
    path = tmp_path / 'a.npz'
    np.savez(path, signal=np.arange(100.0), fs_hz=1000.0)
    with pytest.raises(ParameterError, match='sensor_id = 7: only for a bag'):
        sources.read_input(path, sensor_id=7)
    with pytest.raises(ParameterError, match=r'\.db3 is no output format'):
        sources.check_output_path(tmp_path / 'x.db3')
