"""
`bearing-health bench stiffness`: speed of the quasi-static sweep and its headline figures.

Prints the time of a 360-angle stiffness sweep (after JIT) for an intact bearing, a 3 mm defect,
a defect longer than one element spacing and the roller preset, then the physics figures of
physics.md D3/D4/F12: Q_max Z / Fr on and straddling the load line, and mean k_yy for 10, 30 and
50 degree defects (the aliasing pair 10 / 50 degrees and their difference).
"""

import math
import time

from bearing_health.bearing import preset
from bearing_health.defect import OuterRaceDefect
from bearing_health.quasistatic import solve_equilibrium, stiffness_sweep


def _defect_deg(bearing, length_deg, depth_mm):
    length_mm = math.radians(length_deg) * bearing.outer_race_radius_m * 1e3
    return OuterRaceDefect.from_mm(length_mm, depth_mm)


def _time_sweep(bearing, load_n, defect, repeats):
    stiffness_sweep(bearing, load_n, defect, cage_steps=8)   # JIT / cache load
    best = float('inf')
    for _ in range(repeats):
        started = time.perf_counter()
        stiffness_sweep(bearing, load_n, defect, cage_steps=360)
        best = min(best, time.perf_counter() - started)
    return best


def run(args):
    """Print sweep times and the quasi-static reference figures."""
    repeats = 2 if getattr(args, 'quick', False) else 5
    ball = preset('6205')
    roller = preset('nu209')
    cases = [
        ('6205 intact, 1 kN', ball, 1000.0, None),
        ('6205 3 mm x 0.3 mm defect, 1 kN', ball, 1000.0, OuterRaceDefect.from_mm(3.0, 0.3)),
        ('6205 50 deg x 1 mm defect, 1 kN', ball, 1000.0, _defect_deg(ball, 50.0, 1.0)),
        ('nu209 3 mm x 0.3 mm defect, 5 kN', roller, 5000.0, OuterRaceDefect.from_mm(3.0, 0.3)),
    ]
    for label, bearing, load, defect in cases:
        seconds = _time_sweep(bearing, load, defect, repeats)
        print(f'stiffness sweep 360 angles ({label}): {seconds:.4f} s '
              f'({360.0 / seconds:.0f} angles/s; budget 0.5 s)', flush=True)
    on_line = solve_equilibrium(ball, 1000.0)
    straddle = solve_equilibrium(ball, 1000.0, cage_angle_rad=0.5 * ball.element_spacing_rad)
    print(f'6205 1 kN zero clearance: Qmax Z/Fr = {on_line.max_element_load_n * 9 / 1000:.4f} '
          f'(element on load line; ref 4.385), {straddle.max_element_load_n * 9 / 1000:.4f} '
          f'(straddling; ref 3.969); k_yy = {on_line.stiffness_n_per_m[1, 1]:.4g} / '
          f'{straddle.stiffness_n_per_m[1, 1]:.4g} N/m')
    means = {}
    for length_deg in (10.0, 30.0, 50.0):
        sweep = stiffness_sweep(ball, 1000.0, _defect_deg(ball, length_deg, 1.0),
                                cage_steps=360, span_rad=ball.element_spacing_rad)
        means[length_deg] = sweep.mean('k_yy_n_per_m')
        print(f'6205 1 kN {length_deg:.0f} deg x 1 mm defect: mean k_yy {means[length_deg]:.4g} '
              f'N/m, range {sweep.k_yy_n_per_m.min():.3g}..{sweep.k_yy_n_per_m.max():.3g} N/m, '
              f'elements in defect {sweep.n_in_defect.min()}..{sweep.n_in_defect.max()}')
    print(f'aliasing pair 10 / 50 deg: mean k_yy ratio {means[50.0] / means[10.0]:.3f}, '
          f'difference {means[10.0] - means[50.0]:.4g} N/m (physics.md F12 ref 9.84e7 vs '
          f'6.14e7 N/m)')
