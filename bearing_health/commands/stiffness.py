"""`bearing-health stiffness`: quasi-static load distribution and stiffness over cage angle."""

import json
import math
import sys
import time

from bearing_health.cli_args import add_bearing_arguments, bearing_from_args, number
from bearing_health.defect import OuterRaceDefect
from bearing_health.errors import ParameterError
from bearing_health.quasistatic import stiffness_sweep

NAME = 'stiffness'
HELP = ('quasi-static load distribution and radial stiffness (k_xx, k_xy, k_yy in N/m) of a '
        'bearing under a radial load (N) versus cage angle, optionally with an outer-race '
        'defect (finite-size rolling element)')
DEFAULT_DEPTH_MM = 0.3


def add_arguments(parser):
    """Declare the options."""
    add_bearing_arguments(parser)
    parser.add_argument('--load-n', type=number(0, 1e8, low_inclusive=False), required=True,
                        help='radial load on the inner ring (downward), newtons')
    group = parser.add_argument_group('outer-race defect (none unless --defect-length-mm)')
    group.add_argument('--defect-length-mm', type=number(0, 1000, low_inclusive=False),
                       default=None,
                       help='arc length of the spall along the raceway, mm')
    group.add_argument('--defect-depth-mm', type=number(0, 50, low_inclusive=False),
                       default=None,
                       help=f'depth of the spall, mm (default {DEFAULT_DEPTH_MM} when a length '
                            'is given)')
    group.add_argument('--defect-angle-deg', type=number(-180, 180), default=0.0,
                       help='centre of the spall from the load-zone centre, degrees (+ in the '
                            'direction of cage rotation)')
    group.add_argument('--roughness-um', type=number(0), default=0.0,
                       help='RMS roughness of the spall floor, micrometres')
    group.add_argument('--roughness-seed', type=number(0, 2 ** 31, integer=True), default=0,
                       help='seed of the roughness field')
    group.add_argument('--entry-edge-deg', type=number(5, 90), default=90.0,
                       help='slope of the entry wall from the raceway, degrees (90 = sharp)')
    group.add_argument('--exit-edge-deg', type=number(5, 90), default=90.0,
                       help='slope of the exit wall from the raceway, degrees (90 = sharp)')
    parser.add_argument('--cage-steps', type=number(1, 100000, integer=True), default=360,
                        help='cage angles evenly over one revolution')
    parser.add_argument('--json', action='store_true', help='print one JSON object')
    parser.add_argument('--plot', default=None, metavar='PNG',
                        help='write a plot of stiffness and element load versus cage angle')


def defect_from_args(args):
    """Return the OuterRaceDefect the options describe, or None (BearingHealthError if bad)."""
    if args.defect_length_mm is None:
        # (a defect's other options without its length would be silently ignored)
        defaults = {'defect_depth_mm': None, 'roughness_um': 0.0, 'defect_angle_deg': 0.0,
                    'entry_edge_deg': 90.0, 'exit_edge_deg': 90.0, 'roughness_seed': 0}
        given = ['--' + name.replace('_', '-') for name, default in defaults.items()
                 if getattr(args, name) != default]
        if given:
            raise ParameterError('--defect-length-mm', None,
                                 f'required when {", ".join(given)} is given')
        return None
    depth = DEFAULT_DEPTH_MM if args.defect_depth_mm is None else args.defect_depth_mm
    return OuterRaceDefect.from_mm(args.defect_length_mm, depth, args.defect_angle_deg,
                                   args.roughness_um, roughness_seed=args.roughness_seed,
                                   entry_edge_angle_deg=args.entry_edge_deg,
                                   exit_edge_angle_deg=args.exit_edge_deg)


