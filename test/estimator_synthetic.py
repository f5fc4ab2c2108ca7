"""
Synthetic outer-race spall signals built from the physics (for the estimator tests).

Per pass the element load drops along the Hertz curve Q = Q0 (1 - u^2)^1.5 (a smooth step) over
the pivot x_d / v (physics.md A3, B: the de-stress is step-like and low-frequency) and is
restored abruptly at the exit impact, which excites the high-frequency resonance (F8); the force
drives a low-frequency shaft mode and the resonance (physics.md A5). Pass times carry a random
slip (A4).
"""

import math

import numpy as np
from scipy import signal as sps


def spall_signal(fs_hz=51200.0, duration_s=1.0, pass_hz=107.5, gap_s=6e-4, pivot_s=1.5e-4,
                 rise_s=2e-5, slip=0.01, snr_db=10.0, seed=0, missing=0.0,
                 low_mode_hz=1600.0, resonance_hz=15000.0, response='acceleration'):
    """
    Return ``(signal, entry_onsets_s, exits_s)`` of a train of spall passes.

    ``gap_s`` runs from the de-stress onset to the exit impact; the de-stress completes
    ``pivot_s`` after the onset. ``missing`` is the fraction of passes left out.
    ``response``: 'acceleration' (an accelerometer on the modes: each event's response has
    no net area) or 'velocity', whose response to the exit's restoring step is the textbook
    exp(-zeta w t) sin(w_d t) of an impulse (Ho & Randall 2000), with a net area.
    """
    rng = np.random.default_rng(seed)
    n = int(fs_hz * duration_s)
    t = np.arange(n) / fs_hz
    force = np.zeros(n)
    period = 1.0 / pass_hz
    tk = 0.01
    entries, exits = [], []
    while tk + gap_s < duration_s - 0.005:
        if rng.random() >= missing:
            u = np.clip((t - tk) / pivot_s, 0.0, 1.0)
            drop = 1.0 - (1.0 - u * u) ** 1.5
            v = np.clip((t - tk - gap_s) / rise_s, 0.0, 1.0)
            back = 0.5 - 0.5 * np.cos(math.pi * v)
            span = (t >= tk) & (t < tk + gap_s + rise_s)
            force[span] -= (drop * (1.0 - back))[span]
            entries.append(tk)
            exits.append(tk + gap_s)
        tk += period * (1.0 + slip * rng.standard_normal())
    out = np.zeros(n)
    for f_mode in (low_mode_hz, resonance_hz):
        w = 2.0 * math.pi * f_mode
        numerator = [1.0, 0.0, 0.0] if response == 'acceleration' else [0.0, 1.0 / w, 0.0]
        b, a = sps.bilinear(numerator, [1.0, 0.1 * w, w * w], fs_hz)
        out += sps.lfilter(b, a, force) * w * w
    power = np.mean(out ** 2)
    out += rng.normal(0.0, math.sqrt(power / 10 ** (snr_db / 10.0)), n)
    return out, np.array(entries), np.array(exits)


