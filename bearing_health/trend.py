"""
Defect size over time, with the warn and error thresholds.

Two sources of points:

- a rosbag2 bag (sqlite3 or mcap, a bag folder or its storage file) holding the estimator's
  ``diagnostic_msgs/DiagnosticArray`` messages: every status with a ``defect_size_mm`` KeyValue is
  one point (time from the header stamp, else the bag time), one series per status name;
- a series of recordings (any input ``bearing-health estimate`` reads): each is estimated and
  becomes one point, in the order given.

:func:`build_trend_data` returns the plotted data as a plain dict, :func:`render_trend_png`
draws it.
"""

import io
from pathlib import Path

from bearing_health import bags, diagnostics
from bearing_health.diagnostics import parse_value
from bearing_health.errors import (finite_or_none, InputFormatError, ParameterError,
                                   require_output_file)
from bearing_health.progress import Progress
import numpy as np

# Same defaults as the estimator node's warn_size_mm / error_size_mm parameters (issue 5).
DEFAULT_WARN_SIZE_MM = diagnostics.DiagnosticThresholds().warn_size_mm
DEFAULT_ERROR_SIZE_MM = diagnostics.DiagnosticThresholds().error_size_mm
DIAGNOSTIC_ARRAY = 'diagnostic_msgs/msg/DiagnosticArray'
SIZE_KEY = 'defect_size_mm'
LEVEL_COLOURS = {'OK': '#2ca02c', 'WARN': '#ff9f1c', 'ERROR': '#d62728', 'STALE': '#7f7f7f'}
BAG_SUFFIXES = tuple(bags.STORAGE_SUFFIXES)


def is_bag(path):
    """Return True when ``path`` is a rosbag2 bag folder or a ``.db3`` / ``.mcap`` file."""
    path = Path(path)
    if path.is_dir():
        return (path / 'metadata.yaml').exists() or any(
            child.suffix in BAG_SUFFIXES for child in path.iterdir())
    return path.suffix.lower() in BAG_SUFFIXES


def read_diagnostics_bag(path, topic=None, quiet=True):
    """
    Read every status with a ``defect_size_mm`` KeyValue from the DiagnosticArray topics of a bag.

    Parameters
    ----------
    path : str or Path
        Bag folder, or its ``.db3`` / ``.mcap`` storage file (read with
        :mod:`bearing_health.bags`, which also handles third-party rosbag2 bags).
    topic : str or None
        Topic to read; ``None`` reads every ``diagnostic_msgs/msg/DiagnosticArray`` topic.
    quiet : bool
        Suppress the progress bar.

    Returns
    -------
    list of dict
        Points with ``time_s`` (absolute, seconds), ``name``, ``hardware_id``, ``size_mm``
        (None when the status carries no number), ``uncertainty_mm``, ``level``,
        ``beyond_one_spacing``, ``message``.

    """
    infos = bags.bag_topics(path)
    wanted = [info for info in infos if info.msgtype == DIAGNOSTIC_ARRAY
              and (topic is None or info.topic == topic)]
    listing = ', '.join(f'{info.topic} ({info.msgtype})' for info in infos) or 'none'
    if not wanted:
        raise InputFormatError(f'{path}: no {DIAGNOSTIC_ARRAY} topic'
                               + (f' named {topic}' if topic else '')
                               + f'; topics in the bag: {listing}')
    points = []
    total = sum(info.message_count for info in wanted)
    with Progress(total, 'reading diagnostics', quiet=quiet) as bar:
        for raw in bags.iter_raw_messages(path, topics=[info.topic for info in wanted]):
            msg = bags.deserialize(raw)
            bar.update(1)
            stamp = msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec
            time_s = stamp if stamp > 0 else raw.timestamp * 1e-9
            for status in msg.status:
                values = {kv.key: kv.value for kv in status.values}
                if SIZE_KEY not in values:
                    continue
                points.append({
                    'time_s': time_s, 'name': status.name, 'hardware_id': status.hardware_id,
                    'size_mm': finite_or_none(values[SIZE_KEY]),
                    'uncertainty_mm': finite_or_none(values.get('uncertainty_mm')),
                    'level': diagnostics.LEVEL_NAMES.get(
                        diagnostics.level_number(status.level), str(status.level)),
                    'beyond_one_spacing': parse_value(values.get('beyond_one_spacing', ''))
                    is True,
                    'message': status.message,
                })
    if not points:
        raise InputFormatError(f'{path}: no status with a {SIZE_KEY!r} KeyValue on '
                               f'{", ".join(info.topic for info in wanted)}')
    return points


