"""`bearing-health report`: one self-contained report (HTML or multi-panel PNG) of an estimate."""

from bearing_health.cli_args import add_recording_arguments, estimate_arguments, number
from bearing_health.progress import Progress

NAME = 'report'
HELP = ('estimate the outer-race defect of a recording and write a report with the evidence: '
        'raw and processed signal with the entry/exit events, envelope spectrum with the fault '
        'lines, per-pass angles, size against one element spacing, stiffness over cage angle')


def add_arguments(parser):
    """Declare the options."""
    parser.add_argument('input', metavar='INPUT',
                        help='recording: .npz, .wav, .csv, CWRU .mat, or a rosbag2 bag')
    parser.add_argument('--out', default='report.html',
                        help='report file: .html (embedded images) or .png (one figure)')
    add_recording_arguments(parser)
    parser.add_argument('--quiet', action='store_true', help='no progress bar on stderr')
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
        recording = read_input(args.input, channel=args.channel, fs_hz=args.fs,
                               sensor_id=args.sensor_id)
        bar.update(1)
        estimate = estimate_recording(recording, **options)
        bar.update(1)
        data = report.build_report_data(recording, estimate, bearing=estimate.bearing,
                                        shaft_hz=options['shaft_hz'], load_n=args.load_n,
                                        depth_mm=args.depth_mm, n_passes=args.passes)
        bar.update(1)
        report.write_report(data, out)
        bar.update(1)
    summary = data['summary']
    line = f'{summary.get("level", "?")}: {summary.get("message", "")}'.strip()
    print(f'{out}: {line}')
    return 0
