"""
Read and write vibration recordings: .npz, .wav, .csv, CWRU-style MATLAB .mat, rosbag2 bags.

``read_input(path, channel=None, fs_hz=None) -> Recording``; ``write_recording(recording,
path)``. Bags are delegated to :mod:`bearing_health.bags` (imported only when needed). CWRU
files carry no sample rate, so it is taken from ``fs_hz``, or from the CWRU naming (``DE12`` /
``12k`` = 12 kHz, ``DE48`` / ``48k`` = 48 kHz; the normal baseline records are 48 kHz), and
the speed from an ``RPM`` variable or a leading ``1797_`` in the file name.
"""

import math
import os
from pathlib import Path
import re

from bearing_health.csv_input import read_csv
from bearing_health.errors import BearingHealthError, InputFormatError, ParameterError
from bearing_health.recording import (load_npz_recording, one_channel, one_number, Recording,
                                      signal_arrays, source_with_notes)
import numpy as np

CWRU_CHANNELS = ('DE', 'FE', 'BA')
# A name starting with a date (2024_03_15, 2024-03-15, 20240315) holds no rpm (CWRU: 1797_).
DATE_NAME = re.compile(r'^(19|20)\d\d([-_.]?)(0[1-9]|1[0-2])\2([0-2]\d|3[01])(?!\d)')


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
    rpm = float(match.group(1)) if match and not DATE_NAME.match(name) else None
    return fs, rpm


def _speed_from_name(recording, path):
    """Take the shaft speed from a CWRU-style name (``1797_...``) when the file has none."""
    _, rpm = _name_hints(path)
    if recording.shaft_hz is None and rpm is not None:
        recording.shaft_hz = rpm / 60.0
        recording.source = (f'{recording.source or path} (no speed stored: {rpm:g} rpm '
                            f'assumed from its name; give --rpm)')
    return recording


