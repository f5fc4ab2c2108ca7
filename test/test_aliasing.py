"""One-spacing aliasing decision on simulated signals (physics.md D5, F12; issue 7)."""

import math

from bearing_health import aliasing as aliasing_module
from bearing_health.aliasing import (_band_sos, _burst_rise, _checked_lp_vote,
                                     _combine_readings, _exit_climb_s,
                                     _filtfilt, _low_band, _orders_disagree, _range_vote,
                                     _same_mode,
                                     _short_window_cycle_limit,
                                     AliasingDecision, AliasingOptions, decide_aliasing,
                                     MIN_LONG_SHORT_SHIFT, MODE_AGREEMENT, OWN_SHORTER_CYCLES,
                                     predicted_frequency_ratios, Vote)
from bearing_health.bearing import cage_speed_rad_s, preset
from bearing_health.defect import OuterRaceDefect
from bearing_health.dynamics import simulate, SimulationParams
from bearing_health.element_jitter import EntryAlignment
from bearing_health.errors import ParameterError
import numpy as np
import pytest
from scipy import signal as sps

B6205 = preset('6205')
SPACING = B6205.element_spacing_rad


def _defect(bearing, length_deg, depth_mm=0.5):
    return OuterRaceDefect(length_m=math.radians(length_deg) * bearing.outer_race_radius_m,
                           depth_m=depth_mm * 1e-3)


def _pairs(truth):
    """Detected-style (entry, next exit) pairs from the simulator truth, seconds."""
    entries = np.sort(truth['entry_times_s'])
    exits = np.sort(truth['exit_times_s'])
    rows = []
    for t in entries:
        j = np.searchsorted(exits, t)
        if j < exits.size:
            rows.append((t, exits[j]))
    return np.array(rows)


class Case:
    """One simulated recording with what the estimator would hand over."""

    def __init__(self, bearing, length_deg, rpm, load_n, passes=45, snr_db=20.0, seed=1,
                 **structure):
        defect = None if length_deg is None else _defect(bearing, length_deg)
        params = SimulationParams(bearing=bearing, defect=defect, shaft_rpm=rpm,
                                  radial_load_n=load_n, slip_fraction=0.01, snr_db=snr_db,
                                  seed=seed, **structure)
        bpfo = rpm / 60.0 * 0.5 * (1 - bearing.diameter_ratio) * bearing.n_elements
        self.recording = simulate(params, max(0.3, passes / bpfo))
        self.bearing, self.rpm, self.load_n, self.length_deg = bearing, rpm, load_n, length_deg
        if defect is not None:
            rows = _pairs(self.recording.truth)
            omega_c = cage_speed_rad_s(bearing, rpm / 60.0)
            self.gap_rad = float(np.median(rows[:, 1] - rows[:, 0])) * omega_c

    def decide(self, events=True, **options):
        rec = self.recording
        kwargs = {}
        if events:
            kwargs = {'exit_times_s': rec.truth['exit_times_s'],
                      'entry_times_s': rec.truth['entry_times_s']}
        return decide_aliasing(rec.signal, rec.fs_hz, self.bearing, self.rpm / 60.0,
                               self.load_n, self.gap_rad, **kwargs, **options)


@pytest.fixture(scope='module')
def cases():
    # An aliased pair with identical timing: 20 deg and 20 + 40 = 60 deg on the 6205.
    return {name: Case(B6205, deg, 1200.0, 1000.0)
            for name, deg in (('short', 20.0), ('long', 60.0))}


@pytest.fixture(scope='module')
def healthy():
    return Case(B6205, None, 1200.0, 1000.0)


def test_the_aliased_pair_has_the_same_timing(cases):
    # physics.md D5: the entry -> next-exit gap reads theta_d mod phi for both.
    assert cases['short'].gap_rad == pytest.approx(cases['long'].gap_rad, abs=math.radians(2.5))
    assert 0.0 < cases['short'].gap_rad < SPACING


