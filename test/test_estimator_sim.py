"""
End-to-end accuracy of the size estimator on the dynamic simulator's signals (issue 7).

Short recordings (about 40 ball passes) are simulated once per session; the heavier grid is
marked slow. The simulator's ground truth is checked for physical sense first (physics.md B:
the entry-to-first-exit-contact angle is a large fraction of the defect angle).
"""

import itertools
import math

from bearing_health.bearing import cage_speed_rad_s, preset
from bearing_health.defect import OuterRaceDefect
from bearing_health.estimator import estimate_recording
from bearing_health.recording import Recording
import numpy as np
import pytest

dynamics = pytest.importorskip('bearing_health.dynamics')

SNR_DB = 15.0


def _simulate(length_mm, rpm, load_n, bearing='6205', snr_db=SNR_DB, seed=3):
    params = dynamics.SimulationParams(
        bearing=preset(bearing), defect=OuterRaceDefect.from_mm(length_mm, 0.3),
        shaft_rpm=rpm, radial_load_n=load_n, slip_fraction=0.01, snr_db=snr_db, seed=seed)
    passes_hz = rpm / 60.0 * 0.4 * preset(bearing).n_elements
    return dynamics.simulate(params, max(0.5, 40.0 / passes_hz))


@pytest.fixture(scope='module')
def cache():
    return {}


def _result(cache, *case, **kw):
    key = case + tuple(sorted(kw.items()))
    if key not in cache:
        rec = _simulate(*case, **kw)
        cache[key] = (rec, estimate_recording(rec, decide_aliasing=False))
    return cache[key]


@pytest.mark.parametrize('case', [(1.0, 1800, 500), (2.0, 1800, 2000), (4.0, 1200, 1000)])
def test_simulator_truth_is_physical(cache, case):
    rec, _ = _result(cache, *case)
    truth = rec.truth
    ok = np.isfinite(truth['exit_times_s'])
    assert ok.sum() >= 20
    theta_d = rec.defect.angle_rad(rec.bearing)
    fraction = np.median((truth['exit_angles_rad'] - truth['entry_angles_rad'])[ok]) / theta_d
    # Physics.md B: the finite element strikes the exit corner early, but not instantly.
    assert 0.3 < fraction < 1.0
    assert np.all(truth['exit_times_s'][ok] > truth['entry_times_s'][ok])


# (length mm, rpm, load N): measured +0.8 / +4.5 / -3.3 / -1.1 % at 15 dB SNR.
@pytest.mark.parametrize('case', [(2.0, 1800, 2000), (3.0, 3000, 5000), (4.0, 1200, 1000),
                                  (1.0, 1800, 500)])
def test_corrected_size_within_ten_percent(cache, case):
    _, res = _result(cache, *case)
    assert res.fault_detected and res.fault_type == 'outer_race'
    assert res.defect_size_mm == pytest.approx(case[0], rel=0.10)
    # The stated uncertainty covers the error (within two standard uncertainties).
    assert abs(res.defect_size_mm - case[0]) < 2.0 * res.uncertainty_mm
    # The baseline is biased low (physics.md B, F9) and the correction removes most of it.
    assert res.defect_size_mm_baseline < 0.85 * case[0]
    assert abs(res.defect_size_mm - case[0]) < abs(res.defect_size_mm_baseline - case[0])


def test_corrected_method_less_biased_across_speed(cache):
    corr, base = [], []
    for rpm in (600, 1500, 3000):
        _, res = _result(cache, 2.0, rpm, 2000)
        corr.append(res.defect_size_mm / 2.0 - 1.0)
        base.append(res.defect_size_mm_baseline / 2.0 - 1.0)
    # At every speed the corrected size is far less biased than the baseline (measured
    # -3.5/-2.5/+5.4 % vs -43/-41/-34 %). Its spread over speed (8.9 % here against the
    # baseline's 9.1 %) is asserted over the grid below (goal 3 %: unmet).
    assert np.all(np.abs(corr) < 0.5 * np.abs(base))
    assert np.max(np.abs(corr)) < 0.10
    assert np.mean(np.abs(corr)) < 0.25 * np.mean(np.abs(base))