def textbook_signal(fs_hz=51200.0, duration_s=1.5, pass_hz=107.5, gap_s=3e-4, pivot_s=2e-4,
                    entry_share=0.3, slip=0.01, snr_db=15.0, seed=0, low_mode_hz=2000.0,
                    resonance_hz=8000.0, zeta=0.04, restore=True):
    """
    Return ``(signal, entry_onsets_s, exits_s)``: the textbook model (Ho & Randall 2000).

    Per pass the de-stress is a raised-cosine load fall over ``pivot_s`` on a low mode (its
    acceleration step response), and the exit an impulse exciting the resonance as
    exp(-zeta w t) sin(w_d t), whose first lobe has a net area (an accelerometer on a mode
    would give none: :func:`spall_signal`). ``entry_share``: the entry response's peak over
    the exit's (0: exit impulses only). ``restore``: the load steps back on the low mode at
    the exit.
    """
    rng = np.random.default_rng(seed)
    n = int(fs_hz * duration_s)
    entries = []
    tk = 0.004 + rng.uniform(0.0, 1.0 / pass_hz)
    while tk + gap_s + 0.02 < duration_s:
        entries.append(tk)
        tk += (1.0 + slip * rng.standard_normal()) / pass_hz
    entries = np.array(entries)
    exits = entries + gap_s
    t = np.arange(int(0.02 * fs_hz)) / fs_hz

    def kernel(f_hz, shape):
        w = 2.0 * math.pi * f_hz
        wd = w * math.sqrt(1.0 - zeta * zeta)
        decay = np.exp(-zeta * w * t)
        return decay * (np.sin(wd * t) if shape == 'impulse' else np.cos(wd * t))

    rate = np.zeros(n)  # the entry's load rate (a raised-cosine fall, one per pass)
    impulses = np.zeros(n)
    m = max(2, int(round(pivot_s * fs_hz)))
    fall = np.sin(math.pi * (np.arange(m) + 0.5) / m)
    for entry, exit_ in zip(entries, exits):
        i = int(round(entry * fs_hz))
        rate[i:i + m] -= fall[:max(0, min(m, n - i))] / fall.sum()
        j = int(exit_ * fs_hz)
        frac = exit_ * fs_hz - j
        impulses[j:j + 2] += np.array([1.0 - frac, frac])[:max(0, min(2, n - j))]
        if restore:
            rate[j:j + 1] += 1.0
    exit_part = sps.fftconvolve(impulses, kernel(resonance_hz, 'impulse'))[:n]
    entry_part = sps.fftconvolve(rate, kernel(low_mode_hz, 'step'))[:n]
    peak = np.max(np.abs(entry_part)) or 1.0
    out = exit_part + entry_part * entry_share * np.max(np.abs(exit_part)) / peak
    power = np.mean(out ** 2)
    out += rng.normal(0.0, math.sqrt(power / 10 ** (snr_db / 10.0)), n)
    return out, entries, exits


def hertz_release_signal(fs_hz=48000.0, duration_s=1.0, pass_hz=212.6, gap_s=4.17e-4,
                         pivot_s=1.17e-4, rise_s=4e-5, impact_share=0.1, slip=0.008,
                         snr_db=16.0, seed=0, modes=((15750.0, 0.05, 0.3),
                                                     (17300.0, 0.067, 0.5))):
    """
    Return ``(signal, entry_onsets_s, exits_s)``: a Hertz release at the pivot's end.

    Per pass the load falls as Q = (1 - (t / pivot_s)^2)^1.5 from the de-stress onset (its
    unbounded jerk at the pivot's end, where the element leaves the entry corner, physics.md
    A3) and comes back at the exit over ``rise_s`` (exponential) with an impact half-sine of
    20 us and ``impact_share`` of the load. The force is built at 4 x ``fs_hz`` and drives
    acceleration modes ``(hertz, damping ratio, weight)``; then decimated, with white noise.
    """
    rng = np.random.default_rng(seed)
    up = 4
    fine = fs_hz * up
    n = int(round(duration_s * fs_hz)) * up
    t = np.arange(n) / fine
    force = np.zeros(n)
    entries, exits = [], []
    tk = 0.002
    while tk + gap_s < duration_s - 0.005:
        j0, j1 = int(tk * fine), min(n, int((tk + gap_s + 1e-3) * fine))
        s = t[j0:j1] - tk
        fall = 1.0 - np.clip(1.0 - (s / pivot_s) ** 2, 0.0, None) ** 1.5
        fall[s > pivot_s] = 1.0
        back = np.where(s > gap_s, 1.0 - np.exp(-np.clip(s - gap_s, 0.0, None) / rise_s), 0.0)
        tau = 2e-5
        hit = np.where((s > gap_s) & (s < gap_s + tau), np.sin(math.pi * (s - gap_s) / tau), 0.0)
        force[j0:j1] += -fall * (1.0 - back) + impact_share * hit
        entries.append(tk)
        exits.append(tk + gap_s)
        tk += (1.0 + slip * rng.standard_normal()) / pass_hz
    spectrum = np.fft.rfft(force)
    w = 2.0 * math.pi * np.fft.rfftfreq(n, 1.0 / fine)
    out = np.zeros(n)
    for f_mode, zeta, weight in modes:
        w0 = 2.0 * math.pi * f_mode
        response = -w ** 2 / (w0 ** 2 - w ** 2 + 2j * zeta * w0 * w)
        out += weight * np.fft.irfft(spectrum * response, n)
    out = sps.resample_poly(out, 1, up)
    out += rng.normal(0.0, math.sqrt(np.mean(out ** 2) / 10 ** (snr_db / 10.0)), out.size)
    return out, np.array(entries), np.array(exits)
