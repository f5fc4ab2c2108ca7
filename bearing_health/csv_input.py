"""
Read one column of a delimited text file (CSV) as a recording, with numpy's C reader.

The layout is found from the file's head (:func:`_csv_layout`): the separator (comma,
semicolon, tab, blanks), a BOM, a header and a units row, decimal commas, text columns, a
cut last line; the rate from a time column's span (units from its name) or a ``# fs_hz =``
comment line. What was assumed or dropped is said in the recording's source.
"""

import math
import os
import re

from bearing_health.bearing import BearingGeometry
from bearing_health.errors import InputFormatError
from bearing_health.recording import Recording, source_with_notes
from bearing_health.signal import robust_sd
import numpy as np

CSV_TIME_NAMES = ('t', 'time', 'time_s', 'seconds')


def read_csv(path, channel):
    """Read one column of a delimited text file with numpy's C reader (see :func:`_csv_layout`)."""
    import itertools
    import warnings
    layout = _csv_layout(path)
    columns, kinds, notes = layout['columns'], layout['kinds'], layout['notes']
    meta = _csv_metadata(layout['comments'])
    fs = meta.get('fs_hz')
    numeric = [i for i, kind in enumerate(kinds) if kind == 'number']
    time_col = next((i for i in numeric if _is_time_name(columns[i])), None)
    if time_col is None and layout['header']:
        time_col = next((i for i in numeric if _is_time_name(layout['units'][i])), None)
    if time_col is None:  # a column rising by a steady step (a counter of 1s is an index)
        time_col = next((i for i in numeric if _is_time_axis(layout['head'][i])
                         and not _is_counter(layout['head'][i])), None)
    for i in numeric:  # (a sample counter is no vibration either, beside a time column too)
        if i != time_col and _is_counter(layout['head'][i]):
            kinds[i] = 'index'
    for i, kind in enumerate(kinds):
        if kind == 'index':
            notes.append(f'column {columns[i] or "(unnamed)"} is a sample index, not a time axis')
    data_cols = [i for i in numeric if i != time_col and kinds[i] == 'number']
    time_note = '' if time_col is None else f' ({columns[time_col]}: time)'
    if channel is None:
        if not data_cols:
            if time_col is not None and len(columns) == 1:
                raise InputFormatError(f'{path}: its one column ({columns[0]}) is a time axis '
                                       f'(by its name or its steady rise), not vibration samples')
            raise InputFormatError(f'{path}: no numeric sample column{time_note}; '
                                   f'{_text_cells(layout)}')
        index = data_cols[0]
    elif str(channel) in columns and columns.index(str(channel)) in data_cols:
        index = columns.index(str(channel))
    elif str(channel) in columns and kinds[columns.index(str(channel))] == 'text':
        raise InputFormatError(f'channel = {channel!r}: column of {path.name} with non-numeric '
                               f'cells ({_text_cells(layout, columns.index(str(channel)))}); '
                               f'sample columns: {", ".join(columns[i] for i in data_cols)}')
    else:
        raise InputFormatError(f'channel = {channel!r}: not a sample column of {path.name}; '
                               f'available columns: {", ".join(columns[i] for i in data_cols)}'
                               f'{time_note}')
    dropped = [columns[i] or '(unnamed)' for i, kind in enumerate(kinds) if kind == 'text']
    if dropped:
        notes.append(f'non-numeric column{"s" * (len(dropped) > 1)} {", ".join(dropped)} '
                     f'not read')
    use = [index] + ([time_col] if time_col is not None and fs is None else [])
    try:
        with open(path, encoding=layout['encoding'], newline=None) as handle:
            lines = itertools.islice(handle, layout['skip'], layout['stop'])
            if layout['decimal_comma']:
                lines = (line.replace(',', '.') for line in lines)
            with warnings.catch_warnings():  # (no data rows: said below, in one line)
                warnings.simplefilter('ignore', UserWarning)
                table = np.loadtxt(lines, delimiter=layout['delimiter'], comments='#',
                                   quotechar='"', usecols=use, ndmin=2, dtype=np.float64)
    except (OSError, UnicodeDecodeError) as error:  # (before ValueError: it is one)
        raise InputFormatError(f'{path}: not a readable CSV file ({error})') from None
    except ValueError:
        raise InputFormatError(_bad_line(path, layout, use)) from None
    if table.shape[0] < 2:
        raise InputFormatError(f'{path}: need at least two rows of samples')
    if len(use) > 1:
        unit_s = (_time_unit_s(columns[time_col]) or _time_unit_s(layout['units'][time_col])
                  or 1.0)
        fs, note, rows = _rate_from_times(table[:, 1], unit_s)
        notes += [note] if note else []
        table = table[rows]
    return Recording(signal=np.ascontiguousarray(table[:, 0]), fs_hz=fs,
                     shaft_hz=meta.get('shaft_hz'), load_n=meta.get('load_n'),
                     bearing=meta.get('bearing'), channel=columns[index],
                     source=source_with_notes(path, notes))


