"""
Read and write vibration recordings: .npz, .wav, .csv, CWRU-style MATLAB .mat, rosbag2 bags.

``read_input(path, channel=None, fs_hz=None) -> Recording``; ``write_recording(recording,
path)``. Bags are delegated to :mod:`bearing_health.bags` (imported only when needed). CWRU
files carry no sample rate, so it is taken from ``fs_hz``, or from the CWRU naming (``DE12`` /
``12k`` = 12 kHz, ``DE48`` / ``48k`` = 48 kHz; the normal baseline records are 48 kHz), and
the speed from an ``RPM`` variable or a leading ``1797_`` in the file name.
"""

import csv
import math
import os
from pathlib import Path
import re

from bearing_health.bearing import BearingGeometry
from bearing_health.errors import InputFormatError, ParameterError
from bearing_health.recording import load_npz_recording, one_channel, Recording
import numpy as np

CWRU_CHANNELS = ('DE', 'FE', 'BA')
CSV_TIME_NAMES = ('t', 'time', 'time_s', 'seconds')


def _is_bag(path):
    if path.is_dir():
        return (path / 'metadata.yaml').exists() or any(path.glob('*.mcap')) or any(
            path.glob('*.db3'))
    return path.suffix.lower() in ('.mcap', '.db3')


def _name_hints(path):
    name = path.name
    fs = None
    if re.search(r'(DE|FE|BA)12|12k', name, re.IGNORECASE):
        fs = 12000.0
    elif re.search(r'(DE|FE|BA)48|48k', name, re.IGNORECASE):
        fs = 48000.0
    match = re.match(r'^(\d{3,4})_', name)
    rpm = float(match.group(1)) if match else None
    return fs, rpm


def read_input(path, channel=None, fs_hz=None):
    """
    Read one vibration channel from a file or bag; return a :class:`Recording`.

    Parameters
    ----------
    path : str or Path
        ``.npz`` (simulator output or named channel arrays such as CWRU's ``DE``/``FE``/``BA``),
        ``.wav``, ``.csv`` (one column of samples, or a time column plus channels with a
        header), ``.mat`` (CWRU: ``X097_DE_time``...; ``RPM``), or a rosbag2 bag (directory,
        ``.mcap`` or ``.db3``).
    channel : str, optional
        Channel to read (``DE``, ``FE``, ``BA`` for CWRU files, a column name for CSV, a channel
        index for multi-channel WAV, a topic for bags).
    fs_hz : float, optional
        Sample rate, hertz; overrides the file's.

    Raises
    ------
    InputFormatError
        Missing file, unknown format, missing channel or unreadable content.

    """
    path = Path(path)
    if not path.exists():
        raise InputFormatError(f'{path}: no such file or directory')
    if fs_hz is not None and not (float(fs_hz) > 0 and math.isfinite(float(fs_hz))):
        raise ParameterError('fs_hz', fs_hz, 'must be a positive number')
    if _is_bag(path):
        from bearing_health import bags
        recording = bags.read_vibration_bag(path, topic=channel)
    elif path.is_dir():
        raise InputFormatError(f'{path}: a folder but not a rosbag2 bag (no metadata.yaml, '
                               f'.mcap or .db3 inside)')
    else:
        suffix = path.suffix.lower()
        readers = {'.npz': _read_npz, '.wav': _read_wav, '.csv': _read_csv, '.txt': _read_csv,
                   '.mat': _read_mat}
        if suffix not in readers:
            raise InputFormatError(f'{path}: unknown input format {suffix or "(none)"!r}; '
                                   f'use .npz, .wav, .csv, .mat or a rosbag2 bag')
        recording = readers[suffix](path, channel)
    if fs_hz is not None:
        recording.fs_hz = float(fs_hz)
    if recording.fs_hz is None:
        recording.fs_hz, origin = _assumed_fs(path)
        if recording.fs_hz is not None:  # (said: a wrong rate moves every line)
            recording.source = (f'{recording.source or path} (no fs_hz stored: '
                                f'{recording.fs_hz:g} Hz assumed from {origin}; give --fs)')
    if recording.fs_hz is None:
        raise InputFormatError(f'{path}: the file holds no sample rate: give it (--fs, or the '
                               f'node parameter input_fs_hz)')
    if not (float(recording.fs_hz) > 0 and math.isfinite(float(recording.fs_hz))):
        raise InputFormatError(f'{path}: fs_hz = {recording.fs_hz!r} in the file: must be a '
                               f'positive number (override it with --fs)')
    return recording


