"""
Bearing geometry, presets and kinematic fault frequencies.

SI units inside (metres, radians, hertz). Constructors that take millimetres say so in their name.
Kinematics follow Harris & Kotzalas and Randall & Antoni 2011 (MSSP 25), see
``shared/design/physics.md`` section E.
"""

from dataclasses import asdict, dataclass, MISSING, replace
import json
import math

from bearing_health.errors import ParameterError, require_range

BALL = 'ball'
CYLINDRICAL_ROLLER = 'cylindrical_roller'
ELEMENT_KINDS = (BALL, CYLINDRICAL_ROLLER)

STEEL_YOUNGS_MODULUS_PA = 208e9
STEEL_POISSON_RATIO = 0.3
STEEL_DENSITY_KG_PER_M3 = 7800.0
STANDARD_GRAVITY_M_S2 = 9.80665  # (the path model and the simulator alike)


@dataclass(frozen=True)
class BearingGeometry:
    """
    Geometry and material of a single-row radial rolling-element bearing.

    Attributes
    ----------
    name : str
        Designation, e.g. ``'SKF 6205-2RS JEM'``.
    kind : str
        ``'ball'`` (point contact) or ``'cylindrical_roller'`` (line contact).
    n_elements : int
        Number of rolling elements Z (>= 3).
    element_diameter_m : float
        Ball or roller diameter d, metres.
    pitch_diameter_m : float
        Pitch diameter dm, metres (> d).
    contact_angle_rad : float
        Nominal contact angle alpha, radians (0 for radial bearings).
    roller_length_m : float
        Effective roller length l, metres (cylindrical rollers only; 0 for balls).
    radial_clearance_m : float
        Radial internal clearance P_d (Harris): the total free radial play of the inner ring,
        metres. Element deflection is reduced by half of it on each side (physics.md A1 c_d).
    inner_groove_conformity, outer_groove_conformity : float
        Groove radius / ball diameter (balls only, 0.5 < f < 0.6).
    youngs_modulus_pa, poisson_ratio, density_kg_per_m3 : float
        Material of rings and elements (bearing steel by default).
    source : str
        Where the geometry comes from.

    """

    name: str
    kind: str
    n_elements: int
    element_diameter_m: float
    pitch_diameter_m: float
    contact_angle_rad: float = 0.0
    roller_length_m: float = 0.0
    radial_clearance_m: float = 0.0
    inner_groove_conformity: float = 0.52
    outer_groove_conformity: float = 0.52
    youngs_modulus_pa: float = STEEL_YOUNGS_MODULUS_PA
    poisson_ratio: float = STEEL_POISSON_RATIO
    density_kg_per_m3: float = STEEL_DENSITY_KG_PER_M3
    source: str = ''

    def __post_init__(self):
        if self.kind not in ELEMENT_KINDS:
            raise ParameterError('kind', self.kind, f'must be one of {", ".join(ELEMENT_KINDS)}')
        if isinstance(self.n_elements, bool) or int(self.n_elements) != self.n_elements:
            raise ParameterError('n_elements', self.n_elements, 'must be a whole number >= 3')
        require_range('n_elements', self.n_elements, 3, 200)
        require_range('element_diameter_m', self.element_diameter_m, 0.0, 1.0,
                      low_inclusive=False)
        require_range('pitch_diameter_m', self.pitch_diameter_m, 0.0, 10.0, low_inclusive=False)
        if self.element_diameter_m >= self.pitch_diameter_m:
            raise ParameterError('element_diameter_m', self.element_diameter_m,
                                 f'must be < pitch_diameter_m ({self.pitch_diameter_m:g})')
        # Elements must fit around the pitch circle without overlapping.
        max_d = self.pitch_diameter_m * math.sin(math.pi / self.n_elements)
        if self.element_diameter_m >= max_d:
            raise ParameterError('element_diameter_m', self.element_diameter_m,
                                 f'must be < {max_d:.6g} m so that {self.n_elements} elements fit '
                                 f'on the pitch circle')
        require_range('contact_angle_rad', self.contact_angle_rad, 0.0, math.radians(45.0))
        require_range('radial_clearance_m', self.radial_clearance_m, 0.0, 1e-3)
        require_range('youngs_modulus_pa', self.youngs_modulus_pa, 1e9, 1e12)
        require_range('poisson_ratio', self.poisson_ratio, 0.0, 0.5, high_inclusive=False)
        require_range('density_kg_per_m3', self.density_kg_per_m3, 100.0, 30000.0)
        if self.kind == CYLINDRICAL_ROLLER:
            require_range('roller_length_m', self.roller_length_m, 0.0, 1.0, low_inclusive=False)
        else:
            require_range('inner_groove_conformity', self.inner_groove_conformity, 0.5, 0.6,
                          low_inclusive=False)
            require_range('outer_groove_conformity', self.outer_groove_conformity, 0.5, 0.6,
                          low_inclusive=False)

    # --- derived geometry -------------------------------------------------------------------
    @property
    def element_radius_m(self):
        """Ball or roller radius r, metres."""
        return 0.5 * self.element_diameter_m

    @property
    def diameter_ratio(self):
        """Diameter ratio gamma = (d / dm) cos(alpha), dimensionless."""
        return self.element_diameter_m / self.pitch_diameter_m * math.cos(self.contact_angle_rad)

    @property
    def element_spacing_rad(self):
        """Angular spacing of the rolling elements 2 pi / Z, radians."""
        return 2.0 * math.pi / self.n_elements

    @property
    def element_spacing_deg(self):
        """Angular spacing of the rolling elements, degrees."""
        return 360.0 / self.n_elements

    @property
    def outer_race_radius_m(self):
        """Radius of the outer-raceway contact circle (dm + d) / 2, metres."""
        return 0.5 * (self.pitch_diameter_m + self.element_diameter_m)

    @property
    def element_mass_kg(self):
        """Mass of one rolling element, kilograms (sphere or solid cylinder)."""
        r = self.element_radius_m
        if self.kind == BALL:
            volume = 4.0 / 3.0 * math.pi * r ** 3
        else:
            volume = math.pi * r ** 2 * self.roller_length_m
        return self.density_kg_per_m3 * volume

    @property
    def load_exponent(self):
        """Hertz load-deflection exponent n: 1.5 point contact, 10/9 line contact."""
        return 1.5 if self.kind == BALL else 10.0 / 9.0

    def with_clearance(self, radial_clearance_m):
        """Return a copy with another radial internal clearance (metres)."""
        return replace(self, radial_clearance_m=radial_clearance_m)

    def to_dict(self):
        """Plain dict (JSON/npz friendly) of every field."""
        return asdict(self)

    @classmethod
    def from_dict(cls, data):
        """Inverse of :meth:`to_dict`; unknown keys are an error naming them."""
        known = set(cls.__dataclass_fields__)
        unknown = set(data) - known
        if unknown:
            raise ParameterError('bearing', sorted(unknown), f'known fields: {sorted(known)}')
        required = {name for name, f in cls.__dataclass_fields__.items()
                    if f.default is MISSING and f.default_factory is MISSING}
        if required - set(data):
            raise ParameterError('bearing', sorted(required - set(data)),
                                 f'missing fields (needs {", ".join(sorted(required))})')
        return cls(**data)

    def to_json(self):
        """One-line JSON of every field (a CSV comment, a bag's custom data)."""
        return json.dumps(self.to_dict(), separators=(',', ':'))

    @classmethod
    def from_json(cls, text):
        """Inverse of :meth:`to_json` (ParameterError naming the problem)."""
        try:
            data = json.loads(text)
        except ValueError as error:
            raise ParameterError('bearing', text[:60], f'must be the JSON of a geometry ({error})')
        if not isinstance(data, dict):
            raise ParameterError('bearing', text[:60], 'must be the JSON object of a geometry')
        return cls.from_dict(data)

    @classmethod
    def from_mm(cls, name, kind, n_elements, element_diameter_mm, pitch_diameter_mm,
                contact_angle_deg=0.0, roller_length_mm=0.0, radial_clearance_um=0.0, **extra):
        """Build from catalogue units: millimetres, degrees, micrometres."""
        for field, value in (('element_diameter_mm', element_diameter_mm),
                             ('pitch_diameter_mm', pitch_diameter_mm),
                             ('contact_angle_deg', contact_angle_deg),
                             ('roller_length_mm', roller_length_mm),
                             ('radial_clearance_um', radial_clearance_um)):
            require_range(field, value)
        return cls(name=name, kind=kind, n_elements=n_elements,
                   element_diameter_m=element_diameter_mm * 1e-3,
                   pitch_diameter_m=pitch_diameter_mm * 1e-3,
                   contact_angle_rad=math.radians(contact_angle_deg),
                   roller_length_m=roller_length_mm * 1e-3,
                   radial_clearance_m=radial_clearance_um * 1e-6, **extra)