def estimate_files(paths, channel=None, fs_hz=None, quiet=True, thresholds=None,
                   skipped=None, sensor_id=None, **estimate_options):
    """
    Estimate each recording (in the order given) and return one point per file.

    ``channel``, ``fs_hz`` (hertz) and ``sensor_id`` go to ``sources.read_input``,
    ``estimate_options`` (``bearing``, ``shaft_hz``, ``load_n``, ``depth_mm``...) to
    ``estimate_recording``. The points are those of :func:`read_diagnostics_bag`, with
    ``index`` and ``label`` (the file name) instead of an absolute time. ``level`` follows
    the node's level rules under ``thresholds`` (a
    :class:`~bearing_health.diagnostics.DiagnosticThresholds`; default: its defaults).
    ``skipped``: a list that collects ``(path, reason)`` of the files that cannot be read,
    which then leave no point (default None: the first such file raises).
    """
    from bearing_health.errors import BearingHealthError
    from bearing_health.estimator import estimate_recording
    from bearing_health.sources import read_input
    points = []
    with Progress(len(paths), 'estimating', quiet=quiet) as bar:
        for index, path in enumerate(paths):
            try:
                recording = read_input(path, channel=channel, fs_hz=fs_hz, sensor_id=sensor_id)
            except BearingHealthError as error:
                if skipped is None:
                    raise
                skipped.append((path, str(error)))
                bar.update(1)
                continue
            result = estimate_recording(recording, **estimate_options).to_dict()
            detected = bool(result.get('fault_detected'))
            rules = thresholds or diagnostics.DiagnosticThresholds()
            level = diagnostics.classify(result, rules)[0]
            points.append({
                'index': index, 'label': Path(path).name, 'time_s': float(index),
                'name': 'estimate', 'hardware_id': '',
                'size_mm': finite_or_none(result.get('defect_size_mm')) if detected else None,
                'uncertainty_mm': (finite_or_none(result.get('uncertainty_mm')) if detected
                                   else None),
                'level': diagnostics.LEVEL_NAMES[level],
                'beyond_one_spacing': bool(result.get('beyond_one_spacing')),
                'message': str(result.get('message', '')),
                'fault_type': result.get('fault_type'),
            })
            bar.update(1)
    return points


def collect_points(paths, topic=None, quiet=True, thresholds=None, skipped=None,
                   **estimate_options):
    """
    Return the trend points of ``paths``: diagnostics bags are read, other inputs estimated.

    A bag without any DiagnosticArray topic (e.g. vibration chunks) is estimated like a file.
    Mixing diagnostics bags with recordings is an error (their time axes differ).
    ``skipped``: as for :func:`estimate_files`.
    """
    paths = [Path(p) for p in paths]
    for path in paths:
        if not path.exists():
            raise InputFormatError(f'{path}: no such file or bag')
    bag_points, recordings = [], []
    for path in paths:
        if is_bag(path) and any(info.msgtype == DIAGNOSTIC_ARRAY
                                for info in bags.bag_topics(path)):
            bag_points.extend(read_diagnostics_bag(path, topic=topic, quiet=quiet))
        else:
            recordings.append(path)
    if bag_points and recordings:
        raise InputFormatError(f'{recordings[0]}: a recording among diagnostics bags; give '
                               'either bags of /diagnostics or recordings, not both')
    if bag_points:
        return bag_points
    return estimate_files(recordings, quiet=quiet, thresholds=thresholds, skipped=skipped,
                          **estimate_options)


