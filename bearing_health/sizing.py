"""
Outer-race defect size from the entry-to-exit event gap: baseline, path-corrected, aliasing.

Baseline (physics.md C1.6, Sawalhi & Randall): L = Delta t * pi d BSF = Delta theta * R_o with
Delta theta = omega_c Delta t the cage angle between the events.

Corrected (physics.md A3, C2, reconstruction of Moazen-ahmadi's path / load methods): the
element centre moves on a circle of radius rho = dm/2. It is de-stressed after pivoting over
the entry corner by Delta_en = sqrt((2 r h_en - h_en^2) / (rho R_o)), h_en being the radial
approach of the loaded element (inner + outer Hertz deflection + clearance share, from the
quasi-static solution at the running load). Until the overlap h_en + y - Delta^-1(phi) closes
it stays pinched between the inner ring, which falls by y(t) towards its unloaded equilibrium,
and the receding corner, and it leaves with the speed of that balance. It then flies under
centrifugal force and gravity, h(s) = h_rel + h' s + s^2/dm + g_r s^2 / (2 v^2) (v = omega_c
dm / 2), and strikes the exit corner when the remaining angle is Delta_ex = sqrt((2 r h - h^2)
/ (rho R_o)), before its centre reaches the edge. The defect angle is theta_d = Delta theta +
phi_marker + Delta_ex, where phi_marker is the release angle when the entry event marks the end
of the de-stress (the AR-whitened entry pulse sits where the Hertz load curve ends with an
infinite slope change) and 0 when it marks its onset.

Aliasing (physics.md D5): timing gives theta_d mod phi (phi = 2 pi / Z). The decision uses
features timing cannot give; see :func:`aliasing_decision`.
"""

from dataclasses import dataclass, field
import functools
import math

from bearing_health.bearing import cage_speed_rad_s, STANDARD_GRAVITY_M_S2
from bearing_health.errors import ParameterError, require_range
import numpy as np

ENTRY_MARKERS = ('completion', 'onset')
# The largest radial load the deflections are solved for, N.
MAX_LOAD_N = 1e7
# Shallowest spall floor the size uncertainty allows for when the depth is not given: the
# free-flight drop of a long spall's element can be stopped by the floor (A3), which timing
# does not see; an early spall is about 0.1 mm deep.
SHALLOW_FLOOR_M = 1e-4
# Deepest floor the unaliased (longer than one spacing) size allows for when the depth is not
# given: a deep spall, about 1 mm (the one-spacing decision's default depth).
DEEP_FLOOR_M = 1e-3


@dataclass(frozen=True)
class OperatingDeflections:
    """
    Quasi-static deflections the path model needs (metres, newtons).

    ``approach_m``: radial approach of the most loaded element, inner + outer Hertz deflection
    (its centre's radial offset from the unloaded position once it leaves the outer race).
    ``inner_ring_extra_drop_m``: extra inner-ring descent along the load line while that element
    is unloaded by the defect. ``max_element_load_n``: its load. ``inner_share``: the inner
    contact's part of the approach, delta_i / (delta_i + delta_o) (the element centre moves
    out by the inner contact's relief as the corner falls away beneath it).
    """

    approach_m: float
    inner_ring_extra_drop_m: float
    max_element_load_n: float
    unloaded_stiffness_n_per_m: float = float('nan')
    source: str = 'quasistatic'
    inner_share: float = 0.5


