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
    assert 'assumed' not in sources.read_input(path, fs_hz=12000.0).source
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
    # No rate in the file or its name: refused at once, naming the option.
    with pytest.raises(InputFormatError, match='no sample rate.*--fs'):
        sources.read_input(path)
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
    with pytest.raises(InputFormatError, match='non-numeric'):
        sources.read_input(bad)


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
