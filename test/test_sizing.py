"""Tests of bearing_health.sizing: baseline identity, path model, load and speed trends."""

import math

from bearing_health import sizing
from bearing_health.bearing import cage_speed_rad_s, fault_frequencies, preset
from bearing_health.errors import ParameterError
import numpy as np
import pytest
from scipy.optimize import brentq


@pytest.fixture(scope='module')
def bearing():
    return preset('6205')


def test_baseline_is_gap_times_race_speed(bearing):
    shaft_hz = 29.95
    gap_s = 4e-4
    ff = fault_frequencies(bearing, shaft_hz)
    # physics.md C1.6 / F6: L = dt pi d BSF = dt omega_c (dm + d) / 2.
    expected = gap_s * math.pi * bearing.element_diameter_m * ff.bsf_hz
    assert sizing.baseline_size_m(bearing, gap_s, shaft_hz) == pytest.approx(expected, rel=1e-9)


@pytest.mark.parametrize('rpm, ratio, impact_ms', [
    (300, 0.543, 1.85), (600, 0.645, None), (1200, 0.690, None), (1800, 0.700, 0.40),
    (3600, 0.707, None)])
def test_free_flight_limit_reproduces_physics_table(bearing, rpm, ratio, impact_ms):
    # physics.md B worked example: 1 mm spall, free flight from the entry edge, no deflection.
    shaft_hz = rpm / 60.0
    none = sizing.OperatingDeflections(0.0, 0.0, 0.0)
    speed = cage_speed_rad_s(bearing, shaft_hz) * bearing.outer_race_radius_m
    gap = brentq(lambda g: sizing.corrected_size_m(bearing, g, shaft_hz, none, 'onset')[0]
                 - 1e-3, 1e-8, 1e-3 / speed)
    assert speed * gap / 1e-3 == pytest.approx(ratio, abs=0.002)
    if impact_ms is not None:
        assert gap * 1e3 == pytest.approx(impact_ms, abs=0.01)


def test_quasistatic_deflection_matches_table(bearing):
    defl = sizing.operating_deflections(bearing, 1000.0)
    # physics.md D3/F13: ball on the load line at 1 kN: delta_r = 13.89 um, Q_max = 487 N.
    assert defl.approach_m == pytest.approx(13.89e-6, rel=0.01)
    assert defl.max_element_load_n == pytest.approx(487.0, rel=0.01)
    assert defl.inner_ring_extra_drop_m > 0.0


def test_correction_positive_and_grows_with_load(bearing):
    shaft_hz = 25.0
    gap = 8e-4
    base = sizing.baseline_size_m(bearing, gap, shaft_hz)
    sizes = []
    for load in (500.0, 2000.0, 5000.0):
        size, corr = sizing.corrected_size_m(bearing, gap, shaft_hz,
                                             sizing.operating_deflections(bearing, load))
        assert size > base  # F9: the strike precedes the exit edge
        assert corr.exit_shortfall_rad > 0.0
        sizes.append(size)
    # For one measured gap, a heavier load means a deeper path: a larger true size (F10).
    assert sizes[0] < sizes[1] < sizes[2]


def test_extra_spacing_adds_one_spacing_plus_a_larger_shortfall(bearing):
    defl = sizing.operating_deflections(bearing, 2000.0)
    short, _ = sizing.corrected_size_m(bearing, 5e-4, 30.0, defl)
    long_, _ = sizing.corrected_size_m(bearing, 5e-4, 30.0, defl, extra_spacings=1)
    spacing_m = bearing.element_spacing_rad * bearing.outer_race_radius_m
    assert long_ - short >= spacing_m
    capped, corr = sizing.corrected_size_m(bearing, 5e-4, 30.0, defl, extra_spacings=1,
                                           depth_m=0.1e-3)
    short_capped, _ = sizing.corrected_size_m(bearing, 5e-4, 30.0, defl, depth_m=0.1e-3)
    # The floor caps the drop: the long reading's shortfall is the floor's (its element,
    # landed long before the strike, rebounds: within twice that spread of the short one's).
    spread_m = corr.exit_shortfall_sd_rad * bearing.outer_race_radius_m
    assert spread_m > 0.0 and capped < long_
    assert abs(capped - (short_capped + spacing_m)) <= 2.0 * spread_m


