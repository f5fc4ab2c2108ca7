"""Tests of bearing_health.estimator: end to end on synthetic signals and bad inputs."""

import json
import math

from bearing_health.bearing import cage_speed_rad_s, fault_frequencies, preset
from bearing_health.cli import main
from bearing_health.errors import ParameterError
from bearing_health.estimator import estimate_recording
from bearing_health.recording import Recording
from bearing_health.sources import write_recording
from estimator_synthetic import hertz_release_signal, spall_signal, textbook_signal
import numpy as np
import pytest

FS = 51200.0
SHAFT_HZ = 30.0
KEYS = ('fault_detected', 'fault_type', 'shaft_hz', 'bpfo_hz', 'detection_confidence',
        'defect_size_mm', 'defect_size_mm_baseline', 'uncertainty_mm', 'entry_exit_angle_deg',
        'defect_angle_deg', 'element_spacing_deg', 'beyond_one_spacing', 'passes_used', 'level',
        'message')


@pytest.fixture(scope='module')
def spall():
    bearing = preset('6205')
    bpfo = fault_frequencies(bearing, SHAFT_HZ).bpfo_hz
    x, _, _ = spall_signal(FS, 1.0, bpfo, 6e-4, 1.5e-4, snr_db=10.0, seed=7)
    return Recording(signal=x, fs_hz=FS, shaft_hz=SHAFT_HZ, load_n=2000.0, bearing=bearing)


def test_synthetic_spall_is_outer_race_with_baseline_from_gap(spall):
    res = estimate_recording(spall)
    data = res.to_dict()
    assert all(key in data for key in KEYS)
    json.dumps(data)
    assert res.fault_detected and res.fault_type == 'outer_race' and res.level in ('WARN',
                                                                                   'ERROR')
    speed = cage_speed_rad_s(spall.bearing, SHAFT_HZ) * spall.bearing.outer_race_radius_m
    # Entry marker = de-stress onset: the gap is 0.6 ms, read within the markers' stated
    # timing uncertainty (about 3 samples; measured +2.1 samples).
    tolerance_s = 3.0 / spall.fs_hz
    assert (speed * (0.6e-3 - tolerance_s) * 1e3 < res.defect_size_mm_baseline
            < speed * (0.6e-3 + tolerance_s) * 1e3)
    assert res.defect_size_mm > res.defect_size_mm_baseline
    assert 0 < res.uncertainty_mm < 0.5 * res.defect_size_mm
    assert res.passes_used > 80
    assert res.element_spacing_deg == pytest.approx(40.0)


def test_a_short_pivot_at_high_speed_is_no_exit_contact():
    # At 3583 rpm the de-stress pivot lasts 3 samples: almost a step, whose high-frequency
    # content opens the timing band's first arrival at the entry itself. It was read as the
    # exit (gap 3.6 of 17.9 samples, baseline 0.26 mm for 1.31 mm).
    bearing = preset('6205')
    fs, shaft_hz = 48000.0, 3583.0 / 60.0
    speed = cage_speed_rad_s(bearing, shaft_hz) * bearing.outer_race_radius_m
    gap_s = 17.9 / fs
    x, _, _ = spall_signal(fs, 1.0, fault_frequencies(bearing, shaft_hz).bpfo_hz, gap_s,
                           2.9 / fs, snr_db=16.5, seed=69, resonance_hz=15800.0,
                           low_mode_hz=2470.0)
    res = estimate_recording(Recording(signal=x, fs_hz=fs, shaft_hz=shaft_hz, load_n=2000.0,
                                       bearing=bearing), decide_aliasing=False)
    tolerance_mm = speed * 3.0 / fs * 1e3  # the markers' timing uncertainty, 3 samples
    assert res.defect_size_mm_baseline == pytest.approx(speed * gap_s * 1e3, abs=tolerance_mm)


