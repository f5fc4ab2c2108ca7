"""
Damped modes of short free-response windows, for the one-spacing decision (aliasing.py).

Three readings of a lightly damped mode that rings in many short windows of one signal (the
windows a stiffness state lasts, one per element pass):

- joint linear prediction (covariance method) over all windows at once, with Prony's modal
  energies (Marple, "Digital spectral analysis", ch. 8 and 11): frequency and damping of each
  pole pair, windows joined without rows that straddle a joint;
- the peak of the windows' averaged Hann periodogram near a guess;
- the residual of one damped mode of fixed frequency and damping, free amplitude and phase
  per window, over a scan of frequencies (works from under two periods a window).

Windows are ``(start_s, stop_s)`` pairs in seconds; frequencies in Hz.
"""

import math
from statistics import median

from bearing_health.signal import hann_window
import numba
import numpy as np


def window_bounds(n_samples, fs_hz, windows):
    """Return (starts, lengths) in samples of the windows (seconds) that lie in the record."""
    w = np.asarray(windows, dtype=np.float64).reshape(-1, 2)
    i0 = np.ceil(w[:, 0] * fs_hz).astype(np.int64)
    i1 = np.floor(w[:, 1] * fs_hz).astype(np.int64)
    ok = (i0 >= 0) & (i1 <= n_samples) & (i1 > i0)
    return i0[ok], (i1 - i0)[ok]


@numba.njit(cache=True, fastmath=True)
def _lp_normal_equations(y, starts, lengths, order):
    """
    Covariance-method linear prediction over joined segments: (D^T D, D^T s).

    Row n of a segment's design matrix is (s[n-1], ..., s[n-order]), its target s[n]; rows
    that would straddle a joint are not formed. With r(i, j) = sum_{n=order}^{L-1} s[n-i]
    s[n-j], only r(0, j) takes a full sum: r(i+1, j+1) = r(i, j) + s[order-1-i] s[order-1-j]
    - s[L-1-i] s[L-1-j] (the window shifted by one sample).
    """
    r = np.zeros((order + 1, order + 1))
    cov = np.empty((order + 1, order + 1))
    for k in range(lengths.size):
        length = lengths[k]
        seg = y[starts[k]:starts[k] + length]
        for j in range(order + 1):
            acc = 0.0
            for n in range(order, length):
                acc += seg[n] * seg[n - j]
            cov[0, j] = acc
        for i in range(order):
            for j in range(i, order):
                cov[i + 1, j + 1] = (cov[i, j] + seg[order - 1 - i] * seg[order - 1 - j]
                                     - seg[length - 1 - i] * seg[length - 1 - j])
        for i in range(order + 1):
            for j in range(i, order + 1):
                r[i, j] += cov[i, j]
    normal = np.empty((order, order))
    for i in range(order):
        for j in range(i, order):
            normal[i, j] = normal[j, i] = r[i + 1, j + 1]
    return normal, r[0, 1:].copy()


@numba.njit(cache=True, error_model='numpy')
def _complex_solve(a, b):
    """
    Solve a small complex system by Gaussian elimination with partial pivoting (in place).

    Returns an empty array when ``a`` is singular to working precision.
    """
    m = b.size
    scale = 0.0  # squared magnitudes throughout (no square roots)
    for i in range(m):
        for j in range(m):
            scale = max(scale, a[i, j].real ** 2 + a[i, j].imag ** 2)
    for col in range(m):
        piv = col
        best = a[col, col].real ** 2 + a[col, col].imag ** 2
        for i in range(col + 1, m):
            mag = a[i, col].real ** 2 + a[i, col].imag ** 2
            if mag > best:
                piv, best = i, mag
        if best <= 1e-28 * scale:
            return np.empty(0, dtype=np.complex128)
        if piv != col:
            for j in range(m):
                a[col, j], a[piv, j] = a[piv, j], a[col, j]
            b[col], b[piv] = b[piv], b[col]
        inv_pivot = 1.0 / a[col, col]
        for i in range(col + 1, m):
            f = a[i, col] * inv_pivot
            for j in range(col, m):
                a[i, j] -= f * a[col, j]
            b[i] -= f * b[col]
    x = np.empty(m, dtype=np.complex128)
    for i in range(m - 1, -1, -1):
        acc = b[i]
        for j in range(i + 1, m):
            acc -= a[i, j] * x[j]
        x[i] = acc / a[i, i]
    return x