def operating_deflections(bearing, load_n, defect_centre_angle_rad=0.0):
    """
    Deflections at a radial load from the quasi-static solver (physics.md D1, C2 "SHM").

    The element on the defect (assumed at ``defect_centre_angle_rad`` from the load-zone
    centre) carries Q_j with approach delta_j; with that element unloaded the inner ring descends
    a further Delta_ir.
    """
    load_n = require_range('load_n', load_n, 0.0, MAX_LOAD_N, low_inclusive=False)
    from bearing_health import quasistatic
    from bearing_health.defect import OuterRaceDefect
    intact = quasistatic.solve_equilibrium(bearing, load_n, cage_angle_rad=defect_centre_angle_rad)
    j = int(np.argmin(np.abs(np.angle(np.exp(1j * (
        intact.element_angles_rad - (-0.5 * math.pi + defect_centre_angle_rad)))))))
    inner = float(intact.element_inner_approach_m[j])
    approach = max(float(inner + intact.element_outer_approach_m[j]), 0.0)
    share = inner / approach if approach > 0.0 else 0.5
    # The same element inside a deep spall of one quarter spacing: the ring's extra descent.
    length = 0.25 * bearing.element_spacing_rad * bearing.outer_race_radius_m
    spall = OuterRaceDefect(length_m=length, depth_m=min(1e-3, 0.2 * bearing.element_radius_m),
                            centre_angle_rad=defect_centre_angle_rad)
    drop0 = -(intact.inner_ring_y_m)
    try:
        loaded = quasistatic.solve_equilibrium(bearing, load_n,
                                               cage_angle_rad=defect_centre_angle_rad,
                                               defect=spall,
                                               initial_displacement_m=(intact.inner_ring_x_m,
                                                                       intact.inner_ring_y_m))
        extra = max(0.0, -(loaded.inner_ring_y_m) - drop0)
        k_unloaded = float(loaded.stiffness_n_per_m[1, 1])
    except Exception:  # noqa: B902 - a failed solve only loses the ring-motion terms
        extra, k_unloaded = 0.0, float(intact.stiffness_n_per_m[1, 1])
    return OperatingDeflections(approach, extra, float(intact.element_loads_n[j]), k_unloaded,
                                inner_share=float(np.clip(share, 0.0, 1.0)))


def corner_angle_rad(bearing, h_m):
    """Angle (rad) between centre and corner at contact for radial offset h: A3 Delta(h)."""
    r = bearing.element_radius_m
    h = min(max(h_m, 0.0), r)
    rho = 0.5 * bearing.pitch_diameter_m
    return math.sqrt(max(2.0 * r * h - h * h, 0.0) / (rho * bearing.outer_race_radius_m))


def corner_offset_m(bearing, angle_rad):
    """Inverse of :func:`corner_angle_rad`: the radial offset h (m) with Delta(h) = angle."""
    r = bearing.element_radius_m
    rho = 0.5 * bearing.pitch_diameter_m
    q = angle_rad * angle_rad * rho * bearing.outer_race_radius_m
    if q >= r * r:
        return r
    return r - math.sqrt(r * r - q)


@dataclass(frozen=True)
class PathCorrection:
    """
    The pieces of the corrected size.

    ``entry_pivot_rad``: the entry marker's angle from the de-stress onset (the release angle
    for a 'completion' marker, 0 for 'onset'); ``exit_shortfall_rad``: the angle between the
    strike and the exit edge; ``flight_m``: the free flight's path; ``drop_at_strike_m`` and
    ``radial_speed_m_s``: the centre's drop and outward speed at the strike (after a landing
    on the floor, the height whose corner angle is the shortfall, and 0);
    ``exit_shortfall_sd_rad``: the shortfall's spread when the element landed on the floor
    before the strike (its height is then unknown within the depth; 0 otherwise).
    """

    entry_pivot_rad: float
    exit_shortfall_rad: float
    flight_m: float
    drop_at_strike_m: float
    radial_speed_m_s: float = 0.0
    exit_shortfall_sd_rad: float = 0.0


def landed_shortfall_rad(bearing, depth_m, since_landing_s, landing_speed_m_s, points=32):
    """
    Return ``(mean, sd)`` of the exit shortfall (rad) of an element that landed on the floor.

    Just landed, the element lies on the floor of the spall of ``depth_m``: the at-rest
    corner angle Delta(depth) (A3). Then it rebounds between the floor and the inner ring,
    and its height at the strike is unknown: the simulator's elements strike the exit corner
    at 0.25-0.85 x the depth in 6 mm spalls, and near rest in 10-12 mm ones (the rebounds
    die out). So the shortfall lies between the at-rest value and the mean over a height
    uniform within the depth (midpoint rule); it is taken in the middle, with half that range
    as its spread, reached once the element could have rebounded through the depth at its
    landing speed (a linear ramp from the landing, so the size is continuous there).
    """
    rest = corner_angle_rad(bearing, depth_m)
    uniform = float(np.mean([corner_angle_rad(bearing, (k + 0.5) / points * depth_m)
                             for k in range(points)]))
    rebound_s = depth_m / max(landing_speed_m_s, 1e-9)
    half = 0.5 * (rest - uniform) * min(max(since_landing_s, 0.0) / rebound_s, 1.0)
    return rest - half, half