def test_predicted_ratios_follow_physics_d4():
    # physics.md D4, 6205 at 1 kN: one element out 1.08e8 -> 6.9e7 N/m (ratio of the mode
    # frequencies sqrt(6.9 / 10.8) = 0.80); two out from one, ~7.3e7 -> 3.3e7 (0.67).
    short, long_, states = predicted_frequency_ratios(B6205, 1000.0, math.radians(10.0))
    assert short == pytest.approx(math.sqrt(6.9e7 / 1.08e8), rel=0.03)
    assert long_ == pytest.approx(math.sqrt(3.3e7 / 7.3e7), rel=0.04)
    assert states['k_rest_short_n_per_m'] == pytest.approx(1.08e8, rel=0.02)
    assert states['k_gap_long_n_per_m'] < states['k_gap_short_n_per_m']


def test_short_spall_is_not_flagged(cases):
    decision = cases['short'].decide()
    assert isinstance(decision, AliasingDecision)
    assert decision.beyond_one_spacing is False, decision.reason
    assert decision.confidence >= 0.75
    ev = decision.evidence
    # The measured ratio sits near the short prediction, well above the long one.
    assert abs(math.log(ev['freq_ratio_measured'] / ev['freq_ratio_short'])) < abs(
        math.log(ev['freq_ratio_measured'] / ev['freq_ratio_long']))


def test_long_spall_is_flagged(cases):
    decision = cases['long'].decide()
    assert decision.beyond_one_spacing is True, decision.reason
    assert decision.confidence >= 0.75
    assert decision.evidence['freq_ratio_measured'] < decision.evidence['freq_ratio_short']


@pytest.mark.parametrize('name, expected', [('short', False), ('long', True)])
def test_own_synchronisation_without_event_times(cases, name, expected):
    decision = cases[name].decide(events=False)
    assert decision.evidence['events'] == 'located here'
    assert decision.beyond_one_spacing is expected, decision.reason


# A different machine: a stiff heavy housing, the sensor on the housing and a lower sensor
# resonance. Nothing in the decision is fitted to the simulator's structure, so the aliased
# pair must still be told apart.
OTHER_MACHINE = {'pedestal_mass_kg': 10.0, 'pedestal_stiffness_n_per_m': 2e8,
                 'measurement_point': 'pedestal', 'resonator_stiffness_n_per_m': 2e9}


@pytest.mark.parametrize('length_deg, expected', [(20.0, False), (60.0, True)])
def test_decision_does_not_depend_on_the_structure(length_deg, expected):
    case = Case(B6205, length_deg, 1200.0, 1000.0, seed=2, **OTHER_MACHINE)
    decision = case.decide()
    assert decision.beyond_one_spacing is expected, decision.reason


def test_healthy_bearing_is_not_flagged(healthy):
    rec = healthy.recording
    decision = decide_aliasing(rec.signal, rec.fs_hz, B6205, healthy.rpm / 60.0,
                               healthy.load_n, math.radians(20.0))
    assert decision.beyond_one_spacing is not True, decision.reason


@pytest.mark.parametrize('fs_hz', [12000.0, 48000.0])
def test_noise_is_never_called_beyond(fs_hz):
    # White noise with a made-up event train: its AR poles exist in both windows alike, so no
    # shifted shaft mode may be reported; without events there is no impact train at all.
    x = np.random.default_rng(7).normal(size=int(fs_hz))
    exits = np.arange(0.01, 0.95, 1.0 / 107.3)
    given = decide_aliasing(x, fs_hz, B6205, 29.95, 1000.0, 0.3, exit_times_s=exits)
    assert given.beyond_one_spacing is None, given.reason
    own = decide_aliasing(x, fs_hz, B6205, 29.95, 1000.0, 0.3)
    assert own.beyond_one_spacing is None, own.reason


def test_evidence_is_plain(cases):
    decision = cases['long'].decide()
    for key, value in decision.evidence.items():
        assert isinstance(key, str)
        assert isinstance(value, (float, str)), (key, value)
    assert set(decision.to_dict()) == {'beyond_one_spacing', 'confidence', 'evidence', 'reason'}


def test_too_short_windows_are_undetermined(cases):
    # Asking for more periods of the mode than the gap holds, for linear prediction and for
    # the fixed-mode fit alike, must give None, not a guess (the one-sided burst switched off).
    decision = cases['long'].decide(min_cycles=19.0, max_cycles=40.0, min_short_cycles=19.0,
                                    burst_threshold=1e6, element_jitter=False)
    assert decision.beyond_one_spacing is None
    assert 'too short' in decision.reason