@pytest.mark.parametrize('gap_s', [2e-4, 3e-4])
def test_a_textbook_short_gap_is_read_from_its_own_entry(gap_s):
    # The textbook exit response exp(-zeta w t) sin(w_d t) and the load's step back have a
    # net area, which the entry trace's zero-phase high-pass spread ahead of the exit as a
    # ramp of one sign: it was read as the de-stress, 40-63 samples early (2.8-3.9 mm at
    # ERROR for a 0.5 mm spall).
    bearing = preset('6205')
    fs = 51200.0
    for seed in (1, 2, 3):
        x, _, _ = textbook_signal(fs, 1.5, fault_frequencies(bearing, SHAFT_HZ).bpfo_hz,
                                  gap_s, entry_share=0.3, seed=seed)
        res = estimate_recording(Recording(signal=x, fs_hz=fs, shaft_hz=SHAFT_HZ,
                                           bearing=bearing), decide_aliasing=False)
        assert res.extra['gap_ms'] * 1e-3 == pytest.approx(gap_s, abs=5.0 / fs)


@pytest.mark.parametrize('resonance_hz', [3500.0, 5000.0])
def test_a_textbook_gap_on_a_resonance_inside_the_entry_band(resonance_hz):
    # One structural resonance at 3.5-5 kHz, inside the entry band: the exit's ringing there
    # has a net area whose echo through the entry trace's high-pass lays a shelf of the
    # hump's sign ahead of the exit; the hump's edges read on it put a 0.3 ms gap 22-31
    # samples long at 3.5 kHz (4-9 at 5 kHz). Read over the level before the hump, less the
    # exit's echo: within 2.4 samples.
    bearing = preset('6205')
    fs = 51200.0
    gap_s = 3e-4
    for seed in (1, 2, 3):
        x, _, _ = textbook_signal(fs, 1.5, fault_frequencies(bearing, SHAFT_HZ).bpfo_hz,
                                  gap_s, entry_share=0.3, seed=seed, resonance_hz=resonance_hz)
        res = estimate_recording(Recording(signal=x, fs_hz=fs, shaft_hz=SHAFT_HZ,
                                           bearing=bearing), decide_aliasing=False)
        assert res.extra['gap_ms'] * 1e-3 == pytest.approx(gap_s, abs=3.0 / fs)


def test_a_release_at_the_pivots_end_is_not_read_as_the_exit():
    # An outside generator's element leaves the entry corner at the pivot over its outer
    # contact's approach (0.117 ms at 3551 rpm and 4 kN), before the path model's pinched
    # release (0.19 ms): the Hertz curve's unbounded jerk there was read as the exit, a
    # 0.417 ms gap as 0.13 ms (-13.7 samples; 11 of 134 of its cases, -35 to -73 % sizes).
    fs = 48000.0
    for seed in (1, 2, 3):
        x, _, _ = hertz_release_signal(fs, 1.0, rise_s=2e-5, impact_share=0.3, seed=seed)
        res = estimate_recording(Recording(signal=x, fs_hz=fs, shaft_hz=3551.0 / 60.0,
                                           load_n=4000.0, bearing=preset('6205')),
                                 decide_aliasing=False)
        assert res.extra['gap_ms'] * 1e-3 == pytest.approx(4.17e-4, abs=3.0 / fs)


def test_exit_impulses_without_an_entry_are_not_sized():
    # No de-stress at all, only textbook exit impulses: their pre-echo through the high-pass
    # had been sized 3.4-4.5 mm at ERROR.
    bearing = preset('6205')
    fs = 51200.0
    for gap_s in (2e-4, 1e-3):
        x, _, _ = textbook_signal(fs, 1.5, fault_frequencies(bearing, SHAFT_HZ).bpfo_hz,
                                  gap_s, entry_share=0.0, restore=False, seed=1)
        res = estimate_recording(Recording(signal=x, fs_hz=fs, shaft_hz=SHAFT_HZ,
                                           bearing=bearing), decide_aliasing=False)
        assert res.fault_type == 'outer_race' and not np.isfinite(res.defect_size_mm)
        assert 'entry' in res.message and res.level == 'WARN'


def test_single_precision_samples_give_the_same_estimate(spall):
    # ROS messages and WAV files carry float32 samples: the same size, level and message.
    single = Recording(signal=spall.signal.astype(np.float32), fs_hz=FS, shaft_hz=SHAFT_HZ,
                       load_n=2000.0, bearing=spall.bearing)
    a, b = estimate_recording(spall), estimate_recording(single)
    assert b.defect_size_mm == pytest.approx(a.defect_size_mm, rel=1e-3)
    assert (b.level, b.fault_type, b.beyond_one_spacing) == (a.level, a.fault_type,
                                                             a.beyond_one_spacing)


