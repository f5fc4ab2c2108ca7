"""
Per-pass entry (de-stress) and exit (impact) events of rolling elements over an outer-race spall.

Physics.md B and C1: after AR pre-whitening both the step-like, low-frequency entry response and
the impulsive exit response show as pulses (AR-inverse-filtration paper; Sawalhi & Randall
2011). The exit impact dominates the impact band chosen by spectral kurtosis, so each pass is
located on it; the passes are then aligned on their own exit (which removes slip, physics.md
A4) and the entry is found as the dominant pulse of the pass-wise median of the low-band
squared envelope before the exit, then refined pass by pass. Median and MAD aggregation keeps
missing passes and outliers from moving the answer.
"""

from dataclasses import dataclass, field
import math

from bearing_health import signal as sig
from bearing_health.errors import SignalError
import numpy as np
from scipy import signal as sps

MIN_PASSES = 8


@dataclass(frozen=True)
class EventOptions:
    """
    Tuning of the event detector (dimensionless unless the name has a unit).

    ``min_gap_fraction``: smallest entry-to-exit gap searched, as a fraction of the pass
    period (the exit pulse's own width is excluded by ``guard_s``). ``max_gap_fraction``: the
    largest. ``pass_tolerance``: allowed deviation of a pass interval from a multiple of the
    period (slip). ``refine_window_fraction``: half-width of the per-pass entry search around
    the ensemble entry, as a fraction of the period.
    """

    min_gap_fraction: float = 0.0
    max_gap_fraction: float = 0.92
    guard_s: float = 6e-5
    pass_tolerance: float = 0.12
    refine_window_fraction: float = 0.08
    smooth_s: float = 2.5e-5
    low_band_max_hz: float = None
    min_passes: int = MIN_PASSES


@dataclass
class PassEvents:
    """
    Entry and exit times of every detected pass, and the aggregate gap.

    Attributes
    ----------
    exit_times_s, entry_times_s : numpy.ndarray
        Per-pass impact and entry times, seconds from the first sample (entry NaN where a pass
        gave no usable entry).
    gap_s : float
        Aggregate entry-to-exit time read from the pass-aligned median envelope, seconds.
    gap_spread_s : float
        Robust spread (1.4826 MAD) of the per-pass gaps, seconds.
    ensemble_gap_s : float
        The gap read from the pass-aligned median envelope, seconds.
    period_s : float
        Mean pass period, seconds.
    impact_band_hz, entry_band_hz : tuple
        Bands of the exit and entry envelopes, hertz.
    exit_strength, entry_strength : numpy.ndarray
        Per-pass peak squared-envelope values (impact band / entry band).
    passes_expected : int
        Number of passes the recording should contain at the pass period.
    diagnostics : dict
        Other figures (ensemble waveforms, SNR).

    """

    exit_times_s: np.ndarray
    entry_times_s: np.ndarray
    gap_s: float
    gap_spread_s: float
    ensemble_gap_s: float
    period_s: float
    impact_band_hz: tuple
    entry_band_hz: tuple
    exit_strength: np.ndarray
    entry_strength: np.ndarray
    passes_expected: int
    diagnostics: dict = field(default_factory=dict)

    @property
    def passes_used(self):
        """Return the number of passes with both events."""
        return int(np.count_nonzero(np.isfinite(self.entry_times_s)))

    @property
    def gaps_s(self):
        """Per-pass entry-to-exit gaps, seconds (finite entries only)."""
        ok = np.isfinite(self.entry_times_s)
        return self.exit_times_s[ok] - self.entry_times_s[ok]


def _smooth(x, n):
    if n <= 1:
        return x
    kernel = np.hanning(n + 2)[1:-1]
    return np.convolve(x, kernel / kernel.sum(), mode='same')


def _parabolic(y, i):
    if 0 < i < y.size - 1:
        a, b, c = y[i - 1], y[i], y[i + 1]
        denom = a - 2 * b + c
        if denom < 0:
            return i + 0.5 * (a - c) / denom
    return float(i)


