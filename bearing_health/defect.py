"""
Outer-raceway spall geometry and how a finite-size rolling element meets it.

Angles: x horizontal, y vertical up, element angle theta measured from +x towards +y, the cage
turning towards +theta. The radial load pushes the shaft down, so the centre of the load zone is
at theta = -pi/2 (``LOAD_ZONE_ANGLE_RAD``). A defect's ``centre_angle_rad`` is measured from the
load-zone centre, positive in the direction of cage rotation.

Contact model (physics.md A3, finite-size element): the element is a circle of radius r (a ball's
or a roller's cross-section) whose centre sits at radius rho on its angle theta. The raceway is the
intact arc of radius R_o outside the defect, two edge walls (sharp, or sloped by an edge angle)
whose top points are the entry and exit corners, and a floor at R_o + depth (+ roughness).
The outer contact is the minimum-distance contact: the penetration is the largest of the
candidates' and the force acts from the contact point towards the centre, so at a corner it
is oblique (not radial).
Where two candidates touch at once (an element bridging a narrow defect) the direction is their
load-weighted mean, which keeps the force continuous and a defect narrower than the footprint
nearly invisible, as it should be.

Numerics: the kernel works in the element's local frame (centre at (rho, 0)) with the four corner
points rotated into it. :func:`outer_contact` (the public API) rotates them with one cosine /
sine per corner; :func:`outer_contact_rotated` takes them from :func:`kernel_geometry`
(precomputed once per defect) and the caller's cosine / sine of the element angle, which is what
the dynamic model's inner loop uses. Both give the same numbers to round-off.
"""

from dataclasses import asdict, dataclass
import math

from bearing_health.errors import ParameterError, require_range
import numba
import numpy as np

LOAD_ZONE_ANGLE_RAD = -0.5 * math.pi
ROUGHNESS_POINTS = 64


@dataclass(frozen=True)
class OuterRaceDefect:
    """
    A line spall across the outer raceway.

    Attributes
    ----------
    length_m : float
        Arc length of the spall along the raceway at the outer contact radius, metres (> 0).
    depth_m : float
        Depth of the floor below the raceway, metres (> 0).
    centre_angle_rad : float
        Angle of the spall centre from the load-zone centre, radians (-pi..pi).
    entry_edge_angle_deg, exit_edge_angle_deg : float
        Slope of the entry / exit walls from the raceway tangent, degrees: 90 is a sharp wall,
        smaller values a chamfered (sloped) edge (5..90).
    roughness_rms_m : float
        RMS height of a random roughness of the floor, metres (>= 0, < depth / 3).
    roughness_seed : int
        Seed of the roughness field, so that a defect is reproducible.

    """

    length_m: float
    depth_m: float
    centre_angle_rad: float = 0.0
    entry_edge_angle_deg: float = 90.0
    exit_edge_angle_deg: float = 90.0
    roughness_rms_m: float = 0.0
    roughness_seed: int = 0

    def __post_init__(self):
        require_range('length_m', self.length_m, 0.0, 1.0, low_inclusive=False)
        require_range('depth_m', self.depth_m, 0.0, 0.05, low_inclusive=False)
        require_range('centre_angle_rad', self.centre_angle_rad, -math.pi, math.pi)
        require_range('entry_edge_angle_deg', self.entry_edge_angle_deg, 5.0, 90.0)
        require_range('exit_edge_angle_deg', self.exit_edge_angle_deg, 5.0, 90.0)
        require_range('roughness_rms_m', self.roughness_rms_m, 0.0, self.depth_m / 3.0)

    def angle_rad(self, bearing):
        """Angular length of the spall on the outer raceway, radians."""
        return self.length_m / bearing.outer_race_radius_m

    def validate_for(self, bearing):
        """Check that the spall fits the bearing (at most half the raceway, walls fit)."""
        half_circumference = math.pi * bearing.outer_race_radius_m
        if self.length_m > half_circumference:
            raise ParameterError('length_m', self.length_m,
                                 f'must be <= half the outer raceway ({half_circumference:.4g} m'
                                 f' = {1e3 * half_circumference:.4g} mm)')
        walls = self.depth_m * (_cot_deg(self.entry_edge_angle_deg)
                                + _cot_deg(self.exit_edge_angle_deg))
        if walls >= self.length_m:
            raise ParameterError('entry_edge_angle_deg', self.entry_edge_angle_deg,
                                 f'sloped walls ({walls:.3g} m) must be shorter than the spall '
                                 f'({self.length_m:.3g} m): use steeper edges or a longer spall')
        return self

    def to_dict(self):
        """Plain dict of every field."""
        return asdict(self)

    @classmethod
    def from_mm(cls, length_mm, depth_mm, angle_deg=0.0, roughness_um=0.0, **extra):
        """Build from millimetres, degrees and micrometres (errors name these units)."""
        require_range('length_mm', length_mm, 0.0, 1000.0, low_inclusive=False)
        require_range('depth_mm', depth_mm, 0.0, 50.0, low_inclusive=False)
        require_range('angle_deg', angle_deg, -180.0, 180.0)
        require_range('roughness_um', roughness_um, 0.0, 1e3 * depth_mm / 3.0)
        return cls(length_m=length_mm * 1e-3, depth_m=depth_mm * 1e-3,
                   centre_angle_rad=math.radians(angle_deg),
                   roughness_rms_m=roughness_um * 1e-6, **extra)