@dataclass(frozen=True)
class FaultFrequencies:
    """Kinematic fault frequencies, hertz (physics.md E)."""

    shaft_hz: float
    bpfo_hz: float
    bpfi_hz: float
    bsf_hz: float
    ftf_hz: float

    def to_dict(self):
        """Plain dict of the frequencies."""
        return asdict(self)


# The fastest shaft the fault frequencies are computed for, Hz (120 000 rpm).
MAX_SHAFT_HZ = 2000.0


def fault_frequencies(bearing, shaft_hz):
    """
    Kinematic fault frequencies of ``bearing`` at shaft speed ``shaft_hz`` (stationary outer).

    FTF = fs/2 (1 - g), BPFO = Z FTF, BPFI = Z fs/2 (1 + g), BSF = dm fs / (2 d) (1 - g^2) with
    g = (d/dm) cos(alpha) [Harris & Kotzalas; Randall & Antoni 2011 eqs. 1-4].
    """
    shaft_hz = require_range('shaft_hz', shaft_hz, 0.0, MAX_SHAFT_HZ)
    g = bearing.diameter_ratio
    z = bearing.n_elements
    ftf = 0.5 * shaft_hz * (1.0 - g)
    return FaultFrequencies(
        shaft_hz=shaft_hz,
        bpfo_hz=z * ftf,
        bpfi_hz=0.5 * z * shaft_hz * (1.0 + g),
        bsf_hz=0.5 * bearing.pitch_diameter_m / bearing.element_diameter_m * shaft_hz
        * (1.0 - g * g),
        ftf_hz=ftf,
    )


