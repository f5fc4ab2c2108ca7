"""`bearing-health simulate`: vibration of a bearing with an outer-race spall (dynamic model)."""

import math
import sys
import time

from bearing_health.cli_args import add_bearing_arguments, bearing_from_args, number
from bearing_health.defect import OuterRaceDefect
from bearing_health.errors import ParameterError

NAME = 'simulate'
# The longest signal simulated in one go, samples (2**28: 2 GiB of float64, 87 min at 51.2 kHz).
MAX_SAMPLES = 1 << 28
HELP = ('simulate the vibration (m/s^2) of a bearing with a finite-size outer-race spall '
        '(nonlinear multi-body model) and write it with its ground truth to .npz (or .wav, '
        '.csv, a rosbag2 bag)')


def add_arguments(parser):
    """Declare the options."""
    add_bearing_arguments(parser)
    parser.add_argument('--rpm', type=number(1, 60000), default=1800.0,
                        help='shaft speed, rev/min')
    parser.add_argument('--load-n', type=number(1.0, 1e6), default=2000.0,
                        help='radial load on the shaft (downward), newtons (as the '
                             'vibration_source node: the estimator needs a load zone)')
    group = parser.add_argument_group('outer-race defect')
    group.add_argument('--defect-length-mm', type=number(0, low_inclusive=False), default=2.0,
                       help='arc length of the spall along the raceway, mm')
    group.add_argument('--defect-depth-mm', type=number(0, low_inclusive=False), default=0.3,
                       help='depth of the spall, mm')
    group.add_argument('--defect-angle-deg', type=number(-180, 180), default=0.0,
                       help='spall centre from the load-zone centre, degrees (+ in the cage '
                            'rotation direction)')
    group.add_argument('--edge-angle-deg', type=number(5, 90), default=90.0,
                       help='slope of both spall edges from the raceway, degrees (90 = sharp)')
    group.add_argument('--roughness-um', type=number(0), default=0.0,
                       help='RMS roughness of the spall floor, micrometres')
    group.add_argument('--no-defect', action='store_true', help='healthy bearing')
    parser.add_argument('--slip', type=number(0, 0.1), default=0.01,
                        help='random slip: element angle jitter, fraction of the element '
                             'spacing, redrawn every revolution')
    parser.add_argument('--snr-db', type=number(-40, 200), default=None,
                        help='white sensor noise at this signal-to-noise ratio, dB, instead '
                             'of the absolute floor (relative to the tiny vibration of a '
                             'healthy bearing'
                             ' this is almost no noise: its ripple then reads as a fault)')
    parser.add_argument('--noise-rms-m-s2', type=number(0, 1e4), default=None,
                        help='white sensor noise of this absolute RMS, m/s^2: an '
                             'accelerometer floor (default: the floor of the vibration_source '
                             'node unless --snr-db is given; 0 for a noise-free output)')
    parser.add_argument('--measurement-point', choices=('resonator', 'pedestal', 'pedestal_x'),
                        default='resonator', help='output acceleration channel')
    parser.add_argument('--no-gravity', action='store_true', help='switch gravity off')
    parser.add_argument('--full-model', action='store_true',
                        help='integrate every element (slow reference) instead of treating '
                             'the elements away from the defect quasi-statically')
    parser.add_argument('--element-forces', action='store_true',
                        help='also store per-sample element forces and inner-ring '
                             'displacement in the ground truth')
    parser.add_argument('--duration-s', type=number(0, 1e5, low_inclusive=False), default=2.0,
                        help='simulated time, seconds')
    parser.add_argument('--fs', '--fs-hz', dest='fs', type=number(1000, 1e6), default=51200.0,
                        help='output sample rate, Hz')
    parser.add_argument('--seed', type=number(0, integer=True), default=1,
                        help='seed of the slip and the noise')
    parser.add_argument('--out', required=True,
                        help='output file: .npz (full metadata and truth), .wav, .csv, or a '
                             'bag directory')
    parser.add_argument('--quiet', action='store_true', help='no progress bar or summary')


def params_from_args(args):
    """Return the SimulationParams the options describe."""
    from bearing_health.dynamics import SimulationParams
    bearing = bearing_from_args(args)
    defect = None
    if not args.no_defect:
        defect = OuterRaceDefect.from_mm(
            args.defect_length_mm, args.defect_depth_mm, angle_deg=args.defect_angle_deg,
            roughness_um=args.roughness_um, entry_edge_angle_deg=args.edge_angle_deg,
            exit_edge_angle_deg=args.edge_angle_deg)
    return SimulationParams(
        bearing=bearing, defect=defect, shaft_rpm=args.rpm, radial_load_n=args.load_n,
        slip_fraction=args.slip, fs_hz=args.fs, snr_db=args.snr_db,
        noise_rms_m_s2=_noise_rms_m_s2(args), seed=int(args.seed),
        measurement_point=args.measurement_point, gravity=not args.no_gravity,
        quasi_static_elements=not args.full_model, record_element_forces=args.element_forces)


def _noise_rms_m_s2(args):
    """Return the absolute noise RMS: given, else the sensor floor unless an SNR is given."""
    from bearing_health.dynamics.params import SENSOR_NOISE_FLOOR_M_S2
    if args.noise_rms_m_s2 is not None:
        return args.noise_rms_m_s2
    return None if args.snr_db is not None else SENSOR_NOISE_FLOOR_M_S2


def run(args):
    """Simulate and write the recording."""
    from bearing_health.dynamics import simulate
    from bearing_health.sources import check_output_path, write_recording
    params = params_from_args(args)
    if args.duration_s * params.fs_hz > MAX_SAMPLES:  # (the whole signal is held in memory)
        raise ParameterError('duration_s', args.duration_s,
                             f'at most {MAX_SAMPLES / params.fs_hz:.0f} s at {params.fs_hz:g} '
                             f'Hz ({MAX_SAMPLES} samples); stream longer runs with the '
                             'vibration_source node or record them with bearing-health record')
    check_output_path(args.out)
    started = time.perf_counter()
    recording = simulate(params, args.duration_s, progress=not args.quiet)
    elapsed = time.perf_counter() - started
    path = write_recording(recording, args.out)
    if not args.quiet:
        truth = recording.truth
        passes = int(len(truth.get('entry_times_s', ())))
        line = (f'wrote {path}: {len(recording.signal)} samples at {params.fs_hz:g} Hz '
                f'({args.duration_s:g} s, {args.duration_s / max(elapsed, 1e-9):.1f}x real '
                f'time), {passes} element passes over the defect')
        if passes:
            span = (truth['exit_angles_rad'] - truth['entry_angles_rad'] + math.pi) % (
                2 * math.pi) - math.pi
            line += f', median entry-exit angle {math.degrees(float(_median(span))):.3f} deg'
        if path.suffix.lower() == '.wav':
            line += ('; WAV keeps only the sample rate: give --bearing, --rpm and --load-n to '
                     'estimate it')
        print(line, file=sys.stderr)
    return 0


def _median(values):
    import numpy as np
    values = np.asarray(values, dtype=float)
    values = values[np.isfinite(values)]
    return float(np.median(values)) if values.size else math.nan
