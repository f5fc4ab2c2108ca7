"""
Batch and streaming front end of the multi-body bearing simulator (issue 4).

``simulate(params, duration_s)`` returns one :class:`~bearing_health.recording.Recording`;
``Simulator(params).next_chunk(n_samples)`` yields consecutive chunks with continuous state, and
``Simulator.update(...)`` changes speed, load or defect between chunks. The physics and the
numerics are described in :mod:`bearing_health.dynamics.model`.
"""

from dataclasses import dataclass, replace
import math

from bearing_health.bearing import cage_speed_rad_s
from bearing_health.contact import contact_stiffness, linearised_stiffness_n_per_m
from bearing_health.defect import defect_profile, kernel_geometry, LOAD_ZONE_ANGLE_RAD
from bearing_health.dynamics import model as mdl
from bearing_health.dynamics.params import SimulationParams
from bearing_health.errors import ParameterError, SimulationError
from bearing_health.progress import Progress
from bearing_health.recording import Recording
import numpy as np

DAMPING_RATIO = 0.05
MACRO_OMEGA_DT = 0.55  # RK4: phase error (omega H)^5 / 120 per step, stable to 2.8
ELEMENT_OMEGA_DT = 0.45
UNCHANGED = object()
TRUTH_KEYS = ('element_index', 'entry_times_s', 'entry_angles_rad', 'exit_times_s',
              'exit_angles_rad', 'destress_times_s', 'peak_exit_force_n', 'entry_force_n',
              'restress_times_s')


def _line_step(shaft_residual, s, p, r, move):
    """
    Return ``(step, residual there)`` along a Newton ``move`` of the static shaft position.

    The full move is kept when it lowers the residual. Otherwise the step goes to the minimum
    of the potential energy along the move: the residual is minus the energy's gradient and
    the energy is convex in the shaft position (Hertz contacts of massless elements), so
    ``residual . move`` falls monotonically through zero there (bisection). Halving the move
    until the residual falls stalls where the shaft must slide along one contact to the next
    (a clearance at light load): the residual rises on the way there.
    """
    trial = shaft_residual(s + move, p)
    if np.max(np.abs(trial)) < np.max(np.abs(r)) or not float(np.dot(r, move)) > 0.0 \
            or float(np.dot(trial, move)) >= 0.0:
        return move, trial
    lo, hi = 0.0, 1.0
    for _ in range(50):
        mid = 0.5 * (lo + hi)
        if float(np.dot(shaft_residual(s + mid * move, p), move)) > 0.0:
            lo = mid
        else:
            hi = mid
    step = 0.5 * (lo + hi) * move
    return step, shaft_residual(s + step, p)


@dataclass(frozen=True)
class StepInfo:
    """How the integrator was set up: steps and the frequencies they come from."""

    macro_step_s: float
    element_step_s: float
    macro_steps_per_sample: int
    element_substeps: int
    highest_structural_hz: float
    element_mode_hz: float
    window_rad: tuple


def _peak_element_load_n(params):
    # Stribeck-type design value with clearance, about 5 Fr / Z (Harris; physics.md D3).
    bearing = params.bearing
    body = bearing.element_mass_kg * (params.gravity_m_s2 + cage_speed_rad_s(
        bearing, params.shaft_hz) ** 2 * 0.5 * bearing.pitch_diameter_m)
    return max(5.0 * (params.radial_load_n + params.shaft_mass_kg * params.gravity_m_s2)
               / bearing.n_elements, 10.0 * body, 1.0)


