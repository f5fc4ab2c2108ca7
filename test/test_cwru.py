"""Real data: the CWRU bearing records in ../shared/data/cwru (skipped when absent)."""

import math
from pathlib import Path

from bearing_health import sources
from bearing_health.bearing import fault_frequencies, preset
from bearing_health.estimator import estimate_recording
import pytest

DATA = Path(__file__).resolve().parents[1].parent / 'shared' / 'data' / 'cwru'
RECORDS = {  # file: (rpm, fs_hz, fault)
    '1797_Normal.npz': (1797, 48000.0, 'none'),
    '1797_OR@6_7_DE48.npz': (1797, 48000.0, 'outer_race'),
    '1797_OR@6_21_DE48.npz': (1797, 48000.0, 'outer_race'),
    '1797_IR_7_DE48.npz': (1797, 48000.0, 'inner_race'),
    '1772_OR@6_7_DE12.npz': (1772, 12000.0, 'outer_race'),
    '1772_OR@6_21_DE12.npz': (1772, 12000.0, 'outer_race'),
    '1772_IR_7_DE12.npz': (1772, 12000.0, 'inner_race'),
}


def _read(name):
    """Return the record's drive-end recording, or skip when the data folder is absent."""
    if not DATA.is_dir():
        pytest.skip(f'CWRU data folder absent ({DATA})')
    return sources.read_input(DATA / name, channel='DE', fs_hz=RECORDS[name][1])


@pytest.fixture(scope='module')
def results():
    out = {}
    for name, (rpm, _, _) in RECORDS.items():
        # The whole record (about 10 s), as a user would run it.
        out[name] = estimate_recording(_read(name), bearing=preset('6205'), shaft_hz=rpm / 60.0,
                                       decide_aliasing=False)
    return out


def test_normal_record_is_ok(results):
    res = results['1797_Normal.npz']
    assert not res.fault_detected and res.fault_type == 'none' and res.level == 'OK'


@pytest.mark.parametrize('name', [n for n, v in RECORDS.items() if v[2] == 'outer_race'])
def test_outer_race_records(results, name):
    res = results[name]
    rpm = RECORDS[name][0]
    kinematic = fault_frequencies(preset('6205'), rpm / 60.0).bpfo_hz
    assert res.fault_detected and res.fault_type == 'outer_race'
    assert abs(res.bpfo_hz / kinematic - 1.0) < 0.01
    assert res.level in ('WARN', 'ERROR')


@pytest.mark.parametrize('name', [n for n, v in RECORDS.items() if v[2] == 'inner_race'])
def test_inner_race_records_are_not_outer_race(results, name):
    assert results[name].fault_type != 'outer_race'


def test_larger_pit_gives_larger_size_at_48_khz(results):
    small = results['1797_OR@6_7_DE48.npz']
    large = results['1797_OR@6_21_DE48.npz']
    assert large.defect_size_mm > small.defect_size_mm
    assert large.defect_size_mm_baseline > small.defect_size_mm_baseline


def test_12_khz_small_pit_is_refused_not_sized(results):
    # A 0.178 mm pit takes about one sample at 12 kHz: no confident size, and a reason.
    small = results['1772_OR@6_7_DE12.npz']
    assert small.fault_type == 'outer_race'
    assert math.isnan(small.defect_size_mm) or small.uncertainty_mm >= 0.5 * small.defect_size_mm
    assert 'size not estimated' in small.message or 'unreliable' in small.message


def test_first_three_seconds_agree_on_the_order(results):
    sizes = {}
    for name in ('1797_OR@6_7_DE48.npz', '1797_OR@6_21_DE48.npz'):
        sizes[name] = estimate_recording(_read(name), bearing=preset('6205'), shaft_hz=1797 / 60.0,
                                         max_analysis_s=3.0, decide_aliasing=False)
    assert (sizes['1797_OR@6_21_DE48.npz'].defect_size_mm
            > sizes['1797_OR@6_7_DE48.npz'].defect_size_mm)


@pytest.mark.parametrize('name', [n for n, (_, _, fault) in RECORDS.items() if fault != 'none'])
@pytest.mark.parametrize('speed_error', [-0.035, -0.02, 0.02, 0.04])
def test_a_given_speed_a_few_percent_off_names_no_wrong_fault(name, speed_error):
    # A nameplate speed on a loaded motor: the true comb 2-4 % off beats the weaker family
    # that falls within the tolerance (the 0.021 in record's 1.5 x BPFO line read inner race
    # at 2 % low). Either the right fault or "the speed looks wrong", never another fault.
    rpm, fs, fault = RECORDS[name]
    res = estimate_recording(_read(name), bearing=preset('6205'), max_analysis_s=3.0,
                             shaft_hz=rpm * (1.0 + speed_error) / 60.0, decide_aliasing=False)
    assert res.fault_type in (fault, 'none'), res.message
    if res.fault_type == 'none':
        assert res.level == 'WARN' and 'speed looks wrong' in res.message, res.message


def test_a_speed_ramp_over_the_record_is_said_not_ok():
    # The 0.021 in record warped so the shaft ramps 4 % over it (-2 % .. +2 % of the speed
    # given): every fault line smears, and it had read OK "no bearing fault signature".
    import numpy as np
    rpm, fs, _ = RECORDS['1797_OR@6_21_DE48.npz']
    x = _read('1797_OR@6_21_DE48.npz').signal
    t = np.arange(x.size) / fs
    reached = np.cumsum(1.0 + 0.04 * (t / t[-1] - 0.5)) / fs  # input time at each output time
    warped = np.interp(reached[:np.searchsorted(reached, t[-1])], t, x)
    from bearing_health.recording import Recording
    res = estimate_recording(Recording(warped, fs), bearing=preset('6205'),
                             shaft_hz=rpm / 60.0, decide_aliasing=False)
    assert res.level == 'WARN' and 'speed varies' in res.message, res.message


def test_a_sensor_that_cuts_off_the_impact_band_gives_no_burst_decision():
    # The 0.021 in record low-passed at 5 kHz (a sensor or mount that cuts off there): the
    # one-spacing burst band (6-21.6 kHz) holds no impacts, and a 2.8 'burst' of its residue
    # had called the 0.5 mm pit 19.5 mm, beyond one spacing.
    from scipy import signal as sps
    from bearing_health.recording import Recording
    rpm, fs, _ = RECORDS['1797_OR@6_21_DE48.npz']
    x = _read('1797_OR@6_21_DE48.npz').signal
    low = sps.sosfiltfilt(sps.butter(6, 5000.0, 'low', fs=fs, output='sos'), x)
    res = estimate_recording(Recording(low, fs), bearing=preset('6205'), shaft_hz=rpm / 60.0)
    assert res.fault_type == 'outer_race'
    assert res.extra['aliasing_evidence'].get('decided_by') != 'rest-window burst'
    assert not res.beyond_one_spacing, res.message


@pytest.mark.parametrize('name', [n for n, (_, _, fault) in RECORDS.items()
                                  if fault == 'outer_race'])
def test_half_the_speed_given_is_said_not_sized(name):
    # The 0.007 in record's 1.5 x BPFO line stands at 15.5 dB on the odd harmonics of the
    # comb at half speed (even ones 44 dB): it had read ERROR 16.95 mm.
    rpm, fs, _ = RECORDS[name]
    res = estimate_recording(_read(name), bearing=preset('6205'), shaft_hz=0.5 * rpm / 60.0,
                             decide_aliasing=False)
    assert res.fault_type == 'none' and res.level == 'WARN', res.message
    assert math.isnan(res.defect_size_mm) and 'speed' in res.message
