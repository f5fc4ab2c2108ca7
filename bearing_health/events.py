"""
Per-pass entry (de-stress) and exit (impact) events of rolling elements over an outer-race spall.

Physics.md B, C1: the exit re-stress is an impulse that excites the high-frequency resonance
(the band chosen by spectral kurtosis); the entry de-stress is a smooth, step-like load drop
whose response lives in a lower band. After AR pre-whitening (AR-inverse-filtration paper;
Sawalhi & Randall 2011) both show as transients.

Method: (1) one main impact per pass is located on the impact-band squared envelope; the
passes are aligned on their own impact, which removes slip (physics.md A4). (2) The
exit-aligned ensemble average of the impact-band envelope (the bearing signal synchronous
average, sqrt(N) noise gain) gives the exit marker as the ONSET of the re-stress burst: the
first corner contact, bridging the quiet gaps of the multi-contact burst (Singh et al. 2014:
the re-stress gives a burst of several short impulses). (3) The entry is searched in the
window before the exit (less than one pass period) in the complex ensemble average of the
low band, as the onset of the strongest low-frequency de-stress transient, leaving out what the
exit burst itself spreads ahead through the zero-phase band (its kernel envelope) and the
previous pass's tail at the window's start: the marker is the
de-stress ONSET (the element centre crossing the entry edge; checked against the simulator's
truth). (4) Per pass, both events are refined by cross-correlation with the ensemble
templates; the spread of the per-pass gaps (1.4826 MAD) gives the timing uncertainty.

Coherent refinement (default): the passes are aligned to a fraction of a sample on their own
whitened impact waveform (the impacts of one spall repeat their waveform pass after pass), so
the per-pass exits scatter by ~0.1-0.2 sample instead of 1-2, and the entry is read from the
COHERENT mean of the aligned whitened passes, whose noise falls by the number of passes: there
the de-stress is a hump of one sign starting at the element centre's crossing of the entry
edge (its load rate rises linearly from zero), and its leading edge is extrapolated to zero.
The low-band reading of (3) stays as the gate that an entry stands out and as the fallback.
"""

from dataclasses import dataclass, field, replace
import functools
import math
from typing import NamedTuple

from bearing_health import signal as sig
from bearing_health.coherent_mean import (coherent_entry, coherent_mean_spectrum, entry_trace,
                                          first_own_excursion, fractional_delays)
from bearing_health.element_jitter import entry_alignment
from bearing_health.errors import SignalError
import numpy as np
from scipy import fft as sp_fft
from scipy import signal as sps

MIN_PASSES = 8


@dataclass(frozen=True)
class EventOptions:
    """
    Tuning of the event detector (dimensionless unless the name has a unit).

    ``max_gap_fraction``: longest entry-to-exit gap searched, as a fraction of the pass period.
    ``pass_tolerance``: allowed deviation of a pass interval from a multiple of the period
    (slip). ``pivot_s``: expected duration of the de-stress pivot over the entry corner
    (x_d / v, physics.md A3); it sets the low band (about 2 / pivot_s) and the longest quiet
    gap bridged inside the exit burst (1.5 pivot_s); None: 0.3 ms. ``exit_threshold`` and
    ``entry_threshold``: detection levels in noise powers of the ensemble; ``onset_level``:
    the level (noise powers) where an event's onset is read, or ``onset_fraction`` of the
    entry transient's first peak when higher: 0.25 (half amplitude) is the midpoint of the
    transient's leading edge, which a zero-phase band leaves in place (it spreads the edge
    symmetrically about the onset), so no lead correction is needed. ``lead_correction``:
    share of the entry band's acausal kernel lead added back to the entry onset (0: off; an
    onset read near the noise would need the full impulse lead, 1). ``entry_peak_fraction``:
    the entry transient is the earliest low-band peak at least this share of the strongest
    de-stress candidate (the de-stress onset can be weaker than the free-flight or inner-ring
    response that follows it at low speed and high load). ``exit_lead_correction``: the same
    for the exit onset, read at a low threshold: the re-stress is abrupt (an impulse rises at
    once), so the full kernel lead at the threshold's level relative to the first arrival's
    peak is added back (1); ``exit_deconvolve``: an impulse that the deconvolution of the
    burst by the band kernel finds earlier in the arrival is its onset (a light first touch
    merged with the bounce that follows). ``release_s``: the path model's time from the
    de-stress onset to the element's release from the entry corner
    (:func:`bearing_health.sizing.release_time_s`); a weak arrival there that opens the exit
    burst is skipped (None: no check); ``release_min_s``: the earliest such release, the
    pivot over the outer contact's approach alone (None: ``release_s``).
    ``min_gap_samples``: shortest gap that the sample rate resolves. ``leakage_factor``: how
    far (power ratio) low-band activity before the exit must exceed what the exit burst itself
    puts there through the zero-phase band kernel to count as a de-stress candidate (10 dB).
    ``exit_relative_level``: the exit onset level is at least this share of the burst's peak
    above the noise (a clean record's pre-exit activity is no re-stress).
    ``coherent``: align the passes to a fraction of a sample and read the entry from their
    coherent mean (module docstring); ``coherent_entry_level``: the de-stress hump's detection
    level there, in noise deviations; ``coherent_floor_share``: the noise deviation is floored
    at this share of the largest excursion before the exit (a clean record's own ripple).
    ``coherent_broad`` / ``coherent_broad_level``: look for a long, shallow de-stress under the
    level just before the first excursion (:func:`coherent_entry`). ``entry_threshold_next``:
    ``entry_threshold`` for an entry read aligned on the next exit (a spall longer than one
    spacing), whose reading must also keep time with that exit
    (:mod:`bearing_health.element_jitter`): independent evidence that it is an entry.
    """

    max_gap_fraction: float = 0.9
    pass_tolerance: float = 0.12
    smooth_s: float = 2.5e-5
    pivot_s: float = None
    low_band_max_hz: float = None
    exit_threshold: float = 12.0
    exit_relative_level: float = 0.02
    entry_threshold: float = 25.0
    onset_level: float = 4.0
    onset_fraction: float = 0.25
    lead_correction: float = 0.0
    entry_bridge: float = 0.5
    exit_lead_correction: float = 1.0
    exit_deconvolve: bool = True
    release_s: float = None
    release_min_s: float = None
    low_band_cycles: float = 2.0
    entry_peak_fraction: float = 0.1
    min_gap_samples: float = 3.0
    min_passes: int = MIN_PASSES
    leakage_factor: float = 10.0
    coherent: bool = True
    coherent_entry_level: float = 4.5
    coherent_floor_share: float = 0.02
    coherent_broad: bool = True
    coherent_broad_level: float = 6.0
    entry_threshold_next: float = 16.0