def test_estimate_size_uncertainty_shrinks_with_passes(bearing):
    defl = sizing.operating_deflections(bearing, 1000.0)
    few = sizing.estimate_size(bearing, 6e-4, 5e-5, 30.0, defl, 10, sample_period_s=2e-5)
    many = sizing.estimate_size(bearing, 6e-4, 5e-5, 30.0, defl, 1000, sample_period_s=2e-5)
    assert many.uncertainty_m < few.uncertainty_m
    assert few.corrected_m == pytest.approx(many.corrected_m)
    assert not few.beyond_one_spacing
    assert few.reported_m == few.corrected_m


def test_hertz_impact_time_known_value():
    # Point contact (n = 1.5): T = 2.943 delta_m / v (Johnson, Contact Mechanics, 11.4).
    mass, k, v = 2e-3, 2.7e10, 0.3
    delta_m = (5.0 * mass * v * v / (4.0 * k)) ** 0.4
    assert sizing.hertz_impact_time_s(mass, k, 1.5, v) == pytest.approx(
        2.9432 * delta_m / v, rel=1e-3)
    # T ~ v^(-1/5): a faster approach is shorter, weakly.
    ratio = sizing.hertz_impact_time_s(mass, k, 1.5, 2 * v) / sizing.hertz_impact_time_s(
        mass, k, 1.5, v)
    assert ratio == pytest.approx(2.0 ** -0.2, rel=1e-9)
    assert sizing.hertz_impact_time_s(mass, k, 1.5, 0.0) == 0.0


def test_exit_burst_delay_is_one_impact_of_tens_of_microseconds(bearing):
    defl = sizing.operating_deflections(bearing, 2000.0)
    slow = sizing.exit_burst_delay_s(bearing, 1e-3, 10.0, defl)
    fast = sizing.exit_burst_delay_s(bearing, 2e-4, 50.0, defl)
    # A 2 g ball on the corner at 0.05-0.7 m/s: 20-35 us, shorter at the faster approach.
    assert 15e-6 < fast < slow < 40e-6


def test_release_over_a_rigid_ring_is_the_pivot(bearing):
    # No ring motion: the overlap h_en - Delta^-1(omega_c t) closes at the pivot angle (A3).
    rigid = sizing.OperatingDeflections(20e-6, 0.0, 800.0, inner_share=0.5)
    corr = sizing.path_correction(bearing, 0.0, 30.0, rigid, 'completion')
    assert corr.entry_pivot_rad == pytest.approx(sizing.corner_angle_rad(bearing, 20e-6),
                                                 rel=0.02)
    assert corr.drop_at_strike_m == pytest.approx(20e-6, rel=0.03)


def test_a_following_ring_delays_the_release_and_deepens_the_path(bearing):
    defl = sizing.operating_deflections(bearing, 5000.0)
    rigid = sizing.OperatingDeflections(defl.approach_m, 0.0, defl.max_element_load_n,
                                        defl.unloaded_stiffness_n_per_m,
                                        inner_share=defl.inner_share)
    moving = sizing.path_correction(bearing, 0.0, 30.0, defl, 'completion')
    fixed = sizing.path_correction(bearing, 0.0, 30.0, rigid, 'completion')
    # The descending inner ring keeps the element pinched on the corner for longer.
    assert moving.entry_pivot_rad > 1.1 * fixed.entry_pivot_rad
    gap = 6e-4 * cage_speed_rad_s(bearing, 30.0)
    deep = sizing.path_correction(bearing, gap, 30.0, defl, 'onset')
    shallow = sizing.path_correction(bearing, gap, 30.0, rigid, 'onset')
    assert deep.drop_at_strike_m > shallow.drop_at_strike_m


def test_a_strike_before_the_release_stays_on_the_entry_corner(bearing):
    # A spall shorter than the pivot: the element still rests on the entry corner, so its
    # drop lies between its loaded penetration and the full approach.
    defl = sizing.operating_deflections(bearing, 5000.0)
    pivot_rad = sizing.corner_angle_rad(bearing, defl.approach_m)
    corr = sizing.path_correction(bearing, 0.3 * pivot_rad, 30.0, defl, 'onset')
    assert corr.flight_m == 0.0
    assert (1.0 - defl.inner_share) * defl.approach_m < corr.drop_at_strike_m < defl.approach_m


@pytest.mark.parametrize('length_mm, rpm, load_n', [(3.0, 1800.0, 5000.0),
                                                    (2.0, 600.0, 500.0),
                                                    (1.0, 3000.0, 5000.0)])
