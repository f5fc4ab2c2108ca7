"""
A vibration recording with its operating point and (for simulations) its ground truth.

This is what flows between the simulator, the file readers, the bag reader and the estimator,
and what ``bearing-health simulate --out x.npz`` writes, so that ``bearing-health estimate x.npz``
needs no extra flags.
"""

from dataclasses import dataclass, field
import json
from pathlib import Path
import zipfile
import zlib

from bearing_health.bearing import BearingGeometry
from bearing_health.defect import OuterRaceDefect
from bearing_health.errors import BearingHealthError, InputFormatError
import numpy as np

NPZ_FORMAT_VERSION = 1


@dataclass
class Recording:
    """
    One channel of vibration and what is known about how it was taken.

    Attributes
    ----------
    signal : numpy.ndarray
        Samples, 1-D float (acceleration, m/s^2 for simulations; g for CWRU files).
    fs_hz : float
        Sample rate, hertz.
    shaft_hz : float or None
        Shaft speed, hertz, when known.
    load_n : float or None
        Radial load, newtons, when known.
    bearing : BearingGeometry or None
        The monitored bearing, when known.
    defect : OuterRaceDefect or None
        The true defect (simulations only).
    truth : dict
        Ground-truth arrays of a simulation (``entry_times_s``, ``exit_times_s``,
        ``entry_angles_rad``, ``exit_angles_rad``, ``element_index``...), empty otherwise.
    start_time_s : float
        Time of the first sample, seconds.
    channel : str
        Channel / sensor name.
    source : str
        Where the samples came from (file path, simulator, topic).
    units : str or None
        Units of ``signal`` when known (``'m/s^2'``, ``'g'``, ``'other'``: the chunk
        convention's); None: as recorded, not said (most files).

    """

    signal: np.ndarray
    fs_hz: float
    shaft_hz: float = None
    load_n: float = None
    bearing: BearingGeometry = None
    defect: OuterRaceDefect = None
    truth: dict = field(default_factory=dict)
    start_time_s: float = 0.0
    channel: str = 'vibration'
    source: str = ''
    units: str = None

    @property
    def duration_s(self):
        """Length of the recording, seconds."""
        return len(self.signal) / self.fs_hz

    def save_npz(self, path):
        """Write the recording as ``.npz`` (signal as float32, metadata as JSON strings)."""
        arrays = {
            'signal': np.asarray(self.signal, dtype=np.float32),
            'fs_hz': np.float64(self.fs_hz),
            'start_time_s': np.float64(self.start_time_s),
            'format_version': np.int64(NPZ_FORMAT_VERSION),
            'channel': np.str_(self.channel),
            'source': np.str_(self.source),
        }
        if self.units is not None:
            arrays['units'] = np.str_(self.units)
        if self.shaft_hz is not None:
            arrays['shaft_hz'] = np.float64(self.shaft_hz)
        if self.load_n is not None:
            arrays['load_n'] = np.float64(self.load_n)
        if self.bearing is not None:
            arrays['bearing_json'] = np.str_(json.dumps(self.bearing.to_dict()))
        if self.defect is not None:
            arrays['defect_json'] = np.str_(json.dumps(self.defect.to_dict()))
        for key, value in self.truth.items():
            arrays[f'truth_{key}'] = np.asarray(value)
        np.savez_compressed(path, **arrays)


UNIT_NAMES = {'m/s^2': 'm/s^2', 'm/s2': 'm/s^2', 'm/s/s': 'm/s^2', 'g': 'g'}


def _units(archive, names, simulated):
    """
    Return the stored units as the chunk convention names them, or None when not said.

    A stored name that is not one (``'G'`` is ``'g'``) is ``'other'``; a simulation saved
    before units were stored is in m/s^2 (the simulator's).
    """
    if 'units' not in names:
        return 'm/s^2' if simulated else None
    flat = np.asarray(archive['units']).reshape(-1)
    text = str(flat[0]).strip().lower() if flat.size == 1 else ''
    return UNIT_NAMES.get(text, 'other')


