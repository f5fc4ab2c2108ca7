"""
Numba force kernels and the fixed-step integrator of the multi-body bearing model.

Model (physics.md A1 "with ball DOFs", A2-A4; Sawalhi & Randall 2008 for the 5-DOF base):

* shaft / inner ring (x_s, y_s), pedestal / outer ring (x_p, y_p), SR resonator y_b tied to the
  pedestal vertically, and one radial DOF u_j per rolling element (outward from the pitch
  circle);
* inner contact, radial Hertz: Q_i = K_i <s . e_r - u - P_d/2>^n (+ c d/dt while in contact);
* outer contact through the lead's finite-size kernel :func:`bearing_health.defect.outer_contact`
  in its precomputed-corner form :func:`~bearing_health.defect.outer_contact_rotated` (same
  results to round-off; the element's cos / sin come from the integrator by rotation, so a
  sub-step needs no trigonometry) (element circle of radius r, centre at radius
  rho = dm/2 + u - p . e_r in the outer-ring frame):
  Q_o = K_o pen^n (+ c d(pen)/dt while in contact) along the returned direction (n_r, n_t); the
  element takes the radial part, the pedestal takes the whole reaction and the cage (kinematic)
  the element's tangential part;
* element radial equation: m_b u'' = Q_i + Q_o n_r + m_b omega_c^2 (dm/2 + u) - m_b g sin(theta);
* element angles from cage kinematics plus a slip jitter redrawn once per revolution (A4).

Numerics (A6, our choices):

* rings and resonator: classical RK4 at a macro step H (a whole fraction of the output sample
  interval; omega_max H <= 0.55 for the highest structural mode, the pedestal-resonator mode);
* elements away from the defect are quasi-static: their force is the series contact
  K_s <delta>^n (K_s of physics.md A2, minus the centrifugal/gravity share w F, w =
  K_i^(1/n) / (K_i^(1/n) + K_o^(1/n))) plus the series contact damping (c / 2) d(delta)/dt, and
  their radial inertia is added to the rings' mass matrix along e_r; all of it is linearised in
  the ring displacement once per output sample at the mid-sample cage angle, with the rate of
  change from the cage rotation (the rings move nanometres per sample against micrometre
  deflections);
* elements near the defect (a window from just before the entry corner to a few damping times
  after the exit) integrate their radial DOF with velocity Verlet sub-steps h = H / n_sub
  (omega_element h <= 0.45), against the ring motion predicted by a second-order Taylor expansion
  over the macro step; their forces at t, t + H/2 and t + H feed the ring RK4 stages;
* the output is the exact model state sampled at the output instants (no decimation): the
  accelerations are those of the RK4 first stage at each sample time.
"""

import math

from bearing_health.defect import (G_CENTRE, G_COS, G_DEPTH, G_EXIT, G_RADIUS, G_SIN, G_WALL_B,
                                   outer_contact_rotated, segment_contact)
import numba
import numpy as np

# --- cfg indices --------------------------------------------------------------------------
M_S = 0
C_S = 1
K_S = 2
M_P = 3
C_P = 4
K_P = 5
M_R = 6
C_R = 7
K_R = 8
M_B = 9
K_IN = 10
K_OUT = 11
K_SER = 12
N_EXP = 13
HALF_CLEAR = 14
R_EL = 15
R_PITCH = 16
C_CONT = 17
GRAV = 18
F_LX = 19
F_LY = 20
OMEGA_C = 21
W_SPLIT = 22
WIN_LO = 23
WIN_HI = 24
REDRAW = 25
H_MACRO = 26
QS_ON = 27
DEFECT_ON = 28
ENTRY_REL = 29
MEAS = 30
RUNAWAY = 31
CENTRE = 32
DEPTH = 33
KZ_LO = 34
KZ_HI = 35
INV_MS = 36
INV_MP = 37
INV_MR = 38
INV_MB = 39
N_CFG = 40

# --- ring state indices -------------------------------------------------------------------
XS = 0
YS = 1
XP = 2
YP = 3
YB = 4
N_RING = 10

# --- per-element float data ---------------------------------------------------------------
OFF = 0
XI = 1
QI = 2
QO = 3
ACC = 4
FSX = 5
FSY = 6
FPX = 7
FPY = 8
E_T = 9
E_TH = 10
E_Q = 11
D_T = 12
X_T = 13
X_TH = 14
PEAK = 15
PREV_REL = 16
PREV_PEN = 17
PREV_NT = 18
PREV_QO = 19
THETA = 20
COS_OFF = 21
SIN_OFF = 22
R_T = 23
N_ELF = 24

# --- per-element int data -----------------------------------------------------------------
DYN = 0
PSTATE = 1
REV = 2
K0 = 3
INWIN = 4
N_ELI = 5