def test_path_model_predicts_the_simulated_strike(bearing, length_mm, rpm, load_n):
    # The simulator's first exit-corner contact (noise-free, no slip) against the path model
    # given the simulator's own entry-to-exit time: the shortfall within 6 %.
    from bearing_health import dynamics
    from bearing_health.defect import OuterRaceDefect
    defect = OuterRaceDefect.from_mm(length_mm, 0.3)
    params = dynamics.SimulationParams(bearing=bearing, defect=defect, shaft_rpm=rpm,
                                       radial_load_n=load_n, slip_fraction=0.0, seed=2)
    shaft_hz = rpm / 60.0
    rec = dynamics.simulate(params, 5.0 / fault_frequencies(bearing, shaft_hz).bpfo_hz)
    truth = rec.truth
    gap_s = float(np.median(truth['exit_times_s'] - truth['entry_times_s']))
    exit_rel = np.angle(np.exp(1j * (truth['exit_angles_rad'] + 0.5 * math.pi)))
    shortfall = float(np.median(0.5 * defect.angle_rad(bearing) - exit_rel))
    omega_c = cage_speed_rad_s(bearing, shaft_hz)
    corr = sizing.path_correction(bearing, omega_c * gap_s, shaft_hz,
                                  sizing.operating_deflections(bearing, load_n), 'onset')
    assert corr.exit_shortfall_rad == pytest.approx(shortfall, rel=0.06)


def test_release_rejects_an_approach_the_corner_cannot_release(bearing):
    for approach in (float('nan'), 0.6 * bearing.element_radius_m):
        bad = sizing.OperatingDeflections(approach, 10e-6, 800.0, 1e8)
        with pytest.raises(ParameterError, match='approach_m'):
            sizing.path_correction(bearing, 0.01, 30.0, bad, 'onset')
    with pytest.raises(ParameterError, match='shaft_mass_kg'):
        sizing.release_time_s(bearing, 30.0, sizing.operating_deflections(bearing, 1e3), 0.0,
                              0.0)


def test_release_time_is_stable_for_a_light_shaft(bearing):
    # The ring's mode is stepped inside the integrator's stability limit at any mass.
    defl = sizing.operating_deflections(bearing, 5000.0)
    times = [sizing.release_time_s(bearing, 1.0, defl, shaft_mass_kg=m) for m in (1e-3, 5e-4)]
    assert times[1] == pytest.approx(times[0], rel=0.2)


def test_an_unknown_depth_widens_the_uncertainty_where_a_floor_would_stop_the_drop(bearing):
    defl = sizing.operating_deflections(bearing, 2000.0)
    for gap_s, floor_matters in ((0.2e-3, False), (3.0e-3, True)):
        unknown = sizing.estimate_size(bearing, gap_s, 1e-5, 30.0, defl, 100, 'onset')
        known = sizing.estimate_size(bearing, gap_s, 1e-5, 30.0, defl, 100, 'onset',
                                     depth_m=1.0)
        floored = sizing.corrected_size_m(bearing, gap_s, 30.0, defl, 'onset',
                                          sizing.SHALLOW_FLOOR_M)[0]
        term = unknown.details['depth_uncertainty_m']
        if unknown.details['bridging']:  # 0.2 ms: the load switch at the middle, no floor term
            assert term == 0.0 and not floor_matters
            continue
        assert term == pytest.approx(0.5 * abs(unknown.corrected_m - floored))
        assert known.details['depth_uncertainty_m'] == 0.0
        # A short spall's element never drops 0.1 mm; a long one's free flight would.
        assert (term > 0.1 * unknown.uncertainty_m) == floor_matters
        assert unknown.uncertainty_m >= known.uncertainty_m


def test_the_flight_drop_is_the_path_models_drop_at_the_strike(bearing):
    defl = sizing.operating_deflections(bearing, 2000.0)
    omega_c = cage_speed_rad_s(bearing, 30.0)
    drops = []
    for gap_s in (0.5e-3, 1.5e-3, 3.0e-3):
        corr = sizing.path_correction(bearing, omega_c * gap_s, 30.0, defl, 'onset')
        drops.append(sizing.flight_drop_m(bearing, gap_s, 30.0, defl))
        assert drops[-1] == pytest.approx(corr.drop_at_strike_m, rel=1e-12)
    assert drops[0] < drops[1] < drops[2]  # the free flight only falls


