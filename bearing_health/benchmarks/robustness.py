"""
`bearing-health bench robustness`: the size estimator away from the conditions it was built on.

Four 6205 cases (2 mm at 1800 rpm and 2 kN, 1 mm at 1200 rpm and 5 kN, 3 mm at 3000 rpm and
500 N, 1.5 mm at 900 rpm and 1 kN; 0.3 mm deep, 1 % slip, 15 dB, seed 21) are simulated once
per variant: other sample rates, a softer sensor mount (resonance 8 kHz instead of 15 kHz),
3 % slip, 5 dB noise, a shallow or deep spall, sloped edges, a rough floor, a spall 25 deg off
the load-zone centre (the estimator assumes the centre), and the load or the speed withheld
from the estimator. Prints the corrected size error per case, its distance from the truth in
stated standard uncertainties (z), and the variant's mean absolute error. (At these cases the
element touches neither the 45 deg walls nor the floor: those variants equal the reference.)
"""

from dataclasses import replace

from bearing_health.bearing import preset
from bearing_health.defect import OuterRaceDefect
from bearing_health.estimator import estimate_recording
from bearing_health.recording import Recording
import numpy as np

CASES = ((2.0, 1800.0, 2000.0), (1.0, 1200.0, 5000.0), (3.0, 3000.0, 500.0),
         (1.5, 900.0, 1000.0))
# name: (simulation overrides, defect overrides, what the estimator is not told)
VARIANTS = {
    'reference (51.2 kHz)': ({}, {}, ()),
    'fs 20 kHz': ({'fs_hz': 20000.0}, {}, ()),
    'fs 25.6 kHz': ({'fs_hz': 25600.0}, {}, ()),
    'fs 48 kHz': ({'fs_hz': 48000.0}, {}, ()),
    'fs 100 kHz': ({'fs_hz': 100000.0}, {}, ()),
    'sensor resonance 8 kHz': ({'resonator_stiffness_n_per_m': 2.53e9}, {}, ()),
    'slip 3 %': ({'slip_fraction': 0.03}, {}, ()),
    'SNR 5 dB': ({'snr_db': 5.0}, {}, ()),
    'depth 0.1 mm': ({}, {'depth_m': 1e-4}, ()),
    'depth 1 mm': ({}, {'depth_m': 1e-3}, ()),
    'edges 45 deg': ({}, {'entry_edge_angle_deg': 45.0, 'exit_edge_angle_deg': 45.0}, ()),
    'floor roughness 5 um': ({}, {'roughness_rms_m': 5e-6}, ()),
    'spall 25 deg off centre': ({}, {'centre_angle_rad': np.radians(25.0)}, ()),
    'load not given': ({}, {}, ('load_n',)),
    'speed not given': ({}, {}, ('shaft_hz',)),
}


def _case(length_mm, rpm, load_n, sim, defect, withheld):
    from bearing_health.dynamics import SimulationParams, simulate  # (numba: only when run)
    bearing = preset('6205')
    spall = replace(OuterRaceDefect.from_mm(length_mm, 0.3), **defect)
    params = SimulationParams(**{'bearing': bearing, 'defect': spall, 'shaft_rpm': rpm,
                                 'radial_load_n': load_n, 'slip_fraction': 0.01,
                                 'snr_db': 15.0, 'seed': 21, **sim})
    rec = simulate(params, max(0.5, 40.0 / (rpm / 60.0 * 3.58)))
    told = Recording(signal=rec.signal, fs_hz=rec.fs_hz, bearing=bearing,
                     shaft_hz=None if 'shaft_hz' in withheld else rec.shaft_hz,
                     load_n=None if 'load_n' in withheld else rec.load_n)
    return estimate_recording(told, decide_aliasing=False)


def run(args):
    """Print the robustness figures."""
    variants = dict(list(VARIANTS.items())[:3]) if args.quick else VARIANTS
    print('robustness: corrected size error (z = |error| / stated uncertainty) per case, '
          '6205, 15 dB, seed 21')
    heads = ' '.join(f'{f"{L:g}mm/{rpm:.0f}/{load:.0f}N":>22s}' for L, rpm, load in CASES)
    print(f'  {"variant":26s} {heads}      MAE')
    for name, (sim, defect, withheld) in variants.items():
        cells, errors = [], []
        for length, rpm, load in CASES:
            res = _case(length, rpm, load, sim, defect, withheld)
            if np.isfinite(res.defect_size_mm):
                error = 100.0 * (res.defect_size_mm / length - 1.0)
                z = abs(res.defect_size_mm - length) / res.uncertainty_mm
                errors.append(abs(error))
                cells.append(f'{error:+7.1f} % (z {z:4.1f})')
            else:
                cells.append(f'{"not sized (" + res.level + ")":>22s}')
        mae = f'{np.mean(errors):6.1f} %' if errors else '     -'
        print(f'  {name:26s} ' + ' '.join(f'{c:>22s}' for c in cells) + f'  {mae}')