def _corner_rate(bearing, omega_c, h_m):
    """Speed (m/s) at which a receding corner lets the element centre descend, dh/dt (A3)."""
    r = bearing.element_radius_m
    rho_ro = 0.5 * bearing.pitch_diameter_m * bearing.outer_race_radius_m
    angle = corner_angle_rad(bearing, h_m)
    return omega_c * angle * rho_ro / max(r - min(h_m, r), 1e-9)


def _release(bearing, omega_c, deflections, ring_drop_m, ring_omega, exponent, t_end_s):
    """
    Follow the element over the entry corner until it is released, or until ``t_end_s``.

    The element stays pinched between the inner ring and the receding corner while their
    overlap h_en + y - h_c(t) is positive (h_c = Delta^-1(omega_c t), A3). Its load falls as
    (overlap / h_en)^n, and the inner ring follows the lost load as a shaft-on-bearing mode,
    y'' = w^2 (Delta_ir (1 - Q / Q_0) - y) (physics.md C2 "SHM"). The light element sits where
    the two contacts balance, h_e = s h_c + (1 - s)(h_en + y) (s: the inner contact's share
    of the approach), so it leaves with s h_c' + (1 - s) y' when the overlap closes.

    Returns ``(t_s, h_m, speed_m_s, released)``: the time from the de-stress onset, the
    centre's drop, its outward speed and whether the overlap closed before ``t_end_s``.
    """
    h_en = deflections.approach_m
    s = deflections.inner_share
    if not math.isfinite(h_en) or h_en >= 0.5 * bearing.element_radius_m:
        raise ParameterError('approach_m', h_en,
                             'a finite approach under half the element radius, metres')
    if h_en <= 0.0:
        return 0.0, 0.0, 0.0, True
    t_pivot = corner_angle_rad(bearing, h_en) / omega_c
    # Steps well inside the semi-implicit Euler limit w dt < 2 of the ring's mode.
    dt = 1.5 * t_pivot / 64 if ring_omega <= 0.0 else min(1.5 * t_pivot / 64, 0.1875 / ring_omega)
    t, y, dy = 0.0, 0.0, 0.0
    while True:
        h_c = corner_offset_m(bearing, omega_c * t)
        overlap = h_en + y - h_c
        # (A ring still falling after 20 pivots has no release to wait for: stop there.)
        if overlap <= 0.0 or t >= t_end_s or t > 20.0 * t_pivot:
            released = overlap <= 0.0 or t > 20.0 * t_pivot
            h_e = h_c if released else s * h_c + (1.0 - s) * (h_en + y)
            speed = s * _corner_rate(bearing, omega_c, h_c) + (1.0 - s) * dy
            return t, h_e, speed, released
        step = min(dt, t_end_s - t)
        if ring_omega > 0.0:
            target = ring_drop_m * (1.0 - (overlap / h_en) ** exponent)
            dy += step * ring_omega ** 2 * (target - y)  # semi-implicit Euler
            y += step * dy
        t += step


@functools.lru_cache(maxsize=64)
def _full_release(bearing, omega_c, deflections, ring_drop_m, ring_omega, exponent):
    """:func:`_release` to the release itself (cached: one operating point asks repeatedly)."""
    return _release(bearing, omega_c, deflections, ring_drop_m, ring_omega, exponent, math.inf)


