# noqa: A005 (the module name is the project layout's; it is never imported bare)
"""
Signal processing for bearing diagnostics: checks, pre-whitening, band selection, envelopes.

Pipeline of physics.md C1 (Randall & Antoni 2011, MSSP 25; Sawalhi & Randall 2008):
AR pre-whitening (linear-prediction residual, order by AIC), spectral-kurtosis band selection
(Antoni's fast kurtogram, 1/3-binary tree computed in the frequency domain), the squared envelope
via the inverse FFT of the one-sided band spectrum ("Modern envelope analysis"), the
squared-envelope spectrum. (No order tracking: the passes are aligned on their own impacts,
:mod:`bearing_health.events`.) Functions take arrays and a sample rate (hertz) and return
arrays; no hidden state.
"""

from dataclasses import dataclass
import functools
import math

from bearing_health.errors import SignalError
import numpy as np
from scipy import fft as sp_fft
from scipy import signal as sps

MIN_SAMPLES = 256
# Largest sample magnitude accepted: squares and FFT sums of 1e9 such samples stay finite.
MAX_ABS_SAMPLE = 1e100
# The smallest peak amplitude analysed (any unit; below it the AR fit's AIC underflows).
MIN_ABS_SAMPLE = 1e-30
# A window that opens this many times above its median power opens in an event's ring-down.
RING_DOWN_FACTOR = 10.0
# An isolated sample this many times further from the median than its four neighbours, this
# many robust standard deviations out and this many times any other sample is a glitch
# (:func:`repair_glitches`).
GLITCH_NEIGHBOUR_RATIO = 12.0
GLITCH_SIGMAS = 10.0
GLITCH_PEAK_RATIO = 2.0


def robust_sd(x, centre=None):
    """Return 1.4826 x the median absolute deviation of ``x`` from ``centre`` (its median)."""
    x = np.asarray(x, dtype=np.float64)
    centre = float(np.median(x)) if centre is None else centre
    return 1.4826 * float(np.median(np.abs(x - centre)))


def check_signal(samples, fs_hz, min_samples=MIN_SAMPLES, clip_fraction=0.005):
    """
    Validate a 1-D vibration signal; return it as float64 or raise :class:`SignalError`.

    Rejects: no samples or non-numeric ones, complex samples, several channels in one array
    (an (N, 2) array is no channel: one must be chosen), non-finite samples, amplitudes whose
    power overflows, too few samples, a constant signal, and a clipped signal (more than
    ``clip_fraction`` of the samples sitting on the extreme values).
    """
    if fs_hz is None or not np.isfinite(fs_hz) or fs_hz <= 0:
        raise SignalError(f'fs_hz = {fs_hz!r}: the sample rate must be a positive number')
    raw = np.asarray(samples)
    if raw.dtype.kind not in 'iuf':
        raise SignalError(f'signal samples are of type {raw.dtype} ({raw.dtype.kind!r}): they '
                          'must be real numbers (one channel of vibration)')
    if sum(size > 1 for size in raw.shape) > 1:
        raise SignalError(f'signal has shape {raw.shape}: give one channel (a 1-D array)')
    x = raw.astype(np.float64).reshape(-1)
    if x.size < min_samples:
        raise SignalError(f'signal has {x.size} samples: need at least {min_samples}')
    # One pass each for the extremes: a NaN or inf sample makes one of them non-finite.
    top, bottom = x.max(), x.min()
    if not (np.isfinite(top) and np.isfinite(bottom)):
        bad = int(np.count_nonzero(~np.isfinite(x)))
        raise SignalError(f'signal has {bad} non-finite samples (NaN/inf)')
    reach = max(float(top), -float(bottom))
    if reach > MAX_ABS_SAMPLE:
        raise SignalError(f'signal reaches {reach:.3g}: samples must lie within '
                          f'+-{MAX_ABS_SAMPLE:g} (their power would overflow; rescale the signal)')
    spread = float(top - bottom)
    if spread <= 1e-12 * reach:  # (relative: a tiny but varying signal is analysed)
        raise SignalError('signal is constant: nothing to analyse')
    if reach < MIN_ABS_SAMPLE:  # (the ceiling's mirror: the whitening's AIC underflows there)
        raise SignalError(f'signal reaches only {reach:.3g}: below {MIN_ABS_SAMPLE:g} (a dead '
                          'channel, or units scaled away; rescale the signal)')
    tol = 1e-9 * spread
    at_rails = np.count_nonzero(x >= top - tol) + np.count_nonzero(x <= bottom + tol)
    if at_rails > max(4, clip_fraction * x.size):
        raise SignalError(f'signal looks clipped: {at_rails} samples sit on its extreme values')
    return x