def _cot_deg(angle_deg):
    return 0.0 if angle_deg >= 90.0 else 1.0 / math.tan(math.radians(angle_deg))


@dataclass(frozen=True)
class DefectProfile:
    """
    The numeric form of a defect that the contact kernel reads (all SI, absolute angles).

    ``params`` = [centre_theta, entry_theta, exit_theta, entry_wall_end_theta,
    exit_wall_start_theta, depth, outer_race_radius, enabled]; ``floor_theta`` and
    ``floor_depth`` sample the floor depth (with roughness) between the wall feet.
    """

    params: np.ndarray
    floor_theta: np.ndarray
    floor_depth: np.ndarray


def no_defect_profile(bearing):
    """Return a profile that the kernel treats as an intact raceway."""
    params = np.zeros(8)
    params[6] = bearing.outer_race_radius_m
    return DefectProfile(params, np.zeros(2), np.zeros(2))


def defect_profile(bearing, defect):
    """Build the kernel's arrays for ``defect`` on ``bearing`` (None gives an intact raceway)."""
    if defect is None:
        return no_defect_profile(bearing)
    defect.validate_for(bearing)
    radius = bearing.outer_race_radius_m
    half = 0.5 * defect.length_m / radius
    centre = LOAD_ZONE_ANGLE_RAD + defect.centre_angle_rad
    entry = centre - half
    exit_ = centre + half
    entry_wall_end = entry + defect.depth_m * _cot_deg(defect.entry_edge_angle_deg) / radius
    exit_wall_start = exit_ - defect.depth_m * _cot_deg(defect.exit_edge_angle_deg) / radius
    floor_theta = np.linspace(entry_wall_end, exit_wall_start, ROUGHNESS_POINTS)
    floor_depth = np.full(ROUGHNESS_POINTS, defect.depth_m)
    if defect.roughness_rms_m > 0.0:
        rng = np.random.default_rng(defect.roughness_seed)
        floor_depth = floor_depth + rng.normal(0.0, defect.roughness_rms_m, ROUGHNESS_POINTS)
        floor_depth = np.clip(floor_depth, 0.1 * defect.depth_m, None)
    params = np.array([centre, entry, exit_, entry_wall_end, exit_wall_start, defect.depth_m,
                       radius, 1.0])
    return DefectProfile(params, floor_theta, floor_depth)


# --- kernel geometry ------------------------------------------------------------------------
# ``kernel_geometry`` precomputes, once per defect, everything the contact needs that does not
# depend on the element: angles relative to the spall centre and the four corner points (entry
# corner, entry wall foot, exit wall foot, exit corner) in Cartesian coordinates of a frame whose
# x axis points at the spall centre. An element at angle ``rel`` from the centre then sees a
# corner P at local (P . e_r, P . e_t) = (Px cos rel + Py sin rel, Py cos rel - Px sin rel):
# the same numbers as R cos(theta_P - theta), R sin(theta_P - theta) to round-off, but with one
# cosine/sine pair per call (or none, when the caller rotates a known one) instead of four.
G_CENTRE = 0
G_COS = 1
G_SIN = 2
G_ENTRY = 3
G_EXIT = 4
G_WALL_A = 5
G_WALL_B = 6
G_DEPTH = 7
G_RADIUS = 8
G_ENABLED = 9
G_HALF = 10
G_FLOOR_MIN = 11
G_POINTS = 12
G_INV_ENTRY_LEN2 = 20
G_INV_EXIT_LEN2 = 21
N_GEOM = 22
TWO_PI = 2.0 * math.pi


