"""
Quasi-static load distribution and varying stiffness of a radial bearing (physics.md D).

Model (physics.md A1 "with ball DOFs", A2, A3, D1-D2), radial, contact angle ignored:

* the outer ring is fixed; the inner ring is displaced by e = (x, y) under a radial load;
* element j sits at angle theta_j = LOAD_ZONE_ANGLE_RAD + cage_angle + 2 pi j / Z, with unit
  vector u_j = (cos theta_j, sin theta_j); its centre is at radius rho_j = dm/2 + s_j;
* inner contact (radial, Hertz): Q_j = K_i <e . u_j - P_d/2 - s_j>^n (Harris; P_d is the radial
  clearance of ``BearingGeometry``, taken half on each side);
* outer contact: the lead's finite-size kernel :func:`bearing_health.defect.outer_contact`
  (minimum distance of the element circle to the raceway incl. corners, walls and floor), force
  K_o pen^n along the returned unit vector; its radial component balances Q_j (s_j is solved per
  element) and its tangential component is carried by the cage (quasi-static);
* ring equilibrium: sum_j Q_j u_j = F (the load vector), solved by damped Newton on e.

Contact constants: Hamrock-Brewe point contact, n = 1.5 (balls) and Harris line contact,
n = 10/9 (rollers), see :mod:`bearing_health.contact`.

Stiffness (physics.md D2): K_ab = dF_a / de_b = sum_j k_j u_ja u_jb, with k_j = dQ_j/d(e . u_j) the
series tangent stiffness of the element (inner n K_i delta_i^(n-1) in series with the derivative
of the outer radial force with respect to the element's radial position, a central difference of
the kernel). :func:`numerical_stiffness` checks it by central differences of the ring force.

Everything in SI. The sweep runs in numba (one operating point over 360 cage angles takes 2-10 ms
on one core after JIT; `bearing-health bench stiffness`).
"""

from dataclasses import dataclass
import math

from bearing_health.contact import contact_stiffness
from bearing_health.defect import defect_profile, LOAD_ZONE_ANGLE_RAD, outer_contact
from bearing_health.errors import ConvergenceError, ParameterError, require_range
import numba
import numpy as np

STATUS_OK = 0
STATUS_MAX_ITERATIONS = 1
STATUS_ELEMENT = 2
STATUS_RUNAWAY = 3
STATUS_LINE_SEARCH = 4
STATUS_TEXT = {
    STATUS_MAX_ITERATIONS: 'the Newton iteration reached its iteration limit',
    STATUS_ELEMENT: 'an element radial balance did not converge',
    STATUS_RUNAWAY: 'the inner-ring displacement ran away (larger than the element radius)',
    STATUS_LINE_SEARCH: 'the Newton step is not a descent direction',
}
RELATIVE_TOLERANCE = 1e-10
MAX_ITERATIONS = 80
# An element farther than this (in element radii) from the defect is solved in closed form.
NEAR_DEFECT_RADII = 4.0
ROUND_OFF = 2.3e-16


# --------------------------------------------------------------------------------------------
# numba kernels
# --------------------------------------------------------------------------------------------
@numba.njit(cache=True)
def _wrap(angle):
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


@numba.njit(cache=True)
def _near_defect(theta, r, params):
    if params[7] == 0.0:
        return False
    half = 0.5 * (params[2] - params[1])
    return abs(_wrap(theta - params[0])) <= half + NEAR_DEFECT_RADII * r / params[6]


@numba.njit(cache=True)
def _in_defect(theta, params):
    if params[7] == 0.0:
        return False
    return abs(_wrap(theta - params[0])) <= 0.5 * (params[2] - params[1])


@numba.njit(cache=True)
def _outer_radial(theta, s, rho0, r, k_outer, n, params, floor_theta, floor_depth):
    """Radial (inward) and tangential force of the raceway on an element, and the approach."""
    pen, n_rad, n_tan = outer_contact(theta, rho0 + s, r, params, floor_theta, floor_depth)
    if pen <= 0.0:
        return 0.0, 0.0, pen
    magnitude = k_outer * pen ** n
    radial = -magnitude * n_rad
    if radial < 0.0:
        radial = 0.0
    return radial, magnitude * n_tan, pen