CSV_HEAD_BYTES = 1 << 16
CSV_INDEX_NAMES = ('', 'sample', 'samples', 'index', 'idx', 'sample_index', 'sample_no',
                   'unnamed: 0')


def _csv_layout(path):
    """
    Sniff a CSV file's layout from its first 64 kB and its last line.

    Return a dict: ``encoding`` (UTF-8, its BOM stripped, or Latin-1), ``delimiter`` (``,``
    ``;`` tab, or None for blanks), ``decimal_comma``, ``comments`` (the ``#`` lines),
    ``header``, ``columns`` (names, numbered past the header's), ``units`` (a units row's, or
    empty), ``kinds`` (``number``, ``text`` or ``index`` per column), ``head`` (the first
    rows' values per column), ``skip`` / ``stop`` (the lines of data, for ``islice``), ``text``
    (first non-numeric cell and line per column) and ``notes`` (what was assumed or dropped).
    """
    try:
        with open(path, 'rb') as handle:
            raw = handle.read(CSV_HEAD_BYTES)
            handle.seek(0, os.SEEK_END)
            size = handle.tell()
            handle.seek(max(0, size - 4096))
            tail = handle.read()
    except OSError as error:
        raise InputFormatError(f'{path}: not a readable CSV file ({error})') from None
    encoding = 'utf-8-sig'
    try:
        text = raw.decode(encoding) if size <= len(raw) else raw[:-4].decode(encoding)
    except UnicodeDecodeError:  # (a Windows export: Latin-1, e.g. "Time [\xb5s]")
        encoding = 'latin-1'
        text = raw.decode(encoding)
    lines = re.split(r'\r\n|\r|\n', text)
    whole = size <= len(raw)
    if not whole:
        lines = lines[:-1]  # (cut by the 64 kB read)
    notes = []
    comments = [line for line in lines if line.lstrip().startswith('#')]
    body = [(number, line) for number, line in enumerate(lines)
            if line.strip() and not line.lstrip().startswith('#')]
    if not body:
        raise InputFormatError(f'{path}: empty CSV file')
    ends_cut = not tail.endswith((b'\n', b'\r'))
    delimiter = _sniff_delimiter([line for _, line in body[:50]], ends_cut and whole)
    rows = [(number, _split(line, delimiter)) for number, line in body[:400]]
    header = None
    if not all(_is_number(cell) for cell in rows[0][1]):
        header = [name.strip().strip('"').strip() for name in rows[0][1]]
        rows = rows[1:]
    decimal_comma = False
    if delimiter == ',' and _one_column_of_decimal_commas(header, rows):
        decimal_comma = True  # (one column of "0,0133": not two columns)
    elif delimiter != ',' and any(re.fullmatch(r'\s*[-+]?\d*,\d+([eE][-+]?\d+)?\s*', cell)
                                  for _, cells in rows for cell in cells):
        decimal_comma = True
    if decimal_comma:
        notes.append('decimal commas read as points')
        rows = [(number, [cell.replace(',', '.') for cell in cells])
                for number, cells in rows] if delimiter != ',' else [
            (number, [','.join(cells).replace(',', '.')]) for number, cells in rows]
    units = []
    if header and rows and not any(_is_number(cell) for cell in rows[0][1]):
        units = [cell.strip().strip('"').strip() for cell in rows[0][1]]
        notes.append(f'units row {",".join(units)} under the header skipped')
        rows = rows[1:]
    skip = (rows[0][0] if rows else len(lines))
    stop = None
    width = len(header) if header else (len(rows[0][1]) if rows else 1)
    if ends_cut:
        last = re.split(rb'\r\n|\r|\n', tail)[-1].decode(encoding, 'replace')
        cells = _split(last.replace(',', '.') if decimal_comma else last, delimiter)
        if len(cells) < width or not all(_is_number(cell) for cell in cells[:width]):
            stop = _count_newlines(path, b'\n' if b'\n' in raw else b'\r')
            notes.append(f'cut last line {last.strip()[:40]!r} dropped')
            if whole and rows and rows[-1][0] == len(lines) - 1:
                rows = rows[:-1]
    count = max([width] + [len(cells) for _, cells in rows])
    columns = (header or []) + [str(i) for i in range(len(header or []), count)]
    units += [''] * (count - len(units))
    kinds, head, bad = [], [], {}
    for i in range(count):
        cells = [(number, cells[i] if i < len(cells) else '') for number, cells in rows]
        wrong = next(((n, c) for n, c in cells if c.strip() and not _is_number(c)), None)
        if wrong is not None:
            bad[i] = wrong
        name = columns[i].lower()
        kinds.append('text' if wrong is not None else 'index' if header and (
            name in CSV_INDEX_NAMES and (name or i == 0)) else 'number')
        head.append(np.array([float(c) if _is_number(c) else math.nan for _, c in cells]))
    return {'encoding': encoding, 'delimiter': delimiter, 'decimal_comma': decimal_comma,
            'comments': '\n'.join(comments), 'header': header, 'columns': columns,
            'units': units, 'kinds': kinds, 'head': head, 'skip': skip, 'stop': stop,
            'text': bad, 'notes': notes}


