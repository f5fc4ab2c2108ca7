"""
The coherent mean of the passes, aligned to a fraction of a sample, and the entry read on it.

The impacts of one spall repeat their whitened waveform pass after pass (the synchronous
average of Sawalhi & Randall relies on it), so the passes align on it to a fraction of a
sample (:func:`fractional_delays`); their coherent mean (:func:`coherent_mean_spectrum`) then
holds the de-stress as a hump of one sign whose noise falls by the number of passes, and
:func:`coherent_entry` reads its onset (physics.md A3, B). :mod:`bearing_health.events` calls
these; indices are samples of the ensemble window, times in seconds.
"""

import math
from typing import NamedTuple

from bearing_health.errors import SignalError
from bearing_health.signal import (advanced_segment_spectra, rising_crossing, robust_sd,
                                   smooth_hann)
import numpy as np
from scipy import fft as sp_fft


def fractional_delays(whitened, centres, before_n, after_n, max_lag_n=4.0, iterations=3,
                      upsample=16):
    """
    Per-pass sub-sample delays (samples) that align the whitened impact waveforms coherently.

    Each pass's segment ``[centre - before_n, centre + after_n)`` is cross-correlated with the
    coherent mean of the aligned segments (iterated), by the FFT with ``upsample``-fold
    interpolation of the correlation; lags are limited to +-``max_lag_n``. The impacts of one
    spall repeat the same waveform pass after pass (the synchronous average of Sawalhi &
    Randall relies on it), so their relative timing is fixed to a fraction of a sample even
    where the envelope of a single pass is ambiguous by several. Delays have median 0.
    """
    offsets = np.arange(-before_n, after_n)
    seg = whitened[centres[:, None] + offsets[None, :]]
    seg = seg - seg.mean(axis=1, keepdims=True)
    size = 2 * offsets.size
    spec = sp_fft.rfft(seg, size, axis=1)
    freqs = sp_fft.rfftfreq(size)
    # The correlation only at the lags searched, evaluated straight from the cross-spectrum.
    lags = np.linspace(-max_lag_n, max_lag_n, int(round(2 * max_lag_n * upsample)) + 1)
    weight = np.full(freqs.size, 2.0)
    weight[0] = 1.0
    if size % 2 == 0:
        weight[-1] = 1.0
    steer = weight[:, None] * np.exp(2j * math.pi * freqs[:, None] * lags[None, :])
    delays = np.zeros(centres.size)
    for _ in range(iterations):
        aligned = spec * np.exp(2j * math.pi * freqs[None, :] * delays[:, None])
        template = aligned.mean(axis=0)
        corr = np.real((spec * np.conj(template)[None, :]) @ steer)
        delays = lags[np.argmax(corr, axis=1)]
        delays = delays - np.median(delays)
    return delays


def coherent_mean_spectrum(whitened, centres, delays, before_n, after_n, parts=None):
    """
    Return the rfft of the coherent mean of the delay-aligned segments, and its length.

    Segments ``[centre - before_n, centre + after_n)`` (zero outside the signal), each advanced
    by its fractional delay in the frequency domain, are averaged: band signals of the mean
    then come from :func:`bearing_health.signal.analytic_band_rfft` on one short spectrum.
    With ``parts`` (a sequence of index slices or arrays), a list of the means over each part
    is returned instead of one mean (one FFT serves them all).
    """
    size = before_n + after_n
    shifted = advanced_segment_spectra(whitened, np.asarray(centres) - before_n, size, delays)
    if parts is None:
        return shifted.mean(axis=0), size
    return [shifted[part].mean(axis=0) for part in parts], size


class EntryTrace(NamedTuple):
    """The high-passed coherent mean that :func:`coherent_entry` reads, and how it was made."""

    y: np.ndarray  # the trace over the ensemble window
    sigma: float  # its noise deviation
    mean: np.ndarray  # the coherent mean (whole, with margins)
    high_pass: np.ndarray  # the high-pass's frequency response (rfft bins)
    offset: int  # index of the window's first sample in ``mean``


