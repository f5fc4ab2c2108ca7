"""The `bearing-health` command line: JSON output, help and one-line errors (exit 2)."""

import json
import subprocess
import sys

from bearing_health.cli import main
import numpy as np
import pytest


def run_cli(*args):
    return subprocess.run([sys.executable, '-m', 'bearing_health.cli', *args],
                          capture_output=True, text=True, timeout=120)


def test_frequencies_json(capsys):
    assert main(['frequencies', '--bearing', '6205', '--rpm', '1797', '--json']) == 0
    result = json.loads(capsys.readouterr().out)
    shaft = result['shaft_hz']
    assert shaft == pytest.approx(1797 / 60)
    assert result['bpfo_hz'] / shaft == pytest.approx(3.5848, rel=1e-3)
    assert result['bpfi_hz'] / shaft == pytest.approx(5.4152, rel=1e-3)
    assert result['ftf_hz'] / shaft == pytest.approx(0.3983, rel=1e-3)
    assert result['bsf_hz'] / shaft == pytest.approx(2.3567, rel=1e-3)
    assert result['element_spacing_deg'] == pytest.approx(40.0)
    assert set(result) == {'bearing', 'shaft_hz', 'bpfo_hz', 'bpfi_hz', 'bsf_hz', 'ftf_hz',
                           'element_spacing_deg'}


def test_explicit_geometry(capsys):
    assert main(['frequencies', '--elements', '9', '--element-diameter-mm', '7.94',
                 '--pitch-diameter-mm', '39.04', '--contact-angle-deg', '0', '--rpm', '60',
                 '--json']) == 0
    result = json.loads(capsys.readouterr().out)
    assert result['bpfo_hz'] == pytest.approx(3.5848, rel=1e-3)


@pytest.mark.parametrize('args, field', [
    (['--rpm', '0'], '--rpm'),
    (['--rpm', 'fast'], '--rpm'),
    (['--rpm', '100', '--elements', '0'], '--elements'),
    (['--rpm', '100', '--element-diameter-mm', '-2'], '--element-diameter-mm'),
    (['--rpm', '100', '--element-diameter-mm', '40'], 'element_diameter_m'),
    (['--rpm', '100', '--bearing', 'nope'], 'bearing'),
    # (a ball bearing has no roller length: it had been taken and ignored)
    (['--rpm', '100', '--roller-length-mm', '5'], 'roller_length_mm'),
])
def test_bad_input_is_one_line_exit_2(args, field):
    done = run_cli('frequencies', *args)
    assert done.returncode == 2
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1, done.stderr
    assert field in lines[0]
    assert 'Traceback' not in done.stderr


def test_a_simulation_too_long_to_hold_is_refused_at_once(tmp_path):
    # 1e5 s at 51.2 kHz is 5e9 samples: it had started, to need over 20 GB hours later.
    done = run_cli('simulate', '--duration-s', '1e5', '--out', str(tmp_path / 'x.npz'))
    assert done.returncode == 2 and 'duration_s' in done.stderr
    assert 'Traceback' not in done.stderr and not (tmp_path / 'x.npz').exists()


def test_help_mentions_units():
    done = run_cli('frequencies', '--help')
    assert done.returncode == 0
    for unit in ('rpm', 'mm', 'degrees', 'Hz'):
        assert unit in done.stdout
    assert run_cli('--help').returncode == 0


@pytest.mark.parametrize('make, args, field', [
    (None, ['simulate', '--duration-s', '1000', '--quiet', '--out', '{tmp}/missing/s.npz'],
     'does not exist'),
    ('empty.npz', ['estimate', '{tmp}/empty.npz'], 'empty.npz'),
    ('empty.mat', ['estimate', '{tmp}/empty.mat', '--fs', '12000'], 'empty.mat'),
])
def test_bad_files_are_one_line_exit_2(tmp_path, make, args, field):
    # The missing --out folder must be refused before a 1000 s simulation starts.
    if make:
        (tmp_path / make).write_bytes(b'')
    done = run_cli(*[a.format(tmp=tmp_path) for a in args])
    assert done.returncode == 2
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and field in lines[0], done.stderr


def test_simulated_healthy_and_faulty_bearings_read_as_such_with_the_default_sensor_floor(
        tmp_path, capsys):
    # simulate's default noise is the node's accelerometer floor: a healthy bearing (whose own
    # vibration is ~3e-3 m/s^2) must not read as a spall, the default 2 mm spall must.
    for name, extra, fault in (('healthy', ['--no-defect'], 'none'), ('spall', [], 'outer_race')):
        out = tmp_path / f'{name}.npz'
        assert main(['simulate', '--duration-s', '1', '--quiet', '--out', str(out)] + extra) == 0
        assert main(['estimate', str(out), '--json']) == 0
        result = json.loads(capsys.readouterr().out)
        assert result['fault_type'] == fault
        if fault == 'none':
            assert result['level'] == 'OK' and not result['fault_detected']
        else:
            assert abs(result['defect_size_mm'] - 2.0) < 0.2


def test_a_time_column_is_never_analysed_as_vibration(tmp_path, capsys):
    t = np.arange(4096) / 8000.0
    ramp = tmp_path / 'ramp.csv'
    np.savetxt(ramp, t, header='timestamp', comments='')
    assert main(['estimate', str(ramp)]) == 2
    assert 'time axis' in capsys.readouterr().err
    # A time column in ms beside the samples gives the rate and is not a channel.
    both = tmp_path / 'tx.csv'
    np.savetxt(both, np.column_stack([t * 1e3, np.sin(2e3 * t)]), delimiter=',',
               header='time_ms,accel', comments='')
    from bearing_health.sources import read_input
    rec = read_input(both)
    assert rec.channel == 'accel' and rec.fs_hz == pytest.approx(8000.0)
    assert main(['estimate', str(both), '--channel', 'time_ms']) == 2
    assert 'time' in capsys.readouterr().err