@dataclass
class PassEvents:
    """
    Entry and exit times of every detected pass, and the aggregate gap.

    Attributes
    ----------
    exit_times_s, entry_times_s : numpy.ndarray
        Per-pass exit-burst onset and de-stress onset times, seconds from the first sample
        (entry NaN where a pass gave no usable entry).
    gap_s : float
        Aggregate entry-to-exit time, seconds (from the exit-aligned ensemble).
    gap_spread_s : float
        Robust spread (1.4826 MAD) of the per-pass gaps, seconds.
    period_s : float
        Median pass period, seconds.
    impact_band_hz, entry_band_hz : tuple
        Bands of the exit and entry envelopes, hertz.
    passes_expected : int
        Number of passes the recording should contain at the pass period.
    diagnostics : dict
        Other figures (ensemble waveforms, SNR).
    floor_landing_s : float or None
        Time from the de-stress onset to the element's landing on the spall's floor, seconds
        (:func:`_floor_landing`); None: no landing seen (a deep spall, or a short one).

    """

    exit_times_s: np.ndarray
    entry_times_s: np.ndarray
    gap_s: float
    gap_spread_s: float
    period_s: float
    impact_band_hz: tuple
    entry_band_hz: tuple
    passes_expected: int
    diagnostics: dict = field(default_factory=dict)
    floor_landing_s: float = None

    @property
    def passes_used(self):
        """Return the number of passes with both events."""
        return int(np.count_nonzero(np.isfinite(self.entry_times_s)))


def _parabolic(y, i):
    if 0 < i < y.size - 1:
        a, b, c = y[i - 1], y[i], y[i + 1]
        denom = a - 2 * b + c
        if denom < 0:
            return i + 0.5 * (a - c) / denom
    return float(i)