def test_arguments_override_metadata(spall):
    light = estimate_recording(spall, load_n=500.0)
    heavy = estimate_recording(spall, load_n=5000.0)
    # The load sets the expected pivot, hence the event bands: the gap moves only a little.
    assert light.defect_size_mm_baseline == pytest.approx(heavy.defect_size_mm_baseline,
                                                          rel=0.1)
    assert heavy.defect_size_mm > light.defect_size_mm
    with pytest.raises(ParameterError):
        estimate_recording(spall, no_such_option=1)


@pytest.mark.parametrize('name, signal, fs, reason', [
    ('nan', np.r_[np.ones(5000), np.nan], FS, 'non-finite'),
    ('inf', np.r_[np.zeros(5000), np.inf, np.ones(10)], FS, 'non-finite'),
    ('constant', np.full(20000, 2.0), FS, 'constant'),
    ('short', np.random.default_rng(0).normal(size=2000), FS, 'ball passes'),
    ('low rate', np.random.default_rng(0).normal(size=20000), 1000.0, 'too low'),
    ('two channels', np.random.default_rng(0).normal(size=(20000, 2)), FS, 'one channel'),
    ('complex', np.exp(1j * np.arange(20000.0)), FS, 'real numbers'),
    ('overflowing', 1e300 * np.random.default_rng(0).normal(size=20000), FS, 'overflow'),
])
def test_bad_signals_give_a_reason_not_a_size(name, signal, fs, reason):
    res = estimate_recording(Recording(signal=signal, fs_hz=fs, shaft_hz=SHAFT_HZ))
    assert not res.fault_detected
    assert reason in res.message
    assert math.isnan(res.defect_size_mm)
    assert res.level == 'ERROR'


@pytest.mark.parametrize('speed_hz', [float('nan'), -5.0, 0.0])
def test_a_recordings_bad_speed_gives_a_reason_not_an_exception(speed_hz):
    x = np.random.default_rng(4).normal(size=20000)
    res = estimate_recording(Recording(signal=x, fs_hz=FS, shaft_hz=speed_hz))
    assert res.level == 'ERROR' and "recording's shaft speed" in res.message
    with pytest.raises(ParameterError, match='shaft_hz'):  # a bad argument is still refused
        estimate_recording(Recording(signal=x, fs_hz=FS), shaft_hz=speed_hz)


def test_a_fault_comb_off_the_given_speed_warns_of_the_speed_not_ok(spall):
    # The machine runs 3 % slower than the speed given (a nameplate speed under load): the
    # lines lie outside the slip tolerance, and silence would hide the fault.
    bearing = spall.bearing
    bpfo = fault_frequencies(bearing, SHAFT_HZ).bpfo_hz
    x, _, _ = spall_signal(FS, 1.0, 0.97 * bpfo, 6e-4, 1.5e-4, snr_db=10.0, seed=7)
    res = estimate_recording(Recording(signal=x, fs_hz=FS, shaft_hz=SHAFT_HZ, bearing=bearing))
    assert res.level == 'WARN' and 'speed looks wrong' in res.message
    assert not res.fault_detected and math.isnan(res.defect_size_mm)
    check = res.extra['speed_check']
    assert check['fitting_fault_type'] == 'outer_race'
    assert check['fitting_rpm'] == pytest.approx(0.97 * 60.0 * SHAFT_HZ, rel=0.005)
    quiet = estimate_recording(Recording(signal=x, fs_hz=FS, shaft_hz=SHAFT_HZ, bearing=bearing),
                               off_speed_tolerance=0.0)
    assert quiet.level == 'OK'  # without the second search it said nothing