def kernel_geometry(params, floor_depth):
    """
    Return the precomputed kernel geometry of a profile (float array of ``N_GEOM`` entries).

    ``params`` and ``floor_depth`` are a :class:`DefectProfile`'s arrays; the result feeds
    :func:`outer_contact_rotated`.
    """
    params = np.asarray(params, dtype=np.float64)
    geom = np.zeros(N_GEOM)
    centre = float(params[0])
    geom[G_CENTRE] = centre
    geom[G_COS] = math.cos(centre)
    geom[G_SIN] = math.sin(centre)
    geom[G_RADIUS] = params[6]
    geom[G_ENABLED] = params[7]
    geom[G_DEPTH] = params[5]
    geom[G_HALF] = 0.5 * (params[2] - params[1])
    floor_depth = np.asarray(floor_depth, dtype=np.float64)
    geom[G_FLOOR_MIN] = float(np.min(floor_depth)) if floor_depth.size else 0.0
    radius, depth = float(params[6]), float(params[5])
    # Points in kernel order (entry corner, entry wall foot, exit wall foot, exit corner):
    # index in params, radius, and where the relative angle goes.
    points = ((1, radius, G_ENTRY), (3, radius + depth, G_WALL_A),
              (4, radius + depth, G_WALL_B), (2, radius, G_EXIT))
    for k, (index, corner_radius, slot) in enumerate(points):
        rel = float(params[index]) - centre
        rel -= TWO_PI * math.floor((rel + math.pi) / TWO_PI)
        geom[slot] = rel
        geom[G_POINTS + 2 * k] = corner_radius * math.cos(rel)
        geom[G_POINTS + 2 * k + 1] = corner_radius * math.sin(rel)
    # Squared wall lengths do not change with the rotation into the element's frame.
    for index, first in ((G_INV_ENTRY_LEN2, G_POINTS), (G_INV_EXIT_LEN2, G_POINTS + 4)):
        length2 = ((geom[first + 2] - geom[first]) ** 2
                   + (geom[first + 3] - geom[first + 1]) ** 2)
        geom[index] = 1.0 / length2 if length2 > 0.0 else 0.0
    return np.ascontiguousarray(geom)


@numba.njit(cache=True, inline='always')
def _wrap(angle):
    return angle - TWO_PI * math.floor((angle + math.pi) / TWO_PI)


@numba.njit(cache=True, inline='always')
def _segment_local(rho, r, ax, ay, bx, by, inv_length2):
    # Closest point of AB to the centre (rho, 0); inv_length2 = 1 / |AB|^2 (0: a point).
    ex = bx - ax
    ey = by - ay
    t = ((rho - ax) * ex + (0.0 - ay) * ey) * inv_length2
    t = min(1.0, max(0.0, t))
    px = ax + t * ex
    py = ay + t * ey
    dx = rho - px
    dy = -py
    dist = math.sqrt(dx * dx + dy * dy)
    if dist <= 0.0:
        return r, -1.0, 0.0
    inv = 1.0 / dist
    return r - dist, dx * inv, dy * inv


@numba.njit(cache=True, inline='always')
def _inverse_length2(ax, ay, bx, by):
    length2 = (bx - ax) * (bx - ax) + (by - ay) * (by - ay)
    return 1.0 / length2 if length2 > 0.0 else 0.0


@numba.njit(cache=True, inline='always')
def segment_contact_local(rho, r, ax, ay, bx, by):
    """
    Penetration and unit normal (radial, tangential) of the circle against segment AB.

    Local coordinates: the element centre is at (rho, 0), the first axis points outward along
    the element's angle and the second towards +theta; A = (ax, ay), B = (bx, by).
    """
    return _segment_local(rho, r, ax, ay, bx, by, _inverse_length2(ax, ay, bx, by))


@numba.njit(cache=True, inline='always')
def segment_contact(rho, r, theta, a_theta, a_rad, b_theta, b_rad):
    """
    Penetration and unit normal (radial, tangential) of the circle against segment AB.

    The element centre is at radius ``rho`` on angle ``theta``; A and B are given in polar
    coordinates (angle, radius) of the outer ring. Returns ``(penetration_m, n_radial,
    n_tangential)`` like :func:`segment_contact_local`.
    """
    return segment_contact_local(
        rho, r, a_rad * math.cos(a_theta - theta), a_rad * math.sin(a_theta - theta),
        b_rad * math.cos(b_theta - theta), b_rad * math.sin(b_theta - theta))