def repair_glitches(x, ratio=GLITCH_NEIGHBOUR_RATIO, sigmas=GLITCH_SIGMAS,
                    peak_ratio=GLITCH_PEAK_RATIO, screened=32):
    """
    Return ``(x, count)``: isolated one-sample spikes replaced by their neighbours' mean.

    A glitch (a dropped bit, a connector spike) stands ``sigmas`` robust standard deviations
    from the median (1.4826 MAD, at least half the standard deviation: quantised data has a
    MAD of 0), ``ratio`` times further than any of its four neighbours and ``peak_ratio``
    times further than any sample that is not such a spike. The last is the protection of
    real events: an impact sampled at a sub-sample time through an anti-alias filter is
    nearly one sample too (its neighbours about a tenth of it), but a fault repeats it, so
    none stands twice over the others; one glitch would otherwise own the kurtogram and the
    envelope spectrum and hide a fault. Only the ``screened`` samples furthest out are looked
    at (more, while all of those are spikes); the centre and the spread come from every
    eighth sample (a screening level, not an estimate).
    """
    n = x.size
    if n < max(5, screened):
        return x, 0
    coarse = x[::8]
    centre = float(np.median(coarse))
    sigma = max(robust_sd(coarse, centre), 0.5 * float(np.std(coarse)))
    dev = np.abs(x - centre)
    while True:
        top = np.argpartition(dev, n - screened)[n - screened:]
        top = top[np.argsort(dev[top])[::-1]]  # furthest out first
        spikes, others = [], []
        for i in top:
            near = dev[max(i - 2, 0):i + 3]
            is_spike = (2 <= i < n - 2 and dev[i] > sigmas * sigma
                        and dev[i] > ratio * max(near[0], near[1], near[3], near[4]))
            (spikes if is_spike else others).append(i)
        if others or screened == n:
            break
        screened = min(n, 4 * screened)
    if not spikes:
        return x, 0
    # (the largest sample that is no spike: every one not screened lies under it)
    rest = dev[others[0]] if others else 0.0
    at = np.array([i for i in spikes if dev[i] > peak_ratio * rest], dtype=int)
    if not at.size:
        return x, 0
    repaired = x.copy()
    repaired[at] = 0.5 * (x[at - 1] + x[at + 1])
    return repaired, int(at.size)


# --- AR pre-whitening ---------------------------------------------------------------------

def autocorrelation(x, max_lag):
    """Biased autocorrelation r[0..max_lag] of a mean-removed signal (FFT method)."""
    x = np.asarray(x, dtype=np.float64) - np.mean(x)
    n = x.size
    nfft = sp_fft.next_fast_len(n + int(max_lag) + 1, real=True)  # no circular wrap up to max_lag
    spectrum = sp_fft.rfft(x, nfft)
    r = sp_fft.irfft(spectrum * np.conj(spectrum), nfft)[:max_lag + 1]
    return r / n


def levinson(r, order):
    """
    Levinson-Durbin recursion.

    Return ``(a, errors)``: the prediction-error filter of the highest order
    ``a = [1, a1..ap]`` and the prediction-error power for every order 0..p.
    """
    a = np.zeros(order + 1)
    a[0] = 1.0
    errors = np.empty(order + 1)
    err = float(r[0])
    errors[0] = err
    filters = [a.copy()]
    for k in range(1, order + 1):
        acc = r[k] + np.dot(a[1:k], r[k - 1:0:-1])
        refl = -acc / err if err > 0 else 0.0
        prev = a.copy()
        a[1:k] = prev[1:k] + refl * prev[k - 1:0:-1]
        a[k] = refl
        err *= (1.0 - refl * refl)
        errors[k] = max(err, 1e-300)
        filters.append(a.copy())
    return filters, errors


@dataclass(frozen=True)
class ARModel:
    """An autoregressive model: prediction-error filter ``coefficients`` (a0 = 1) and its order."""

    coefficients: np.ndarray
    order: int
    residual_power: float