def locate_impacts(envelope, fs_hz, period_s, tolerance=0.12):
    """
    Find one impact per pass in a smoothed squared envelope; return sample positions (float).

    Peaks at least 0.6 period apart; a peak is kept when it stands above a robust noise level
    and its distance to a neighbour is near a whole number of periods (missing passes allowed).
    """
    distance = max(1, int(0.6 * period_s * fs_hz))
    peaks, props = sps.find_peaks(envelope, distance=distance)
    if peaks.size == 0:
        return np.array([])
    heights = envelope[peaks]
    floor = np.median(envelope)
    strong = np.sort(heights)[::-1][:max(1, heights.size // 2)]
    threshold = max(4.0 * floor, 0.2 * float(np.median(strong)))
    peaks = peaks[heights > threshold]
    if peaks.size < 2:
        return peaks.astype(float)
    # Keep peaks whose neighbour lies near a multiple of the period (slip and missing passes).
    period_n = period_s * fs_hz
    keep = np.zeros(peaks.size, dtype=bool)
    for i in range(peaks.size):
        for j in (i - 1, i + 1):
            if 0 <= j < peaks.size:
                ratio = abs(peaks[j] - peaks[i]) / period_n
                if round(ratio) >= 1 and abs(ratio - round(ratio)) < tolerance * round(ratio):
                    keep[i] = True
    peaks = peaks[keep]
    return np.array([_parabolic(envelope, int(p)) for p in peaks])


def detect_events(samples, fs_hz, period_s, options=None, whitened=None, impact_band_hz=None):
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

    Returns
    -------
    PassEvents
        Raises :class:`SignalError` when fewer than ``options.min_passes`` passes are found.

    """
    opt = options or EventOptions()
    x = np.asarray(samples, dtype=np.float64)
    if whitened is None:
        whitened, _ = sig.whiten(x)
    w = whitened
    n = w.size
    period_n = period_s * fs_hz
    expected = int(n // period_n)
    if period_n < 20:
        raise SignalError(f'pass period is {period_n:.1f} samples: the sample rate '
                          f'({fs_hz:g} Hz) is too low to time entry and exit events')
    if impact_band_hz is None:
        kurt = sig.fast_kurtogram(w, fs_hz, max_level=5, min_hz=0.1 * fs_hz)
        impact_band_hz = kurt.band_hz
    spectrum = np.fft.fft(w)
    smooth_n = max(1, int(round(opt.smooth_s * fs_hz)))
    e_hi = _smooth(np.abs(sig.analytic_band(w, fs_hz, impact_band_hz, spectrum)) ** 2,
                   smooth_n)
    low_top = opt.low_band_max_hz or 0.5 * fs_hz
    entry_band = (0.0, low_top)
    e_lo = _smooth(np.abs(sig.analytic_band(w, fs_hz, entry_band, spectrum)) ** 2, smooth_n)
    impacts = locate_impacts(e_hi, fs_hz, period_s, opt.pass_tolerance)
    if impacts.size < opt.min_passes:
        raise SignalError(f'found {impacts.size} impacts (expected about {expected}): '
                          f'need at least {opt.min_passes} passes')
    # A real impact train is periodic and stands well above the envelope's noise (the largest
    # of ~one period of Gaussian-noise envelope samples is only ~ln(period) times its mean).
    ratio = np.diff(impacts) / period_n
    periodic = np.abs(ratio - np.round(ratio)) < opt.pass_tolerance * np.maximum(
        np.round(ratio), 1)
    contrast = float(np.median(e_hi[np.rint(impacts).astype(int)]) / (np.median(e_hi) + 1e-300))
    if periodic.mean() < 0.6 or contrast < 2.5 * math.log(period_n):
        raise SignalError(f'no clear impact train at the pass period ({100 * periodic.mean():.0f}'
                          f' % periodic intervals, impact contrast {contrast:.1f})')
    # Exit time = peak of the zero-phase impact envelope (symmetric about the impulse).
    exit_times = impacts / fs_hz
    # Ensemble of the low-band envelope aligned on each exit, normalised per pass.
    guard_n = max(2, int(round(opt.guard_s * fs_hz)))
    lo_n = max(guard_n + 1, int(opt.min_gap_fraction * period_n))
    hi_n = int(opt.max_gap_fraction * period_n)
    offsets = np.arange(-hi_n, guard_n + 1)
    rows, ok_idx = [], []
    for k, p in enumerate(impacts):
        idx = np.rint(p).astype(int) + offsets
        if idx[0] < 0 or idx[-1] >= n:
            continue
        seg = e_lo[idx]
        scale = np.median(seg) + 1e-300
        rows.append(seg / scale)
        ok_idx.append(k)
    if len(rows) < opt.min_passes:
        raise SignalError(f'only {len(rows)} complete passes in the recording: need at least '
                          f'{opt.min_passes}')
    rows = np.array(rows)
    ensemble = np.median(rows, axis=0)
    # The exit pulse's own leading skirt: walk back from the exit while the ensemble falls.
    i0 = int(np.searchsorted(offsets, 0))
    tidy = _smooth(ensemble, 3)
    i0 = max(0, i0 - guard_n) + int(np.argmax(tidy[max(0, i0 - guard_n):i0 + guard_n + 1]))
    foot = i0
    while foot > 0 and tidy[foot - 1] < tidy[foot]:
        foot -= 1
    # Exit marker: leading-edge half height of the exit pulse (the impact onset; the decay of
    # the excited resonance only follows it).
    half_level = 0.5 * (ensemble[i0] + ensemble[foot])
    edge = i0
    while edge > foot and ensemble[edge - 1] > half_level:
        edge -= 1
    if edge > 0 and ensemble[edge] != ensemble[edge - 1]:
        exit_shift_n = offsets[edge] - (ensemble[edge] - half_level) / (
            ensemble[edge] - ensemble[edge - 1])
    else:
        exit_shift_n = float(offsets[edge])
    lo_n = max(lo_n, -int(offsets[foot]) + 1)
    # ... and the decaying tail of the previous pass's exit at the start of the window.
    start = 0
    while start < foot and tidy[start + 1] < tidy[start]:
        start += 1
    hi_n = min(hi_n, -int(offsets[start]) - 1)
    # The previous pass's exit sits one interval back, spread by slip: keep clear of it.
    intervals_n = np.diff(impacts)
    single = intervals_n[intervals_n < 1.5 * period_n]
    if single.size >= 4:
        slip_n = 1.4826 * float(np.median(np.abs(single - np.median(single))))
        hi_n = min(hi_n, int(np.median(single) - 3.0 * slip_n - 2 * (i0 - foot) - guard_n))
    search = (offsets <= -lo_n) & (offsets >= -hi_n)
    if np.count_nonzero(search) < 3:
        raise SignalError('entry and exit events overlap: the defect is too short for the '
                          'sample rate to time')
    background = float(np.median(ensemble[search]))
    spread = 1.4826 * float(np.median(np.abs(ensemble[search] - background))) + 1e-300
    i_best = int(np.argmax(np.where(search, ensemble, -np.inf)))
    # Self-consistency: the entry read from the odd and the even passes separately.
    halves = []
    for part in (rows[0::2], rows[1::2]):
        half_ens = np.median(part, axis=0)
        halves.append(float(offsets[int(np.argmax(np.where(search, half_ens, -np.inf)))]))
    half_disagreement_n = abs(halves[0] - halves[1])
    entry_snr = (ensemble[i_best] - background) / spread
    ensemble_gap_n = exit_shift_n - (offsets[0] + _parabolic(ensemble, i_best))
    # Per pass: the entry pulse near the ensemble entry.
    half = max(2, int(opt.refine_window_fraction * period_n))
    entries = np.full(impacts.size, np.nan)
    entry_strength = np.full(impacts.size, np.nan)
    for row, k in zip(rows, ok_idx):
        centre = i_best
        lo = max(0, centre - half)
        hi = min(int(np.count_nonzero(offsets <= -lo_n)), centre + half + 1)
        if hi - lo < 3:
            continue
        j = lo + int(np.argmax(row[lo:hi]))
        local_bg = np.median(row[search])
        if row[j] <= local_bg:
            continue
        gap_n = exit_shift_n - (offsets[0] + _parabolic(row, j))
        entries[k] = (impacts[k] + exit_shift_n - gap_n) / fs_hz
        entry_strength[k] = row[j]
    # Exit times move to the impact onset found in the ensemble.
    exit_times = exit_times + exit_shift_n / fs_hz
    ok = np.isfinite(entries)
    gaps = (exit_times - entries)[ok]
    if gaps.size < opt.min_passes:
        raise SignalError(f'only {gaps.size} passes with a usable entry event: need at least '
                          f'{opt.min_passes}')
    # The pass-aligned median is the estimate (robust at low SNR); the per-pass gaps give the
    # spread.
    median_gap = float(ensemble_gap_n / fs_hz)
    mad = 1.4826 * float(np.median(np.abs(gaps - np.median(gaps))))
    strengths = np.array([e_hi[int(round(p))] for p in impacts])
    intervals = np.diff(impacts) / fs_hz
    return PassEvents(
        exit_times_s=exit_times, entry_times_s=entries, gap_s=median_gap, gap_spread_s=mad,
        ensemble_gap_s=float(ensemble_gap_n / fs_hz),
        period_s=float(np.median(intervals[intervals < 1.5 * period_s]))
        if np.any(intervals < 1.5 * period_s) else period_s,
        impact_band_hz=tuple(float(v) for v in impact_band_hz),
        entry_band_hz=tuple(float(v) for v in entry_band),
        exit_strength=strengths, entry_strength=entry_strength, passes_expected=expected,
        diagnostics={'entry_snr': float(entry_snr), 'ensemble': ensemble,
                     'half_disagreement_s': half_disagreement_n / fs_hz,
                     'consistent': bool(half_disagreement_n <= max(3.0, 0.1 * ensemble_gap_n)),
                     'ensemble_offsets_s': offsets / fs_hz,
                     'impact_snr_db': float(10 * math.log10(np.median(strengths)
                                                            / (np.median(e_hi) + 1e-300)))})
