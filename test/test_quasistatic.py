"""Quasi-static load distribution and stiffness (physics.md D, F1-F3, F12; issue 3)."""

import math

from bearing_health.bearing import BearingGeometry, preset
from bearing_health.contact import contact_stiffness
from bearing_health.defect import LOAD_ZONE_ANGLE_RAD, OuterRaceDefect
from bearing_health.errors import ConvergenceError, ParameterError
from bearing_health.quasistatic import (numerical_stiffness, ring_force_n,
                                        solve_equilibrium, stiffness_sweep)
import numpy as np
import pytest

B6205 = preset('6205')
SPACING = B6205.element_spacing_rad


def defect_deg(length_deg, depth_mm, bearing=B6205, **extra):
    """Return a defect whose angular length on the outer raceway is ``length_deg``."""
    length_mm = math.radians(length_deg) * bearing.outer_race_radius_m * 1e3
    return OuterRaceDefect.from_mm(length_mm, depth_mm, **extra)


# --- intact bearing, zero clearance ----------------------------------------------------------
def test_6205_uses_the_hertz_constant_of_the_issue():
    assert contact_stiffness(B6205).combined == pytest.approx(9.41e9, rel=0.01)


@pytest.mark.parametrize('cage_angle, expected', [(0.0, 4.385), (0.5 * SPACING, 3.969)])
def test_discrete_max_load_ratio_6205(cage_angle, expected):
    result = solve_equilibrium(B6205, 1000.0, cage_angle_rad=cage_angle)
    assert result.max_element_load_n * 9 / 1000.0 == pytest.approx(expected, rel=0.005)
    # physics.md D3 table (reference values): deflection ~13.9 um, k_yy ~1.08e8 N/m.
    assert -result.inner_ring_y_m == pytest.approx(13.9e-6, rel=0.02)
    assert result.stiffness_n_per_m[1, 1] == pytest.approx(1.08e8, rel=0.02)


@pytest.mark.parametrize('kind, stribeck', [('ball', 4.370), ('cylindrical_roller', 4.085)])
def test_many_elements_tend_to_stribeck(kind, stribeck):
    z = 180
    many = BearingGeometry.from_mm('many', kind, z, 0.6, 39.04,
                                   roller_length_mm=5.0 if kind != 'ball' else 0.0)
    ratios = [solve_equilibrium(many, 1000.0, cage_angle_rad=a).max_element_load_n * z / 1000.0
              for a in (0.0, 0.5 * many.element_spacing_rad)]
    for ratio in ratios:
        assert ratio == pytest.approx(stribeck, rel=0.003)


@pytest.mark.parametrize('cage_angle', [0.0, 0.5 * SPACING])
def test_kyy_is_1p5_fr_over_deflection_for_balls(cage_angle):
    load = 1000.0
    result = solve_equilibrium(B6205, load, cage_angle_rad=cage_angle)
    assert result.inner_ring_x_m == pytest.approx(0.0, abs=1e-12)
    assert result.stiffness_n_per_m[1, 1] == pytest.approx(1.5 * load / -result.inner_ring_y_m,
                                                           rel=0.01)


def test_doubling_the_load_multiplies_kyy_by_cube_root_of_two():
    one = solve_equilibrium(B6205, 1000.0)
    two = solve_equilibrium(B6205, 2000.0)
    assert two.stiffness_n_per_m[1, 1] / one.stiffness_n_per_m[1, 1] == pytest.approx(
        2.0 ** (1.0 / 3.0), rel=1e-3)
    ratio = two.inner_ring_y_m / one.inner_ring_y_m
    assert ratio == pytest.approx(2.0 ** (2.0 / 3.0), rel=1e-3)


def test_equilibrium_balances_forces_and_each_element():
    bearing = B6205.with_clearance(8e-6)
    defect = OuterRaceDefect.from_mm(2.0, 0.2, angle_deg=10.0, roughness_um=5.0)
    result = solve_equilibrium(bearing, 1500.0, cage_angle_rad=math.radians(13.0),
                               defect=defect)
    thetas = result.element_angles_rad
    force = np.array([np.sum(result.element_loads_n * np.cos(thetas)),
                      np.sum(result.element_loads_n * np.sin(thetas))])
    expected = 1500.0 * np.array([math.cos(LOAD_ZONE_ANGLE_RAD), math.sin(LOAD_ZONE_ANGLE_RAD)])
    np.testing.assert_allclose(force, expected, atol=1e-6)
    # Inner contact: Q = K_i delta_i^n on every loaded element (radial balance of the element).
    constants = contact_stiffness(bearing)
    loaded = result.element_loads_n > 0
    approach = result.element_inner_approach_m[loaded]
    np.testing.assert_allclose(result.element_loads_n[loaded],
                               constants.inner * approach ** constants.exponent, rtol=1e-9)
    assert result.n_loaded == int(loaded.sum())
    assert np.all(result.element_loads_n[~loaded] == 0.0)