def cage_speed_rad_s(bearing, shaft_hz):
    """Cage angular speed omega_c = 2 pi FTF, rad/s (physics.md A1)."""
    return 2.0 * math.pi * fault_frequencies(bearing, shaft_hz).ftf_hz


PRESETS = {
    '6205': BearingGeometry.from_mm(
        'SKF 6205-2RS JEM', BALL, 9, 0.3126 * 25.4, 1.537 * 25.4,
        source='CWRU Bearing Data Center, drive-end bearing (9 balls, 0.3126 in, 1.537 in)'),
    '6203': BearingGeometry.from_mm(
        'SKF 6203-2RS JEM', BALL, 8, 0.2656 * 25.4, 1.122 * 25.4,
        source='CWRU Bearing Data Center, fan-end bearing; geometry reproduces its listed '
               'fault multiples (physics.md E)'),
    'nu209': BearingGeometry.from_mm(
        '209 cylindrical roller bearing', CYLINDRICAL_ROLLER, 14, 10.0, 65.0,
        roller_length_mm=9.6,
        source='Harris & Kotzalas, Rolling Bearing Analysis (5th ed.), worked examples of the '
               '209 cylindrical roller bearing: Z = 14, D = 10 mm, l = 9.6 mm, dm = 65 mm'),
}
PRESET_ALIASES = {'skf6205': '6205', '6205-2rs': '6205', 'skf6203': '6203', '6203-2rs': '6203',
                  '209': 'nu209', 'crb209': 'nu209'}