def _one_column_of_decimal_commas(header, rows):
    """
    Whether comma-split ``rows`` are one column of decimal-comma numbers ("0,0133").

    Every row is a whole number or splits once into a whole number and digits (a value such as
    "0" or "1,5e-3" among them). Under a header of one name that is enough; without a header
    the whole parts must be small and the fractions mostly three digits or more, which two
    columns of counts rarely are.
    """
    if not rows or (header and len(header) != 1):
        return False
    whole, fractions = re.compile(r'\s*[-+]?\d+\s*'), re.compile(r'\s*\d+([eE][-+]?\d+)?\s*')
    split = [cells for _, cells in rows if len(cells) == 2]
    if not split or any(len(cells) > 2 or not whole.fullmatch(cells[0])
                        or (len(cells) == 2 and not fractions.fullmatch(cells[1]))
                        for _, cells in rows):
        return False
    if header:
        return True
    return (all(abs(int(cells[0])) < 1000 for cells in split)
            and sum(len(cells[1].strip()) >= 3 for cells in split) >= 0.8 * len(split))


def _sniff_delimiter(lines, last_cut):
    """Return the field separator the lines share (tab, ``;``, ``,``; None: blanks)."""
    data = lines[1:-1] if last_cut else lines[1:]
    data = data or lines[:1]
    for candidate in ('\t', ';', ','):
        counts = {line.count(candidate) for line in data}
        if len(counts) == 1 and counts != {0}:
            return candidate
    counts = {len(line.split()) for line in data}
    return None if len(counts) == 1 and counts != {1} else ','


def _split(line, delimiter):
    """Split one line into cells (quotes as CSV has them; None: at blanks)."""
    import csv
    if delimiter is None:
        return line.split()
    return next(csv.reader([line], delimiter=delimiter), [''])


def _is_number(cell):
    """Whether a cell reads as a float (``nan`` and ``1e-3`` do, ``''`` does not)."""
    try:
        float(cell)
    except ValueError:
        return False
    return True


def _is_counter(values):
    """Whether the first rows of a column count 0, 1, 2... (a sample index, not seconds)."""
    values = values[np.isfinite(values)]
    return values.size > 8 and bool(np.all(np.diff(values) == 1.0)) and values[0] in (0.0, 1.0)


def _count_newlines(path, newline):
    """Count the line ends of a file in 16 MB blocks (to stop before a cut last line)."""
    count = 0
    with open(path, 'rb') as handle:
        for block in iter(lambda: handle.read(1 << 24), b''):
            count += block.count(newline)
    return count