def test_a_landed_element_strikes_from_an_unknown_height_within_the_depth(bearing):
    depth = 0.3e-3
    at_rest = sizing.corner_angle_rad(bearing, depth)
    # Just landed: at rest on the floor; long after: between rest and a uniform height, whose
    # mean is about 2/3 of Delta(depth) (Delta(h) ~ sqrt(h)).
    assert sizing.landed_shortfall_rad(bearing, depth, 0.0, 0.1) == (at_rest, 0.0)
    mean, sd = sizing.landed_shortfall_rad(bearing, depth, 1.0, 0.1)
    assert mean == pytest.approx(5.0 / 6.0 * at_rest, rel=0.02)
    assert mean + sd == pytest.approx(at_rest)
    halfway = sizing.landed_shortfall_rad(bearing, depth, 0.5 * depth / 0.1, 0.1)
    assert halfway[1] == pytest.approx(0.5 * sd)
    defl = sizing.operating_deflections(bearing, 2000.0)
    gap = cage_speed_rad_s(bearing, 10.0) * 8e-3  # a 6 mm spall at 600 rpm: lands
    deep = sizing.path_correction(bearing, gap, 10.0, defl, 'onset')
    assert deep.drop_at_strike_m > depth
    landed = sizing.path_correction(bearing, gap, 10.0, defl, 'onset', depth_m=depth)
    assert at_rest - 2.0 * landed.exit_shortfall_sd_rad <= landed.exit_shortfall_rad < at_rest
    assert landed.radial_speed_m_s == 0.0
    # A floor deeper than the drop changes nothing.
    assert sizing.path_correction(bearing, gap, 10.0, defl, 'onset', depth_m=2e-3) == deep
    size = sizing.estimate_size(bearing, 8e-3, 1e-5, 10.0, defl, 100, 'onset', depth_m=depth)
    assert size.details['landed_height_uncertainty_m'] == pytest.approx(
        landed.exit_shortfall_sd_rad * bearing.outer_race_radius_m)


def test_the_size_is_continuous_where_the_drop_reaches_the_floor(bearing):
    # Gaps just short of and just past the landing: the corrected size does not jump.
    defl = sizing.operating_deflections(bearing, 2000.0)
    depth = 0.3e-3
    sizes = [sizing.corrected_size_m(bearing, gap_s, 10.0, defl, 'onset', depth)[0]
             for gap_s in np.linspace(1e-3, 12e-3, 221)]
    assert np.max(np.abs(np.diff(sizes))) < 0.1e-3  # 0.05 ms of gap is 0.06 mm of raceway
    deep = [sizing.corrected_size_m(bearing, gap_s, 10.0, defl, 'onset')[0]
            for gap_s in (1e-3, 12e-3)]
    assert sizes[0] == pytest.approx(deep[0])  # no landing yet
    assert sizes[-1] < deep[1]  # the floor stops the drop


def test_a_bridging_element_reads_its_load_switch_at_the_spalls_middle(bearing):
    # A short spall at heavy load: the element's contact reaches both corners, so the exit
    # reading is its centre at the middle and the size twice the baseline, below the path
    # model's reading of the same gap as a first touch. A longer one keeps the path model.
    defl = sizing.operating_deflections(bearing, 5000.0)
    short = sizing.estimate_size(bearing, 0.14e-3, 1e-6, 30.0, defl, 100, 'onset')
    touch, _ = sizing.corrected_size_m(bearing, 0.14e-3, 30.0, defl, 'onset')
    assert short.details['bridging']
    assert short.corrected_m == pytest.approx(2.0 * short.baseline_m)
    assert 2.0 * short.baseline_m < touch
    # Near the reach either event can be read: half the two readings' difference is stated.
    assert short.details['model_uncertainty_m'] == pytest.approx(0.5 * (touch - short.corrected_m))
    assert short.uncertainty_m >= short.details['model_uncertainty_m']
    long_ = sizing.estimate_size(bearing, 1.2e-3, 1e-6, 30.0, defl, 100, 'onset')
    assert not long_.details['bridging']
    assert long_.corrected_m == pytest.approx(sizing.corrected_size_m(
        bearing, 1.2e-3, 30.0, defl, 'onset')[0])
    # The 'completion' marker reads the entry after the pivot: no load-switch reading.
    assert not sizing.estimate_size(bearing, 0.14e-3, 1e-6, 30.0, defl, 100,
                                    'completion').details['bridging']