@numba.njit(cache=True)
def _solve_element(theta, p, rho0, r, k_inner, k_outer, k_series, ratio, n, params,
                   floor_theta, floor_depth):
    """
    Radial balance of one element for an inner approach ``p`` = e . u - P_d / 2.

    Returns (Q, dQ/dp, s, outer approach, tangential force, ok).
    """
    if p <= 0.0:
        # Unloaded: the element rests on the inner ring; the raceway is not closer than intact.
        pen = outer_contact(theta, rho0 + p, r, params, floor_theta, floor_depth)[0]
        return 0.0, 0.0, p, pen, 0.0, True
    if not _near_defect(theta, r, params):
        # Intact raceway: the two Hertz contacts in series (physics.md A2), closed form.
        q = k_series * p ** n
        s = p * ratio
        return q, n * q / p, s, s, 0.0, True
    f_hi, t_hi, pen_hi = _outer_radial(theta, p, rho0, r, k_outer, n, params, floor_theta,
                                       floor_depth)
    if f_hi <= 0.0:
        # The element falls into the defect without reaching the raceway: unloaded.
        return 0.0, 0.0, p, pen_hi, 0.0, True
    q_scale = k_inner * p ** n
    lo = 0.0
    hi = p
    s = p * ratio
    h = 1e-4 * p
    ok = False
    # Bracket tolerance: relative, plus the round-off of positions on the raceway radius.
    width_tolerance = 1e-15 * p + 4.0 * ROUND_OFF * params[6]
    for iteration in range(200):
        f_s, t_s, pen_s = _outer_radial(theta, s, rho0, r, k_outer, n, params, floor_theta,
                                        floor_depth)
        g = k_inner * (p - s) ** n - f_s
        if g > 0.0:
            lo = s
        else:
            hi = s
        if abs(g) <= 1e-13 * q_scale or hi - lo <= width_tolerance:
            ok = True
            break
        if iteration >= 40:
            # Newton is not closing the bracket (a kink of the raceway profile): bisect.
            s = 0.5 * (lo + hi)
            continue
        f_plus = _outer_radial(theta, s + h, rho0, r, k_outer, n, params, floor_theta,
                               floor_depth)[0]
        f_minus = _outer_radial(theta, s - h, rho0, r, k_outer, n, params, floor_theta,
                                floor_depth)[0]
        slope = -n * k_inner * (p - s) ** (n - 1.0) - (f_plus - f_minus) / (2.0 * h)
        candidate = s - g / slope if slope < 0.0 else 0.5 * (lo + hi)
        if not (lo < candidate < hi):
            candidate = 0.5 * (lo + hi)
        s = candidate
    q = k_inner * (p - s) ** n
    k_in = n * q / (p - s) if p > s else 0.0
    f_plus = _outer_radial(theta, s + h, rho0, r, k_outer, n, params, floor_theta,
                           floor_depth)[0]
    f_minus = _outer_radial(theta, s - h, rho0, r, k_outer, n, params, floor_theta,
                            floor_depth)[0]
    k_out = (f_plus - f_minus) / (2.0 * h)
    # Implicit derivative of K_i (p - s)^n = f_o(s): dQ/dp = k_in k_out / (k_in + k_out).
    denominator = k_in + k_out
    k_q = k_in * k_out / denominator if denominator != 0.0 else 0.0
    return q, k_q, s, pen_s, t_s, ok


@numba.njit(cache=True)
def _ring(ex, ey, thetas, half_clearance, rho0, r, k_inner, k_outer, k_series, ratio, n,
          params, floor_theta, floor_depth, q, kq, s, pen, tangential):
    """Force sum_j Q_j u_j on the ring and its Jacobian at displacement (ex, ey)."""
    fx = 0.0
    fy = 0.0
    jxx = 0.0
    jxy = 0.0
    jyy = 0.0
    loaded = 0
    ok = True
    for j in range(thetas.shape[0]):
        c = math.cos(thetas[j])
        sn = math.sin(thetas[j])
        p = ex * c + ey * sn - half_clearance
        q[j], kq[j], s[j], pen[j], tangential[j], ok_j = _solve_element(
            thetas[j], p, rho0, r, k_inner, k_outer, k_series, ratio, n, params, floor_theta,
            floor_depth)
        ok = ok and ok_j
        if q[j] > 0.0:
            loaded += 1
        fx += q[j] * c
        fy += q[j] * sn
        jxx += kq[j] * c * c
        jxy += kq[j] * c * sn
        jyy += kq[j] * sn * sn
    return fx, fy, jxx, jxy, jyy, loaded, ok


