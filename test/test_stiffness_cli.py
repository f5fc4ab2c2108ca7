"""`bearing-health stiffness`: JSON keys, plot, text output and one-line errors (issue 3)."""

import json
import subprocess
import sys

from bearing_health.cli import main
import numpy as np
import pytest

ISSUE_KEYS = {'cage_angle_deg', 'k_xx_n_per_m', 'k_xy_n_per_m', 'k_yy_n_per_m', 'inner_ring_x_m',
              'inner_ring_y_m', 'max_element_load_n', 'elements_in_defect',
              'mean_k_yy_n_per_m', 'element_spacing_deg'}
PER_ANGLE = ISSUE_KEYS - {'mean_k_yy_n_per_m', 'element_spacing_deg'}


def run_json(capsys, *args):
    assert main(['stiffness', *args, '--json']) == 0
    return json.loads(capsys.readouterr().out)


def test_json_has_the_issue_keys(capsys):
    result = run_json(capsys, '--bearing', '6205', '--load-n', '1000', '--cage-steps', '72')
    assert ISSUE_KEYS <= set(result)
    for key in PER_ANGLE:
        assert len(result[key]) == 72, key
    assert result['element_spacing_deg'] == pytest.approx(40.0)
    assert result['cage_angle_deg'][1] == pytest.approx(5.0)
    assert result['mean_k_yy_n_per_m'] == pytest.approx(np.mean(result['k_yy_n_per_m']))
    assert result['mean_k_yy_n_per_m'] == pytest.approx(1.08e8, rel=0.01)
    assert max(result['max_element_load_n']) * 9 / 1000 == pytest.approx(4.385, rel=0.005)
    assert set(result['elements_in_defect']) == {0}
    assert result['defect'] is None


def test_json_with_a_defect(capsys):
    intact = run_json(capsys, '--load-n', '1000', '--cage-steps', '90')
    result = run_json(capsys, '--bearing', '6205', '--load-n', '1000', '--clearance-um', '0',
                      '--defect-length-mm', '3', '--defect-depth-mm', '0.3',
                      '--defect-angle-deg', '0', '--roughness-um', '0', '--cage-steps', '90')
    assert set(result['elements_in_defect']) == {0, 1}
    assert min(result['k_yy_n_per_m']) < 0.75 * min(intact['k_yy_n_per_m'])
    assert result['mean_k_yy_n_per_m'] < intact['mean_k_yy_n_per_m']
    assert result['defect']['length_m'] == pytest.approx(3e-3)
    assert result['defect_span_deg'][1] - result['defect_span_deg'][0] == pytest.approx(
        3.0 / 23.49 * 180 / np.pi, rel=1e-3)


def test_clearance_option_lowers_the_stiffness(capsys):
    tight = run_json(capsys, '--load-n', '1000', '--cage-steps', '36')
    loose = run_json(capsys, '--load-n', '1000', '--cage-steps', '36', '--clearance-um', '20')
    assert loose['mean_k_yy_n_per_m'] < tight['mean_k_yy_n_per_m']
    assert max(loose['max_element_load_n']) > max(tight['max_element_load_n'])
    assert loose['radial_clearance_um'] == pytest.approx(20.0)


def test_roller_preset_and_plot(tmp_path, capsys):
    png = tmp_path / 'sub' / 'roller.png'
    args = ['stiffness', '--bearing', 'nu209', '--load-n', '5000', '--defect-length-mm', '3',
            '--cage-steps', '120', '--plot', str(png)]
    # A missing folder is refused before the work, as simulate and report refuse it.
    assert main(args) == 2 and 'does not exist' in capsys.readouterr().err
    assert not png.parent.exists()
    assert main(args[:-1] + [str(tmp_path / 'roller.txt')]) == 2
    png.parent.mkdir()
    assert main(args) == 0
    out = capsys.readouterr().out
    assert 'mean' in out and 'k_yy' in out and str(png) in out
    data = png.read_bytes()
    assert data[:8] == b'\x89PNG\r\n\x1a\n' and len(data) > 20000


def test_plot_with_json_keeps_stdout_pure_json(tmp_path, capsys):
    png = tmp_path / 'intact.png'
    assert main(['stiffness', '--load-n', '500', '--cage-steps', '20', '--json',
                 '--plot', str(png)]) == 0
    captured = capsys.readouterr()
    json.loads(captured.out)
    assert str(png) in captured.err and png.exists()


@pytest.mark.parametrize('args, field', [
    (['--load-n', '-1'], '--load-n: -1 must be > 0'),
    (['--load-n', '0'], '--load-n: 0 must be > 0'),  # (the range said >= 0, then 0 failed)
    (['--load-n', '1000', '--clearance-um', '-10'], '--clearance-um'),
    (['--load-n', '1000', '--defect-length-mm', '-3'], '--defect-length-mm: -3 must be > 0'),
    (['--load-n', '1000', '--defect-length-mm', '3', '--defect-depth-mm', '-0.3'],
     '--defect-depth-mm'),
    (['--load-n', '1000', '--defect-length-mm', '80'], 'length_m'),
    (['--load-n', '1000', '--defect-depth-mm', '0.3'], '--defect-length-mm'),
    # (a depth of 0, or an edge, without a length had been silently ignored)
    (['--load-n', '1000', '--defect-depth-mm', '0'], '--defect-depth-mm'),
    (['--load-n', '1000', '--exit-edge-deg', '45'], 'required when --exit-edge-deg'),
    (['--load-n', '1000', '--defect-length-mm', '3', '--entry-edge-deg', '0'],
     '--entry-edge-deg: 0 must be >= 5'),
    (['--load-n', '1000', '--cage-steps', '0'], '--cage-steps'),
])
def test_bad_input_is_one_line_naming_the_field(args, field, capsys):
    try:
        status = main(['stiffness', *args])
    except SystemExit as stop:      # argparse usage errors
        status = stop.code
    assert status == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1, lines
    assert field in lines[0]


def test_bad_input_from_the_shell_exits_2_without_traceback():
    done = subprocess.run([sys.executable, '-m', 'bearing_health.cli', 'stiffness', '--load-n',
                           '1000', '--defect-length-mm', '80'],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 2
    assert len(done.stderr.strip().splitlines()) == 1 and 'length_m' in done.stderr