class Simulator:
    """
    Streaming simulator with continuous state.

    Parameters
    ----------
    params : SimulationParams
        Model, operating point, output and noise settings.

    """

    def __init__(self, params):
        if not isinstance(params, SimulationParams):
            raise ParameterError('params', params, 'must be a SimulationParams')
        self.params = params
        bearing = params.bearing
        self._z = int(bearing.n_elements)
        seeds = np.random.SeedSequence(params.seed).spawn(2)
        self._jitter_rng = np.random.default_rng(seeds[0])
        self._noise_rng = np.random.default_rng(seeds[1])
        self._jitter_rows = []
        self._noise_sigma = params.noise_rms_m_s2
        self.add_noise = True
        self.time_s = 0.0
        self.y = np.zeros(mdl.N_RING)
        self.u = np.zeros(self._z)
        self.du = np.zeros(self._z)
        self.aux = np.zeros(3)
        self.elf = np.zeros((self._z, mdl.N_ELF))
        self.eli = np.zeros((self._z, mdl.N_ELI), dtype=np.int64)
        self.eli[:, mdl.INWIN] = -1
        self._configure(params)
        spacing = bearing.element_spacing_rad
        if params.initial_cage_angle_rad is not None:
            cage0 = params.initial_cage_angle_rad
        elif params.defect is not None:
            cage0 = params.defect.centre_angle_rad - 0.5 * spacing
        else:
            cage0 = 0.0
        self.elf[:, mdl.OFF] = LOAD_ZONE_ANGLE_RAD + cage0 + spacing * np.arange(self._z)
        self.eli[:, mdl.K0] = np.floor((self.elf[:, mdl.OFF] - self.cfg[mdl.REDRAW])
                                       / (2.0 * math.pi)).astype(np.int64)
        self._ensure_jitter(1)
        self.elf[:, mdl.XI] = self._jitter_rows[0]
        self.elf[:, mdl.THETA] = self.elf[:, mdl.OFF] + self.elf[:, mdl.XI]
        self.elf[:, mdl.COS_OFF] = np.cos(self.elf[:, mdl.THETA])
        self.elf[:, mdl.SIN_OFF] = np.sin(self.elf[:, mdl.THETA])
        self._solve_static()
        self._pending = []

    # --- set-up ---------------------------------------------------------------------------
    def _configure(self, params):
        """Fill the numeric configuration from ``params`` (also after :meth:`update`)."""
        bearing = params.bearing
        stiffness = contact_stiffness(bearing)
        n = stiffness.exponent
        k_in, k_out, k_ser = stiffness.inner, stiffness.outer, stiffness.combined
        m_b = bearing.element_mass_kg
        omega_c = cage_speed_rad_s(bearing, params.shaft_hz)
        q_peak = _peak_element_load_n(params)
        k_elem = (linearised_stiffness_n_per_m(k_in, n, 2.0 * q_peak)
                  + linearised_stiffness_n_per_m(k_out, n, 2.0 * q_peak))
        omega_elem = math.sqrt(k_elem / m_b)
        c_cont = params.contact_damping_n_s_per_m
        if c_cont is None:
            c_cont = DAMPING_RATIO * math.sqrt(
                (linearised_stiffness_n_per_m(k_in, n, q_peak)
                 + linearised_stiffness_n_per_m(k_out, n, q_peak)) * m_b)
        # Bearing radial stiffness estimate ~ n Fr / delta_r (physics.md D3), for the modes.
        load = max(params.radial_load_n + params.shaft_mass_kg * params.gravity_m_s2, 1.0)
        delta_r = (q_peak / k_ser) ** (1.0 / n)
        k_bearing = n * load / delta_r
        c_s = params.shaft_damping_n_s_per_m
        if c_s is None:
            c_s = 2.0 * DAMPING_RATIO * math.sqrt(k_bearing * params.shaft_mass_kg)
        c_p = params.pedestal_damping_n_s_per_m
        if c_p is None:
            c_p = 2.0 * DAMPING_RATIO * math.sqrt(params.pedestal_stiffness_n_per_m
                                                  * params.pedestal_mass_kg)
        omega_struct = _highest_mode_rad_s(params, 2.0 * k_bearing)
        dt_sample = 1.0 / params.fs_hz
        macro = params.macro_step_s or MACRO_OMEGA_DT / omega_struct
        n_macro = max(1, int(math.ceil(dt_sample / macro - 1e-9)))
        big_h = dt_sample / n_macro
        element = params.element_step_s or ELEMENT_OMEGA_DT / omega_elem
        n_sub = max(1, int(math.ceil(big_h / element - 1e-9)))
        profile = defect_profile(bearing, params.defect)
        radius_o = bearing.outer_race_radius_m
        r = bearing.element_radius_m
        if params.defect is not None:
            half = 0.5 * params.defect.angle_rad(bearing)
            # Contact half-width at twice the nominal peak load (physics.md A3 x_d).
            r_eff = r * radius_o / (radius_o - r)
            footprint = math.sqrt(2.0 * r_eff * (2.0 * q_peak / k_out) ** (1.0 / n)) / radius_o
            # Integrate the element from before its footprint reaches the entry corner until its
            # radial oscillation after the exit has decayed (5 time constants m_b / c).
            settle = 5.0 * m_b / max(c_cont, 1e-12) * omega_c
            reach = 1.5 * footprint + math.radians(0.2)
            win_lo = -half - reach - math.radians(0.3)
            win_hi = half + reach + settle
            centre = float(profile.params[0])
            depth = float(np.max(profile.floor_depth))
        else:
            half = 0.0
            win_lo = win_hi = reach = 0.0
            centre = LOAD_ZONE_ANGLE_RAD
            depth = 0.0
        # The kernel's precomputed geometry (corner points), the floor samples and depths.
        self._profile = (kernel_geometry(profile.params, profile.floor_depth),
                         np.ascontiguousarray(profile.floor_theta, dtype=np.float64),
                         np.ascontiguousarray(profile.floor_depth, dtype=np.float64))
        cfg = np.zeros(mdl.N_CFG)
        cfg[mdl.M_S] = params.shaft_mass_kg
        cfg[mdl.C_S] = c_s
        cfg[mdl.K_S] = params.shaft_stiffness_n_per_m
        cfg[mdl.M_P] = params.pedestal_mass_kg
        cfg[mdl.C_P] = c_p
        cfg[mdl.K_P] = params.pedestal_stiffness_n_per_m
        cfg[mdl.M_R] = params.resonator_mass_kg
        cfg[mdl.C_R] = params.resonator_damping_n_s_per_m
        cfg[mdl.K_R] = params.resonator_stiffness_n_per_m
        cfg[mdl.M_B] = m_b
        cfg[mdl.K_IN] = k_in
        cfg[mdl.K_OUT] = k_out
        cfg[mdl.K_SER] = k_ser
        cfg[mdl.N_EXP] = n
        cfg[mdl.HALF_CLEAR] = 0.5 * bearing.radial_clearance_m
        cfg[mdl.R_EL] = r
        cfg[mdl.R_PITCH] = 0.5 * bearing.pitch_diameter_m
        cfg[mdl.C_CONT] = c_cont
        cfg[mdl.GRAV] = params.gravity_m_s2
        cfg[mdl.F_LX] = params.radial_load_n * math.cos(LOAD_ZONE_ANGLE_RAD)
        cfg[mdl.F_LY] = params.radial_load_n * math.sin(LOAD_ZONE_ANGLE_RAD)
        cfg[mdl.OMEGA_C] = omega_c
        root_i = k_in ** (1.0 / n)
        cfg[mdl.W_SPLIT] = root_i / (root_i + k_out ** (1.0 / n))
        cfg[mdl.WIN_LO] = win_lo
        cfg[mdl.WIN_HI] = win_hi
        cfg[mdl.REDRAW] = centre + math.pi
        cfg[mdl.H_MACRO] = big_h
        cfg[mdl.QS_ON] = 1.0 if params.quasi_static_elements else 0.0
        cfg[mdl.DEFECT_ON] = 1.0 if params.defect is not None else 0.0
        cfg[mdl.ENTRY_REL] = -half
        cfg[mdl.MEAS] = float(('resonator', 'pedestal', 'pedestal_x').index(
            params.measurement_point))
        cfg[mdl.RUNAWAY] = r
        cfg[mdl.CENTRE] = centre
        cfg[mdl.DEPTH] = depth
        cfg[mdl.INV_MS] = 1.0 / params.shaft_mass_kg
        cfg[mdl.INV_MP] = 1.0 / params.pedestal_mass_kg
        cfg[mdl.INV_MR] = 1.0 / params.resonator_mass_kg
        cfg[mdl.INV_MB] = 1.0 / m_b
        cfg[mdl.KZ_LO] = -half - reach
        cfg[mdl.KZ_HI] = half + reach
        self.cfg = cfg
        self._n_macro = n_macro
        self._n_sub = n_sub
        self.step_info = StepInfo(
            macro_step_s=big_h, element_step_s=big_h / n_sub, macro_steps_per_sample=n_macro,
            element_substeps=n_sub, highest_structural_hz=omega_struct / (2.0 * math.pi),
            element_mode_hz=omega_elem / (2.0 * math.pi), window_rad=(win_lo, win_hi))
        if params.defect is not None and win_hi - win_lo >= 2.0 * math.pi - 1e-3:
            raise ParameterError('defect', params.defect.length_m,
                                 'the defect and its contact window cover the whole raceway')

    def _ensure_jitter(self, rows):
        spacing = self.params.bearing.element_spacing_rad
        while len(self._jitter_rows) < rows:
            draw = self._jitter_rng.uniform(-1.0, 1.0, self._z)
            self._jitter_rows.append(draw * self.params.slip_fraction * spacing)

    def _jitter_table(self, phi_end):
        # Rows are drawn in revolution order, so a fixed seed gives the same slip whatever the
        # chunk sizes are.
        offsets = self.elf[:, mdl.OFF] - self.cfg[mdl.REDRAW]
        last = int(np.max(np.floor((phi_end + offsets) / (2.0 * math.pi))
                          - self.eli[:, mdl.K0])) + 2
        self._ensure_jitter(last + 1)
        first = max(0, int(np.min(self.eli[:, mdl.REV])) - 1)
        return np.ascontiguousarray(np.array(self._jitter_rows[first:last + 1])), first

    def _ring_forces(self, s, p):
        """Return the static forces of all elements on the shaft and on the pedestal now."""
        cfg = self.cfg
        params, floor_theta, floor_depth = self._profile
        qs = self.params.quasi_static_elements
        on_shaft = np.zeros(2)
        on_pedestal = np.zeros(2)
        for j in range(self._z):
            theta = self.elf[j, mdl.THETA]
            c, sn = math.cos(theta), math.sin(theta)
            rel = mdl._wrap(theta - cfg[mdl.CENTRE])
            near = cfg[mdl.DEFECT_ON] > 0 and cfg[mdl.WIN_LO] <= rel <= cfg[mdl.WIN_HI]
            if near or not qs:
                uj, q_in, q_out, = mdl.element_equilibrium(
                    theta, c, sn, s[0], s[1], p[0], p[1], cfg, params, floor_theta,
                    floor_depth)
                q_in, q_out, n_r, n_t, pen, acc, _, _ = mdl.element_forces(
                    theta, c, sn, uj, 0.0, s[0], s[1], 0.0, 0.0, p[0], p[1], 0.0, 0.0, cfg,
                    params, floor_theta, floor_depth)
                if pen > 0.0:
                    q_out = mdl._hertz(cfg[mdl.K_OUT], pen, cfg[mdl.N_EXP])
                on_shaft -= q_in * np.array([c, sn])
                on_pedestal -= q_out * np.array([n_r * c - n_t * sn, n_r * sn + n_t * c])
            else:
                q_in, q_out, _ = mdl.massless_force(c, sn, s[0] - p[0], s[1] - p[1], cfg)
                on_shaft -= q_in * np.array([c, sn])
                on_pedestal += q_out * np.array([c, sn])
        return on_shaft, on_pedestal

    def _solve_static(self):
        """Start from the static equilibrium of the whole model (no start-up transient)."""
        cfg = self.cfg
        g = cfg[mdl.GRAV]
        load = np.array([cfg[mdl.F_LX], cfg[mdl.F_LY]])
        shaft_weight = np.array([0.0, -cfg[mdl.M_S] * g])
        support_weight = np.array([0.0, -(cfg[mdl.M_P] + cfg[mdl.M_R]) * g])
        total = load + shaft_weight
        magnitude = max(float(np.hypot(*total)), 1e-9)
        n = cfg[mdl.N_EXP]
        delta = (4.37 * magnitude / self._z / cfg[mdl.K_SER]) ** (1.0 / n) + cfg[mdl.HALF_CLEAR]
        scale = max(delta, 1e-7)
        p = (total + support_weight) / cfg[mdl.K_P]
        s = p + total / magnitude * delta

        def shaft_residual(s_try, p_fixed):
            on_shaft, _ = self._ring_forces(s_try, p_fixed)
            return on_shaft + load + shaft_weight - cfg[mdl.K_S] * s_try

        s = self._in_contact_along_load(shaft_residual, p, total / magnitude, s - p, scale)
        worst = math.inf
        for _ in range(8):  # fixed point on the pedestal, damped Newton on the shaft
            r = shaft_residual(s, p)
            for _ in range(60):
                if np.max(np.abs(r)) < 1e-10 * magnitude:
                    break
                jac = np.empty((2, 2))
                step = 1e-4 * scale
                for k in range(2):
                    ds = np.zeros(2)
                    ds[k] = step
                    jac[:, k] = (shaft_residual(s + ds, p) - shaft_residual(s - ds, p)) / (
                        2 * step)
                # (The residual falls as the shaft presses in: dr/ds is negative definite, and
                # the regulariser deepens it, or a flat direction would step uphill.)
                jac -= np.eye(2) * (1e-9 * np.max(np.abs(jac)) + 1e-3)
                move = np.linalg.solve(jac, -r)
                move_max = np.max(np.abs(move))
                if move_max > scale:
                    move *= scale / move_max
                move, r = _line_step(shaft_residual, s, p, r, move)
                s = s + move
            _, on_pedestal = self._ring_forces(s, p)
            p_new = (on_pedestal + support_weight) / cfg[mdl.K_P]
            shift = p_new - p
            p = p_new
            s = s + shift
            worst = float(np.max(np.abs(shaft_residual(s, p))))
            if np.max(np.abs(shift)) < 1e-12 * scale and worst < 1e-8 * magnitude:
                break
        if not worst < 1e-6 * magnitude:
            raise SimulationError(
                f'static equilibrium not found (force residual {worst:.3g} N); check '
                f'radial_load_n ({self.params.radial_load_n} N) and radial_clearance_m of the '
                f'bearing')
        self.y[:] = 0.0
        self.y[mdl.XS], self.y[mdl.YS] = s
        self.y[mdl.XP], self.y[mdl.YP] = p
        self.y[mdl.YB] = p[1] - cfg[mdl.M_R] * g / cfg[mdl.K_R]

    @staticmethod
    def _in_contact_along_load(shaft_residual, p, direction, guess, scale):
        """
        Return a shaft start that carries the load along its direction (Newton's start).

        Inside the clearance (or over a long spall) no element touches: the residual is flat
        there and Newton's steps stall. Along the load's direction the contact force grows
        monotonically with the shaft's travel, so the travel that balances the load's
        component is bracketed (doubling) and found by bisection.
        """
        def along(travel):
            return float(np.dot(shaft_residual(p + direction * travel, p), direction))

        if along(float(np.dot(guess, direction))) <= 0.0:
            return p + guess  # the guess already carries the load: keep it
        lo, hi = 0.0, max(float(np.linalg.norm(guess)), scale)
        for _ in range(40):
            if along(hi) <= 0.0:
                break
            lo, hi = hi, 2.0 * hi
        else:
            return p + guess
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if along(mid) > 0.0 else (lo, mid)
            if hi - lo < 1e-6 * scale:
                break
        return p + direction * hi

    # --- public ---------------------------------------------------------------------------
    @property
    def inner_ring_displacement_m(self):
        """Inner-ring displacement relative to the outer ring (x, y), metres."""
        return (float(self.y[mdl.XS] - self.y[mdl.XP]), float(self.y[mdl.YS] - self.y[mdl.YP]))

    def update(self, shaft_rpm=None, radial_load_n=None, defect=UNCHANGED):
        """
        Change the operating point between chunks (state stays continuous).

        Parameters
        ----------
        shaft_rpm : float or None
            New shaft speed, rev/min (None: unchanged).
        radial_load_n : float or None
            New radial load, newtons (None: unchanged).
        defect : OuterRaceDefect or None
            New defect (None: healthy); omit to keep the current one.

        """
        changes = {}
        if shaft_rpm is not None:
            changes['shaft_rpm'] = shaft_rpm
        if radial_load_n is not None:
            changes['radial_load_n'] = radial_load_n
        if defect is not UNCHANGED:
            changes['defect'] = defect
        if not changes:
            return
        params = replace(self.params, **changes)
        self.params = params
        self._configure(params)
        if 'defect' in changes:
            # Passes in progress refer to the old defect: drop them and re-detect windows.
            self.eli[:, mdl.PSTATE] = 0
            self.eli[:, mdl.INWIN] = -1

    def next_chunk(self, n_samples):
        """
        Simulate the next ``n_samples`` output samples.

        Returns
        -------
        Recording
            ``signal`` in m/s^2 at ``fs_hz``, ``start_time_s`` continuing the previous chunk,
            and ``truth`` with the element passes over the defect completed in this chunk.

        Raises
        ------
        SimulationError
            The state became NaN or ran away; the message names the parameter to change.

        """
        if isinstance(n_samples, bool) or int(n_samples) != n_samples or n_samples < 1:
            raise ParameterError('n_samples', n_samples, 'must be a whole number >= 1')
        n_samples = int(n_samples)
        params = self.params
        start = self.time_s
        phi_end = self.aux[1] + self.cfg[mdl.OMEGA_C] * (n_samples + 1) / params.fs_hz
        jitter, row0 = self._jitter_table(phi_end)
        revolutions = self.cfg[mdl.OMEGA_C] * n_samples / params.fs_hz / (2.0 * math.pi)
        events = np.zeros((int(self._z * (revolutions + 3)) + 8, mdl.N_EV))
        self.aux[2] = 0.0
        record = params.record_element_forces
        rows = n_samples if record else 1
        out_qi = np.zeros((rows, self._z))
        out_qo = np.zeros((rows, self._z))
        out_e = np.zeros((rows, 2))
        signal = np.empty(n_samples)
        status = mdl.advance(self.y, self.u, self.du, self.aux, self.elf, self.eli, self.cfg,
                             *self._profile, jitter, row0, n_samples, self._n_macro,
                             self._n_sub, signal, record, out_qi, out_qo, out_e, events)
        self.time_s = float(self.aux[0])
        if status != mdl.STATUS_OK:
            self._raise(status)
        if self.add_noise:
            signal = self.noisy(signal)
        truth = _events_to_truth(events[:int(self.aux[2])])
        if record:
            truth['element_inner_force_n'] = out_qi
            truth['element_outer_force_n'] = out_qo
            truth['inner_ring_x_m'] = out_e[:, 0].copy()
            truth['inner_ring_y_m'] = out_e[:, 1].copy()
        return Recording(signal=signal, fs_hz=params.fs_hz, shaft_hz=params.shaft_hz,
                         load_n=params.radial_load_n, bearing=params.bearing,
                         defect=params.defect, truth=truth, start_time_s=start,
                         channel='vibration', source='bearing_health.dynamics simulator '
                         f'({params.measurement_point} acceleration)', units='m/s^2')

    def noisy(self, signal):
        """
        Return ``signal`` plus the sensor noise (white, Gaussian; physics.md A4 / issue 4).

        With ``snr_db`` the noise RMS is fixed from the first signal passed here (the first
        chunk), so that a stream has stationary noise.
        """
        params = self.params
        if self._noise_sigma is None and params.snr_db is not None:
            power = float(np.mean((signal - signal.mean()) ** 2))
            self._noise_sigma = math.sqrt(power / 10.0 ** (params.snr_db / 10.0))
        if not self._noise_sigma:
            return signal
        return signal + self._noise_rng.normal(0.0, self._noise_sigma, len(signal))

    def pending_passes(self):
        """Truth of passes whose exit impact happened but whose element is still near it."""
        rows = []
        for j in range(self._z):
            if self.eli[j, mdl.PSTATE] == 3:
                rows.append([j, *self.elf[j, [mdl.E_T, mdl.E_TH, mdl.X_T, mdl.X_TH, mdl.D_T,
                                              mdl.PEAK, mdl.E_Q, mdl.R_T]]])
        return _events_to_truth(np.array(rows).reshape(-1, mdl.N_EV))

    def _raise(self, status):
        info = self.step_info
        if status == mdl.STATUS_NAN:
            raise SimulationError(
                f'the state became NaN/infinite near t = {self.time_s:.6g} s: the integration '
                f'is unstable; reduce element_step_s (now {info.element_step_s:.3g} s) or '
                f'macro_step_s (now {info.macro_step_s:.3g} s)')
        raise SimulationError(
            f'the inner ring ran away (displacement > element radius) near t = '
            f'{self.time_s:.6g} s: reduce element_step_s (now {info.element_step_s:.3g} s) / '
            f'macro_step_s (now {info.macro_step_s:.3g} s) or radial_load_n '
            f'({self.params.radial_load_n} N)')