def test_rotating_load_and_cage_together_rotates_the_solution():
    turn = 0.7
    base = solve_equilibrium(B6205, 1000.0, cage_angle_rad=0.2)
    rotated = solve_equilibrium(B6205, 1000.0, cage_angle_rad=0.2 + turn,
                                load_angle_rad=LOAD_ZONE_ANGLE_RAD + turn)
    np.testing.assert_allclose(rotated.element_loads_n, base.element_loads_n, rtol=1e-7,
                               atol=1e-9)
    rot = np.array([[math.cos(turn), -math.sin(turn)], [math.sin(turn), math.cos(turn)]])
    np.testing.assert_allclose(rotated.inner_ring_displacement_m,
                               rot @ base.inner_ring_displacement_m, rtol=1e-7, atol=1e-14)
    np.testing.assert_allclose(rotated.stiffness_n_per_m, rot @ base.stiffness_n_per_m @ rot.T,
                               rtol=1e-6, atol=1e-3)


# --- stiffness checked by central differences -------------------------------------------------
@pytest.mark.parametrize('defect, cage_deg', [
    (None, 17.0),
    (OuterRaceDefect.from_mm(3.0, 0.3), -3.2),   # element on the entry corner
    (OuterRaceDefect.from_mm(3.0, 0.3), 3.4),    # element on the exit corner
    (OuterRaceDefect.from_mm(3.0, 0.3), 0.0),    # element unloaded in the defect
    (OuterRaceDefect.from_mm(4.0, 0.05, roughness_um=5.0, roughness_seed=3), 1.0),  # on floor
    (OuterRaceDefect.from_mm(3.0, 0.3, entry_edge_angle_deg=30.0), -2.0),  # sloped edge
])
def test_analytic_stiffness_matches_central_difference(defect, cage_deg):
    result = solve_equilibrium(B6205, 1000.0, cage_angle_rad=math.radians(cage_deg),
                               defect=defect)
    numeric = numerical_stiffness(B6205, result, defect)
    scale = result.stiffness_n_per_m[1, 1]
    np.testing.assert_allclose(result.stiffness_n_per_m, numeric, atol=1e-5 * scale)
    assert result.stiffness_n_per_m[0, 1] == result.stiffness_n_per_m[1, 0]


def test_ring_force_at_equilibrium_equals_the_load():
    result = solve_equilibrium(B6205, 800.0, cage_angle_rad=0.3)
    force = ring_force_n(B6205, 800.0, result.inner_ring_displacement_m, 0.3)
    np.testing.assert_allclose(force, [0.0, -800.0], atol=1e-6)


# --- clearance --------------------------------------------------------------------------------
def test_clearance_shrinks_the_load_zone_and_raises_the_peak_load():
    ratios = []
    loaded = []
    for clearance_um in (0.0, 10.0, 20.0, 40.0):
        bearing = B6205.with_clearance(clearance_um * 1e-6)
        result = solve_equilibrium(bearing, 1000.0)
        ratios.append(result.max_element_load_n * 9 / 1000.0)
        loaded.append(result.n_loaded)
    assert all(b > a for a, b in zip(ratios, ratios[1:]))
    assert all(b <= a for a, b in zip(loaded, loaded[1:])) and loaded[-1] < loaded[0]
    # Typical clearance (10-20 um for a 6205 at 1 kN) gives about 5 Fr/Z (Harris).
    assert 4.6 < ratios[1] < 5.5 and 4.8 < ratios[2] < 5.8


# --- defect -----------------------------------------------------------------------------------
def test_defect_much_shorter_than_the_footprint_barely_changes_stiffness():
    intact = stiffness_sweep(B6205, 1000.0, cage_steps=80, span_rad=SPACING)
    # Footprint: sqrt(2 r delta) ~ 0.33 mm at the peak load (physics.md D3); take 0.05 mm.
    short = stiffness_sweep(B6205, 1000.0, OuterRaceDefect.from_mm(0.05, 0.3), cage_steps=80,
                            span_rad=SPACING)
    change = abs(short.mean('k_yy_n_per_m') / intact.mean('k_yy_n_per_m') - 1.0)
    assert change < 0.05
    assert short.k_yy_n_per_m.min() > 0.95 * intact.k_yy_n_per_m.min()
    assert short.n_in_defect.max() == 1