@pytest.mark.parametrize('length_deg, rpm, load_n, expected', [
    (10.0, 1800.0, 2000.0, False), (60.0, 3000.0, 1000.0, True)])
def test_short_windows_are_decided_by_the_fixed_mode_fit(length_deg, rpm, load_n, expected):
    # The shorter stiffness state lasts about two periods of its mode, too short for linear
    # prediction (min_cycles 3); 10 dB noise; the burst switched off: the decision must come
    # from the frequency ratio read by fixed-frequency damped-mode fits of the short windows
    # (physics.md D4/D5).
    case = Case(B6205, length_deg, rpm, load_n, snr_db=10.0, seed=4)
    decision = case.decide(burst_threshold=1e6)
    ev = decision.evidence
    assert ev['gap_window_cycles'] < 2.5
    assert decision.beyond_one_spacing is expected, decision.reason
    assert 'fixed-mode' in ev['decided_by']
    assert decision.confidence >= 0.75
    # Just above the reading's cycles only a reading against the fit's bias (the shorter spall
    # from short gap windows) still decides; one with the bias needs min_short_cycles (1.5:
    # with the bias, 1.1-period gap windows of shorter spalls read 1.35 x their shift).
    raised = case.decide(burst_threshold=1e6,
                         min_short_cycles=ev['short_window_cycles'] + 0.05)
    assert raised.beyond_one_spacing is (None if expected else False), raised.reason
    # The freely fitted ratio sits nearer the true hypothesis's prediction.
    free = math.log(ev['short_window_ratio_measured'])
    near_long = abs(free - math.log(ev['freq_ratio_long'])) < abs(
        free - math.log(ev['freq_ratio_short']))
    assert near_long is expected


def test_windows_under_a_period_decide_only_against_the_fit_bias():
    # At 3000 rpm the gap of a 10 deg / 50 deg pair lasts under one period of its mode. The
    # fixed-mode fit, without an offset term, reads the short state's mode low there (the
    # quasi-static step); so a reading of the shorter spall (against that bias) may decide,
    # a reading of the longer one (with it) may not.
    short = Case(B6205, 10.0, 3000.0, 1000.0, seed=27)
    decision = short.decide()
    ev = decision.evidence
    assert 0.5 <= ev['short_window_cycles'] < 1.0
    assert ev['short_window_state'] == 'gap'
    assert decision.beyond_one_spacing is False, decision.reason
    assert ev['decided_by'].startswith('fixed-mode')
    strict = short.decide(min_short_cycles_against_bias=1.0)
    assert strict.beyond_one_spacing is None
    long_ = Case(B6205, 50.0, 3000.0, 2000.0, seed=25)
    decision = long_.decide(burst_threshold=1e6)
    ev = decision.evidence
    assert ev['short_window_cycles'] < 1.0
    assert ev['short_window_ratio_measured'] < math.sqrt(ev['freq_ratio_short']
                                                         * ev['freq_ratio_long'])
    assert decision.beyond_one_spacing is None
    assert f'under {AliasingOptions().min_short_cycles:g} cycles' in decision.reason


SHIFTS_MS = [(0.15, 0.06), (-0.15, 0.06), (0.0, -0.06)]


@pytest.mark.parametrize('entry_shift_ms, exit_shift_ms', SHIFTS_MS)
def test_event_timing_errors_never_flip_the_decision(cases, entry_shift_ms, exit_shift_ms):
    # Detected events are off by a few samples (exits read late, entries early or late):
    # the decision may become undetermined but never the wrong side.
    for name, truth in (('short', False), ('long', True)):
        case = cases[name]
        rec = case.recording
        decision = decide_aliasing(
            rec.signal, rec.fs_hz, B6205, case.rpm / 60.0, case.load_n, case.gap_rad,
            exit_times_s=rec.truth['exit_times_s'] + 1e-3 * exit_shift_ms,
            entry_times_s=rec.truth['entry_times_s'] + 1e-3 * entry_shift_ms)
        assert decision.beyond_one_spacing in (truth, None), (name, decision.reason)