# --- event columns ------------------------------------------------------------------------
EV_ELEMENT = 0
EV_ENTRY_T = 1
EV_ENTRY_TH = 2
EV_EXIT_T = 3
EV_EXIT_TH = 4
EV_DESTRESS_T = 5
EV_PEAK_Q = 6
EV_ENTRY_Q = 7
EV_RESTRESS_T = 8
N_EV = 9

STATUS_OK = 0
STATUS_NAN = 1
STATUS_RUNAWAY = 2
STATUS_EVENTS_FULL = 3

TWO_PI = 2.0 * math.pi
INV_TWO_PI = 1.0 / TWO_PI
N_LIN = 16
LIN_SIZE = N_LIN + 16
DESTRESS_FRACTION = 0.1
# Re-stress marker: the exit-corner load reaches this share of the load the element had
# at entry (the part of the re-stress that a vibration burst shows, for diagnosis).
RESTRESS_FRACTION = 0.5


@numba.njit(cache=True, inline='always')
def _hertz(constant, deflection, exponent):
    if deflection <= 0.0:
        return 0.0
    if exponent == 1.5:
        return constant * deflection * math.sqrt(deflection)
    return constant * deflection ** exponent


@numba.njit(cache=True, inline='always')
def _wrap(angle):
    return angle - TWO_PI * math.floor((angle + math.pi) * INV_TWO_PI)


SMALL_ANGLE_RAD = 1e-3


@numba.njit(cache=True)
def element_forces(theta, c, s, u, du, sx, sy, vsx, vsy, px, py, vpx, vpy, cfg, geom,
                   floor_theta, floor_depth):
    """
    Contact forces and radial acceleration of one element with a radial DOF.

    ``(c, s)`` = (cos theta, sin theta); ``geom`` is the defect's
    :func:`bearing_health.defect.kernel_geometry`. Returns ``(q_inner_n, q_outer_n, n_radial,
    n_tangential, penetration_m, accel_m_s2, theta_outer_rad, exit_wall_penetration_m)``;
    ``(n_radial, n_tangential)`` is the direction of the outer force on the element,
    ``theta_outer_rad`` the element's angle seen from the outer ring's centre and the last value
    the approach to the exit wall alone (NaN when the kernel was not needed).
    """
    omega = cfg[OMEGA_C]
    n = cfg[N_EXP]
    c_cont = cfg[C_CONT]
    # Inner contact (physics.md A1: delta_i = s . e_r - u - c_d / 2).
    d_in = sx * c + sy * s - u - cfg[HALF_CLEAR]
    q_in = 0.0
    if d_in > 0.0:
        rate = vsx * c + vsy * s + omega * (-sx * s + sy * c) - du
        q_in = _hertz(cfg[K_IN], d_in, n) + c_cont * rate
        if q_in < 0.0:
            q_in = 0.0
    # Outer contact in the outer-ring frame, finite-size kernel (physics.md A3).
    p_r = px * c + py * s
    p_t = -px * s + py * c
    radius = cfg[R_PITCH] + u
    rho = radius - p_r
    shift = p_t / rho
    theta_outer = theta - shift
    rel = _wrap(theta_outer - cfg[CENTRE])
    wall_pen = np.nan
    if cfg[KZ_LO] <= rel <= cfg[KZ_HI]:
        # cos / sin of rel = theta - shift - centre by rotating (c, s): the shift is a ring
        # displacement over the pitch radius (~1e-4 rad), where the series to shift^5 is exact
        # to round-off.
        if abs(shift) < SMALL_ANGLE_RAD:
            sq = shift * shift
            c_shift = 1.0 - sq * (0.5 - sq * (1.0 / 24.0))
            s_shift = shift * (1.0 - sq * (1.0 / 6.0 - sq * (1.0 / 120.0)))
        else:
            c_shift = math.cos(shift)
            s_shift = math.sin(shift)
        c_o = c * c_shift + s * s_shift
        s_o = s * c_shift - c * s_shift
        c_rel = c_o * geom[G_COS] + s_o * geom[G_SIN]
        s_rel = s_o * geom[G_COS] - c_o * geom[G_SIN]
        pen, n_r, n_t, wall_pen = outer_contact_rotated(rel, c_rel, s_rel, rho, cfg[R_EL], geom,
                                                        floor_theta, floor_depth)
    else:
        # Both corners out of the element's reach: the kernel's intact-arc answer, exactly.
        pen, n_r, n_t = rho + cfg[R_EL] - (cfg[R_PITCH] + cfg[R_EL]), -1.0, 0.0
    q_out = 0.0
    if pen > 0.0:
        v_r = du - (vpx * c + vpy * s) - omega * p_t
        v_t = omega * radius - (-vpx * s + vpy * c)
        rate = -(n_r * v_r + n_t * v_t)
        q_out = _hertz(cfg[K_OUT], pen, n) + c_cont * rate
        if q_out < 0.0:
            q_out = 0.0
    accel = (q_in + q_out * n_r) * cfg[INV_MB] + omega * omega * radius - cfg[GRAV] * s
    return q_in, q_out, n_r, n_t, pen, accel, theta_outer, wall_pen


