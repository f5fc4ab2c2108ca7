"""
Validated parameters of the multi-body dynamic bearing model (physics.md A1-A6).

All SI inside. Defaults are the Sawalhi-Randall (SR 2008) values of physics.md A5 for the 6205
preset: resonator m_r = 1 kg, k_r = 8.883e9 N/m, c_r = 9425 N s/m (15.0 kHz, 5 % damping),
shaft of 1 kg, pedestal of a few kg on 1e7-1e8 N/m.
"""

from dataclasses import asdict, dataclass, field, replace
import math

from bearing_health.bearing import BearingGeometry, preset, STANDARD_GRAVITY_M_S2
from bearing_health.defect import OuterRaceDefect
from bearing_health.errors import ParameterError, require_range

MEASUREMENT_POINTS = ('resonator', 'pedestal', 'pedestal_x')


def _default_defect():
    return OuterRaceDefect.from_mm(2.0, 0.3)


# A real accelerometer on a running machine never reads zero: a healthy simulated bearing
# (~3e-3 m/s^2 RMS) needs an absolute floor, or whitening-based detection reads its
# varying-compliance ripple as a fault. 0.5 m/s^2 is below the CWRU healthy record's 0.71.
SENSOR_NOISE_FLOOR_M_S2 = 0.5


@dataclass(frozen=True)
class SimulationParams:
    """
    Everything the dynamic simulator needs (frozen; validated at construction).

    Attributes
    ----------
    bearing : BearingGeometry
        The bearing (ball or cylindrical roller); default the 6205 preset.
    defect : OuterRaceDefect or None
        Outer-race spall (position, length, depth, edge slopes, roughness), or None for a
        healthy bearing. Default: 2 mm long, 0.3 mm deep, at the load-zone centre.
    shaft_rpm : float
        Shaft speed, rev/min (1..60000).
    radial_load_n : float
        Radial load on the shaft, newtons, pushing it down (0..1e6).
    slip_fraction : float
        Random slip: every element's angle gets a jitter uniform in +-slip_fraction element
        spacings, redrawn once per revolution when the element is opposite the defect (SR /
        Randall-Antoni 1-2 %; physics.md A4). 0 gives exact cage kinematics (0..0.1).
    fs_hz : float
        Output sample rate, hertz (1 kHz..1 MHz).
    snr_db : float or None
        Additive white Gaussian sensor noise at this signal-to-noise ratio (power of the
        noise-free output over the first chunk / the whole batch run), or None for none.
    noise_rms_m_s2 : float or None
        Absolute RMS of the sensor noise, m/s^2 (overrides ``snr_db``).
    seed : int
        Seed of the slip jitter and of the noise (reproducible runs).
    measurement_point : str
        Output channel: ``'resonator'`` (vertical acceleration of the resonator mass, default),
        ``'pedestal'`` (vertical acceleration of the outer ring / pedestal) or ``'pedestal_x'``.
    gravity : bool
        Apply gravity (9.80665 m/s^2, -y) to every mass.
    initial_cage_angle_rad : float or None
        Angle of element 0 from the load-zone centre at t = 0; None places the elements
        symmetrically about the defect centre (no element on the defect at start).
    shaft_mass_kg, shaft_stiffness_n_per_m, shaft_damping_n_s_per_m : float
        Shaft / inner ring: mass, support stiffness to ground (0: the bearing carries all the
        load) and viscous damping to ground (None: 5 % of the shaft-on-bearing mode).
    pedestal_mass_kg, pedestal_stiffness_n_per_m, pedestal_damping_n_s_per_m : float
        Outer ring / pedestal: mass, support stiffness, damping (None: 5 % critical).
    resonator_mass_kg, resonator_stiffness_n_per_m, resonator_damping_n_s_per_m : float
        The SR high-frequency resonator tied to the pedestal (vertical).
    contact_damping_n_s_per_m : float or None
        Viscous damping of each element contact, acting only while in contact (physics.md A4);
        None gives 5 % of critical of the element's radial mode at the nominal peak load.
    quasi_static_elements : bool
        True (default, fast): elements away from the defect are massless and solved in closed
        form from the series inner/outer contact; only elements near the defect get their
        radial DOF integrated. False integrates every element (the full model; slow).
    macro_step_s : float or None
        Ring/resonator RK4 step; None chooses it from the highest structural frequency
        (omega * dt <= 0.55) and a whole fraction of the output sample interval.
    element_step_s : float or None
        Step of the element radial DOFs (velocity Verlet sub-cycles); None chooses it from the
        element's radial contact mode at twice the nominal peak element load (omega dt <= 0.45).
    record_element_forces : bool
        Also return per-sample element forces and the inner-ring displacement in
        ``Recording.truth`` (``element_inner_force_n``, ``element_outer_force_n`` of shape
        (n_samples, Z), ``inner_ring_x_m``, ``inner_ring_y_m``).

    """

    bearing: BearingGeometry = field(default_factory=lambda: preset('6205'))
    defect: OuterRaceDefect = field(default_factory=_default_defect)
    shaft_rpm: float = 1800.0
    radial_load_n: float = 2000.0
    slip_fraction: float = 0.01
    fs_hz: float = 51200.0
    snr_db: float = None
    noise_rms_m_s2: float = None
    seed: int = 0
    measurement_point: str = 'resonator'
    gravity: bool = True
    initial_cage_angle_rad: float = None
    shaft_mass_kg: float = 1.0
    shaft_stiffness_n_per_m: float = 0.0
    shaft_damping_n_s_per_m: float = None
    pedestal_mass_kg: float = 5.0
    pedestal_stiffness_n_per_m: float = 5e7
    pedestal_damping_n_s_per_m: float = None
    resonator_mass_kg: float = 1.0
    resonator_stiffness_n_per_m: float = 8.883e9
    resonator_damping_n_s_per_m: float = 9425.0
    contact_damping_n_s_per_m: float = None
    quasi_static_elements: bool = True
    macro_step_s: float = None
    element_step_s: float = None
    record_element_forces: bool = False

    def __post_init__(self):
        if not isinstance(self.bearing, BearingGeometry):
            raise ParameterError('bearing', self.bearing, 'must be a BearingGeometry')
        if self.defect is not None:
            if not isinstance(self.defect, OuterRaceDefect):
                raise ParameterError('defect', self.defect, 'must be an OuterRaceDefect or None')
            self.defect.validate_for(self.bearing)
        require_range('shaft_rpm', self.shaft_rpm, 1.0, 60000.0)
        require_range('radial_load_n', self.radial_load_n, 0.0, 1e6)
        require_range('slip_fraction', self.slip_fraction, 0.0, 0.1)
        require_range('fs_hz', self.fs_hz, 1000.0, 1e6)
        if self.snr_db is not None:
            require_range('snr_db', self.snr_db, -40.0, 200.0)
        if self.noise_rms_m_s2 is not None:
            require_range('noise_rms_m_s2', self.noise_rms_m_s2, 0.0, 1e6)
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise ParameterError('seed', self.seed, 'must be a whole number >= 0')
        if self.measurement_point not in MEASUREMENT_POINTS:
            raise ParameterError('measurement_point', self.measurement_point,
                                 f'must be one of {", ".join(MEASUREMENT_POINTS)}')
        for name in ('gravity', 'quasi_static_elements', 'record_element_forces'):
            if not isinstance(getattr(self, name), bool):
                raise ParameterError(name, getattr(self, name), 'must be True or False')
        if self.initial_cage_angle_rad is not None:
            require_range('initial_cage_angle_rad', self.initial_cage_angle_rad,
                          -2.0 * math.pi, 2.0 * math.pi)
        require_range('shaft_mass_kg', self.shaft_mass_kg, 1e-3, 1e4)
        require_range('shaft_stiffness_n_per_m', self.shaft_stiffness_n_per_m, 0.0, 1e12)
        require_range('pedestal_mass_kg', self.pedestal_mass_kg, 1e-3, 1e5)
        require_range('pedestal_stiffness_n_per_m', self.pedestal_stiffness_n_per_m, 1e3, 1e12)
        require_range('resonator_mass_kg', self.resonator_mass_kg, 1e-3, 1e4)
        require_range('resonator_stiffness_n_per_m', self.resonator_stiffness_n_per_m, 1e3, 1e13)
        require_range('resonator_damping_n_s_per_m', self.resonator_damping_n_s_per_m, 0.0, 1e8)
        for name in ('shaft_damping_n_s_per_m', 'pedestal_damping_n_s_per_m',
                     'contact_damping_n_s_per_m'):
            if getattr(self, name) is not None:
                require_range(name, getattr(self, name), 0.0, 1e8)
        if self.macro_step_s is not None:
            require_range('macro_step_s', self.macro_step_s, 1e-9, 1e-3, low_inclusive=False)
        if self.element_step_s is not None:
            require_range('element_step_s', self.element_step_s, 1e-10, 1e-3,
                          low_inclusive=False)

    @property
    def shaft_hz(self):
        """Shaft speed, hertz."""
        return self.shaft_rpm / 60.0

    @property
    def gravity_m_s2(self):
        """Gravity acceleration applied (0 when ``gravity`` is off), m/s^2."""
        return STANDARD_GRAVITY_M_S2 if self.gravity else 0.0

    def with_changes(self, **changes):
        """Return a validated copy with some fields replaced."""
        return replace(self, **changes)

    def to_dict(self):
        """Plain dict (bearing and defect as dicts)."""
        data = asdict(self)
        return data
