"""
Shared matplotlib helpers: headless figures (Agg canvas), PNG output, angle-axis markings.

No pyplot and no global backend switch: figures are plain ``matplotlib.figure.Figure`` objects
on an Agg canvas, so the helpers work in nodes, tests and CI without a display. Example::

    fig, (top, bottom) = new_figure(rows=2, title='...')
    top.plot(angles_deg, k_yy)
    mark_angle_axis(top, defect_span_deg=(-3.7, 3.7), spacing_deg=40.0, period_deg=40.0)
    save_png(fig, 'out.png')
"""

import math

from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

DEFECT_COLOUR = 'tab:red'
SPACING_COLOUR = '0.45'
DEFAULT_DPI = 120


def new_figure(rows=1, columns=1, width_in=8.0, height_in=None, sharex=True, title=None,
               squeeze=True):
    """
    Create a figure with a grid of axes on an Agg canvas (constrained layout).

    Parameters
    ----------
    rows, columns : int
        Axes grid.
    width_in, height_in : float
        Figure size, inches (default height: 2.6 in per row, at least 3.5 in).
    sharex : bool
        Share the x axis between the axes.
    title : str or None
        Figure title.
    squeeze : bool
        As in matplotlib: a single Axes, or a 1-D array for one row or column.

    Returns
    -------
    (Figure, Axes or ndarray of Axes)

    """
    if height_in is None:
        height_in = max(3.5, 2.6 * rows)
    fig = Figure(figsize=(width_in, height_in), layout='constrained')
    FigureCanvasAgg(fig)
    axes = fig.subplots(rows, columns, sharex=sharex, squeeze=squeeze)
    if title:
        fig.suptitle(title)
    return fig, axes


def check_png_path(path, option='--plot'):
    """Return ``path`` as a Path; raise InputFormatError unless a .png in an existing folder."""
    from bearing_health.errors import require_output_file
    return require_output_file(path, ('.png',), option, 'plot')


def save_png(fig, path, dpi=DEFAULT_DPI):
    """Write ``fig`` as a PNG to ``path`` (:func:`check_png_path`); return the Path."""
    path = check_png_path(path)
    fig.savefig(path, format='png', dpi=dpi)
    return path


def _repeats(start, end, low, high, period):
    """Return the copies of [start, end] shifted by whole periods that overlap [low, high]."""
    if not period:
        return [(start, end)]
    first = math.floor((low - end) / period)
    last = math.ceil((high - start) / period)
    return [(start + k * period, end + k * period) for k in range(first, last + 1)]


def shade_span(ax, start, end, period=None, label='defect', colour=DEFECT_COLOUR, alpha=0.15):
    """
    Shade the x interval [start, end] (repeated every ``period`` if given) over the axes' range.

    Only the first copy carries ``label`` so that a legend lists it once. The x limits are kept.
    """
    low, high = ax.get_xlim()
    labelled = False
    for a, b in _repeats(start, end, low, high, period):
        if b < low or a > high:
            continue
        ax.axvspan(a, b, color=colour, alpha=alpha, lw=0,
                   label=None if labelled else label)
        labelled = True
    ax.set_xlim(low, high)


def mark_spacing(ax, spacing, origin=0.0, label='element spacing', colour=SPACING_COLOUR):
    """Draw dotted vertical lines at ``origin + k * spacing`` across the axes' x range."""
    low, high = ax.get_xlim()
    first = math.ceil((low - origin) / spacing - 1e-9)
    last = math.floor((high - origin) / spacing + 1e-9)
    for i, k in enumerate(range(first, last + 1)):
        ax.axvline(origin + k * spacing, color=colour, ls=':', lw=1.0,
                   label=label if i == 0 else None)
    ax.set_xlim(low, high)


def mark_angle_axis(ax, defect_span_deg=None, spacing_deg=None, origin_deg=0.0,
                    period_deg=None, defect_label='defect', spacing_label='element spacing'):
    """
    Mark an angle axis (degrees): shade the defect span and draw the element spacing.

    Parameters
    ----------
    ax : Axes
        Axes whose x axis is an angle in degrees (cage angle, shaft angle...); draw the data
        first so that the x limits are set.
    defect_span_deg : (float, float) or None
        Defect start and end on that axis, degrees.
    spacing_deg : float or None
        Element spacing, degrees: dotted lines at ``origin_deg + k * spacing_deg``.
    origin_deg : float
        Where one of the spacing lines falls (e.g. the cage angle with an element on the
        load-zone centre).
    period_deg : float or None
        Repeat the defect shading every ``period_deg`` (on a cage-angle axis an element crosses
        the defect once per element spacing).
    defect_label, spacing_label : str
        Legend labels.

    """
    if defect_span_deg is not None:
        shade_span(ax, defect_span_deg[0], defect_span_deg[1], period=period_deg,
                   label=defect_label)
    if spacing_deg:
        mark_spacing(ax, spacing_deg, origin=origin_deg, label=spacing_label)
