"""`bearing-health demo`: the main job on the built-in default bearing and defect."""

from bearing_health.bearing import DEFAULT_PRESET, fault_frequencies, preset

NAME = 'demo'
HELP = 'run the default demonstration (6205 bearing, 1800 rpm) and print what it finds'


def add_arguments(parser):
    """Declare the options."""
    parser.add_argument('--rpm', type=float, default=1800.0, help='shaft speed, rpm')


def run(args):
    """Print the default bearing's fault frequencies."""
    bearing = preset(DEFAULT_PRESET)
    freqs = fault_frequencies(bearing, args.rpm / 60.0)
    print(f'{bearing.name} at {args.rpm:g} rpm: BPFO {freqs.bpfo_hz:.2f} Hz, '
          f'BPFI {freqs.bpfi_hz:.2f} Hz, BSF {freqs.bsf_hz:.2f} Hz, FTF {freqs.ftf_hz:.2f} Hz, '
          f'element spacing {bearing.element_spacing_deg:.1f} deg')
    return 0
