"""`bearing-health estimate INPUT`: detect an outer-race defect and estimate its size."""

import json

from bearing_health import sources
from bearing_health.bearing import preset
from bearing_health.cli_args import number
from bearing_health.estimator import estimate_recording

NAME = 'estimate'
HELP = ('detect a bearing fault in a vibration recording (.npz, .wav, .csv, CWRU .mat, rosbag2 '
        'bag) and estimate the outer-race defect length (mm), baseline and path-corrected')


def add_arguments(parser):
    """Declare the options."""
    parser.add_argument('input', help='recording file or bag directory')
    parser.add_argument('--bearing', default=None,
                        help="bearing preset (6205, 6203, nu209); default: the file's, else 6205")
    parser.add_argument('--rpm', type=number(0, 120000, low_inclusive=False), default=None,
                        help="shaft speed, rpm (default: the file's, else estimated)")
    parser.add_argument('--load-n', type=number(0, 1e7, low_inclusive=False), default=None,
                        help="radial load, newtons (default: the file's, else 1000 N assumed)")
    parser.add_argument('--fs', type=number(0, 1e8, low_inclusive=False), default=None,
                        help='sample rate, hertz (overrides the file)')
    parser.add_argument('--channel', default=None,
                        help='channel: DE/FE/BA (CWRU), CSV column, WAV index or bag topic')
    parser.add_argument('--depth-mm', type=number(0, 50, low_inclusive=False), default=None,
                        help='known spall depth, mm (caps the element drop)')
    parser.add_argument('--json', action='store_true', help='print one JSON object')


def run(args):
    """Read the input, estimate, print."""
    recording = sources.read_input(args.input, channel=args.channel, fs_hz=args.fs)
    bearing = preset(args.bearing) if args.bearing else None
    options = {}
    if args.depth_mm is not None:
        options['depth_mm'] = args.depth_mm
    result = estimate_recording(recording, bearing=bearing,
                                shaft_hz=None if args.rpm is None else args.rpm / 60.0,
                                load_n=args.load_n, **options)
    data = result.to_dict()
    if args.json:
        print(json.dumps(data))
        return 0
    print(f'{args.input}: {result.level}  fault: {result.fault_type}'
          f'{" (confidence %.2f)" % result.detection_confidence if result.fault_detected else ""}')
    print(f'  shaft {result.shaft_hz:.3f} Hz, BPFO {result.bpfo_hz:.3f} Hz')
    if result.fault_type == 'outer_race' and result.passes_used:
        print(f'  defect size {result.defect_size_mm:.3f} +- {result.uncertainty_mm:.3f} mm '
              f'(baseline {result.defect_size_mm_baseline:.3f} mm), '
              f'{"beyond" if result.beyond_one_spacing else "within"} one element spacing '
              f'({result.element_spacing_deg:.1f} deg), {result.passes_used} passes')
        print(f'  entry-exit angle {result.entry_exit_angle_deg:.3f} deg, '
              f'defect angle {result.defect_angle_deg:.3f} deg')
    print(f'  {result.message}')
    return 0
