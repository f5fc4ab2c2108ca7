"""
Fault-type decision from the squared-envelope spectrum (physics.md E, F7).

Outer-race faults give a comb at k BPFO with no shaft sidebands; inner-race faults a comb at
k BPFI with +-f_s sidebands (load-zone modulation); rolling-element faults a comb at k 2 BSF
with +-FTF sidebands (Randall & Antoni 2011, MSSP 25, section 3). Each family is scored as the
mean height (dB) of its lines above the local median background, searching a common scale of
the kinematic frequencies within +-``speed_tolerance`` (speed error and slip), and the best
family above a threshold is the decision.

Shaft-synchronous combs (rub, looseness, an impact once or twice a turn) put lines at every
shaft order k f_s, or half order k f_s / 2, while bearing fault frequencies are not shaft
orders (Randall & Antoni 2011, section 3: they carry slip and kinematic ratios). When such a
comb stands out over the orders (:func:`synchronous_combs`), a family's lines that fall on
its lines are no evidence for the family and are left out of its score.
"""

from dataclasses import dataclass, field

from bearing_health.bearing import fault_frequencies
import numpy as np
from scipy import ndimage

OUTER_RACE = 'outer_race'
INNER_RACE = 'inner_race'
BALL = 'ball'
NONE = 'none'