@numba.njit(cache=True)
def element_equilibrium(theta, c, s, sx, sy, px, py, cfg, geom, floor_theta, floor_depth):
    """
    Radial position u (m) where a static element balances (bisection; forces are monotone in u).

    Returns ``(u_m, q_inner_n, q_outer_n)``.
    """
    lo = sx * c + sy * s - cfg[HALF_CLEAR] - 1e-3
    hi = px * c + py * s + cfg[DEPTH] + 1e-4
    omega = cfg[OMEGA_C]
    q_in = 0.0
    q_out = 0.0
    mid = 0.5 * (lo + hi)
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        q_in, q_out, n_r, n_t, pen, acc, th_o, wall_pen = element_forces(
            theta, c, s, mid, 0.0, sx, sy, 0.0, 0.0, px, py, 0.0, 0.0, cfg, geom,
            floor_theta, floor_depth)
        # Remove the velocity-dependent parts (rolling over a corner adds an approach rate).
        if pen > 0.0:
            q_out = _hertz(cfg[K_OUT], pen, cfg[N_EXP])
        d_in = sx * c + sy * s - mid - cfg[HALF_CLEAR]
        q_in = _hertz(cfg[K_IN], d_in, cfg[N_EXP])
        net = q_in + q_out * n_r + cfg[M_B] * (omega * omega * (cfg[R_PITCH] + mid)
                                               - cfg[GRAV] * s)
        if net > 0.0:
            lo = mid
        else:
            hi = mid
        if hi - lo < 1e-16:
            break
    return mid, q_in, q_out


@numba.njit(cache=True, inline='always')
def massless_force(c, s, ex, ey, cfg):
    """
    Quasi-static (massless) element: ``(q_inner_n, q_outer_n, tangent_n_per_m)``.

    Series contact K_s <delta>^n with delta = e . e_r - P_d/2 (physics.md A1/A2); the body force
    F = m_b (omega_c^2 dm/2 - g sin theta) goes to the outer contact, minus its share w F from
    the inner one (first order in F / Q).
    """
    omega = cfg[OMEGA_C]
    force = cfg[M_B] * (omega * omega * cfg[R_PITCH] - cfg[GRAV] * s)
    delta = ex * c + ey * s - cfg[HALF_CLEAR]
    q_in = 0.0
    tangent = 0.0
    if delta > 0.0:
        n = cfg[N_EXP]
        if n == 1.5:
            root = math.sqrt(delta)
            q_in = cfg[K_SER] * delta * root
            tangent = 1.5 * cfg[K_SER] * root
        else:
            q_in = cfg[K_SER] * delta ** n
            tangent = n * cfg[K_SER] * delta ** (n - 1.0)
        q_in -= cfg[W_SPLIT] * force
        if q_in <= 0.0:
            q_in = 0.0
            tangent = 0.0
    q_out = q_in + force
    if q_out < 0.0:
        q_out = 0.0
    return q_in, q_out, tangent


@numba.njit(cache=True, inline='always')
def ring_derivative(y, dy, lin, nodes, dt_lin, cfg):
    """
    Return the derivative of the 10 ring states (x_s, y_s, x_p, y_p, y_b and their velocities).

    ``lin`` = [G0x, G0y, e0x, e0y, Jxx, Jxy, Jyy, Cx, Cy, dG0x/dt, dG0y/dt, Dxx, Dxy, Dyy,
    Grx, Gry, inverse 4x4 mass matrix of (x_s, y_s, x_p, y_p) row by row] (D: contact damping
    on the relative ring velocity, Gr: its part from the rolling): linearised massless-element
    force on the shaft (-G) and pedestal (+G + C); ``dt_lin`` the time from the linearisation
    instant; ``nodes`` = forces of the integrated elements on the shaft (x, y) and pedestal
    (x, y).
    """
    ex = y[XS] - y[XP] - lin[2]
    ey = y[YS] - y[YP] - lin[3]
    dvx = y[5] - y[7]
    dvy = y[6] - y[8]
    gx = (lin[0] + lin[4] * ex + lin[5] * ey + lin[9] * dt_lin + lin[11] * dvx + lin[12] * dvy
          + lin[14])
    gy = (lin[1] + lin[5] * ex + lin[6] * ey + lin[10] * dt_lin + lin[12] * dvx + lin[13] * dvy
          + lin[15])
    g = cfg[GRAV]
    fsx = -gx + nodes[0] + cfg[F_LX] - cfg[K_S] * y[XS] - cfg[C_S] * y[5]
    fsy = -gy + nodes[1] + cfg[F_LY] - cfg[K_S] * y[YS] - cfg[C_S] * y[6] - cfg[M_S] * g
    spring_r = cfg[K_R] * (y[YB] - y[YP]) + cfg[C_R] * (y[9] - y[8])
    fpx = gx + lin[7] + nodes[2] - cfg[K_P] * y[XP] - cfg[C_P] * y[7]
    fpy = (gy + lin[8] + nodes[3] - cfg[K_P] * y[YP] - cfg[C_P] * y[8] + spring_r
           - cfg[M_P] * g)
    for k in range(5):
        dy[k] = y[5 + k]
    # Ring accelerations through the inverse mass matrix (ring masses plus the quasi-static
    # elements' inertia, see _linearise).
    for r in range(4):
        base = N_LIN + 4 * r
        dy[5 + r] = (lin[base] * fsx + lin[base + 1] * fsy + lin[base + 2] * fpx
                     + lin[base + 3] * fpy)
    dy[9] = -spring_r * cfg[INV_MR] - g