def _assumed_fs(path):
    """Return ``(fs_hz, origin)`` a file without a stored rate implies, or ``(None, '')``."""
    hint, _ = _name_hints(path)
    if hint is not None:
        return hint, 'its name'
    if path.suffix.lower() == '.npz':
        with np.load(path, allow_pickle=False) as archive:
            if any(name in archive.files for name in CWRU_CHANNELS):
                return 48000.0, 'its CWRU channel names (the drive-end default)'
    return None, ''


def _rpm_value(value):
    """Return a stored shaft speed (rpm), or None when it is not one positive number."""
    flat = np.asarray(value).reshape(-1)
    try:
        rpm = float(flat[0]) if flat.size == 1 else math.nan
    except (TypeError, ValueError):
        rpm = math.nan
    return rpm if rpm > 0 and math.isfinite(rpm) else None


def _read_npz(path, channel):
    recording = load_npz_recording(path, channel=channel)
    _, rpm = _name_hints(path)
    if recording.shaft_hz is None and rpm is not None:
        recording.shaft_hz = rpm / 60.0
    return recording


def _read_wav(path, channel):
    import warnings
    from scipy.io import wavfile
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter('always', wavfile.WavFileWarning)
            rate, data = wavfile.read(path)
    except (ValueError, OSError) as error:
        raise InputFormatError(f'{path}: not a readable WAV file ({error})') from None
    source = str(path)
    if caught:  # e.g. a file cut short: what was read is kept, and said
        source += f' (WAV: {caught[0].message})'
    data = np.asarray(data)
    count = data.shape[1] if data.ndim == 2 else 1
    index = 0 if channel is None else _int_channel(channel, count, path)
    if data.ndim == 2:
        data = data[:, index]
    if data.dtype.kind in 'iu':
        info = np.iinfo(data.dtype)
        data = data.astype(np.float64) / max(abs(info.min), info.max)
    return Recording(signal=data.astype(np.float64), fs_hz=float(rate),
                     channel=f'{index} of {count}' if count > 1 else 'wav', source=source)


def _int_channel(channel, count, path):
    try:
        index = int(channel)
    except (TypeError, ValueError):
        raise InputFormatError(f'channel = {channel!r}: {path.name} has channels 0..{count - 1}'
                               ) from None
    if not 0 <= index < count:
        raise InputFormatError(f'channel = {channel!r}: {path.name} has channels 0..{count - 1}')
    return index


def _read_csv(path, channel):
    try:
        with open(path, newline='') as handle:
            sample = handle.read(4096)
            handle.seek(0)
            rows = list(csv.reader(handle))
    except (OSError, UnicodeDecodeError) as error:
        raise InputFormatError(f'{path}: not a readable CSV file ({error})') from None
    rows = [row for row in rows if row and not row[0].startswith('#')]
    if not rows:
        raise InputFormatError(f'{path}: empty CSV file')
    header = None
    try:
        [float(v) for v in rows[0]]
    except ValueError:
        header = [name.strip() for name in rows[0]]
        rows = rows[1:]
    try:
        table = np.array([[float(v) for v in row] for row in rows], dtype=np.float64)
    except ValueError as error:
        raise InputFormatError(f'{path}: non-numeric CSV content ({error})') from None
    if table.ndim != 2 or table.shape[0] < 2:
        raise InputFormatError(f'{path}: need at least two rows of samples')
    meta = _csv_metadata(sample)
    fs = meta.get('fs_hz')
    columns = header or [str(i) for i in range(table.shape[1])]
    time_col = next((i for i, name in enumerate(columns) if _is_time_name(name)), None)
    if time_col is None:
        time_col = next((i for i in range(table.shape[1]) if _is_time_axis(table[:, i])), None)
    if time_col is not None:
        t = table[:, time_col] * _time_unit_s(columns[time_col])
        dt = np.diff(t)
        if np.all(dt > 0):
            fs = fs or 1.0 / float(np.median(dt))
    data_cols = [i for i in range(table.shape[1]) if i != time_col]
    if not data_cols:
        raise InputFormatError(f'{path}: its one column ({columns[0]}) is a time axis (by its '
                               f'name or its steady rise), not vibration samples')
    if channel is None:
        index = data_cols[0]
    elif str(channel) in columns and columns.index(str(channel)) in data_cols:
        index = columns.index(str(channel))
    else:
        raise InputFormatError(f'channel = {channel!r}: not a sample column of {path.name}; '
                               f'available columns: {", ".join(columns[i] for i in data_cols)}'
                               f'{"" if time_col is None else f" ({columns[time_col]}: time)"}')
    return Recording(signal=table[:, index].copy(), fs_hz=fs, shaft_hz=meta.get('shaft_hz'),
                     load_n=meta.get('load_n'), bearing=meta.get('bearing'),
                     channel=columns[index], source=str(path))


