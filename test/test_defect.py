"""The finite-size outer-race contact kernel of bearing_health.defect (physics.md A3)."""

import math

from bearing_health.bearing import preset
from bearing_health.defect import (defect_profile, kernel_geometry, LOAD_ZONE_ANGLE_RAD,
                                   no_defect_profile, outer_contact, outer_contact_rotated,
                                   outer_contacts, OuterRaceDefect, segment_contact)
from bearing_health.errors import ParameterError
import numpy as np
import pytest

BEARING = preset('6205')
R_O = BEARING.outer_race_radius_m
R = BEARING.element_radius_m
RHO_LOADED = R_O - R + 14e-6    # about the peak deflection at 1 kN (physics.md D3)


def contact(profile, theta, rho):
    """Call the kernel on a profile."""
    return outer_contact(theta, rho, R, profile.params, profile.floor_theta,
                         profile.floor_depth)


def corner_geometry(theta, rho, corner_theta):
    """Return the penetration against a corner point and the unit vector corner -> centre."""
    centre = np.array([rho * math.cos(theta), rho * math.sin(theta)])
    corner = np.array([R_O * math.cos(corner_theta), R_O * math.sin(corner_theta)])
    v = centre - corner
    dist = float(np.hypot(*v))
    radial = np.array([math.cos(theta), math.sin(theta)])
    tangential = np.array([-math.sin(theta), math.cos(theta)])
    return R - dist, float(v @ radial) / dist, float(v @ tangential) / dist


@pytest.mark.parametrize('theta, rho', [(0.3, R_O - R + 10e-6), (-2.0, R_O - R - 5e-6),
                                        (LOAD_ZONE_ANGLE_RAD, R_O - R)])
def test_intact_raceway_is_radial(theta, rho):
    for profile in (no_defect_profile(BEARING), defect_profile(BEARING, None)):
        pen, n_rad, n_tan = contact(profile, theta, rho)
        assert pen == pytest.approx(rho + R - R_O, abs=1e-15)
        assert (n_rad, n_tan) == (-1.0, 0.0)


def test_far_from_the_defect_the_raceway_is_intact():
    profile = defect_profile(BEARING, OuterRaceDefect.from_mm(3.0, 0.3))
    theta = LOAD_ZONE_ANGLE_RAD + math.radians(40.0)
    pen, n_rad, n_tan = contact(profile, theta, RHO_LOADED)
    assert pen == pytest.approx(14e-6, rel=1e-9)
    assert (n_rad, n_tan) == (-1.0, 0.0)


def test_narrow_defect_barely_changes_the_contact():
    length = 0.05e-3
    profile = defect_profile(BEARING, OuterRaceDefect(length, 0.3e-3))
    # Centred: the element bridges the two corners and sags by about L^2 / (8 r).
    pen, n_rad, n_tan = contact(profile, LOAD_ZONE_ANGLE_RAD, RHO_LOADED)
    assert pen == pytest.approx(14e-6 - length ** 2 / (8 * R), abs=2e-8)
    assert n_rad == pytest.approx(-1.0, abs=1e-9) and abs(n_tan) < 1e-9
    # Slightly off-centre: still almost the intact contact, almost radial.
    theta = LOAD_ZONE_ANGLE_RAD + 0.01e-3 / R_O
    pen, n_rad, n_tan = contact(profile, theta, RHO_LOADED)
    assert pen == pytest.approx(14e-6, rel=0.01)
    assert abs(n_tan) < 0.01


def test_long_defect_unloads_the_element_and_the_corners_are_exact():
    defect = OuterRaceDefect.from_mm(3.0, 0.3)
    profile = defect_profile(BEARING, defect)
    pen, _, _ = contact(profile, LOAD_ZONE_ANGLE_RAD, RHO_LOADED)
    assert pen < 0.0
    half = 0.5 * defect.angle_rad(BEARING)
    expected, _, _ = corner_geometry(LOAD_ZONE_ANGLE_RAD, RHO_LOADED, LOAD_ZONE_ANGLE_RAD + half)
    assert pen == pytest.approx(expected, rel=1e-9)
    # physics.md A3: the centre can drop about L^2 / (8 r_eff) (r_eff = r R_o / (R_o - r) on the
    # concave raceway) before it reaches the corners, far more than the 14 um deflection.
    r_eff = R * R_O / (R_O - R)
    assert -pen == pytest.approx(3e-3 ** 2 / (8 * r_eff) - 14e-6, rel=0.05)


