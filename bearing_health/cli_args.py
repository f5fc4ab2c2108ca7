"""Argument helpers shared by the subcommands: bearing selection and numeric option types."""

import argparse
import re

from bearing_health import bearing as bearing_module
from bearing_health.errors import describe_range
from bearing_health.sizing import MAX_LOAD_N


def number(low=None, high=None, low_inclusive=True, high_inclusive=True, integer=False):
    """Make an argparse ``type`` accepting a number in a range; failures say the range."""

    def parse(text):
        try:
            value = int(text) if integer else float(text)
        except ValueError:
            kind = 'a whole number' if integer else 'a number'
            raise argparse.ArgumentTypeError(f'{text!r} is not {kind}') from None
        if value != value or value in (float('inf'), float('-inf')):
            raise argparse.ArgumentTypeError(f'{text!r} must be finite')
        too_low = low is not None and (value < low or (value == low and not low_inclusive))
        too_high = high is not None and (value > high or (value == high and not high_inclusive))
        if too_low or too_high:
            raise argparse.ArgumentTypeError(
                f'{text} {describe_range(low, high, low_inclusive, high_inclusive)}')
        return value

    parse.__name__ = 'integer' if integer else 'number'
    return parse


# ROS 2 topic names (design "Topic and Service name mapping"): tokens of letters, digits and
# underscores not starting with a digit, joined by single slashes; absolute, relative or ~.
_TOPIC = re.compile(r'(~/|/)?[A-Za-z_][A-Za-z0-9_]*(/[A-Za-z_][A-Za-z0-9_]*)*')


def topic_name(text):
    """Argparse ``type`` for a ROS 2 topic name; failures say the rule."""
    if not _TOPIC.fullmatch(text) or '__' in text:
        raise argparse.ArgumentTypeError(
            f'{text!r} is not a ROS 2 topic name (tokens of letters, digits and _ not starting '
            f'with a digit, joined by single /; no __)')
    return text


def add_bearing_arguments(parser, default=bearing_module.DEFAULT_PRESET):
    """Options that choose a bearing: a preset, or explicit geometry overriding it."""
    group = parser.add_argument_group('bearing')
    fallback = (f'default {default}' if default else
                f"default: the file's, else {bearing_module.DEFAULT_PRESET}")
    group.add_argument('--bearing', default=default,
                       help=f'preset name ({", ".join(sorted(bearing_module.PRESETS))}; '
                            f'{fallback}); explicit geometry options below override it')
    group.add_argument('--elements', type=number(3, 200, integer=True), default=None,
                       help='number of rolling elements')
    group.add_argument('--element-diameter-mm', type=number(0, low_inclusive=False), default=None,
                       help='ball or roller diameter, mm')
    group.add_argument('--pitch-diameter-mm', type=number(0, low_inclusive=False), default=None,
                       help='pitch diameter, mm')
    group.add_argument('--contact-angle-deg', type=number(0, 45), default=None,
                       help='nominal contact angle, degrees')
    group.add_argument('--roller-length-mm', type=number(0, low_inclusive=False), default=None,
                       help='effective roller length, mm (cylindrical rollers)')
    group.add_argument('--clearance-um', type=number(0, 1000), default=None,
                       help='radial internal clearance, micrometres (preset: 0)')


def bearing_from_args(args):
    """Return the BearingGeometry the bearing options describe (BearingHealthError if bad)."""
    return bearing_module.custom_geometry(
        bearing_module.preset(args.bearing or bearing_module.DEFAULT_PRESET),
        source='command-line geometry',
        **{name: getattr(args, name) for name in bearing_module.GEOMETRY_FIELDS})


def add_recording_arguments(parser):
    """Declare the options that describe a recording (estimate, report and trend share them)."""
    add_bearing_arguments(parser, default=None)
    parser.add_argument('--rpm', type=number(0, 60.0 * bearing_module.MAX_SHAFT_HZ,
                                             low_inclusive=False), default=None,
                        help="shaft speed, rpm (default: the file's; without one, no fault type)")
    parser.add_argument('--load-n', type=number(0, MAX_LOAD_N, low_inclusive=False), default=None,
                        help="radial load, newtons (default: the file's, else 1000 N assumed)")
    parser.add_argument('--fs', '--fs-hz', dest='fs', type=number(0, 1e8, low_inclusive=False),
                        default=None, help='sample rate, hertz (overrides the file)')
    parser.add_argument('--channel', default=None,
                        help='channel: DE/FE/BA (CWRU), CSV column, WAV index or bag topic')
    parser.add_argument('--sensor-id', type=number(0, 1 << 30, integer=True), default=None,
                        help='the sensor of a bag topic that carries several')
    parser.add_argument('--depth-mm', type=number(0, 50, low_inclusive=False), default=None,
                        help='known spall depth, mm (caps the element drop)')


def estimate_arguments(args):
    """Return the ``estimate_recording`` keyword arguments the input options give."""
    geometry = {name: getattr(args, name) for name in bearing_module.GEOMETRY_FIELDS
                if getattr(args, name) is not None}
    options = {
        # (a preset, else the file's bearing, else the 6205; explicit geometry laid over it)
        'bearing': bearing_module.preset(args.bearing) if args.bearing else None,
        'geometry': geometry or None,
        'shaft_hz': None if args.rpm is None else args.rpm / 60.0,
        'load_n': args.load_n,
    }
    if args.depth_mm is not None:
        options['depth_mm'] = args.depth_mm
    return options