def check_thresholds(warn_size_mm, error_size_mm):
    """Validate the thresholds (millimetres): 0 < warn < error."""
    if warn_size_mm is None or not warn_size_mm > 0:
        raise ParameterError('warn_size_mm', warn_size_mm, 'must be > 0')
    if error_size_mm is None or not error_size_mm > warn_size_mm:
        raise ParameterError('error_size_mm', error_size_mm,
                             f'must be > warn_size_mm ({warn_size_mm:g})')


def _time_unit(span_s):
    for unit, scale in (('days', 86400.0), ('h', 3600.0), ('min', 60.0)):
        if span_s >= 3 * scale:
            return unit, scale
    return 's', 1.0


def build_trend_data(points, warn_size_mm=DEFAULT_WARN_SIZE_MM,
                     error_size_mm=DEFAULT_ERROR_SIZE_MM, source=''):
    """
    Group points into series (one per status name) and locate the first threshold crossings.

    Returns a dict with ``kind`` ('time' for bags, 'files' for a file series), ``time_unit``,
    ``series`` (name -> ``t`` in that unit from the first point, ``size_mm``,
    ``uncertainty_mm``, ``level``, ``beyond_one_spacing``), ``labels`` (file names),
    ``warn_size_mm``, ``error_size_mm``, ``first_warn``/``first_error`` (name -> t or None).
    """
    check_thresholds(warn_size_mm, error_size_mm)
    if not points:
        raise InputFormatError('no estimates to plot')
    files = all('index' in p for p in points)
    t0 = min(p['time_s'] for p in points)
    span = max(p['time_s'] for p in points) - t0
    unit, scale = ('file', 1.0) if files else _time_unit(span)
    series = {}
    for p in sorted(points, key=lambda p: p['time_s']):
        s = series.setdefault(p['name'], {'t': [], 'size_mm': [], 'uncertainty_mm': [],
                                          'level': [], 'beyond_one_spacing': []})
        s['t'].append((p['time_s'] - t0) / scale)
        s['size_mm'].append(p['size_mm'])
        s['uncertainty_mm'].append(p['uncertainty_mm'])
        s['level'].append(p['level'])
        s['beyond_one_spacing'].append(bool(p['beyond_one_spacing']))

    def first(s, threshold):
        for t, size in zip(s['t'], s['size_mm']):
            if size is not None and size >= threshold:
                return t
        return None

    return {
        'kind': 'files' if files else 'time', 'source': str(source), 'time_unit': unit,
        'start_time_s': t0, 'series': series,
        'labels': [p['label'] for p in sorted(points, key=lambda p: p['time_s'])] if files
        else [],
        'warn_size_mm': float(warn_size_mm), 'error_size_mm': float(error_size_mm),
        'first_warn': {n: first(s, warn_size_mm) for n, s in series.items()},
        'first_error': {n: first(s, error_size_mm) for n, s in series.items()},
    }


