"""Reports: PNG/HTML files are valid and the figure data are the estimator's own numbers."""

import base64
import io
import json
from pathlib import Path
import re

from bearing_health import report, sources
from bearing_health.bearing import preset
from bearing_health.cli import main
from bearing_health.estimator import estimate_recording
import numpy as np
import pytest

DATA = Path(__file__).resolve().parents[1].parent / 'shared' / 'data' / 'cwru'
PNG_MAGIC = b'\x89PNG\r\n\x1a\n'
SHAFT_HZ = 1797 / 60.0


def _cwru(name):
    if not DATA.is_dir():
        pytest.skip(f'CWRU data folder absent ({DATA})')
    recording = sources.read_input(DATA / name, channel='DE', fs_hz=48000.0)
    estimate = estimate_recording(recording, bearing=preset('6205'), shaft_hz=SHAFT_HZ)
    data = report.build_report_data(recording, estimate, bearing=preset('6205'),
                                    shaft_hz=SHAFT_HZ)
    return recording, estimate, data


@pytest.fixture(scope='module')
def outer_race():
    return _cwru('1797_OR@6_21_DE48.npz')


@pytest.fixture(scope='module')
def healthy():
    return _cwru('1797_Normal.npz')


@pytest.fixture(scope='module')
def simulated():
    simulator = pytest.importorskip('bearing_health.dynamics.simulator')
    params = pytest.importorskip('bearing_health.dynamics.params')
    from bearing_health.defect import OuterRaceDefect
    recording = simulator.simulate(params.SimulationParams(
        defect=OuterRaceDefect.from_mm(2.0, 0.3), shaft_rpm=1800, radial_load_n=2000,
        snr_db=20, seed=1), 0.4)
    estimate = estimate_recording(recording)
    return recording, estimate, report.build_report_data(recording, estimate)


def decode_png(blob):
    import matplotlib.image
    assert blob[:8] == PNG_MAGIC
    image = matplotlib.image.imread(io.BytesIO(blob), format='png')
    assert image.ndim == 3 and image.shape[0] > 200 and image.shape[1] > 200
    assert float(np.ptp(image[..., :3])) > 0.5  # something is drawn, not a blank canvas
    return image


def test_png_report_is_a_valid_image(outer_race, tmp_path):
    path = report.write_report(outer_race[2], tmp_path / 'or.png')
    blob = path.read_bytes()
    decode_png(blob)
    assert len(blob) < 400_000


def test_html_report_embeds_every_panel(healthy, tmp_path):
    path = report.write_report(healthy[2], tmp_path / 'normal.html')
    text = path.read_text(encoding='utf-8')
    assert text.startswith('<!DOCTYPE html>') and '</html>' in text
    images = re.findall(r'src="data:image/png;base64,([A-Za-z0-9+/=]+)"', text)
    panels = [name for name, _ in report.PANELS if name != 'summary']
    assert len(images) == len(panels)
    for encoded in images:
        decode_png(base64.b64decode(encoded))
    assert 'no bearing fault signature' in text  # the estimate's message is in the table


