"""Trend: defect size over time from /diagnostics bags and from a series of recordings."""

import io
from pathlib import Path

from bearing_health import bags, trend
from bearing_health.cli import main
from bearing_health.diagnostics import DiagnosticThresholds
import numpy as np
import pytest

DATA = Path(__file__).resolve().parents[1].parent / 'shared' / 'data' / 'cwru'
DIAGNOSTICS = 'diagnostic_msgs/msg/DiagnosticArray'


def write_diagnostics_bag(path, sizes, storage='mcap', period_s=60.0, name='est: de'):
    """Write a bag with one DiagnosticArray per size (None = empty value, as the node sends)."""
    ts = bags.typestore()
    types = ts.types
    writer = bags.open_writer(path, storage)
    connection = bags.add_topic(writer, '/diagnostics', DIAGNOSTICS)
    for i, size in enumerate(sizes):
        stamp = 1_700_000_000.0 + i * period_s
        level = 0 if size is None or size < 1 else (1 if size < 3 else 2)
        kv = types['diagnostic_msgs/msg/KeyValue']
        values = [kv(key='defect_size_mm', value='' if size is None else repr(size)),
                  kv(key='uncertainty_mm', value='0.1'),
                  kv(key='beyond_one_spacing', value='true' if i == len(sizes) - 1 else 'false')]
        statuses = [types['diagnostic_msgs/msg/DiagnosticStatus'](
            level=level, name=name, message='m', hardware_id='hw', values=values),
            types['diagnostic_msgs/msg/DiagnosticStatus'](  # a status without a size
                level=0, name='other: stream', message='', hardware_id='', values=[])]
        header = types['std_msgs/msg/Header'](
            stamp=types['builtin_interfaces/msg/Time'](sec=int(stamp), nanosec=0), frame_id='')
        message = types[DIAGNOSTICS](header=header, status=statuses)
        writer.write(connection, int(stamp * 1e9), ts.serialize_cdr(message, DIAGNOSTICS))
    writer.close()
    return path


@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
def test_bag_points_thresholds_and_png(storage, tmp_path):
    sizes = [None, 0.5, 0.8, 1.2, 2.0, 3.5]
    bag = write_diagnostics_bag(tmp_path / 'diag', sizes, storage)
    points = trend.read_diagnostics_bag(bag)
    assert [p['size_mm'] for p in points] == sizes
    assert [p['level'] for p in points] == ['OK', 'OK', 'OK', 'WARN', 'WARN', 'ERROR']
    assert [p['beyond_one_spacing'] for p in points] == [False] * 5 + [True]
    data = trend.build_trend_data(points, warn_size_mm=1.0, error_size_mm=3.0)
    series = data['series']['est: de']
    assert data['time_unit'] == 'min' and series['t'] == pytest.approx(np.arange(6))
    assert data['first_warn']['est: de'] == pytest.approx(3.0)
    assert data['first_error']['est: de'] == pytest.approx(5.0)
    blob = trend.trend_png_bytes(data)
    import matplotlib.image
    assert blob[:8] == b'\x89PNG\r\n\x1a\n'
    assert matplotlib.image.imread(io.BytesIO(blob), format='png').shape[0] > 200


def test_time_unit_follows_the_span():
    points = [{'time_s': t, 'name': 'a', 'size_mm': 1.0, 'uncertainty_mm': None,
               'level': 'OK', 'beyond_one_spacing': False} for t in (0.0, 86400.0 * 10)]
    data = trend.build_trend_data(points)
    assert data['time_unit'] == 'days' and data['series']['a']['t'] == [0.0, 10.0]


def test_trend_cli_on_a_bag(tmp_path, capsys):
    bag = write_diagnostics_bag(tmp_path / 'diag', [0.5, 1.5, 2.5])
    out = tmp_path / 'trend.png'
    assert main(['trend', str(bag), '--out', str(out), '--warn-size-mm', '2',
                 '--error-size-mm', '4', '--quiet']) == 0
    assert out.read_bytes()[:4] == b'\x89PNG'
    text = capsys.readouterr().out
    assert 'est: de: 3 points, last 2.50 mm' in text