@numba.njit(cache=True, error_model='numpy')
def _modal_energies(y, starts, lengths, poles, n_upper):
    """
    Energy of each of the first ``n_upper`` modes z^n summed over the segments (Prony).

    ``poles`` are the upper poles followed by their conjugates. Per segment the amplitudes
    solve the least-squares normal equations G c = V^H s with G_ab = sum_{n<L} conj(z_a)^n
    z_b^n = (1 - q^L) / (1 - q), q = conj(z_a) z_b; a mode's energy is 2 |c|^2 sum |z|^(2n).
    """
    m = poles.size
    energy = np.zeros(n_upper)
    gram = np.empty((m, m), dtype=np.complex128)
    rhs = np.empty(m, dtype=np.complex128)
    power = np.empty(m, dtype=np.complex128)
    conj = poles.conjugate()
    # 1 / (1 - q) does not depend on the segment; NaN marks q = 1 (the sum is then L).
    inv = np.empty((m, m), dtype=np.complex128)
    for a in range(m):
        for b in range(m):
            q = conj[a] * poles[b]
            inv[a, b] = np.nan if abs(1.0 - q) < 1e-9 else 1.0 / (1.0 - q)
    for seg in range(lengths.size):
        length = lengths[seg]
        # V^H s for the upper poles, their power sequences advanced together (power ends at
        # conj(z)^L); the conjugate poles' sums are the conjugates (the signal is real).
        rhs[:n_upper] = 0.0
        power[:n_upper] = 1.0
        for n in range(starts[seg], starts[seg] + length):
            v = y[n]
            for a in range(n_upper):
                rhs[a] += v * power[a]
                power[a] *= conj[a]
        for a in range(n_upper):
            rhs[n_upper + a] = rhs[a].conjugate()
            power[n_upper + a] = power[a].conjugate()
        for a in range(m):
            for b in range(a, m):
                if np.isnan(inv[a, b].real):
                    gram[a, b] = length
                else:
                    gram[a, b] = (1.0 - power[a] * power[b].conjugate()) * inv[a, b]
                gram[b, a] = gram[a, b].conjugate()  # Hermitian
        coef = _complex_solve(gram, rhs)
        if coef.size == 0:
            return np.full(n_upper, np.nan)
        for a in range(n_upper):
            q2 = abs(poles[a]) ** 2
            norm = length if abs(1.0 - q2) < 1e-9 else (1.0 - abs(power[a]) ** 2) / (1.0 - q2)
            energy[a] += 2.0 * abs(coef[a]) ** 2 * norm
    return energy


@numba.njit(cache=True)
def _modes_kernel(y, starts, lengths, order):
    """
    Return the upper poles of the joint linear predictor and their modal energies.

    Roots of z^p - a_1 z^(p-1) - ... - a_p are the eigenvalues of the companion matrix; the
    poles with a positive imaginary part (above 1e-9) are kept, with their conjugates for
    the Prony amplitudes.
    """
    normal, rhs = _lp_normal_equations(y, starts, lengths, order)
    ridge = 1e-12 * np.trace(normal)
    for i in range(order):
        normal[i, i] += ridge
    a = np.linalg.solve(normal, rhs)
    companion = np.zeros((order, order), dtype=np.complex128)
    companion[0, :] = a
    for i in range(1, order):
        companion[i, i - 1] = 1.0
    poles = np.linalg.eigvals(companion)
    upper = poles[poles.imag > 1e-9]
    if upper.size == 0:
        return upper, np.zeros(0)
    allp = np.concatenate((upper, upper.conjugate()))
    return upper, _modal_energies(y, starts, lengths, allp, upper.size)


def segment_modes(y, fs_hz, bounds, order):
    """
    Joint linear prediction over free-response segments, then modal energies (Prony).

    ``bounds`` are the segments' (starts, lengths) in samples of ``y`` (:func:`window_bounds`);
    segments of ``order + 2`` samples or fewer are left out. Returns a list of (frequency_hz,
    damping_ratio, energy) for the complex pole pairs.
    """
    keep = bounds[1] > order + 2
    if not np.any(keep):
        return []
    try:
        upper, energy = _modes_kernel(y, bounds[0][keep], bounds[1][keep], order)
    except np.linalg.LinAlgError:
        return []
    if upper.size == 0 or not np.all(np.isfinite(energy)):
        return []
    modes = []
    for k, p in enumerate(upper):
        log_r, arg = math.log(abs(p)), math.atan2(p.imag, p.real)
        modes.append((arg * fs_hz / (2.0 * math.pi), -log_r / math.hypot(log_r, arg),
                      energy[k]))
    return modes


def dominant_mode(modes, f_lo, f_hi, max_damping=0.4):
    """Return the most energetic mode within a band and a damping limit, or None."""
    ok = [m for m in modes if f_lo <= m[0] <= f_hi and -0.02 <= m[1] <= max_damping]
    return max(ok, key=lambda m: m[2]) if ok else None


def has_mode(modes, freq_hz, min_energy, tolerance=0.04):
    """Whether ``modes`` hold one within +-tolerance of ``freq_hz`` with at least that energy."""
    return any(abs(m[0] / freq_hz - 1.0) < tolerance and m[2] >= min_energy for m in modes)