def test_outer_race_figure_data_are_the_estimate(outer_race):
    recording, estimate, data = outer_race
    summary = estimate.to_dict()
    assert data['summary'] == summary
    assert summary['fault_type'] == 'outer_race' and summary['passes_used'] > 0
    # Harmonic comb at k x the BPFO the estimator located.
    harmonics = np.asarray(data['spectrum']['bpfo_harmonics_hz'])
    assert harmonics == pytest.approx(estimate.bpfo_hz * np.arange(1, harmonics.size + 1))
    assert data['spectrum']['matches_estimate']
    # Events: the estimator's passes, reproduced exactly (same count, same gap).
    proc = data['processed']
    assert proc['evidence_consistent']
    entries = np.asarray(proc['all_entry_times_s'])
    exits = np.asarray(proc['all_exit_times_s'])
    assert np.count_nonzero(np.isfinite(entries)) == estimate.passes_used
    assert exits.size == entries.size
    start, stop = proc['window_s']
    shown = np.asarray(proc['exit_times_s'])
    assert shown.size >= 1 and np.all((shown >= start) & (shown <= stop))
    assert set(shown.tolist()) <= set(exits.tolist())
    assert stop - start == pytest.approx(proc['n_passes'] / estimate.bpfo_hz, rel=1e-9)
    # Angles: per-pass values from those times, whose spread is the estimate's spread.
    angles = data['angles']
    per_pass = np.asarray(angles['entry_exit_angle_deg'])
    assert per_pass.size == estimate.passes_used
    assert angles['mean_deg'] == pytest.approx(estimate.entry_exit_angle_deg)
    to_deg = 360.0 * estimate.bpfo_hz / 9 * 1e-3  # ms of gap -> degrees of cage
    assert summary['gap_ms'] * to_deg == pytest.approx(estimate.entry_exit_angle_deg)
    mad = 1.4826 * np.median(np.abs(per_pass - np.median(per_pass)))
    assert angles['spread_deg'] == pytest.approx(mad, rel=1e-6)
    # Size panel: the estimate's numbers against one spacing of the 6205 raceway.
    size = data['size']
    assert size['defect_size_mm'] == pytest.approx(estimate.defect_size_mm)
    assert size['uncertainty_mm'] == pytest.approx(estimate.uncertainty_mm)
    assert size['defect_size_mm_baseline'] == pytest.approx(estimate.defect_size_mm_baseline)
    bearing = preset('6205')
    assert size['one_spacing_mm'] == pytest.approx(
        bearing.element_spacing_rad * bearing.outer_race_radius_m * 1e3)
    assert size['beyond_one_spacing'] is estimate.beyond_one_spacing
    # Stiffness drawn for the estimated length: the defect lowers the mean k_yy.
    curves = data['stiffness']['curves']
    assert data['stiffness']['defect_length_mm'] == pytest.approx(estimate.defect_size_mm)
    assert curves['estimated defect']['mean_k_yy_n_per_m'] < curves['intact']['mean_k_yy_n_per_m']
    assert data['truth'] is None


def test_healthy_record_has_no_events(healthy, tmp_path):
    _, estimate, data = healthy
    assert not estimate.fault_detected and data['summary']['level'] == 'OK'
    assert data['processed']['all_exit_times_s'] == []
    assert data['angles']['entry_exit_angle_deg'] == []
    assert data['size']['defect_size_mm'] is None
    assert list(data['stiffness']['curves']) == ['intact']
    # The kinematic comb is still marked so that its absence can be seen.
    assert data['spectrum']['bpfo_harmonics_hz'][0] == pytest.approx(estimate.bpfo_hz)
    decode_png(report.write_report(data, tmp_path / 'normal.png').read_bytes())


def test_simulated_report_shows_ground_truth(simulated, tmp_path):
    recording, estimate, data = simulated
    truth = data['truth']
    assert truth['defect_size_mm'] == pytest.approx(recording.defect.length_m * 1e3)
    assert len(truth['exit_times_s']) == len(recording.truth['exit_times_s'])
    assert data['meta']['simulated']
    decode_png(report.write_report(data, tmp_path / 'sim.png').read_bytes())
    # The HTML summary carries the truth beside the estimate too (it had no such column).
    text = report.write_report(data, tmp_path / 'sim.html').read_text()
    assert '<th>ground truth</th>' in text
    assert f'<th>defect_size_mm</th><td>{report._fmt(estimate.defect_size_mm)}</td>' \
        f'<td>{report._fmt(truth["defect_size_mm"])}</td>' in text


def test_an_undecided_spacing_is_not_drawn_as_shorter(simulated):
    # The panel said "shorter than one spacing" where the estimate said "undecided ...
    # within one spacing assumed".
    _, estimate, data = simulated
    size = dict(data['size'], one_spacing_decided=False, beyond_one_spacing=False)
    import matplotlib
    matplotlib.use('Agg')
    from matplotlib import pyplot
    figure, ax = pyplot.subplots()
    report._draw_spacing_ruler(ax, size, data.get('truth'))
    assert ax.get_title(loc='left').startswith('aliasing: undecided, within one spacing')
    pyplot.close(figure)


