"""
Fault-type decision from the squared-envelope spectrum (physics.md E, F7).

Outer-race faults give a comb at k BPFO with no shaft sidebands; inner-race faults a comb at
k BPFI with +-f_s sidebands (load-zone modulation); rolling-element faults a comb at k 2 BSF
with +-FTF sidebands (Randall & Antoni 2011, MSSP 25, section 3). Each family is scored as the
mean height (dB) of its lines above the local median background, searching a common scale of
the kinematic frequencies within +-``speed_tolerance`` (speed error and slip), and the best
family above a threshold is the decision.
"""

from dataclasses import dataclass, field

from bearing_health.bearing import fault_frequencies
import numpy as np
from scipy import ndimage

OUTER_RACE = 'outer_race'
INNER_RACE = 'inner_race'
BALL = 'ball'
NONE = 'none'
FAULT_TYPES = (OUTER_RACE, INNER_RACE, BALL, NONE)

DETECTION_THRESHOLD_DB = 6.0


@dataclass(frozen=True)
class FamilyScore:
    """Score of one fault family: mean line height (dB), the best scale and line heights."""

    fault_type: str
    score_db: float
    frequency_hz: float
    scale: float
    harmonics_db: tuple
    sidebands_db: tuple = ()


@dataclass(frozen=True)
class Detection:
    """
    The fault-type decision.

    Attributes
    ----------
    fault_type : str
        One of ``outer_race``, ``inner_race``, ``ball``, ``none``.
    confidence : float
        0..1: how clearly the winning family stands above the background and the runner-up.
    fundamental_hz : float
        The located fundamental of the winning family (BPFO, BPFI or 2 BSF), hertz (NaN when
        none).
    scale : float
        Located / kinematic frequency ratio (1 +- speed error and slip).
    scores : dict
        ``fault_type -> FamilyScore`` for every family.

    """

    fault_type: str
    confidence: float
    fundamental_hz: float
    scale: float
    scores: dict = field(default_factory=dict)

    def to_dict(self):
        """Plain dict (JSON friendly)."""
        return {
            'fault_type': self.fault_type, 'confidence': self.confidence,
            'fundamental_hz': self.fundamental_hz, 'scale': self.scale,
            'family_scores_db': {k: v.score_db for k, v in self.scores.items()},
        }


def _background(amp, freqs, width_hz):
    df = freqs[1] - freqs[0]
    size = max(5, int(width_hz / df) | 1)
    return ndimage.median_filter(amp, size=size, mode='nearest') + 1e-30


def _line_db(rel_db, freqs, f_hz, half_width_bins):
    df = freqs[1] - freqs[0]
    b = int(round(f_hz / df))
    if b - half_width_bins < 1 or b + half_width_bins >= rel_db.size:
        return np.nan
    return float(rel_db[b - half_width_bins:b + half_width_bins + 1].max())


def score_family(freqs, rel_db, fault_type, base_hz, sideband_hz, n_harmonics, tolerance,
                 half_width_bins=1):
    """
    Score one family: search the scale in ``1 +- tolerance`` maximising the mean line height.

    ``rel_db`` is the envelope spectrum in dB above its local background; ``sideband_hz`` (or
    0) adds the +-sideband heights, reported separately.
    """
    df = freqs[1] - freqs[0]
    n_steps = max(3, int(2 * tolerance * base_hz * n_harmonics / (0.5 * df)) + 1)
    scales = np.linspace(1 - tolerance, 1 + tolerance, n_steps)
    # Vectorised over scales and harmonics: the peak of rel_db within +-half_width_bins of
    # each line (NaN where the window leaves the spectrum).
    bins = np.rint(np.outer(scales, base_hz * np.arange(1, n_harmonics + 1)) / df).astype(int)
    valid = (bins - half_width_bins >= 1) & (bins + half_width_bins < rel_db.size)
    clipped = np.clip(bins, half_width_bins, rel_db.size - 1 - half_width_bins)
    peak = np.max(np.stack([rel_db[clipped + j] for j in range(-half_width_bins,
                                                               half_width_bins + 1)]), axis=0)
    peak = np.where(valid, peak, np.nan)
    counts = valid.sum(axis=1)
    if not np.any(counts):
        return FamilyScore(fault_type, -np.inf, np.nan, 1.0, ())
    means = np.where(counts > 0, np.nansum(np.where(valid, peak, 0.0), axis=1)
                     / np.maximum(counts, 1), -np.inf)
    i_best = int(np.argmax(means))
    value, scale = float(means[i_best]), float(scales[i_best])
    heights = tuple(float(h) for h in peak[i_best][valid[i_best]])
    sidebands = ()
    if sideband_hz:
        f0 = base_hz * scale
        sb = []
        for k in range(1, n_harmonics + 1):
            for sign in (-1, 1):
                h = _line_db(rel_db, freqs, k * f0 + sign * sideband_hz * scale, half_width_bins)
                if np.isfinite(h):
                    sb.append(h)
        sidebands = tuple(sb)
    return FamilyScore(fault_type, value, base_hz * scale, float(scale), heights, sidebands)