@numba.njit(cache=True)
def _equilibrium(ex, ey, fx_load, fy_load, thetas, half_clearance, rho0, r, k_inner, k_outer,
                 k_series, ratio, n, params, floor_theta, floor_depth, scale_m, max_iterations,
                 q, kq, s, pen, tangential):
    """
    Damped (Levenberg-regularised, line-searched) Newton on sum_j Q_j u_j = F.

    Returns (status, ex, ey, residual_n, iterations, jxx, jxy, jyy, n_loaded).
    """
    load = math.hypot(fx_load, fy_load)
    tolerance = RELATIVE_TOLERANCE * load + 1e-12
    dir_x = fx_load / load
    dir_y = fy_load / load
    fx, fy, jxx, jxy, jyy, loaded, ok = _ring(ex, ey, thetas, half_clearance, rho0, r, k_inner,
                                              k_outer, k_series, ratio, n, params, floor_theta,
                                              floor_depth, q, kq, s, pen, tangential)
    rx = fx - fx_load
    ry = fy - fy_load
    residual = math.hypot(rx, ry)
    for iteration in range(max_iterations):
        if not ok:
            return STATUS_ELEMENT, ex, ey, residual, iteration, jxx, jxy, jyy, loaded
        # The kernel resolves positions to the round-off of the raceway radius, i.e. forces
        # to about stiffness x that: a floor under the tolerance for light loads.
        if residual <= tolerance + 10.0 * ROUND_OFF * params[6] * (jxx + jyy):
            return STATUS_OK, ex, ey, residual, iteration, jxx, jxy, jyy, loaded
        if math.hypot(ex, ey) > r:
            return STATUS_RUNAWAY, ex, ey, residual, iteration, jxx, jxy, jyy, loaded
        trace = jxx + jyy
        if loaded == 0 or trace <= 0.0:
            # No contact yet: move along the load (the line search below expands the step).
            step = max(scale_m, 0.5 * math.hypot(ex, ey))
            dx = dir_x * step
            dy = dir_y * step
        else:
            lam = 1e-9 * trace
            det = (jxx + lam) * (jyy + lam) - jxy * jxy
            if det < 1e-6 * trace * trace:
                # One element (or a line of them) carries it: regularise the soft direction.
                lam = 1e-3 * trace
                det = (jxx + lam) * (jyy + lam) - jxy * jxy
            dx = -((jyy + lam) * rx - jxy * ry) / det
            dy = -(-jxy * rx + (jxx + lam) * ry) / det
        step = math.hypot(dx, dy)
        if step > 0.5 * r:
            dx *= 0.5 * r / step
            dy *= 0.5 * r / step
        # Full Newton step first.
        fx, fy, jxx, jxy, jyy, loaded, ok = _ring(ex + dx, ey + dy, thetas, half_clearance, rho0,
                                                  r, k_inner, k_outer, k_series, ratio, n,
                                                  params, floor_theta, floor_depth, q, kq, s,
                                                  pen, tangential)
        new_residual = math.hypot(fx - fx_load, fy - fy_load)
        alpha = 1.0
        if not (new_residual < (1.0 - 1e-4) * residual or new_residual <= tolerance):
            # The equilibrium is the minimum of the convex potential sum_j U_j(e . u_j) - F . e,
            # whose gradient is the residual; so minimise along the step: find the root of the
            # increasing phi'(a) = R(e + a d) . d (expand, then Illinois regula falsi).
            slope0 = rx * dx + ry * dy
            if not slope0 < 0.0:
                return STATUS_LINE_SEARCH, ex, ey, residual, iteration, jxx, jxy, jyy, loaded
            lo = 0.0
            f_lo = slope0
            hi = 1.0
            f_hi = (fx - fx_load) * dx + (fy - fy_load) * dy
            expansions = 0
            while f_hi < 0.0 and expansions < 60 and hi * step < r:
                lo = hi
                f_lo = f_hi
                hi *= 2.0
                fx, fy, jxx, jxy, jyy, loaded, ok = _ring(
                    ex + hi * dx, ey + hi * dy, thetas, half_clearance, rho0, r, k_inner,
                    k_outer, k_series, ratio, n, params, floor_theta, floor_depth, q, kq, s,
                    pen, tangential)
                f_hi = (fx - fx_load) * dx + (fy - fy_load) * dy
                expansions += 1
            alpha = hi
            if f_hi > 0.0:
                side = 0
                for _ in range(80):
                    alpha = (lo * f_hi - hi * f_lo) / (f_hi - f_lo)
                    if not (lo < alpha < hi):
                        alpha = 0.5 * (lo + hi)
                    fx, fy, jxx, jxy, jyy, loaded, ok = _ring(
                        ex + alpha * dx, ey + alpha * dy, thetas, half_clearance, rho0, r,
                        k_inner, k_outer, k_series, ratio, n, params, floor_theta, floor_depth,
                        q, kq, s, pen, tangential)
                    f_mid = (fx - fx_load) * dx + (fy - fy_load) * dy
                    if abs(f_mid) <= 0.1 * abs(slope0) or hi - lo <= 1e-14 * hi:
                        break
                    if f_mid < 0.0:
                        lo = alpha
                        f_lo = f_mid
                        if side == -1:
                            f_hi *= 0.5
                        side = -1
                    else:
                        hi = alpha
                        f_hi = f_mid
                        if side == 1:
                            f_lo *= 0.5
                        side = 1
            new_residual = math.hypot(fx - fx_load, fy - fy_load)
        ex += alpha * dx
        ey += alpha * dy
        rx = fx - fx_load
        ry = fy - fy_load
        residual = new_residual
    converged = residual <= tolerance + 10.0 * ROUND_OFF * params[6] * (jxx + jyy)
    status = STATUS_OK if converged and ok else STATUS_MAX_ITERATIONS
    return status, ex, ey, residual, max_iterations, jxx, jxy, jyy, loaded


