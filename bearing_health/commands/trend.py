"""`bearing-health trend`: defect size over time from a diagnostics bag or a series of files."""

from pathlib import Path
import sys

from bearing_health.cli_args import add_recording_arguments, estimate_arguments, number
from bearing_health.errors import InputFormatError

NAME = 'trend'
HELP = ("plot the defect size over time, with the warn/error thresholds, from the estimator's "
        '/diagnostics in a bag, or by estimating a series of recordings')


def add_arguments(parser):
    """Declare the options."""
    from bearing_health import trend
    parser.add_argument('inputs', metavar='BAG_OR_FILES', nargs='+',
                        help='one or more bags holding diagnostic_msgs/DiagnosticArray, or '
                             'recordings to estimate one by one (in the order given)')
    parser.add_argument('--out', default='trend.png', help='figure file (.png)')
    parser.add_argument('--warn-size-mm', type=number(0, 1000, low_inclusive=False),
                        default=trend.DEFAULT_WARN_SIZE_MM, help='warn threshold, mm')
    parser.add_argument('--error-size-mm', type=number(0, 1000, low_inclusive=False),
                        default=trend.DEFAULT_ERROR_SIZE_MM, help='error threshold, mm')
    parser.add_argument('--topic', default=None,
                        help='diagnostics topic in the bag (default: every DiagnosticArray topic)')
    add_recording_arguments(parser)
    parser.add_argument('--quiet', action='store_true', help='no progress bar on stderr')


def run(args):
    """Collect the points, draw the trend and print a one-line summary per series."""
    from bearing_health import trend
    out = Path(args.out)
    trend.check_output_path(out)
    trend.check_thresholds(args.warn_size_mm, args.error_size_mm)
    missing = [p for p in args.inputs if not Path(p).exists()]
    if missing:
        raise InputFormatError(f'{missing[0]}: no such file or bag')
    from bearing_health.diagnostics import DiagnosticThresholds
    thresholds = DiagnosticThresholds(args.warn_size_mm, args.error_size_mm)
    skipped = []  # (a folder's unreadable file leaves no point, and is said)
    points = trend.collect_points(args.inputs, topic=args.topic, channel=args.channel,
                                  fs_hz=args.fs, quiet=args.quiet, thresholds=thresholds,
                                  skipped=skipped, sensor_id=args.sensor_id,
                                  **estimate_arguments(args))
    for path, reason in skipped:
        print(f'bearing-health trend: skipped {path}: {reason}', file=sys.stderr)
    if not points:
        raise InputFormatError(f'no input could be read ({len(skipped)} skipped)')
    source = Path(args.inputs[0]).name if len(args.inputs) == 1 else f'{len(args.inputs)} inputs'
    data = trend.build_trend_data(points, args.warn_size_mm, args.error_size_mm, source=source)
    trend.render_trend_png(data, out)
    for name, series in data['series'].items():
        size = series['size_mm'][-1]  # (the last point's, sized or not)
        last = f'{size:.2f} mm' if size is not None else 'no size'
        print(f'{out}: {name}: {len(series["t"])} points, last {last}, '
              f'level {series["level"][-1]}')
    return 0