def high_passed_from(trace, index):
    """Return the trace's share (over its window) of the coherent mean from ``index`` on."""
    later = trace.mean.copy()
    later[:trace.offset + max(int(index), 0)] = 0.0
    n = later.size
    y = smooth_hann(sp_fft.irfft(sp_fft.rfft(later) * trace.high_pass, n), 3)
    return y[trace.offset:trace.offset + trace.y.size]


def entry_trace(mean_spec, mean_n, crop, fs_hz, low_hz, start, stop, pivot_n, floor_share):
    """Return the whitened coherent mean above ``low_hz`` (window ``crop``) and its noise."""
    # High-pass with a raised-cosine edge from low_hz / 2 to low_hz only (a wide edge would
    # reshape a long hump).
    ramp = np.clip(sp_fft.rfftfreq(mean_n, 1.0 / fs_hz) / (0.5 * low_hz) - 1.0, 0.0, 1.0)
    high_pass = 0.5 - 0.5 * np.cos(math.pi * ramp)
    y = smooth_hann(sp_fft.irfft(mean_spec * high_pass, mean_n), 3)[crop]
    quiet = slice(start, max(start + 8, stop - 4 * pivot_n - 4))
    # The noise deviation, floored at a small share of the largest excursion before the exit
    # (a clean record's own slow ripple is no de-stress).
    sigma = max(robust_sd(y[quiet]),
                floor_share * float(np.abs(y[start:stop]).max(initial=0.0))) + 1e-300
    return EntryTrace(y, sigma, sp_fft.irfft(mean_spec, mean_n), high_pass, crop.start)


