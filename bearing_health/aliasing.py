"""
One-spacing aliasing decision: is an outer-race spall shorter or longer than 2 pi / Z.

When the spall is longer than one element spacing phi, element k+1 enters before element k
leaves, so the entry -> exit timing reads theta_d mod phi (physics.md D5, F12): timing alone
cannot tell a 10 deg from a 50 deg spall on the 6205. This module decides from one vibration
channel with features that timing cannot give, all ratios measured within the signal
itself so that the unknown sensor / housing transfer function cancels to first order:

1. **Stiffness-state frequency ratio** (physics.md D5 (i)/(ii)). Each pass alternates between
   two stiffness states: between the detected entry and the next exit (the "gap") and between
   that exit and the next entry (the "rest"). Short spall: gap = one element unloaded, rest =
   intact; long spall: gap = two elements unloaded, rest = one. The shaft-on-bearing mode
   rings freely in each state, so the ratio of its frequencies, sqrt(k_gap / k_rest), is
   measured by a joint linear-prediction (Prony, covariance method) fit over all gap segments
   and over all rest segments of the low band, and compared with the ratio the quasi-static
   solver predicts for both hypotheses at the operating load (6205, 1 kN: about 0.80 short
   vs 0.69 long). Only the ratio is used, never the absolute frequency (which needs the
   unknown shaft mass and housing).
2. **An event while nothing should be in the spall** (physics.md D5, floor contact). In the
   rest window of a short spall no element is over it, so the impact-band envelope, averaged
   synchronously on the exits (and on the entries), must be flat there; in a long spall the
   element that entered in the gap is still inside it and may land on the floor or strike
   roughness, which shows as a synchronous burst in the rest window. The feature is the
   largest rise of that average over its running minimum in the rest window (a ratio within
   one band: transfer-function free; the exit's ring-down only decays). It is one-sided: its
   presence says "beyond", its absence says nothing.
3. **The same ratio from windows too short for linear prediction** (a second reading). The
   state with the long windows gives the mode (the spectral peak of its windows near the
   linear-prediction mode, or the strongest peak when linear prediction finds no pair);
   each hypothesis then fixes the mode frequency in the other state. One damped mode of that
   fixed frequency, with free amplitude and phase per window (no offset term), is fitted to
   every short window; the residual over all windows, scanned over the ratio, gives the best
   ratio and which hypothesis fits better, with its significance and the scatter of the
   ratio from blocks of passes. It works from 1.5 periods of the mode per window (linear
   prediction needs 3), from half a period when it reads against its own bias (no offset
   term: the quasi-static step of the stiffness change makes the short state's mode read
   low, so short gap windows reading "shorter" or short rest windows reading "longer" are
   conservative readings; with the bias, 1.1-period gap windows of shorter spalls read up
   to 1.35 x their shift on random structures).

**How a reading decides** (physics.md D4/D5, Rayleigh's quotient). The structure around the
bearing (shaft bending, housing compliance, masses) takes a share of the modal strain
energy, so it can only compress the bearing's frequency shift: a reading is c x the
prediction with c in ``compression_range`` (default 0.75 .. 1.05: the bearing holds at least
three quarters of the shaft mode's strain energy). The longer hypothesis also allows more
shift (down to 1.6 x its prediction: beyond that the mode is taken as spurious). A reading
decides only when it lies within one standard deviation of one hypothesis's range and at
least one clear of the other's, whose edge already is its most compressed case; a reading
with less shift than the shorter hypothesis allows decides nothing. The bound is not tight
the other way: on random structures (heavy shafts on compliant pedestals) shorter spalls read
up to about 1.35 x their predicted shift (the state-mean model's error, coupling with other
modes), and longer ones down to about 0.56 x theirs (a pedestal mode below the shaft mode
takes strain energy; a three-mass model of such a structure gives the same), so the ratio
decides only when the longer hypothesis predicts at least ``MIN_LONG_SHORT_SHIFT`` (1.5) x
the shorter's shift (the 6205: 1.55-1.7). Closely spaced predictions (the nu209 roller,
about 0.86 / 0.82, 1.33 x) therefore decide only from the rest-window burst. The two
readings must not lean to opposite sides; the linear-prediction reading counts only when its
mode is the spectral peak of the long windows (within 5 %).

4. **Which exit the entry keeps time with** (physics.md A4, slip as each element's own
   jitter; :mod:`bearing_health.element_jitter`). Averaged over passes aligned on the exit
   that follows it, the window before the exit adds up coherently when its entry is the own
   element's (a shorter spall); a longer spall's entry there is the next element's, coherent
   when aligned on the next exit and smeared by two elements' relative jitter on this one.
   It is one-sided, like the burst: the next exit's alignment 1.5 dB
   (``element_jitter.LONGER_DB``) over the own, over the previous exit's and over the one
   after the next's, well above noise, says "beyond" (in 928 simulated shorter spalls, with
   the events given or located here, it never did; the reverse was seen in longer spalls
   just over one spacing, whose entry lies in the exiting element's approach to the exit
   corner). A timing jitter common to all elements (a varying cage speed) cannot give it
   either: the own exit is always the nearer in time. The other way it only vetoes: a
   frequency reading of "shorter" whose entry window leans to the next exit's timing by
   ``JITTER_SHORTER_VETO_DB`` decides nothing.

The decision is ``None`` (undetermined) with a reason whenever the evidence is weak: too few
passes, stiffness windows under one period of the mode, no stiffness modulation seen,
readings between the hypotheses or disagreeing, a fitted mode that explains under half the
short windows' energy or is not consistent over the blocks of passes.
"""

from dataclasses import dataclass, replace
import functools
import math
from statistics import median
from typing import NamedTuple

from bearing_health import sizing
from bearing_health.bearing import BearingGeometry, cage_speed_rad_s, fault_frequencies
from bearing_health.defect import OuterRaceDefect
from bearing_health.element_jitter import entry_alignment, LONGER_DB
from bearing_health.errors import (BearingHealthError, ParameterError, require_range,
                                   SignalError)
from bearing_health.free_response import (dominant_mode, fixed_mode_residuals, has_mode,
                                          parabolic_minimum, segment_modes, spectral_peak_hz,
                                          window_bounds, window_matrix)
from bearing_health.quasistatic import solve_equilibrium, stiffness_sweep
from bearing_health.signal import (check_signal, RING_DOWN_FACTOR, robust_sd,
                                   squared_envelope_rfft, whiten)
import numpy as np
from scipy import fft as sp_fft
from scipy import signal as sps

LOW_BAND_EDGE_HZ = 60.0
N_BLOCKS = 5
MAX_DAMPING = 0.4
MAX_PAIR_RATIO = 0.95
MAX_PAIR_DAMPING = 0.25
# Linear-prediction mode vs the spectral peak of the long windows, fraction (a pole 7.5 %
# off the peak paired another mode: a shorter spall read 1.4 x its shift).
MODE_AGREEMENT = 0.05
EDGE_FRACTION = 0.92  # linear-prediction modes above this x the band top are not trusted
FINE_BAND_FACTOR = 2.0  # top of the fixed-mode fits' band / top of the mode band
FIT_BAND_FRACTION = 0.6  # highest fixed-mode frequency / top of the mode band
SPURIOUS_FACTOR = 1.6  # more shift than this x the longer prediction: a spurious mode
SHORT_FIT_CYCLES = 4.0  # periods of the slowest hypothesised mode kept per window
HYPOTHESIS_POINTS = 7  # fixed-mode frequencies per hypothesis across its compression range
SHORT_FIT_TOLERANCE = 0.04  # log units, about one scan step and a half
OWN_SHORTER_CYCLES = 2.0  # fixed-mode periods for 'shorter' with own synchronisation
# Shorter spalls' readings reached about 1.35 x their predicted log shift on random structures
# (state-mean model error, mode coupling), longer ones 0.56 x (a pedestal mode below the shaft
# mode): with a longer hypothesis predicting less than this x the shorter's shift the two
# cannot be told apart by the frequency ratio, either way.
MIN_LONG_SHORT_SHIFT = 1.5
# A frequency reading of 'shorter' is void when the entry window leans this much (dB) to the
# next exit's timing (feature 4): a shorter spall's entry keeps its own exit's.
JITTER_SHORTER_VETO_DB = 0.5
# Fewest usable passes the rest-window burst is read on.
MIN_BURST_PASSES = 16
# The burst is read only where the exits stand this many times over the average's median in
# its band (simulated: 7 and more; a CWRU record low-passed at 5 kHz, no impact left in the
# band: 3.5, and a 2.8 'burst' had called a 0.5 mm pit 19.5 mm, beyond one spacing).
MIN_EXIT_CONTRAST = 5.0


