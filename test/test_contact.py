"""Hertz contact constants from geometry (physics.md A2)."""

from bearing_health.bearing import preset
from bearing_health.contact import (contact_stiffness, linearised_stiffness_n_per_m,
                                    series_constant)
import pytest


def test_6205_constants_match_hamrock_brewe_values():
    stiffness = contact_stiffness(preset('6205'))
    assert stiffness.inner == pytest.approx(2.60e10, rel=0.01)
    assert stiffness.outer == pytest.approx(2.73e10, rel=0.01)
    assert stiffness.combined == pytest.approx(9.41e9, rel=0.01)


def test_series_constant_of_equal_contacts():
    # Two equal springs Q = K d^n in series: each deflects half, so K_s = K / 2^n.
    assert series_constant(1e10, 1e10, 1.5) == pytest.approx(1e10 / 2 ** 1.5)


def test_line_contact_matches_harris_formula():
    roller = preset('nu209')
    stiffness = contact_stiffness(roller)
    load = 1000.0
    delta_mm = 3.84e-5 * load ** 0.9 / (roller.roller_length_m * 1e3) ** 0.8
    assert stiffness.inner * (delta_mm * 1e-3) ** (10 / 9) == pytest.approx(load, rel=1e-9)


def test_linearised_stiffness():
    k = linearised_stiffness_n_per_m(9.41e9, 1.5, 487.0)
    delta = (487.0 / 9.41e9) ** (2 / 3)
    assert k == pytest.approx(1.5 * 487.0 / delta)
    assert linearised_stiffness_n_per_m(9.41e9, 1.5, 0.0) == 0.0