def test_trend_over_cwru_files(tmp_path, capsys):
    if not DATA.is_dir():
        pytest.skip(f'CWRU data folder absent ({DATA})')
    files = [DATA / n for n in ('1797_Normal.npz', '1797_OR@6_7_DE48.npz',
                                '1797_OR@6_21_DE48.npz')]
    points = trend.collect_points(files, channel='DE', fs_hz=48000.0, shaft_hz=1797 / 60.0)
    assert [p['label'] for p in points] == [f.name for f in files]
    assert points[0]['size_mm'] is None and points[0]['level'] == 'OK'
    # The levels follow the thresholds given, as the node's do (they had been the estimator's
    # own, whatever the trend's thresholds).
    size = points[2]['size_mm']
    strict = trend.collect_points(files[2:], channel='DE', fs_hz=48000.0, shaft_hz=1797 / 60.0,
                                  thresholds=DiagnosticThresholds(0.5 * size, 0.9 * size))
    lenient = trend.collect_points(files[2:], channel='DE', fs_hz=48000.0, shaft_hz=1797 / 60.0,
                                   thresholds=DiagnosticThresholds(1.1 * size, 2.0 * size))
    assert strict[0]['level'] == 'ERROR' and lenient[0]['level'] == 'WARN'
    data = trend.build_trend_data(points)
    assert data['kind'] == 'files' and data['labels'] == [f.name for f in files]
    out = tmp_path / 'files.png'
    trend.render_trend_png(data, out)
    assert out.read_bytes()[:4] == b'\x89PNG'


@pytest.mark.parametrize('args, words', [
    (['{tmp}/nothing'], 'no such file'),
    (['{bag}', '--warn-size-mm', '3', '--error-size-mm', '2'], 'error_size_mm'),
    (['{bag}', '--out', '{tmp}/t.jpg'], '.png'),
    (['{bag}', '--topic', '/other'], 'DiagnosticArray topic named /other'),
])
def test_trend_cli_bad_input_is_one_line(args, words, tmp_path, capsys):
    bag = write_diagnostics_bag(tmp_path / 'diag', [0.5, 1.0])
    args = [a.format(tmp=tmp_path, bag=bag) for a in args]
    if '--out' not in args:
        args += ['--out', str(tmp_path / 't.png')]
    assert main(['trend', *args, '--quiet']) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and 'error' in err
    assert words in err


def test_mixing_bags_and_recordings_is_an_error(tmp_path):
    bag = write_diagnostics_bag(tmp_path / 'diag', [0.5])
    other = tmp_path / 'x.npz'
    np.savez(other, signal=np.zeros(10))
    with pytest.raises(trend.InputFormatError, match='not both'):
        trend.collect_points([bag, other])


def test_an_unreadable_file_among_recordings_is_skipped_and_said(tmp_path, capsys):
    # One bad file had stopped the trend after the earlier files were estimated.
    from bearing_health.sources import write_recording
    from bearing_health.recording import Recording
    good = tmp_path / 'a.npz'
    signal = np.random.default_rng(2).normal(size=25600)
    write_recording(Recording(signal, 25600.0, shaft_hz=30.0), good)
    notes = tmp_path / 'notes.txt'
    notes.write_text('pump 3, bearing changed in May\n')
    out = tmp_path / 't.png'
    assert main(['trend', str(good), str(notes), '--out', str(out), '--quiet']) == 0
    captured = capsys.readouterr()
    assert f'skipped {notes}' in captured.err and '1 points' in captured.out
    assert main(['trend', str(notes), '--out', str(out), '--quiet']) == 2
    assert 'no input could be read (1 skipped)' in capsys.readouterr().err