@numba.njit(cache=True)
def _sweep(cage_angles, n_elements, fx_load, fy_load, ex0, ey0, half_clearance, rho0, r,
           k_inner, k_outer, k_series, ratio, n, params, floor_theta, floor_depth, scale_m,
           out_x, out_y, out_k, out_loads, out_loaded, out_in_defect, out_residual):
    """Equilibrium at each cage angle, warm-started; returns (status, index of failure)."""
    spacing = 2.0 * math.pi / n_elements
    thetas = np.empty(n_elements)
    kq = np.empty(n_elements)
    s = np.empty(n_elements)
    pen = np.empty(n_elements)
    tangential = np.empty(n_elements)
    ex = ex0
    ey = ey0
    for i in range(cage_angles.shape[0]):
        in_defect = 0
        for j in range(n_elements):
            thetas[j] = LOAD_ZONE_ANGLE_RAD + cage_angles[i] + j * spacing
            if _in_defect(thetas[j], params):
                in_defect += 1
        status, ex, ey, residual, _, jxx, jxy, jyy, loaded = _equilibrium(
            ex, ey, fx_load, fy_load, thetas, half_clearance, rho0, r, k_inner, k_outer,
            k_series, ratio, n, params, floor_theta, floor_depth, scale_m, MAX_ITERATIONS,
            out_loads[i], kq, s, pen, tangential)
        out_x[i] = ex
        out_y[i] = ey
        out_k[i, 0, 0] = jxx
        out_k[i, 0, 1] = jxy
        out_k[i, 1, 0] = jxy
        out_k[i, 1, 1] = jyy
        out_loaded[i] = loaded
        out_in_defect[i] = in_defect
        out_residual[i] = residual
        if status != STATUS_OK:
            return status, i
    return STATUS_OK, -1


