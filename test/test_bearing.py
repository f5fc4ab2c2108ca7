"""Bearing geometry, presets and kinematic fault frequencies (physics.md E, F4-F6)."""

import math

from bearing_health.bearing import (BALL, BearingGeometry, cage_speed_rad_s, fault_frequencies,
                                    preset, PRESETS)
from bearing_health.errors import ParameterError
import pytest


def test_cwru_drive_end_multiples():
    freqs = fault_frequencies(preset('6205'), 1.0)
    assert freqs.bpfo_hz == pytest.approx(3.5848, abs=1e-4)
    assert freqs.bpfi_hz == pytest.approx(5.4152, abs=1e-4)
    assert freqs.ftf_hz == pytest.approx(0.39828, rel=1e-3)
    assert 2.0 * freqs.bsf_hz == pytest.approx(4.7135, rel=1e-3)


def test_cwru_fan_end_multiples():
    freqs = fault_frequencies(preset('6203'), 1.0)
    assert freqs.bpfo_hz == pytest.approx(3.0530, rel=1e-3)
    assert freqs.bpfi_hz == pytest.approx(4.9469, rel=1e-3)
    assert freqs.ftf_hz == pytest.approx(0.3817, rel=1e-3)
    assert 2.0 * freqs.bsf_hz == pytest.approx(3.9874, rel=1e-3)


@pytest.mark.parametrize('name', sorted(PRESETS))
@pytest.mark.parametrize('shaft_hz', [1.0, 29.95, 60.0])
def test_frequency_identities(name, shaft_hz):
    bearing = preset(name)
    freqs = fault_frequencies(bearing, shaft_hz)
    z = bearing.n_elements
    assert freqs.bpfo_hz + freqs.bpfi_hz == pytest.approx(z * shaft_hz, rel=1e-12)
    assert freqs.bpfi_hz == pytest.approx(z * (shaft_hz - freqs.ftf_hz), rel=1e-12)
    assert freqs.bpfo_hz == pytest.approx(z * freqs.ftf_hz, rel=1e-12)


def test_race_surface_speed_equal_at_both_contacts():
    # physics.md F6: pure rolling, both races move past the cage at pi d BSF (58.79 mm/s at 1 Hz).
    bearing = preset('6205')
    freqs = fault_frequencies(bearing, 1.0)
    d, dm = bearing.element_diameter_m, bearing.pitch_diameter_m
    inner = 2 * math.pi * (freqs.shaft_hz - freqs.ftf_hz) * (dm - d) / 2
    outer = 2 * math.pi * freqs.ftf_hz * (dm + d) / 2
    spin = math.pi * d * freqs.bsf_hz
    assert inner == pytest.approx(outer, rel=1e-12)
    assert outer == pytest.approx(spin, rel=1e-12)
    assert outer == pytest.approx(58.79e-3, rel=1e-3)


def test_derived_geometry_6205():
    bearing = preset('6205')
    assert bearing.element_spacing_deg == pytest.approx(40.0)
    assert bearing.element_mass_kg == pytest.approx(2.0e-3, rel=0.03)
    assert cage_speed_rad_s(bearing, 1.0) == pytest.approx(2 * math.pi * 0.39831, rel=1e-4)
    assert bearing.kind == BALL and bearing.load_exponent == 1.5


def test_roller_preset_uses_line_contact_exponent():
    roller = preset('nu209')
    assert roller.load_exponent == pytest.approx(10.0 / 9.0)
    assert roller.roller_length_m > 0


def test_round_trip_dict():
    bearing = preset('6205', radial_clearance_m=10e-6)
    assert BearingGeometry.from_dict(bearing.to_dict()) == bearing


@pytest.mark.parametrize('field, kwargs', [
    ('n_elements', {'n_elements': 0}),
    ('n_elements', {'n_elements': 2.5}),
    ('element_diameter_m', {'element_diameter_m': -1e-3}),
    ('element_diameter_m', {'element_diameter_m': 0.05}),
    ('pitch_diameter_m', {'pitch_diameter_m': 0.0}),
    ('kind', {'kind': 'taper'}),
    ('radial_clearance_m', {'radial_clearance_m': -1e-6}),
])
def test_bad_geometry_names_the_field(field, kwargs):
    fields = preset('6205').to_dict()
    fields.update(kwargs)
    with pytest.raises(ParameterError) as info:
        BearingGeometry(**fields)
    assert info.value.field == field
    assert str(info.value).startswith(field)


def test_unknown_preset():
    with pytest.raises(ParameterError, match='known presets'):
        preset('6999')


def test_negative_speed_rejected():
    with pytest.raises(ParameterError, match='shaft_hz'):
        fault_frequencies(preset('6205'), -1.0)


def test_custom_geometry_and_its_text_form():
    from bearing_health.bearing import custom_geometry, parse_geometry
    fields = parse_geometry('elements=16, element_diameter_mm=8.4, pitch_diameter_mm=71.5')
    custom = custom_geometry(preset('6205'), **fields)
    assert custom.n_elements == 16 and custom.name == 'custom'
    assert custom.pitch_diameter_m == pytest.approx(0.0715)
    assert custom_geometry(preset('6205'), clearance_um=10).name == preset('6205').name
    assert BearingGeometry.from_json(custom.to_json()) == custom
    for bad, words in (('elements=16,elements=9', 'twice'), ('elements=many', 'field=number'),
                       ('teeth=3', 'field=number')):
        with pytest.raises(ParameterError, match=words):
            parse_geometry(bad)
    with pytest.raises(ParameterError, match='cylindrical rollers only'):
        custom_geometry(preset('6205'), roller_length_mm=5.0)
    with pytest.raises(ParameterError, match='missing fields'):
        BearingGeometry.from_json('{"name": "x", "kind": "ball"}')