def test_compression_model_is_one_sided():
    # Rayleigh: the structure can only take a share c <= 1 of the bearing's frequency shift.
    # 6205 at 1 kN: log ratios of about ln 0.80 (shorter) and ln 0.69 (longer).
    opt = AliasingOptions()
    lr = (math.log(0.80), math.log(0.69))
    sd = 0.02

    def score(reading):
        return _range_vote(reading, lr, sd, opt)[0]

    assert score(lr[0]) > 1.1
    assert score(lr[1]) < -1.1
    # More shift than the longer prediction excludes the shorter even more.
    assert score(1.3 * lr[1]) < -1.1
    # Between the ranges, or less shift than the shorter allows: undetermined.
    c_lo = opt.compression_range[0]
    assert score(0.5 * (c_lo * lr[1] + 1.05 * lr[0])) is None
    assert score(0.5 * lr[0]) is None
    # Closely spaced predictions (the nu209: ln 0.857 / ln 0.816): a reading at the shorter
    # one is also a compressed longer one, so it decides nothing ...
    close = (math.log(0.857), math.log(0.816))
    assert _range_vote(close[0], close, sd, opt)[0] is None
    # ... and leans to the nearer prediction (both ranges hold it).
    assert _range_vote(close[0], close, sd, opt)[1] > 0.0
    # A reading that scatters by more than the whole separation resolves neither, wherever
    # it falls (it may still lean).
    wide = 1.2 * (close[0] - close[1])
    assert _range_vote(1.1 * close[1], close, wide, opt)[0] is None
    assert _range_vote(1.1 * close[1], close, wide, opt)[1] < 0.0


@pytest.mark.parametrize('long_over_short, decides', [
    (0.97 * MIN_LONG_SHORT_SHIFT, False), (1.03 * MIN_LONG_SHORT_SHIFT, True)])
def test_ratio_needs_predictions_beyond_the_structures_spread(long_over_short, decides):
    # On random structures shorter spalls read up to ~1.35 x their predicted log shift and
    # longer ones down to ~0.56 x: with a longer hypothesis predicting less than
    # MIN_LONG_SHORT_SHIFT x the shorter's shift (the nu209 predicts ~1.33 x) neither can be
    # concluded from the ratio, a reading at the longer prediction nor one with less shift
    # than a compressed longer spall.
    opt = AliasingOptions()
    lr_s = math.log(0.80)
    lr = (lr_s, long_over_short * lr_s)
    at_long = _range_vote(lr[1], lr, 0.005, opt)
    shorter = _range_vote(0.8 * lr_s, lr, 0.005, opt)
    assert at_long.lean < 0.0 < shorter.lean
    assert (at_long.score is not None and at_long.score < 0.0) is decides
    assert (shorter.score is not None and shorter.score > 0.0) is decides
    if not decides:
        assert 'closely spaced' in at_long.note and 'closely spaced' in shorter.note


def test_fixed_mode_fit_alone_needs_the_full_predicted_shift():
    # With no linear-prediction reading, the fixed-mode fit decides "longer" only from at
    # least the longer prediction's shift: between the predictions only the compression
    # bound would exclude the shorter spall.
    opt = AliasingOptions()
    wide = (math.log(0.80), math.log(0.69))
    between = (math.log(0.72), 0.002, False)
    beyond = (math.log(0.68), 0.002, False)
    assert _combine_readings(None, between, 'fit', '', wide, opt)[0] is None
    assert _combine_readings(None, beyond, 'fit', '', wide, opt)[0] < 0.0
    # A linear-prediction reading that leans the other way blocks the fit's decision.
    lp_short = _range_vote(math.log(0.79), wide, 0.022, opt)
    assert lp_short[1] > 0.0
    assert _combine_readings(lp_short, beyond, 'fit', '', wide, opt)[0] is None
    # Closely spaced predictions (nu209-like): the fit's reading decides no "longer" at all,
    # beyond the longer prediction or between (the ratio cannot tell a longer spall from an
    # amplified shorter one there).
    close = (math.log(0.857), math.log(0.817))
    lp_between = _range_vote(math.log(0.840), close, 0.043, opt)
    assert lp_between.score is None and lp_between.lean < 0.0 and lp_between.between
    assert not _range_vote(math.log(0.69), wide, 0.02, opt).between
    for reading in (math.log(0.830), math.log(0.805)):
        free = (reading, 0.002, False)
        assert _combine_readings(lp_between, free, 'fit', '', close, opt)[0] is None
        assert _combine_readings(None, free, 'fit', '', close, opt)[0] is None
    # Linear prediction on windows too short to decide, leaning nowhere: the fixed-mode
    # reading needs that lean unless it reads against the bias the two share.
    no_lean = Vote(None, 0.0, 'too short')
    short_read = (math.log(0.80), 0.002)
    for against, decided in ((True, True), (False, False)):
        score = _combine_readings(no_lean, short_read + (against,), 'fit', '', wide, opt,
                                  need_support=True)[0]
        assert (score is not None and score > 0.0) is decided
    # Against the bias but between the predictions: unchecked, so it decides nothing.
    inside = (math.log(0.71), 0.002, True)
    assert _combine_readings(no_lean, inside, 'fit', '', wide, opt, need_support=True)[0] is None