@dataclass(frozen=True)
class AliasingOptions:
    """
    Tuning of :func:`decide_aliasing` (frozen; validated at construction).

    Attributes
    ----------
    mode_band_hz : (float, float)
        Band searched for the shaft-on-bearing mode, hertz (the low band; its top also sets the
        decimated rate, 2.5 x the top).
    ar_orders : tuple of int
        Linear-prediction orders of the joint segment fits (the median over them is used).
    min_cycles : float
        Shortest gap / rest window, in periods of the mode, for the frequency ratio read by
        linear prediction (3: at 2.5-2.8 periods shorter and longer spalls on heavy-shaft
        structures read 1.3 x and 0.55 x their predicted shift).
    max_cycles : float
        Longest part of each window used, in periods of the rest-state mode (the ringing
        decays into the noise after that).
    min_passes : int
        Fewest usable passes.
    defect_angle_rad : float or None
        The (corrected, aliased) spall angle for the short hypothesis; None: the gap angle
        plus the two contact half-widths.
    defect_centre_angle_rad : float
        Spall centre from the load-zone centre, radians (as ``OuterRaceDefect``).
    defect_depth_m : float
        Spall depth used in the quasi-static predictions, metres (deep: unloaded elements).
    model_spread : float
        Uncertainty of the quasi-static prediction itself (gap angle, state averaging), as a
        fraction of each hypothesis's predicted log frequency ratio.
    min_short_cycles : float
        Shortest window of the shorter state, in periods of the slowest hypothesised mode,
        for the fixed-mode fit (a second reading of the ratio; the only one when the windows
        are under ``min_cycles``) when its reading leans with the fit's bias.
    min_short_cycles_against_bias : float
        The same for a fixed-mode reading that leans against the fit's bias in windows under
        a period (the quasi-static step lowers the short state's fitted frequency): short gap
        windows reading the shorter spall, short rest windows the longer one.
    min_short_t : float
        Least block t value of that fit's log residual ratio for it to count.
    compression_range : (float, float)
        Range of the factor c by which the structure around the bearing scales the log
        frequency shift (measured log ratio = c x predicted). Rayleigh's quotient bounds it by
        1 (a compliance in series with the bearing only takes a share of the modal strain
        energy); the upper end allows for the finite stiffness step, the lower end is the
        assumed least share of the bearing in the shaft mode's strain energy (default 0.75:
        a heavier shaft on a stiff roller bearing in a compliant housing reached about 0.77
        in the simulator).
    ratio_sd_floor : float
        Smallest measurement spread of the log frequency ratio assumed.
    impact_band_hz : (float, float) or None
        Band of the impact envelope; None: the upper part of the spectrum (fs/8 .. 0.45 fs).
    burst_threshold : float
        Peak-to-floor ratio of the exit- or entry-synchronous impact envelope in the rest window
        above which a burst counts as an event with no element in a short spall (the stronger
        of the two alignments is read, which raises the false-alarm rate a little).
    min_confidence : float
        Below this the decision is ``None``.
    element_jitter : bool
        Hear which exit the entry keeps time with (feature 4; False: the other features
        alone).

    """

    mode_band_hz: tuple = (150.0, 5000.0)
    ar_orders: tuple = (4, 5, 6, 8, 10)
    min_cycles: float = 3.0
    max_cycles: float = 8.0
    min_passes: int = 8
    defect_angle_rad: float = None
    defect_centre_angle_rad: float = 0.0
    defect_depth_m: float = 1e-3
    model_spread: float = 0.05
    min_short_cycles: float = 1.5
    min_short_cycles_against_bias: float = 0.5
    min_short_t: float = 3.0
    compression_range: tuple = (0.75, 1.05)
    ratio_sd_floor: float = 0.02
    impact_band_hz: tuple = None
    burst_threshold: float = 2.5
    min_confidence: float = 0.75
    element_jitter: bool = True

    def __post_init__(self):
        lo, hi = (float(v) for v in self.mode_band_hz)
        require_range('mode_band_hz[0]', lo, LOW_BAND_EDGE_HZ, 1e6)
        require_range('mode_band_hz[1]', hi, lo, 1e6, low_inclusive=False)
        if not self.ar_orders or any(int(p) != p or not 2 <= p <= 40 for p in self.ar_orders):
            raise ParameterError('ar_orders', self.ar_orders, 'must be whole numbers in 2..40')
        require_range('min_cycles', self.min_cycles, 0.2, 20.0)
        require_range('max_cycles', self.max_cycles, self.min_cycles, 1000.0)
        require_range('min_passes', self.min_passes, 3, 10000)
        if self.defect_angle_rad is not None:
            require_range('defect_angle_rad', self.defect_angle_rad, 0.0, math.pi,
                          low_inclusive=False)
        require_range('defect_centre_angle_rad', self.defect_centre_angle_rad, -math.pi, math.pi)
        require_range('defect_depth_m', self.defect_depth_m, 0.0, 0.05, low_inclusive=False)
        require_range('model_spread', self.model_spread, 0.0, 2.0)
        require_range('min_short_cycles', self.min_short_cycles, 0.2, 20.0)
        require_range('min_short_cycles_against_bias', self.min_short_cycles_against_bias, 0.2,
                      20.0)
        require_range('min_short_t', self.min_short_t, 0.0, 1e3)
        c_lo, c_hi = (float(v) for v in self.compression_range)
        require_range('compression_range[0]', c_lo, 0.1, 1.0)
        require_range('compression_range[1]', c_hi, c_lo, 2.0, low_inclusive=False)
        require_range('ratio_sd_floor', self.ratio_sd_floor, 0.001, 1.0)
        if self.impact_band_hz is not None:
            require_range('impact_band_hz[0]', self.impact_band_hz[0], 0.0, 1e7)
            require_range('impact_band_hz[1]', self.impact_band_hz[1], self.impact_band_hz[0],
                          1e7, low_inclusive=False)
        require_range('burst_threshold', self.burst_threshold, 1.0, 1e6)
        require_range('min_confidence', self.min_confidence, 0.5, 1.0)


@dataclass(frozen=True)
class AliasingDecision:
    """
    Result of :func:`decide_aliasing`.

    Attributes
    ----------
    beyond_one_spacing : bool or None
        True: the spall is longer than one element spacing (add one spacing to the timing
        size); False: shorter; None: undetermined (see ``reason``).
    confidence : float
        Probability-like confidence in the decision, 0..1 (0.5 or less when undetermined).
    evidence : dict
        Plain floats / strings: measured features and the values predicted for each hypothesis
        (``freq_ratio_measured``, ``freq_ratio_short``, ``freq_ratio_long``, ...).
    reason : str
        One-line explanation.

    """

    beyond_one_spacing: object
    confidence: float
    evidence: dict
    reason: str

    def to_dict(self):
        """Plain JSON-ready dict."""
        return {'beyond_one_spacing': self.beyond_one_spacing,
                'confidence': float(self.confidence), 'evidence': dict(self.evidence),
                'reason': self.reason}


# --- predictions (quasi-static, physics.md D1-D5) ---------------------------------------------

@functools.lru_cache(maxsize=64)
def contact_half_width_rad(bearing, load_n):
    """
    Angular contact half-width x_d / R_o of the most loaded element, radians (physics.md A3).

    x_d = sqrt(2 r_eff delta) with r_eff = r R_o / (R_o - r), delta the outer Hertz approach.
    """
    eq = solve_equilibrium(bearing, load_n)
    delta = max(float(np.max(eq.element_outer_approach_m)), 0.0)
    r = bearing.element_radius_m
    radius_o = bearing.outer_race_radius_m
    r_eff = r * radius_o / (radius_o - r)
    return math.sqrt(2.0 * r_eff * delta) / radius_o


def _state_stiffness(bearing, load_n, defect_angle_rad, centre_rad, depth_m, steps):
    """Mean k_yy (N/m) by number of unloaded elements over the spall, over one spacing."""
    # Consecutive windows of a stream repeat the operating point: memoised, the angle rounded
    # to 1e-4 rad (far below what the state means resolve).
    return dict(_state_stiffness_cached(bearing, float(load_n), round(defect_angle_rad, 4),
                                        float(centre_rad), float(depth_m), int(steps)))


@functools.lru_cache(maxsize=64)
def _state_stiffness_cached(bearing, load_n, defect_angle_rad, centre_rad, depth_m, steps):
    defect = OuterRaceDefect(length_m=defect_angle_rad * bearing.outer_race_radius_m,
                             depth_m=depth_m, centre_angle_rad=centre_rad)
    sweep = stiffness_sweep(bearing, load_n, defect, cage_steps=steps,
                            span_rad=bearing.element_spacing_rad)
    z = bearing.n_elements
    angles = (sweep.cage_angles_rad[:, None] + bearing.element_spacing_rad * np.arange(z)
              - centre_rad)
    rel = (angles + math.pi) % (2.0 * math.pi) - math.pi
    inside = np.abs(rel) < 0.5 * defect_angle_rad
    loads = sweep.element_loads_n
    unloaded = inside & (loads < 0.02 * loads.max(axis=1, keepdims=True))
    count = unloaded.sum(axis=1)
    k = sweep.k_yy_n_per_m
    return tuple((int(c), float(k[count == c].mean())) for c in np.unique(count))