def test_a_healthy_machine_with_a_rub_is_ok_not_a_speed_warning():
    # A rub once a turn: lines at every shaft order, which the +-5 % search would otherwise
    # slide a fault comb onto.
    rng = np.random.default_rng(8)
    n = int(2 * FS)
    t = np.arange(int(0.004 * FS)) / FS
    ring = np.exp(-t / 4e-4) * np.sin(2 * math.pi * 5000.0 * t)
    x = rng.normal(0, 0.2, n)
    for start in np.rint(np.arange(0.01, 1.99, 1.0 / SHAFT_HZ) * FS).astype(int):
        x[start:start + ring.size] += ring
    res = estimate_recording(Recording(signal=x, fs_hz=FS, shaft_hz=SHAFT_HZ,
                                       bearing=preset('6205')))
    assert res.level == 'OK' and 'speed looks wrong' not in res.message
    assert 'shaft-synchronous' in res.message


def test_a_plain_outer_race_fault_is_no_shaft_synchronous_comb():
    # Short records at 600-3600 rpm: the family bands leave 3-8 orders to count, whose median
    # scatters by 1-2 dB. Measured over the background alone, 6 of these 80 records (9 of
    # 200) showed a comb; over the quarter orders' null, 1 of 80 (2 of 200).
    bearing = preset('6205')
    fs, notes = 51200.0, []
    for seed in range(80):
        rng = np.random.default_rng(seed)
        shaft_hz = float(rng.uniform(600.0, 3600.0)) / 60.0
        period_s = 1.0 / fault_frequencies(bearing, shaft_hz).bpfo_hz
        n = int(0.5 * fs)
        t = np.arange(int(0.004 * fs)) / fs
        ring = np.exp(-t * 3000.0) * np.sin(2 * math.pi * 9000.0 * t)
        x = np.zeros(n)
        times = 0.002 + np.cumsum(period_s * (1 + 0.01 * rng.standard_normal(
            int(0.5 / period_s) + 2)))
        for start in np.rint(times * fs).astype(int):
            x[start:start + ring.size] += ring[:max(0, n - start)]
        x += rng.normal(0, 0.9 * np.std(x) * 10 ** (-rng.uniform(0.0, 15.0) / 20.0), n)
        res = estimate_recording(Recording(signal=x, fs_hz=fs, shaft_hz=shaft_hz,
                                           bearing=bearing, load_n=2000.0),
                                 size_events=False, decide_aliasing=False)
        if 'shaft-synchronous' in res.message:
            notes.append(seed)
    assert len(notes) <= 2, notes


def test_impacts_of_another_source_give_a_reason_not_an_exception():
    # An outer-race train and a rub as strong: the located impacts are no steady train, and
    # the window before them would be empty (it raised from the FFT before).
    bearing = preset('nu209')
    shaft_hz = 1797.0 / 60.0
    bpfo = 0.99 * fault_frequencies(bearing, shaft_hz).bpfo_hz
    rng = np.random.default_rng(2)
    fs, n = 48000.0, 48000
    t = np.arange(int(0.01 * fs)) / fs
    ring = np.exp(-800 * t) * np.sin(2 * math.pi * 3000 * t)
    rub = np.exp(-400 * t) * np.sin(2 * math.pi * 4200 * t)
    x = np.zeros(n)
    for ti in np.arange(0, 1.0, 1 / bpfo) + rng.normal(0, 0.01 / bpfo, int(np.ceil(bpfo))):
        i = int(ti * fs)
        if 0 <= i < n - ring.size:
            x[i:i + ring.size] += ring
    for ti in np.arange(0, 1.0, 1 / shaft_hz):
        i = int(ti * fs)
        if i < n - rub.size:
            x[i:i + rub.size] += rub
    x += rng.normal(0, math.sqrt(np.mean(x ** 2)), n)
    res = estimate_recording(Recording(signal=x, fs_hz=fs, shaft_hz=shaft_hz, bearing=bearing))
    assert res.fault_type == 'outer_race' and math.isnan(res.defect_size_mm)
    assert 'pass intervals scatter' in res.message


def test_clipped_spall_signal_is_refused(spall):
    x = np.clip(spall.signal, -0.2 * np.abs(spall.signal).max(), 0.2 * np.abs(spall.signal).max())
    res = estimate_recording(Recording(signal=x, fs_hz=FS, shaft_hz=SHAFT_HZ))
    assert not res.fault_detected and 'clipped' in res.message