@pytest.mark.parametrize('side', ['entry', 'exit'])
def test_corner_force_is_oblique_with_the_right_tangential_sign(side):
    defect = OuterRaceDefect.from_mm(3.0, 0.3)
    profile = defect_profile(BEARING, defect)
    entry, exit_ = profile.params[1], profile.params[2]
    inset = 0.2e-3 / R_O
    theta, corner = (entry + inset, entry) if side == 'entry' else (exit_ - inset, exit_)
    pen, n_rad, n_tan = contact(profile, theta, RHO_LOADED)
    expected_pen, expected_rad, expected_tan = corner_geometry(theta, RHO_LOADED, corner)
    assert pen > 0.0
    assert pen == pytest.approx(expected_pen, rel=1e-9)
    assert n_rad == pytest.approx(expected_rad, rel=1e-9)
    assert n_tan == pytest.approx(expected_tan, rel=1e-9)
    assert n_rad < 0.0 and abs(n_tan) > 0.02
    # Force from the corner towards the centre: forward after the entry corner (behind the
    # element), backward at the exit corner (ahead of it, opposing the motion).
    assert (n_tan > 0.0) if side == 'entry' else (n_tan < 0.0)
    assert n_rad ** 2 + n_tan ** 2 == pytest.approx(1.0)


def test_sloped_edges_support_more_and_mirror():
    sharp = defect_profile(BEARING, OuterRaceDefect.from_mm(8.0, 1.0))
    entry_sloped = defect_profile(BEARING, OuterRaceDefect.from_mm(8.0, 1.0,
                                                                   entry_edge_angle_deg=20.0))
    exit_sloped = defect_profile(BEARING, OuterRaceDefect.from_mm(8.0, 1.0,
                                                                  exit_edge_angle_deg=20.0))
    centre = entry_sloped.params[0]
    offset = entry_sloped.params[1] - centre + 1.77e-3 / R_O   # over the sloped entry wall
    tilts = []
    corner_tilts = []
    for rho in (R_O - R + 0.39e-3, R_O - R + 0.45e-3):
        pen_sharp, rad_sharp, tan_sharp = contact(sharp, centre + offset, rho)
        pen_in, rad_in, tan_in = contact(entry_sloped, centre + offset, rho)
        pen_out, rad_out, tan_out = contact(exit_sloped, centre - offset, rho)
        # The slope holds the element where the sharp edge only touches it with its corner.
        assert pen_in > pen_sharp > 0.0
        tilts.append(math.degrees(math.atan2(tan_in, -rad_in)))
        corner_tilts.append(math.degrees(math.atan2(tan_sharp, -rad_sharp)))
        # The exit wall is the mirror image of the entry wall.
        assert pen_out == pytest.approx(pen_in, rel=1e-9)
        assert rad_out == pytest.approx(rad_in, rel=1e-9)
        assert tan_out == pytest.approx(-tan_in, rel=1e-9)
    # A flat 20 degree wall pushes along its fixed normal, about 20 degrees from radial,
    # whatever the element's radial position; a corner's direction follows the centre.
    assert tilts[0] == pytest.approx(tilts[1], abs=1e-6)
    assert tilts[0] == pytest.approx(20.0, abs=2.0)
    assert abs(corner_tilts[1] - corner_tilts[0]) > 0.2
    # Just past the corner, with the element still high, both edges touch it at the corner only
    # (its surface there is flatter than the 20 degree wall).
    theta = entry_sloped.params[1] + 0.3e-3 / R_O
    assert contact(entry_sloped, theta, RHO_LOADED) == contact(sharp, theta, RHO_LOADED)


def test_walls_longer_than_the_defect_are_refused():
    defect = OuterRaceDefect.from_mm(1.0, 0.5, entry_edge_angle_deg=20.0)
    with pytest.raises(ParameterError) as error:
        defect_profile(BEARING, defect)
    assert error.value.field == 'entry_edge_angle_deg'
    with pytest.raises(ParameterError) as error:
        defect_profile(BEARING, OuterRaceDefect.from_mm(75.0, 0.3))
    assert error.value.field == 'length_m'


def test_element_reaches_the_floor_of_a_long_shallow_defect():
    depth = 0.05e-3
    profile = defect_profile(BEARING, OuterRaceDefect(10e-3, depth))
    rho = R_O - R + depth + 10e-6
    pen, n_rad, n_tan = contact(profile, LOAD_ZONE_ANGLE_RAD, rho)
    assert pen == pytest.approx(10e-6, rel=1e-6)
    assert (n_rad, n_tan) == (-1.0, 0.0)


def test_roughness_is_reproducible_by_seed():
    def floor(seed, rms_um=10.0):
        defect = OuterRaceDefect.from_mm(10.0, 0.1, roughness_um=rms_um, roughness_seed=seed)
        return defect_profile(BEARING, defect)

    a, b, c = floor(7), floor(7), floor(8)
    np.testing.assert_array_equal(a.floor_depth, b.floor_depth)
    assert not np.allclose(a.floor_depth, c.floor_depth)
    assert np.std(a.floor_depth) == pytest.approx(10e-6, rel=0.4)
    assert np.mean(a.floor_depth) == pytest.approx(0.1e-3, abs=5e-6)
    assert np.all(a.floor_depth >= 0.1 * 0.1e-3)
    np.testing.assert_array_equal(floor(7, 0.0).floor_depth, 0.1e-3)
    # The kernel follows the rough floor.
    theta = LOAD_ZONE_ANGLE_RAD + 0.4e-3 / R_O
    rho = R_O - R + 0.14e-3
    pen, _, _ = contact(a, theta, rho)
    assert pen == pytest.approx(rho + R - R_O - np.interp(theta, a.floor_theta, a.floor_depth),
                                rel=1e-9)