def trend_png_bytes(data, dpi=90):
    """Render the trend figure; return the PNG bytes."""
    import matplotlib
    matplotlib.use('Agg', force=False)
    from matplotlib.figure import Figure
    fig = Figure(figsize=(11, 5.2), dpi=dpi, layout='constrained')
    ax = fig.add_subplot(1, 1, 1)
    warn, error = data['warn_size_mm'], data['error_size_mm']
    top = error * 1.3
    palette = ['#1f4e79', '#9467bd', '#8c564b', '#17becf', '#bcbd22', '#e377c2']
    for i, (name, s) in enumerate(data['series'].items()):
        t = np.asarray(s['t'], dtype=float)
        size = np.array([np.nan if v is None else v for v in s['size_mm']], dtype=float)
        unc = np.array([np.nan if v is None else v for v in s['uncertainty_mm']], dtype=float)
        colour = palette[i % len(palette)]
        ax.plot(t, size, color=colour, linewidth=1.2, label=f'{name}: defect size')
        if np.isfinite(unc).any():
            ax.fill_between(t, size - unc, size + unc, color=colour, alpha=0.15,
                            label=f'{name}: +/- uncertainty')
        for level, level_colour in LEVEL_COLOURS.items():
            mask = np.array([lv == level for lv in s['level']]) & np.isfinite(size)
            if mask.any():
                ax.scatter(t[mask], size[mask], s=22, color=level_colour, zorder=3,
                           edgecolors='k', linewidths=0.4, label=f'level {level}')
        beyond = np.asarray(s['beyond_one_spacing'], dtype=bool) & np.isfinite(size)
        if beyond.any():
            ax.scatter(t[beyond], size[beyond], s=90, facecolors='none', edgecolors='k',
                       linewidths=1.2, zorder=4, label='beyond one spacing')
        none = ~np.isfinite(size)
        if none.any():
            ax.scatter(t[none], np.zeros(none.sum()), marker='|', s=80, color='0.4',
                       zorder=3, label='no defect size (healthy / not measured)')
        finite = size[np.isfinite(size)]
        if finite.size:
            top = max(top, 1.15 * float(np.nanmax(finite + np.nan_to_num(
                unc[np.isfinite(size)]))))
    ax.axhspan(warn, error, color=LEVEL_COLOURS['WARN'], alpha=0.08)
    ax.axhspan(error, max(top, error * 1.3) * 2, color=LEVEL_COLOURS['ERROR'], alpha=0.08)
    ax.axhline(warn, color=LEVEL_COLOURS['WARN'], linestyle='--', linewidth=1.3,
               label=f'warn {warn:g} mm')
    ax.axhline(error, color=LEVEL_COLOURS['ERROR'], linestyle='--', linewidth=1.3,
               label=f'error {error:g} mm')
    ax.set_ylim(0, top)
    handles, labels = ax.get_legend_handles_labels()
    unique = dict(zip(labels, handles))
    ax.legend(unique.values(), unique.keys(), loc='upper left', fontsize=8, ncol=2)
    if data['kind'] == 'files':
        ax.set_xticks(range(len(data['labels'])))
        ax.set_xticklabels(data['labels'], rotation=20 if len(data['labels']) > 3 else 0,
                           ha='right' if len(data['labels']) > 3 else 'center', fontsize=8)
        ax.set_xlabel('recording (in the order given)')
        ax.set_xlim(-0.5, len(data['labels']) - 0.5)
    else:
        ax.set_xlabel(f'time since the first status ({data["time_unit"]})')
    ax.set_ylabel('defect size (mm)')
    ax.grid(True, alpha=0.3)
    title = 'Defect size trend'
    if data['source']:
        title += f': {data["source"]}'
    crossings = []
    for name in data['series']:
        for key, word in (('first_warn', 'warn'), ('first_error', 'error')):
            if data[key][name] is not None:
                where = (data['labels'][int(data[key][name])] if data['kind'] == 'files'
                         else f'{data[key][name]:.3g} {data["time_unit"]}')
                crossings.append(f'{word} at {where}')
    ax.set_title(title + ('\n' + ', '.join(crossings) if crossings else ''), loc='left',
                 fontsize=11)
    buffer = io.BytesIO()
    fig.savefig(buffer, format='png', dpi=dpi)
    return buffer.getvalue()


def check_output_path(path):
    """Raise :class:`InputFormatError` unless ``path`` is a .png file in an existing folder."""
    return require_output_file(path, ('.png',), '--out', 'trend')


def render_trend_png(data, path):
    """Write the trend figure as a PNG file; return its path."""
    path = check_output_path(path)
    path.write_bytes(trend_png_bytes(data))
    return path
