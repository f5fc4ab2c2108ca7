"""
The given shaft speed checked by the sidebands of the found fault line (detection.check_speed).

An inner-race line carries +-f_s sidebands, an outer-race line none that follow the defect
(Randall & Antoni 2011); at a wrong given speed an inner-race BPFI can sit on the BPFO of that
speed, and its sidebands then say which speed fits.
"""

import math
from pathlib import Path

from bearing_health import detection as det
from bearing_health import sources
from bearing_health.bearing import fault_frequencies, preset
from bearing_health.diagnostics import classify, DiagnosticThresholds, WARN
from bearing_health.estimator import estimate_recording
import numpy as np
import pytest

dynamics = pytest.importorskip('bearing_health.dynamics')

DATA = Path(__file__).resolve().parents[1].parent / 'shared' / 'data' / 'cwru'
OUTER_RACE_RECORDS = {  # file: (rpm, fs_hz)
    '1797_OR@6_7_DE48.npz': (1797, 48000.0),
    '1797_OR@6_21_DE48.npz': (1797, 48000.0),
    '1772_OR@6_7_DE12.npz': (1772, 12000.0),
    '1772_OR@6_21_DE12.npz': (1772, 12000.0),
}


def _cwru(name, fs_hz):
    if not DATA.is_dir():
        pytest.skip(f'CWRU data folder absent ({DATA})')
    return sources.read_input(DATA / name, channel='DE', fs_hz=fs_hz)


def _spectrum(lines, df_hz=0.25, top_hz=1000.0, seed=0):
    """Return a synthetic envelope spectrum: exponential noise plus lines {hz: amplitude}."""
    rng = np.random.default_rng(seed)
    freqs = np.arange(0.0, top_hz, df_hz)
    amp = rng.exponential(1.0, freqs.size)
    for f_hz, a in lines.items():
        amp[int(round(f_hz / df_hz))] += a
    return freqs, amp


def test_sideband_spacing_finds_the_modulation_and_not_an_unmodulated_line():
    line_hz, spacing_hz = 150.0, 27.5
    comb = {k * line_hz: 300.0 for k in (1, 2, 3)}
    sidebands = {k * line_hz + sign * spacing_hz: 60.0 for k in (1, 2, 3) for sign in (-1, 1)}
    freqs, amp = _spectrum({**comb, **sidebands})
    bare_freqs, bare_amp = _spectrum(comb)
    background = np.median(amp)
    rel_db = 20.0 * np.log10(amp / background)
    bare_db = 20.0 * np.log10(bare_amp / np.median(bare_amp))
    found_hz, height_db = det.sideband_spacing(freqs, rel_db, line_hz, 10.0, 60.0)
    # Resolved to the line window (+-1 bin) and the bin rounding.
    assert found_hz == pytest.approx(spacing_hz, abs=1.5 * 0.25)
    assert height_db > 20.0 * math.log10(60.0) - 3.0
    bare_hz, bare_height_db = det.sideband_spacing(bare_freqs, bare_db, line_hz, 10.0, 60.0)
    # Without sidebands the best spacing is noise: far below the modulated line's.
    assert bare_height_db < height_db - 20.0
    # The per-spacing heights peak at the spacing and are noise-level elsewhere.
    heights = det.sideband_heights_db(freqs, rel_db, line_hz, [spacing_hz, 20.0, 40.0], 3)
    assert heights[0] > heights[1] + 20.0 and heights[0] > heights[2] + 20.0


def test_check_speed_fires_on_an_inner_race_line_at_a_wrong_speed():
    # A 6205 inner-race comb at 30 Hz shaft with +-30 Hz sidebands; the given 45 Hz puts it on
    # BPFO (45 * 3.585 = 161.3 Hz vs 30 * 5.415 = 162.5 Hz).
    bearing = preset('6205')
    true = fault_frequencies(bearing, 30.0)
    lines = {k * true.bpfi_hz: 300.0 for k in (1, 2, 3, 4)}
    lines.update({k * true.bpfi_hz + s * 30.0: 60.0 for k in (1, 2, 3, 4) for s in (-1, 1)})
    freqs, amp = _spectrum(lines, df_hz=0.2)
    detection = det.detect_fault(freqs, amp, bearing, 45.0, speed_tolerance=0.015)
    assert detection.fault_type == det.OUTER_RACE
    check = det.check_speed(freqs, amp, bearing, 45.0, detection, 0.015)
    assert check is not None and check.fault_type == det.INNER_RACE
    assert check.shaft_hz == pytest.approx(30.0, rel=0.015)
    # The same comb without sidebands: nothing says the speed is wrong.
    bare = {f: a for f, a in lines.items() if any(abs(f - k * true.bpfi_hz) < 1e-9
                                                  for k in (1, 2, 3, 4))}
    freqs, amp = _spectrum(bare, df_hz=0.2)
    detection = det.detect_fault(freqs, amp, bearing, 45.0, speed_tolerance=0.015)
    assert det.check_speed(freqs, amp, bearing, 45.0, detection, 0.015) is None


def test_cwru_inner_race_at_a_wrong_speed_is_not_sized_as_outer_race():
    rec = _cwru('1797_IR_7_DE48.npz', 48000.0)
    res = estimate_recording(rec, bearing=preset('6205'), shaft_hz=45.0, decide_aliasing=False)
    assert res.fault_type != 'outer_race'
    assert math.isnan(res.defect_size_mm)
    assert res.level == 'WARN'
    assert '--rpm' in res.message and 'shaft_hz' in res.message
    check = res.extra['speed_check']
    assert check['fitting_fault_type'] == 'inner_race'
    # The sidebands point to the record's true speed (1797 rpm nominal, slip a few rpm).
    assert abs(check['fitting_rpm'] - 1797.0) < 0.015 * 1797.0
    assert f'{check["fitting_rpm"]:.0f} rpm' in res.message
    # On /diagnostics it is a warning, not a healthy bearing.
    level, _ = classify(res.to_dict(), DiagnosticThresholds())
    assert level == WARN


@pytest.mark.parametrize('name', sorted(OUTER_RACE_RECORDS))
def test_cwru_outer_race_at_its_speed_does_not_fire(name):
    rpm, fs_hz = OUTER_RACE_RECORDS[name]
    res = estimate_recording(_cwru(name, fs_hz), bearing=preset('6205'), shaft_hz=rpm / 60.0,
                             decide_aliasing=False)
    assert res.fault_type == 'outer_race' and res.fault_detected
    assert 'speed_check' not in res.extra and 'looks wrong' not in res.message
    if fs_hz == 48000.0:  # the 12 kHz small pit is refused a size (test_cwru)
        assert res.defect_size_mm > 0.0


@pytest.mark.parametrize('bearing, rpm, load_n, snr_db', [
    ('6205', 1797.0, 1000.0, 15.0),
    ('6205', 600.0, 5000.0, 5.0),
    ('nu209', 3000.0, 500.0, 25.0),
])
def test_simulated_outer_race_spall_does_not_fire(bearing, rpm, load_n, snr_db):
    params = dynamics.SimulationParams(bearing=preset(bearing), shaft_rpm=rpm,
                                       radial_load_n=load_n, snr_db=snr_db, seed=1)
    res = estimate_recording(dynamics.simulate(params, 1.0), decide_aliasing=False)
    assert res.fault_type == 'outer_race' and res.fault_detected
    assert 'speed_check' not in res.extra and 'looks wrong' not in res.message
    assert res.defect_size_mm > 0.0