def _text_cells(layout, only=None):
    """Say where the non-numeric cells are: ``'x' on line 3 of column b``."""
    found = [(i, cell) for i, cell in layout['text'].items() if only in (None, i)]
    return '; '.join(f'non-numeric cell {text!r} on line {number + 1} of column '
                     f'{layout["columns"][i] or "(unnamed)"}'
                     for i, (number, text) in found) or 'no numeric cells'


def _bad_line(path, layout, use):
    """Return one line naming the first row numpy could not read (empty or non-numeric cell)."""
    names = ', '.join(layout['columns'][i] or '(unnamed)' for i in use)
    with open(path, encoding=layout['encoding'], newline=None) as handle:
        for number, line in enumerate(handle):
            if number < layout['skip'] or not line.strip() or line.lstrip().startswith('#'):
                continue
            if layout['decimal_comma']:
                line = line.replace(',', '.')
            cells = _split(line.rstrip('\n'), layout['delimiter'])
            if layout['decimal_comma'] and layout['delimiter'] == ',':
                cells = ['.'.join(cells)]
            for i in use:
                cell = cells[i].strip() if i < len(cells) else None
                if cell is None or not _is_number(cell):
                    what = ('missing cell' if cell is None else 'empty cell' if not cell else
                            f'non-numeric cell {cell!r}')
                    return (f'{path}: line {number + 1}: {what} in column '
                            f'{layout["columns"][i] or "(unnamed)"}; columns read ({names}) '
                            f'must hold numbers in every row')
    return f'{path}: non-numeric CSV content in columns {names}'


TIME_UNITS_S = {'s': 1.0, 'sec': 1.0, 'secs': 1.0, 'second': 1.0, 'seconds': 1.0,
                'ms': 1e-3, 'msec': 1e-3, 'millisecond': 1e-3, 'milliseconds': 1e-3,
                'us': 1e-6, 'usec': 1e-6, '\u00b5s': 1e-6, '\u03bcs': 1e-6,
                'microsecond': 1e-6, 'microseconds': 1e-6,
                'ns': 1e-9, 'nsec': 1e-9, 'nanosecond': 1e-9, 'nanoseconds': 1e-9}


def _is_time_name(name):
    """Whether a CSV header names a time column (``t``, ``Time (s)``, ``time_msec``...)."""
    base = re.sub(r'[\(\[].*$', '', name).strip().lower()
    words = re.split(r'[^a-z0-9\u00b5\u03bc]+', name.lower())
    # (a unit names time alone ("ms") or after a time word ("t_us", "elapsed_sec"); inside
    # another name ("sensor_second") it does not)
    return (base in CSV_TIME_NAMES or base.startswith(('time', 'timestamp', 'zeit'))
            or (base in TIME_UNITS_S and base != 's')
            or (words[0] in ('t', 'elapsed') and len(words) > 1 and words[1] in TIME_UNITS_S))


def _time_unit_s(name):
    """Seconds per unit of a time column from its name or unit (``time_ms``, ``t [us]``)."""
    words = re.split(r'[^a-z0-9\u00b5\u03bc]+', name.lower())
    units = [TIME_UNITS_S[word] for word in words[1:] + words[:1] if word in TIME_UNITS_S]
    return units[0] if units else None


def _stamp_quantum(values):
    """Return the step the printed stamps were rounded to (10^-d, d decimals), or None."""
    for decimals in range(16):
        scaled = values * 10.0 ** decimals
        slack = 1e-3 + 4.0 * np.spacing(np.abs(scaled))  # (float parsing of the text)
        if np.all(np.abs(scaled - np.round(scaled)) <= slack):
            return 10.0 ** -decimals
    return None