def test_3mm_defect_gives_a_clear_dip_while_an_element_crosses_it():
    steps = 160
    intact = stiffness_sweep(B6205, 1000.0, cage_steps=steps, span_rad=SPACING)
    defect = OuterRaceDefect.from_mm(3.0, 0.3)
    sweep = stiffness_sweep(B6205, 1000.0, defect, cage_steps=steps, span_rad=SPACING)
    k_yy = sweep.k_yy_n_per_m
    assert k_yy.min() < 0.75 * intact.k_yy_n_per_m.min()
    assert sweep.n_in_defect[np.argmin(k_yy)] == 1
    # Away from the defect (no element within a footprint of it) nothing changes.
    half = 0.5 * defect.angle_rad(B6205) + 1e-3 / B6205.outer_race_radius_m
    angles = np.mod(sweep.cage_angles_rad + 0.5 * SPACING, SPACING) - 0.5 * SPACING
    far = np.abs(angles) > half
    assert far.any()
    np.testing.assert_allclose(k_yy[far], intact.k_yy_n_per_m[far], rtol=1e-6)
    # The ring sags further while the element is over the defect.
    assert sweep.inner_ring_y_m.min() < intact.inner_ring_y_m.min() - 2e-6


def test_entering_and_leaving_elements_push_the_cage_oppositely():
    defect = OuterRaceDefect.from_mm(3.0, 0.3)
    half_deg = math.degrees(0.5 * defect.angle_rad(B6205))
    entering = solve_equilibrium(B6205, 1000.0, math.radians(-half_deg + 0.6), defect)
    leaving = solve_equilibrium(B6205, 1000.0, math.radians(half_deg - 0.6), defect)
    # Inside the span, the entry corner (behind) pushes the element forward, the exit corner
    # (ahead) pushes it back (physics.md A3: the re-stress opposes the motion).
    assert entering.element_in_defect[0] and leaving.element_in_defect[0]
    assert entering.element_tangential_force_n[0] > 1.0
    assert leaving.element_tangential_force_n[0] < -1.0
    assert entering.element_loads_n[0] > 0 and leaving.element_loads_n[0] > 0
    # Mirror symmetry of a centred defect.
    assert leaving.element_tangential_force_n[0] == pytest.approx(
        -entering.element_tangential_force_n[0], rel=1e-6)
    assert leaving.inner_ring_x_m == pytest.approx(-entering.inner_ring_x_m, rel=1e-6)
    assert leaving.stiffness_n_per_m[0, 1] == pytest.approx(-entering.stiffness_n_per_m[0, 1],
                                                            rel=1e-6)


def test_defect_longer_than_one_spacing_is_always_occupied_and_softer(record_property):
    steps = 120
    # Deep enough that an element over it is unloaded (physics.md D4, F12).
    short = stiffness_sweep(B6205, 1000.0, defect_deg(10.0, 1.0), cage_steps=steps,
                            span_rad=SPACING)
    mid = stiffness_sweep(B6205, 1000.0, defect_deg(30.0, 1.0), cage_steps=steps,
                          span_rad=SPACING)
    long = stiffness_sweep(B6205, 1000.0, defect_deg(50.0, 1.0), cage_steps=steps,
                           span_rad=SPACING)
    assert short.n_in_defect.min() == 0 and short.n_in_defect.max() == 1
    assert mid.n_in_defect.max() == 1
    assert long.n_in_defect.min() >= 1 and long.n_in_defect.max() == 2
    means = [s.mean('k_yy_n_per_m') for s in (short, mid, long)]
    assert means[0] > means[1] > means[2]
    difference = means[0] - means[2]
    record_property('mean_k_yy_10_30_50_deg_n_per_m', means)
    record_property('mean_k_yy_10_minus_50_deg_n_per_m', difference)
    print(f'mean k_yy 10 / 30 / 50 deg: {means[0]:.4g} / {means[1]:.4g} / {means[2]:.4g} N/m; '
          f'10 - 50 deg = {difference:.4g} N/m')
    # Orders of magnitude of physics.md F12 (reference values 9.84e7 vs 6.14e7 N/m).
    assert 8e7 < means[0] < 1.08e8 and 4e7 < means[2] < 8e7
    # The aliased case also sags more (static displacement, D5 (i)).
    assert long.mean('inner_ring_y_m') < short.mean('inner_ring_y_m')
    # The sweep over one spacing has the same mean as the sweep over a revolution.
    full = stiffness_sweep(B6205, 1000.0, defect_deg(50.0, 1.0), cage_steps=9 * steps)
    assert full.mean('k_yy_n_per_m') == pytest.approx(means[2], rel=1e-9)