def predicted_frequency_ratios(bearing, load_n, defect_angle_rad, centre_rad=0.0,
                               depth_m=1e-3, steps=120):
    """
    Predict f_gap / f_rest of the shaft-on-bearing mode for the short and long hypotheses.

    Short: spall ``defect_angle_rad`` (gap: one unloaded element, rest: none); long: the same
    plus one spacing (gap: two, rest: one). f ~ sqrt(k_yy) in each state (physics.md D4/D5).
    Returns ``(ratio_short, ratio_long, stiffness_dict)`` with the state stiffnesses in N/m.
    """
    phi = bearing.element_spacing_rad
    out = {}
    ratios = []
    for m, angle in ((0, defect_angle_rad), (1, defect_angle_rad + phi)):
        states = _state_stiffness(bearing, load_n, angle, centre_rad, depth_m, steps)
        name = 'long' if m else 'short'
        if m == 0 and 1 not in states and 0 in states:
            # A spall narrower than the footprint: the element bridges it and is never
            # unloaded, so the gap barely changes the stiffness (ratio ~1).
            out['k_rest_short_n_per_m'] = out['k_gap_short_n_per_m'] = states[0]
            ratios.append(1.0)
            continue
        if m not in states or m + 1 not in states:
            raise ParameterError('defect_angle_rad', defect_angle_rad,
                                 'gives no unloaded-element state in the quasi-static model')
        out[f'k_rest_{name}_n_per_m'] = states[m]
        out[f'k_gap_{name}_n_per_m'] = states[m + 1]
        ratios.append(math.sqrt(states[m + 1] / states[m]))
    return ratios[0], ratios[1], out


# --- event synchronisation ----------------------------------------------------------------

def _impact_band(fs_hz, options):
    if options.impact_band_hz is not None:
        lo, hi = options.impact_band_hz
        return (lo, min(hi, 0.49 * fs_hz))
    return (fs_hz / 8.0, 0.45 * fs_hz)


def _impact_envelope(x, fs_hz, band_hz):
    """
    Return the squared envelope of the impact band (Randall, "Modern envelope analysis").

    The record is zero-padded to a fast FFT length (a record's sample count can have large
    prime factors); the band-pass kernel reaches a few samples, so only samples near the
    record's two ends differ from the circular result.
    """
    n_fft = sp_fft.next_fast_len(x.size, real=True)
    spectrum = sp_fft.rfft(x, n_fft)
    return squared_envelope_rfft(spectrum, n_fft, fs_hz, band_hz)[:x.size]


def _find_exits(env, fs_hz, period_s):
    """Impact (exit) times, seconds: one peak of the impact-band envelope per pass period."""
    smooth = max(1, int(2e-4 * fs_hz))
    env = np.convolve(env, np.ones(smooth) / smooth, mode='same')
    peaks, _ = sps.find_peaks(env, distance=max(1, int(0.7 * period_s * fs_hz)))
    if peaks.size == 0:
        return np.array([])
    heights = env[peaks]
    keep = heights > max(4.0 * np.median(env), 0.2 * np.median(heights))
    # The exit is the onset of the impact burst (the first strike of the exit corner), not its
    # largest peak: walk back while the envelope stays above 10 % of the peak (at most 2 ms).
    onsets = []
    back = int(min(2e-3, 0.2 * period_s) * fs_hz)
    for p in peaks[keep]:
        level = 0.1 * env[p]
        i = p
        while i > max(p - back, 0) and env[i - 1] > level:
            i -= 1
        onsets.append(i)
    return np.array(onsets, dtype=np.float64) / fs_hz


def _pair_events(exits, entries, gap_s, period_s):
    """Return (entry, exit, next_entry) rows, seconds, one per usable pass."""
    exits = np.sort(np.asarray(exits, dtype=np.float64))
    starts = exits - gap_s
    if entries is not None and len(entries):
        # Each exit's latest earlier entry, when close enough before it to be its own.
        entries = np.sort(np.asarray(entries, dtype=np.float64))
        j = np.searchsorted(entries, exits) - 1
        before = entries[np.maximum(j, 0)]
        lag = exits - before
        own = (j >= 0) & (lag > 0.0) & (lag < min(1.5 * gap_s + 0.1 * period_s, period_s))
        starts = np.where(own, before, starts)
    keep = ((starts[:-1] < exits[:-1]) & (exits[:-1] < starts[1:])
            & (exits[1:] - exits[:-1] < 1.5 * period_s))
    return np.column_stack((starts[:-1][keep], exits[:-1][keep], starts[1:][keep]))


# --- feature 1: frequency ratio of the mode in the two stiffness states -------------------

@functools.lru_cache(maxsize=16)
def _band_sos(fs_hz, top_hz, low_pass=False):
    """Return Butterworth sections (band or low-pass) and their step-response state (cached)."""
    if low_pass:
        sos = sps.butter(6, top_hz, btype='low', fs=fs_hz, output='sos')
    else:
        sos = sps.butter(6, [LOW_BAND_EDGE_HZ, top_hz], btype='band', fs=fs_hz, output='sos')
    return sos, sps.sosfilt_zi(sos)


def _filtfilt(filt, x):
    """
    Zero-phase filtering, as ``scipy.signal.sosfiltfilt`` (odd padding, default length).

    ``filt`` is ``(sos, zi)`` from :func:`_band_sos`: the initial state is computed once.
    scipy's function takes no initial state and solves ``sosfilt_zi`` on every call (~0.5 ms,
    ~0.9 ms a call in all on the 51.2 kHz bench, two calls per decision), so its padding and
    two passes are repeated here; the results are the same to round-off (tested).
    """
    sos, zi = filt
    ntaps = 2 * sos.shape[0] + 1 - min(int(np.sum(sos[:, 2] == 0)), int(np.sum(sos[:, 5] == 0)))
    edge = min(3 * ntaps, x.size - 1)
    ext = np.concatenate((2.0 * x[0] - x[edge:0:-1], x, 2.0 * x[-1] - x[-2:-edge - 2:-1]))
    y, _ = sps.sosfilt(sos, ext, zi=zi * ext[0])
    y, _ = sps.sosfilt(sos, y[::-1], zi=zi * y[-1])
    y = y[::-1]
    return y[edge:y.size - edge] if edge > 0 else y


