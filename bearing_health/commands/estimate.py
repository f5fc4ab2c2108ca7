"""`bearing-health estimate INPUT`: detect an outer-race defect and estimate its size."""

import json
import math

from bearing_health import sources
from bearing_health.cli_args import add_recording_arguments, estimate_arguments
from bearing_health.estimator import estimate_recording

NAME = 'estimate'
HELP = ('detect a bearing fault in a vibration recording (.npz, .wav, .csv, CWRU .mat, rosbag2 '
        'bag) and estimate the outer-race defect length (mm), baseline and path-corrected')


def add_arguments(parser):
    """Declare the options."""
    parser.add_argument('input', help='recording file or bag directory')
    add_recording_arguments(parser)
    parser.add_argument('--json', action='store_true', help='print one JSON object')


def run(args):
    """Read the input, estimate, print."""
    recording = sources.read_input(args.input, channel=args.channel, fs_hz=args.fs,
                                   sensor_id=args.sensor_id)
    result = estimate_recording(recording, **estimate_arguments(args))
    data = result.to_dict()
    read = {'channel': recording.channel, 'source': recording.source,
            'fs_hz': recording.fs_hz, 'duration_s': recording.duration_s}
    if args.json:
        print(json.dumps({**data, 'input': read}))
        return 0
    print(f'{args.input}: {result.level}  fault: {result.fault_type}'
          f'{" (confidence %.2f)" % result.detection_confidence if result.fault_detected else ""}')
    print(f'  read {read["duration_s"]:.3g} s at {recording.fs_hz:g} Hz'
          f'{", channel " + str(recording.channel) if recording.channel else ""}'
          f'{" from " + str(recording.source) if "(" in str(recording.source) else ""}')
    if math.isfinite(result.shaft_hz):
        print(f'  shaft {result.shaft_hz:.3f} Hz, BPFO {result.bpfo_hz:.3f} Hz')
    elif (result.extra or {}).get('speed_readings_rpm') is not None:
        print('  shaft speed unknown')
    if result.fault_type == 'outer_race' and result.passes_used:
        print(f'  defect size {result.defect_size_mm:.3f} +- {result.uncertainty_mm:.3f} mm '
              f'(baseline {result.defect_size_mm_baseline:.3f} mm), '
              f'{_spacing_word(result)} one element spacing '
              f'({result.element_spacing_deg:.1f} deg), {result.passes_used} passes')
        print(f'  entry-exit angle {result.entry_exit_angle_deg:.3f} deg, '
              f'defect angle {result.defect_angle_deg:.3f} deg')
    print(f'  {result.message}')
    return 0


def _spacing_word(result):
    """Return 'beyond', 'within', or 'assumed within' when the one-spacing decision is open."""
    if result.beyond_one_spacing:
        return 'beyond'
    return 'within' if result.extra.get('one_spacing_decided', True) else 'assumed within'