def _ring_motion(bearing, deflections, defect_centre_angle_rad, shaft_mass_kg):
    """Inner-ring extra drop along the element (m), its mode (rad/s) and the load exponent."""
    drop = max(deflections.inner_ring_extra_drop_m * math.cos(defect_centre_angle_rad), 0.0)
    k = deflections.unloaded_stiffness_n_per_m
    ring_omega = math.sqrt(k / shaft_mass_kg) if drop > 0.0 and math.isfinite(k) and k > 0.0 \
        else 0.0
    return drop, ring_omega, bearing.load_exponent


def release_time_s(bearing, shaft_hz, deflections, defect_centre_angle_rad=0.0,
                   shaft_mass_kg=1.0):
    """Time (s) from the de-stress onset to the element's release from the entry corner."""
    shaft_mass_kg = require_range('shaft_mass_kg', shaft_mass_kg, 0.0, 1e5, low_inclusive=False)
    omega_c = cage_speed_rad_s(bearing, shaft_hz)
    ring = _ring_motion(bearing, deflections, defect_centre_angle_rad, shaft_mass_kg)
    return _full_release(bearing, omega_c, deflections, *ring)[0]


def path_correction(bearing, gap_angle_rad, shaft_hz, deflections, entry_marker='completion',
                    depth_m=None, defect_centre_angle_rad=0.0, extra_spacings=0,
                    shaft_mass_kg=1.0):
    """
    Return the :class:`PathCorrection` for a measured cage-angle gap (physics.md A3, C2).

    From the de-stress onset the element is pinched between the inner ring and the receding
    entry corner (:func:`_release`); the inner ring falls towards its new equilibrium (extra
    drop Delta_ir, quasi-static) as a shaft-on-bearing mode, w = sqrt(k_yy,unloaded /
    m_shaft). Released, the element flies on with its release speed under centrifugal force
    and gravity (A3 free flight) and strikes the exit corner when the remaining angle is
    Delta(h). ``extra_spacings`` adds whole element spacings (the aliased, longer reading);
    ``depth_m`` caps h at the floor.
    """
    if entry_marker not in ENTRY_MARKERS:
        raise ParameterError('entry_marker', entry_marker, f'one of {ENTRY_MARKERS}')
    shaft_mass_kg = require_range('shaft_mass_kg', shaft_mass_kg, 0.0, 1e5, low_inclusive=False)
    omega_c = cage_speed_rad_s(bearing, shaft_hz)
    ring = _ring_motion(bearing, deflections, defect_centre_angle_rad, shaft_mass_kg)
    gap_angle = gap_angle_rad + extra_spacings * bearing.element_spacing_rad
    t_rel = _full_release(bearing, omega_c, deflections, *ring)[0]
    phi_marker = omega_c * t_rel if entry_marker == 'completion' else 0.0
    t_strike = (gap_angle + phi_marker) / omega_c  # from the de-stress onset
    h, speed, tau = _drop(bearing, omega_c, deflections, ring, defect_centre_angle_rad, t_strike)
    v = omega_c * 0.5 * bearing.pitch_diameter_m
    if depth_m is not None and h > depth_m:  # landed on the floor before the strike
        t_land, landing_speed = _landing(bearing, omega_c, deflections, ring,
                                         defect_centre_angle_rad, depth_m)
        shortfall, spread = landed_shortfall_rad(bearing, depth_m, t_strike - t_land,
                                                 landing_speed)
        return PathCorrection(phi_marker, shortfall, v * tau, corner_offset_m(bearing, shortfall),
                              0.0, spread)
    return PathCorrection(phi_marker, corner_angle_rad(bearing, h), v * tau, h, speed)


def _flight_accel_m_s2(bearing, omega_c, defect_centre_angle_rad):
    """Outward acceleration of a free element: centrifugal and gravity (A1 ball equation)."""
    v = omega_c * 0.5 * bearing.pitch_diameter_m
    psi = -0.5 * math.pi + defect_centre_angle_rad
    return 2.0 * v * v / bearing.pitch_diameter_m - STANDARD_GRAVITY_M_S2 * math.sin(psi)