@numba.njit(cache=True, inline='always')
def _interp(x, xp, fp):
    """Return ``np.interp(x, xp, fp)`` for a scalar (same formula, no array set-up)."""
    n = xp.shape[0]
    if x <= xp[0]:
        return fp[0]
    if x >= xp[n - 1]:
        return fp[n - 1]
    lo = 0
    hi = n - 1
    while hi - lo > 1:
        mid = (lo + hi) >> 1
        if xp[mid] <= x:
            lo = mid
        else:
            hi = mid
    if xp[lo] == x:
        return fp[lo]
    slope = (fp[lo + 1] - fp[lo]) / (xp[lo + 1] - xp[lo])
    return slope * (x - xp[lo]) + fp[lo]


@numba.njit(cache=True, inline='always')
def _add_candidate(pen, n_r, n_t, best, sum_r, sum_t, touching, one_r, one_t):
    """Fold one contact candidate into the running best and load-weighted normal."""
    if pen > best:
        best = pen
    if pen > 0.0:
        sum_r += pen * n_r
        sum_t += pen * n_t
        touching += 1
        one_r = n_r
        one_t = n_t
    return best, sum_r, sum_t, touching, one_r, one_t


@numba.njit(cache=True, inline='always')
def _contact_core(rel, rho, r, radius, e_rel, x_rel, wa_rel, wb_rel, ex, ey, ax, ay, bx, by,
                  xx, xy, inv_entry, inv_exit, centre, floor_min, floor_theta, floor_depth):
    """
    Minimum-distance contact from the corner points in the element's local frame.

    Returns ``(penetration_m, n_radial, n_tangential, exit_wall_penetration_m)``.
    """
    intact = rho + r - radius
    best = -1.0
    sum_r = 0.0
    sum_t = 0.0
    # Touching candidates and the unit normal of the last one (a single touch, the usual case,
    # needs no weighted mean).
    touching = 0
    one_r = -1.0
    one_t = 0.0
    # Intact arc, only where the element's angle is outside the spall.
    if rel <= e_rel or rel >= x_rel:
        best, sum_r, sum_t, touching, one_r, one_t = _add_candidate(
            intact, -1.0, 0.0, best, sum_r, sum_t, touching, one_r, one_t)
    # Entry wall: corner (entry, R_o) to wall foot (wall_a, R_o + depth).
    pen, nr, nt = _segment_local(rho, r, ex, ey, ax, ay, inv_entry)
    best, sum_r, sum_t, touching, one_r, one_t = _add_candidate(
        pen, nr, nt, best, sum_r, sum_t, touching, one_r, one_t)
    # Exit wall: wall foot (wall_b, R_o + depth) to corner (exit, R_o).
    exit_pen, nr, nt = _segment_local(rho, r, bx, by, xx, xy, inv_exit)
    best, sum_r, sum_t, touching, one_r, one_t = _add_candidate(
        exit_pen, nr, nt, best, sum_r, sum_t, touching, one_r, one_t)
    # Floor (radial), between the wall feet; skipped when even its shallowest point can
    # neither touch nor beat the best candidate (same result).
    if wa_rel < rel < wb_rel:
        bound = rho + r - (radius + floor_min)
        if bound > best or bound > 0.0:
            floor = _interp(centre + rel, floor_theta, floor_depth)
            best, sum_r, sum_t, touching, one_r, one_t = _add_candidate(
                rho + r - (radius + floor), -1.0, 0.0, best, sum_r, sum_t, touching, one_r,
                one_t)
    if best <= 0.0:
        return best, -1.0, 0.0, exit_pen
    if touching == 1:
        return best, one_r, one_t, exit_pen
    norm = math.sqrt(sum_r * sum_r + sum_t * sum_t)
    if norm == 0.0:
        return best, -1.0, 0.0, exit_pen
    inv = 1.0 / norm
    return best, sum_r * inv, sum_t * inv, exit_pen


