"""
Which exit an entry keeps time with: the exit of its own element, or of the next element.

Physics.md A4: slip is a random angular jitter of each rolling element (the cage pockets let
each element lead or lag by 1-2 % of a spacing; Sawalhi & Randall 2008, Randall & Antoni
2011). An element's entry and its own exit carry the same jitter, so averaged over passes
aligned on that exit the entry's transient adds up coherently. Before the exit of element k
the last entry is the entry of element k itself when the spall is shorter than one element
spacing, but the entry of element k + 1 when it is longer (physics.md D): that entry keeps
time with the NEXT exit, one period later, and aligned on exit k it is smeared by the
relative jitter of two elements (several samples). Comparing the coherent energy of the
window before the exits in the two alignments (with the previous exit's and the one after
the next's as controls: content that keeps every element's time alike) tells the two cases
apart, from timing that the aliased gap alone cannot give (without slip the alignments are
alike: undetermined).
"""

import math
from typing import NamedTuple

from bearing_health.signal import advanced_segment_spectra
import numpy as np
from scipy import fft as sp_fft

# The entry window's coherence aligned on the next exit over that on its own exit (dB) that says
# the entry is the next element's: never reached by 928 simulated shorter spalls.
LONGER_DB = 1.5
# The least coherence of the next exit's alignment for that (x 1 / passes, noise alone's).
MIN_COHERENCE = 4.0
# The exits the window is aligned on, counted from its own (-1: the previous element's).
ALIGNMENTS = (-1, 0, 1, 2)


class EntryAlignment(NamedTuple):
    """
    Coherence of the entry window aligned on the own exit and on the next exit.

    ``contrast_db``: 10 log10 of the coherent energies, own over next (> 0: the entry keeps
    time with its own exit, a spall within one spacing; < 0: with the next exit, a longer
    one). ``control_db``: the larger of the energies aligned on the previous exit and on the
    one after the next, over the next exit's (content that keeps time with every element
    alike, or with none, gives about 0 dB). ``coherence_own`` / ``coherence_next``: coherent
    energy over the mean energy of one pass (1: identical passes; about 1 / ``passes`` for
    noise). ``passes``: pass windows used.
    """

    contrast_db: float
    control_db: float
    coherence_own: float
    coherence_next: float
    passes: int

    @property
    def keeps_time_with_next(self):
        """Whether the entry is the next element's: ``LONGER_DB`` and ``MIN_COHERENCE`` met."""
        return (self.contrast_db <= -LONGER_DB and self.control_db <= -LONGER_DB
                and self.coherence_next * self.passes >= MIN_COHERENCE)


def _coherent_energies(whitened, fs_hz, refs_s, start_n, size, band_hz):
    """Return (coherent, mean single-pass) in-band energy of the windows ``refs + start_n``."""
    pos = refs_s * fs_hz
    base = np.floor(pos).astype(int)
    ok = (base + start_n >= 0) & (base + start_n + size <= whitened.size)
    # Each window advanced by its reference's fraction of a sample (the exits are timed to a
    # fraction of one).
    spec = advanced_segment_spectra(whitened, base[ok] + start_n, size, pos[ok] - base[ok])
    freqs = sp_fft.rfftfreq(size, 1.0 / fs_hz)
    band = (freqs >= band_hz[0]) & (freqs <= band_hz[1])
    coherent = float(np.sum(np.abs(spec[:, band].mean(axis=0)) ** 2))
    single = float(np.mean(np.sum(np.abs(spec[:, band]) ** 2, axis=1)))
    return coherent, single, int(ok.sum())


def entry_alignment(whitened, fs_hz, exit_times_s, gap_s, before_s, guard_s, band_hz=None):
    """
    Return the :class:`EntryAlignment` of the window before the exits, or None.

    Parameters
    ----------
    whitened : numpy.ndarray
        The pre-whitened vibration (AR residual), uniformly sampled.
    fs_hz : float
        Sample rate, hertz.
    exit_times_s : array_like
        Per-pass exit (impact) times, seconds, timed to a fraction of a sample.
    gap_s : float
        Measured (aliased) entry-to-exit gap, seconds.
    before_s, guard_s : float
        The window runs from ``before_s`` ahead of the entry to ``guard_s`` ahead of the exit
        (clear of the exiting element's climb over the exit corner, which keeps time with
        the own exit whatever the spall's length), and at least twice the pass intervals'
        90th percentile jitter ahead of it (passes jittered more are left out).
    band_hz : tuple, optional
        Band of the energies, hertz; default from four pass rates to 0.45 ``fs_hz``.

    Returns
    -------
    EntryAlignment or None
        None when fewer than 8 passes with three consecutive neighbours, or too short a
        window.

    """
    exits = np.sort(np.asarray(exit_times_s, dtype=np.float64))
    if exits.size < 12:
        return None
    period_s = float(np.median(np.diff(exits)))
    # Pass k aligned on exit k + m (m = -1 .. 2, one period per element back): where the
    # exit k then lies, relative to its own place (the elements' relative jitter).
    k = np.arange(1, exits.size - 2)
    moved_s = np.abs(np.stack([exits[k + m] - exits[k] - m * period_s for m in ALIGNMENTS]))
    consecutive = np.all(moved_s < 0.3 * period_s, axis=0)
    k, jitter_s = k[consecutive], moved_s[:, consecutive].max(axis=0, initial=0.0)
    if k.size < 8:
        return None
    # The window ends ahead of the moved exit k in every pass used (one leaking impact
    # outweighs an entry).
    guard_s = max(guard_s, 2.0 * float(np.percentile(jitter_s, 90)) + 2.0 / fs_hz)
    k = k[jitter_s <= guard_s - 2.0 / fs_hz]
    # (The window stays clear of the previous exit, half the remaining interval ahead, and
    # holds the entry: a guard over the gap would leave only the rolling before it.)
    before_s = max(0.0, min(before_s, 0.5 * (period_s - gap_s)))
    start_n = int(math.floor(-(gap_s + before_s) * fs_hz))
    size = int(math.floor(-guard_s * fs_hz)) - start_n
    if size < 8 or k.size < 8 or guard_s >= gap_s:
        return None
    band_hz = band_hz or (4.0 / period_s, 0.45 * fs_hz)

    def energy(m):
        return _coherent_energies(whitened, fs_hz, exits[k + m] - m * period_s, start_n, size,
                                  band_hz)

    own, nxt = energy(0), energy(1)
    if min(own[2], nxt[2]) < 8 or not (own[0] > 0.0 and nxt[0] > 0.0):
        return None  # (also NaN: a degenerate window)
    contrast_db = 10.0 * math.log10(own[0] / nxt[0])
    control_db = float('nan')
    if contrast_db <= -LONGER_DB:  # (the controls only matter then)
        others = max(energy(-1)[0], energy(2)[0]) / nxt[0]
        control_db = 10.0 * math.log10(others) if others > 0.0 else -math.inf
    return EntryAlignment(contrast_db, control_db, own[0] / own[1], nxt[0] / nxt[1],
                          min(own[2], nxt[2]))