def _low_band(x, fs_hz, band_hz):
    """
    Return ``(y, fd, (y_fine, f_fine, top_fine_hz))``: the shaft-mode band, and a wider one.

    The fixed-mode fits want the mode well inside the pass band, so ``y_fine`` reaches
    ``FINE_BAND_FACTOR`` x higher than the mode band's top (at most 0.4 fs), at about 2.5
    samples per period of its top edge. ``y`` (linear prediction) is low-passed at the mode
    band's top from ``y_fine`` (which already has the high-pass edge) and decimated by a whole
    step to about 2.5 samples per period of that top: one way at every sample rate, half the
    filtering work of two band-passes at the full rate.
    """
    top = min(band_hz[1], 0.4 * fs_hz)
    top_fine = max(min(FINE_BAND_FACTOR * top, 0.4 * fs_hz), top)
    q_fine = max(1, int(fs_hz // (2.5 * top_fine)))
    fine = np.ascontiguousarray(_filtfilt(_band_sos(float(fs_hz), float(top_fine)), x)[::q_fine])
    f_fine = fs_hz / q_fine
    step = max(1, int(f_fine // (2.5 * top)))
    low = fine if top_fine <= top else _filtfilt(_band_sos(f_fine, float(top), low_pass=True),
                                                 fine)
    return np.ascontiguousarray(low[::step]), f_fine / step, (fine, f_fine, top_fine)


def _truncate(windows, length_s):
    return [(a, min(b, a + length_s)) for a, b in windows]


def _ratio_once(y, fs_hz, gap_windows, rest_windows, options, ratio_floor, orders):
    """
    Pair the rest-state mode with its gap-state counterpart, per order.

    The rest modes are tried by decreasing energy; the first one with a gap mode below
    ``MAX_PAIR_RATIO`` of its frequency (and above ``ratio_floor``) is the mode that feels
    the bearing stiffness (a housing mode that does not shift is skipped).
    """
    band_lo = options.mode_band_hz[0]
    band_hi = min(options.mode_band_hz[1], 0.4 * fs_hz)
    out = []
    rest_bounds = window_bounds(y.size, fs_hz, rest_windows)
    gap_bounds = window_bounds(y.size, fs_hz, gap_windows)
    for order in orders:
        rest_modes = segment_modes(y, fs_hz, rest_bounds, order)
        gap_modes = segment_modes(y, fs_hz, gap_bounds, order)
        candidates = sorted((m for m in rest_modes if band_lo <= m[0] <= band_hi
                             and -0.02 <= m[1] <= MAX_DAMPING), key=lambda m: -m[2])
        for rest in candidates:
            gap = dominant_mode(gap_modes, ratio_floor * rest[0], MAX_PAIR_RATIO * rest[0],
                                MAX_PAIR_DAMPING)
            if gap is None or rest[1] > MAX_PAIR_DAMPING:
                continue
            # A shifted mode, not two modes present in both states (noise and filter poles
            # are): the rest frequency must be (nearly) absent from the gap and vice versa.
            if (has_mode(gap_modes, rest[0], 0.5 * gap[2])
                    or has_mode(rest_modes, gap[0], 0.5 * rest[2])):
                continue
            out.append((gap[0] / rest[0], rest[0], gap[0], rest[1], gap[1]))
            break
    return out


def _frequency_ratio(y, fs_hz, gap_windows, rest_windows, options, ratio_floor):
    """
    Return (ratio, f_rest_hz, f_gap_hz, per-order ratios, per-block ratios, dampings) or None.

    The ratio is the median over the linear-prediction orders; the blocks (fifths of the
    passes) give the statistical scatter.
    """
    first = _ratio_once(y, fs_hz, gap_windows, rest_windows, options, ratio_floor,
                        options.ar_orders)
    if not first:
        return None
    first = [f[1] for f in first]
    # The free response decays (a few % damping): keep the first ``max_cycles`` periods of
    # each window, where the ringing stands above the noise, in both states alike.
    length_s = options.max_cycles / float(median(first))
    gap_windows = _truncate(gap_windows, length_s / max(ratio_floor, 0.5))
    rest_windows = _truncate(rest_windows, length_s)
    found = _ratio_once(y, fs_hz, gap_windows, rest_windows, options, ratio_floor,
                        options.ar_orders)
    if len(found) < min(2, len(options.ar_orders)):
        return None
    ratios = [f[0] for f in found]
    blocks = []
    n = len(gap_windows)
    block_orders = sorted(options.ar_orders)[len(options.ar_orders) // 2:][:2]
    for k in range(N_BLOCKS):
        part = slice(k * n // N_BLOCKS, (k + 1) * n // N_BLOCKS)
        got = _ratio_once(y, fs_hz, gap_windows[part], rest_windows[part], options,
                          ratio_floor, block_orders)
        if got:
            blocks.append(float(median([g[0] for g in got])))
    return (float(median(ratios)), float(median([f[1] for f in found])),
            float(median([f[2] for f in found])), ratios, blocks,
            (float(median([f[3] for f in found])), float(median([f[4] for f in found]))))


# --- feature 1b: the same ratio from windows too short for linear prediction -------------

def _short_window_score(y, fd, rows, gap_is_short, f_long_hz, zeta, log_ratios, options,
                        pivot_s, margin_s):
    """
    Score the two hypotheses on windows too short for linear prediction (physics.md D4/D5).

    The state with the long windows gives the mode (``f_long_hz``, damping ``zeta``, found by
    linear prediction and checked against the spectrum); each hypothesis then fixes the
    frequency in the other state, ``f_long * ratio`` (or ``/ ratio``), the ratio ranging over
    the structural compression of its prediction. One damped mode of that fixed frequency is
    fitted to every short window with free amplitude and phase, and the hypothesis whose
    frequency leaves the smaller residual wins; the scatter of that log residual ratio over
    blocks of passes gives its significance. Returns a dict (evidence) or None.
    """
    edge_s = 0.5 / min(options.mode_band_hz[1], 0.4 * fd)
    if gap_is_short:
        windows = [(a + pivot_s + edge_s + margin_s, b - edge_s - margin_s) for a, b, _ in rows]
    else:
        windows = [(b + edge_s + margin_s, c - pivot_s - edge_s - margin_s) for _, b, c in rows]
    # The ringing decays into the noise: at most SHORT_FIT_CYCLES periods of the slowest mode.
    slowest_hz = f_long_hz * (0.6 if gap_is_short else 1.0)
    windows = _truncate(windows, SHORT_FIT_CYCLES / slowest_hz)
    data, mask = window_matrix(y, fd, windows, 6)
    if data is None or data.shape[0] < max(options.min_passes, N_BLOCKS):
        return None
    length_s = float(np.median(mask.sum(axis=1))) / fd
    c_lo, c_hi = options.compression_range
    # Columns: each hypothesis's compressed range (HYPOTHESIS_POINTS each), then the free scan.
    grids = [np.exp(np.linspace(c_lo, c_hi, HYPOTHESIS_POINTS) * lr) for lr in log_ratios]
    scan = np.exp(np.linspace(math.log(0.45), math.log(1.05), 33))
    ratios = np.concatenate(grids + [scan])
    freqs = f_long_hz * ratios if gap_is_short else f_long_hz / ratios
    short_cols = slice(0, HYPOTHESIS_POINTS)
    long_cols = slice(HYPOTHESIS_POINTS, 2 * HYPOTHESIS_POINTS)
    scan_cols = slice(2 * HYPOTHESIS_POINTS, None)
    cycles = length_s * float(min(freqs[short_cols].min(), freqs[long_cols].min()))
    res = fixed_mode_residuals(data, mask, fd, freqs, zeta)
    energy = float(np.sum(data ** 2))
    blocks = np.array_split(np.arange(data.shape[0]), N_BLOCKS)
    # Per block: log residual ratio short / long (> 0: the long hypothesis fits better).
    scores = []
    for part in blocks + [np.arange(data.shape[0])]:
        r = res[part].sum(axis=0)
        scores.append(math.log(float(np.min(r[short_cols])) / float(np.min(r[long_cols]))))
    total = res.sum(axis=0)
    block_scores = np.array(scores[:-1])
    spread = float(np.std(block_scores, ddof=1))
    t_value = float(np.mean(block_scores)) / max(spread / math.sqrt(len(blocks)), 1e-9)
    # The free ratio between the scan points (parabola through the least residual and its
    # neighbours), and its measured scatter: the blocks' free ratios, spread / sqrt(blocks).
    log_scan = np.log(scan)
    free = parabolic_minimum(log_scan, total[scan_cols])
    block_free = [parabolic_minimum(log_scan, res[part, scan_cols].sum(axis=0))
                  for part in blocks]
    free_sd = float(np.std(block_free, ddof=1)) / math.sqrt(len(blocks))
    best_residual = float(np.min(total[scan_cols]))
    return {'short_window_ratio_measured': math.exp(free),
            'short_window_ratio_log_sd': free_sd,
            'short_window_log_residual_ratio': scores[-1],
            'short_window_t': t_value,
            'short_window_blocks_agree': float(np.all(np.sign(block_scores)
                                                      == np.sign(scores[-1]))),
            'short_window_explained': 1.0 - best_residual / max(energy, 1e-300),
            'short_window_cycles': cycles,
            'short_window_state': 'gap' if gap_is_short else 'rest',
            'short_window_mode_hz': float(f_long_hz)}


def _short_window_decision(fine, y, fd, rows, windows, gap_is_short, freqs_hz, dampings,
                           log_ratios, options, pivot_s, margin_s, evidence):
    """
    Return ``((free log ratio, its sd, against_bias) or None, note)`` of the short windows.

    ``against_bias``: the reading leans against the fit's bias (short gap windows reading the
    shorter spall, short rest windows the longer one).

    The long-state mode frequency is the long windows' spectral peak within -20 / +25 % of the
    linear-prediction mode. Gates (any failing gives None with the note): the periods in the
    short windows :func:`_short_window_cycle_limit` asks for, the fitted mode explaining at least
    half the short windows' energy, every block of passes preferring the same hypothesis, a
    block t value of at least ``min_short_t``, and the free best ratio inside (or next to)
    the preferred hypothesis's range.
    """
    long_windows = windows[1] if gap_is_short else windows[0]
    if freqs_hz is None:
        # No mode from linear prediction: the strongest spectral peak of the long windows
        # inside the mode band (a mode that does not shift fails the gates below).
        band = (2.0 * options.mode_band_hz[0], 0.8 * min(options.mode_band_hz[1], 0.4 * fd))
        zeta = 0.03
        peak = spectral_peak_hz(y, fd, long_windows, band[0] / 8.0, band_hz=band)
    else:
        f_long = freqs_hz[0] if gap_is_short else freqs_hz[1]
        zeta = min(max(dampings[0] if gap_is_short else dampings[1], 0.005), 0.2)
        # The long windows' spectral peak near the linear-prediction mode is the steadier
        # estimate of its frequency (the prediction poles wander with the order and noise).
        peak = spectral_peak_hz(y, fd, long_windows, f_long)
    evidence['short_window_spectral_peak_hz'] = float('nan') if peak is None else peak
    if peak is None:
        return None, 'no spectral peak of the mode in the long windows'
    f_long = peak
    # The fit takes the band-passed mode for a free damped sinusoid: keep the frequencies it
    # tries (the short state's, over both hypotheses) well inside the pass band.
    top_hz = fine[2]
    highest = f_long if gap_is_short else f_long / math.exp(SPURIOUS_FACTOR * log_ratios[1])
    if highest > FIT_BAND_FRACTION * top_hz:
        return None, (f'the mode ({f_long:.0f} Hz) is too near the top of the band '
                      f'({top_hz:.0f} Hz) for a fixed-mode fit')
    try:
        found = _short_window_score(fine[0], fine[1], rows, gap_is_short, f_long, zeta,
                                    log_ratios, options, pivot_s, margin_s)
    except (ValueError, FloatingPointError, np.linalg.LinAlgError):
        found = None
    if found is None:
        return None, 'too few short windows for a fixed-mode fit'
    evidence.update({k: v for k, v in found.items() if isinstance(v, (float, str))})
    state = found['short_window_state']
    text = (f'fixed-mode fit of the short {state} windows ({found["short_window_cycles"]:.1f} '
            f'cycles): ratio {found["short_window_ratio_measured"]:.3f}, block t '
            f'{found["short_window_t"]:+.1f}')
    free = math.log(found['short_window_ratio_measured'])
    mid = 0.5 * (log_ratios[0] + log_ratios[1])
    cycles = found['short_window_cycles']
    against_bias = (free > mid) if gap_is_short else (free < mid)
    limit = _short_window_cycle_limit(against_bias, free > mid, margin_s > 0.0, options)
    if cycles < limit:
        return None, f'{text}: under {limit:g} cycles' + (
            ' (own synchronisation)' if limit == OWN_SHORTER_CYCLES else '')
    if found['short_window_explained'] < 0.5:
        return None, f'{text}: the mode explains under half of the windows energy'
    if not found['short_window_blocks_agree'] or abs(found['short_window_t']) < \
            options.min_short_t:
        evidence['short_window_inconsistent'] = 1.0
        return None, f'{text}: not consistent over the pass blocks'
    # The residual comparison and the free best fit must agree on the side.
    if (free < mid) != (found['short_window_log_residual_ratio'] > 0.0):
        return None, f'{text}: the free fit and the hypothesis residuals disagree'
    return (free, found['short_window_ratio_log_sd'], against_bias), text


class Vote(NamedTuple):
    """
    One reading's vote on the frequency ratio (:func:`_range_vote`).

    ``score``: > 0 shorter, < 0 longer (larger = clearer), None undetermined; ``lean``: +1 / -1
    the side the reading is on, 0 none; ``note``: why it does not decide ('' when it does);
    ``between``: undecided because it lies between (or inside both of) the hypotheses' ranges.
    """

    score: object
    lean: float
    note: str
    between: bool = False


def _short_window_cycle_limit(against_bias, reads_shorter, own_timing, options):
    """
    Return the fewest periods per short window for a fixed-mode reading to count.

    Under ``min_short_cycles`` the fit, which has no offset term, takes the quasi-static step
    of the stiffness change (the shaft settling to its new sag, physics.md D5 (i)) for a
    flatter, lower-frequency mode: the short state's frequency reads low. A reading that leans
    against that bias (short gap windows reading the shorter spall, short rest windows the
    longer one) may decide from ``min_short_cycles_against_bias`` periods. Own
    synchronisation (``own_timing``) is coarser: windows that take in samples of the other
    state read less shift in either state (a gap window's mode reads high, a rest window's
    low), so there a reading of the shorter spall is no conservative reading and needs
    ``OWN_SHORTER_CYCLES`` (under it, longer spalls on heavy-shaft structures read 0.6 x
    their shift from 1.1-1.9 periods).
    """
    if own_timing and reads_shorter:
        return max(OWN_SHORTER_CYCLES, options.min_short_cycles)
    return options.min_short_cycles_against_bias if against_bias else options.min_short_cycles


def _same_mode(f_lp_hz, peak_hz):
    """Whether a linear-prediction mode is the spectral peak (within ``MODE_AGREEMENT``)."""
    return abs(peak_hz / f_lp_hz - 1.0) <= MODE_AGREEMENT


def _checked_lp_vote(lp_vote, f_lp_hz, peak_hz, short_inconsistent):
    """
    Return the linear-prediction :class:`Vote`, demoted to a lean when it cannot be checked.

    Its mode must be the long windows' spectral peak (:func:`_same_mode`): otherwise linear
    prediction paired another mode. And the short state's mode must be steady over the blocks
    of passes (``short_inconsistent``: the fixed-mode fit of those windows prefers different
    hypotheses in different blocks, low SNR or a wandering mode; an 8 dB shorter spall read
    1.19 x its shift): otherwise the reading of the same state may only lean.
    """
    if lp_vote is None or lp_vote.score is None:
        return lp_vote
    if not _same_mode(f_lp_hz, peak_hz):
        return Vote(None, lp_vote.lean, f'linear-prediction mode {f_lp_hz:.0f} Hz is not the '
                                        f'spectral peak {peak_hz:.0f} Hz')
    if short_inconsistent:
        return Vote(None, lp_vote.lean, 'the mode of the short windows is not steady over the '
                                        'pass blocks')
    return lp_vote


def _hypothesis_ranges(log_ratios, options):
    """Log-ratio ranges each hypothesis allows: c x its prediction (and more shift, longer)."""
    lr_s, lr_l = log_ratios
    c_lo, c_hi = options.compression_range
    return (c_hi * lr_s, c_lo * lr_s), (SPURIOUS_FACTOR * lr_l, c_lo * lr_l)


def _range_distances(reading, log_ratios, options):
    """Distances of a log-ratio reading from the shorter and the longer hypothesis's range."""
    return tuple(max(lo - reading, reading - hi, 0.0)
                 for lo, hi in _hypothesis_ranges(log_ratios, options))


def _range_vote(reading, log_ratios, sd, options):
    """
    Return the :class:`Vote` ``(score, lean, note, between)`` of one log-frequency-ratio reading.

    Each hypothesis allows the readings ``c x`` its predicted log ratio, c in
    ``compression_range`` (one-sided, Rayleigh); the longer one also allows more shift, down
    to ``SPURIOUS_FACTOR`` x its prediction. A reading decides only when it lies within one
    ``sd`` of one hypothesis's range (never past the shorter's least-shift edge) and at least
    one ``sd`` clear of the other's (whose edge is already its most compressed case), and only
    when its scatter ``sd`` is under the predictions' separation; ``score`` (> 0: short; None:
    undetermined) grows with that clearance, ``lean`` is the side the reading is on.
    A reading with less shift than the shorter hypothesis's most compressed case decides
    nothing: the structure then compresses more than assumed, and a longer spall compressed
    further by it reads the same (a compliant pedestal gave a longer spall c = 0.4).
    Nothing is decided when the longer prediction is under ``MIN_LONG_SHORT_SHIFT`` x the
    shorter's log shift: on random structures shorter spalls read up to ~1.35 x theirs and
    longer ones down to ~0.56 x, so such predictions cannot be told apart.
    """
    lr_s, lr_l = log_ratios
    if not (math.isfinite(reading) and math.isfinite(sd)):
        return Vote(None, 0.0, 'no finite reading or scatter')
    short_range, long_range = _hypothesis_ranges(log_ratios, options)
    d_short, d_long = _range_distances(reading, log_ratios, options)
    lean = 1.0 if d_short < d_long else -1.0
    if d_short == d_long:
        # Inside both ranges (closely spaced predictions overlap once compressed): the lean
        # is towards the nearer prediction.
        lean = 1.0 if abs(reading - lr_s) < abs(reading - lr_l) else -1.0
    if sd > lr_s - lr_l:
        # Not resolved: the reading scatters by more than the predictions' separation.
        return Vote(None, lean, f'the reading scatters (log sd {sd:.3f}) by more than the '
                                f'separation of the predictions')
    if reading > short_range[1]:
        return Vote(None, lean, 'less shift than the shorter hypothesis allows')
    if reading < long_range[0]:
        # Leans long (Rayleigh excludes the shorter one even more) but decides nothing.
        return Vote(None, -1.0, 'more shift than either hypothesis allows (a spurious mode?)')
    clearance = d_long if lean > 0 else d_short
    if min(d_short, d_long) > sd or clearance < sd:
        return Vote(None, lean, 'between the two hypotheses', between=True)
    if lr_l > MIN_LONG_SHORT_SHIFT * lr_s:
        return Vote(None, lean, f'the longer hypothesis predicts under {MIN_LONG_SHORT_SHIFT:g} '
                                f'x the shorter spall shift (closely spaced predictions)')
    return Vote(lean * min(3.0, 0.6 + clearance / sd), lean, '')


def _clear_lean(reading, log_ratios, sd, options):
    """Return +1 / -1 when ``reading`` is at least ``sd`` nearer the short / long range, else 0."""
    d_short, d_long = _range_distances(reading, log_ratios, options)
    if abs(d_short - d_long) < sd:
        return 0.0
    return 1.0 if d_short < d_long else -1.0


def _fixed_fit_vote(free, lp_vote, log_ratios, options):
    """
    Return the :func:`_range_vote` of the fixed-mode fit's ``(log ratio, sd)`` reading.

    Its scatter is the one measured over the blocks of passes, at least the scan's
    resolution. Between the two predictions only the one-sided compression bound (no more
    shift than the shorter spall gives) would exclude the shorter spall, and the fixed-mode
    fit (fixed anchor frequency and damping, no offset) can read more shift than the bearing
    gives: there it decides nothing when no linear-prediction reading checks it, nor when
    that reading lies between closely spaced predictions (the compressed longer range
    reaching into the shorter's, the nu209).
    """
    sd = max(0.5 * SHORT_FIT_TOLERANCE, free[1])
    vote = _range_vote(free[0], log_ratios, sd, options)
    c_lo, c_hi = options.compression_range
    overlap = c_lo * log_ratios[1] > c_hi * log_ratios[0]
    lp_between = overlap and lp_vote is not None and lp_vote.between
    # A linear-prediction reading that neither decides nor leans checks nothing either.
    lp_silent = lp_vote is not None and lp_vote.score is None and lp_vote.lean == 0.0
    if (lp_vote is None or lp_silent or lp_between) and \
            log_ratios[1] < free[0] < log_ratios[0]:
        return Vote(None, 0.0, 'between the two predictions, unchecked by linear prediction')
    return vote


def _combine_readings(lp_vote, free, short_note, lp_note, log_ratios, options,
                      need_support=False):
    """
    Return ``(score or None, source, note)`` from the two readings of the frequency ratio.

    ``lp_vote`` is the linear-prediction :class:`Vote` (:func:`_range_vote`) or None, ``free`` the
    fixed-mode fit's (log ratio, sd, against_bias) or None. Either may decide; if the two
    lean to opposite sides nothing is decided; when both decide the clearer one gives the
    score (they are two reads of one quantity, not independent evidence); the fixed-mode fit
    does not decide from between the two predictions unchecked (:func:`_fixed_fit_vote`).
    ``need_support``: the linear-prediction windows were too short to decide, so a decision
    also needs its clear lean the same way, unless the fixed-mode reading leans against the
    bias both share.
    """
    votes = []
    if lp_vote is not None:
        votes.append(('linear prediction', lp_vote, lp_note))
    if free is not None:
        vote = _fixed_fit_vote(free, lp_vote, log_ratios, options)
        note = f'{short_note}: {vote.note}' if vote.note else short_note
        votes.append(('fixed-mode fit', vote, note))
    elif short_note:
        lp_note = f'{lp_note}; {short_note}' if lp_note else short_note
        if votes:
            votes[0] = (votes[0][0], votes[0][1], lp_note)
    if not votes:
        return None, 'none', lp_note
    leans = {vote.lean for _, vote, _ in votes if vote.lean != 0.0}
    note = '; '.join(v[2] for v in votes if v[2])
    if len(leans) > 1:
        return None, 'none', f'the readings of the frequency ratio disagree ({note})'
    decided = [v for v in votes if v[1].score is not None]
    if not decided:
        return None, 'none', note
    # The too-short linear-prediction windows carry the same quasi-static step: a fixed-mode
    # reading against that bias needs no lean of it, only none the other way (checked above).
    against = free is not None and free[2]
    if need_support and not against and not (lp_vote is not None and lp_vote.lean != 0.0):
        return None, 'none', (f'{note}; the too-short linear-prediction reading does not '
                              f'clearly lean the same way')
    best = max(decided, key=lambda v: abs(v[1].score))
    source = best[0] if len(decided) == 1 else f'{best[0]} (both readings agree)'
    return best[1].score, source, note


# --- feature 2: a burst while no element should be in a short spall ------------------------

def _rest_burst(env, fs_hz, rows, guard_s, threshold, exit_guard_s):
    """
    Peak-to-floor ratio of the event-synchronous impact envelope in the rest window.

    ``env`` is the squared envelope of the impact band. In a longer spall the element in the
    spall during the rest entered at the start of the gap, and its floor landing and bounces
    (the simulator's element forces: 10-200 N contacts every 15-20 deg of cage angle) keep
    time with that entry, while the rest window opens at the other element's exit: the
    average is formed aligned on each, and the stronger reading (ratio / threshold) is kept.
    Returns ``(ratio, threshold_used)`` or None when the window is too short.
    """
    best = None
    for column in (1, 0):
        got = _aligned_rest_burst(env, fs_hz, rows, guard_s, threshold, column, exit_guard_s)
        if got is not None and (best is None or got[0] / got[1] > best[0] / best[1]):
            best = got
    return best


def _aligned_rest_burst(env, fs_hz, rows, guard_s, threshold, column, exit_guard_s):
    """
    Return ``(ratio, threshold)`` of the rest-window average aligned on ``rows[:, column]``.

    The window opens ``exit_guard_s`` after the exit burst's peak and closes ``guard_s``
    before the next entry.
    """
    ref = rows[:, column]
    # The rest window, exit to next entry, in samples from the alignment event.
    offset = int(round(float(np.median(rows[:, 1] - ref)) * fs_hz))
    n = int(float(np.median(rows[:, 2] - ref)) * fs_hz)
    if n - offset < 16:
        return None
    idx = np.rint(ref * fs_hz).astype(int)
    idx = idx[(idx >= 0) & (idx + n < env.size)]
    if idx.size < 3:
        return None
    avg = env[idx[:, None] + np.arange(n)[None, :]].mean(axis=0)
    smooth = max(1, int(2.5e-4 * fs_hz))
    avg = np.convolve(avg, np.ones(smooth) / smooth, mode='same')
    # Skip the exit burst (the strike and its rebounds) past its peak, and keep clear of the
    # next entry (slip of the next element): of the median one by a tenth of the window, and
    # of the earliest ones (2nd percentile), whose element's exit burst would come in early.
    length = n - offset
    exit_peak = offset + int(np.argmax(avg[offset:offset + max(2, length // 3)]))
    if avg[exit_peak] < MIN_EXIT_CONTRAST * float(np.median(avg)):
        return None  # (the band holds no impacts: a sensor that cuts it off, say)
    start = exit_peak + smooth + int(exit_guard_s * fs_hz)
    earliest = int(float(np.percentile(rows[:, 2] - ref, 2.0)) * fs_hz)
    stop = min(n - int(0.1 * length), earliest) - int(guard_s * fs_hz) - smooth
    if stop - start < 8:
        return None
    window = avg[start:stop]
    rise = _burst_rise(window)
    floor = float(np.median(window)) + 1e-300
    # Noise-adaptive threshold: the averaged envelope of noise scatters by its robust relative
    # spread; a burst must stand well clear of it as well as above the fixed ratio.
    spread = robust_sd(window, floor) / floor
    return rise, max(threshold, 1.0 + 8.0 * spread)


def _burst_rise(window):
    """
    Return the largest rise of a window's averaged envelope that can be a new event.

    A burst is a rise above everything before it in the window: the ring-down of the exit
    only decays, so the ratio to the running minimum is about 1 without a new event. Its beats
    do rise from their dips (two decaying modes: ((a + b) / (a - b))^2, any ratio), but their
    maxima only decay: a rise that stays under an earlier maximum of the window is no new
    event (a nu209 0.53 mm spall at 347 rpm had read 22.5 mm, "longer", from a beat 3.6 ms
    after its exit that rose 7 x from its dip). Nor is one under the window's opening level
    when that opens in the ring-down (``RING_DOWN_FACTOR`` x above the window's median): it
    opens on the exit burst's decaying flank, whose first beat would otherwise pass.
    Conservative: a weaker event after the ring-down has died out is not counted either (a
    late beat and an element's bounce look alike); only evidence for "longer" is lost.
    """
    if window.size == 0:
        return 1.0
    peaks = np.zeros(window.size)
    inner = (window[1:-1] >= window[:-2]) & (window[1:-1] > window[2:])
    peaks[1:-1] = np.where(inner, window[1:-1], 0.0)
    if window[0] > RING_DOWN_FACTOR * float(np.median(window)):
        peaks[0] = window[0]
    earlier = np.maximum.accumulate(np.concatenate(([0.0], peaks[:-1])))
    rises = window / np.minimum.accumulate(window + 1e-300)
    return float(np.max(np.where(window >= earlier, rises, 1.0)))


def _orders_disagree(log_orders, log_ratios, options):
    """
    Whether the linear-prediction orders pair the rest mode with different gap modes.

    ``log_orders`` are the orders' log frequency ratios: when one reads less shift than the
    shorter spall's most compressed case and another more than the longer spall predicts, they
    span both hypotheses, and the ratio depends on which mode the order took for the shifted one
    (a 6203 7.7 mm spall at 338 rpm read 0.40-0.95 against 0.775 / 0.60, rest 3588 Hz and gap
    1747 Hz at the median, and was called longer).
    """
    lr_s, lr_l = log_ratios
    return bool(np.any(log_orders > options.compression_range[0] * lr_s)
                and np.any(log_orders < lr_l))


# --- the decision ---------------------------------------------------------------------------

def _exit_climb_s(bearing, shaft_hz, load_n, gap_angle_rad, options, deflections=None):
    """
    Return the exiting element's climb time (s) over the exit corner (sizing.exit_climb_s).

    At 300 rpm a 1 mm drop takes several ms, which the rest window of a short spall would
    otherwise take for an event with nothing in the spall. ``deflections``:
    :func:`bearing_health.sizing.operating_deflections` at the load and the spall position
    (reuse; computed when None).
    """
    if deflections is None:
        deflections = sizing.operating_deflections(bearing, load_n,
                                                   options.defect_centre_angle_rad)
    return sizing.exit_climb_s(bearing, gap_angle_rad, shaft_hz, deflections,
                               options.defect_depth_m, options.defect_centre_angle_rad)


def _normal_cdf(z):
    return 0.5 * math.erfc(-z / math.sqrt(2.0))


def _compressed_log_likelihood(measured, predicted, sd, compression_range):
    """
    Return log p(measured | predicted) for a log ratio scaled by c ~ U(compression_range).

    p = (1 / |predicted| (c_hi - c_lo)) * integral over u = c * predicted of N(measured - u, sd):
    the uniform spread of the structural compression convolved with the Gaussian scatter.
    """
    c_lo, c_hi = compression_range
    a, b = sorted((c_lo * predicted, c_hi * predicted))
    mass = _normal_cdf((measured - a) / sd) - _normal_cdf((measured - b) / sd)
    if mass < 1e-300:
        # Far tail: the Gaussian density at the nearer end of the interval (log form).
        edge = a if abs(measured - a) < abs(measured - b) else b
        log_mass = (-0.5 * ((measured - edge) / sd) ** 2
                    - math.log(abs(measured - edge) / sd * math.sqrt(2.0 * math.pi)))
    else:
        log_mass = math.log(mass)
    return log_mass - math.log(abs(predicted) * (c_hi - c_lo))


def _logistic(log_odds):
    return 1.0 / (1.0 + math.exp(-max(min(log_odds, 50.0), -50.0)))


def _options(options):
    base = options.pop('options', None)
    if base is not None and not isinstance(base, AliasingOptions):
        raise ParameterError('options', base, 'must be an AliasingOptions')
    if base is None:
        return AliasingOptions(**options)
    if options:
        return replace(base, **options)
    return base


def decide_aliasing(signal, fs_hz, bearing, shaft_hz, load_n, gap_angle_rad, exit_times_s=None,
                    entry_times_s=None, deflections=None, whitened=None, **options):
    """
    Decide whether an outer-race spall is longer than one element spacing (physics.md D5).

    Parameters
    ----------
    signal : array_like
        One vibration channel (acceleration, any unit), uniformly sampled.
    fs_hz : float
        Sample rate, hertz.
    bearing : BearingGeometry
        The bearing.
    shaft_hz : float
        Shaft speed, hertz.
    load_n : float
        Radial load, newtons (> 0).
    gap_angle_rad : float
        Measured entry -> exit cage angle, radians (theta_d mod phi; 0 < gap < phi).
    exit_times_s, entry_times_s : array_like or None
        Per-pass detected exit (impact) and entry times, seconds from the first sample. Without
        exits the impacts are located here from the pass period; without entries they are
        exits minus the gap time.
    deflections : OperatingDeflections, optional
        :func:`bearing_health.sizing.operating_deflections` at ``load_n`` and the option
        ``defect_centre_angle_rad``, when the caller has them (computed when None).
    whitened : numpy.ndarray, optional
        The pre-whitened ``signal`` (AR residual), when the caller has it (computed when
        None).
    **options
        Fields of :class:`AliasingOptions` (or ``options=AliasingOptions(...)``).

    Returns
    -------
    AliasingDecision
        ``beyond_one_spacing`` True / False / None, confidence, evidence and reason. Signal
        problems give ``None`` with the reason (never an exception); bad parameters raise
        :class:`ParameterError`.

    """
    opt = _options(dict(options))
    if not isinstance(bearing, BearingGeometry):
        raise ParameterError('bearing', bearing, 'must be a BearingGeometry')
    fs_hz = require_range('fs_hz', fs_hz, 0.0, 1e8, low_inclusive=False)
    shaft_hz = require_range('shaft_hz', shaft_hz, 0.0, 1e4, low_inclusive=False)
    load_n = require_range('load_n', load_n, 0.0, 1e8, low_inclusive=False)
    phi = bearing.element_spacing_rad
    gap_angle_rad = require_range('gap_angle_rad', gap_angle_rad, 0.0, phi, low_inclusive=False,
                                  high_inclusive=False)
    evidence = {'gap_angle_deg': math.degrees(gap_angle_rad),
                'element_spacing_deg': math.degrees(phi)}
    try:
        x = check_signal(signal, fs_hz)
    except SignalError as exc:
        return AliasingDecision(None, 0.0, evidence, f'signal rejected: {exc}')
    if 0.4 * fs_hz <= 2.0 * opt.mode_band_hz[0]:
        return AliasingDecision(None, 0.0, evidence,
                                f'sample rate {fs_hz:g} Hz too low for the shaft-mode band '
                                f'(needs > {5.0 * opt.mode_band_hz[0]:g} Hz)')
    x = x - x.mean()
    omega_c = cage_speed_rad_s(bearing, shaft_hz)
    period_s = 1.0 / fault_frequencies(bearing, shaft_hz).bpfo_hz
    gap_s = gap_angle_rad / omega_c
    band_hz = _impact_band(fs_hz, opt)
    env = None
    if exit_times_s is None:
        env = _impact_envelope(x, fs_hz, band_hz)
        exit_times_s = _find_exits(env, fs_hz, period_s)
        evidence['events'] = 'located here'
        steps = np.diff(exit_times_s) / period_s
        periodic = (float(np.mean(np.abs(steps - np.round(steps)) < 0.15 * np.maximum(
            np.round(steps), 1.0))) if steps.size else 0.0)
        evidence['impact_train_periodic_fraction'] = periodic
        if periodic < 0.6:
            return AliasingDecision(None, 0.0, evidence,
                                    f'no periodic impact train at the pass period '
                                    f'({100.0 * periodic:.0f} % of the intervals)')
        # Own timing is coarser: keep the windows clear of the events by a margin.
        margin_s = min(5e-4, 0.1 * gap_s)
    else:
        evidence['events'] = 'given'
        margin_s = 0.0
    rows = _pair_events(exit_times_s, entry_times_s, gap_s, period_s)
    evidence['passes_used'] = float(rows.shape[0])
    if rows.shape[0] < opt.min_passes:
        return AliasingDecision(None, 0.0, evidence,
                                f'only {rows.shape[0]} usable passes (need {opt.min_passes})')

    # Predictions for both hypotheses at the operating load (quasi-static, physics.md D4).
    half_width = contact_half_width_rad(bearing, load_n)
    short_angle = opt.defect_angle_rad or gap_angle_rad + 2.0 * half_width
    try:
        r_short, r_long, states = predicted_frequency_ratios(
            bearing, load_n, short_angle, opt.defect_centre_angle_rad, opt.defect_depth_m)
    except ParameterError:
        return AliasingDecision(None, 0.0, evidence,
                                f'no quasi-static prediction: a {math.degrees(short_angle):.2g} '
                                f'deg spall leaves no element unloaded at {load_n:g} N')
    except BearingHealthError as exc:
        return AliasingDecision(None, 0.0, evidence, f'no quasi-static prediction: {exc}')
    evidence.update(states)
    evidence['freq_ratio_short'] = r_short
    evidence['freq_ratio_long'] = r_long
    evidence['defect_angle_short_deg'] = math.degrees(short_angle)
    evidence['defect_angle_long_deg'] = math.degrees(short_angle + phi)

    # Feature 2: burst in the rest window (one-sided evidence for "beyond"), clear of the
    # exiting element's climb over the exit corner.
    guard_s = max(2e-4, half_width / omega_c)
    exit_guard_s = max(guard_s, _exit_climb_s(bearing, shaft_hz, load_n, gap_angle_rad, opt,
                                              deflections))
    try:
        if env is None:
            env = _impact_envelope(x, fs_hz, band_hz)
        # (on fewer passes the floor is too uncertain: on 9-12 passes of a 2 mm spall at
        # 600 rpm the burst read 'beyond' at 0.75-0.79, on the record's 34 'shorter')
        burst = (_rest_burst(env, fs_hz, rows, guard_s, opt.burst_threshold, exit_guard_s)
                 if rows.shape[0] >= MIN_BURST_PASSES else None)
    except (ValueError, FloatingPointError, np.linalg.LinAlgError):
        burst = None
    evidence['rest_burst_ratio'] = float('nan') if burst is None else burst[0]
    evidence['rest_burst_threshold'] = opt.burst_threshold if burst is None else burst[1]

    # Feature 4: the exit that the entry keeps time with (one-sided evidence for "beyond").
    jitter = None
    if opt.element_jitter:
        if whitened is None:
            whitened, _ = whiten(x)
        try:  # (the window: from the contact half-width and 5 % of a period ahead of the
            # entry to the exiting element's climb ahead of the exit)
            jitter = entry_alignment(whitened, fs_hz, exit_times_s, gap_s,
                                     guard_s + 0.05 * period_s, exit_guard_s)
        except (ValueError, FloatingPointError):
            jitter = None
    if jitter is not None:
        evidence['entry_own_over_next_exit_db'] = jitter.contrast_db
        evidence['entry_others_over_next_exit_db'] = jitter.control_db
        evidence['entry_coherence_next_exit'] = jitter.coherence_next

    # Feature 1: frequency ratio of the shaft-on-bearing mode, gap vs rest.
    y, fd, fine = _low_band(x, fs_hz, opt.mode_band_hz)
    entry_guard = max(1.5 / fd, half_width / omega_c)
    gap_windows = [(a + entry_guard + margin_s, b - margin_s) for a, b, _ in rows]
    rest_windows = [(b + 1.5 / fd + margin_s, c - 1.5 / fd - margin_s) for _, b, c in rows]
    gap_len = float(median([b - a for a, b in gap_windows]))
    rest_len = float(median([b - a for a, b in rest_windows]))
    ratio_floor = max(0.3, 0.6 * r_long)
    try:
        measured = _frequency_ratio(y, fd, gap_windows, rest_windows, opt, ratio_floor)
    except (ValueError, FloatingPointError, np.linalg.LinAlgError):
        measured = None
    freq_score = None
    freq_note = ''
    source = 'none'
    lr_s, lr_l = math.log(r_short), math.log(r_long)
    sep = lr_s - lr_l
    if measured is None:
        freq_note = 'no shaft-mode resonance found in the low band'
        if sep >= 0.03:
            # Linear prediction found no usable pair of modes: the fixed-mode fit alone, on
            # the long windows' strongest spectral peak (its gates refuse a mode that does not
            # shift).
            free, short_note = _short_window_decision(
                fine, y, fd, rows, (gap_windows, rest_windows), gap_len <= rest_len,
                None, None, (lr_s, lr_l), opt, half_width / omega_c, margin_s, evidence)
            freq_score, source, note = _combine_readings(None, free, short_note, '',
                                                         (lr_s, lr_l), opt)
            freq_note = f'{freq_note}; {note}'
    else:
        ratio, f_rest, f_gap, all_ratios, blocks, dampings = measured
        evidence['freq_ratio_measured'] = ratio
        evidence['mode_rest_hz'] = f_rest
        evidence['mode_gap_hz'] = f_gap
        cycles_gap = gap_len * f_gap
        cycles_rest = rest_len * f_rest
        evidence['gap_window_cycles'] = cycles_gap
        evidence['rest_window_cycles'] = cycles_rest
        lr_m = math.log(ratio)
        # Scatter: over the orders, and of the pass blocks (robust: a block can pick a wrong
        # pole; the whole set has the block scatter / sqrt(blocks)); never below
        # ``ratio_sd_floor`` (log units).
        if len(blocks) >= 3:
            log_b = np.log(blocks)
            block_sd = robust_sd(log_b)
        else:
            block_sd = 0.2
        log_o = np.log(all_ratios)
        evidence['model_orders_disagree'] = float(_orders_disagree(log_o, (lr_s, lr_l), opt))
        order_sd = robust_sd(log_o)
        meas_sd = max(order_sd,
                      block_sd / math.sqrt(max(len(blocks), 1)), opt.ratio_sd_floor)
        # Each hypothesis: the measured log ratio is c x its prediction, c uniform over
        # ``compression_range`` (one-sided: the structure only compresses the shift), blurred
        # by the measurement scatter and the prediction's own error.
        sd_s = math.hypot(meas_sd, opt.model_spread * abs(lr_s))
        sd_l = math.hypot(meas_sd, opt.model_spread * abs(lr_l))
        evidence['freq_ratio_log_sd_measured'] = meas_sd
        evidence['freq_ratio_log_sd_short'] = sd_s
        evidence['freq_ratio_log_sd_long'] = sd_l
        lp_vote = None
        need_support = False
        # More shift than the longer hypothesis allows: the pair is no shaft mode, and a
        # fixed-mode fit of the same windows is no reading of one either (an outside
        # simulator's 1.28 mm spall: linear prediction 1.77 x, the fit 1.55 x, read 19 mm).
        spurious = lr_m < SPURIOUS_FACTOR * lr_l
        short_gap = cycles_gap <= cycles_rest
        lp_modes = (f_rest, f_gap)
        if sep < 0.03:
            freq_note = 'the two hypotheses predict the same frequency ratio'
        elif min(cycles_gap, cycles_rest) < opt.min_cycles:
            freq_note = (f'stiffness windows too short for the mode ({cycles_gap:.1f} / '
                         f'{cycles_rest:.1f} cycles, need {opt.min_cycles:g})')
            # Too short to decide, not to lean: the fixed-mode fit must then find the same
            # side as a clear lean of this reading (one sd nearer one hypothesis's range),
            # since timing errors of the detected events bias fits of windows this short.
            lp_vote = Vote(None, _clear_lean(lr_m, (lr_s, lr_l), sd_l, opt), freq_note)
            need_support = True
        elif lr_m > 0.5 * lr_s and lr_s < -0.02:
            freq_note = (f'no stiffness modulation seen (ratio {ratio:.3f}: under half the '
                         f'predicted shift)')
            lp_modes = None
        elif evidence['model_orders_disagree']:
            freq_note = (f'the model orders pair different modes (ratios '
                         f'{min(all_ratios):.2f}-{max(all_ratios):.2f} span both hypotheses)')
            lp_modes = None
        elif lr_m < SPURIOUS_FACTOR * lr_l:
            freq_note = (f'ratio {ratio:.3f} far below both predictions (a spall over two '
                         f'spacings, or a spurious mode)')
            lp_modes = None
        elif max(f_rest, f_gap) > EDGE_FRACTION * min(opt.mode_band_hz[1], 0.4 * fs_hz):
            freq_note = (f'the mode pair ({f_rest:.0f} / {f_gap:.0f} Hz) reaches the top of '
                         f'the band: a filter pole, not the shaft mode')
            lp_modes = None
        else:
            # Likelihood ratio under the compression model (evidence only) and the vote.
            evidence['freq_log_likelihood_ratio_short'] = (
                _compressed_log_likelihood(lr_m, lr_s, sd_s, opt.compression_range)
                - _compressed_log_likelihood(lr_m, lr_l, sd_l, opt.compression_range))
            lp_vote = _range_vote(lr_m, (lr_s, lr_l), sd_l, opt)
            evidence['freq_vote_short'] = (float('nan') if lp_vote.score is None
                                           else lp_vote.score)
            freq_note = lp_vote.note
        if sep >= 0.03 and not spurious:
            # The fixed-mode fit of the shorter state's windows: a second reading of the same
            # ratio, and the only one when the windows are too short for linear prediction.
            free, short_note = _short_window_decision(
                fine, y, fd, rows, (gap_windows, rest_windows), short_gap,
                lp_modes, dampings, (lr_s, lr_l), opt, half_width / omega_c, margin_s,
                evidence)
            peak = evidence.get('short_window_spectral_peak_hz', float('nan'))
            f_lp = f_rest if short_gap else f_gap
            lp_vote = _checked_lp_vote(lp_vote, f_lp, peak,
                                       bool(evidence.get('short_window_inconsistent')))
            freq_score, source, freq_note = _combine_readings(
                lp_vote, free, short_note, freq_note, (lr_s, lr_l), opt, need_support)

    if jitter is not None and jitter.keeps_time_with_next:
        if freq_score is not None and freq_score > 0.0 and (
                _logistic(freq_score) >= opt.min_confidence):
            # Two readings that disagree decide nothing (something else in the window can keep
            # the next element's time: a second spall one spacing before this one).
            return AliasingDecision(None, 0.5, evidence,
                                    'undetermined: the entry keeps time with the next '
                                    f"element's exit ({-jitter.contrast_db:.1f} dB), but the "
                                    f'frequency ratio reads a shorter spall; {freq_note}')
        evidence['decided_by'] = 'element jitter'
        text = (f"the entry keeps time with the next element's exit "
                f'({-jitter.contrast_db:.1f} dB more coherent aligned on it than on the exit '
                f'that follows it): an element enters before the one in the spall leaves')
        return AliasingDecision(True, _logistic(-jitter.contrast_db / LONGER_DB + 1.0), evidence,
                                text + (f'; {freq_note}' if freq_note else ''))
    burst_fires = burst is not None and burst[0] >= burst[1]
    # A shaft-mode ratio with no more shift than the shorter spall predicts is beyond what a
    # longer one allows (it would need the structure to take over 1 - lr_s / lr_l of the
    # mode's strain energy, outside ``compression_range``): the burst is then not taken as an
    # element in the spall (at 300-450 rpm a misread exit put the exit's own burst there).
    if burst_fires and 'freq_ratio_measured' in evidence and (
            math.log(evidence['freq_ratio_measured']) >= lr_s):
        return AliasingDecision(None, 0.5, evidence,
                                f'undetermined: a burst in the rest window ({burst[0]:.1f} x '
                                f'floor), but the frequency ratio shows no more shift than the '
                                f'shorter spall; {freq_note}')
    if burst_fires:
        # Strength grows with the ratio above the threshold; agreement of the ratio adds.
        log_odds = 2.0 * math.log(burst[0] / burst[1]) + 1.0
        if freq_score is not None:
            log_odds -= freq_score
        conf = _logistic(log_odds)
        if conf >= opt.min_confidence:
            evidence['decided_by'] = 'rest-window burst'
            return AliasingDecision(True, conf, evidence,
                                    f'burst in the rest window ({burst[0]:.1f} x floor, threshold '
                                    f'{burst[1]:.1f}): an element is in the spall while a '
                                    f'shorter one would be empty')
    if freq_score is None:
        return AliasingDecision(None, 0.5, evidence, f'undetermined: {freq_note}')
    beyond = freq_score < 0.0
    conf = _logistic(abs(freq_score))
    measured_text = (f'{evidence["freq_ratio_measured"]:.3f}' if 'freq_ratio_measured' in
                     evidence else 'not measured by linear prediction')
    text = (f'shaft-mode frequency ratio {measured_text} vs predicted {r_short:.3f} (shorter) '
            f'/ {r_long:.3f} (longer than one spacing)')
    if freq_note:
        text = f'{text}; {freq_note}'
    if conf < opt.min_confidence:
        return AliasingDecision(None, conf, evidence, f'undetermined: {text}')
    if not beyond and jitter is not None and jitter.contrast_db <= -JITTER_SHORTER_VETO_DB:
        # A shorter spall's entry keeps its own exit's time (never leaning the other way by
        # this much in 804 decided shorter spalls but once; 4 of 5 wrong 'shorter' calls did).
        return AliasingDecision(None, 0.5, evidence,
                                f'undetermined: {text}, but the entry leans to the next '
                                f"element's timing ({-jitter.contrast_db:.1f} dB)")
    evidence['decided_by'] = source
    return AliasingDecision(bool(beyond), conf, evidence, text)