def test_evidence_carries_the_detected_events(cache):
    rec, res = _result(cache, 2.0, 1800, 2000)
    ev = res.evidence
    assert ev['whitened'].shape == rec.signal.shape
    assert ev['exit_times_s'].size >= 20 and np.all(np.diff(ev['exit_times_s']) > 0)
    truth = rec.truth['exit_times_s']
    nearest = [np.min(np.abs(truth - t)) for t in ev['exit_times_s']]
    assert np.median(nearest) < 1e-4
    assert len(ev['impact_band_hz']) == 2 and res.extra['spectrum_band_hz'] is not None
    assert 'evidence' not in res.to_dict()


def test_cylindrical_roller_bearing(cache):
    rec, res = _result(cache, 3.0, 1000, 10000, bearing='nu209')
    assert res.fault_detected and res.fault_type == 'outer_race'
    # Measured -2.3 % (the issue asks 10 %).
    assert res.defect_size_mm == pytest.approx(3.0, rel=0.10)
    assert abs(res.defect_size_mm - 3.0) < 0.5 * abs(res.defect_size_mm_baseline - 3.0)


@pytest.mark.parametrize('depth_mm, rpm, load_n', [(0.3, 600, 2000), (0.2, 900, 2000)])
def test_a_floor_landing_gives_the_depth_and_the_three_event_size(depth_mm, rpm, load_n,
                                                                  monkeypatch):
    # A 6 mm spall shallower than the ball's drop: entry, landing on the floor, exit.
    params = dynamics.SimulationParams(
        bearing=preset('6205'), defect=OuterRaceDefect.from_mm(6.0, depth_mm), shaft_rpm=rpm,
        radial_load_n=load_n, slip_fraction=0.01, snr_db=SNR_DB, seed=3)
    rec = dynamics.simulate(params, 40.0 / (rpm / 60.0 * 0.4 * 9))
    landed = estimate_recording(rec, decide_aliasing=False)
    # Measured 0.30 and 0.20 mm deep, 6.02 and 5.19 mm long (deep path: +28 % at 0.3 mm).
    assert landed.extra['depth_mm_from_landing'] == pytest.approx(depth_mm, rel=0.15)
    assert 'landing on the spall floor' in landed.message
    assert landed.defect_size_mm == pytest.approx(6.0, rel=0.10)
    assert abs(landed.defect_size_mm - 6.0) < landed.uncertainty_mm * 2.0
    # A "landing" within the element's Hertz approach would not have unloaded it: ignored.
    from bearing_health import sizing
    monkeypatch.setattr(sizing, 'flight_drop_m', lambda *args, **kw: 1e-6)
    assert 'depth_mm_from_landing' not in estimate_recording(rec, decide_aliasing=False).extra
    monkeypatch.undo()
    # The same spall made deep: no landing, and the deep path sizes it.
    params = dynamics.SimulationParams(
        bearing=preset('6205'), defect=OuterRaceDefect.from_mm(6.0, 2.0), shaft_rpm=rpm,
        radial_load_n=load_n, slip_fraction=0.01, snr_db=SNR_DB, seed=3)
    deep = estimate_recording(dynamics.simulate(params, 40.0 / (rpm / 60.0 * 0.4 * 9)),
                              decide_aliasing=False)
    assert 'depth_mm_from_landing' not in deep.extra
    # Over seeds 3-12 at 600 rpm, 6 read within 1 % and 4 read -13 % (5.2 mm: the de-stress
    # onset's hump, 4.4-5.4 noise deviations, misses the broad check's 6, and the swing that
    # ends it is read), within two stated uncertainties (0.66 mm).
    assert deep.defect_size_mm == pytest.approx(6.0, rel=0.15)
    assert abs(deep.defect_size_mm - 6.0) < 2.0 * deep.uncertainty_mm


def test_an_entry_in_the_previous_exits_ring_down_is_refused_not_sized():
    # A 1 mm spall on the roller at 1800 rpm: the de-stress merges with the exit, and the
    # entry had been read in the previous pass's exit ring-down (19.3 +- 2.2 mm, ERROR).
    params = dynamics.SimulationParams(
        bearing=preset('nu209'), defect=OuterRaceDefect.from_mm(1.0, 0.3), shaft_rpm=1800,
        radial_load_n=2000, snr_db=SNR_DB, seed=1)
    res = estimate_recording(dynamics.simulate(params, 1.0), decide_aliasing=False)
    assert res.fault_detected and res.fault_type == 'outer_race'
    assert np.isnan(res.defect_size_mm) and 'ring-down' in res.message