def test_an_estimate_read_back_as_its_dict_is_replayed_by_the_estimator(simulated):
    # A JSON dict carries no arrays: the estimate is made again (one pipeline, the same
    # speed and load) and matches the events the estimate itself had.
    recording, estimate, _ = simulated
    summary = json.loads(json.dumps(estimate.to_dict()))
    evidence = report.estimator_evidence(recording, summary)  # (its bearing from the dict)
    assert evidence['source'] == 'replayed' and evidence['consistent']
    np.testing.assert_allclose(evidence['exit_times_s'], estimate.evidence['exit_times_s'])
    summary['passes_used'] += 1  # an estimate the recording does not give
    assert not report.estimator_evidence(recording, summary)['consistent']


def test_minmax_decimation_keeps_the_extremes():
    rng = np.random.default_rng(0)
    x = rng.normal(size=100_000)
    x[12_345] = 50.0
    x[67_890] = -40.0
    t, v = report._minmax_decimate(np.arange(x.size) / 1e3, x, 2000)
    assert v.size <= 2000 and v.max() == 50.0 and v.min() == -40.0
    assert np.all(np.diff(t) >= 0)


def test_pass_window_holds_the_most_events():
    period = 0.01
    exits = np.array([0.003, 0.5, 0.51, 0.52, 0.53])
    start, stop = report._pass_window(exits - 0.001, exits, period, 4, 1.0)
    assert start <= 0.499 and stop >= 0.53 and stop - start == pytest.approx(0.04)


def test_report_cli_writes_png(tmp_path, capsys):
    if not DATA.is_dir():
        pytest.skip(f'CWRU data folder absent ({DATA})')
    out = tmp_path / 'r.png'
    assert main(['report', str(DATA / '1797_OR@6_7_DE48.npz'), '--out', str(out),
                 '--bearing', '6205', '--rpm', '1797', '--fs', '48000', '--channel', 'DE',
                 '--quiet']) == 0
    decode_png(out.read_bytes())
    assert str(out) in capsys.readouterr().out


@pytest.mark.parametrize('args, words', [
    (['missing.npz'], 'missing.npz'),
    (['{data}', '--out', '{tmp}/r.pdf'], 'unknown report format'),
    (['{data}', '--out', '{tmp}/nowhere/r.png'], 'does not exist'),
    (['{data}', '--channel', 'XX'], 'XX'),
    (['{data}', '--bearing', '9999'], 'bearing'),
])
def test_report_cli_bad_input_is_one_line(args, words, tmp_path, capsys):
    if not DATA.is_dir():
        pytest.skip(f'CWRU data folder absent ({DATA})')
    args = [a.format(data=DATA / '1797_Normal.npz', tmp=tmp_path) for a in args]
    if '--out' not in args:
        args += ['--out', str(tmp_path / 'r.html')]
    assert main(['report', *args, '--quiet']) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and 'error' in err and words in err
    assert not (tmp_path / 'r.html').exists()


def test_report_without_a_speed_draws_cleanly(tmp_path, capsys, recwarn):
    if not DATA.is_dir():
        pytest.skip(f'CWRU data folder absent ({DATA})')
    out = tmp_path / 'no_speed.png'
    recording = sources.read_input(DATA / '1797_OR@6_21_DE48.npz', channel='DE',
                                   fs_hz=48000.0)
    recording.shaft_hz = None  # (the file name gives 1797 rpm)
    path = tmp_path / 'no_speed.npz'
    recording.save_npz(path)
    assert main(['report', str(path), '--out', str(out), '--quiet']) == 0
    decode_png(out.read_bytes())
    assert 'shaft speed unknown' in capsys.readouterr().out
    assert not [w for w in recwarn if 'legend' in str(w.message)]
