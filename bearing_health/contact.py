"""
Hertz load-deflection constants of the element-raceway contacts, from geometry and material.

Point contact (balls): Q = K delta^1.5, with K from the Hamrock-Brewe (1983) closed-form
approximations of the contact ellipse (Hamrock & Anderson, NASA RP-1105, eqs. for k, E, F):

    k = 1.0339 (Ry/Rx)^0.636,  Ecal = 1.0003 + 0.5968 Rx/Ry,  Fcal = 1.5277 + 0.6023 ln(Ry/Rx)
    delta = Fcal [ (9 / (2 Ecal R)) (Q / (pi k E'))^2 ]^(1/3)
    =>  K = pi k E' sqrt(2 Ecal R / 9) / Fcal^1.5

Line contact (cylindrical rollers): Harris & Kotzalas, delta[mm] = 3.84e-5 Q^0.9 / l^0.8 (Q in N,
l in mm, steel), so Q = K delta^(10/9) with K = (l_mm^0.8 / 3.84e-8)^(10/9) in SI.

Inner and outer contacts in series: K = (K_i^(-1/n) + K_o^(-1/n))^(-n) (physics.md A2).
"""

from dataclasses import dataclass
import math

from bearing_health.bearing import BALL


@dataclass(frozen=True)
class ContactStiffness:
    """Load-deflection constants, SI: Q [N] = K [N/m^n] * delta [m]^n."""

    inner: float
    outer: float
    exponent: float

    @property
    def combined(self):
        """Series constant of inner and outer contacts, N/m^n."""
        return series_constant(self.inner, self.outer, self.exponent)


def series_constant(k_inner, k_outer, exponent):
    """Constant of two Hertz contacts in series: (K_i^(-1/n) + K_o^(-1/n))^(-n)."""
    return (k_inner ** (-1.0 / exponent) + k_outer ** (-1.0 / exponent)) ** (-exponent)


def effective_modulus_pa(bearing):
    """E' = 2 / ((1 - nu1^2)/E1 + (1 - nu2^2)/E2), with rings and elements of one material."""
    return bearing.youngs_modulus_pa / (1.0 - bearing.poisson_ratio ** 2)


def point_contact_constant(rx_m, ry_m, e_prime_pa):
    """Hamrock-Brewe K of an ellipsoidal contact with curvature radii ``rx_m``, ``ry_m``."""
    ratio = ry_m / rx_m
    ellipticity = 1.0339 * ratio ** 0.636
    second_kind = 1.0003 + 0.5968 / ratio
    first_kind = 1.5277 + 0.6023 * math.log(ratio)
    r_eff = 1.0 / (1.0 / rx_m + 1.0 / ry_m)
    return (math.pi * ellipticity * e_prime_pa * math.sqrt(2.0 * second_kind * r_eff / 9.0)
            / first_kind ** 1.5)


def line_contact_constant(roller_length_m):
    """Harris's steel line-contact constant for effective roller length ``roller_length_m``."""
    length_mm = roller_length_m * 1e3
    return (length_mm ** 0.8 / 3.84e-8) ** (10.0 / 9.0)


def contact_stiffness(bearing):
    """Inner and outer load-deflection constants of ``bearing`` (N/m^1.5 or N/m^(10/9))."""
    n = bearing.load_exponent
    if bearing.kind != BALL:
        k = line_contact_constant(bearing.roller_length_m)
        return ContactStiffness(inner=k, outer=k, exponent=n)
    d = bearing.element_diameter_m
    gamma = bearing.diameter_ratio
    e_prime = effective_modulus_pa(bearing)
    # Rolling-direction radii: ball against a convex inner / concave outer race.
    rx_inner = 0.5 * d * (1.0 - gamma)
    rx_outer = 0.5 * d * (1.0 + gamma)
    # Transverse radii: ball in a groove of radius f d.
    ry_inner = bearing.inner_groove_conformity * d / (2.0 * bearing.inner_groove_conformity - 1.0)
    ry_outer = bearing.outer_groove_conformity * d / (2.0 * bearing.outer_groove_conformity - 1.0)
    return ContactStiffness(inner=point_contact_constant(rx_inner, ry_inner, e_prime),
                            outer=point_contact_constant(rx_outer, ry_outer, e_prime),
                            exponent=n)


def linearised_stiffness_n_per_m(constant, exponent, load_n):
    """Tangent stiffness dQ/d(delta) = n K delta^(n-1) of one contact at ``load_n``, N/m."""
    if load_n <= 0.0:
        return 0.0
    delta = (load_n / constant) ** (1.0 / exponent)
    return exponent * constant * delta ** (exponent - 1.0)