DETECTION_THRESHOLD_DB = 6.0
# A shaft-synchronous comb is present when the median of its line heights over the orders up
# to the highest fault line stands this far (dB) above the median height of line windows at
# the quarter orders, where no comb line lies: that null reads ~3.6 dB on noise alone (the
# largest of 3 Rayleigh bins over their median) and more beside a fault's slip-broadened
# lines, and the family bands leave only 3-8 orders to count, whose median scatters by
# 1-2 dB (over the background alone, 23 of 462 simulated outer-race faults had shown a comb).
SYNCHRONOUS_PRESENT_DB = 6.0
# A present comb's line occupies the bins around it down to this height (dB) on each skirt.
SYNCHRONOUS_SKIRT_DB = 6.0
# A line on a comb's line counts for a fault family only this far (dB) above the comb's local
# height (twice its amplitude): the comb alone does not make it.
SYNCHRONOUS_EXCESS_DB = 6.0
# A comb is only masked when its spacing spans this many line windows (else masking would
# leave nothing to score: a record too short to separate the orders).
MIN_SYNCHRONOUS_SPACING_WINDOWS = 2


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
    synchronous : tuple
        ``(spacing_hz, median_db)`` of each shaft-synchronous comb found present (its lines
        were left out of the families' scores; :func:`synchronous_combs`).

    """

    fault_type: str
    confidence: float
    fundamental_hz: float
    scale: float
    scores: dict = field(default_factory=dict)
    synchronous: tuple = ()

    def to_dict(self):
        """Plain dict (JSON friendly)."""
        return {
            'fault_type': self.fault_type, 'confidence': self.confidence,
            'fundamental_hz': self.fundamental_hz, 'scale': self.scale,
            'family_scores_db': {k: v.score_db for k, v in self.scores.items()},
            'synchronous_combs': [{'spacing_hz': f, 'median_db': h} for f, h in self.synchronous],
        }


def _background(amp, freqs, width_hz):
    df = freqs[1] - freqs[0]
    size = max(5, int(width_hz / df) | 1)
    return ndimage.median_filter(amp, size=size, mode='nearest') + 1e-30


def _peaks_db(rel_db, freqs, lines_hz, half_width_bins):
    """
    Return the peak of ``rel_db`` within +-``half_width_bins`` of each line (NaN outside).

    Vectorised over any array of line frequencies (hertz); the line measure of
    :func:`score_family` and :func:`sideband_heights_db`.
    """
    bins = np.rint(np.asarray(lines_hz) / (freqs[1] - freqs[0])).astype(int)
    valid = (bins - half_width_bins >= 1) & (bins + half_width_bins < rel_db.size)
    clipped = np.clip(bins, half_width_bins, rel_db.size - 1 - half_width_bins)
    peak = rel_db[clipped - half_width_bins]
    for j in range(1 - half_width_bins, half_width_bins + 1):  # running max: no stacked copy
        np.maximum(peak, rel_db[clipped + j], out=peak)
    return np.where(valid, peak, np.nan)


def octave_lines_db(freqs_hz, rel_db, line_hz, n_lines=2, half_width_bins=1):
    """
    Return the mean heights (dB over the background) of three line sets of a located comb.

    ``(half, odd, even)``: the lines at odd multiples of half ``line_hz`` ((2k - 1) f / 2),
    at its odd harmonics ((2k - 1) f) and at its even ones (2k f), ``n_lines`` each. One
    outer-race spall repeats at BPFO: nothing of it falls at the half orders, and its entry,
    weak in the impact band, cannot cancel its odd harmonics (a gap of half a period and an
    entry a third of the exit take 6 dB off them). Half orders as high as the comb say the
    shaft turns at half the given speed; odd harmonics far under the even ones, at twice it
    (a tachometer with two pulses a turn, a sample rate given wrong by two). ``rel_db`` as in
    :func:`score_family`; -inf for a set with no line in the spectrum.
    """
    k = np.arange(1, n_lines + 1)
    sets = ((2.0 * k - 1.0) * 0.5 * line_hz, (2.0 * k - 1.0) * line_hz, 2.0 * k * line_hz)
    means = []
    for lines in sets:
        heights = _peaks_db(rel_db, freqs_hz, lines, half_width_bins)
        means.append(float(np.nanmean(heights)) if np.any(np.isfinite(heights)) else -np.inf)
    return tuple(means)


def _nanmedian_rows(values):
    """
    Return the median of each row of a 2-D array, ignoring NaN (NaN for an all-NaN row).

    As ``numpy.nanmedian(values, axis=1)`` (the mean of the two middle values of an even
    count), from one sort: NaN sorts last, so a row's valid values lead it.
    """
    if values.shape[1] == 0:
        return np.full(values.shape[0], np.nan)
    ordered = np.sort(values, axis=1)
    count = values.shape[1] - np.count_nonzero(np.isnan(values), axis=1)
    rows = np.arange(values.shape[0])
    low = ordered[rows, np.maximum(count - 1, 0) // 2]
    high = ordered[rows, count // 2]
    with np.errstate(invalid='ignore'):  # -inf + inf in a row: NaN, as numpy.nanmedian
        return np.where(count > 0, (low + high) / 2.0, np.nan)


def relative_db(freqs_hz, amplitude, bearing, shaft_hz):
    """Return the envelope spectrum in dB above its local median background (detect_fault's)."""
    freqs = np.asarray(freqs_hz, dtype=np.float64)
    amp = np.asarray(amplitude, dtype=np.float64)
    ftf_hz = fault_frequencies(bearing, shaft_hz).ftf_hz
    background = _background(amp, freqs, max(ftf_hz, 8 * (freqs[1] - freqs[0])))
    return 20.0 * np.log10((amp + 1e-30) / background)


def synchronous_levels(freqs, rel_db, spacings_hz, top_hz, family_bands_hz=(),
                       reach_fraction=0.25, neighbours=2):
    """
    Return, per bin, the height (dB) a present synchronous comb has there (-inf: none).

    Each line k x spacing (``spacings_hz``: :func:`synchronous_combs`) up to ``top_hz`` is
    followed from its peak (within a bin of the order) down its skirts (:func:`_skirt_end`),
    at most ``reach_fraction`` of the spacing each way (a speed that wanders widens the high
    orders). Its bins get the comb's local height: the median of its lines within
    2 x ``neighbours`` orders that lie outside ``family_bands_hz`` (where a fault's own lines
    and sidebands may sit, on the comb or not), or of all its lines there when none does.
    """
    df = freqs[1] - freqs[0]
    levels = np.full(rel_db.size, -np.inf)
    for spacing in spacings_hz:
        lines = np.arange(1.0, top_hz / spacing + 1e-9, 1.0) * spacing
        centres = np.rint(lines / df).astype(int)
        inside = (centres >= 2) & (centres + 2 < rel_db.size)
        lines, centres = lines[inside], centres[inside]
        if centres.size == 0:
            continue
        peaks = centres - 1 + np.array([int(np.argmax(rel_db[c - 1:c + 2])) for c in centres])
        heights = rel_db[peaks]
        kept = ~_in_bands(lines, family_bands_hz)
        reach = max(1, int(reach_fraction * spacing / df))
        orders = np.arange(lines.size)
        for k, c in enumerate(peaks):
            near = (np.abs(orders - k) <= 2 * neighbours) & (orders != k)
            if not np.any(near):
                continue  # a single line is no comb
            clear = near & kept
            level = float(np.median(heights[clear] if np.any(clear) else heights[near]))
            lo = _skirt_end(rel_db, c, -1, max(1, c - reach))
            hi = _skirt_end(rel_db, c, 1, min(rel_db.size - 1, c + reach))
            np.maximum(levels[lo:hi + 1], level, out=levels[lo:hi + 1])
    return levels


def _in_bands(lines_hz, bands_hz):
    """Return whether each line lies in any of the ``(low, high)`` bands (boolean array)."""
    bands = np.asarray(bands_hz, dtype=np.float64).reshape(-1, 2)
    lines = np.asarray(lines_hz, dtype=np.float64)[:, None]
    return np.any((lines >= bands[None, :, 0]) & (lines <= bands[None, :, 1]), axis=1)


def _skirt_end(rel_db, peak, step, limit):
    """
    Return the last bin of a line's skirt from ``peak`` in direction ``step`` (up to ``limit``).

    The skirt goes on while it stands over :data:`SYNCHRONOUS_SKIRT_DB` and does not rise
    :data:`SYNCHRONOUS_EXCESS_DB` over its lowest point so far (that is another line, such as
    a fault line beside the order).
    """
    i, lowest = peak, rel_db[peak]
    while i != limit and SYNCHRONOUS_SKIRT_DB < rel_db[i + step] <= lowest + SYNCHRONOUS_EXCESS_DB:
        i += step
        lowest = min(lowest, rel_db[i])
    return i


def _without_comb_lines(levels, freqs, lines_hz, heights_db, half_width_bins):
    """
    Return ``heights_db`` with NaN for the lines that a synchronous comb explains.

    A comb explains a line whose window lies on the comb's line (``levels``,
    :func:`synchronous_levels`) and which stands less than :data:`SYNCHRONOUS_EXCESS_DB` above
    the comb's local height there.
    """
    bins = np.rint(np.asarray(lines_hz) / (freqs[1] - freqs[0])).astype(int)
    level = np.full(bins.shape, -np.inf)
    for j in range(-half_width_bins, half_width_bins + 1):
        np.maximum(level, levels[np.clip(bins + j, 0, levels.size - 1)], out=level)
    with np.errstate(invalid='ignore'):
        return np.where(heights_db > level + SYNCHRONOUS_EXCESS_DB, heights_db, np.nan)


def synchronous_combs(freqs, rel_db, shaft_hz, top_hz, family_bands_hz=(), half_width_bins=1):
    """
    Return ``(spacing_hz, median_db, null_db)`` of the shaft-synchronous combs, present or not.

    The comb at the shaft orders k f_s and the one at the odd half orders (k + 1/2) f_s (a
    turn-and-a-half periodicity: half-order looseness or rub, whose lines then also fill the
    whole orders), up to ``top_hz``: the median of their line heights, each measured as
    :func:`score_family` measures a line, and ``null_db``, the median of the same measure at
    the quarter orders (k + 1/4) f_s and (k + 3/4) f_s, clear of both combs. Orders inside
    ``family_bands_hz`` (``(low, high)`` pairs: where a fault family's lines and sidebands may
    lie) are not counted: a fault whose lines sit near shaft orders is no synchronous comb.
    """
    def median_height(*firsts):
        lines = np.concatenate([np.arange(first, top_hz / shaft_hz + 1e-9, 1.0)
                                for first in firsts]) * shaft_hz
        heights = _peaks_db(rel_db, freqs, lines[~_in_bands(lines, family_bands_hz)],
                            half_width_bins)
        heights = heights[np.isfinite(heights)]
        return float(np.median(heights)) if heights.size else -np.inf

    null = median_height(0.25, 0.75)
    return tuple((float(spacing), median_height(first), null)
                 for spacing, first in ((shaft_hz, 1.0), (0.5 * shaft_hz, 0.5)))


def score_family(freqs, rel_db, fault_type, base_hz, sideband_hz, n_harmonics, tolerance,
                 half_width_bins=1, comb_levels=None):
    """
    Score one family: search the scale in ``1 +- tolerance`` maximising the mean line height.

    ``rel_db`` is the envelope spectrum in dB above its local background; ``sideband_hz`` (or
    0) adds the +-sideband heights, reported separately. Lines (and sidebands) that a present
    shaft-synchronous comb explains (``comb_levels``, :func:`synchronous_levels`) are left
    out; a scale that keeps fewer than half of its lines is not scored.
    """
    df = freqs[1] - freqs[0]
    n_steps = max(3, int(2 * tolerance * base_hz * n_harmonics / (0.5 * df)) + 1)
    scales = np.linspace(1 - tolerance, 1 + tolerance, n_steps)
    lines_hz = np.outer(scales, base_hz * np.arange(1, n_harmonics + 1))
    # Vectorised over scales and harmonics (NaN where the window leaves the spectrum).
    peak = _peaks_db(rel_db, freqs, lines_hz, half_width_bins)
    if comb_levels is not None:
        inside = np.sum(np.isfinite(peak), axis=1)
        peak = _without_comb_lines(comb_levels, freqs, lines_hz, peak, half_width_bins)
        peak[2 * np.sum(np.isfinite(peak), axis=1) < inside] = np.nan
    valid = np.isfinite(peak)
    counts = valid.sum(axis=1)
    if not np.any(counts):
        return FamilyScore(fault_type, -np.inf, np.nan, 1.0, ())
    means = np.where(counts > 0, np.sum(np.where(valid, peak, 0.0), axis=1)
                     / np.maximum(counts, 1), -np.inf)
    i_best = int(np.argmax(means))
    value, scale = float(means[i_best]), float(scales[i_best])
    heights = tuple(float(h) for h in peak[i_best][valid[i_best]])
    sidebands = ()
    if sideband_hz:
        # k f0 -+ the sideband, harmonic by harmonic (lower first), those inside the spectrum.
        lines = (np.arange(1, n_harmonics + 1)[:, None] * (base_hz * scale)
                 + np.array([-sideband_hz, sideband_hz])[None, :] * scale).ravel()
        sb = _peaks_db(rel_db, freqs, lines, half_width_bins)
        if comb_levels is not None:
            sb = _without_comb_lines(comb_levels, freqs, lines, sb, half_width_bins)
        sidebands = tuple(float(h) for h in sb[np.isfinite(sb)])
    return FamilyScore(fault_type, value, base_hz * scale, float(scale), heights, sidebands)


def _synchronous_context(freqs, rel_db, shaft_hz, combs, tolerance, known_combs_hz=()):
    """
    Return the present shaft-synchronous combs and their per-bin heights (None: none).

    ``combs`` are the families' ``(name, line_hz, sideband_hz, harmonics)``: the orders where
    their lines and sidebands may lie (within the scale ``tolerance`` and a line window) are
    not counted in a synchronous comb's height (:func:`synchronous_combs`). A comb counts when
    it stands :data:`SYNCHRONOUS_PRESENT_DB` over the quarter orders' null (and over the
    background) and its spacing spans :data:`MIN_SYNCHRONOUS_SPACING_WINDOWS` line windows.
    A comb of ``known_combs_hz`` (spacings present in another spectrum of the record) counts
    when it stands that far over the background alone.
    """
    window_hz = 3.0 * (freqs[1] - freqs[0])  # a line's window (score_family's, 3 bins)
    bands = [((h * base + offset) * (1 - tolerance) - window_hz,
              (h * base + offset) * (1 + tolerance) + window_hz)
             for _, base, side, n in combs for h in range(1, n + 1)
             for offset in ((0.0, -side, side) if side else (0.0,))]
    top_hz = min(freqs[-1], max(n * base * (1 + tolerance) + side for _, base, side, n in combs))
    present = tuple((f, h) for f, h, null in synchronous_combs(freqs, rel_db, shaft_hz, top_hz,
                                                               bands)
                    if h - (0.0 if f in known_combs_hz else max(null, 0.0))
                    >= SYNCHRONOUS_PRESENT_DB
                    and f >= MIN_SYNCHRONOUS_SPACING_WINDOWS * window_hz)
    if not present:
        return present, None
    return present, synchronous_levels(freqs, rel_db, [f for f, _ in present], top_hz, bands)


def detect_fault(freqs_hz, amplitude, bearing, shaft_hz, speed_tolerance=0.01, n_harmonics=4,
                 threshold_db=DETECTION_THRESHOLD_DB, rel_db=None, known_combs_hz=()):
    """
    Decide the fault type from a squared-envelope spectrum ``(freqs_hz, amplitude)``.

    ``shaft_hz`` is the nominal shaft speed; lines are searched within +-``speed_tolerance``
    of their kinematic positions. ``rel_db``: :func:`relative_db` of the spectrum (reuse;
    computed when None). ``known_combs_hz``: spacings of the synchronous combs present in
    another spectrum of the same record (a rub is the machine's, not the band's). Returns a
    :class:`Detection`.
    """
    freqs = np.asarray(freqs_hz, dtype=np.float64)
    ff = fault_frequencies(bearing, shaft_hz)
    if rel_db is None:
        rel_db = relative_db(freqs, amplitude, bearing, shaft_hz)
    # (fault type, line spacing, sideband spacing, harmonics): inner-race sidebands at +-f_s
    # need the scale of the shaft speed, so they are passed as such. A rolling-element defect
    # strikes the outer and the inner race once per spin each: equal strikes give the 2 BSF
    # comb, unequal ones (one race's path to the sensor longer) the whole BSF comb, odd
    # harmonics included; scored over the same span, the BSF comb wins only where its odd
    # lines stand out too.
    max_hz = freqs[-1]
    # (When BSF itself lies within the tolerance of a half shaft order, as the 6203's 1.99 x,
    # the BSF comb is every (half) order's: it cannot be told from shaft-synchronous lines.)
    combs = [(OUTER_RACE, ff.bpfo_hz, 0.0, n_harmonics), (INNER_RACE, ff.bpfi_hz, ff.shaft_hz,
             n_harmonics), (BALL, 2.0 * ff.bsf_hz, ff.ftf_hz, n_harmonics)]
    half_orders = 2.0 * ff.bsf_hz / ff.shaft_hz
    if abs(half_orders - round(half_orders)) > speed_tolerance * half_orders:
        combs.append((BALL, ff.bsf_hz, ff.ftf_hz, 2 * n_harmonics))
    combs = [(name, base, side, int(max(1, min(n, (max_hz - side) // base))))
             for name, base, side, n in combs]
    present, levels = _synchronous_context(freqs, rel_db, ff.shaft_hz, combs, speed_tolerance,
                                           known_combs_hz)
    scores = {}
    for name, base, side, n in combs:
        found = score_family(freqs, rel_db, name, base, side, n, speed_tolerance,
                             comb_levels=levels)
        if name == BALL and base < 1.5 * ff.bsf_hz:  # the BSF comb: report its 2 BSF line
            found = FamilyScore(BALL, found.score_db, 2.0 * found.frequency_hz, found.scale,
                                found.harmonics_db, found.sidebands_db)
        if name not in scores or found.score_db > scores[name].score_db:
            scores[name] = found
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
        return Detection(NONE, conf, float('nan'), 1.0, scores, present)
    # Confidence: margin above the threshold and above the runner-up, each mapped to 0..1.
    above = 1.0 - np.exp(-(best.score_db - threshold_db) / 6.0)
    margin = 1.0 - np.exp(-max(best.score_db - runner.score_db, 0.0) / 4.0)
    confidence = float(np.clip(0.5 + 0.5 * above, 0, 1) * np.clip(0.4 + 0.6 * margin, 0, 1))
    return Detection(best.fault_type, confidence, best.frequency_hz, best.scale, scores, present)


def sideband_heights_db(freqs_hz, rel_db, line_hz, spacings_hz, n_harmonics,
                        half_width_bins=1):
    """
    Return the median height (dB) of the +-s sidebands around k ``line_hz`` for each spacing.

    Harmonics k = 1..``n_harmonics``; ``rel_db`` is the envelope spectrum above its background
    (:func:`relative_db`); each sideband is measured as :func:`score_family` measures a line.
    """
    freqs = np.asarray(freqs_hz, dtype=np.float64)
    spacings = np.atleast_1d(np.asarray(spacings_hz, dtype=np.float64))
    centres = line_hz * np.arange(1, n_harmonics + 1)
    lines = np.concatenate([centres[None, :] - spacings[:, None],
                            centres[None, :] + spacings[:, None]], axis=1)
    heights = _nanmedian_rows(_peaks_db(rel_db, freqs, lines, half_width_bins))
    return np.where(np.isfinite(heights), heights, -np.inf)  # all-NaN rows: -inf


def sideband_spacing(freqs_hz, rel_db, line_hz, low_hz, high_hz, n_harmonics=3,
                     half_width_bins=1):
    """
    Return ``(spacing_hz, height_db)``: the strongest sideband spacing of a line in a range.

    Searches s in ``[low_hz, high_hz]`` in quarter-bin steps for the highest median +-s
    sideband height around the line's first ``n_harmonics`` harmonics
    (:func:`sideband_heights_db`); ``(nan, -inf)`` when no sideband lies in the spectrum.
    """
    freqs = np.asarray(freqs_hz, dtype=np.float64)
    df = freqs[1] - freqs[0]
    spacings = np.arange(max(low_hz, df), max(high_hz, low_hz) + 0.125 * df, 0.25 * df)
    if spacings.size == 0:
        return float('nan'), -np.inf
    heights = sideband_heights_db(freqs, rel_db, line_hz, spacings, n_harmonics,
                                  half_width_bins)
    i = int(np.argmax(heights))
    if not np.isfinite(heights[i]):
        return float('nan'), -np.inf
    return float(spacings[i]), float(heights[i])


@dataclass(frozen=True)
class SpeedCheck:
    """
    The sidebands of a found outer-race line that point to another family at another speed.

    ``fault_type`` (inner race or ball) and ``shaft_hz`` are the reading the sidebands fit;
    ``line_hz`` the found line, ``spacing_hz`` the sideband spacing, ``sideband_db`` their
    median height above the background, ``given_db`` that of the sidebands at the given
    shaft rate and ``median_db`` that of all spacings searched (an unmodulated line's).
    """

    fault_type: str
    shaft_hz: float
    given_shaft_hz: float
    line_hz: float
    spacing_hz: float
    sideband_db: float
    given_db: float
    median_db: float


# Sideband heights (dB) that say the line is modulated at the reading's spacing: above the
# background, above the median spacing, and above the given shaft rate's sidebands (a real
# outer-race line at the right speed may carry shaft-rate sidebands from unbalance or load
# variation, e.g. CWRU's; a misread inner-race line carries none at the wrong rate). Margins
# measured in README.md (known limits).
SIDEBAND_THRESHOLD_DB = 15.0
SIDEBAND_CONTRAST_DB = 8.0
SIDEBAND_OVER_GIVEN_DB = 6.0
# Sidebands closer than this (bins) sit in the line's own window and slip skirt.
MIN_SIDEBAND_BINS = 6


def speed_readings(freqs_hz, amplitude, bearing, shaft_hz, line_hz, speed_tolerance=0.015,
                   n_harmonics=3, rel_db=None):
    """
    Return a :class:`SpeedCheck` for each other reading of a line found as BPFO at shaft_hz.

    The line is read as BPFI of a shaft rate s (sidebands at +-s) and as 2 BSF of a shaft rate
    s (sidebands at +-FTF(s)); readings within ``speed_tolerance`` of ``shaft_hz``, or whose
    sidebands would sit in the line's own window, are left out. Each gives the measured
    sideband heights; :func:`check_speed` decides. ``rel_db``: :func:`relative_db` of the
    spectrum (reuse; computed when None).
    """
    freqs = np.asarray(freqs_hz, dtype=np.float64)
    df = freqs[1] - freqs[0]
    if rel_db is None:
        rel_db = relative_db(freqs, amplitude, bearing, shaft_hz)
    n = int(min(n_harmonics, (freqs[-1] - 2.2 * shaft_hz) // line_hz))
    if n < 1:
        return []

    def near(spacing_hz):  # the spacing to the speed tolerance and half a bin
        return sideband_spacing(freqs, rel_db, line_hz, spacing_hz * (1 - speed_tolerance)
                                - 0.5 * df, spacing_hz * (1 + speed_tolerance) + 0.5 * df,
                                n)[1]

    # 0.2-2.2 times the given rate spans both readings' spacings for the presets.
    broad = sideband_heights_db(freqs, rel_db, line_hz,
                                np.arange(0.2 * shaft_hz, 2.2 * shaft_hz, 0.5 * df), n)
    broad = broad[np.isfinite(broad)]
    median_db = float(np.median(broad)) if broad.size else 0.0
    given_db = near(shaft_hz)
    unit = fault_frequencies(bearing, 1.0)
    # The shaft rate each reading needs for this line, and its sideband spacing per shaft hertz.
    readings = {INNER_RACE: (line_hz / unit.bpfi_hz, 1.0),
                BALL: (line_hz / (2.0 * unit.bsf_hz), unit.ftf_hz)}
    out = []
    for fault_type, (reading_hz, per_shaft) in readings.items():
        spacing_hz = reading_hz * per_shaft
        if (abs(reading_hz / shaft_hz - 1.0) <= speed_tolerance
                or spacing_hz < MIN_SIDEBAND_BINS * df):
            continue
        out.append(SpeedCheck(fault_type, float(reading_hz), float(shaft_hz), float(line_hz),
                              float(spacing_hz), float(near(spacing_hz)), float(given_db),
                              median_db))
    return out


def check_speed(freqs_hz, amplitude, bearing, shaft_hz, detection, speed_tolerance=0.015,
                n_harmonics=3, rel_db=None):
    """
    Check an outer-race decision's speed by the sidebands of its line; None when consistent.

    An outer-race defect is stationary, so its BPFO lines carry no sidebands that follow the
    defect; an inner-race defect turns with the shaft through the load zone and its BPFI lines
    carry +-f_s sidebands, a rolling element's 2 BSF lines +-FTF (Randall & Antoni 2011,
    MSSP 25, section 3). When the found line, read as BPFI (or 2 BSF) of a shaft rate that
    differs from ``shaft_hz`` by more than ``speed_tolerance``, carries clear sidebands at the
    spacing that reading predicts (:func:`speed_readings`), the given speed is wrong: the
    strongest such reading is returned. ``rel_db``: :func:`relative_db` of the spectrum (reuse;
    computed when None).
    """
    if detection.fault_type != OUTER_RACE or not np.isfinite(detection.fundamental_hz):
        return None
    fits = [r for r in speed_readings(freqs_hz, amplitude, bearing, shaft_hz,
                                      detection.fundamental_hz, speed_tolerance, n_harmonics,
                                      rel_db)
            if r.sideband_db >= SIDEBAND_THRESHOLD_DB
            and r.sideband_db - r.median_db >= SIDEBAND_CONTRAST_DB
            and r.sideband_db - r.given_db >= SIDEBAND_OVER_GIVEN_DB]
    return max(fits, key=lambda r: r.sideband_db) if fits else None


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