def detect_fault(freqs_hz, amplitude, bearing, shaft_hz, speed_tolerance=0.01, n_harmonics=4,
                 threshold_db=DETECTION_THRESHOLD_DB):
    """
    Decide the fault type from a squared-envelope spectrum ``(freqs_hz, amplitude)``.

    ``shaft_hz`` is the nominal shaft speed; lines are searched within +-``speed_tolerance``
    of their kinematic positions. Returns a :class:`Detection`.
    """
    freqs = np.asarray(freqs_hz, dtype=np.float64)
    amp = np.asarray(amplitude, dtype=np.float64)
    ff = fault_frequencies(bearing, shaft_hz)
    background = _background(amp, freqs, max(0.5 * ff.ftf_hz * 2, 8 * (freqs[1] - freqs[0])))
    rel_db = 20.0 * np.log10((amp + 1e-30) / background)
    # Inner-race sidebands at +-f_s need the scale of the shaft speed, so pass it as such.
    families = {
        OUTER_RACE: (ff.bpfo_hz, 0.0),
        INNER_RACE: (ff.bpfi_hz, ff.shaft_hz),
        BALL: (2.0 * ff.bsf_hz, ff.ftf_hz),
    }
    max_hz = freqs[-1]
    scores = {}
    for name, (base, side) in families.items():
        n = int(max(1, min(n_harmonics, (max_hz - side) // base)))
        scores[name] = score_family(freqs, rel_db, name, base, side, n, speed_tolerance)
    # An inner-race comb is load-zone modulated: its sidebands back it (F7); credit them a bit.
    ir = scores[INNER_RACE]
    if ir.sidebands_db:
        bonus = 0.25 * max(0.0, float(np.mean(ir.sidebands_db)))
        scores[INNER_RACE] = FamilyScore(ir.fault_type, ir.score_db + bonus, ir.frequency_hz,
                                         ir.scale, ir.harmonics_db, ir.sidebands_db)
    ranked = sorted(scores.values(), key=lambda s: s.score_db, reverse=True)
    best, runner = ranked[0], ranked[1]
    if not np.isfinite(best.score_db) or best.score_db < threshold_db:
        conf = float(np.clip(1.0 - max(best.score_db, 0.0) / threshold_db, 0.0, 1.0))
        return Detection(NONE, conf, float('nan'), 1.0, scores)
    # Confidence: margin above the threshold and above the runner-up, each mapped to 0..1.
    above = 1.0 - np.exp(-(best.score_db - threshold_db) / 6.0)
    margin = 1.0 - np.exp(-max(best.score_db - runner.score_db, 0.0) / 4.0)
    confidence = float(np.clip(0.5 + 0.5 * above, 0, 1) * np.clip(0.4 + 0.6 * margin, 0, 1))
    return Detection(best.fault_type, confidence, best.frequency_hz, best.scale, scores)


def refine_frequency(freqs_hz, amplitude, f0_hz, n_harmonics=4, tolerance=0.005):
    """
    Refine a comb fundamental (hertz) by maximising the summed amplitude of its harmonics.

    Uses parabolic interpolation of the harmonic-sum curve; useful for the cage speed that the
    event timing converts with.
    """
    freqs = np.asarray(freqs_hz, dtype=np.float64)
    amp = np.asarray(amplitude, dtype=np.float64)
    df = freqs[1] - freqs[0]
    n = int(max(1, min(n_harmonics, freqs[-1] // (f0_hz * (1 + tolerance)))))
    cand = np.linspace(f0_hz * (1 - tolerance), f0_hz * (1 + tolerance),
                       max(5, int(2 * tolerance * f0_hz * n / (0.1 * df)) + 1))
    total = np.zeros(cand.size)
    for k in range(1, n + 1):
        total += np.interp(k * cand, freqs, amp) / k
    i = int(np.argmax(total))
    if 0 < i < cand.size - 1:
        a, b, c = total[i - 1], total[i], total[i + 1]
        denom = a - 2 * b + c
        shift = 0.5 * (a - c) / denom if denom != 0 else 0.0
        return float(cand[i] + shift * (cand[1] - cand[0]))
    return float(cand[i])


def strongest_comb(freqs_hz, amplitude, low_hz, high_hz, n_harmonics=4):
    """
    Return ``(f0_hz, score_db)``: the strongest harmonic comb of an envelope spectrum.

    Over every candidate f in ``[low_hz, high_hz]`` (no fault family assumed: the speed is
    unknown), the score is the mean over harmonics 1..``n_harmonics`` of the line height
    within one bin of k f above the local median background (the lines' measure of
    :func:`score_family`); it says in dB how clearly the comb stands out.
    """
    freqs = np.asarray(freqs_hz, dtype=np.float64)
    amp = np.asarray(amplitude, dtype=np.float64)
    df = freqs[1] - freqs[0]
    lo = max(low_hz, 3.0 * df)
    top = int(min(amp.size - 2, high_hz * n_harmonics * 1.1 / df))
    if high_hz <= lo or top < 8:
        return float('nan'), 0.0
    rel_db = 20.0 * np.log10((amp[:top + 2] + 1e-30) / _background(amp[:top + 2], freqs, 2.0))
    candidates = np.arange(lo, high_hz, df / (2 * n_harmonics))
    scores = np.zeros(candidates.size)
    for k in range(1, n_harmonics + 1):
        bins = np.clip(np.rint(candidates * k / df).astype(int), 1, rel_db.size - 2)
        inside = np.rint(candidates * k / df) + 1 < rel_db.size
        local = np.maximum(np.maximum(rel_db[bins - 1], rel_db[bins]), rel_db[bins + 1])
        scores += np.where(inside, local, 0.0) / n_harmonics
    best = int(np.argmax(scores))
    return float(candidates[best]), float(scores[best])