# --------------------------------------------------------------------------------------------
# Python interface
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Equilibrium:
    """
    Quasi-static equilibrium of the inner ring at one cage angle (SI units).

    Attributes
    ----------
    cage_angle_rad : float
        Angle of element 0 from the load-zone centre, radians.
    load_n : float
        Magnitude of the radial load, newtons.
    inner_ring_x_m, inner_ring_y_m : float
        Inner-ring displacement (x horizontal, y up), metres.
    element_angles_rad : ndarray
        Absolute angle theta_j of each element (from +x towards +y), radians.
    element_loads_n : ndarray
        Inner contact load Q_j of each element, newtons.
    element_centre_radius_m : ndarray
        Radius of each element centre, metres (dm/2 when unloaded on an intact raceway).
    element_inner_approach_m, element_outer_approach_m : ndarray
        Hertz approach of the inner / outer contact of each element, metres (<= 0: no contact).
    element_tangential_force_n : ndarray
        Tangential force of the raceway on each element (carried by the cage), newtons,
        positive towards +theta.
    element_in_defect : ndarray of bool
        Whether the element's angle lies within the defect span.
    n_loaded, n_in_defect : int
        Number of loaded elements and of elements within the defect span.
    stiffness_n_per_m : ndarray
        2x2 tangent stiffness [[kxx, kxy], [kyx, kyy]] = dF_a / de_b, N/m.
    residual_n : float
        Force residual of the converged solve, newtons.
    iterations : int
        Newton iterations used.

    """

    cage_angle_rad: float
    load_n: float
    inner_ring_x_m: float
    inner_ring_y_m: float
    element_angles_rad: np.ndarray
    element_loads_n: np.ndarray
    element_centre_radius_m: np.ndarray
    element_inner_approach_m: np.ndarray
    element_outer_approach_m: np.ndarray
    element_tangential_force_n: np.ndarray
    element_in_defect: np.ndarray
    n_loaded: int
    n_in_defect: int
    stiffness_n_per_m: np.ndarray
    residual_n: float
    iterations: int

    @property
    def max_element_load_n(self):
        """Largest element load, newtons."""
        return float(self.element_loads_n.max())

    @property
    def inner_ring_displacement_m(self):
        """Inner-ring displacement vector (x, y), metres."""
        return np.array([self.inner_ring_x_m, self.inner_ring_y_m])


@dataclass(frozen=True)
class StiffnessSweep:
    """
    Equilibrium and stiffness over a range of cage angles (SI units).

    Arrays are indexed by cage angle; ``element_loads_n`` is (steps, Z); ``stiffness_n_per_m``
    is (steps, 2, 2) with [[kxx, kxy], [kyx, kyy]].
    """

    bearing_name: str
    load_n: float
    element_spacing_rad: float
    cage_angles_rad: np.ndarray
    inner_ring_x_m: np.ndarray
    inner_ring_y_m: np.ndarray
    stiffness_n_per_m: np.ndarray
    element_loads_n: np.ndarray
    n_loaded: np.ndarray
    n_in_defect: np.ndarray
    residual_n: np.ndarray
    defect_span_rad: tuple = None

    @property
    def k_xx_n_per_m(self):
        """k_xx per cage angle, N/m."""
        return self.stiffness_n_per_m[:, 0, 0]

    @property
    def k_xy_n_per_m(self):
        """k_xy per cage angle, N/m."""
        return self.stiffness_n_per_m[:, 0, 1]

    @property
    def k_yx_n_per_m(self):
        """k_yx per cage angle, N/m."""
        return self.stiffness_n_per_m[:, 1, 0]

    @property
    def k_yy_n_per_m(self):
        """k_yy per cage angle, N/m."""
        return self.stiffness_n_per_m[:, 1, 1]

    @property
    def max_element_load_n(self):
        """Largest element load per cage angle, newtons."""
        return self.element_loads_n.max(axis=1)

    def mean(self, name):
        """Mean over the sweep of a per-angle array property (e.g. ``'k_yy_n_per_m'``)."""
        return float(np.mean(getattr(self, name)))

    def peak_to_peak(self, name):
        """Peak-to-peak over the sweep of a per-angle array property."""
        values = getattr(self, name)
        return float(np.max(values) - np.min(values))

    def to_dict(self):
        """Plain JSON-ready dict: the issue-3 keys plus means, peak-to-peaks and counts."""
        result = {
            'bearing': self.bearing_name,
            'load_n': self.load_n,
            'cage_angle_deg': np.degrees(self.cage_angles_rad).tolist(),
            'k_xx_n_per_m': self.k_xx_n_per_m.tolist(),
            'k_xy_n_per_m': self.k_xy_n_per_m.tolist(),
            'k_yx_n_per_m': self.k_yx_n_per_m.tolist(),
            'k_yy_n_per_m': self.k_yy_n_per_m.tolist(),
            'inner_ring_x_m': self.inner_ring_x_m.tolist(),
            'inner_ring_y_m': self.inner_ring_y_m.tolist(),
            'max_element_load_n': self.max_element_load_n.tolist(),
            'elements_loaded': self.n_loaded.tolist(),
            'elements_in_defect': self.n_in_defect.tolist(),
            'element_spacing_deg': math.degrees(self.element_spacing_rad),
        }
        for key in ('k_xx_n_per_m', 'k_xy_n_per_m', 'k_yy_n_per_m', 'inner_ring_x_m',
                    'inner_ring_y_m', 'max_element_load_n'):
            result[f'mean_{key}'] = self.mean(key)
            result[f'peak_to_peak_{key}'] = self.peak_to_peak(key)
        result['defect_span_deg'] = (None if self.defect_span_rad is None
                                     else [math.degrees(a) for a in self.defect_span_rad])
        return result