def _rate_from_times(values, unit_s):
    """
    Return ``(fs_hz, note, rows)`` from a rising time column; ``(None, '', all)`` if it does not.

    The rate is the span's, (N - 1) / (t_last - t_first): stamps rounded when printed (%.6f s
    at 51.2 kHz steps by 19 or 20 us) would bias 1 / median(step) by up to the rounding. A
    hole (a step over 1.5 x the typical one, beyond the rounding) is never spliced: ``rows``
    (a slice) is the longest stretch without one, and the note says so. The note also says
    when the stamps scatter more than their rounding explains (jitter).
    """
    values = np.asarray(values, dtype=np.float64)
    every = slice(None)
    block = 1 << 16  # (in blocks: no N-long temporaries beside a big column)
    if values.size < 2 or not all(np.all(np.diff(values[start:start + block + 1]) > 0)
                                  for start in range(0, values.size - 1, block)):
        return None, '', every
    ends = np.concatenate([values[:4096], values[-4096:]])
    quantum = max(_stamp_quantum(values[:4096]) or 0.0, _stamp_quantum(values[-4096:]) or 0.0,
                  4.0 * float(np.max(np.spacing(np.abs(ends)))))
    typical = float(np.median(np.diff(values[:block + 1])))
    holes = _holes(values, typical, quantum, block)
    note = ''
    rows = every
    if holes.size:
        bounds = np.concatenate(([0], holes + 1, [values.size]))
        k = int(np.argmax(np.diff(bounds)))
        rows = slice(int(bounds[k]), int(bounds[k + 1]))
        widest = float(np.max(values[holes + 1] - values[holes])) * unit_s
        note = (f'time column has {holes.size} hole{"s" * (holes.size > 1)} (up to '
                f'{widest:.3g} s): the longest stretch without one read, samples '
                f'{rows.start}-{rows.stop - 1} of {values.size}')
        values = values[rows]
        if values.size < 2:
            return None, note, rows
    span = float(values[-1] - values[0])
    step = span / (values.size - 1)
    scatter = 0.0
    for start in range(0, values.size, block):
        part = values[start:start + block]
        line = values[0] + np.arange(start, start + part.size) * step
        scatter = max(scatter, float(np.max(np.abs(part - line))))
    if scatter > quantum * 1.001:
        note = '; '.join(filter(None, (note, (
            f'time stamps scatter up to {scatter / step:.3g} samples from uniform steps, more '
            f'than their {quantum * unit_s:.3g} s rounding: rate from the span'))))
    return 1.0 / (step * unit_s), note, rows


def _holes(values, typical, quantum, block, reach=8):
    """
    Return the indices after which the stamps jump ahead and stay ahead: holes, not jitter.

    A step over 1.5 x the typical one is a candidate; it is a hole when the median offset of
    the ``reach`` stamps after it, from the line through the ``reach`` before it, exceeds half
    a step and 5 x what the stamps' own jitter gives such a difference of medians (a jittering
    stamp comes back; after a hole every stamp is late).
    """
    steps = [start + np.flatnonzero(np.diff(values[start:start + block + 1])
                                    > 1.5 * typical + 2.0 * quantum)
             for start in range(0, values.size - 1, block)]
    candidates = np.concatenate(steps) if steps else np.zeros(0, dtype=int)
    if candidates.size == 0:
        return candidates
    # Each stamp's jitter (robust, from the first block's steps); a median of ``reach``
    # scatters by about 1.25 x that / sqrt(reach), a difference of two by sqrt(2) x more.
    jitter = robust_sd(np.diff(values[:block + 1]) - typical) / math.sqrt(2.0)
    limit = max(0.5 * typical, 5.0 * 1.25 * jitter * math.sqrt(2.0 / reach)) + 2.0 * quantum
    lags = np.arange(1, reach + 1)
    before = values[np.clip(candidates[:, None] - lags[None, :] + 1, 0, values.size - 1)]
    after = values[np.clip(candidates[:, None] + lags[None, :], 0, values.size - 1)]
    base = np.median(before + (lags[None, :] - 1) * typical, axis=1)  # (each moved to i)
    late = np.median(after - lags[None, :] * typical, axis=1) - base
    return candidates[late > limit]


def _is_time_axis(values):
    """Whether a column is a sampling time axis: rising by an almost constant step."""
    steps = np.diff(values)
    if steps.size < 8 or not np.all(steps > 0):
        return False
    return bool(np.percentile(np.abs(steps / np.median(steps) - 1.0), 99) < 0.01)


def _csv_metadata(text):
    """Parse ``# key = value`` comment lines (fs_hz, shaft_hz, load_n; bearing as JSON)."""
    meta = {}
    for line in text.splitlines():
        match = re.match(r'#\s*(fs_hz|shaft_hz|load_n)\s*[=:]\s*([-+0-9.eE]+)', line)
        if match:
            meta[match.group(1)] = float(match.group(2))
        match = re.match(r'#\s*bearing\s*[=:]\s*(\{.*\})\s*$', line)
        if match:
            meta['bearing'] = BearingGeometry.from_json(match.group(1))
    return meta
