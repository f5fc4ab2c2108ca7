"""`bearing-health frequencies`: kinematic fault frequencies of a bearing at a shaft speed."""

import json

from bearing_health.bearing import fault_frequencies
from bearing_health.cli_args import add_bearing_arguments, bearing_from_args, number

NAME = 'frequencies'
HELP = ('kinematic fault frequencies (BPFO, BPFI, BSF, FTF in Hz) and the angular element '
        'spacing (degrees) of a bearing at a shaft speed (rpm)')


def add_arguments(parser):
    """Declare the options."""
    add_bearing_arguments(parser)
    parser.add_argument('--rpm', type=number(0, 120000, low_inclusive=False), required=True,
                        help='shaft speed, revolutions per minute')
    parser.add_argument('--json', action='store_true', help='print one JSON object')


def run(args):
    """Print the frequencies."""
    bearing = bearing_from_args(args)
    freqs = fault_frequencies(bearing, args.rpm / 60.0)
    result = {'bearing': bearing.name, **freqs.to_dict(),
              'element_spacing_deg': bearing.element_spacing_deg}
    if args.json:
        print(json.dumps(result))
        return 0
    print(f'{bearing.name}: {bearing.n_elements} {bearing.kind.replace("_", " ")}s, '
          f'd = {bearing.element_diameter_m * 1e3:.3f} mm, '
          f'dm = {bearing.pitch_diameter_m * 1e3:.3f} mm')
    print(f'shaft {freqs.shaft_hz:.3f} Hz ({args.rpm:g} rpm)')
    for label, key in (('BPFO (outer race)', 'bpfo_hz'), ('BPFI (inner race)', 'bpfi_hz'),
                       ('BSF  (ball spin)', 'bsf_hz'), ('FTF  (cage)', 'ftf_hz')):
        value = result[key]
        print(f'  {label:18s} {value:9.3f} Hz  = {value / freqs.shaft_hz:.4f} x shaft')
    print(f'  element spacing    {bearing.element_spacing_deg:9.3f} deg')
    return 0