def _is_time_name(name):
    """Whether a CSV header names a time column (``t``, ``Time (s)``, ``timestamp``...)."""
    base = re.sub(r'[\(\[].*$', '', name).strip().lower()
    return base in CSV_TIME_NAMES or base.startswith(('time', 'timestamp'))


def _time_unit_s(name):
    """Seconds per unit of a time column from its name (``time_ms``, ``t [us]``; else s)."""
    match = re.search(r'(?:^|[_\s\(\[])(ms|us|\u00b5s|ns)(?:$|[\s\)\]])', name.lower())
    return {'ms': 1e-3, 'us': 1e-6, '\u00b5s': 1e-6, 'ns': 1e-9}[match.group(1)] if match else 1.0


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


def _read_mat(path, channel):
    from scipy.io import loadmat
    from scipy.io.matlab import MatReadError
    try:
        data = loadmat(path)
    except (ValueError, OSError, NotImplementedError, MatReadError) as error:
        raise InputFormatError(f'{path}: not a readable MATLAB file ({error})') from None
    names = [k for k in data if not k.startswith('__')]
    wanted = (channel or 'DE').upper()
    key = next((k for k in names if k.upper().endswith(f'_{wanted}_TIME')), None)
    if key is None and channel is not None and channel in names:
        key = channel
    if key is None:
        series = [k for k in names if np.asarray(data[k]).size > 1]
        raise InputFormatError(f'channel = {channel or "DE"!r}: not in {path.name}; available: '
                               f'{", ".join(series) or "none"}')
    rpm_key = next((k for k in names if k.upper().endswith('RPM')), None)
    shaft_hz = None
    rpm = _rpm_value(data[rpm_key]) if rpm_key is not None else None  # (unreadable: as absent)
    if rpm is not None:
        shaft_hz = rpm / 60.0
    fs_hint, rpm = _name_hints(path)
    if shaft_hz is None and rpm is not None:
        shaft_hz = rpm / 60.0
    return Recording(signal=one_channel(data[key], f'{path.name}: {key}'),
                     fs_hz=fs_hint, shaft_hz=shaft_hz, channel=key, source=str(path))


RECORDING_SUFFIXES = ('.npz', '.wav', '.csv')


def check_output_path(path):
    """
    Raise unless :func:`write_recording` can write ``path``; return it as a ``Path``.

    The folder that will hold the file must exist; a bag (any other suffix) must not exist yet.
    Call it before long work (a simulation) so that a bad ``--out`` fails at once.
    """
    path = Path(path)
    if not path.parent.is_dir():
        raise InputFormatError(f'--out {path}: folder {path.parent} does not exist')
    if not os.access(path.parent, os.W_OK):
        raise InputFormatError(f'--out {path}: folder {path.parent} is not writable')
    if path.suffix.lower() not in RECORDING_SUFFIXES and path.exists():
        raise ParameterError('out', str(path), 'must not exist yet (rosbag2 creates the folder)')
    if path.suffix.lower() in RECORDING_SUFFIXES and path.is_dir():
        raise InputFormatError(f'--out {path}: is a folder, not a file')
    return path


def write_recording(recording, path):
    """
    Write ``recording`` to ``.npz`` (full metadata), ``.wav`` (float32), ``.csv`` or a bag.

    CSV files get ``# fs_hz = ...`` (and speed, load, the bearing as JSON) comment lines and a
    ``time_s,signal`` header; WAV keeps only the rate. Any other name is written as a rosbag2
    bag (the bearing in its custom data).
    """
    path = check_output_path(path)
    suffix = path.suffix.lower()
    if suffix == '.npz':
        recording.save_npz(path)
    elif suffix == '.wav':
        from scipy.io import wavfile
        rate = int(round(recording.fs_hz))
        if abs(rate - recording.fs_hz) > 1e-6:
            raise ParameterError('fs_hz', recording.fs_hz, 'WAV needs a whole-number rate')
        wavfile.write(path, rate, np.asarray(recording.signal, dtype=np.float32))
    elif suffix == '.csv':
        with open(path, 'w', newline='') as handle:
            handle.write(f'# fs_hz = {recording.fs_hz!r}\n')
            if recording.shaft_hz is not None:
                handle.write(f'# shaft_hz = {recording.shaft_hz!r}\n')
            if recording.load_n is not None:
                handle.write(f'# load_n = {recording.load_n!r}\n')
            if recording.bearing is not None:  # (a roller read as a 6205 had come back OK)
                handle.write(f'# bearing = {recording.bearing.to_json()}\n')
            handle.write('time_s,signal\n')
            t = recording.start_time_s + np.arange(len(recording.signal)) / recording.fs_hz
            np.savetxt(handle, np.column_stack([t, recording.signal]), delimiter=',',
                       fmt='%.9g')
    else:
        from bearing_health import bags
        bags.write_vibration_bag(recording, path)
    return path
