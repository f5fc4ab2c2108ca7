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
                                 f'must be <= half the outer raceway ({half_circumference:.4g} m)')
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
        """Build from millimetres, degrees and micrometres."""
        for field, value in (('length_mm', length_mm), ('depth_mm', depth_mm),
                             ('angle_deg', angle_deg), ('roughness_um', roughness_um)):
            require_range(field, value)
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


@numba.njit(cache=True, inline='always')
def _wrap(angle):
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


@numba.njit(cache=True, inline='always')
def _segment_contact(rho, r, theta, a_theta, a_rad, b_theta, b_rad):
    """
    Penetration and unit normal (radial, tangential) of the circle against segment AB.

    Coordinates are local: the element centre is at (rho, 0); the radial axis points outward
    along theta and the tangential axis towards +theta.
    """
    ax = a_rad * math.cos(a_theta - theta)
    ay = a_rad * math.sin(a_theta - theta)
    bx = b_rad * math.cos(b_theta - theta)
    by = b_rad * math.sin(b_theta - theta)
    ex = bx - ax
    ey = by - ay
    length2 = ex * ex + ey * ey
    t = 0.0
    if length2 > 0.0:
        t = ((rho - ax) * ex + (0.0 - ay) * ey) / length2
        t = min(1.0, max(0.0, t))
    px = ax + t * ex
    py = ay + t * ey
    dx = rho - px
    dy = -py
    dist = math.sqrt(dx * dx + dy * dy)
    if dist <= 0.0:
        return r, -1.0, 0.0
    return r - dist, dx / dist, dy / dist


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
    rel = _wrap(theta - params[0])
    half = 0.5 * (params[2] - params[1])
    margin = 2.0 * r / radius
    if abs(rel) > half + margin:
        return intact, -1.0, 0.0
    depth = params[5]
    entry = params[0] + _wrap(params[1] - params[0])
    exit_ = params[0] + _wrap(params[2] - params[0])
    wall_a = params[0] + _wrap(params[3] - params[0])
    wall_b = params[0] + _wrap(params[4] - params[0])
    local_theta = params[0] + rel
    best = -1.0
    sum_r = 0.0
    sum_t = 0.0
    # Intact arc, only where the element's angle is outside the spall.
    if local_theta <= entry or local_theta >= exit_:
        best = intact
        if intact > 0.0:
            sum_r -= intact
    # Entry wall: corner (entry, R_o) to wall foot (wall_a, R_o + depth).
    pen, nr, nt = _segment_contact(rho, r, local_theta, entry, radius, wall_a, radius + depth)
    if pen > best:
        best = pen
    if pen > 0.0:
        sum_r += pen * nr
        sum_t += pen * nt
    pen, nr, nt = _segment_contact(rho, r, local_theta, wall_b, radius + depth, exit_, radius)
    if pen > best:
        best = pen
    if pen > 0.0:
        sum_r += pen * nr
        sum_t += pen * nt
    # Floor (radial), between the wall feet.
    if wall_a < local_theta < wall_b:
        floor = np.interp(local_theta, floor_theta, floor_depth)
        pen = rho + r - (radius + floor)
        if pen > best:
            best = pen
        if pen > 0.0:
            sum_r -= pen
    if best <= 0.0:
        return best, -1.0, 0.0
    norm = math.sqrt(sum_r * sum_r + sum_t * sum_t)
    if norm == 0.0:
        return best, -1.0, 0.0
    return best, sum_r / norm, sum_t / norm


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