@numba.njit(cache=True)
def _linearise(y, elf, eli, cfg, c_phase, s_phase, lin, qi_rec, qo_rec):
    """
    Fill ``lin`` with the massless elements' force, tangent and rate of change.

    Evaluated at the current ring displacement and at the element angles phase + offset + slip,
    where ``(c_phase, s_phase)`` are the cosine and sine of the cage phase at the middle of the
    output sample interval (each element's own cos / sin of offset + slip are cached in
    ``elf[:, COS_OFF]``, ``elf[:, SIN_OFF]``).
    """
    ex = y[XS] - y[XP]
    ey = y[YS] - y[YP]
    omega = cfg[OMEGA_C]
    for k in range(N_LIN):
        lin[k] = 0.0
    lin[2] = ex
    lin[3] = ey
    # Mass matrix: the quasi-static element moves with u' = w s_r' + (1 - w) p_r' when loaded
    # (w = inner share of the series compliance split) and with the outer ring when not, so its
    # radial inertia m_b adds A = m_b a a^T along e_r (a = (w, 1 - w) resp. (0, 1)) to the rings.
    # A is grams against kilograms: M^-1 = D^-1 - D^-1 A D^-1 to first order. Accumulated as
    # sum m_b e_r e_r^T over the loaded elements (l..) and over all of them (t..).
    m_b = cfg[M_B]
    damp = 0.5 * cfg[C_CONT]
    lcc = 0.0
    lcs = 0.0
    lss = 0.0
    tcc = 0.0
    tcs = 0.0
    tss = 0.0
    g0x = 0.0
    g0y = 0.0
    jxx = 0.0
    jxy = 0.0
    jyy = 0.0
    cx = 0.0
    cy = 0.0
    dgx = 0.0
    dgy = 0.0
    dxx = 0.0
    dxy = 0.0
    dyy = 0.0
    grx = 0.0
    gry = 0.0
    for j in range(elf.shape[0]):
        if eli[j, DYN] == 1:
            continue
        c = c_phase * elf[j, COS_OFF] - s_phase * elf[j, SIN_OFF]
        s = s_phase * elf[j, COS_OFF] + c_phase * elf[j, SIN_OFF]
        q_in, q_out, tangent = massless_force(c, s, ex, ey, cfg)
        cc = c * c
        cs = c * s
        ss = s * s
        tcc += cc
        tcs += cs
        tss += ss
        qi_rec[j] = q_in
        qo_rec[j] = q_out
        if q_in > 0.0:
            lcc += cc
            lcs += cs
            lss += ss
            # Contact damping of the two contacts in series (c / 2) on d(delta)/dt =
            # (s' - p') . e_r + omega e . e_t, as in the integrated elements.
            dxx += cc
            dxy += cs
            dyy += ss
            roll = omega * (-ex * s + ey * c)
            grx += roll * c
            gry += roll * s
        g0x += q_in * c
        g0y += q_in * s
        jxx += tangent * cc
        jxy += tangent * cs
        jyy += tangent * ss
        cx += (q_out - q_in) * c
        cy += (q_out - q_in) * s
        # d/dt of q e_r as the cage turns: (dq/dtheta e_r + q e_t) omega.
        dq = tangent * (-ex * s + ey * c)
        dgx += omega * (dq * c - q_in * s)
        dgy += omega * (dq * s + q_in * c)
    lin[0] = g0x
    lin[1] = g0y
    lin[4] = jxx
    lin[5] = jxy
    lin[6] = jyy
    lin[7] = cx
    lin[8] = cy
    lin[9] = dgx
    lin[10] = dgy
    lin[11] = damp * dxx
    lin[12] = damp * dxy
    lin[13] = damp * dyy
    lin[14] = damp * grx
    lin[15] = damp * gry
    w = cfg[W_SPLIT]
    ws = m_b * w * w
    wp = m_b * w * (1.0 - w)
    pp = m_b * (1.0 - w) * (1.0 - w)
    inv_s = cfg[INV_MS]
    inv_p = cfg[INV_MP]
    # Blocks of A: shaft-shaft w^2 L, shaft-pedestal w (1 - w) L, pedestal-pedestal
    # (1 - w)^2 L + (T - L) (the unloaded elements ride on the outer ring).
    for r in range(2):
        for col in range(2):
            if r == 0:
                lsum = lcc if col == 0 else lcs
                tsum = tcc if col == 0 else tcs
            else:
                lsum = lcs if col == 0 else lss
                tsum = tcs if col == 0 else tss
            diag = 1.0 if r == col else 0.0
            lin[N_LIN + 4 * r + col] = diag * inv_s - ws * lsum * inv_s * inv_s
            lin[N_LIN + 4 * r + 2 + col] = -wp * lsum * inv_s * inv_p
            lin[N_LIN + 4 * (2 + r) + col] = -wp * lsum * inv_p * inv_s
            lin[N_LIN + 4 * (2 + r) + 2 + col] = (diag * inv_p - (pp * lsum + m_b * (tsum - lsum))
                                                  * inv_p * inv_p)