@dataclass(frozen=True)
class _Model:
    """Numeric arguments of the kernels for one bearing, defect and load."""

    n_elements: int
    half_clearance: float
    rho0: float
    r: float
    k_inner: float
    k_outer: float
    k_series: float
    ratio: float
    n: float
    params: np.ndarray
    floor_theta: np.ndarray
    floor_depth: np.ndarray
    fx_load: float
    fy_load: float
    scale_m: float

    def kernel_args(self):
        return (self.half_clearance, self.rho0, self.r, self.k_inner, self.k_outer,
                self.k_series, self.ratio, self.n, self.params, self.floor_theta,
                self.floor_depth)

    def initial_guess(self):
        load = math.hypot(self.fx_load, self.fy_load)
        distance = self.half_clearance + self.scale_m
        return distance * self.fx_load / load, distance * self.fy_load / load


def _model(bearing, load_n, defect, load_angle_rad):
    load_n = require_range('load_n', load_n, 0.0, 1e8)
    require_range('load_angle_rad', load_angle_rad, -2.0 * math.pi, 2.0 * math.pi)
    if load_n == 0.0:
        if bearing.radial_clearance_m > 0.0:
            raise ParameterError('radial_clearance_m', bearing.radial_clearance_m,
                                 'leaves no rolling element loaded at load_n = 0 (the inner '
                                 'ring floats): give load_n > 0 or zero clearance')
        raise ParameterError('load_n', load_n, 'must be > 0 N (no element is loaded and the '
                                               'Hertz stiffness is zero)')
    stiffness = contact_stiffness(bearing)
    n = stiffness.exponent
    profile = defect_profile(bearing, defect)
    k_series = stiffness.combined
    # Intact series split: delta_o / delta_i = (K_i / K_o)^(1/n); s = delta_o.
    split = (stiffness.inner / stiffness.outer) ** (1.0 / n)
    # Deflection scale: a Stribeck-like peak load 5 Fr / Z on the series contact.
    scale = (5.0 * load_n / bearing.n_elements / k_series) ** (1.0 / n)
    return _Model(n_elements=int(bearing.n_elements),
                  half_clearance=0.5 * bearing.radial_clearance_m,
                  rho0=bearing.outer_race_radius_m - bearing.element_radius_m,
                  r=bearing.element_radius_m, k_inner=stiffness.inner, k_outer=stiffness.outer,
                  k_series=k_series, ratio=split / (1.0 + split), n=n,
                  params=np.ascontiguousarray(profile.params, dtype=np.float64),
                  floor_theta=np.ascontiguousarray(profile.floor_theta, dtype=np.float64),
                  floor_depth=np.ascontiguousarray(profile.floor_depth, dtype=np.float64),
                  fx_load=load_n * math.cos(load_angle_rad),
                  fy_load=load_n * math.sin(load_angle_rad), scale_m=scale)