def test_vectorised_kernel_matches_the_scalar_one():
    profile = defect_profile(BEARING, OuterRaceDefect.from_mm(3.0, 0.3, angle_deg=5.0))
    theta = LOAD_ZONE_ANGLE_RAD + np.linspace(-0.2, 0.3, 41)
    rho = np.full(41, RHO_LOADED)
    pen, n_rad, n_tan = outer_contacts(theta, rho, R, profile.params, profile.floor_theta,
                                       profile.floor_depth)
    for j in range(41):
        assert (pen[j], n_rad[j], n_tan[j]) == contact(profile, theta[j], rho[j])


def _reference_segment(rho, theta, a_theta, a_rad, b_theta, b_rad):
    """Distance contact of the circle with segment AB, plain global Cartesian geometry."""
    centre = np.array([rho * math.cos(theta), rho * math.sin(theta)])
    a = a_rad * np.array([math.cos(a_theta), math.sin(a_theta)])
    b = b_rad * np.array([math.cos(b_theta), math.sin(b_theta)])
    t = float(np.clip((centre - a) @ (b - a) / ((b - a) @ (b - a)), 0.0, 1.0))
    v = centre - (a + t * (b - a))
    dist = float(np.hypot(*v))
    radial = np.array([math.cos(theta), math.sin(theta)])
    tangential = np.array([-math.sin(theta), math.cos(theta)])
    return R - dist, float(v @ radial) / dist, float(v @ tangential) / dist


def _reference_contact(profile, theta, rho):
    """Return the minimum-distance contact of physics.md A3 written out directly (slow)."""
    centre, entry, exit_, wall_a, wall_b, depth, radius = profile.params[:7]
    theta = centre + (theta - centre + math.pi) % (2 * math.pi) - math.pi
    intact = rho + R - radius
    candidates = []
    if theta <= entry or theta >= exit_:
        candidates.append((intact, -1.0, 0.0))
    candidates.append(_reference_segment(rho, theta, entry, radius, wall_a, radius + depth))
    candidates.append(_reference_segment(rho, theta, wall_b, radius + depth, exit_, radius))
    if wall_a < theta < wall_b:
        floor = np.interp(theta, profile.floor_theta, profile.floor_depth)
        candidates.append((rho + R - radius - floor, -1.0, 0.0))
    best = max(pen for pen, _, _ in candidates)
    if best <= 0.0:
        return best, -1.0, 0.0
    direction = sum(pen * np.array([n_r, n_t]) for pen, n_r, n_t in candidates if pen > 0.0)
    direction = direction / np.hypot(*direction)
    return best, float(direction[0]), float(direction[1])


@pytest.mark.parametrize('defect', [
    OuterRaceDefect.from_mm(2.0, 0.3), OuterRaceDefect.from_mm(3.0, 0.3, angle_deg=-20.0),
    OuterRaceDefect.from_mm(8.0, 1.0, entry_edge_angle_deg=20.0, exit_edge_angle_deg=40.0),
    OuterRaceDefect.from_mm(10.0, 0.1, roughness_um=10.0, roughness_seed=3),
    OuterRaceDefect.from_mm(5.0, 0.05, angle_deg=170.0, exit_edge_angle_deg=30.0)])
def test_kernel_matches_the_direct_geometry_and_the_rotated_fast_path(defect):
    # The kernel works in the element's frame with precomputed corners (and the fast path with
    # a caller's cosine / sine): both must give the plain Cartesian geometry to round-off.
    profile = defect_profile(BEARING, defect)
    geom = kernel_geometry(profile.params, profile.floor_depth)
    rng = np.random.default_rng(11)
    half = 0.5 * defect.angle_rad(BEARING)
    checked = 0
    for _ in range(400):
        theta = profile.params[0] + rng.uniform(-1.3, 1.3) * (half + 0.02)
        rho = R_O - R + rng.uniform(-20e-6, defect.depth_m + 20e-6)
        expected = _reference_contact(profile, theta, rho)
        got = contact(profile, theta, rho)
        rel = (theta - profile.params[0] + math.pi) % (2 * math.pi) - math.pi
        fast = outer_contact_rotated(rel, math.cos(rel), math.sin(rel), rho, R, geom,
                                     profile.floor_theta, profile.floor_depth)
        for result in (got, fast[:3]):
            assert result[0] == pytest.approx(expected[0], abs=1e-15)
            if expected[0] > 1e-12:
                assert result[1] == pytest.approx(expected[1], abs=1e-9)
                assert result[2] == pytest.approx(expected[2], abs=1e-9)
                checked += 1
        # The fast path's extra value is the exit wall segment on its own.
        wall = segment_contact(rho, R, theta, profile.params[4],
                               profile.params[6] + profile.params[5], profile.params[2],
                               profile.params[6])[0]
        if abs(rel) < half + 2 * R / R_O:
            assert fast[3] == pytest.approx(wall, abs=1e-15)
    assert checked > 50