@numba.njit(cache=True, inline='always')
def _offset_trig(elf, j):
    """Cache cos / sin of element j's angular offset plus slip (after either changes)."""
    angle = elf[j, OFF] + elf[j, XI]
    elf[j, COS_OFF] = math.cos(angle)
    elf[j, SIN_OFF] = math.sin(angle)


@numba.njit(cache=True)
def _store_element(j, theta, q_in, q_out, n_r, n_t, acc, elf):
    _store_forces(j, math.cos(theta), math.sin(theta), q_in, q_out, n_r, n_t, acc, elf)


@numba.njit(cache=True, inline='always')
def _store_forces(j, c, s, q_in, q_out, n_r, n_t, acc, elf):
    elf[j, QI] = q_in
    elf[j, QO] = q_out
    elf[j, ACC] = acc
    elf[j, FSX] = -q_in * c
    elf[j, FSY] = -q_in * s
    elf[j, FPX] = -q_out * (n_r * c - n_t * s)
    elf[j, FPY] = -q_out * (n_r * s + n_t * c)


@numba.njit(cache=True)
def _switch_in(j, theta, y, u, du, elf, cfg, geom, floor_theta, floor_depth):
    """Start integrating element j at its static equilibrium, moving with the rings."""
    c = math.cos(theta)
    s = math.sin(theta)
    omega = cfg[OMEGA_C]
    uj, q_in, q_out = element_equilibrium(theta, c, s, y[XS], y[YS], y[XP], y[YP], cfg,
                                          geom, floor_theta, floor_depth)
    # d/dt (s . e_r) and d/dt (p . e_r) in the rotating element direction.
    ds = y[5] * c + y[6] * s + omega * (-y[XS] * s + y[YS] * c)
    dp = y[7] * c + y[8] * s + omega * (-y[XP] * s + y[YP] * c)
    d_in = y[XS] * c + y[YS] * s - uj - cfg[HALF_CLEAR]
    d_out = uj - (y[XP] * c + y[YP] * s)
    if d_in > 0.0 and d_out > 0.0:
        share = d_in / (d_in + d_out)
        duj = (1.0 - share) * ds + share * dp
    else:
        duj = dp
    u[j] = uj
    du[j] = duj
    q_in, q_out, n_r, n_t, pen, acc, th_o, wall_pen = element_forces(
        theta, c, s, uj, duj, y[XS], y[YS], y[5], y[6], y[XP], y[YP], y[7], y[8], cfg, geom,
        floor_theta, floor_depth)
    _store_element(j, theta, q_in, q_out, n_r, n_t, acc, elf)
    elf[j, PREV_PEN] = pen
    elf[j, PREV_NT] = n_t
    elf[j, PREV_QO] = q_out