def _events_to_truth(events):
    events = np.asarray(events, dtype=np.float64).reshape(-1, mdl.N_EV)
    order = np.argsort(events[:, mdl.EV_ENTRY_T], kind='stable')
    events = events[order]
    return {
        'element_index': events[:, mdl.EV_ELEMENT].astype(np.int64),
        'entry_times_s': events[:, mdl.EV_ENTRY_T].copy(),
        'entry_angles_rad': events[:, mdl.EV_ENTRY_TH].copy(),
        'exit_times_s': events[:, mdl.EV_EXIT_T].copy(),
        'exit_angles_rad': events[:, mdl.EV_EXIT_TH].copy(),
        'destress_times_s': events[:, mdl.EV_DESTRESS_T].copy(),
        'peak_exit_force_n': events[:, mdl.EV_PEAK_Q].copy(),
        'entry_force_n': events[:, mdl.EV_ENTRY_Q].copy(),
        'restress_times_s': events[:, mdl.EV_RESTRESS_T].copy(),
    }


def _highest_mode_rad_s(params, k_bearing):
    """Highest natural frequency of the linearised ring/pedestal/resonator model, rad/s."""
    m_s, m_p, m_r = params.shaft_mass_kg, params.pedestal_mass_kg, params.resonator_mass_kg
    k_s, k_p, k_r = (params.shaft_stiffness_n_per_m, params.pedestal_stiffness_n_per_m,
                     params.resonator_stiffness_n_per_m)
    stiffness = np.array([[k_s + k_bearing, -k_bearing, 0.0],
                          [-k_bearing, k_bearing + k_p + k_r, -k_r],
                          [0.0, -k_r, k_r]])
    mass = np.array([m_s, m_p, m_r])
    scaled = stiffness / np.sqrt(np.outer(mass, mass))
    return float(math.sqrt(max(np.linalg.eigvalsh(scaled).max(), 1.0)))