def _raise_convergence(status, residual_n, load_n, cage_angle_rad):
    raise ConvergenceError(
        f'quasi-static equilibrium did not converge at cage angle '
        f'{math.degrees(cage_angle_rad):.3f} deg: {STATUS_TEXT.get(status, "failed")} '
        f'(force residual {residual_n:.3g} N for a {load_n:.6g} N load)')


def _element_angles(n_elements, cage_angle_rad):
    return LOAD_ZONE_ANGLE_RAD + cage_angle_rad + np.arange(n_elements) * (
        2.0 * math.pi / n_elements)


def solve_equilibrium(bearing, load_n, cage_angle_rad=0.0, defect=None,
                      load_angle_rad=LOAD_ZONE_ANGLE_RAD, initial_displacement_m=None,
                      max_iterations=MAX_ITERATIONS):
    """
    Solve the radial equilibrium of the inner ring at one cage angle.

    Parameters
    ----------
    bearing : BearingGeometry
        The bearing (its ``radial_clearance_m`` is used).
    load_n : float
        Radial load magnitude, newtons (> 0).
    cage_angle_rad : float
        Angle of element 0 from the load-zone centre, radians (+ in cage rotation direction).
    defect : OuterRaceDefect or None
        Outer-race spall (None: intact raceway).
    load_angle_rad : float
        Direction of the load on the inner ring (default: straight down, the load-zone centre).
    initial_displacement_m : (float, float) or None
        Starting point of the Newton iteration (default: a Stribeck estimate along the load).
    max_iterations : int
        Newton iteration limit.

    Returns
    -------
    Equilibrium
        Displacement, element loads and deflections, counts and the 2x2 tangent stiffness.

    Raises
    ------
    ParameterError
        Bad load, defect or clearance (the message names the field).
    ConvergenceError
        The Newton iteration did not converge (the message gives the residual).

    """
    model = _model(bearing, load_n, defect, load_angle_rad)
    cage_angle_rad = require_range('cage_angle_rad', cage_angle_rad, -1e3, 1e3)
    thetas = _element_angles(model.n_elements, cage_angle_rad)
    z = model.n_elements
    q, kq, s, pen, tangential = (np.empty(z) for _ in range(5))
    ex, ey = (model.initial_guess() if initial_displacement_m is None
              else (float(initial_displacement_m[0]), float(initial_displacement_m[1])))
    status, ex, ey, residual, iterations, jxx, jxy, jyy, loaded = _equilibrium(
        ex, ey, model.fx_load, model.fy_load, thetas, *model.kernel_args(), model.scale_m,
        int(require_range('max_iterations', max_iterations, 1, 10000)), q, kq, s, pen,
        tangential)
    if status != STATUS_OK:
        _raise_convergence(status, residual, load_n, cage_angle_rad)
    inner_approach = ex * np.cos(thetas) + ey * np.sin(thetas) - model.half_clearance - s
    in_defect = np.array([bool(_in_defect(t, model.params)) for t in thetas])
    return Equilibrium(
        cage_angle_rad=cage_angle_rad, load_n=float(load_n), inner_ring_x_m=float(ex),
        inner_ring_y_m=float(ey), element_angles_rad=thetas, element_loads_n=q.copy(),
        element_centre_radius_m=model.rho0 + s, element_inner_approach_m=inner_approach,
        element_outer_approach_m=pen.copy(), element_tangential_force_n=tangential.copy(),
        element_in_defect=in_defect, n_loaded=int(loaded), n_in_defect=int(in_defect.sum()),
        stiffness_n_per_m=np.array([[jxx, jxy], [jxy, jyy]]), residual_n=float(residual),
        iterations=int(iterations))