def _landing(bearing, omega_c, deflections, ring, defect_centre_angle_rad, depth_m):
    """Return ``(t_s, speed_m_s)``: when (from the de-stress onset) the drop reaches a floor."""
    t_rel, h, speed, _ = _full_release(bearing, omega_c, deflections, *ring)
    if h >= depth_m:  # already as deep at the release
        return t_rel, speed
    accel = _flight_accel_m_s2(bearing, omega_c, defect_centre_angle_rad)
    if abs(accel) < 1e-12:
        tau = (depth_m - h) / max(speed, 1e-12)
    else:  # h + speed tau + accel tau^2 / 2 = depth (the A3 free flight of :func:`_drop`)
        tau = (-speed + math.sqrt(max(speed * speed + 2.0 * accel * (depth_m - h), 0.0))) / accel
    return t_rel + tau, speed + accel * tau


def _drop(bearing, omega_c, deflections, ring, defect_centre_angle_rad, t_s):
    """
    Return ``(h_m, speed_m_s, flight_s)``: the centre's drop in a deep spall at ``t_s``.

    ``t_s`` counts from the de-stress onset: pinched on the entry corner to the release
    (:func:`_release`), then the A3 free flight under centrifugal force and gravity.
    """
    t_rel, h, speed, released = _full_release(bearing, omega_c, deflections, *ring)
    if t_rel > t_s:  # still pinched on the entry corner
        t_rel, h, speed, released = _release(bearing, omega_c, deflections, *ring, t_s)
    tau = max(t_s - t_rel, 0.0) if released else 0.0
    accel = _flight_accel_m_s2(bearing, omega_c, defect_centre_angle_rad)
    return h + speed * tau + 0.5 * accel * tau * tau, speed + accel * tau, tau


def flight_drop_m(bearing, time_s, shaft_hz, deflections, defect_centre_angle_rad=0.0,
                  shaft_mass_kg=1.0):
    """
    Drop (m) of the element centre ``time_s`` after the de-stress onset, in a deep spall.

    The path model of :func:`path_correction` (physics.md A3): where an element lands on the
    spall's floor at that time, this is the spall's depth (the three-event path: entry,
    floor landing, exit).
    """
    omega_c = cage_speed_rad_s(bearing, shaft_hz)
    ring = _ring_motion(bearing, deflections, defect_centre_angle_rad, shaft_mass_kg)
    return _drop(bearing, omega_c, deflections, ring, defect_centre_angle_rad, time_s)[0]


def hertz_impact_time_s(mass_kg, constant, exponent, approach_speed_m_s):
    """
    Duration (s) of an impact of a mass on a contact F = K delta^n at an approach speed.

    Energy balance 1/2 m v^2 = K delta_m^(n+1) / (n+1) gives the largest approach delta_m, and
    T = (2 delta_m / v) int_0^1 (1 - u^(n+1))^(-1/2) du = (2 delta_m / v) Gamma(1/p + 1)
    Gamma(1/2) / Gamma(1/p + 1/2), p = n + 1 (Johnson, Contact Mechanics, 11.4: 2.94
    delta_m / v for a Hertz point contact).
    """
    if not approach_speed_m_s > 0.0:
        return 0.0
    p = exponent + 1.0
    delta_m = (p * mass_kg * approach_speed_m_s ** 2 / (2.0 * constant)) ** (1.0 / p)
    shape = math.gamma(1.0 / p + 1.0) * math.sqrt(math.pi) / math.gamma(1.0 / p + 0.5)
    return 2.0 * delta_m / approach_speed_m_s * shape


def exit_climb_s(bearing, gap_angle_rad, shaft_hz, deflections, depth_m=None,
                 defect_centre_angle_rad=0.0):
    """
    Time (s) from the element's first exit-corner touch to its re-stress (A3 Delta(h)).

    It strikes the corner Delta(h) before the edge, h its drop then (:func:`path_correction`
    from the de-stress onset, floored at ``depth_m``), and the cage carries it up the corner
    at the cage speed until it is pinched against the inner ring again, at the ring's extra
    drop plus the Hertz approach: its rebounds fill that time after the exit marker (several
    ms at 300 rpm for a 1 mm drop).
    """
    strike = path_correction(bearing, gap_angle_rad, shaft_hz, deflections, 'onset', depth_m,
                             defect_centre_angle_rad)
    loaded = deflections.inner_ring_extra_drop_m + deflections.approach_m
    climb = corner_angle_rad(bearing, strike.drop_at_strike_m) - corner_angle_rad(bearing, loaded)
    return max(climb, 0.0) / cage_speed_rad_s(bearing, shaft_hz)