def simulate(params, duration_s, progress=False, chunk_s=0.25):
    """
    Simulate ``duration_s`` seconds in one go.

    Parameters
    ----------
    params : SimulationParams
        The model and operating point.
    duration_s : float
        Length of the output, seconds (> 0, at least one sample).
    progress : bool
        Show a progress bar on stderr (terminals only).
    chunk_s : float
        Internal chunk length, seconds (only affects the progress bar granularity).

    Returns
    -------
    Recording
        Signal (m/s^2), operating point, bearing, defect and the ground truth of every element
        pass over the defect (including passes whose exit impact happened just before the end).

    """
    from bearing_health.errors import require_range
    duration_s = require_range('duration_s', duration_s, 0.0, 1e5, low_inclusive=False)
    total = int(round(duration_s * params.fs_hz))
    if total < 1:
        raise ParameterError('duration_s', duration_s, f'must give at least one sample at '
                                                       f'{params.fs_hz:g} Hz')
    sim = Simulator(params)
    sim.add_noise = False  # added below over the whole record (the SNR refers to all of it)
    per_chunk = max(1, int(chunk_s * params.fs_hz))
    pieces, truths = [], []
    with Progress(total, label='simulate', quiet=not progress) as bar:
        done = 0
        while done < total:
            n = min(per_chunk, total - done)
            chunk = sim.next_chunk(n)
            pieces.append(chunk.signal)
            truths.append(chunk.truth)
            done += n
            bar.update(n)
    truth = {}
    for key in truths[0]:
        if key not in TRUTH_KEYS:
            truth[key] = np.concatenate([piece[key] for piece in truths])
    truths.append(sim.pending_passes())
    for key in TRUTH_KEYS:
        truth[key] = np.concatenate([piece[key] for piece in truths])
    order = np.argsort(truth['entry_times_s'], kind='stable')
    for key in TRUTH_KEYS:
        truth[key] = truth[key][order]
    return Recording(signal=sim.noisy(np.concatenate(pieces)), fs_hz=params.fs_hz,
                     shaft_hz=params.shaft_hz, load_n=params.radial_load_n,
                     bearing=params.bearing, defect=params.defect, truth=truth,
                     start_time_s=0.0, channel='vibration',
                     source=f'bearing_health.dynamics simulator '
                            f'({params.measurement_point} acceleration)', units='m/s^2')