@numba.njit(cache=True)
def _track(j, rel, t_prev, h, theta, pen, wall_pen, q_out, elf, eli, cfg, rho, geom):
    """
    Ground-truth bookkeeping of one element's pass over the defect (one sub-step).

    ``wall_pen`` is the kernel's approach to the exit wall alone (NaN: not computed, then it is
    computed here from ``rho``).
    """
    state = eli[j, PSTATE]
    entry_rel = cfg[ENTRY_REL]
    if state == 1 and rel >= entry_rel and elf[j, PREV_REL] < entry_rel:
        span = rel - elf[j, PREV_REL]
        frac = (entry_rel - elf[j, PREV_REL]) / span if span > 0.0 else 1.0
        elf[j, E_T] = t_prev + frac * h
        elf[j, E_TH] = _wrap(cfg[CENTRE] + entry_rel)
        elf[j, E_Q] = elf[j, PREV_QO]
        elf[j, D_T] = np.nan
        elf[j, R_T] = np.nan
        elf[j, PREV_NT] = -1.0
        eli[j, PSTATE] = 2
        state = 2
    if state == 2:
        if math.isnan(elf[j, D_T]) and q_out < DESTRESS_FRACTION * elf[j, E_Q]:
            elf[j, D_T] = t_prev + h
        # First contact with the exit wall / corner: the kernel's own segment distance to the
        # exit wall (foot to corner), so that it is seen even while the element still rests on
        # the entry corner (a defect shorter than the contact footprint).
        if math.isnan(wall_pen):
            centre = geom[G_CENTRE]
            wall_pen = segment_contact(
                rho, cfg[R_EL], centre + rel, centre + geom[G_WALL_B],
                geom[G_RADIUS] + geom[G_DEPTH], centre + geom[G_EXIT], geom[G_RADIUS])[0]
        if wall_pen > 0.0 and rel > entry_rel:
            frac = 1.0
            if elf[j, PREV_NT] < 0.0:
                frac = -elf[j, PREV_NT] / (wall_pen - elf[j, PREV_NT])
            elf[j, X_T] = t_prev + frac * h
            elf[j, X_TH] = _wrap(theta - cfg[OMEGA_C] * (1.0 - frac) * h)
            elf[j, PEAK] = q_out
            elf[j, R_T] = np.nan
            eli[j, PSTATE] = 3
        else:
            elf[j, PREV_NT] = wall_pen  # exit-wall approach of the previous sub-step
    elif state == 3:
        if q_out > elf[j, PEAK]:
            elf[j, PEAK] = q_out
        if math.isnan(elf[j, R_T]) and q_out >= RESTRESS_FRACTION * elf[j, E_Q]:
            elf[j, R_T] = t_prev + h
    elf[j, PREV_REL] = rel
    elf[j, PREV_PEN] = pen
    elf[j, PREV_QO] = q_out


@numba.njit(cache=True)
def _finish_pass(j, elf, events, n_events):
    if n_events >= events.shape[0]:
        return n_events
    events[n_events, EV_ELEMENT] = j
    events[n_events, EV_ENTRY_T] = elf[j, E_T]
    events[n_events, EV_ENTRY_TH] = elf[j, E_TH]
    events[n_events, EV_EXIT_T] = elf[j, X_T]
    events[n_events, EV_EXIT_TH] = elf[j, X_TH]
    events[n_events, EV_DESTRESS_T] = elf[j, D_T]
    events[n_events, EV_PEAK_Q] = elf[j, PEAK]
    events[n_events, EV_ENTRY_Q] = elf[j, E_Q]
    events[n_events, EV_RESTRESS_T] = elf[j, R_T]
    return n_events + 1


@numba.njit(cache=True)
def _update_elements(t, y, u, du, phi, elf, eli, cfg, geom, floor_theta, floor_depth,
                     jitter, jitter_row0, events, n_events):
    """Angles, slip redraws, window entry/exit and mode switches at the start of a step."""
    any_dyn = False
    for j in range(elf.shape[0]):
        base = phi + elf[j, OFF]
        rev = int(math.floor((base - cfg[REDRAW]) * INV_TWO_PI)) - eli[j, K0]
        if rev != eli[j, REV] and eli[j, INWIN] != 1:
            row = rev - jitter_row0
            if 0 <= row < jitter.shape[0]:
                elf[j, XI] = jitter[row, j]
                _offset_trig(elf, j)
            eli[j, REV] = rev
        theta = base + elf[j, XI]
        elf[j, THETA] = theta
        rel = _wrap(theta - cfg[CENTRE])
        inwin = 0
        if cfg[DEFECT_ON] > 0.0 and cfg[WIN_LO] <= rel <= cfg[WIN_HI]:
            inwin = 1
        if inwin != eli[j, INWIN]:
            if inwin == 1:
                eli[j, PSTATE] = 1 if rel < cfg[ENTRY_REL] else 0
                elf[j, PREV_REL] = rel
            else:
                if eli[j, PSTATE] == 3:
                    n_events = _finish_pass(j, elf, events, n_events)
                eli[j, PSTATE] = 0
            eli[j, INWIN] = inwin
        want = 1 if (inwin == 1 or cfg[QS_ON] == 0.0) else 0
        if want == 1 and eli[j, DYN] == 0:
            _switch_in(j, theta, y, u, du, elf, cfg, geom, floor_theta, floor_depth)
            elf[j, PREV_REL] = rel
        eli[j, DYN] = want
        if want == 1:
            any_dyn = True
    return any_dyn, n_events


@numba.njit(cache=True, inline='always')
def _add_force(nodes, q_in, q_out, n_r, n_t, c, s, weight):
    nodes[0] -= weight * q_in * c
    nodes[1] -= weight * q_in * s
    nodes[2] -= weight * q_out * (n_r * c - n_t * s)
    nodes[3] -= weight * q_out * (n_r * s + n_t * c)