def plot_sweep(sweep, path, title):
    """Draw k_xx, k_yy, k_xy and the largest element load versus cage angle into ``path``."""
    from bearing_health.plotting import mark_angle_axis, new_figure, save_png
    angles = [math.degrees(a) for a in sweep.cage_angles_rad]
    fig, (top, bottom) = new_figure(rows=2, width_in=9.0, height_in=6.5, title=title)
    top.plot(angles, sweep.k_yy_n_per_m, label='$k_{yy}$ (load direction)', color='tab:blue')
    top.plot(angles, sweep.k_xx_n_per_m, label='$k_{xx}$', color='tab:green')
    top.plot(angles, sweep.k_xy_n_per_m, label='$k_{xy}$', color='tab:purple')
    top.set_ylabel('stiffness (N/m)')
    top.grid(alpha=0.3)
    bottom.plot(angles, sweep.max_element_load_n, color='tab:orange',
                label='largest element load')
    bottom.set_ylabel('element load (N)')
    bottom.set_xlabel('cage angle of element 0 from the load-zone centre (deg)')
    bottom.grid(alpha=0.3)
    bottom.set_xlim(angles[0], angles[-1] if len(angles) > 1 else angles[0] + 1.0)
    spacing = math.degrees(sweep.element_spacing_rad)
    span = None
    if sweep.defect_span_rad is not None:
        span = [math.degrees(a) for a in sweep.defect_span_rad]
    defect_label = 'element over defect'
    if span is not None and span[1] - span[0] > spacing:
        defect_label += ' (darker: two)'
    for ax in (top, bottom):
        mark_angle_axis(ax, defect_span_deg=span, spacing_deg=spacing, period_deg=spacing,
                        defect_label=defect_label,
                        spacing_label='element on load-zone centre')
    for ax in (top, bottom):
        ax.legend(loc='upper left', bbox_to_anchor=(1.01, 1.0), fontsize='small')
    return save_png(fig, path)


def run(args):
    """Compute the sweep and print it (text or JSON), optionally plot it."""
    bearing = bearing_from_args(args)
    defect = defect_from_args(args)
    if args.plot:
        from bearing_health.plotting import check_png_path
        check_png_path(args.plot)  # before the work
    started = time.perf_counter()
    sweep = stiffness_sweep(bearing, args.load_n, defect=defect, cage_steps=args.cage_steps)
    first_s = time.perf_counter() - started
    # (The first call compiles and caches the kernels: the sweep's own time is a second's.)
    started = time.perf_counter()
    stiffness_sweep(bearing, args.load_n, defect=defect, cage_steps=args.cage_steps)
    elapsed = time.perf_counter() - started
    result = sweep.to_dict()
    result['radial_clearance_um'] = bearing.radial_clearance_m * 1e6
    result['defect'] = None if defect is None else defect.to_dict()
    if args.plot:
        what = 'intact' if defect is None else (
            f'{defect.length_m * 1e3:g} mm x {defect.depth_m * 1e3:g} mm defect at '
            f'{math.degrees(defect.centre_angle_rad):g} deg')
        title = (f'{bearing.name}, {args.load_n:g} N, clearance '
                 f'{bearing.radial_clearance_m * 1e6:g} um, {what}')
        path = plot_sweep(sweep, args.plot, title)
        print(f'wrote {path}', file=sys.stderr if args.json else sys.stdout)
    if args.json:
        print(json.dumps(result))
        return 0
    print(f'{bearing.name}: {bearing.n_elements} {bearing.kind.replace("_", " ")}s, '
          f'radial load {args.load_n:g} N, clearance {bearing.radial_clearance_m * 1e6:g} um')
    if defect is None:
        print('outer race intact')
    else:
        print(f'outer-race defect {defect.length_m * 1e3:g} mm long '
              f'({math.degrees(defect.angle_rad(bearing)):.2f} deg), '
              f'{defect.depth_m * 1e3:g} mm deep, centre '
              f'{math.degrees(defect.centre_angle_rad):g} deg from the load-zone centre')
    print(f'{args.cage_steps} cage angles in {1e3 * elapsed:.1f} ms (the first call, with '
          f'start-up, {first_s:.2f} s); element spacing '
          f'{result["element_spacing_deg"]:.2f} deg')
    for label, key, unit, scale in (('k_yy', 'k_yy_n_per_m', 'N/m', 1.0),
                                    ('k_xx', 'k_xx_n_per_m', 'N/m', 1.0),
                                    ('k_xy', 'k_xy_n_per_m', 'N/m', 1.0),
                                    ('inner ring y', 'inner_ring_y_m', 'um', 1e6),
                                    ('max element load', 'max_element_load_n', 'N', 1.0)):
        print(f'  {label:17s} mean {result["mean_" + key] * scale:11.4g} {unit:4s} '
              f'peak-to-peak {result["peak_to_peak_" + key] * scale:11.4g} {unit}')
    print(f'  elements loaded   {min(result["elements_loaded"])}..'
          f'{max(result["elements_loaded"])}; in defect {min(result["elements_in_defect"])}..'
          f'{max(result["elements_in_defect"])}')
    return 0