def test_a_first_exit_touch_read_as_the_entry_is_refused_not_sized():
    # An 11.5 mm spall on the roller at 374 rpm and 419 N: the de-stress is weak, and the
    # exit's first touch, 2 ms before its burst, had been read as the entry (1.67 +- 0.11 mm).
    params = dynamics.SimulationParams(
        bearing=preset('nu209'), defect=OuterRaceDefect.from_mm(11.4769, 1.5935),
        shaft_rpm=373.9742, radial_load_n=418.7583, slip_fraction=0.0019, snr_db=26.0125,
        seed=13)
    res = estimate_recording(dynamics.simulate(params, 1.146), decide_aliasing=False)
    assert res.fault_detected and res.fault_type == 'outer_race'
    assert np.isnan(res.defect_size_mm) and 'impact' in res.message


@pytest.mark.parametrize('rpm, load_n', [(1800, 2000), (600, 500), (3000, 5000)])
def test_healthy_bearing_with_a_sensor_floor_is_ok(rpm, load_n):
    # A healthy bearing vibrates ~1e-3 m/s^2 (varying compliance); a real accelerometer adds
    # an absolute floor. Noise relative to that ripple (snr_db) would make the ripple itself
    # look like a fault to any whitening method, so the floor is absolute here.
    params = dynamics.SimulationParams(defect=None, shaft_rpm=rpm, radial_load_n=load_n,
                                       noise_rms_m_s2=0.5, seed=5)
    res = estimate_recording(dynamics.simulate(params, 1.0), decide_aliasing=False)
    assert not res.fault_detected, res.message
    assert res.fault_type == 'none' and res.level == 'OK'


def test_faulty_bearing_with_the_same_floor_is_found():
    params = dynamics.SimulationParams(defect=OuterRaceDefect.from_mm(1.0, 0.3),
                                       shaft_rpm=1800, radial_load_n=2000,
                                       noise_rms_m_s2=0.5, seed=5)
    res = estimate_recording(dynamics.simulate(params, 1.0), decide_aliasing=False)
    assert res.fault_detected and res.fault_type == 'outer_race'


def test_too_few_passes_is_refused():
    rec = _simulate(2.0, 600, 2000)
    n = int(0.15 * rec.fs_hz)  # ~5 passes
    short = type(rec)(signal=rec.signal[:n], fs_hz=rec.fs_hz, shaft_hz=rec.shaft_hz,
                      load_n=rec.load_n, bearing=rec.bearing)
    res = estimate_recording(short, decide_aliasing=False)
    assert not np.isfinite(res.defect_size_mm)
    assert 'passes' in res.message


@pytest.mark.slow
def test_grid_accuracy():
    speeds = (600, 1800, 3000)
    errors, base = {}, {}
    for length, rpm, load in itertools.product((1.0, 2.0, 3.0, 4.0), speeds, (500, 5000)):
        res = estimate_recording(_simulate(length, rpm, load, seed=5), decide_aliasing=False)
        errors.setdefault(rpm, []).append(res.defect_size_mm / length - 1.0)
        base.setdefault(rpm, []).append(res.defect_size_mm_baseline / length - 1.0)
    signed = np.array([errors[rpm] for rpm in speeds])
    signed_base = np.array([base[rpm] for rpm in speeds])
    absolute = np.abs(signed)
    assert np.all(np.isfinite(absolute))
    # Measured: MAE 3.1 %, every case within 10 % (worst 9.4 %; baseline MAE 39.7 %); bias
    # per speed -1.8/+0.1/+2.8 % against -43/-39/-37 % (spread 4.6 % vs 6.8 %). The margin
    # below the 10 % of the issue is kept for machine-to-machine differences of the
    # simulation; the other grids (BENCHMARKS.md) have cases beyond 10 %.
    assert np.mean(absolute) < 0.05
    assert np.mean(absolute < 0.10) >= 0.9
    assert np.max(absolute) < 0.15
    assert np.mean(absolute) < 0.15 * np.mean(np.abs(signed_base))
    assert np.ptp(signed.mean(axis=1)) < np.ptp(signed_base.mean(axis=1))