@numba.njit(cache=True)
def advance(y, u, du, aux, elf, eli, cfg, geom, floor_theta, floor_depth, jitter,
            jitter_row0, n_samples, n_macro, n_sub, out_signal, record, out_qi, out_qo,
            out_e, events):
    """
    Integrate ``n_samples`` output samples (``n_macro`` RK4 steps each) in place.

    ``aux`` = [time_s, cage_angle_rad (unwrapped), n_events]; returns a status code
    (STATUS_OK, STATUS_NAN, STATUS_RUNAWAY).
    """
    z = u.shape[0]
    big_h = cfg[H_MACRO]
    h = big_h / n_sub
    omega = cfg[OMEGA_C]
    # Forces at H/2: a sub-step node when n_sub is even, else the mean of the two around it.
    mid_a = n_sub // 2
    mid_b = (n_sub + 1) // 2
    w_mid = 1.0 if mid_a == mid_b else 0.5
    dt_sample = big_h * n_macro
    rot_c = np.empty(n_sub + 1)
    rot_s = np.empty(n_sub + 1)
    for q in range(n_sub + 1):
        rot_c[q] = math.cos(omega * q * h)
        rot_s[q] = math.sin(omega * q * h)
    lin = np.zeros(LIN_SIZE)
    node0 = np.zeros(4)
    node_mid = np.zeros(4)
    node_end = np.zeros(4)
    k1 = np.zeros(N_RING)
    k2 = np.zeros(N_RING)
    k3 = np.zeros(N_RING)
    k4 = np.zeros(N_RING)
    tmp = np.zeros(N_RING)
    qi_rec = np.zeros(z)
    qo_rec = np.zeros(z)
    n_events = int(aux[2])
    meas = int(cfg[MEAS])
    t = aux[0]
    phi = aux[1]
    for i in range(n_samples):
        # Once per output sample: angles, slip, window switches, massless linearisation.
        any_dyn, n_events = _update_elements(t, y, u, du, phi, elf, eli, cfg, geom,
                                             floor_theta, floor_depth, jitter, jitter_row0,
                                             events, n_events)
        phase = phi + 0.5 * omega * dt_sample
        _linearise(y, elf, eli, cfg, math.cos(phase), math.sin(phase), lin, qi_rec, qo_rec)
        t_lin = t + 0.5 * dt_sample
        for k in range(n_macro):
            t_step = t + k * big_h
            for m in range(4):
                node0[m] = 0.0
                node_mid[m] = 0.0
                node_end[m] = 0.0
            if any_dyn:
                for j in range(z):
                    if eli[j, DYN] == 1:
                        node0[0] += elf[j, FSX]
                        node0[1] += elf[j, FSY]
                        node0[2] += elf[j, FPX]
                        node0[3] += elf[j, FPY]
            ring_derivative(y, k1, lin, node0, t_step - t_lin, cfg)
            if k == 0:
                if meas == 0:
                    out_signal[i] = k1[9]
                elif meas == 1:
                    out_signal[i] = k1[8]
                else:
                    out_signal[i] = k1[7]
                if record:
                    for j in range(z):
                        if eli[j, DYN] == 1:
                            out_qi[i, j] = elf[j, QI]
                            out_qo[i, j] = elf[j, QO]
                        else:
                            out_qi[i, j] = qi_rec[j]
                            out_qo[i, j] = qo_rec[j]
                    out_e[i, 0] = y[XS] - y[XP]
                    out_e[i, 1] = y[YS] - y[YP]
            if any_dyn:
                for j in range(z):
                    if eli[j, DYN] == 0:
                        continue
                    theta0 = elf[j, THETA] + omega * k * big_h
                    uj = u[j]
                    duj = du[j]
                    aj = elf[j, ACC]
                    q_in = elf[j, QI]
                    q_out = elf[j, QO]
                    n_r = -1.0
                    n_t = 0.0
                    c = 1.0
                    s = 0.0
                    c0 = math.cos(theta0)
                    s0 = math.sin(theta0)
                    for q in range(1, n_sub + 1):
                        # Velocity Verlet against the Taylor-predicted ring motion.
                        tau = q * h
                        half_v = duj + 0.5 * h * aj
                        uj += h * half_v
                        v_pred = half_v + 0.5 * h * aj
                        theta = theta0 + omega * tau
                        # cos / sin of theta0 + omega tau by rotation (one trig pair per step).
                        c = c0 * rot_c[q] - s0 * rot_s[q]
                        s = s0 * rot_c[q] + c0 * rot_s[q]
                        half_tau2 = 0.5 * tau * tau
                        q_in, q_out, n_r, n_t, pen, acc, th_o, wall_pen = element_forces(
                            theta, c, s, uj, v_pred,
                            y[XS] + y[5] * tau + k1[5] * half_tau2,
                            y[YS] + y[6] * tau + k1[6] * half_tau2,
                            y[5] + k1[5] * tau, y[6] + k1[6] * tau,
                            y[XP] + y[7] * tau + k1[7] * half_tau2,
                            y[YP] + y[8] * tau + k1[8] * half_tau2,
                            y[7] + k1[7] * tau, y[8] + k1[8] * tau, cfg, geom,
                            floor_theta, floor_depth)
                        duj = half_v + 0.5 * h * acc
                        aj = acc
                        if eli[j, PSTATE] > 0:
                            rho = 0.0
                            if math.isnan(wall_pen):
                                rho = cfg[R_PITCH] + uj - (
                                    (y[XP] + y[7] * tau + k1[7] * half_tau2) * c
                                    + (y[YP] + y[8] * tau + k1[8] * half_tau2) * s)
                            _track(j, _wrap(th_o - cfg[CENTRE]), t_step + tau - h, h, th_o, pen,
                                   wall_pen, q_out, elf, eli, cfg, rho, geom)
                        if q == mid_a or q == mid_b:
                            _add_force(node_mid, q_in, q_out, n_r, n_t, c, s, w_mid)
                    _add_force(node_end, q_in, q_out, n_r, n_t, c, s, 1.0)
                    u[j] = uj
                    du[j] = duj
                    _store_forces(j, c, s, q_in, q_out, n_r, n_t, aj, elf)
            # RK4 of the rings (the element forces are known functions of time here).
            for m in range(N_RING):
                tmp[m] = y[m] + 0.5 * big_h * k1[m]
            ring_derivative(tmp, k2, lin, node_mid, t_step + 0.5 * big_h - t_lin, cfg)
            for m in range(N_RING):
                tmp[m] = y[m] + 0.5 * big_h * k2[m]
            ring_derivative(tmp, k3, lin, node_mid, t_step + 0.5 * big_h - t_lin, cfg)
            for m in range(N_RING):
                tmp[m] = y[m] + big_h * k3[m]
            ring_derivative(tmp, k4, lin, node_end, t_step + big_h - t_lin, cfg)
            for m in range(N_RING):
                y[m] += big_h / 6.0 * (k1[m] + 2.0 * k2[m] + 2.0 * k3[m] + k4[m])
        t += dt_sample
        phi += omega * dt_sample
        # Stability check once per output sample.
        bad = False
        for m in range(N_RING):
            if not math.isfinite(y[m]):
                bad = True
        for j in range(z):
            if not math.isfinite(u[j]):
                bad = True
        status = STATUS_OK
        if bad:
            status = STATUS_NAN
        elif abs(y[XS] - y[XP]) > cfg[RUNAWAY] or abs(y[YS] - y[YP]) > cfg[RUNAWAY]:
            status = STATUS_RUNAWAY
        if status != STATUS_OK:
            aux[0] = t
            aux[1] = phi
            aux[2] = n_events
            return status
    aux[0] = t
    aux[1] = phi
    aux[2] = n_events
    return STATUS_OK