@numba.njit(cache=True)
def outer_contact(theta, rho, r, params, floor_theta, floor_depth):
    """
    Outer-race contact of an element at angle ``theta`` whose centre is at radius ``rho``.

    Returns ``(penetration_m, n_radial, n_tangential)``: the contact approach (positive when in
    contact) and the unit direction of the force that the raceway exerts on the element.
    For the intact raceway this is ``(rho + r - R_o, -1, 0)``.
    """
    radius = params[6]
    intact = rho + r - radius
    if params[7] == 0.0:
        return intact, -1.0, 0.0
    centre = params[0]
    rel = _wrap(theta - centre)
    half = 0.5 * (params[2] - params[1])
    margin = 2.0 * r / radius
    if abs(rel) > half + margin:
        return intact, -1.0, 0.0
    depth = params[5]
    e_rel = _wrap(params[1] - centre)
    x_rel = _wrap(params[2] - centre)
    wa_rel = _wrap(params[3] - centre)
    wb_rel = _wrap(params[4] - centre)
    # Corner points in the element's local frame (physics.md A3).
    deep = radius + depth
    ex = radius * math.cos(e_rel - rel)
    ey = radius * math.sin(e_rel - rel)
    ax = deep * math.cos(wa_rel - rel)
    ay = deep * math.sin(wa_rel - rel)
    bx = deep * math.cos(wb_rel - rel)
    by = deep * math.sin(wb_rel - rel)
    xx = radius * math.cos(x_rel - rel)
    xy = radius * math.sin(x_rel - rel)
    pen, n_r, n_t, _ = _contact_core(
        rel, rho, r, radius, e_rel, x_rel, wa_rel, wb_rel, ex, ey, ax, ay, bx, by, xx, xy,
        _inverse_length2(ex, ey, ax, ay), _inverse_length2(bx, by, xx, xy), centre, -math.inf,
        floor_theta, floor_depth)
    return pen, n_r, n_t


@numba.njit(cache=True, inline='always')
def outer_contact_rotated(rel, c_rel, s_rel, rho, r, geom, floor_theta, floor_depth):
    """
    :func:`outer_contact` from the precomputed :func:`kernel_geometry` (the fast path).

    ``rel`` is the element's angle from the spall centre (wrapped to -pi..pi) and ``(c_rel,
    s_rel)`` its cosine and sine, which the caller usually has already. Returns
    ``(penetration_m, n_radial, n_tangential, exit_wall_penetration_m)``: the same contact as
    :func:`outer_contact` to round-off, plus the approach to the exit wall segment alone (the
    first touch of the exit wall, for the ground truth).
    """
    radius = geom[G_RADIUS]
    intact = rho + r - radius
    if geom[G_ENABLED] == 0.0 or abs(rel) > geom[G_HALF] + 2.0 * r / radius:
        return intact, -1.0, 0.0, -1.0
    p = G_POINTS
    ex = geom[p] * c_rel + geom[p + 1] * s_rel
    ey = geom[p + 1] * c_rel - geom[p] * s_rel
    ax = geom[p + 2] * c_rel + geom[p + 3] * s_rel
    ay = geom[p + 3] * c_rel - geom[p + 2] * s_rel
    bx = geom[p + 4] * c_rel + geom[p + 5] * s_rel
    by = geom[p + 5] * c_rel - geom[p + 4] * s_rel
    xx = geom[p + 6] * c_rel + geom[p + 7] * s_rel
    xy = geom[p + 7] * c_rel - geom[p + 6] * s_rel
    return _contact_core(rel, rho, r, radius, geom[G_ENTRY], geom[G_EXIT], geom[G_WALL_A],
                         geom[G_WALL_B], ex, ey, ax, ay, bx, by, xx, xy, geom[G_INV_ENTRY_LEN2],
                         geom[G_INV_EXIT_LEN2], geom[G_CENTRE], geom[G_FLOOR_MIN], floor_theta,
                         floor_depth)


@numba.njit(cache=True)
def outer_contacts(theta, rho, r, params, floor_theta, floor_depth):
    """Vectorised :func:`outer_contact` over arrays ``theta`` and ``rho`` (same shape, 1-D)."""
    n = theta.shape[0]
    pen = np.empty(n)
    n_rad = np.empty(n)
    n_tan = np.empty(n)
    for j in range(n):
        pen[j], n_rad[j], n_tan[j] = outer_contact(theta[j], rho[j], r, params, floor_theta,
                                                   floor_depth)
    return pen, n_rad, n_tan