def test_an_undecided_spacing_says_so_and_gives_the_longer_size(cache):
    _, res = _result(cache, 2.0, 1800, 2000)
    out = res.to_dict()
    assert out['one_spacing_decided'] is False and out['beyond_one_spacing'] is False
    spacing_mm = 2 * np.pi * preset('6205').outer_race_radius_m / 9 * 1e3
    long_mm = out['defect_size_mm_corrected_long']
    # At least one spacing longer (its own path correction is larger: a longer free flight).
    assert long_mm > out['defect_size_mm'] + spacing_mm
    assert f'{long_mm:.2f} mm' in out['message']


@pytest.mark.slow
@pytest.mark.parametrize('structure', [{'fs_hz': 25600.0},
                                       {'resonator_stiffness_n_per_m': 2.53e9}],
                         ids=['sampled at 25.6 kHz', 'sensor resonance 8 kHz'])
def test_away_from_the_default_structure_no_confident_wrong_size(structure):
    # Sizes may drift there (the first light exit contact sinks into the noise, BENCHMARKS.md
    # robustness), but every stated uncertainty must still cover the error; under the soft
    # mount at 500 N the de-stress was once taken for the exit (3 mm read 0.64 mm, z 9.4).
    for length, rpm, load in ((2.0, 1800.0, 2000.0), (3.0, 3000.0, 500.0)):
        params = dynamics.SimulationParams(
            defect=OuterRaceDefect.from_mm(length, 0.3), shaft_rpm=rpm, radial_load_n=load,
            slip_fraction=0.01, snr_db=SNR_DB, seed=21, **structure)
        res = estimate_recording(dynamics.simulate(params, 40.0 / (rpm / 60.0 * 3.58)),
                                 decide_aliasing=False)
        assert res.fault_type == 'outer_race'
        if np.isfinite(res.defect_size_mm):
            assert abs(res.defect_size_mm - length) < 2.5 * res.uncertainty_mm, (length, rpm)
            assert abs(res.defect_size_mm / length - 1.0) < 0.3, (length, rpm)


@pytest.mark.parametrize('seed', [1, 3])
def test_a_spall_longer_than_one_spacing_is_sized_unaliased(seed):
    # 60 deg on the 6205 (1.5 spacings, 24.6 mm): the entry before each exit is the next
    # element's, which keeps time with the next exit (each element's own slip jitter,
    # physics.md A4); the element lands on the floor of a spall that long (depth not given).
    bearing = preset('6205')
    length_m = np.radians(60.0) * bearing.outer_race_radius_m
    params = dynamics.SimulationParams(
        bearing=bearing, defect=OuterRaceDefect(length_m=length_m, depth_m=0.8e-3),
        shaft_rpm=2400.0, radial_load_n=1000.0, slip_fraction=0.015, snr_db=20.0, seed=seed)
    est = estimate_recording(dynamics.simulate(params, 0.3))
    assert est.beyond_one_spacing, est.message
    assert est.extra['aliasing_evidence']['decided_by'] == 'element jitter'
    assert est.defect_size_mm == pytest.approx(length_m * 1e3, rel=0.1)
    assert abs(est.defect_size_mm - length_m * 1e3) < 2.0 * est.uncertainty_mm
    assert est.level == 'ERROR'


@pytest.mark.parametrize('rpm, load_n', [(1800.0, 500.0), (1200.0, 500.0)])
def test_a_long_spalls_entry_seen_only_on_the_next_exit_is_timed(rpm, load_n):
    # 20 mm (1.2 spacings): no entry stands out aligned on the own exit (the next element's
    # entry is smeared there by two elements' jitter); aligned on the next exit one does, and
    # that window coheres better, short of the vote's margins. It was not sized; now the
    # aliased gap is timed, and its reading as a longer spall is the true length.
    rec = _simulate(20.0, rpm, load_n, seed=1)
    res = estimate_recording(rec)
    assert np.isfinite(res.defect_size_mm), res.message
    entries, exits = (np.sort(rec.truth[k]) for k in ('entry_times_s', 'exit_times_s'))
    true_gap_s = np.median(exits[1:] - entries[np.searchsorted(entries, exits[1:]) - 1])
    true_gap_deg = np.degrees(true_gap_s * cage_speed_rad_s(preset('6205'), rpm / 60.0))
    assert res.entry_exit_angle_deg == pytest.approx(true_gap_deg, rel=0.1)
    out = res.to_dict()
    longer_mm = (out['defect_size_mm'] if out['beyond_one_spacing']
                 else out['defect_size_mm_corrected_long'])
    assert longer_mm == pytest.approx(20.0, rel=0.05), res.message
    assert res.level == 'ERROR'  # (either reading is a large spall)