@numba.njit(cache=True)
def full_rhs(t, state, cfg, geom, floor_theta, floor_depth, offsets, k0, jitter, phi0):
    """
    Right-hand side of the full model (every element integrated) for a generic ODE solver.

    ``state`` = [10 ring states, u (Z), du (Z)]; element j sits at phi0 + omega_c t +
    offsets[j] + jitter[rev, j] with the same per-revolution slip rows as :func:`advance`.
    Returns the derivative (same layout).
    """
    z = offsets.shape[0]
    out = np.zeros(state.shape[0])
    nodes = np.zeros(4)
    lin = np.zeros(LIN_SIZE)
    for r in range(4):
        lin[N_LIN + 5 * r] = cfg[INV_MS] if r < 2 else cfg[INV_MP]
    y = state[:N_RING]
    phi = phi0 + cfg[OMEGA_C] * t
    for j in range(z):
        base = phi + offsets[j]
        rev = int(math.floor((base - cfg[REDRAW]) * INV_TWO_PI)) - k0[j]
        row = min(max(rev, 0), jitter.shape[0] - 1)
        theta = base + jitter[row, j]
        c = math.cos(theta)
        s = math.sin(theta)
        uj = state[N_RING + j]
        duj = state[N_RING + z + j]
        q_in, q_out, n_r, n_t, pen, acc, th_o, wall_pen = element_forces(
            theta, c, s, uj, duj, y[XS], y[YS], y[5], y[6], y[XP], y[YP], y[7], y[8], cfg,
            geom, floor_theta, floor_depth)
        _add_force(nodes, q_in, q_out, n_r, n_t, c, s, 1.0)
        out[N_RING + j] = duj
        out[N_RING + z + j] = acc
    dy = np.zeros(N_RING)
    ring_derivative(y, dy, lin, nodes, 0.0, cfg)
    out[:N_RING] = dy
    return out