def coherent_entry(mean_spec, mean_n, crop, fs_hz, low_hz, start, stop, pivot_s, level=4.5,
                   floor_share=0.02, broad_check=True, broad_level=6.0):
    """
    Return the de-stress onset (fractional index in ``crop``) in the coherent mean of passes.

    ``mean_spec`` is the rfft (length ``mean_n``) of the coherent mean of the aligned passes
    (:func:`coherent_mean_spectrum`), ``crop`` the slice of it that is the ensemble window, and
    the search runs over ``[start, stop)`` of that window, before the exit. After AR
    pre-whitening the de-stress shows as a hump of one sign lasting about the pivot time
    ``pivot_s`` (physics.md B: the load falls smoothly from the entry corner): the first
    excursion beyond ``level`` noise deviations, after the previous pass has rung down, is
    taken and its leading edge extrapolated to its onset over the level just ahead of it,
    less the exit's echo through the high-pass. Raises :class:`SignalError` when none
    stands out. ``low_hz`` removes the slow synchronous wander of the shaft below it.
    ``broad_check``: when a sustained excursion of the other sign (pivot-long means beyond
    ``broad_level`` of their own noise) precedes the first excursion within one and a half
    pivots, that is the de-stress (a long, shallow one under the level, ended by a swing).
    """
    pivot_n = max(1, int(round(pivot_s * fs_hz)))
    trace = entry_trace(mean_spec, mean_n, crop, fs_hz, low_hz, start, stop, pivot_n,
                        floor_share)
    y, sigma = trace.y, trace.sigma
    # The previous pass's ring-down: the search starts after the first quiet stretch, two
    # pivots and half a period of the slowest ringing the band passes (a zero crossing of
    # that ring-down is no calm).
    quiet_n = max(8, 2 * pivot_n, int(0.5 * fs_hz / low_hz))
    calm = np.convolve((np.abs(y[start:stop]) < 3.0 * sigma).astype(float),
                       np.ones(quiet_n), 'valid') >= quiet_n
    if not calm.any():
        raise SignalError('no quiet rolling before the de-stress in the coherent ensemble')
    start = start + int(np.argmax(calm))
    if stop - start < 2:
        raise SignalError('no room for a de-stress before the exit in the coherent ensemble')
    # The first two samples in a row beyond the level, of one sign.
    big = np.abs(y[start:stop]) > level * sigma
    sign = np.sign(y[start:stop])
    first = start + np.flatnonzero(big[:-1] & big[1:] & (sign[:-1] == sign[1:]))
    k = first_own_excursion(trace, first, pivot_n, stop + 1)
    if k is None:
        raise SignalError('no de-stress excursion in the coherent ensemble')
    hump_sign = math.copysign(1.0, y[k])
    z = hump_sign * y
    if broad_check:
        # A long, shallow de-stress can stay under the level while the swing of opposite sign
        # that ends it does not: look for a sustained excursion of the other sign within one
        # and a half pivots before, in means over a pivot (their noise is sigma / sqrt(pivot)).
        # (Less what the hump itself spreads ahead through the high-pass: a pre-echo.)
        span = max(3, pivot_n)
        lo = max(start, k - int(1.5 * pivot_n) - span)
        if k - lo > span:
            before = z[lo:k] - hump_sign * high_passed_from(trace, k)[lo:k]
            sums = np.concatenate(([0.0], np.cumsum(-before)))
            means = (sums[span:] - sums[:-span]) / span
            limit = broad_level * sigma * math.sqrt(3.0 / span)
            if means.size and means.max() > limit:
                # The strongest such window holds the hump; its peak seeds the edge reading.
                j = lo + int(np.argmax(means))
                k, hump_sign = j + int(np.argmax(-z[j:j + span])), -hump_sign
    # The exit's echo through the high-pass is no part of the hump's edges: an exit with net
    # area (the textbook exp x sin on a 3.5 kHz mode) lays a shelf of the hump's sign ahead of
    # itself, on which the quarter height had been read 15 samples early (a 0.3 ms gap read
    # 0.57 ms).
    z = hump_sign * (y - high_passed_from(trace, stop + 1))
    # The hump's first peak, then its leading edge extrapolated to its onset through its
    # quarter and half heights over the level just before it (the median over two pivots
    # ending a pivot before the first excursion, or before a broad hump's peak; the hump's
    # own echo through the high-pass is no part of its height): the load falls from the
    # entry corner with a rate rising linearly from zero (Q ~ (1 - (phi / Delta)^2)^n,
    # dQ/dphi ~ phi at the onset; physics.md A3).
    peak = k
    while peak + 1 < stop and z[peak + 1] >= z[peak]:
        peak += 1
    ahead_from = max(start, k - 3 * pivot_n)
    ahead = z[ahead_from:max(ahead_from + 1, k - pivot_n)]
    reach = 0.5 * abs(z[peak])
    z = z - float(np.clip(np.median(ahead), -reach, reach))
    edges = []
    for fraction in (0.25, 0.5):
        edge_level = fraction * z[peak]
        j = peak
        while j > start and z[j - 1] > edge_level:
            j -= 1
        edges.append(rising_crossing(z, j, edge_level) if j > start else float(j))
    return max(float(start), 2.0 * edges[0] - edges[1])


def first_own_excursion(trace, candidates, pivot_n, exit_at, max_checks=32):
    """
    Return the first of ``candidates`` (indices) that is no pre-echo of a later event, or None.

    A candidate is two samples in a row beyond the level of one sign. The zero-phase
    high-pass spreads a later event with net area (a de-stress step, or an exit of the
    textbook exp x sin shape) ahead of itself: a candidate is such a pre-echo when what the
    samples from a pivot after it, or from the exit burst at ``exit_at`` if sooner, put there
    (the echo) is at least what is left of it, or of the other sign. After a refusal the next
    sample is skipped (the candidates run in stretches; ``max_checks`` bounds the cost).
    """
    refused_until = -1
    checks = 0
    for k in candidates:
        k = int(k)
        if k < refused_until:
            continue
        if checks >= max_checks:
            return None
        checks += 1
        echo = high_passed_from(trace, max(k + 3, min(k + pivot_n, exit_at)))[k:k + 2]
        own = trace.y[k:k + 2] - echo
        if np.all(np.abs(own) > np.abs(echo)) and np.all(own * trace.y[k:k + 2] > 0.0):
            return k
        refused_until = k + 2
    return None