def test_the_rest_window_burst_is_not_read_on_a_few_passes():
    # 0.3 s at 600 rpm: 10 passes of a 2 mm spall. The rest-window burst had read 'beyond'
    # (19.1 mm at 0.75) on them, and 'shorter' on the record's full 35.
    params = dynamics.SimulationParams(defect=OuterRaceDefect.from_mm(2.0, 0.3), shaft_rpm=600.0,
                                       radial_load_n=2000.0, snr_db=SNR_DB, seed=0)
    res = estimate_recording(dynamics.simulate(params, 0.3))
    assert res.beyond_one_spacing is False and res.defect_size_mm == pytest.approx(2.0, rel=0.1)
    assert math.isnan(res.extra['aliasing_evidence']['rest_burst_ratio'])


def test_a_speed_that_varies_over_the_record_is_said_not_ok():
    # 1800 -> 1872 rpm over 1 s smears every line of the whole record's envelope spectrum: a
    # 2 mm spall had read "no bearing fault signature", OK. Its stretches still show the comb.
    def ramp(defect_mm, top_rpm):
        sim = dynamics.Simulator(dynamics.SimulationParams(
            defect=OuterRaceDefect.from_mm(defect_mm, 0.3) if defect_mm else None,
            shaft_rpm=1800.0, radial_load_n=2000.0, noise_rms_m_s2=0.05, seed=0))
        pieces = []
        for step in range(20):
            sim.update(shaft_rpm=1800.0 + (top_rpm - 1800.0) * step / 19)
            pieces.append(sim.next_chunk(2560).signal)
        return Recording(signal=np.concatenate(pieces), fs_hz=51200.0,
                         shaft_hz=0.5 * (1800.0 + top_rpm) / 60.0, load_n=2000.0)
    res = estimate_recording(ramp(2.0, 1872.0))
    assert res.level == 'WARN' and not res.fault_detected and math.isnan(res.defect_size_mm)
    assert 'the speed varies over the record' in res.message
    rpms = [r for r in res.extra['speed_check']['stretch_rpm'] if r is not None]
    # (rising, as the ramp; a percent under the stretch's mean speed: the elements' slip)
    assert len(rpms) >= 2 and rpms == sorted(rpms) and 1770.0 < min(rpms) < max(rpms) < 1875.0
    # A healthy bearing on the same ramp stays OK; a steadier one is sized as before.
    assert estimate_recording(ramp(0.0, 1872.0)).level == 'OK'
    assert estimate_recording(ramp(2.0, 1836.0)).defect_size_mm == pytest.approx(2.0, rel=0.1)


def test_a_longer_record_reads_the_same_size():
    # 2 mm at 3000 rpm and 500 N: with 357 passes instead of 178 the ensemble's noise falls
    # and a bump 7 samples ahead of the first exit touch (the touch's and the bounce's band
    # sidelobes adding in amplitude) crossed the onset level: the exit read 0.11 ms early,
    # 1.41 mm. More passes must not move the size.
    def size(duration_s):
        params = dynamics.SimulationParams(defect=OuterRaceDefect.from_mm(2.0, 0.3),
                                           shaft_rpm=3000.0, radial_load_n=500.0,
                                           slip_fraction=0.01, snr_db=SNR_DB, seed=1)
        res = estimate_recording(dynamics.simulate(params, duration_s), decide_aliasing=False)
        return res.defect_size_mm

    short, long_ = size(1.0), size(2.0)
    assert long_ == pytest.approx(short, rel=0.03)
    assert long_ == pytest.approx(2.0, rel=0.05)
