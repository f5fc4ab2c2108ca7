"""`bearing-health report`: one self-contained report (HTML or multi-panel PNG) of an estimate."""

from bearing_health.bearing import preset
from bearing_health.cli_args import number
from bearing_health.progress import Progress

NAME = 'report'
HELP = ('estimate the outer-race defect of a recording and write a report with the evidence: '
        'raw and processed signal with the entry/exit events, envelope spectrum with the fault '
        'lines, per-pass angles, size against one element spacing, stiffness over cage angle')


def add_input_arguments(parser):
    """Declare the input options of ``estimate`` (same names, same meaning)."""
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
    parser.add_argument('--quiet', action='store_true', help='no progress bar on stderr')


def estimate_arguments(args):
    """Return the ``estimate_recording`` keyword arguments the input options give."""
    options = {
        'bearing': preset(args.bearing) if args.bearing else None,
        'shaft_hz': None if args.rpm is None else args.rpm / 60.0,
        'load_n': args.load_n,
    }
    if args.depth_mm is not None:
        options['depth_mm'] = args.depth_mm
    return options


def add_arguments(parser):
    """Declare the options."""
    parser.add_argument('input', metavar='INPUT',
                        help='recording: .npz, .wav, .csv, CWRU .mat, or a rosbag2 bag')
    parser.add_argument('--out', default='report.html',
                        help='report file: .html (embedded images) or .png (one figure)')
    add_input_arguments(parser)
    parser.add_argument('--passes', type=number(1, 50, integer=True), default=4,
                        help='element passes shown in the processed-signal panel')


def run(args):
    """Estimate, build the report data and write the report."""
    from bearing_health import report
    from bearing_health.estimator import estimate_recording
    from bearing_health.sources import read_input
    out = report.check_output_path(args.out)
    options = estimate_arguments(args)
    with Progress(4, 'report', quiet=args.quiet) as bar:
        recording = read_input(args.input, channel=args.channel, fs_hz=args.fs)
        bar.update(1)
        estimate = estimate_recording(recording, **options)
        bar.update(1)
        data = report.build_report_data(recording, estimate, bearing=options['bearing'],
                                        shaft_hz=options['shaft_hz'], load_n=args.load_n,
                                        depth_mm=args.depth_mm, n_passes=args.passes)
        bar.update(1)
        report.write_report(data, out)
        bar.update(1)
    summary = data['summary']
    line = f'{summary.get("level", "?")}: {summary.get("message", "")}'.strip()
    print(f'{out}: {line}')
    return 0