def exit_burst_delay_s(bearing, gap_s, shaft_hz, deflections, entry_marker='onset',
                       depth_m=None, defect_centre_angle_rad=0.0, shaft_mass_kg=1.0):
    """
    Time (s) from the first exit-corner contact to the re-stress burst a vibration shows.

    The first touch is light: the element rebounds from the corner within one Hertzian impact
    and is driven back onto it, and the burst of the re-stress builds from there (the
    multi-impulse re-stress of Singh et al. 2014). The delay is taken as one impact time of
    the element on the corner (:func:`hertz_impact_time_s`, outer contact constant) at the
    normal approach speed on the corner, (v x_c + h' (r - h)) / r (x_c = sqrt(2 r h - h^2),
    h and the radial flight speed h' at the strike from :func:`path_correction`).
    """
    from bearing_health.contact import contact_stiffness
    omega_c = cage_speed_rad_s(bearing, shaft_hz)
    corr = path_correction(bearing, omega_c * gap_s, shaft_hz, deflections, entry_marker,
                           depth_m, defect_centre_angle_rad, shaft_mass_kg=shaft_mass_kg)
    r = bearing.element_radius_m
    h = min(max(corr.drop_at_strike_m, 0.0), r)
    x_c = math.sqrt(max(2.0 * r * h - h * h, 0.0))
    speed = (omega_c * 0.5 * bearing.pitch_diameter_m * x_c + corr.radial_speed_m_s * (r - h)) / r
    stiffness = contact_stiffness(bearing)
    return hertz_impact_time_s(bearing.element_mass_kg, stiffness.outer, stiffness.exponent,
                               speed)


@dataclass
class SizeEstimate:
    """
    Defect size from the event gap.

    Lengths in metres on the outer raceway (at R_o = (dm + d)/2), angles in radians.
    """

    gap_angle_rad: float
    baseline_m: float
    corrected_m: float
    uncertainty_m: float
    baseline_unaliased_m: float
    corrected_unaliased_m: float
    beyond_one_spacing: bool
    aliasing_score: float
    correction: PathCorrection
    details: dict = field(default_factory=dict)

    @property
    def reported_m(self):
        """Corrected size with the aliasing decision applied, metres."""
        return self.corrected_unaliased_m if self.beyond_one_spacing else self.corrected_m

    @property
    def reported_baseline_m(self):
        """Baseline size with the aliasing decision applied, metres."""
        return self.baseline_unaliased_m if self.beyond_one_spacing else self.baseline_m


def baseline_size_m(bearing, gap_s, shaft_hz):
    """Uncorrected size L = Delta t * pi d BSF = omega_c Delta t R_o, metres (C1.6)."""
    return cage_speed_rad_s(bearing, shaft_hz) * gap_s * bearing.outer_race_radius_m


def corrected_size_m(bearing, gap_s, shaft_hz, deflections, entry_marker='completion',
                     depth_m=None, defect_centre_angle_rad=0.0, extra_spacings=0,
                     shaft_mass_kg=1.0):
    """Path-corrected size (metres) and its :class:`PathCorrection` (C2 theta_d formula)."""
    gap_angle = cage_speed_rad_s(bearing, shaft_hz) * gap_s
    corr = path_correction(bearing, gap_angle, shaft_hz, deflections, entry_marker, depth_m,
                           defect_centre_angle_rad, extra_spacings, shaft_mass_kg)
    theta = (gap_angle + extra_spacings * bearing.element_spacing_rad + corr.entry_pivot_rad
             + corr.exit_shortfall_rad)
    return theta * bearing.outer_race_radius_m, corr