def window_matrix(y, fs_hz, windows, min_samples):
    """Stack the windows' samples, zero-padded, with a mask; rows too short are dropped."""
    i0, lengths = window_bounds(y.size, fs_hz, windows)
    ok = lengths >= min_samples
    if not np.any(ok):
        return None, None
    i0, lengths = i0[ok], lengths[ok]
    inside = np.arange(lengths.max())[None, :] < lengths[:, None]
    # One gather for all rows (indices past a row's end are clipped, then masked out).
    data = np.where(inside, y[np.minimum(i0[:, None] + np.arange(inside.shape[1]), y.size - 1)],
                    0.0)
    return data, inside.astype(np.float64)


def spectral_peak_hz(y, fs_hz, windows, f_guess_hz, cycles=8.0, band_hz=None):
    """
    Return the peak of the averaged Hann periodogram of the windows near ``f_guess_hz``.

    The frequency of largest power within 0.8 .. 1.25 x the guess, or within ``band_hz`` when
    given (parabolic interpolation on the zero-padded spectrum), or None (peak on an edge).
    Each window contributes its first ``cycles`` periods of the guess.
    """
    n = int(min(cycles / f_guess_hz * fs_hz,
                median([b - a for a, b in windows]) * fs_hz))
    if n < 8:
        return None
    starts = [int(math.ceil(a * fs_hz)) for a, _ in windows]
    segs = [y[i:i + n] for i in starts if i >= 0 and i + n <= y.size]
    if len(segs) < 3:
        return None
    data = np.array(segs)
    nfft = 1 << int(math.ceil(math.log2(16 * n)))
    spectra = np.fft.rfft(data * hann_window(n), nfft)
    freqs = np.fft.rfftfreq(nfft, 1.0 / fs_hz)
    lo, hi = band_hz if band_hz is not None else (0.8 * f_guess_hz, 1.25 * f_guess_hz)
    band = np.flatnonzero((freqs >= lo) & (freqs <= hi))
    if band.size < 3:
        return None
    # The power in the band alone (the peak and its two neighbours lie in it).
    power = np.mean(np.abs(spectra[:, band[0]:band[-1] + 1]) ** 2, axis=0)
    i = int(np.argmax(power))
    if i in (0, power.size - 1):
        return None
    k = int(band[i])
    lp = np.log(power[i - 1:i + 2] + 1e-300)
    shift = 0.5 * (lp[0] - lp[2]) / (lp[0] - 2.0 * lp[1] + lp[2])
    return float(freqs[k] + shift * (freqs[1] - freqs[0]))


def fixed_mode_residuals(data, mask, fs_hz, freqs_hz, zeta):
    """
    Residual energy of each window after a fit of one damped mode of fixed frequency.

    Per window and per frequency: least squares on [e^-zwt cos wt, e^-zwt sin wt] with free
    amplitudes (the mode's shape is fixed, its amplitude and phase are not; no offset term,
    which would trade off against the frequency in windows under a period). Returns an array
    (windows, frequencies).
    """
    t = np.arange(data.shape[1]) / fs_hz
    w = 2.0 * math.pi * np.asarray(freqs_hz, dtype=np.float64)[:, None]
    dec = np.exp(-zeta * w * t[None, :])
    cos_b, sin_b = dec * np.cos(w * t), dec * np.sin(w * t)
    # 2 x 2 normal equations per (frequency, window), solved in closed form.
    g11 = (cos_b * cos_b) @ mask.T
    g12 = (cos_b * sin_b) @ mask.T
    g22 = (sin_b * sin_b) @ mask.T
    p1 = cos_b @ data.T
    p2 = sin_b @ data.T
    det = g11 * g22 - g12 ** 2
    det = np.where(det > 1e-12 * (g11 * g22 + 1e-300), det, np.inf)
    explained = (g22 * p1 ** 2 - 2.0 * g12 * p1 * p2 + g11 * p2 ** 2) / det
    return (np.sum(data ** 2, axis=1)[None, :] - explained).T


def parabolic_minimum(x, values):
    """Return the abscissa of the least value, refined by a parabola through its neighbours."""
    k = int(np.argmin(values))
    if k == 0 or k == values.size - 1:
        return float(x[k])
    y0, y1, y2 = (float(v) for v in values[k - 1:k + 2])
    curvature = y0 - 2.0 * y1 + y2
    if curvature <= 0.0:
        return float(x[k])
    # Uniform grid: vertex offset in steps, within half a step of the least point.
    step = float(x[k + 1] - x[k])
    return float(x[k]) + step * max(-0.5, min(0.5, 0.5 * (y0 - y2) / curvature))