def test_roller_preset_end_to_end():
    roller = preset('nu209')
    assert roller.load_exponent == pytest.approx(10.0 / 9.0)
    load = 5000.0
    on_line = solve_equilibrium(roller, load)
    straddle = solve_equilibrium(roller, load, cage_angle_rad=0.5 * roller.element_spacing_rad)
    for result in (on_line, straddle):
        # Homogeneity of degree n: k_yy = n Fr / delta_r.
        assert result.stiffness_n_per_m[1, 1] == pytest.approx(
            10.0 / 9.0 * load / -result.inner_ring_y_m, rel=0.01)
    ratio = on_line.max_element_load_n * 14 / load
    assert 4.0 < ratio < 4.3
    sweep = stiffness_sweep(roller, load, OuterRaceDefect.from_mm(3.0, 0.3), cage_steps=200,
                            span_rad=roller.element_spacing_rad)
    assert sweep.k_yy_n_per_m.min() < 0.85 * sweep.k_yy_n_per_m.max()
    assert sweep.n_in_defect.max() == 1
    assert set(sweep.to_dict()) >= {'cage_angle_deg', 'k_yy_n_per_m', 'mean_k_yy_n_per_m'}


@pytest.mark.parametrize('name, clearance_m, load_n, defect', [
    # Light load, large clearance, element on the defect: no contact at the first guess.
    ('6203', 50e-6, 1.0, OuterRaceDefect.from_mm(3.0, 0.3)),
    # Only one or two elements carry a light load through a long off-centre defect.
    ('nu209', 50e-6, 100.0, OuterRaceDefect.from_mm(30.0, 0.3, angle_deg=30.0)),
    ('nu209', 5e-6, 1.0, OuterRaceDefect.from_mm(0.05, 0.02)),
    # Heavy load, a third of the raceway missing, rough floor carrying load.
    ('6203', 0.0, 2e4, OuterRaceDefect.from_mm(30.0, 0.3, roughness_um=3.0)),
])
def test_hard_operating_points_converge_and_balance(name, clearance_m, load_n, defect):
    bearing = preset(name, clearance_m)
    sweep = stiffness_sweep(bearing, load_n, defect, cage_steps=90)
    assert np.all(sweep.residual_n <= 1e-7 * load_n)
    assert np.all(sweep.n_loaded >= 1)
    assert np.all(sweep.k_yy_n_per_m > 0.0)
    for index in (0, 17, 45):
        result = solve_equilibrium(bearing, load_n, sweep.cage_angles_rad[index], defect)
        assert result.inner_ring_y_m == pytest.approx(sweep.inner_ring_y_m[index], rel=1e-6)


# --- bad input --------------------------------------------------------------------------------
@pytest.mark.parametrize('make, field', [
    (lambda: solve_equilibrium(B6205, -10.0), 'load_n'),
    (lambda: solve_equilibrium(B6205, 0.0), 'load_n'),
    (lambda: solve_equilibrium(B6205.with_clearance(20e-6), 0.0), 'radial_clearance_m'),
    # from_mm names the millimetre arguments it was given; the SI fields name themselves.
    (lambda: OuterRaceDefect.from_mm(3.0, -0.3), 'depth_mm'),
    (lambda: OuterRaceDefect.from_mm(-3.0, 0.3), 'length_mm'),
    (lambda: OuterRaceDefect(length_m=-3e-3, depth_m=3e-4), 'length_m'),
    (lambda: solve_equilibrium(B6205, 1000.0, defect=OuterRaceDefect.from_mm(80.0, 0.3)),
     'length_m'),
    (lambda: stiffness_sweep(B6205, 1000.0, OuterRaceDefect.from_mm(75.0, 0.3)), 'length_m'),
    (lambda: stiffness_sweep(B6205, 1000.0, cage_steps=0), 'cage_steps'),
    (lambda: stiffness_sweep(B6205, 1000.0, cage_steps=2.5), 'cage_steps'),
])
def test_bad_input_names_the_field(make, field):
    with pytest.raises(ParameterError) as error:
        make()
    assert error.value.field == field
    assert str(error.value).startswith(field)


def test_non_converged_solve_raises_and_says_so():
    with pytest.raises(ConvergenceError, match=r'did not converge.*residual'):
        solve_equilibrium(B6205, 1000.0, defect=OuterRaceDefect.from_mm(3.0, 0.3),
                          max_iterations=1)