def estimate_size(bearing, gap_s, gap_spread_s, shaft_hz, deflections, passes_used,
                  entry_marker='completion', depth_m=None, defect_centre_angle_rad=0.0,
                  aliasing=None, sample_period_s=None, shaft_mass_kg=1.0,
                  model_fraction=0.2, event_timing_s=None, exit_delay_s=0.0):
    """
    Baseline and corrected size with uncertainty and the aliasing decision.

    ``aliasing`` is ``(beyond_one_spacing, score)`` from :func:`aliasing_decision` (None: not
    beyond). The uncertainty combines the standard error of the mean gap, the event markers'
    own timing uncertainty ``event_timing_s`` (None: a quarter sample) carried through the
    corrected size's sensitivity to the gap (large for short spalls, where the correction
    grows with the gap), and the change of the correction when the deflections and the shaft
    mass are off by +-``model_fraction``, and, when ``depth_m`` is None, half the change when
    a :data:`SHALLOW_FLOOR_M` floor stops the element's drop (for the unaliased size, landed
    on a floor between that and :data:`DEEP_FLOOR_M`). ``uncertainty_m`` is the reported
    size's (the unaliased one's when ``aliasing`` says beyond). ``exit_delay_s``
    (:func:`exit_burst_delay_s`) is taken off the gap for the corrected sizes: the path model
    predicts the first contact.

    A spall shorter than the element's corner reach at its Hertz approach, Delta(approach)
    (physics.md A3), is bridged: the element's contact reaches the exit corner as it enters,
    without an impact, and its load passes from the entry to the exit corner as its centre
    crosses the spall's middle, where the vibration shows the exit (simulated 0.4-1.5 mm
    spalls at 2-5 kN and 600-1800 rpm read the exit within 0.015-0.05 mm of the middle, the
    first touch at 0-0.74 mm). When twice the baseline is under that reach and under the path
    model's size, it is the size (``details['bridging']``; 'onset' marker only), with half
    the difference from the path model's reading as its model uncertainty (the size jumps by
    that at the reach). Up to twice the reach a centred element still touches both corners,
    but it first touches the exit corner on its way in, and either event can be read (1 mm at
    5 kN read either way at 15 dB): those keep the path model.
    """
    args = (entry_marker, depth_m, defect_centre_angle_rad)
    base = baseline_size_m(bearing, gap_s, shaft_hz)
    measured_gap_s = gap_s
    gap_s = max(gap_s - exit_delay_s, 0.0)  # to the first contact, for the path model
    corr_m, corr = corrected_size_m(bearing, gap_s, shaft_hz, deflections, *args,
                                    shaft_mass_kg=shaft_mass_kg)
    spacing_m = bearing.element_spacing_rad * bearing.outer_race_radius_m
    # Beyond one spacing the element's free-flight drop (about (phi R_o)^2 / dm, A3: 6.5 mm on
    # the 6205) exceeds any spall's depth: it has landed when it strikes, so an unknown depth
    # takes the mean of the landed readings on a shallow and on a deep floor, and half their
    # difference as its uncertainty.
    floors = (depth_m,) if depth_m is not None else (SHALLOW_FLOOR_M, DEEP_FLOOR_M)
    longs = [corrected_size_m(bearing, gap_s, shaft_hz, deflections, entry_marker, floor,
                              defect_centre_angle_rad, extra_spacings=1,
                              shaft_mass_kg=shaft_mass_kg) for floor in floors]
    long_m = 0.5 * (longs[0][0] + longs[-1][0])
    long_floor_m = 0.5 * abs(longs[-1][0] - longs[0][0])
    long_landed_m = max(c.exit_shortfall_sd_rad for _, c in longs) * bearing.outer_race_radius_m
    speed = cage_speed_rad_s(bearing, shaft_hz) * bearing.outer_race_radius_m
    sem_s = 1.2533 * gap_spread_s / math.sqrt(max(passes_used, 1))
    timing_s = event_timing_s if event_timing_s is not None else 0.25 * (sample_period_s or 0.0)
    timing_m = 0.0
    if timing_s > 0.0:
        ends = [corrected_size_m(bearing, max(gap_s + sign * timing_s, 0.0), shaft_hz,
                                 deflections, *args, shaft_mass_kg=shaft_mass_kg)[0]
                for sign in (-1.0, 1.0)]
        timing_m = 0.5 * abs(ends[1] - ends[0])
    spread = []
    for factor in (1.0 - model_fraction, 1.0 + model_fraction):
        changed = OperatingDeflections(factor * deflections.approach_m,
                                       factor * deflections.inner_ring_extra_drop_m,
                                       deflections.max_element_load_n,
                                       deflections.unloaded_stiffness_n_per_m,
                                       inner_share=deflections.inner_share)
        spread.append(corrected_size_m(bearing, gap_s, shaft_hz, changed, *args,
                                       shaft_mass_kg=factor * shaft_mass_kg)[0])
    model = 0.5 * abs(spread[1] - spread[0])
    floor_m = 0.0
    if depth_m is None:
        floored = corrected_size_m(bearing, gap_s, shaft_hz, deflections, entry_marker,
                                   SHALLOW_FLOOR_M, defect_centre_angle_rad,
                                   shaft_mass_kg=shaft_mass_kg)[0]
        floor_m = 0.5 * abs(corr_m - floored)
    landed_m = corr.exit_shortfall_sd_rad * bearing.outer_race_radius_m
    reach_m = corner_angle_rad(bearing, deflections.approach_m) * bearing.outer_race_radius_m
    beyond, score = aliasing if aliasing is not None else (False, float('nan'))
    # (A spall longer than one spacing bridges nothing, however short its aliased gap.)
    bridging = entry_marker == 'onset' and not beyond and 2.0 * base < min(corr_m, reach_m)
    gap_m = speed * sem_s  # the mean gap's standard error along the raceway
    if bridging:
        # A bridging element: the exit reading is its load switch at the spall's middle, so
        # the size is twice the distance from the entry (and so are its timing errors). Near
        # the reach either event can be read: half the two readings' difference (the jump at
        # the regime's edge) is the model term.
        model = 0.5 * (corr_m - 2.0 * base)
        corr_m = 2.0 * base
        corr = PathCorrection(0.0, base / bearing.outer_race_radius_m, 0.0,
                              corner_offset_m(bearing, base / bearing.outer_race_radius_m))
        gap_m, timing_m, floor_m, landed_m = 2.0 * gap_m, 2.0 * speed * timing_s, 0.0, 0.0
    # (The unaliased reading keeps the shorter one's gap, timing and model terms.)
    floor_m, landed_m = (long_floor_m, long_landed_m) if beyond else (floor_m, landed_m)
    uncertainty = math.sqrt(gap_m ** 2 + timing_m ** 2 + model ** 2 + floor_m ** 2
                            + landed_m ** 2)
    return SizeEstimate(
        gap_angle_rad=cage_speed_rad_s(bearing, shaft_hz) * measured_gap_s, baseline_m=base,
        corrected_m=corr_m, uncertainty_m=uncertainty, baseline_unaliased_m=base + spacing_m,
        corrected_unaliased_m=long_m, beyond_one_spacing=bool(beyond),
        aliasing_score=float(score), correction=corr,
        details={'model_uncertainty_m': model, 'timing_uncertainty_m': gap_m,
                 'event_timing_uncertainty_m': timing_m, 'depth_uncertainty_m': floor_m,
                 'landed_height_uncertainty_m': landed_m, 'bridging': bridging})


def aliasing_decision(decision):
    """
    Return ``(beyond_one_spacing, confidence)`` from a one-spacing decision (physics.md D5).

    ``decision`` is a :class:`bearing_health.aliasing.AliasingDecision` (features timing alone
    cannot give: stiffness-driven low-frequency response, impact pattern) or None. An
    undetermined or missing decision counts as "within one spacing" (confidence NaN / its
    own), since the timing then reads theta_d mod phi and cannot say more.
    """
    if decision is None:
        return False, float('nan')
    beyond = getattr(decision, 'beyond_one_spacing', None)
    confidence = float(getattr(decision, 'confidence', float('nan')))
    if beyond is None:
        return False, confidence
    return bool(beyond), confidence