@pytest.mark.parametrize('against, shorter, own, limit', [
    (True, True, False, 'min_short_cycles_against_bias'),   # gap windows reading shorter
    (True, False, False, 'min_short_cycles_against_bias'),  # rest windows reading longer
    (False, False, False, 'min_short_cycles'),              # gap windows reading longer
    (False, True, False, 'min_short_cycles'),               # rest windows reading shorter
    (True, True, True, 'own'), (False, True, True, 'own'),
    (True, False, True, 'min_short_cycles_against_bias'),
    (False, False, True, 'min_short_cycles')])
def test_fixed_mode_cycle_limits(against, shorter, own, limit):
    # Against its bias a fixed-mode reading may decide from half a period; with it from 1.5;
    # with own synchronisation the windows mix in the other state (less shift either way), so
    # a reading of the shorter spall needs OWN_SHORTER_CYCLES however it leans.
    opt = AliasingOptions()
    expected = OWN_SHORTER_CYCLES if limit == 'own' else getattr(opt, limit)
    assert _short_window_cycle_limit(against, shorter, own, opt) == expected
    assert opt.min_short_cycles_against_bias < opt.min_short_cycles <= OWN_SHORTER_CYCLES


def test_linear_prediction_mode_must_be_the_spectral_peak():
    # Both sides of the agreement: a pole 7.5 % off the long windows' peak paired another mode.
    assert _same_mode(1000.0, 1000.0 * (1.0 + 0.9 * MODE_AGREEMENT))
    assert _same_mode(1000.0, 1000.0 * (1.0 - 0.9 * MODE_AGREEMENT))
    assert not _same_mode(1000.0, 1000.0 * (1.0 + 1.1 * MODE_AGREEMENT))
    assert not _same_mode(1967.0, 1819.0)


def test_linear_prediction_decides_only_when_checked():
    # A deciding reading stays one only on the long windows' spectral peak and with a steady
    # short-state mode; otherwise it keeps its lean and decides nothing. Leans pass unchanged.
    vote = Vote(-2.0, -1.0, '')
    assert _checked_lp_vote(vote, 1000.0, 1010.0, False) == vote
    for f_lp, inconsistent in ((1000.0 * (1.0 + 2.0 * MODE_AGREEMENT), False),
                               (1010.0, True)):
        checked = _checked_lp_vote(vote, f_lp, 1000.0, inconsistent)
        assert checked.score is None and checked.lean == -1.0 and checked.note
    lean = Vote(None, 1.0, 'too short')
    assert _checked_lp_vote(lean, 2000.0, 1000.0, True) == lean
    assert _checked_lp_vote(None, 1000.0, 1000.0, True) is None


def test_zero_phase_filter_is_scipys():
    # _filtfilt is scipy.signal.sosfiltfilt (odd padding, default length) with the initial
    # state computed once per filter (sosfilt_zi costs ~0.5 ms a call, two calls a decision).
    x = np.random.default_rng(3).normal(size=5001)
    for filt in (_band_sos(51200.0, 10000.0), _band_sos(25600.0, 5000.0, low_pass=True)):
        assert np.allclose(_filtfilt(filt, x), sps.sosfiltfilt(filt[0], x), rtol=0.0,
                           atol=1e-12)