def locate_impacts(envelope, fs_hz, period_s, tolerance=0.12, floor=None):
    """
    Find one impact per pass in a smoothed squared envelope; return sample positions (float).

    Peaks at least 0.6 period apart; a peak is kept when it stands above a robust noise level
    and its distance to a neighbour is near a whole number of periods (missing passes allowed).
    ``floor``: the envelope's median (reuse; computed when None).
    """
    distance = max(1, int(0.6 * period_s * fs_hz))
    peaks, _ = sps.find_peaks(envelope, distance=distance)
    if peaks.size == 0:
        return np.array([])
    heights = envelope[peaks]
    floor = np.median(envelope) if floor is None else floor
    strong = np.sort(heights)[::-1][:max(1, heights.size // 2)]
    threshold = max(4.0 * floor, 0.2 * float(np.median(strong)))
    peaks = peaks[heights > threshold]
    if peaks.size < 2:
        return peaks.astype(float)
    period_n = period_s * fs_hz
    ratio_next = np.diff(peaks) / period_n
    near = (np.round(ratio_next) >= 1) & (
        np.abs(ratio_next - np.round(ratio_next)) < tolerance * np.round(ratio_next))
    keep = np.zeros(peaks.size, dtype=bool)
    keep[:-1] |= near
    keep[1:] |= near
    peaks = peaks[keep]
    return np.array([_parabolic(envelope, int(p)) for p in peaks])


def _onto_high_band_burst(impacts, energy, period_n, reach_n, after_n=None, min_ratio=10.0):
    """
    Move the located impact train onto the passes' strongest high-band burst, when elsewhere.

    The exit re-stress dominates the band above the de-stress (physics.md B). A train that the
    kurtogram band located on another event (a strong de-stress under a soft sensor mount at
    light load, or a de-stress whose mode the band holds) carries less than ``1 / min_ratio``
    of the pass's high-band peak (``energy``, above its median) from ``reach_n`` samples before
    its positions to ``after_n`` (default ``reach_n``) after them, where the exit burst is
    looked for next: then every position moves by the peak's offset in the pass ensemble.
    """
    half = int(0.5 * period_n)
    idx = np.rint(impacts).astype(int)
    idx = idx[(idx - half >= 0) & (idx + half < energy.size)]
    if idx.size < 2:
        return impacts
    ensemble = energy[idx[:, None] + np.arange(-half, half + 1)[None, :]].mean(axis=0)
    floor = float(np.median(ensemble))
    top = int(np.argmax(ensemble))
    after_n = reach_n if after_n is None else min(after_n, reach_n)
    own = float(np.max(ensemble[max(0, half - reach_n):half + after_n + 1]))
    if ensemble[top] - floor <= min_ratio * max(own - floor, 0.0):
        return impacts
    return impacts + float(top - half)


def _burst_onset(energy, start, stop, level, max_quiet_n):
    """
    Walk back from ``stop`` to the earliest sample above ``level``, bridging quiet runs.

    Quiet runs up to ``max_quiet_n`` samples are bridged; the walk stops at ``start``. Returns
    the fractional onset index.
    """
    first = stop
    quiet = 0
    i = stop
    while i > start:
        i -= 1
        if energy[i] > level:
            first = i
            quiet = 0
        else:
            quiet += 1
            if quiet > max_quiet_n:
                break
    return sig.rising_crossing(energy, first, level)


def _arrivals(energy, onset, stop, level, valley=0.5):
    """
    Split a burst from ``onset`` to ``stop`` into arrivals at its valleys.

    A valley is a local minimum under ``level`` or under ``valley`` times the arrival's peak so
    far. Returns a list of ``(onset_index, peak_value, onset_level)``: an arrival after a
    valley starts where it rises through the valley's own level (at least ``level``). Nothing
    past ``stop`` is read (in :func:`detect_events` it is the burst's peak).
    """
    out = []
    start, start_level = float(onset), level
    i = min(int(math.floor(onset)) + 1, stop)
    peak = float(energy[i])
    while i < stop:
        while i < stop and energy[i + 1] >= energy[i]:
            i += 1
        peak = max(peak, float(energy[i]))
        j = i
        while j < stop and energy[j + 1] < energy[j]:
            j += 1
        if j >= stop:
            break
        if energy[j] <= level or energy[j] < valley * peak:
            k = j
            while k < stop and energy[k + 1] <= max(level, float(energy[j])):
                k += 1
            if k >= stop:
                break  # no rise after the valley before stop: one arrival
            out.append((start, peak, start_level))
            start_level = max(level, float(energy[j]))
            start = sig.rising_crossing(energy, k + 1, start_level)
            peak, i = float(energy[k + 1]), k + 1
        else:
            i = max(j, i + 1)  # (a NaN sample neither climbs nor falls: step over it)
    out.append((start, max(peak, float(energy[stop])), start_level))
    return out


def _past_sidelobes(burst, parts, factor=2.0):
    """
    Index of the first of ``parts`` (:func:`_arrivals`) that is no band-kernel sidelobe.

    A zero-phase band repeats a strong arrival a few samples ahead at a few % of its power
    (``burst.kernel``, the band kernel's squared envelope). An arrival weaker than ``factor``
    times what the later burst puts on its peak that way (:func:`_above_spread`) is skipped;
    the last arrival is never skipped.
    """
    energy = burst.energy
    for k, ((start, _, _), (following, _, _)) in enumerate(zip(parts[:-1], parts[1:])):
        lo = int(math.floor(start)) + 1
        hi = int(math.floor(following)) + 1
        top = lo + int(np.argmax(energy[lo:hi]))
        if _above_spread(burst, top, hi, factor):
            return k
    return len(parts) - 1


def _above_spread(burst, top, start, factor, impulses=None):
    """
    Whether ``energy[top]`` stands ``factor`` x above what the burst from ``start`` spreads.

    A zero-phase band spreads each impulse ahead of itself by the band kernel's squared
    envelope (peak 1 at its centre); only the power over the noise floor is spread (the mean
    squared envelope is the signal's plus the noise's). The spread is bounded by the largest
    sample from ``start`` to the burst's peak times the kernel, and by the burst's impulses
    from ``start`` on at least as strong as the arrival (:func:`_impulses`; weaker ones are
    left out, so the bound is a lower one) adding in amplitude: a re-stress and its bounce a few
    samples apart keep their carrier phase from pass to pass, so their sidelobes can add
    coherently in the pass average (2 mm at 3000 rpm and 500 N: a bump 7 samples ahead of the
    first touch stood 2.7 x over the largest single spread, 1.3 x over the coherent sum, and
    was read as the exit, 0.11 ms early). Nothing after ``top``: True. ``impulses``: the
    burst's impulses from ``start`` on to any lower threshold (:func:`_impulses`), for many
    calls with one ``start``: CLEAN's powers only fall, so those as strong as the arrival are
    the same ones.
    """
    energy, kernel, base = burst.energy, burst.kernel, burst.base
    later = np.arange(start, burst.stop + 1)
    if later.size == 0:
        return True
    excess = float(energy[top] - base)
    if not excess > 0.0:
        return False
    lags = np.clip(kernel.size // 2 + top - later, 0, kernel.size - 1)
    spread = float(np.max((energy[later] - base) * kernel[lags]))
    centre_lags = np.arange(kernel.size, dtype=float) - kernel.size // 2
    if impulses is None:
        impulses = _impulses(burst, start, excess)
    coherent = sum(math.sqrt(power * np.interp(top - t, centre_lags, kernel, 0.0, 0.0))
                   for t, power in impulses if t >= start and power >= excess) ** 2
    return excess >= factor * max(spread, coherent)


class _Burst(NamedTuple):
    """The exit burst as the onset readers see it: ensemble envelope up to its peak."""

    energy: np.ndarray  # the exit-aligned ensemble of the timing band's squared envelope
    stop: int  # index of the burst's peak
    base: float  # noise floor of the ensemble
    kernel: np.ndarray  # the timing band kernel's squared envelope (peak 1 at its centre)
    lead_correction: float  # share of the kernel lead added back (EventOptions)
    deconvolve: bool  # read the first impulse under a merged arrival (EventOptions)
    parts: list  # its arrivals from the first crossing of the level (:func:`_arrivals`)


def _exit_onset(burst, k, after=None):
    """
    Exit onset of arrival ``k`` of the burst, with the band kernel's lead added back.

    The zero-phase band spreads an impulse ahead of its onset by its kernel's lead at the
    threshold's level relative to the impulse (an impulse rises at once): the lead is read at
    the arrival's onset level relative to its first impulse (:func:`_first_impulse_fraction`).
    With the deconvolution, an impulse found earlier in the arrival (:func:`_impulses`) is the
    onset. ``after`` (index, :func:`_past_release`): the arrival opens with the release
    transient up to there, and the first impulse after it is the onset when one after it is
    stronger than all before it.
    """
    onset, peak, level = burst.parts[k]
    first = onset
    if peak > level and burst.lead_correction > 0.0:
        onset += burst.lead_correction * _kernel_lead(
            burst.kernel, _first_impulse_fraction(burst, k))
    if not burst.deconvolve:
        return onset
    impulses = [(t, a) for t, a in _impulses(burst, first, level - burst.base) if t >= first]
    if after is not None:
        before = [a for t, a in impulses if t <= after]
        later = [(t, a) for t, a in impulses if t > after]
        if later and (not before or max(before) < max(a for _, a in later)):
            return min(t for t, _ in later)
    return min([onset] + [t for t, _ in impulses])


def _impulses(burst, first, threshold, max_impulses=12):
    """
    Return ``(time, power)`` of the impulses in the burst from ``first`` on (fractional index).

    CLEAN deconvolution (Hogbom 1974) of the ensemble energy by the band kernel: the largest
    residual is taken as an impulse at its (parabolic) peak, its kernel subtracted, and so on
    while the residual stands above ``threshold`` (the onset level above the noise floor). A
    weak first touch under the flank of a stronger bounce that follows (the band merges them
    into one arrival) is found there, at its own time. Squared envelopes of impulses further
    apart than a carrier period add in the pass average, so the energy is deconvolved.
    """
    energy, kernel = burst.energy, burst.kernel
    reach = _kernel_lead(kernel, 0.0)  # to the kernel's first null
    lo = max(0, int(math.floor(first - reach)))
    hi = min(energy.size, burst.stop + int(math.ceil(2.0 * reach)) + 1)
    residual = energy[lo:hi] - burst.base
    times = np.arange(lo, hi, dtype=float)
    lags = np.arange(kernel.size, dtype=float) - kernel.size // 2
    found = []
    for _ in range(max_impulses):
        j = int(np.argmax(residual))
        if not residual[j] >= threshold:
            break
        t = lo + _parabolic(residual, j)
        power = float(residual[j])
        residual = residual - power * np.interp(times - t, lags, kernel, left=0.0, right=0.0)
        found.append((t, power))
    return found


def _first_impulse_fraction(burst, k, ratio=4.0, grid=48):
    """
    Return arrival ``k``'s onset level as a share of its first impulse, from its leading edge.

    A re-stress arrival can be several impulses that the band merges (Singh et al. 2014): a
    light first touch, then stronger bounces. The lead then belongs to the first impulse, not
    to the arrival's peak. An isolated impulse's edge follows the band kernel, whose flank
    climbs ``ratio`` times in less time far below its peak than near it: the time the edge
    takes from the onset level to ``ratio`` times it (above the noise) gives the share ``m``
    of the first impulse at the onset, with lead(m) - lead(ratio m) equal to that time. The
    share lies between the onset level relative to the arrival's peak (one impulse there) and
    1 / ``ratio``. Read on the burst's first arrival only, whose edge rises from the noise.
    """
    energy, kernel, base = burst.energy, burst.kernel, burst.base
    onset, peak, level = burst.parts[k]
    lowest = (level - base) / (peak - base)
    if k > 0 or ratio * lowest >= 1.0:  # (after a valley the edge rises from another's tail)
        return lowest
    upper = base + ratio * (level - base)
    end = burst.stop if k + 1 >= len(burst.parts) else int(math.floor(burst.parts[k + 1][0]))
    i = int(math.floor(onset)) + 1
    while i < end and energy[i] < upper:
        i += 1
    if energy[i] < upper:
        return lowest
    rise = sig.rising_crossing(energy, i, upper) - onset
    shares = np.geomspace(lowest, 1.0 / ratio, grid)
    climbs = np.array([_kernel_lead(kernel, m) - _kernel_lead(kernel, ratio * m)
                       for m in shares])
    if rise <= climbs[0]:
        return lowest
    past = np.nonzero(climbs >= rise)[0]
    if past.size == 0:
        return 1.0 / ratio
    j = int(past[0])  # first share whose climb reaches the edge's rise time
    f = (rise - climbs[j - 1]) / (climbs[j] - climbs[j - 1])
    return float(shares[j - 1] * (shares[j] / shares[j - 1]) ** f)


def _past_release(k, exit_i, entry_i, burst, release_n, earliest_n=None):
    """
    Return ``(k, after)``: the exit arrival and impulse past the release transient.

    ``exit_i`` is arrival ``k``'s reading (:func:`_exit_onset`).

    The element leaves the entry corner ``release_n`` samples after the de-stress onset (path
    model), where its Hertz load curve ends with an unbounded jerk: a weak transient, which an
    onset read at the low threshold of a clean record takes for the first exit contact. The
    path model keeps the element pinched by the falling inner ring past the geometric pivot
    (physics.md A3); where the ring does not follow, the element goes as soon as the corner
    has left its outer contact's overlap (``earliest_n``, samples from the onset), so the
    release may lie anywhere from that to the model's time (None: at the model's time). The
    exit arrival ``k``, when it starts there and is weaker than an arrival that follows it,
    is skipped (and the burst's sidelobes after it, :func:`_past_sidelobes`): a light first
    touch in that window with a stronger arrival after it is skipped too, the price of the
    window (a release read as the exit had sized a 2 mm spall 0.8 mm). When the band merges
    the transient with the exit into one arrival at the model's release time, ``after`` (the
    release's end, index) tells :func:`_exit_onset` to read the first impulse after it (None:
    no release there, or a merged one in the window's early part).
    """
    parts = burst.parts
    tolerance = _release_tolerance_n(release_n)
    release = entry_i + release_n
    earliest = entry_i + (release_n if earliest_n is None else min(earliest_n, release_n))
    at_release = earliest - tolerance <= exit_i <= release + tolerance
    at_model_release = abs(exit_i - release) <= tolerance
    # An arrival that opens at the de-stress onset itself is the de-stress's own
    # high-frequency content (a short pivot at high speed is almost a step), no exit contact.
    at_entry = parts[k][0] - entry_i <= tolerance
    if not (at_release or at_entry):
        return k, None
    if k + 1 < len(parts) and parts[k][1] < max(part[1] for part in parts[k + 1:]):
        return k + 1 + _past_sidelobes(burst, parts[k + 1:]), None
    # Merged with what follows, only the model's release time is trusted: the first touch of
    # a short spall at heavy load lies in the window's early part (1 mm at 3600 rpm and 5 kN
    # read 3 samples late when it was skipped there).
    return k, release + tolerance if at_model_release else None


def _release_tolerance_n(release_n):
    """Return the samples by which a reading may miss the modelled release and still be it."""
    return max(2.0, 0.2 * release_n)


def _floor_landing(burst, lo, hi, level, spread_from=None, factor=2.0):
    """
    Onset index of the element's landing on the spall's floor, between ``lo`` and ``hi``.

    A spall shallower than the element's drop stops it on its floor (physics.md A3): the
    landing is an impact of its own, after the release from the entry corner and before the
    exit burst, with quiet rolling on the floor after it (the three-event path: entry,
    landing, exit). It is the first rise of the ensemble above ``level`` there that stands
    ``factor`` x above what the exit burst (from ``spread_from``, default ``hi``, to its peak)
    spreads ahead of itself through the zero-phase band kernel (:func:`_above_spread`): any
    impact of its own before the exit (:func:`_impact_at` asks the same). None when there is
    none. In a deep spall at light load it can be the exit corner's first touch, when the
    re-stress comes later than the exit burst bridges: the depth read there is then a lower
    bound.
    """
    energy = burst.energy
    i = max(int(math.ceil(lo)), 1)
    hi = min(int(math.floor(hi)), burst.stop)
    spread_from = hi if spread_from is None else min(int(math.floor(spread_from)), burst.stop)
    impulses = None  # (the burst's from spread_from on, once, for every candidate)
    while i < hi:
        if energy[i] <= level:
            i += 1
            continue
        end = i
        while end < hi and energy[end] > level:
            end += 1
        top = i + int(np.argmax(energy[i:end]))
        if impulses is None:
            impulses = _impulses(burst, spread_from, level - burst.base)
        if _above_spread(burst, top, spread_from, factor, impulses):
            return sig.rising_crossing(energy, i, level)
        i = end
    return None


def _kernel_lead_n(n, fs_hz, band_hz, fraction):
    """Return :func:`_kernel_lead` of the band kernel of ``band_hz`` (at most 4096 samples)."""
    return _kernel_lead(_band_kernel(min(n, 1 << 12), fs_hz, band_hz), fraction)


def _kernel_lead(kernel, fraction):
    """
    Return the samples from where the band kernel's squared envelope reaches a fraction.

    Read on the main lobe: below its first null the lead is the null's (sidelobes ahead of a
    burst are no part of its onset, :func:`_past_sidelobes`).
    """
    peak = kernel.size // 2
    level = float(np.clip(fraction, 1e-6, 1.0))
    i = peak
    while i > 0 and kernel[i - 1] >= level and kernel[i - 1] <= kernel[i]:
        i -= 1
    if i == 0 or kernel[i - 1] >= level:
        return float(peak - i)
    return float(peak - sig.rising_crossing(kernel, i, level))


def _band_kernel(size, fs_hz, band_hz, taper=0.25):
    """Return the band kernel's squared envelope (peak 1 at index ``size // 2``; read-only)."""
    return _cached_band_kernel(int(size), float(fs_hz), tuple(float(v) for v in band_hz),
                               float(taper))


@functools.lru_cache(maxsize=16)
def _cached_band_kernel(size, fs_hz, band_hz, taper):
    kernel = sig.squared_envelope_rfft(np.ones(size // 2 + 1), size, fs_hz, band_hz, taper)
    kernel = np.roll(kernel, size // 2)
    if not kernel[size // 2] > 0.0:
        raise SignalError(f'empty event band {band_hz[0]:.0f}-{band_hz[1]:.0f} Hz at '
                          f'{fs_hz:g} Hz sampling: the events cannot be timed')
    kernel = kernel / kernel[size // 2]
    kernel.flags.writeable = False  # shared by every caller
    return kernel


def _exit_leakage(power, start, stop, exit_first, n, fs_hz, band_hz):
    """
    Return the band power the exit burst alone puts on ``power[start:stop]`` (before the exit).

    The burst (``power[exit_first:]``) seen through a zero-phase band reaches ahead of its onset
    by the band kernel's envelope: the bound is the largest burst sample times the kernel at
    the lag (coherent sums of a few samples stay within a small factor of it).
    """
    span = power.size - exit_first
    if span <= 0 or stop <= start:
        return np.zeros(max(stop - start, 0))
    size = int(min(1 << int(math.ceil(math.log2(2 * power.size + 2))), max(n, 64)))
    kernel = _band_kernel(size, fs_hz, band_hz)
    mid = size // 2
    lags = np.arange(start, stop)[:, None] - np.arange(exit_first, power.size)[None, :]
    inside = np.abs(lags) < mid
    weights = np.where(inside, kernel[np.clip(mid + lags, 0, size - 1)], 0.0)
    return (weights * power[exit_first:][None, :]).max(axis=1)


def _coherent_entry_of(mean_spec, mean_n, margin_n, size, fs_hz, low_hz, start, stop, pivot_s,
                       opt):
    """Return :func:`coherent_entry` for one coherent mean, or None when none stands out."""
    try:
        return coherent_entry(mean_spec, mean_n, slice(margin_n, margin_n + size), fs_hz,
                              low_hz, start, stop, pivot_s, opt.coherent_entry_level,
                              opt.coherent_floor_share, opt.coherent_broad,
                              opt.coherent_broad_level)
    except SignalError:
        return None


def _check_fallback_entry(mean_spec, entry_i, coherent_args, stop, opt):
    """
    Raise :class:`SignalError` unless a de-stress excursion follows a low-band entry reading.

    The fallback when the coherent mean shows no entry of its own: without such an excursion
    after the reading the gap is not resolved (a short spall at high speed whose de-stress
    and exit merge). ``coherent_args`` as for :func:`_coherent_entry_of`.
    """
    mean_n, margin_n, size, fs_hz, low_hz, start, last, pivot_s, _ = coherent_args
    pivot_n = max(1, int(round(pivot_s * fs_hz)))
    trace = entry_trace(mean_spec, mean_n, slice(margin_n, margin_n + size), fs_hz, low_hz,
                        start, stop, pivot_n, opt.coherent_floor_share)
    e0 = max(int(math.floor(entry_i)), 0)
    # (An excursion of its own: no pre-echo of the exit, :func:`first_own_excursion`.)
    near = np.flatnonzero(np.abs(trace.y[e0:min(stop, e0 + 2 * pivot_n + 2)])
                          >= opt.coherent_entry_level * trace.sigma)
    if first_own_excursion(trace, e0 + near, pivot_n, last + 1) is None:
        raise SignalError('no de-stress follows the entry reading before the exit: the '
                          f'entry-to-exit gap is not resolved at {fs_hz:g} Hz (it happens to '
                          'a short spall at high speed, whose events merge, to one outside the '
                          'load zone, where the element carries little load, and to some long '
                          "deep ones, whose entry the other elements' events bury)")


def _impact_at(burst, at, pivot_n, level, start, exit_onset, factor=2.0):
    """
    Whether the timing-band ensemble holds an impact at an entry reading ``at`` (index).

    The de-stress is a smooth load drop over about a pivot, with its response below the
    timing band (physics.md B; the caller asks for a pivot of at least 3 samples: at 25.6 kHz
    a one-sample pivot is a step, 2.2 x the level there, where a 3-sample one at 51.2 kHz
    gave 0.35 x); an arrival above ``level`` there, from a pivot before the reading (not
    before the window's ``start``) to half a pivot after it (the release comes later), that
    is no spread of the exit burst
    (:func:`_above_spread`, from ``exit_onset`` to its peak) is an impact: at light load and
    low speed a first exit touch, two milliseconds before the exit burst, was read as the
    entry of an 11 mm spall.
    """
    if not math.isfinite(at):
        return False
    a = max(int(math.floor(at)) - pivot_n, start)
    b = min(int(math.ceil(at)) + max(1, pivot_n // 2), int(math.floor(exit_onset)))
    return _floor_landing(burst, a, b, level, exit_onset, factor) is not None


def _ring_down_end(power, start, stop, hold_n, factor=sig.RING_DOWN_FACTOR):
    """
    Index where the previous pass's exit response has died out of ``power[start:stop]``.

    The search window opens a tenth of a period after the previous exit, whose low-band
    response may still ring there (5 % damping at 2 kHz: a 1.6 ms decay). When the window
    opens ``factor`` x above its median power, that ring-down lasts until the power stays
    under ``factor`` x the median for ``hold_n`` samples (its beats dip below it on the way),
    and no de-stress onset can be read inside it; else ``start``.
    """
    typical = float(np.median(power[start:stop]))
    if not power[start] > factor * typical:
        return start
    end = start
    for i in np.flatnonzero(power[start:stop] > factor * typical) + start:
        if i - end >= hold_n:
            return end
        end = i + 1
    return end if stop - end >= hold_n else stop


def _noise_power(values):
    """Robust mean noise power of a squared-magnitude sequence (median / ln 2, exponential)."""
    return float(np.median(values)) / math.log(2.0) + 1e-300


def _locate_entry(p_lo, start, stop, exit_i, n, fs_hz, entry_band, pivot_s, opt):
    """
    Return ``(entry_i, entry_snr)``: the de-stress onset in a low-band ensemble power ``p_lo``.

    The search runs over ``[start, stop)`` before the exit onset ``exit_i`` (samples of the
    ensemble window); raises :class:`SignalError` when no entry stands out.
    """
    noise_lo = _noise_power(p_lo[start:stop])
    region = p_lo[start:stop]
    # The exit impact has low-band content too, and the zero-phase band spreads it AHEAD of
    # the exit by the band kernel's own (acausal) envelope: low-band activity before the exit
    # that the exit's leakage explains is no de-stress candidate.
    leak = _exit_leakage(p_lo, start, stop, int(math.floor(exit_i)), n, fs_hz, entry_band)
    # Nor is the previous pass's burst, which may still ring at the window's start: the
    # candidates follow the first quiet sample (the intact rolling between the passes).
    quiet = np.flatnonzero(region < opt.onset_level * noise_lo)
    after = np.arange(region.size) >= (int(quiet[0]) if quiet.size else 0)
    own = after & (region > opt.leakage_factor * leak)
    if not np.any(own & (region > opt.entry_threshold * noise_lo)):
        # A short gap: the de-stress lies inside the exit's leakage (no separate candidate).
        own = after if np.any(after & (region > opt.entry_threshold * noise_lo)) else \
            np.ones(region.size, dtype=bool)
    strongest = start + int(np.argmax(np.where(own, region, 0.0)))
    entry_snr = float(p_lo[strongest] / noise_lo)
    # The entry is the EARLIEST strong low-band transient before the exit (the de-stress
    # response rings on until the exit): the first local maximum that is significant and of
    # the order of the strongest.
    floor = max(opt.entry_threshold * noise_lo, opt.entry_peak_fraction * p_lo[strongest])
    # Only the low-band activity connected to the exit counts (the de-stress response rings
    # on until the exit; gaps shorter than the pivot are bridged).
    connected = int(_burst_onset(p_lo, start, stop, opt.onset_level * noise_lo,
                                 max(2, int(round(pivot_s * fs_hz)))))
    peaks, _ = sps.find_peaks(region)
    # (Never later than the strongest candidate: a long spall's de-stress can stand alone,
    # before a quiet flight and a floor contact that are connected to the exit.)
    peaks = peaks[(region[peaks] >= floor) & own[peaks] & (peaks >= connected - start - 1)
                  & (peaks <= strongest - start)]
    if peaks.size:
        strongest = start + int(peaks[0])
    if not entry_snr >= opt.entry_threshold:  # (NaN: an empty or degenerate entry band)
        above = f'{10 * math.log10(entry_snr):.1f} dB' if entry_snr > 0 else 'nothing'
        raise SignalError(f'no entry (de-stress) event stands out before the exit impacts '
                          f'(strongest {above} above the noise)')
    # Onset of the de-stress transient: walk back from its first peak (bridging dips shorter
    # than the pivot) to the midpoint of its leading edge (half amplitude).
    entry_level = max(opt.onset_level * noise_lo, opt.onset_fraction * p_lo[strongest])
    entry_i = _burst_onset(p_lo, start, strongest + 1, entry_level,
                           max(1, int(round(opt.entry_bridge * pivot_s * fs_hz))))
    # A zero-phase band spreads a transient ahead of its onset by the lead of the band's own
    # (acausal) kernel at the same relative level (optional: at the edge midpoint it is nil).
    entry_i += opt.lead_correction * _kernel_lead_n(n, fs_hz, entry_band,
                                                    entry_level / p_lo[strongest])
    return entry_i, entry_snr


def detect_events(samples, fs_hz, period_s, options=None, whitened=None, impact_band_hz=None,
                  spectrum=None, impact_envelope=None):
    """
    Detect per-pass entry and exit events of an outer-race spall.

    Parameters
    ----------
    samples : array_like
        Raw vibration samples (any unit).
    fs_hz : float
        Sample rate, hertz.
    period_s : float
        Ball-pass period 1 / BPFO, seconds (the located BPFO, including slip).
    options : EventOptions, optional
        Detector tuning.
    whitened : numpy.ndarray, optional
        A pre-whitened version of ``samples`` (AR residual), to avoid recomputing it.
    impact_band_hz : tuple, optional
        The band of the impact envelope; chosen by the kurtogram when omitted.
    spectrum : numpy.ndarray, optional
        ``numpy.fft.rfft`` of ``whitened`` (reuse).
    impact_envelope : numpy.ndarray, optional
        The squared envelope of ``impact_band_hz`` (0.25 band taper), to reuse.

    Returns
    -------
    PassEvents
        Raises :class:`SignalError` when fewer than ``options.min_passes`` passes are found,
        when no entry event stands out, or when the gap is not resolvable at ``fs_hz``.

    """
    opt = options or EventOptions()
    x = np.asarray(samples, dtype=np.float64)
    if whitened is None:
        whitened, _ = sig.whiten(x)
    w = np.asarray(whitened, dtype=np.float64)
    n = w.size
    period_n = period_s * fs_hz
    expected = int(n // period_n)
    if period_n < 20:
        raise SignalError(f'pass period is {period_n:.1f} samples: the sample rate '
                          f'({fs_hz:g} Hz) is too low to time entry and exit events')
    if impact_band_hz is None:
        kurt = sig.fast_kurtogram(w, fs_hz, max_level=5, min_hz=0.1 * fs_hz)
        impact_band_hz = kurt.band_hz
    if spectrum is None:
        spectrum = sp_fft.rfft(w)
    pivot_s = opt.pivot_s if opt.pivot_s else 3e-4
    smooth_n = max(1, int(round(opt.smooth_s * fs_hz)))
    if impact_envelope is None:
        impact_envelope = sig.squared_envelope_rfft(spectrum, n, fs_hz, impact_band_hz, 0.25)
    e_hi = sig.smooth_hann(impact_envelope, smooth_n)
    # The de-stress lasts about pivot_s: its response lies below ~2 / pivot_s, and below the
    # impact band (physics.md B: step-like, low frequency).
    low_top = opt.low_band_max_hz or min(opt.low_band_cycles / pivot_s, 0.45 * fs_hz)
    low_top = min(low_top, max(impact_band_hz[0], 0.1 * fs_hz))
    entry_band = (max(4.0 / period_s, 0.05 * low_top), low_top)
    lo_c = sig.analytic_band_rfft(spectrum, n, fs_hz, entry_band, 0.25)
    # Timing of the exit onset needs a resolution finer than the pivot: the impact band,
    # widened to at least 4 / pivot_s and a quarter of the sample rate about its centre
    # (above the entry band).
    # (The impact band lies above the de-stress band, physics.md B, F8: when spectral kurtosis
    # picked a lower band, the whole band above the entry band is used.)
    centre = 0.5 * (impact_band_hz[0] + impact_band_hz[1])
    width = max(impact_band_hz[1] - impact_band_hz[0], 4.0 / pivot_s, 0.25 * fs_hz)
    timing_band = (max(low_top, centre - 0.5 * width), min(0.5 * fs_hz, centre + 0.5 * width))
    if timing_band[1] - timing_band[0] < 0.5 * width:
        timing_band = (low_top, 0.5 * fs_hz)
    e_t = sig.smooth_hann(sig.squared_envelope_rfft(spectrum, n, fs_hz, timing_band, 0.25),
                          smooth_n)
    e_hi_median = float(np.median(e_hi))
    impacts = locate_impacts(e_hi, fs_hz, period_s, opt.pass_tolerance, e_hi_median)
    if impacts.size < opt.min_passes:
        raise SignalError(f'found {impacts.size} impacts (expected about {expected}): '
                          f'need at least {opt.min_passes} passes')
    # A real impact train is periodic and stands well above the envelope's noise (the largest
    # of ~one period of Gaussian-noise envelope samples is only ~ln(period) times its mean).
    ratio = np.diff(impacts) / period_n
    periodic = np.abs(ratio - np.round(ratio)) < opt.pass_tolerance * np.maximum(
        np.round(ratio), 1)
    contrast = float(np.median(e_hi[np.rint(impacts).astype(int)]) / (e_hi_median + 1e-300))
    if periodic.mean() < 0.6 or contrast < 2.5 * math.log(period_n):
        raise SignalError(f'no clear impact train at the pass period ({100 * periodic.mean():.0f}'
                          f' % periodic intervals, impact contrast {contrast:.1f})')
    # How far the timing band's burst may lie from the located impact (the kurtogram band may
    # peak a little later than the burst in the wider timing band).
    reach = int(round((2.0 * pivot_s + 0.05 * period_s) * fs_hz))
    post_n = max(4, int(round(2.0 * pivot_s * fs_hz)))  # the window after each impact
    impacts = _onto_high_band_burst(impacts, e_t, period_n, reach, post_n)
    # Window before each impact: clear of the previous pass's impact (slip included).
    intervals_n = np.diff(impacts)
    single = intervals_n[intervals_n < 1.5 * period_n]
    if single.size >= 4:
        slip_n = sig.robust_sd(single)
        interval_n = float(np.median(single))
    else:
        slip_n, interval_n = 0.0, period_n
    pre_n = int(min(opt.max_gap_fraction * interval_n, interval_n - 3.0 * slip_n))
    if pre_n < 8:  # the located impacts are no steady train (another impact source among them)
        raise SignalError(f'the pass intervals scatter by {slip_n:.0f} samples of '
                          f'{interval_n:.0f}: no window before the impacts is clear of the '
                          'previous pass (impacts of another source, or a speed that varies)')
    offsets = np.arange(-pre_n, post_n + 1)
    idx0 = np.rint(impacts).astype(int)
    ok = (idx0 - pre_n >= 0) & (idx0 + post_n < n)
    idx0 = idx0[ok]
    if idx0.size < opt.min_passes:
        raise SignalError(f'only {idx0.size} complete passes in the recording: need at least '
                          f'{opt.min_passes}')
    grid = idx0[:, None] + offsets[None, :]
    delays = np.zeros(idx0.size)
    if opt.coherent:
        # Sub-sample alignment of the passes on their own impact waveform: the ensembles below
        # are then sharp to about one sample, where the located envelope peaks scatter by
        # several (impact-to-impact jitter of the envelope maximum under noise).
        align_n = max(8, int(round(2.0 * pivot_s * fs_hz)) + 4)
        delays = fractional_delays(w, idx0, min(align_n, pre_n), min(align_n + 4, post_n))
        shift = np.rint(delays).astype(int)
        ok_shift = (idx0 + shift - pre_n >= 0) & (idx0 + shift + post_n < n)
        shift = np.where(ok_shift, shift, 0)
        delays = np.where(ok_shift, delays, 0.0)
        grid = grid + shift[:, None]
        delays = delays - shift
        idx0 = idx0 + shift
    ens_hi = e_t[grid].mean(axis=0)
    i_peak = int(np.searchsorted(offsets, 0))
    # The main impact in the timing band, near the located one.
    lo_i = max(0, i_peak - reach)
    i_peak = lo_i + int(np.argmax(ens_hi[lo_i:i_peak + min(reach, post_n) + 1]))
    # The previous pass's burst tail: the ensemble falls from the window's start.
    start = 0
    while start < i_peak - 1 and ens_hi[start + 1] < ens_hi[start]:
        start += 1
    quiet_n = max(2, int(round(1.5 * pivot_s * fs_hz)))
    # Noise of the (averaged) impact envelope before the burst (robust to the entry).
    pre_hi = ens_hi[start:max(start + 8, i_peak - 2 * quiet_n)]
    base_hi = float(np.median(pre_hi))
    sd_hi = sig.robust_sd(pre_hi, base_hi) + 1e-300
    level_hi = base_hi + max(opt.exit_threshold * sd_hi,
                             opt.exit_relative_level * (ens_hi[i_peak] - base_hi))
    # Exit marker: onset of the re-stress burst (first corner contact), read from the ensemble.
    burst_i = _burst_onset(ens_hi, start, i_peak, level_hi, quiet_n)
    burst = _Burst(ens_hi, i_peak, base_hi, _band_kernel(min(n, 1 << 12), fs_hz, timing_band),
                   opt.exit_lead_correction, opt.exit_deconvolve,
                   _arrivals(ens_hi, burst_i, i_peak, level_hi))
    exit_k = _past_sidelobes(burst, burst.parts)
    exit_i = _exit_onset(burst, exit_k)
    # Entry: the complex low-band ensemble (coherent average) before the exit onset.
    guard_n = max(1, int(round(0.5 / entry_band[1] * fs_hz)))
    stop = int(math.floor(exit_i)) - guard_n
    if stop - start < 8:
        raise SignalError('entry and exit events overlap: the defect is too short for the '
                          'sample rate to time')
    margin_n = max(16, int(0.25 * period_n))
    coherent_args = (pre_n + post_n + 1 + 2 * margin_n, margin_n, offsets.size, fs_hz,
                     entry_band[0], start, int(math.floor(exit_i)) - 1, pivot_s, opt)
    pivot_n = int(round(pivot_s * fs_hz))

    def read_entry(idx, idx_delays, entry_opt=opt):
        """Read the entry in the ensembles of passes ``idx`` (sub-sample ``idx_delays``)."""
        rows = lo_c[idx[:, None] + offsets[None, :]]
        mean_lo = rows.mean(axis=0)
        power_lo = np.abs(mean_lo) ** 2
        at, snr = _locate_entry(power_lo, start, stop, exit_i, n, fs_hz, entry_band, pivot_s,
                                entry_opt)
        parts = None
        if opt.coherent:
            # The de-stress onset from the coherent mean of the aligned passes, where the
            # noise has fallen by their number (the low-band reading above remains the gate
            # that an entry stands out, and the fallback).
            parts, _ = coherent_mean_spectrum(
                w, idx, idx_delays, pre_n + margin_n, post_n + 1 + margin_n,
                parts=(slice(None), slice(0, None, 2), slice(1, None, 2)))
            coherent = _coherent_entry_of(parts[0], *coherent_args)
            if coherent is None:
                _check_fallback_entry(parts[0], at, coherent_args, stop, opt)
            at = coherent if coherent is not None else at
        if at < _ring_down_end(power_lo, start, stop,
                               max(8, int(0.5 * fs_hz / entry_band[0]))):
            raise SignalError("the entry reading lies in the previous pass's exit ring-down: "
                              'the entry-to-exit gap is not resolved (a short spall whose '
                              'de-stress merges with its exit)')
        if pivot_n >= 3 and _impact_at(burst, at, pivot_n, level_hi, start,
                                       exit_i - quiet_n):
            raise SignalError('the entry reading is an impact in the timing band, not a '
                              'de-stress: the entry is not resolved (at light load a first '
                              'exit touch can stand out more than the de-stress)')
        return at, snr, rows, mean_lo, power_lo, parts

    def alignment(at):
        """Return the :class:`EntryAlignment` of the window before the exits for entry ``at``."""
        gap_s = (exit_i - at) / fs_hz
        return entry_alignment(w, fs_hz, (idx0 + offsets[0] + exit_i + delays) / fs_hz,
                               gap_s, pivot_s + 0.05 * interval_n / fs_hz,
                               min(2.0 * pivot_s, 0.5 * gap_s))

    def keeps_time_with_next(at):
        """Tell whether the window before the exits keeps time with the next exit."""
        jitter = alignment(at)
        return jitter is not None and jitter.keeps_time_with_next

    entry_idx, entry_delays, aligned_on_next, entry_opt = idx0, delays, False, opt
    kept = slice(None)  # the passes used, of the complete ones
    own_error = None
    try:
        reading = read_entry(idx0, delays)
    except SignalError as error:
        reading, own_error = None, error
    if reading is None or keeps_time_with_next(reading[0]):
        # A spall longer than one element spacing: the entry before exit k is element k + 1's,
        # which keeps time with the NEXT exit (physics.md A4, each element's own slip jitter;
        # bearing_health.element_jitter); aligned on exit k two elements' jitter smears it.
        step_n = int(round(interval_n))
        has_next = np.flatnonzero((np.abs(np.diff(idx0) - interval_n) < 0.3 * interval_n)
                                  & (idx0[1:] - step_n - pre_n >= 0)
                                  & (idx0[1:] - step_n + post_n < n))
        next_reading = None
        if opt.coherent and has_next.size >= opt.min_passes:
            # (The whole-sample step's remainder goes into the sub-sample delays.)
            next_idx = idx0[has_next + 1] - step_n
            next_delays = delays[has_next + 1] + (step_n - interval_n)
            next_opt = replace(opt, entry_threshold=opt.entry_threshold_next)
            try:
                next_reading = read_entry(next_idx, next_delays, next_opt)
            except SignalError:
                pass
        jitter = alignment(next_reading[0]) if next_reading is not None else None
        # With no entry standing out on the own exit, one on the next exit whose window
        # coheres better there is taken short of the vote's margins (a shorter spall's entry
        # keeps its own exit's time: 200 random shorter spalls never did; 21 of 150 longer
        # ones were sized so, none had been).
        if jitter is not None and (jitter.keeps_time_with_next
                                   or (reading is None and jitter.contrast_db < 0.0)):
            reading, aligned_on_next, entry_opt = next_reading, True, next_opt
            entry_idx, entry_delays, kept = next_idx, next_delays, has_next
            idx0, delays, grid = idx0[has_next], delays[has_next], grid[has_next]
        elif reading is None:
            raise own_error
    entry_i, entry_snr, rows_lo, ens_lo, p_lo, means = reading
    landing_i = None
    # (The release and a floor landing are the exiting element's own events: an entry read on
    # the next exit belongs to another element.)
    if opt.release_s and not aligned_on_next:
        moved = _past_release(exit_k, exit_i, entry_i, burst, opt.release_s * fs_hz,
                              (opt.release_s if opt.release_min_s is None
                               else opt.release_min_s) * fs_hz)
        if moved != (exit_k, None):
            exit_i = _exit_onset(burst, *moved)
        # A landing: after the release (and its transient), clear of the exit burst's onset.
        release_n = opt.release_s * fs_hz
        landing_i = _floor_landing(burst, entry_i + release_n + _release_tolerance_n(release_n),
                                   exit_i - quiet_n, level_hi)
    exit_shift_n = float(offsets[0]) + exit_i
    ensemble_gap_n = exit_i - entry_i
    if ensemble_gap_n < opt.min_gap_samples:
        raise SignalError(f'entry-to-exit gap is {ensemble_gap_n:.1f} samples: not resolvable '
                          f'at {fs_hz:g} Hz')
    # Per pass: refine both events by cross-correlating with the ensemble templates.
    half_n = max(2, int(round(0.5 * pivot_s * fs_hz)))
    e0 = int(round(entry_i))
    seg = slice(max(0, e0 - half_n), min(stop + guard_n, e0 + 4 * half_n))
    template = ens_lo[seg]
    lags = np.arange(-half_n, half_n + 1)
    entry_lag = np.zeros(idx0.size)
    exit_lag = np.zeros(idx0.size)
    good = np.ones(idx0.size, dtype=bool)
    refine = [(rows_lo, template, seg, entry_lag, True)]
    if opt.coherent:
        exit_lag[:] = delays
    else:
        x0 = int(round(exit_i))
        seg_hi = slice(max(0, x0 - half_n), min(offsets.size, i_peak + half_n))
        refine.append((e_t[grid] - base_hi, ens_hi[seg_hi] - base_hi, seg_hi, exit_lag, False))
    for rows, tmpl, part, lag_out, complex_rows in refine:
        ok_lags = lags[(part.start + lags >= 0) & (part.stop + lags <= offsets.size)]
        if ok_lags.size == 0 or tmpl.size == 0:
            continue
        a = part.start + ok_lags[0]
        span = rows[:, a:part.stop + ok_lags[-1]]
        windows = np.lib.stride_tricks.sliding_window_view(span, tmpl.size, axis=1)
        corr = windows @ np.conj(tmpl) if complex_rows else windows @ tmpl
        corr = np.real(corr)
        best = np.argmax(corr, axis=1)
        lag_out[:] = ok_lags[best]
        if complex_rows:
            good = corr[np.arange(best.size), best] > 0.0
    exits = (idx0 + exit_shift_n + exit_lag) / fs_hz
    entries = np.where(good, (entry_idx + offsets[0] + entry_i + entry_lag) / fs_hz, np.nan)
    # Each entry's gap to the exit it keeps time with (the next one, a period on, when the
    # entry was read aligned on it), less the alignment's step: its scatter is one element's.
    own_exits = exits if not aligned_on_next else (
        (entry_idx + exit_shift_n + entry_delays) / fs_hz)
    gaps = (own_exits - entries)[good]
    if gaps.size < opt.min_passes:
        raise SignalError(f'only {gaps.size} passes with a usable entry event: need at least '
                          f'{opt.min_passes}')
    mad = sig.robust_sd(gaps)
    # Consistency: the same entry search on the odd and on the even passes' ensembles.
    halves = []
    for k, part in enumerate((slice(0, None, 2), slice(1, None, 2))):
        half = None
        if opt.coherent:
            half = _coherent_entry_of(means[1 + k], *coherent_args)
        if half is None:
            p_half = np.abs(rows_lo[part].mean(axis=0)) ** 2
            try:
                half = _locate_entry(p_half, start, stop, exit_i, n, fs_hz, entry_band,
                                     pivot_s, entry_opt)[0]
            except SignalError:
                half = np.inf
        halves.append(half)
    half_disagreement_n = abs(halves[0] - halves[1])
    strengths = e_hi[np.rint(impacts[ok]).astype(int)][kept]
    intervals = np.diff(impacts) / fs_hz
    return PassEvents(
        exit_times_s=exits, entry_times_s=entries, gap_s=float(ensemble_gap_n / fs_hz),
        gap_spread_s=mad,
        period_s=float(np.median(intervals[intervals < 1.5 * period_s]))
        if np.any(intervals < 1.5 * period_s) else period_s,
        impact_band_hz=tuple(float(v) for v in impact_band_hz),
        entry_band_hz=tuple(float(v) for v in entry_band),
        passes_expected=expected,
        floor_landing_s=None if landing_i is None else float((landing_i - entry_i) / fs_hz),
        diagnostics={'entry_snr': entry_snr, 'ensemble_low': p_lo, 'ensemble_impact': ens_hi,
                     'half_disagreement_s': half_disagreement_n / fs_hz,
                     'consistent': bool(half_disagreement_n <= max(3.0,
                                                                   0.15 * ensemble_gap_n)),
                     'ensemble_offsets_s': offsets / fs_hz,
                     'entry_aligned_on_next_exit': aligned_on_next,
                     'exit_offset_s': exit_shift_n / fs_hz,
                     'impact_snr_db': float(10 * math.log10(np.median(strengths)
                                                            / (e_hi_median + 1e-300)))})