DEFAULT_PRESET = '6205'


def preset(name, radial_clearance_m=None):
    """Return a preset bearing by name (case-insensitive), optionally with another clearance."""
    key = str(name).strip().lower()
    key = PRESET_ALIASES.get(key, key)
    if key not in PRESETS:
        raise ParameterError('bearing', name, f'known presets: {", ".join(sorted(PRESETS))}')
    bearing = PRESETS[key]
    if radial_clearance_m is not None:
        bearing = bearing.with_clearance(radial_clearance_m)
    return bearing


# Catalogue-unit geometry that overrides a preset's (:func:`custom_geometry`).
GEOMETRY_FIELDS = ('elements', 'element_diameter_mm', 'pitch_diameter_mm', 'contact_angle_deg',
                   'roller_length_mm', 'clearance_um')


def custom_geometry(base, source='given geometry', **catalogue):
    """
    Return ``base`` with the geometry given in catalogue units (:data:`GEOMETRY_FIELDS`).

    None keeps the base's value; any change but the clearance names the bearing 'custom'.
    Raises :class:`ParameterError` naming an unknown field or a value out of its range.
    """
    unknown = set(catalogue) - set(GEOMETRY_FIELDS)
    if unknown:
        raise ParameterError(sorted(unknown)[0], catalogue[sorted(unknown)[0]],
                             f'geometry fields are {", ".join(GEOMETRY_FIELDS)}')
    scale = {'elements': ('n_elements', 1.0), 'element_diameter_mm': ('element_diameter_m', 1e-3),
             'pitch_diameter_mm': ('pitch_diameter_m', 1e-3),
             'contact_angle_deg': ('contact_angle_rad', math.pi / 180.0),
             'roller_length_mm': ('roller_length_m', 1e-3),
             'clearance_um': ('radial_clearance_m', 1e-6)}
    if catalogue.get('roller_length_mm') is not None and base.kind != CYLINDRICAL_ROLLER:
        raise ParameterError('roller_length_mm', catalogue['roller_length_mm'],
                             f'applies to cylindrical rollers only ({base.name} is a {base.kind} '
                             'bearing: choose a roller preset such as nu209)')
    changes = {scale[key][0]: value * scale[key][1] for key, value in catalogue.items()
               if value is not None}
    if not changes:
        return base
    if 'n_elements' in changes:
        changes['n_elements'] = catalogue['elements']  # (an integer, checked as one)
    fields = base.to_dict()
    fields.update(changes)
    if any(key != 'radial_clearance_m' for key in changes):
        fields['name'] = 'custom'
        fields['source'] = source
    return BearingGeometry(**fields)


def parse_geometry(text):
    """
    Return the catalogue fields of ``'key=value,...'`` (:data:`GEOMETRY_FIELDS`); '' gives {}.

    Raises :class:`ParameterError` naming the item that is no ``field=number``.
    """
    fields = {}
    for item in filter(None, (part.strip() for part in str(text).split(','))):
        key, sep, value = item.partition('=')
        key = key.strip()
        try:
            number = float(value)
        except ValueError:
            number = math.nan
        if not sep or key not in GEOMETRY_FIELDS or not math.isfinite(number):
            raise ParameterError('bearing_geometry', item,
                                 f'field=number items of {", ".join(GEOMETRY_FIELDS)}')
        if key in fields:
            raise ParameterError('bearing_geometry', item, f'{key} is given twice')
        fields[key] = int(number) if key == 'elements' and number.is_integer() else number
    return fields