@pytest.mark.parametrize('fs_hz', [12000.0, 40000.0, 48000.0, 51200.0, 64000.0])
def test_low_band_is_one_filter_chain_at_every_rate(fs_hz):
    # The mode band is the wide band low-passed and decimated by a whole step: a 1 kHz tone
    # (inside both pass bands) comes out of both with unit gain and the same samples.
    t = np.arange(int(fs_hz)) / fs_hz
    y, fd, (fine, f_fine, top_fine) = _low_band(np.sin(2.0 * np.pi * 1000.0 * t), fs_hz,
                                                (150.0, 5000.0))
    step = f_fine / fd
    assert step == round(step) >= 1
    assert fd >= 2.5 * min(5000.0, 0.4 * fs_hz) and f_fine >= 2.5 * top_fine
    mid = slice(y.size // 4, 3 * y.size // 4)
    assert np.max(np.abs(y[mid])) == pytest.approx(1.0, abs=1e-3)
    assert np.allclose(y[mid], fine[::int(round(step))][:y.size][mid], atol=1e-3)


def test_few_passes_and_bad_signals_are_undetermined(cases):
    case = cases['short']
    rec = case.recording
    few = decide_aliasing(rec.signal, rec.fs_hz, B6205, case.rpm / 60.0, case.load_n,
                          case.gap_rad, exit_times_s=rec.truth['exit_times_s'][:4])
    assert few.beyond_one_spacing is None and 'passes' in few.reason
    bad = rec.signal.copy()
    bad[100] = np.nan
    nan = decide_aliasing(bad, rec.fs_hz, B6205, case.rpm / 60.0, case.load_n, case.gap_rad)
    assert nan.beyond_one_spacing is None and 'non-finite' in nan.reason


def test_bad_parameters_raise():
    x = np.random.default_rng(0).normal(size=4096)
    with pytest.raises(ParameterError, match='gap_angle_rad'):
        decide_aliasing(x, 51200.0, B6205, 20.0, 1000.0, SPACING)
    with pytest.raises(ParameterError, match='load_n'):
        decide_aliasing(x, 51200.0, B6205, 20.0, -1.0, 0.3)
    with pytest.raises(ParameterError, match='min_cycles'):
        AliasingOptions(min_cycles=0.0)
    with pytest.raises(TypeError):
        decide_aliasing(x, 51200.0, B6205, 20.0, 1000.0, 0.3, no_such_option=1)


# --- heavier grid (slow) ------------------------------------------------------------------
GRID = [(B6205, deg, rpm, load) for deg in (10.0, 30.0, 50.0, 70.0)
        for rpm, load in ((600.0, 2000.0), (1800.0, 500.0), (3000.0, 5000.0))]
GRID += [(preset('nu209'), deg, 600.0, 2000.0) for deg in (7.7, 15.4, 33.4, 41.1)]


@pytest.mark.slow
def test_grid_away_from_the_boundary():
    decided = correct = 0
    for bearing, deg, rpm, load in GRID:
        phi_deg = math.degrees(bearing.element_spacing_rad)
        assert abs(deg / phi_deg - 1.0) > 0.1
        decision = Case(bearing, deg, rpm, load, seed=3).decide()
        if decision.beyond_one_spacing is None:
            continue
        decided += 1
        correct += decision.beyond_one_spacing == (deg > phi_deg)
    # Coverage floor (13 of 16 decided on main): readings with less shift than a compressed
    # shorter spall (the roller on its default structure) decide nothing.
    assert decided >= 0.8 * len(GRID)
    assert correct == decided


def test_large_slip_does_not_put_the_next_pass_in_the_rest_window():
    # 10 % slip (the simulator's maximum), no noise: the next element's entry comes up to a
    # tenth of a period early, and its exit burst fell into the rest window of the pass
    # average, which read as a second element in a 2 mm spall ("longer", 21.9 mm).
    bearing = preset('6205')
    params = SimulationParams(bearing=bearing, defect=OuterRaceDefect.from_mm(2.0, 0.3),
                              slip_fraction=0.1, seed=1)
    rec = simulate(params, 1.0)
    rows = _pairs(rec.truth)
    gap = float(np.median(rows[:, 1] - rows[:, 0])) * cage_speed_rad_s(bearing, 30.0)
    decision = decide_aliasing(rec.signal, rec.fs_hz, bearing, 30.0, 2000.0, gap,
                               exit_times_s=rec.truth['exit_times_s'],
                               entry_times_s=rec.truth['entry_times_s'])
    assert decision.beyond_one_spacing is not True


def test_the_exit_climb_is_longer_at_low_speed_and_for_a_deeper_drop():
    opt = AliasingOptions()
    gap = math.radians(10.0)
    slow = _exit_climb_s(B6205, 5.0, 2000.0, gap, opt)
    fast = _exit_climb_s(B6205, 30.0, 2000.0, gap, opt)
    assert slow > fast > 0.0
    # The climb from the drop at the strike back to the loaded height, at the cage speed.
    shallow = _exit_climb_s(B6205, 5.0, 2000.0, gap, AliasingOptions(
        defect_depth_m=0.05e-3))
    assert shallow < slow
    assert slow < gap / cage_speed_rad_s(B6205, 5.0)  # shorter than the whole gap here


def test_a_burst_against_a_ratio_with_no_more_shift_than_the_shorter_spall_decides_nothing(
        monkeypatch):
    # A burst in the rest window says "longer"; a frequency ratio with less shift than even the
    # shorter spall says it cannot be longer: undetermined, never either way.
    case = Case(B6205, 50.0, 600.0, 2000.0, seed=3)
    assert case.decide().beyond_one_spacing is True  # decided by the burst on main
    monkeypatch.setattr(aliasing_module, '_frequency_ratio',
                        lambda *args, **kw: (0.95, 2000.0, 1900.0, [0.95], [0.95] * 5,
                                             [0.05, 0.05]))
    decision = case.decide(element_jitter=False)  # (the entry's timing, alone, says longer)
    assert decision.beyond_one_spacing is None
    assert 'no more shift than the shorter spall' in decision.reason


def _beating_ring_down(fs_hz=51200.0, length_s=0.03):
    """Squared envelope of a decaying two-mode response: beats that dip to near zero."""
    t = np.arange(int(length_s * fs_hz)) / fs_hz
    a, b = np.exp(-t / 1.5e-3), 0.8 * np.exp(-t / 1.8e-3)
    return t, 1e3 * (a * a + b * b + 2.0 * a * b * np.cos(2.0 * math.pi * t / 1.6e-3)) + 1.0


def test_the_beats_of_the_exit_ring_down_are_not_a_burst():
    # A nu209 0.53 mm spall at 347 rpm read 22.5 mm ("longer"): its rest window opened in the
    # exit's ring-down, whose beats rose 7 x from their dips. The beats' maxima only decay.
    t, ring = _beating_ring_down()
    dips = ring / np.minimum.accumulate(ring)
    assert dips.max() > 5.0  # the old measure: a rise from the running minimum
    assert _burst_rise(ring) < 1.5
    # A new event stands above every earlier maximum, and above the ring-down's opening.
    event = ring + 5e3 * np.exp(-0.5 * ((t - 0.02) / 2e-4) ** 2)
    assert _burst_rise(event) > 1000.0
    # A rise out of the noise floor counts, also after a decay from under the ring-down level.
    floor = np.ones(t.size)
    floor[t > 0.02] = 4.0
    assert _burst_rise(floor) == pytest.approx(4.0)
    floor[:20] = np.linspace(5.0, 1.0, 20)
    assert _burst_rise(floor) == pytest.approx(4.0)


def test_model_orders_that_span_both_hypotheses_pair_different_modes():
    # A 6203 7.7 mm spall at 338 rpm read "longer": its linear-prediction orders read 0.40 to
    # 0.95 (rest 3588 Hz, gap 1747 Hz) against predictions of 0.775 / 0.60.
    opt = AliasingOptions()
    log_ratios = (math.log(0.775), math.log(0.60))
    assert _orders_disagree(np.log([0.47, 0.946, 0.396, 0.487, 0.563]), log_ratios, opt)
    # Orders that scatter within the longer hypothesis (a 6205 60 deg spall, 1800 rpm).
    assert not _orders_disagree(np.log([0.778, 0.701, 0.697, 0.655, 0.659]),
                                (math.log(0.805), math.log(0.708)), opt)


def test_a_ratio_whose_model_orders_span_both_hypotheses_decides_nothing(cases, monkeypatch):
    # The 60 deg spall is decided "longer" by linear prediction (both readings agree). When
    # one model order reads no shift and another more than the longer spall, the orders took
    # different modes for the shifted one: linear prediction then decides nothing.
    monkeypatch.setattr(aliasing_module, '_rest_burst', lambda *args, **kw: None)
    case = cases['long']
    assert case.decide().beyond_one_spacing is True
    measure = aliasing_module._frequency_ratio

    def spanning(*args, **kw):
        ratio, f_rest, f_gap, orders, blocks, dampings = measure(*args, **kw)
        return ratio, f_rest, f_gap, [0.95, ratio, 0.6] + list(orders[2:]), blocks, dampings

    monkeypatch.setattr(aliasing_module, '_frequency_ratio', spanning)
    decision = case.decide(element_jitter=False)
    assert decision.beyond_one_spacing is None
    assert decision.evidence['model_orders_disagree'] == 1.0


def test_a_spurious_mode_pair_leaves_the_fixed_mode_fit_no_decision(cases, monkeypatch):
    # Linear prediction reading more shift than the longer hypothesis allows has paired no
    # shaft mode; the fixed-mode fit of the same windows then decides nothing either (an
    # outside simulator's 1.28 mm spall: 1.77 x and 1.55 x the longer shift, read 19 mm).
    monkeypatch.setattr(aliasing_module, '_rest_burst', lambda *args, **kw: None)
    case = cases['long']
    measure = aliasing_module._frequency_ratio

    def over_shifted(*args, **kw):
        ratio, f_rest, f_gap, orders, blocks, dampings = measure(*args, **kw)
        low = 0.4  # far past 1.6 x the longer prediction's log shift
        return low, f_rest, low * f_rest, [low] * len(orders), [low] * len(blocks), dampings

    monkeypatch.setattr(aliasing_module, '_frequency_ratio', over_shifted)
    decision = case.decide(element_jitter=False)
    assert decision.beyond_one_spacing is None
    assert 'short_window_ratio_measured' not in decision.evidence


def test_a_shorter_reading_against_an_entry_leaning_to_the_next_exit_decides_nothing(
        cases, monkeypatch):
    # The frequency ratio reads 'shorter'; an entry window that keeps the next element's time
    # better than its own exit's (here 1 dB, under the vote's margin) makes that void.
    assert cases['short'].decide().beyond_one_spacing is False
    monkeypatch.setattr(aliasing_module, 'entry_alignment',
                        lambda *args, **kw: EntryAlignment(-1.0, float('nan'), 0.1, 0.12, 80))
    decision = cases['short'].decide()
    assert decision.beyond_one_spacing is None
    assert 'leans to the next' in decision.reason
    monkeypatch.setattr(aliasing_module, 'entry_alignment',
                        lambda *args, **kw: EntryAlignment(2.0, float('nan'), 0.3, 0.1, 80))
    assert cases['short'].decide().beyond_one_spacing is False


def test_an_entry_keeping_the_next_exits_time_against_a_shorter_ratio_decides_nothing(
        cases, monkeypatch):
    # Something else in the window can keep the next element's time (a second spall one
    # spacing before this one): against a confident 'shorter' frequency reading, no decision.
    monkeypatch.setattr(aliasing_module, 'entry_alignment',
                        lambda *args, **kw: EntryAlignment(-3.0, -3.0, 0.05, 0.2, 80))
    decision = cases['short'].decide()
    assert decision.beyond_one_spacing is None
    assert 'reads a shorter spall' in decision.reason
    # The same reading alone (the frequency ratio undetermined) says 'beyond'.
    monkeypatch.setattr(aliasing_module, '_combine_readings',
                        lambda *args, **kw: (None, 'none', 'patched: undetermined'))
    alone = cases['short'].decide()
    assert alone.beyond_one_spacing is True
    assert alone.evidence['decided_by'] == 'element jitter'