@pytest.mark.parametrize('spikes', [1, 3, 10])
def test_glitch_samples_are_repaired_and_do_not_hide_the_fault(spall, spikes):
    # One sample at 30 x the signal's peak had owned the kurtogram and the envelope spectrum
    # ("no bearing fault signature", level OK).
    x = spall.signal.copy()
    at = np.linspace(1000, x.size - 1000, spikes).astype(int)
    x[at] = 30.0 * np.abs(spall.signal).max() * np.where(np.arange(spikes) % 2, -1.0, 1.0)
    res = estimate_recording(Recording(signal=x, fs_hz=FS, shaft_hz=SHAFT_HZ, load_n=2000.0,
                                       bearing=spall.bearing))
    clean = estimate_recording(spall)
    assert res.fault_type == 'outer_race' and f'{spikes} isolated one-sample spike' in res.message
    assert res.defect_size_mm == pytest.approx(clean.defect_size_mm, rel=0.02)


@pytest.mark.parametrize('factor, word', [(2.0, 'half'), (0.5, 'twice')])
def test_a_speed_given_wrong_by_two_is_flagged_not_sized(spall, factor, word):
    # Twice the speed puts BPFO on the true comb's second harmonic (its odd multiples of half
    # BPFO stand out); half of it, on a comb whose odd harmonics are missing. Both had been
    # sized (3.6 and 12.5 mm for a 2 mm spall).
    res = estimate_recording(spall, shaft_hz=factor * SHAFT_HZ)
    assert not res.fault_detected and res.level == 'WARN' and math.isnan(res.defect_size_mm)
    assert f'looks to turn at {word} that' in res.message
    assert res.extra['speed_check']['fitting_shaft_hz'] == pytest.approx(SHAFT_HZ)


def test_a_51_2_khz_record_read_at_48_khz_says_the_speed_looks_wrong(spall):
    # Every line 6.3 % low: outside the speed tolerance, inside the off-speed search.
    res = estimate_recording(Recording(signal=spall.signal, fs_hz=48000.0, shaft_hz=SHAFT_HZ,
                                       bearing=spall.bearing))
    assert not res.fault_detected and res.level == 'WARN'
    assert 'speed looks wrong' in res.message and 'sample rate (--fs)' in res.message


def test_a_sample_rate_given_half_is_flagged_and_the_true_one_is_not(spall):
    # Half the sample rate halves every frequency: the comb looks twice the speed's.
    halved = Recording(signal=spall.signal, fs_hz=0.5 * FS, shaft_hz=SHAFT_HZ, load_n=2000.0,
                       bearing=spall.bearing)
    assert 'looks to turn at half' in estimate_recording(halved).message
    right = estimate_recording(spall)
    assert right.fault_detected and 'looks to turn' not in right.message


def test_noise_is_no_fault():
    x = np.random.default_rng(3).normal(size=int(FS))
    res = estimate_recording(Recording(signal=x, fs_hz=FS, shaft_hz=SHAFT_HZ))
    assert not res.fault_detected and res.level == 'OK' and res.fault_type == 'none'


def test_cli_json_and_summary(tmp_path, spall, capsys):
    path = tmp_path / 'spall.npz'
    spall.save_npz(path)
    assert main(['estimate', str(path), '--json', '--load-n', '1500']) == 0
    data = json.loads(capsys.readouterr().out)
    assert data['fault_type'] == 'outer_race' and data['defect_size_mm'] > 0
    assert main(['estimate', str(path), '--rpm', '1800']) == 0
    assert 'defect size' in capsys.readouterr().out
    assert main(['estimate', str(tmp_path / 'nothing.npz')]) == 2
    assert 'no such file' in capsys.readouterr().err


