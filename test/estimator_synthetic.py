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
                 low_mode_hz=1600.0, resonance_hz=15000.0):
    """
    Return ``(signal, entry_onsets_s, exits_s)`` of a train of spall passes.

    ``gap_s`` runs from the de-stress onset to the exit impact; the de-stress completes
    ``pivot_s`` after the onset. ``missing`` is the fraction of passes left out.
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
        b, a = sps.bilinear([1.0, 0.0, 0.0], [1.0, 0.1 * w, w * w], fs_hz)
        out += sps.lfilter(b, a, force) * w * w
    power = np.mean(out ** 2)
    out += rng.normal(0.0, math.sqrt(power / 10 ** (snr_db / 10.0)), n)
    return out, np.array(entries), np.array(exits)