def fit_ar(x, max_order=64):
    """
    Fit an AR model by Yule-Walker / Levinson, choosing the order by AIC (N ln E_p + 2 p).

    The AIC order selection follows the AR-inverse-filtration sizing paper (physics.md C1.2).
    """
    x = np.asarray(x, dtype=np.float64)
    max_order = int(max(1, min(max_order, x.size // 8)))
    r = autocorrelation(x, max_order)
    filters, errors = levinson(r, max_order)
    n = x.size
    aic = n * np.log(errors / errors[0]) + 2.0 * np.arange(max_order + 1)
    order = int(np.argmin(aic))
    return ARModel(filters[order], order, float(errors[order]))


def whiten(x, model=None, max_order=64):
    """Return the AR linear-prediction residual of ``x`` (pre-whitened signal) and the model."""
    x = np.asarray(x, dtype=np.float64)
    x = x - np.mean(x)
    if model is None:
        model = fit_ar(x, max_order)
    residual = sps.lfilter(model.coefficients, [1.0], x)
    # The first `order` samples lack history; zero them so they cannot look like events.
    residual[:model.order] = 0.0
    return residual, model


# --- spectral kurtosis / fast kurtogram ---------------------------------------------------

@dataclass(frozen=True)
class Kurtogram:
    """
    Spectral kurtosis over a 1/3-binary tree of bands (Antoni 2007, fast kurtogram).

    ``levels`` (float, 0, 1, 1.6, 2, 2.6...), ``kurtosis`` (list of arrays per level),
    and the chosen band ``centre_hz``, ``bandwidth_hz``, ``best_kurtosis``.
    """

    levels: tuple
    kurtosis: tuple
    centre_hz: float
    bandwidth_hz: float
    best_kurtosis: float

    @property
    def band_hz(self):
        """Chosen band (low, high), hertz."""
        return (self.centre_hz - 0.5 * self.bandwidth_hz, self.centre_hz + 0.5 * self.bandwidth_hz)


def _band_kurtoses(spectrum, bins):
    """
    Kurtosis of the complex envelope of each band ``(lo_bin, hi_bin)`` of one tree level.

    The bands of a level have (almost) the same width: each is trimmed to one fast FFT length
    (a third-octave band's bin count can have large prime factors; a few edge bins less, no
    interpolation of the envelope), so that one batched inverse FFT serves them all.
    """
    size = min(hi - lo for lo, hi in bins)
    if size < 8:
        return np.full(len(bins), -np.inf)
    while sp_fft.next_fast_len(size) != size:
        size -= 1
    rows = np.stack([spectrum[lo:lo + size] for lo, _ in bins])
    p = _power(sp_fft.ifft(rows, axis=1, overwrite_x=True))
    m2 = p.mean(axis=1)
    p *= p
    m4 = p.mean(axis=1)
    with np.errstate(divide='ignore', invalid='ignore'):
        return np.where(m2 > 0, m4 / (m2 * m2) - 2.0, -np.inf)


def fast_kurtogram(x, fs_hz, max_level=6, min_hz=0.0, max_hz=None, spectrum=None):
    """
    Compute the spectral kurtosis of the complex envelope in a 1/3-binary tree of bands.

    Each band's complex envelope is the inverse FFT of its slice of the one-sided spectrum
    (decimated, so the whole tree costs about ``levels`` FFTs of the signal). The kurtosis of a
    complex envelope is E|c|^4 / (E|c|^2)^2 - 2 (0 for Gaussian noise). Bands outside
    ``[min_hz, max_hz]`` are skipped. ``spectrum``: the rfft of ``x`` (reuse). Returns a
    :class:`Kurtogram`.
    """
    x = np.asarray(x, dtype=np.float64)
    n = x.size
    if spectrum is None:
        spectrum = sp_fft.rfft(x - x.mean())
    else:
        spectrum = np.array(spectrum, dtype=np.complex128)  # a copy: its DC bin is zeroed
        spectrum[0] = 0.0
    nyq = 0.5 * fs_hz
    max_hz = nyq if max_hz is None else min(max_hz, nyq)
    hz_per_bin = fs_hz / n
    levels, results = [], []
    best = (-np.inf, 0.5 * nyq, nyq)
    for level in range(0, max_level + 1):
        for divisions, label in ((2 ** level, float(level)),
                                 (3 * 2 ** (level - 1), level + 0.6)):
            if divisions < 1 or (label != level and level == 0):
                continue
            width = nyq / divisions
            if width / hz_per_bin < 16:
                continue
            values = np.full(divisions, -np.inf)
            inside = [k for k in range(divisions)
                      if (k + 1) * width > min_hz and k * width < max_hz]
            if inside:
                values[inside] = _band_kurtoses(spectrum, [
                    (int(round(k * width / hz_per_bin)), int(round((k + 1) * width / hz_per_bin)))
                    for k in inside])
            for k in inside:
                if values[k] > best[0]:
                    best = (values[k], (k + 0.5) * width, width)
            levels.append(label)
            results.append(values)
    return Kurtogram(tuple(levels), tuple(results), float(best[1]), float(best[2]),
                     float(best[0]))


# --- envelopes ------------------------------------------------------------------------------

def _power(c):
    """
    Return ``|c|^2`` of a complex array as the sum of squares, squaring ``c`` in place.

    For temporaries (inverse FFTs): one pass over contiguous memory, no square root (np.abs).
    Other than contiguous complex128: ``c.real ** 2 + c.imag ** 2``, ``c`` untouched.
    """
    if c.dtype != np.complex128 or not c.flags.c_contiguous or not c.flags.writeable:
        return c.real ** 2 + c.imag ** 2
    v = c.view(np.float64)
    np.multiply(v, v, out=v)
    return v[..., 0::2] + v[..., 1::2]


def _bins_up_to(size, bin_hz, f_hz):
    """Count of the bins k * ``bin_hz`` (k < ``size``) at or below ``f_hz``."""
    if f_hz < 0.0:
        return 0
    if not f_hz < math.inf:  # NaN and +inf sort last
        return size
    k = min(int(f_hz // bin_hz) + 1, size)
    # Exact as numpy.searchsorted(arange(size) * bin_hz, f_hz, 'right'): the same products.
    while k < size and k * bin_hz <= f_hz:
        k += 1
    while k > 0 and (k - 1) * bin_hz > f_hz:
        k -= 1
    return k


def _band_bins(size, n, fs_hz, band_hz):
    """Return the rfft bins ``[lo, hi)`` of a band (None: all positive frequencies)."""
    lo, hi = (0.0, 0.5 * fs_hz) if band_hz is None else band_hz
    bin_hz = fs_hz / n
    return _bins_up_to(size, bin_hz, max(lo, 0.0)), _bins_up_to(size, bin_hz, hi)


def analytic_band_rfft(spectrum, n, fs_hz, band_hz=None, taper=0.0):
    """
    Return the complex analytic signal (length ``n``) of the band ``band_hz`` from an rfft.

    ``spectrum`` is ``numpy.fft.rfft`` of a real signal of ``n`` samples; the analytic band
    signal is the inverse FFT of twice its positive-frequency bins inside the band (Randall,
    "Modern envelope analysis"), so one forward FFT serves every band. ``taper`` (0..0.5) is
    the fraction of the band given to raised-cosine edges on each side: a smooth band edge
    keeps the time-domain sidelobes of a brick-wall band (sinc, -13 dB) off event onsets.
    """
    spectrum = np.asarray(spectrum)
    lo_bin, hi_bin = _band_bins(spectrum.size, n, fs_hz, band_hz)
    full = np.zeros(n, dtype=np.complex128)
    gain = np.full(max(hi_bin - lo_bin, 0), 2.0)
    edge = int(taper * gain.size)
    if edge >= 1:
        ramp = 1.0 - np.cos(0.5 * math.pi * (np.arange(edge) + 0.5) / edge) ** 2
        gain[:edge] *= ramp
        gain[gain.size - edge:] *= ramp[::-1]
    full[lo_bin:hi_bin] = gain * spectrum[lo_bin:hi_bin]
    return sp_fft.ifft(full, overwrite_x=True)


def advanced_segment_spectra(x, starts, size, advance_n):
    """
    Return the rfft of ``x[s:s + size]`` for each start ``s``, advanced by ``advance_n``.

    Each segment is advanced by its own ``advance_n`` samples (a fraction of a sample too: a
    linear phase), the way passes are aligned on their sub-sample event times; samples
    outside ``x`` are zero. Frequencies: ``scipy.fft.rfftfreq(size)`` (cycles per sample).
    """
    x = np.asarray(x)
    starts = np.asarray(starts, dtype=int)
    pad = max(0, -int(starts.min()), int(starts.max()) + size - x.size) if starts.size else 0
    padded = np.pad(x, pad) if pad else x
    seg = padded[(starts + pad)[:, None] + np.arange(size)[None, :]]
    freqs = sp_fft.rfftfreq(size)
    return sp_fft.rfft(seg, axis=1) * np.exp(
        2j * math.pi * freqs[None, :] * np.asarray(advance_n, dtype=np.float64)[:, None])


def squared_envelope_rfft(spectrum, n, fs_hz, band_hz=None, taper=0.0):
    """Squared envelope |analytic band signal|^2 from an rfft (:func:`analytic_band_rfft`)."""
    return _power(analytic_band_rfft(spectrum, n, fs_hz, band_hz, taper))


def squared_envelope_decimated(spectrum, n, fs_hz, band_hz, max_hz):
    """
    Return ``(envelope, rate_hz)``: the squared envelope of a band at a reduced rate.

    The band's bins, moved to baseband, give the complex envelope at ``rate_hz`` = ``fs_hz`` x
    m / n with m the fast FFT length of at least twice the band's bin count and of 2.2
    ``max_hz`` (the envelope spectrum wanted). Its squared magnitude spans +-the bandwidth, so
    it is sampled without aliasing, and its spectrum up to ``max_hz`` matches that of
    :func:`squared_envelope_rfft` bin for bin, at a fraction of the cost. A band too wide to
    gain (``band_hz`` None: every positive frequency) is returned at the full rate.
    """
    spectrum = np.asarray(spectrum)
    lo_bin, hi_bin = _band_bins(spectrum.size, n, fs_hz, band_hz)
    m = sp_fft.next_fast_len(max(2 * (hi_bin - lo_bin), int(math.ceil(2.2 * max_hz * n / fs_hz)),
                                 16))
    if m >= n:
        return squared_envelope_rfft(spectrum, n, fs_hz, band_hz), fs_hz
    base = np.zeros(m, dtype=np.complex128)
    base[:hi_bin - lo_bin] = 2.0 * spectrum[lo_bin:hi_bin]
    return _power(sp_fft.ifft(base, overwrite_x=True)) * (m / n) ** 2, fs_hz * m / n


def squared_envelope(x, fs_hz, band_hz=None):
    """Squared envelope |analytic band signal|^2 of ``x`` (mean removed) at the full rate."""
    x = np.asarray(x, dtype=np.float64)
    return squared_envelope_rfft(sp_fft.rfft(x - x.mean()), x.size, fs_hz, band_hz)


def smooth_hann(x, n):
    """Return ``x`` smoothed by a normalised Hann kernel of ``n`` samples (``x`` if n <= 1)."""
    if n <= 1:
        return x
    kernel = np.hanning(n + 2)[1:-1]
    return np.convolve(x, kernel / kernel.sum(), mode='same')


def rising_crossing(y, i, level):
    """Fractional index between i - 1 and i where ``y`` rises through ``level``."""
    if i <= 0 or y[i] == y[i - 1]:
        return float(i)
    return float(i - 1) + float(np.clip((level - y[i - 1]) / (y[i] - y[i - 1]), 0.0, 1.0))


@functools.lru_cache(maxsize=8)
def hann_window(n):
    """Return the Hann window of ``n`` samples (cached, read-only: windows repeat per window)."""
    w = np.hanning(n)
    w.flags.writeable = False
    return w


def envelope_spectrum(envelope, fs_hz, max_hz=None, window=True):
    """
    Amplitude spectrum of a (squared) envelope with its mean removed.

    Returns ``(freqs_hz, amplitude)`` up to ``max_hz``.
    """
    e = np.asarray(envelope, dtype=np.float64)
    e = e - e.mean()
    if window:
        w = hann_window(e.size)
        amp = np.abs(sp_fft.rfft(e * w)) * 2.0 / w.sum()
    else:
        amp = np.abs(sp_fft.rfft(e)) * 2.0 / e.size
    freqs = sp_fft.rfftfreq(e.size, 1.0 / fs_hz)
    if max_hz is not None:
        keep = freqs <= max_hz
        freqs, amp = freqs[keep], amp[keep]
    return freqs, amp