def ring_force_n(bearing, load_n, displacement_m, cage_angle_rad=0.0, defect=None):
    """
    Return the force sum_j Q_j u_j (N, x and y) the elements take at a given ring displacement.

    Each element is radially balanced between its inner and outer contacts; ``load_n`` only
    sets the numerical scales. Used to check the stiffness by central differences.
    """
    model = _model(bearing, load_n, defect, LOAD_ZONE_ANGLE_RAD)
    thetas = _element_angles(model.n_elements, cage_angle_rad)
    z = model.n_elements
    q, kq, s, pen, tangential = (np.empty(z) for _ in range(5))
    fx, fy, *_ = _ring(float(displacement_m[0]), float(displacement_m[1]), thetas,
                       *model.kernel_args(), q, kq, s, pen, tangential)
    return np.array([fx, fy])


def numerical_stiffness(bearing, equilibrium, defect=None, step_m=None):
    """
    Central-difference stiffness [[dFx/dx, dFx/dy], [dFy/dx, dFy/dy]] at an equilibrium, N/m.

    ``step_m`` defaults to 1e-4 of the displacement magnitude.
    """
    e = equilibrium.inner_ring_displacement_m
    h = step_m if step_m is not None else 1e-4 * float(np.hypot(*e))
    matrix = np.empty((2, 2))
    for b in range(2):
        delta = np.zeros(2)
        delta[b] = h
        plus = ring_force_n(bearing, equilibrium.load_n, e + delta,
                            equilibrium.cage_angle_rad, defect)
        minus = ring_force_n(bearing, equilibrium.load_n, e - delta,
                             equilibrium.cage_angle_rad, defect)
        matrix[:, b] = (plus - minus) / (2.0 * h)
    return matrix


def stiffness_sweep(bearing, load_n, defect=None, cage_steps=360, span_rad=2.0 * math.pi,
                    load_angle_rad=LOAD_ZONE_ANGLE_RAD):
    """
    Equilibrium and stiffness at ``cage_steps`` cage angles evenly over ``span_rad``.

    The cage angles are ``span_rad * k / cage_steps`` (k = 0 .. steps-1; element 0 starts on the
    load-zone centre). The pattern repeats every element spacing, so ``span_rad`` =
    ``bearing.element_spacing_rad`` gives the same means as a full revolution.

    Returns
    -------
    StiffnessSweep
        Per-angle displacement, stiffness, element loads and counts; ``.to_dict()`` for JSON.

    Raises
    ------
    ParameterError, ConvergenceError
        As :func:`solve_equilibrium`.

    """
    if isinstance(cage_steps, bool) or int(cage_steps) != cage_steps:
        raise ParameterError('cage_steps', cage_steps, 'must be a whole number >= 1')
    steps = int(require_range('cage_steps', cage_steps, 1, 1_000_000))
    span = require_range('span_rad', span_rad, 0.0, 2.0 * math.pi, low_inclusive=False)
    model = _model(bearing, load_n, defect, load_angle_rad)
    angles = span * np.arange(steps) / steps
    z = model.n_elements
    out_x = np.empty(steps)
    out_y = np.empty(steps)
    out_k = np.empty((steps, 2, 2))
    out_loads = np.empty((steps, z))
    out_loaded = np.empty(steps, dtype=np.int64)
    out_in_defect = np.empty(steps, dtype=np.int64)
    out_residual = np.empty(steps)
    ex, ey = model.initial_guess()
    status, failed = _sweep(angles, z, model.fx_load, model.fy_load, ex, ey,
                            *model.kernel_args(), model.scale_m, out_x, out_y, out_k, out_loads,
                            out_loaded, out_in_defect, out_residual)
    if status != STATUS_OK:
        _raise_convergence(status, out_residual[failed], load_n, angles[failed])
    span_defect = None
    if defect is not None:
        half = 0.5 * defect.angle_rad(bearing)
        span_defect = (defect.centre_angle_rad - half, defect.centre_angle_rad + half)
    return StiffnessSweep(
        bearing_name=bearing.name, load_n=float(load_n),
        element_spacing_rad=bearing.element_spacing_rad, cage_angles_rad=angles,
        inner_ring_x_m=out_x, inner_ring_y_m=out_y, stiffness_n_per_m=out_k,
        element_loads_n=out_loads, n_loaded=out_loaded, n_in_defect=out_in_defect,
        residual_n=out_residual, defect_span_rad=span_defect)