def one_number(value):
    """Return a stored value of size 1 (any shape) as a float (NaN kept), else None."""
    flat = np.asarray(value).reshape(-1)
    if flat.size != 1:
        return None
    try:
        return float(flat[0])
    except (TypeError, ValueError):
        return None


def _scalar(archive, key, path):
    if key not in archive.files:
        return None
    number = one_number(archive[key])
    if number is None:
        raise InputFormatError(f'{path}: {key} = {archive[key]!r}: must be one number')
    return number


def one_channel(array, where):
    """
    Return ``array`` as a 1-D float64 signal; raise if it holds more than one channel.

    ``(N,)``, ``(N, 1)`` and ``(1, N)`` are one channel; ``(N, 2)`` is two, and flattening it
    would interleave them into a signal at twice the rate, so it is refused.
    """
    array = np.asarray(array)
    if sum(size > 1 for size in array.shape) > 1:
        raise InputFormatError(f'{where}: array of shape {array.shape} holds several channels; '
                               'one channel (N or N x 1 samples) expected')
    try:
        return array.astype(np.float64).reshape(-1)
    except (TypeError, ValueError):
        raise InputFormatError(f'{where}: not numeric samples (dtype {array.dtype})') from None


def load_npz_recording(path, channel=None):
    """
    Read an ``.npz`` written by :meth:`Recording.save_npz`, or one with named channel arrays.

    Archives without ``signal`` (e.g. the CWRU files' ``DE``/``FE``/``BA``) need ``channel``;
    without it the first of ``DE``, ``FE``, ``BA`` (then any 1-D array) is used.
    """
    path = Path(path)
    try:
        archive = np.load(path, allow_pickle=False)
    except (OSError, ValueError, EOFError, zipfile.BadZipFile) as error:
        # An empty file raises EOFError, a truncated archive BadZipFile: both are bad input.
        raise InputFormatError(f'{path}: not a readable .npz archive ({error})') from None
    with archive:
        try:
            names = archive.files
            if channel is None:
                channel = 'signal' if 'signal' in names else next(
                    (name for name in ('DE', 'FE', 'BA') if name in names), None)
            if channel is None or channel not in names:
                raise InputFormatError(f'channel = {channel!r}: not in {path.name}; available '
                                       f'channels: {", ".join(signal_arrays(archive)) or "none"}')
            signal = one_channel(archive[channel], f'{path.name}: {channel}')
            bearing = defect = None
            if 'bearing_json' in names:
                bearing = BearingGeometry.from_dict(json.loads(str(archive['bearing_json'])))
            if 'defect_json' in names:
                defect = OuterRaceDefect(**json.loads(str(archive['defect_json'])))
            truth = {name[len('truth_'):]: archive[name] for name in names
                     if name.startswith('truth_')}
            return Recording(
                signal=signal,
                fs_hz=_scalar(archive, 'fs_hz', path),
                shaft_hz=_scalar(archive, 'shaft_hz', path),
                load_n=_scalar(archive, 'load_n', path),
                bearing=bearing, defect=defect, truth=truth,
                start_time_s=_scalar(archive, 'start_time_s', path) or 0.0,
                channel=str(archive['channel']) if 'channel' in names else channel,
                source=str(path), units=_units(archive, names, truth or defect is not None))
        except BearingHealthError:
            raise
        except (ValueError, TypeError, KeyError, OSError, EOFError, zipfile.BadZipFile,
                zlib.error) as error:
            # Object arrays (pickle refused), a non-numeric fs_hz, bad JSON, a corrupt member.
            raise InputFormatError(f'{path}: unreadable .npz content ({error})') from None


def source_with_notes(path, notes):
    """Return the source text: the path and, in brackets, what the reader assumed or dropped."""
    return f'{path} ({"; ".join(notes)})' if notes else str(path)


def signal_arrays(archive):
    """Return the names of an .npz archive's arrays that can be a channel (numeric, not 1 long)."""
    # (the simulator's truth_* arrays are its ground truth, no vibration)
    return [name for name in archive.files if archive[name].dtype.kind in 'fiu'
            and archive[name].size > 1 and not name.startswith('truth_')]