def test_cli_takes_the_geometry_of_a_bearing_that_is_no_preset(tmp_path, spall, capsys):
    # The 6205's catalogue geometry given explicitly reads as the preset; another pitch
    # diameter changes the kinematics (a 5 % larger dm: BPFO 1.2 % up, within the speed
    # tolerance, so the fault is still found) and the sizes follow the geometry.
    path = tmp_path / 'spall.npz'
    Recording(signal=spall.signal, fs_hz=FS, shaft_hz=SHAFT_HZ, load_n=2000.0).save_npz(path)

    def run(*flags, source=path):
        assert main(['estimate', str(source), '--json', *flags]) == 0
        return json.loads(capsys.readouterr().out)
    geometry = ['--elements', '9', '--element-diameter-mm', str(0.3126 * 25.4),
                '--pitch-diameter-mm', str(1.537 * 25.4)]
    preset_run, custom = run('--bearing', '6205'), run(*geometry)
    assert custom['defect_size_mm'] == pytest.approx(preset_run['defect_size_mm'], rel=1e-9)
    assert custom['bpfo_hz'] == pytest.approx(preset_run['bpfo_hz'], rel=1e-9)
    other = run(*geometry[:4], '--pitch-diameter-mm', str(1.05 * 1.537 * 25.4))
    assert other['element_spacing_deg'] == pytest.approx(40.0)
    assert other['defect_size_mm'] != pytest.approx(preset_run['defect_size_mm'], rel=0.01)
    # Geometry without --bearing is laid over the file's bearing, not over the 6205 (a
    # clearance given for a roller bearing's file had made it a 9-ball 6205).
    roller = tmp_path / 'roller.csv'
    write_recording(Recording(signal=spall.signal, fs_hz=FS, shaft_hz=SHAFT_HZ, load_n=2000.0,
                              bearing=preset('nu209')), roller)
    assert run('--clearance-um', '10', source=roller)['element_spacing_deg'] == pytest.approx(
        360.0 / 14)


def test_within_spacing_size_longer_than_one_spacing_is_flagged():
    # A 7.5 ms gap at 1797 rpm spans ~37 deg of cage angle; corrected, the "within one spacing"
    # size exceeds the 6205's 40 deg spacing, which contradicts the within-one-spacing reading.
    bearing = preset('6205')
    bpfo = fault_frequencies(bearing, SHAFT_HZ).bpfo_hz
    x, _, _ = spall_signal(FS, 1.0, bpfo, 7.5e-3, 1.5e-4, snr_db=10.0, seed=7)
    res = estimate_recording(Recording(signal=x, fs_hz=FS, shaft_hz=SHAFT_HZ, load_n=2000.0,
                                       bearing=bearing))
    assert res.fault_type == 'outer_race' and not res.beyond_one_spacing
    assert res.defect_angle_deg > res.element_spacing_deg
    assert res.to_dict()['one_spacing_decided'] is False
    assert res.level == 'ERROR' and 'contradicted' in res.message


def test_cli_summary_says_when_within_one_spacing_is_only_assumed(tmp_path, capsys):
    bearing = preset('6205')
    bpfo = fault_frequencies(bearing, SHAFT_HZ).bpfo_hz
    x, _, _ = spall_signal(FS, 1.0, bpfo, 7.5e-3, 1.5e-4, snr_db=10.0, seed=7)
    path = tmp_path / 'long.npz'
    Recording(signal=x, fs_hz=FS, shaft_hz=SHAFT_HZ, load_n=2000.0, bearing=bearing).save_npz(
        path)
    assert main(['estimate', str(path)]) == 0
    out = capsys.readouterr().out
    assert 'assumed within one element spacing' in out


def test_unknown_speed_gives_the_comb_and_its_readings_not_a_guessed_fault(spall):
    unknown = Recording(signal=spall.signal, fs_hz=spall.fs_hz, load_n=2000.0,
                        bearing=spall.bearing)
    res = estimate_recording(unknown)
    assert not res.fault_detected and res.fault_type == 'none' and res.level == 'WARN'
    assert 'shaft speed unknown' in res.message and '--rpm' in res.message
    assert math.isnan(res.defect_size_mm)
    # The impact comb is the BPFO here: its outer-race reading is the true speed.
    readings = res.extra['speed_readings_rpm']
    assert readings['outer_race'] == pytest.approx(60.0 * SHAFT_HZ, rel=0.01)
    assert readings['inner_race'] < readings['ball'] < readings['outer_race']
    assert json.loads(json.dumps(res.to_dict()))['level'] == 'WARN'


def test_cli_summary_without_a_speed_says_so(tmp_path, spall, capsys):
    path = tmp_path / 'no_speed.npz'
    Recording(signal=spall.signal, fs_hz=spall.fs_hz).save_npz(path)
    assert main(['estimate', str(path)]) == 0
    out = capsys.readouterr().out
    assert 'shaft speed unknown' in out and 'nan' not in out