def read_input(path, channel=None, fs_hz=None, sensor_id=None):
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
    sensor_id : int, optional
        The sensor of a bag topic that carries several (:func:`bags.read_vibration_bag`).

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
    if sensor_id is not None and not _is_bag(path):
        raise ParameterError('sensor_id', sensor_id, f'only for a bag ({path.name} is a file '
                             'of one sensor)')
    if _is_bag(path):
        from bearing_health import bags
        recording = bags.read_vibration_bag(path, topic=channel, sensor_id=sensor_id)
    elif path.is_dir():
        raise InputFormatError(f'{path}: a folder but not a rosbag2 bag (no metadata.yaml, '
                               f'.mcap or .db3 inside)')
    else:
        suffix = path.suffix.lower()
        readers = {'.npz': _read_npz, '.wav': _read_wav, '.csv': read_csv, '.txt': read_csv,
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
    # (Only the .npz convention of arrays named DE/FE/BA, as ../shared/data/cwru holds them:
    # the data centre's .mat files come at 12 and 48 kHz under number names, 105.mat...)
    if path.suffix.lower() == '.npz':
        with np.load(path, allow_pickle=False) as archive:
            if any(name in archive.files for name in CWRU_CHANNELS):
                return 48000.0, 'its CWRU channel names (the drive-end default)'
    return None, ''


def _stored_rpm(data, names, record=None):
    """
    Return the shaft speed (rpm) stored as ``rpm``, ``shaft_rpm`` or ``<record>RPM``, or None.

    ``record`` (X098 for X098_DE_time) when the file holds several records: only that record's
    speed, as another record's is not it. An unreadable value counts as absent.
    """
    def is_speed(name):
        cwru = re.match(r'^(X?\d+)RPM$', name, re.IGNORECASE)
        if record is not None:
            return bool(cwru) and cwru.group(1).upper() == record.upper()
        return bool(cwru) or name.lower() in ('rpm', 'shaft_rpm')
    keys = [k for k in names if is_speed(k)]
    return _rpm_value(data[keys[0]]) if keys else None


def _rpm_value(value):
    """Return a stored shaft speed (rpm), or None when it is not one positive number."""
    rpm = one_number(value)
    return rpm if rpm is not None and rpm > 0 and math.isfinite(rpm) else None


def _read_npz(path, channel):
    import zipfile
    import zlib
    try:
        archive = np.load(path, allow_pickle=False)
    except (OSError, ValueError, EOFError, zipfile.BadZipFile):
        return load_npz_recording(path, channel=channel)  # (it says what is wrong)
    with archive:
        try:
            return _speed_from_name(_read_npz_archive(path, archive, channel), path)
        except BearingHealthError:
            raise
        except (ValueError, TypeError, OSError, EOFError, zipfile.BadZipFile,
                zlib.error) as error:  # (an object array, a corrupt member)
            raise InputFormatError(f'{path}: unreadable .npz content ({error})') from None


def _read_npz_archive(path, archive, channel):
    """Read the channel of an open archive: CWRU keys and other rate names as .mat has them."""
    names = archive.files
    key = channel
    if channel not in names if channel is not None else not any(
            name in names for name in ('signal',) + CWRU_CHANNELS):
        key = _channel_key(names, channel, path)  # (DE: X238_DE_time; fe: FE)
        if key is None:
            raise InputFormatError(f'channel = {channel!r}: not in {path.name}; available '
                                   f'channels: {", ".join(signal_arrays(archive)) or "none"}')
    recording = load_npz_recording(path, channel=key)  # (size-1 metadata of any shape too)
    if recording.fs_hz is None:
        recording.fs_hz = _stored_rate(archive, path)
    if recording.shaft_hz is None:  # (as a .mat stores it: rpm, X097RPM)
        records = {m.group(1) for m in map(CWRU_KEY.match, names) if m}
        match = CWRU_KEY.match(key or '')
        rpm = None
        if len(records) <= 1 or match:  # (several records and a key of none: no speed)
            rpm = _stored_rpm(archive, names, match.group(1) if len(records) > 1 else None)
        recording.shaft_hz = None if rpm is None else rpm / 60.0
    return recording


def _read_wav(path, channel):
    import io
    import struct
    import warnings
    from scipy.io import wavfile
    _check_wav_header(path)
    notes = []
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter('always', wavfile.WavFileWarning)
            try:
                rate, data = wavfile.read(path)
            except ValueError as error:
                # A multi-channel file cut mid-frame: scipy cannot reshape the last part frame.
                whole = _wav_whole_frames(path.read_bytes()) if 'reshape' in str(error) else None
                if whole is None:
                    raise
                rate, data = wavfile.read(io.BytesIO(whole))
                notes.append('cut inside its last frame: the whole frames kept')
    except (ValueError, OSError, EOFError) as error:
        raise InputFormatError(f'{path}: not a readable WAV file ({error})') from None
    except struct.error:
        raise InputFormatError(f'{path}: WAV file cut inside its header (no whole fmt/data '
                               f'chunk header): not readable') from None
    except UnboundLocalError:  # (scipy: no fmt chunk within the RIFF size the header gives)
        raise InputFormatError(f'{path}: WAV header holds no fmt chunk within its RIFF size '
                               f'(a recording never finalised?): not readable') from None
    notes += [f'WAV: {warning.message}' for warning in caught[:1]]  # e.g. cut short: said
    data = np.asarray(data)
    count = data.shape[1] if data.ndim == 2 else 1
    index = 0 if channel is None else _int_channel(channel, count, path)
    if data.ndim == 2:
        data = data[:, index]
        if channel is None:
            notes.append(f'channel {index} of {count} used; --channel chooses')
    if data.dtype == np.uint8:  # 8-bit WAV is unsigned, 128 = zero
        data = (data.astype(np.float64) - 128.0) / 128.0
    elif data.dtype.kind in 'iu':
        info = np.iinfo(data.dtype)
        data = data.astype(np.float64) / max(abs(info.min), info.max)
    return Recording(signal=data.astype(np.float64), fs_hz=float(rate),
                     channel=f'{index} of {count}' if count > 1 else 'wav',
                     source=source_with_notes(path, notes))


def _check_wav_header(path):
    """Raise one clear line for a RIFF header scipy would fail on with a traceback."""
    with open(path, 'rb') as handle:
        head = handle.read(12)
    if len(head) == 12 and head[:4] == b'RIFF' and head[8:12] == b'WAVE' and (
            int.from_bytes(head[4:8], 'little') < 4):
        raise InputFormatError(f'{path}: WAV header gives a RIFF size of '
                               f'{int.from_bytes(head[4:8], "little")} bytes (a recording never '
                               f'finalised?): not readable; rewrite its header')


def _wav_whole_frames(raw):
    """Return a RIFF WAV's bytes cut to whole frames of its data chunk, or None."""
    offset, align = 12, None
    while offset + 8 <= len(raw) and raw[:4] == b'RIFF':
        name, size = raw[offset:offset + 4], int.from_bytes(raw[offset + 4:offset + 8], 'little')
        if name == b'fmt ' and offset + 22 <= len(raw):
            align = int.from_bytes(raw[offset + 20:offset + 22], 'little')
        if name == b'data':
            if not align:
                return None
            start = offset + 8
            return raw[:start + (len(raw) - start) // align * align]
        offset += 8 + size + size % 2
    return None


def _int_channel(channel, count, path):
    try:
        index = int(channel)
    except (TypeError, ValueError):
        raise InputFormatError(f'channel = {channel!r}: {path.name} has channels 0..{count - 1}'
                               ) from None
    if not 0 <= index < count:
        raise InputFormatError(f'channel = {channel!r}: {path.name} has channels 0..{count - 1}')
    return index


def _read_mat(path, channel):
    from scipy.io import loadmat
    from scipy.io.matlab import MatReadError
    with open(path, 'rb') as handle:
        head = handle.read(520)
    if head.startswith(b'MATLAB 7.3') or head[512:516] == b'\x89HDF':
        raise InputFormatError(f'{path}: a MATLAB v7.3 (HDF5) file, not readable here; save it '
                               f"in MATLAB with save(name, ..., '-v7')")
    try:
        data = loadmat(path)
    except (ValueError, OSError, NotImplementedError, MatReadError) as error:
        raise InputFormatError(f'{path}: not a readable MATLAB file ({error})') from None
    names = [k for k in data if not k.startswith('__')]
    key = _channel_key(names, channel, path)
    if key is None:
        series = [k for k in names if np.asarray(data[k]).size > 1]
        raise InputFormatError(f'channel = {channel or "DE"!r}: not in {path.name}; available: '
                               f'{", ".join(series) or "none"}')
    notes = []
    records = sorted({match.group(1) for match in map(CWRU_KEY.match, names) if match})
    record = CWRU_KEY.match(key).group(1) if CWRU_KEY.match(key) else None
    if len(records) > 1:
        notes.append(f'records {", ".join(records)} in the file: {record} used; --channel '
                     f'{records[-1 if record == records[0] else 0]}_DE_time chooses')
    rpm = _stored_rpm(data, names, record if len(records) > 1 else None)
    fs_hint, _ = _name_hints(path)
    recording = Recording(signal=one_channel(data[key], f'{path.name}: {key}'),
                          fs_hz=_stored_rate(data, path) or fs_hint,
                          shaft_hz=None if rpm is None else rpm / 60.0, channel=key,
                          source=source_with_notes(path, notes))
    return _speed_from_name(recording, path)


# CWRU variable names: X097_DE_time, X238_FE_time... (record, then channel).
CWRU_KEY = re.compile(r'^(X?\d+)_(DE|FE|BA)_time$', re.IGNORECASE)
FS_NAMES = ('fs_hz', 'fs', 'sample_rate', 'sample_rate_hz', 'sampling_rate',
            'sampling_rate_hz', 'samplerate')


def _channel_key(names, channel, path):
    """
    Return the stored name that holds ``channel``, or None.

    The name itself, case-insensitively, or CWRU's ``X238_DE_time`` for ``DE``; without a
    channel, the drive end. Of several records (``X098_*``, ``X099_*``) the one whose number
    the file name holds is taken first (CWRU's ``99.mat`` also holds ``X098_*``).
    """
    wanted = str(channel if channel is not None else 'DE').upper()
    exact = [k for k in names if k.upper() == wanted]
    if exact:
        return exact[0]
    keys = [k for k in names if CWRU_KEY.match(k) and CWRU_KEY.match(k).group(2).upper() == wanted]
    digits = re.findall(r'\d+', path.stem)
    own = [k for k in keys if digits and int(CWRU_KEY.match(k).group(1).lstrip('Xx')) ==
           int(digits[0])]
    return (own or keys or [None])[0]


def _stored_rate(data, path):
    """Return a rate stored as `fs_hz`, `fs`, `Fs`, `sample_rate`... (size 1), or None."""
    for key in data:
        if str(key).lower() in FS_NAMES:
            rate = one_number(data[key])
            if rate is None or not (rate > 0 and math.isfinite(rate)):
                raise InputFormatError(f'{path}: {key} = {data[key]!r}: the sample rate must be '
                                       f'one positive number')
            return rate
    return None


RECORDING_SUFFIXES = ('.npz', '.wav', '.csv')


def check_output_path(path):
    """
    Raise unless :func:`write_recording` can write ``path``; return it as a ``Path``.

    The folder that will hold the file must exist; a bag (a name without a file suffix) must
    not exist yet.
    Call it before long work (a simulation) so that a bad ``--out`` fails at once.
    """
    path = Path(path)
    if not path.parent.is_dir():
        raise InputFormatError(f'--out {path}: folder {path.parent} does not exist')
    if not os.access(path.parent, os.W_OK):
        raise InputFormatError(f'--out {path}: folder {path.parent} is not writable')
    suffix = path.suffix.lower()
    if suffix not in RECORDING_SUFFIXES and re.fullmatch(r'\.[a-z][a-z0-9]{0,4}', suffix):
        # (a file's suffix such as .txt or .mat would have named a bag folder y.txt)
        raise ParameterError('out', str(path), f'{suffix} is no output format: use '
                             f'{", ".join(RECORDING_SUFFIXES)}, or a name without a suffix '
                             'for a bag folder')
    if suffix not in RECORDING_SUFFIXES and path.exists():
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
