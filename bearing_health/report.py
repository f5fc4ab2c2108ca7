"""
Diagnostic report of one recording: the estimator's evidence as figures an engineer can check.

Two steps, so that tests can compare what is drawn with what was estimated:

1. :func:`build_report_data` turns a :class:`~bearing_health.recording.Recording` and the
   estimator's result into a plain dict, one entry per panel. Everything an event marker, a
   harmonic line or a size bar shows comes from the estimate itself (its event times, its
   BPFO, its band, its size and aliasing decision); nothing is re-estimated here.
2. :func:`render_png` draws the dict as one multi-panel PNG; :func:`render_html` writes one
   self-contained HTML page (summary table plus one embedded base64 PNG per panel).

Panels: raw signal; processed (pre-whitened, band-passed squared envelope) signal over a few
element passes with the entry and exit events; squared-envelope spectrum with the BPFO
harmonics and BPFI, 2 x BSF and FTF for contrast (physics.md E); per-pass entry-exit angles
and their spread; size with uncertainty against one element spacing and the aliasing decision
(physics.md C, D5); stiffness over cage angle for the estimated defect (physics.md D);
for simulated input the ground truth beside the estimate.
"""

import base64
import html
import io
import math
from pathlib import Path
import textwrap

from bearing_health import signal as bh_signal
from bearing_health.bearing import fault_frequencies
from bearing_health.errors import finite_or_none, ParameterError, require_output_file
import numpy as np

REPORT_SUFFIXES = ('.png', '.html', '.htm')
DEFAULT_PASSES_SHOWN = 4
DEFAULT_HARMONICS = 6
MAX_RAW_POINTS = 4000
# Depth assumed for the stiffness panel: timing does not observe depth, so a spall deep enough to
# unload the element is drawn (physics.md D4), and the panel says so.
ASSUMED_DEPTH_MM = 0.3

# Estimate keys shown as the evidence of the one-spacing decision (physics.md D5).
ALIASING_KEYS = ('aliasing_score', 'defect_size_mm_corrected_short',
                 'defect_size_mm_corrected_long')

COLOURS = {
    'raw': '#4a4a4a', 'processed': '#1f4e79', 'entry': '#2ca02c', 'exit': '#d62728',
    'bpfo': '#d62728', 'bpfi': '#1f77b4', 'bsf2': '#9467bd', 'ftf': '#8c564b',
    'truth': '#ff7f0e', 'estimate': '#1f4e79', 'baseline': '#7f7f7f', 'spacing': '#000000',
    'intact': '#7f7f7f', 'defect': '#d62728', 'aliased': '#9467bd',
}


# --- reading the estimate ---------------------------------------------------------------------

def _estimate_dict(estimate):
    """Return the estimator's result as its documented JSON dict (issue 7 keys)."""
    if isinstance(estimate, dict):
        return dict(estimate)
    if hasattr(estimate, 'to_dict'):
        return dict(estimate.to_dict())
    raise ParameterError('estimate', type(estimate).__name__,
                         'must be an Estimate (with .to_dict()) or its dict')


def _array(value):
    if value is None:
        return np.zeros(0)
    return np.asarray(value, dtype=np.float64).reshape(-1)


# --- panel data ---------------------------------------------------------------------------------

def _minmax_decimate(time_s, values, max_points):
    """Keep the min and max of each block so that impulses survive decimation (for drawing)."""
    n = values.size
    if n <= max_points:
        return time_s, values
    blocks = max_points // 2
    size = n // blocks
    trimmed = values[:blocks * size].reshape(blocks, size)
    t = time_s[:blocks * size].reshape(blocks, size)
    lo_idx = np.argmin(trimmed, axis=1)
    hi_idx = np.argmax(trimmed, axis=1)
    rows = np.arange(blocks)
    first = np.minimum(lo_idx, hi_idx)
    second = np.maximum(lo_idx, hi_idx)
    out_t = np.column_stack((t[rows, first], t[rows, second])).reshape(-1)
    out_v = np.column_stack((trimmed[rows, first], trimmed[rows, second])).reshape(-1)
    return out_t, out_v


def _evidence_dict(estimate):
    """Return the estimate's own evidence (``estimate.evidence``), as a dict, or {}."""
    evidence = getattr(estimate, 'evidence', None)
    if evidence is None:
        return {}
    if isinstance(evidence, dict):
        return dict(evidence)
    return {k: getattr(evidence, k) for k in dir(evidence) if not k.startswith('_')}


def estimator_evidence(recording, estimate, summary=None, bearing=None):
    """
    Return the arrays behind the estimate: per-pass events, processed signals, spectrum.

    When the estimate carries them (``estimate.evidence`` with ``entry_times_s``,
    ``exit_times_s``, ``whitened``...) they are used as they are. Otherwise (its JSON dict,
    say) the estimate is made again on the recording at its shaft speed and load, on
    ``bearing`` or the one the dict names (:func:`bearing_health.estimator.estimate_recording`:
    one pipeline, default options), and
    ``consistent`` says whether that reproduces its ``passes_used`` and gap (the report shows
    it).

    Returns
    -------
    dict
        ``x`` (analysed samples), ``whitened``, ``entry_times_s``, ``exit_times_s`` (seconds
        from the first sample, NaN entry = no usable entry), ``impact_band_hz``,
        ``spectrum_band_hz``, ``source`` ('estimate' or 'replayed'), ``consistent``.

    """
    from bearing_health import estimator
    summary = _estimate_dict(estimate) if summary is None else summary
    own = _evidence_dict(estimate)
    source, consistent = 'estimate', True
    sized = summary.get('fault_type') == 'outer_race' and (summary.get('passes_used') or 0) > 0
    if not own:
        source = 'replayed'
        if bearing is None and isinstance(summary.get('bearing'), dict):
            from bearing_health.bearing import BearingGeometry
            bearing = BearingGeometry.from_dict(summary['bearing'])
        if sized:
            again = estimator.estimate_recording(
                recording, bearing=bearing, shaft_hz=finite_or_none(summary.get('shaft_hz')),
                load_n=finite_or_none(summary.get('load_n')))
            own = _evidence_dict(again)
            gap_ms, again_ms = (finite_or_none(d.get('gap_ms'))
                                for d in (summary, again.to_dict()))
            consistent = again.passes_used == summary.get('passes_used') and (
                gap_ms is None or (again_ms is not None
                                   and abs(again_ms - gap_ms) <= 1e-9 + 1e-6 * abs(gap_ms)))
    fs = float(recording.fs_hz)
    x = bh_signal.check_signal(recording.signal, fs)
    x = x[:int(estimator.EstimatorOptions().max_analysis_s * fs)]
    whitened = own.get('whitened')
    if whitened is None:
        whitened, _ = bh_signal.whiten(x)
    return {'x': x, 'source': source, 'consistent': consistent,
            'whitened': np.asarray(whitened, dtype=np.float64),
            'impact_band_hz': own.get('impact_band_hz') or summary.get('impact_band_hz'),
            'spectrum_band_hz': own.get('spectrum_band_hz') or summary.get('kurtogram_band_hz'),
            'entry_times_s': _array(own.get('entry_times_s')),
            'exit_times_s': _array(own.get('exit_times_s'))}


def _spectrum_of_estimate(evidence, summary, bearing, fs_hz):
    """
    Return the squared-envelope spectrum the estimator decided on, and its band.

    The estimator scores the kurtogram band and the full band and keeps the better one; which
    one it kept is read back by matching its reported ``family_scores_db`` (same functions,
    same inputs). Returns ``(band_hz or None, freqs_hz, amplitude, matched)``.
    """
    from bearing_health import detection
    from bearing_health.estimator import EstimatorOptions
    defaults = EstimatorOptions()
    if summary.get('spectrum_band_hz', 'absent') != 'absent':  # the estimator says which band
        kept = summary['spectrum_band_hz']
        env = bh_signal.squared_envelope(evidence['whitened'], fs_hz,
                                         tuple(kept) if kept else None)
        return (tuple(kept) if kept else None,) + tuple(
            bh_signal.envelope_spectrum(env, fs_hz, max_hz=0.5 * fs_hz)) + (True,)
    shaft = finite_or_none(summary.get('shaft_hz'))
    kurt_band = evidence['spectrum_band_hz']
    candidates = ([tuple(kurt_band)] if kurt_band else []) + [None]
    reported = summary.get('family_scores_db') or {}
    if bearing is None or not shaft:
        band = candidates[0]
        env = bh_signal.squared_envelope(evidence['whitened'], fs_hz, band)
        return (band,) + tuple(bh_signal.envelope_spectrum(env, fs_hz, max_hz=2000.0)) + (False,)
    ff = fault_frequencies(bearing, shaft)
    max_hz = min(0.5 * fs_hz, 5.0 * ff.bpfi_hz + 2 * shaft)
    first = None
    for band in candidates:
        env = bh_signal.squared_envelope(evidence['whitened'], fs_hz, band)
        freqs, amp = bh_signal.envelope_spectrum(env, fs_hz, max_hz=max_hz)
        if first is None:
            first = (band, freqs, amp)
        if not reported:
            break
        scores = detection.detect_fault(freqs, amp, bearing, shaft, defaults.speed_tolerance,
                                        threshold_db=defaults.detection_threshold_db).scores
        if all(abs(scores[k].score_db - v) <= 1e-6 * max(1.0, abs(v))
               for k, v in reported.items() if k in scores and v is not None):
            return band, freqs, amp, True
    return first + (False,)


def _processed_signal(evidence, fs_hz):
    """
    Return the processed signals on which the events were timed (physics.md C1 steps 2-4).

    ``impact``: squared envelope of the AR-whitened signal in the impact band (the exit
    pulses); ``whitened``: squared envelope over the whole band, where the weak entry step also
    shows as a pulse after pre-whitening (physics.md F8).
    """
    w = evidence['whitened']
    band = evidence['impact_band_hz']
    impact = bh_signal.squared_envelope(w, fs_hz, tuple(band)) if band else None
    full = bh_signal.squared_envelope(w, fs_hz, None)
    return impact, full


def _pass_window(entry_s, exit_s, period_s, n_passes, duration_s):
    """Pick ``n_passes`` element passes, starting just before an entry, with the most events."""
    span = n_passes * period_s
    events = np.sort(np.concatenate((entry_s, exit_s)))
    if events.size == 0:
        start = min(0.25 * duration_s, max(0.0, duration_s - span))
        return start, min(duration_s, start + span)
    lead = 0.25 * period_s
    starts = np.clip(np.sort(entry_s if entry_s.size else exit_s) - lead, 0.0,
                     max(0.0, duration_s - span))
    counts = (np.searchsorted(events, starts + span, side='right')
              - np.searchsorted(events, starts, side='left'))
    # The earliest window with the most events (ties: earliest, away from filter start-up).
    start = float(starts[int(np.argmax(counts))])
    return start, min(duration_s, start + span)


def _stiffness_panel(bearing, load_n, size_mm, beyond, spacing_mm, cage_steps, depth_mm):
    """Stiffness over cage angle for an intact bearing and for the estimated defect."""
    from bearing_health import quasistatic
    from bearing_health.defect import OuterRaceDefect
    curves = {}
    intact = quasistatic.stiffness_sweep(bearing, load_n, defect=None, cage_steps=cage_steps)
    curves['intact'] = intact.to_dict()
    if size_mm is not None and size_mm > 0:
        defect = OuterRaceDefect.from_mm(size_mm, depth_mm)
        curves['estimated defect'] = quasistatic.stiffness_sweep(
            bearing, load_n, defect=defect, cage_steps=cage_steps).to_dict()
        if beyond and size_mm - spacing_mm > 0.05:
            aliased = OuterRaceDefect.from_mm(size_mm - spacing_mm, depth_mm)
            curves['aliased alternative'] = quasistatic.stiffness_sweep(
                bearing, load_n, defect=aliased, cage_steps=cage_steps).to_dict()
    out = {
        'available': True, 'load_n': float(load_n), 'depth_mm': float(depth_mm),
        'depth_assumed': depth_mm == ASSUMED_DEPTH_MM,
        'defect_span_deg': None if not size_mm else
        [-0.5 * math.degrees(size_mm * 1e-3 / bearing.outer_race_radius_m),
         0.5 * math.degrees(size_mm * 1e-3 / bearing.outer_race_radius_m)],
        'element_spacing_deg': bearing.element_spacing_deg,
        'defect_length_mm': size_mm, 'curves': {},
    }
    for label, sweep in curves.items():
        out['curves'][label] = {
            'cage_angle_deg': _array(sweep['cage_angle_deg']).tolist(),
            'k_yy_n_per_m': _array(sweep['k_yy_n_per_m']).tolist(),
            'k_xx_n_per_m': _array(sweep.get('k_xx_n_per_m')).tolist(),
            'mean_k_yy_n_per_m': float(sweep.get('mean_k_yy_n_per_m',
                                                 np.mean(sweep['k_yy_n_per_m']))),
        }
    return out


def _truth_panel(recording, bearing):
    """Ground truth of a simulated recording, in the units the estimate uses."""
    truth = recording.truth or {}
    defect = recording.defect
    if not truth and defect is None:
        return None
    entry_t = _array(truth.get('entry_times_s'))
    exit_t = _array(truth.get('exit_times_s'))
    entry_a = _array(truth.get('entry_angles_rad'))
    exit_a = _array(truth.get('exit_angles_rad'))
    n = min(entry_a.size, exit_a.size)
    angles_deg = np.degrees(np.unwrap(exit_a[:n]) - np.unwrap(entry_a[:n])) if n else \
        np.zeros(0)
    angles_deg = np.mod(angles_deg, 360.0)
    out = {
        'entry_times_s': (entry_t - recording.start_time_s).tolist(),
        'exit_times_s': (exit_t - recording.start_time_s).tolist(),
        'entry_exit_angle_deg': angles_deg.tolist(),
        'entry_exit_angle_deg_mean': float(np.mean(angles_deg)) if n else None,
    }
    if defect is not None:
        out['defect_size_mm'] = defect.length_m * 1e3
        out['defect_depth_mm'] = defect.depth_m * 1e3
        if bearing is not None:
            out['defect_angle_deg'] = math.degrees(defect.angle_rad(bearing))
            out['beyond_one_spacing'] = bool(defect.angle_rad(bearing)
                                             > bearing.element_spacing_rad)
    return out


def build_report_data(recording, estimate, bearing=None, shaft_hz=None, load_n=None,
                      n_passes=DEFAULT_PASSES_SHOWN, n_harmonics=DEFAULT_HARMONICS,
                      max_raw_points=MAX_RAW_POINTS, cage_steps=360, stiffness=True,
                      depth_mm=None):
    """
    Collect the data behind every report panel as a plain dict (lists and floats).

    Parameters
    ----------
    recording : Recording
        The analysed signal (``fs_hz`` in hertz; units of ``signal`` as recorded).
    estimate : Estimate or dict
        The result of ``estimator.estimate_recording`` for that recording (or its ``to_dict``).
    bearing, shaft_hz, load_n : optional
        Overrides of the recording metadata, as given to the estimator (shaft speed in hertz,
        radial load in newtons).
    n_passes : int
        Element passes shown in the processed-signal panel.
    n_harmonics : int
        BPFO harmonics marked in the envelope spectrum.
    max_raw_points : int
        Points kept for the raw-signal panel (min/max decimation).
    cage_steps : int
        Cage positions of the stiffness sweep over one revolution.
    stiffness : bool
        Compute the stiffness panel (needs the quasi-static module, a bearing and a load).
    depth_mm : float or None
        Spall depth for the stiffness panel, mm (timing does not observe it; default
        :data:`ASSUMED_DEPTH_MM`, said on the panel).

    Returns
    -------
    dict
        Keys ``meta``, ``summary`` (the estimate's ``to_dict()``), ``raw``, ``processed``,
        ``spectrum``, ``angles``, ``size``, ``stiffness``, ``truth`` (None for measured data).

    """
    summary = _estimate_dict(estimate)
    bearing = bearing or getattr(estimate, 'bearing', None) or recording.bearing
    fs_hz = float(recording.fs_hz)
    shaft = finite_or_none(summary.get('shaft_hz')) or finite_or_none(shaft_hz) \
        or finite_or_none(recording.shaft_hz)
    load = finite_or_none(load_n) or finite_or_none(recording.load_n)
    load_assumed = load is None and finite_or_none(summary.get('load_n')) is not None
    if load is None:
        load = finite_or_none(summary.get('load_n'))
    x = np.asarray(recording.signal, dtype=np.float64).reshape(-1)
    duration_s = x.size / fs_hz

    meta = {
        'source': str(recording.source or ''), 'channel': str(recording.channel),
        'fs_hz': fs_hz, 'duration_s': duration_s, 'n_samples': int(x.size),
        'bearing': bearing.name if bearing is not None else None,
        'n_elements': bearing.n_elements if bearing is not None else None,
        'shaft_hz': shaft, 'shaft_rpm': shaft * 60.0 if shaft else None, 'load_n': load,
        'load_assumed': load_assumed,
        'simulated': bool(recording.truth) or recording.defect is not None,
        'signal_units': {'m/s^2': 'm/s$^2$', 'g': 'g'}.get(recording.units, 'as recorded'),
    }

    t_raw, v_raw = _minmax_decimate(np.arange(x.size) / fs_hz, x, max_raw_points)
    raw = {'time_s': t_raw.tolist(), 'signal': v_raw.tolist(),
           'rms': float(np.sqrt(np.mean(x * x))) if x.size else 0.0}

    # Events: the estimator's per-pass times, seconds from the first sample.
    evidence = estimator_evidence(recording, estimate, summary, bearing)
    entry_all = evidence['entry_times_s']
    exit_s = evidence['exit_times_s']
    entry_s = entry_all[np.isfinite(entry_all)]
    bpfo = finite_or_none(summary.get('bpfo_hz'))
    freqs = fault_frequencies(bearing, shaft) if (bearing is not None and shaft) else None
    if bpfo is None and freqs is not None:
        bpfo = freqs.bpfo_hz
    period_s = 1.0 / bpfo if bpfo else 0.01

    impact, full = _processed_signal(evidence, fs_hz)
    t_proc = np.arange(full.size) / fs_hz
    start, stop = _pass_window(entry_s, exit_s, period_s, n_passes, full.size / fs_hz)
    keep = (t_proc >= start) & (t_proc <= stop)

    def in_window(t):
        t = np.asarray(t, dtype=np.float64)
        return t[np.isfinite(t) & (t >= start) & (t <= stop)]

    processed = {
        'fs_hz': fs_hz, 'window_s': [start, stop], 'n_passes': int(n_passes),
        'time_s': t_proc[keep].tolist(), 'whitened_envelope': full[keep].tolist(),
        'impact_envelope': impact[keep].tolist() if impact is not None else [],
        'impact_band_hz': evidence['impact_band_hz'],
        'entry_times_s': in_window(entry_s).tolist(), 'exit_times_s': in_window(exit_s).tolist(),
        'all_entry_times_s': entry_all.tolist(), 'all_exit_times_s': exit_s.tolist(),
        'evidence_source': evidence['source'], 'evidence_consistent': evidence['consistent'],
    }

    band, spec_f, spec_a, matched = _spectrum_of_estimate(evidence, summary, bearing, fs_hz)
    spectrum = _spectrum_panel(estimate, spec_f, spec_a, bpfo, freqs, n_harmonics)
    spectrum['band_hz'] = list(band) if band else None
    spectrum['matches_estimate'] = matched
    angles = _angles_panel(estimate, summary, entry_all, exit_s, bearing, shaft)
    size = _size_panel(estimate, summary, bearing)
    truth = _truth_panel(recording, bearing)
    if truth is not None:
        truth['in_window_entry_times_s'] = in_window(_array(truth['entry_times_s'])).tolist()
        truth['in_window_exit_times_s'] = in_window(_array(truth['exit_times_s'])).tolist()

    stiff = {'available': False, 'reason': 'not requested'}
    if stiffness:
        if bearing is None:
            stiff['reason'] = 'needs the bearing (--bearing)'
        else:
            if not load:
                from bearing_health.estimator import DEFAULT_LOAD_N
                load, meta['load_n'], meta['load_assumed'] = DEFAULT_LOAD_N, DEFAULT_LOAD_N, True
            try:
                stiff = _stiffness_panel(bearing, load, size['defect_size_mm'],
                                         size['beyond_one_spacing'], size['one_spacing_mm'],
                                         cage_steps, depth_mm or ASSUMED_DEPTH_MM)
            except ImportError:
                stiff['reason'] = 'quasi-static module not available'
    return {'meta': meta, 'summary': summary, 'raw': raw, 'processed': processed,
            'spectrum': spectrum, 'angles': angles, 'size': size, 'stiffness': stiff,
            'truth': truth}


def _spectrum_panel(estimate, spec_f, spec_a, bpfo, freqs, n_harmonics):
    """Squared-envelope spectrum with the estimate's BPFO harmonics and contrast lines."""
    top_hz = (n_harmonics + 0.6) * (bpfo or 100.0)
    if freqs is not None:
        top_hz = max(top_hz, 1.15 * freqs.bpfi_hz)
    own = _evidence_dict(estimate)
    if own.get('spectrum_freqs_hz') is not None:
        spec_f, spec_a = _array(own['spectrum_freqs_hz']), _array(own['spectrum_amplitude'])
    keep = spec_f <= top_hz
    spec_f, spec_a = spec_f[keep], spec_a[keep]
    # The marked comb is k x the BPFO the estimator located (slip included).
    harmonics = bpfo * np.arange(1, n_harmonics + 1) if bpfo else np.zeros(0)
    contrast = {}
    if freqs is not None:
        contrast = {'BPFI': freqs.bpfi_hz, '2xBSF': 2.0 * freqs.bsf_hz, 'FTF': freqs.ftf_hz}
    return {
        'freq_hz': spec_f.tolist(), 'amplitude': spec_a.tolist(), 'bpfo_hz': bpfo,
        'bpfo_kinematic_hz': freqs.bpfo_hz if freqs is not None else None,
        'bpfo_harmonics_hz': harmonics.tolist(), 'contrast_hz': contrast,
        'max_hz': float(top_hz),
    }


def _angles_panel(estimate, summary, entry_s, exit_s, bearing, shaft):
    """Per-pass entry-exit angles (degrees of cage rotation) and their spread."""
    per_pass = np.zeros(0)
    bpfo = finite_or_none(summary.get('bpfo_hz'))
    if entry_s.size and exit_s.size == entry_s.size and bearing is not None and bpfo:
        # Cage angle between the events = omega_c * dt (physics.md C2 step b), with the cage
        # speed of the located BPFO (slip included): omega_c = 2 pi BPFO / Z.
        ok = np.isfinite(entry_s)
        per_pass = (exit_s[ok] - entry_s[ok]) * 360.0 * bpfo / bearing.n_elements
    mean = finite_or_none(summary.get('entry_exit_angle_deg'))
    spread = None
    gap_spread_ms = finite_or_none(summary.get('gap_spread_ms'))
    if gap_spread_ms is not None and bearing is not None and bpfo:
        spread = gap_spread_ms * 1e-3 * 360.0 * bpfo / bearing.n_elements
    elif per_pass.size > 1:
        spread = float(np.std(per_pass, ddof=1))
    return {
        'entry_exit_angle_deg': per_pass.tolist(), 'mean_deg': mean, 'spread_deg': spread,
        'defect_angle_deg': finite_or_none(summary.get('defect_angle_deg')),
        'element_spacing_deg': finite_or_none(summary.get('element_spacing_deg'))
        or (bearing.element_spacing_deg if bearing is not None else None),
        'passes_used': int(summary.get('passes_used') or 0),
    }


def _size_panel(estimate, summary, bearing):
    """Size with uncertainty against one element spacing, and the aliasing decision."""
    spacing_deg = finite_or_none(summary.get('element_spacing_deg'))
    if spacing_deg is None and bearing is not None:
        spacing_deg = bearing.element_spacing_deg
    spacing_mm = None
    if spacing_deg is not None and bearing is not None:
        spacing_mm = math.radians(spacing_deg) * bearing.outer_race_radius_m * 1e3
    evidence = {}
    features = summary.get('aliasing_features')
    if isinstance(features, dict):
        evidence.update(features)
    for key in ALIASING_KEYS:
        if summary.get(key) is not None:
            evidence[key] = summary[key]
    evidence = {str(k): (v if isinstance(v, (bool, int, float, str)) or v is None else str(v))
                for k, v in evidence.items()}
    return {
        'fault_detected': bool(summary.get('fault_detected')),
        'fault_type': summary.get('fault_type'),
        'defect_size_mm': finite_or_none(summary.get('defect_size_mm')),
        'defect_size_mm_baseline': finite_or_none(summary.get('defect_size_mm_baseline')),
        'uncertainty_mm': finite_or_none(summary.get('uncertainty_mm')),
        'one_spacing_mm': spacing_mm, 'element_spacing_deg': spacing_deg,
        'beyond_one_spacing': bool(summary.get('beyond_one_spacing')),
        'one_spacing_decided': summary.get('one_spacing_decided') is not False,
        'aliasing_evidence': evidence,
        'level': summary.get('level'), 'message': summary.get('message', ''),
    }


# --- drawing ---------------------------------------------------------------------------------

def _mpl():
    import matplotlib
    matplotlib.use('Agg', force=False)
    from matplotlib.figure import Figure
    return Figure


def _style(ax, xlabel, ylabel, title, pad=6.0):
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(title, loc='left', fontsize=11, fontweight='bold', pad=pad)
    ax.grid(True, alpha=0.3, linewidth=0.6)
    ax.tick_params(labelsize=9)


def draw_raw(ax, data):
    """Draw the raw-signal panel."""
    raw, meta = data['raw'], data['meta']
    ax.plot(raw['time_s'], raw['signal'], color=COLOURS['raw'], linewidth=0.5)
    window = data['processed']['window_s']
    ax.axvspan(window[0], window[1], color=COLOURS['processed'], alpha=0.15,
               label='window shown below')
    ax.legend(loc='upper right', fontsize=8)
    _style(ax, 'time (s)', f'acceleration ({meta["signal_units"]})',
           f'Raw signal ({meta["channel"]}, {meta["fs_hz"] / 1e3:g} kHz, '
           f'{meta["duration_s"]:.2f} s, RMS {raw["rms"]:.3g})')


def draw_processed(ax, data):
    """Draw the processed signals with the estimator's entry and exit events."""
    proc = data['processed']
    t0 = proc['window_s'][0]
    t_ms = (np.asarray(proc['time_s']) - t0) * 1e3
    traces = []
    if proc['impact_envelope']:
        band = proc['impact_band_hz']
        traces.append((np.asarray(proc['impact_envelope']), COLOURS['processed'],
                       f'impact band {band[0] / 1e3:.1f}-{band[1] / 1e3:.1f} kHz'))
    traces.append((np.asarray(proc['whitened_envelope']), COLOURS['raw'], 'full band'))
    # Each trace normalised to its peak in the window and stacked (offset 1.15 per trace).
    for i, (values, colour, label) in enumerate(traces):
        peak = float(values.max()) if values.size and values.max() > 0 else 1.0
        offset = 1.15 * (len(traces) - 1 - i)
        ax.plot(t_ms, offset + values / peak, color=colour, linewidth=0.7, label=label)
    top = 1.15 * len(traces)
    for times, colour, label, style in (
            (proc['entry_times_s'], COLOURS['entry'], 'entry (de-stress)', '--'),
            (proc['exit_times_s'], COLOURS['exit'], 'exit (impact)', '-')):
        x_ms = (np.asarray(times) - t0) * 1e3
        for x in x_ms:
            ax.axvline(x, color=colour, linewidth=1.0, alpha=0.8, linestyle=style)
        ax.plot(x_ms, np.full(x_ms.size, top), linestyle='none', marker='v',
                color=colour, markersize=7, label=f'{label}: {x_ms.size} in window')
    truth = data.get('truth')
    if truth and truth.get('in_window_exit_times_s') is not None:
        for key, colour in (('in_window_entry_times_s', COLOURS['entry']),
                            ('in_window_exit_times_s', COLOURS['exit'])):
            x_ms = (np.asarray(truth[key]) - t0) * 1e3
            ax.plot(x_ms, np.full(x_ms.size, top + 0.12), linestyle='none', marker='o',
                    markerfacecolor='none', color=colour, markersize=6)
        ax.plot([], [], linestyle='none', marker='o', markerfacecolor='none', color='k',
                label='ground truth (open circles)')
    ax.set_ylim(-0.05, top + 0.75)
    ax.set_yticks([])
    if not proc['entry_times_s'] and not proc['exit_times_s']:
        ax.text(0.5, 0.5, 'no entry/exit events (no outer-race fault sized)',
                transform=ax.transAxes, ha='center', fontsize=10, color='0.3',
                bbox={'facecolor': 'white', 'edgecolor': '0.7'})
    ax.legend(loc='upper right', fontsize=8, ncol=5, framealpha=0.9)
    title = (f'Processed signal over {proc["n_passes"]} passes: squared envelope of the '
             'AR-whitened signal (normalised)')
    if proc['evidence_source'] == 'replayed' and not proc['evidence_consistent']:
        title += ' [replayed events differ from the estimate]'
    _style(ax, f'time from {t0:.4f} s (ms)', 'squared envelope (normalised)', title)


def draw_spectrum(ax, data):
    """Draw the squared-envelope spectrum with the BPFO harmonics and contrast lines."""
    spec = data['spectrum']
    f = np.asarray(spec['freq_hz'])
    a = np.asarray(spec['amplitude'])
    peak = float(a.max()) if a.size and a.max() > 0 else 1.0
    exponent = int(math.floor(math.log10(peak)))
    exponent = 0 if abs(exponent) < 2 else exponent
    scale = 10.0 ** exponent
    ax.plot(f, a / scale, color=COLOURS['processed'], linewidth=0.7)
    for i, h in enumerate(spec['bpfo_harmonics_hz']):
        ax.axvline(h, color=COLOURS['bpfo'], linestyle='--', linewidth=1.0, alpha=0.6,
                   label='k x BPFO (estimate)' if i == 0 else None)
        ax.text(h, 1.01, f'{i + 1}x', transform=ax.get_xaxis_transform(), ha='center',
                va='bottom', fontsize=8, color=COLOURS['bpfo'])
    styles = {'BPFI': (COLOURS['bpfi'], ':'), '2xBSF': (COLOURS['bsf2'], '-.'),
              'FTF': (COLOURS['ftf'], ':')}
    for name, value in spec['contrast_hz'].items():
        colour, style = styles.get(name, ('0.5', ':'))
        ax.axvline(value, color=colour, linestyle=style, linewidth=1.3,
                   label=f'{name} {value:.1f} Hz')
    ax.set_xlim(0, spec['max_hz'])
    ax.set_ylim(bottom=0)
    bpfo = spec['bpfo_hz']
    title = 'Squared-envelope spectrum'
    if spec.get('band_hz'):
        title += f' ({spec["band_hz"][0] / 1e3:.1f}-{spec["band_hz"][1] / 1e3:.1f} kHz band)'
    else:
        title += ' (full band)'
    if not spec.get('matches_estimate', True):
        title += ' [band not confirmed]'
    if bpfo:
        title += f': BPFO {bpfo:.2f} Hz'
        if spec['bpfo_kinematic_hz']:
            title += f' (kinematic {spec["bpfo_kinematic_hz"]:.2f} Hz)'
    if ax.get_legend_handles_labels()[0]:  # (no fault lines without a shaft speed)
        ax.legend(loc='upper right', fontsize=8, ncol=2)
    unit = 'a.u.' if exponent == 0 else f'x 1e{exponent}, a.u.'
    _style(ax, 'frequency (Hz)', f'amplitude ({unit})', title, pad=16.0)


def draw_angles(ax, data):
    """Draw the per-pass entry-exit angles and their spread."""
    ang = data['angles']
    values = np.asarray(ang['entry_exit_angle_deg'])
    passes = np.arange(1, values.size + 1)
    if values.size:
        ax.plot(passes, values, linestyle='none', marker='o', markersize=4,
                color=COLOURS['estimate'], label='per pass (estimate)')
    if ang['mean_deg'] is not None:
        ax.axhline(ang['mean_deg'], color=COLOURS['estimate'], linewidth=1.5,
                   label=f'estimate (pass-aligned median) {ang["mean_deg"]:.2f} deg')
        if ang['spread_deg']:
            ax.axhspan(ang['mean_deg'] - ang['spread_deg'], ang['mean_deg'] + ang['spread_deg'],
                       color=COLOURS['estimate'], alpha=0.15,
                       label=f'+/- per-pass spread (1.48 MAD) {ang["spread_deg"]:.2f} deg')
    if ang['defect_angle_deg']:
        ax.axhline(ang['defect_angle_deg'], color=COLOURS['defect'], linestyle='--',
                   label=f'corrected defect angle {ang["defect_angle_deg"]:.2f} deg')
    truth = data.get('truth')
    if truth and truth.get('entry_exit_angle_deg'):
        tv = np.asarray(truth['entry_exit_angle_deg'])
        ax.plot(np.arange(1, tv.size + 1), tv, linestyle='none', marker='x', markersize=4,
                color=COLOURS['truth'], label='ground truth per pass')
        if truth.get('defect_angle_deg'):
            ax.axhline(truth['defect_angle_deg'], color=COLOURS['truth'], linestyle=':',
                       label=f'true defect angle {truth["defect_angle_deg"]:.2f} deg')
    if not values.size and ang['mean_deg'] is None:
        ax.text(0.5, 0.5, 'no passes measured', transform=ax.transAxes, ha='center',
                va='center', fontsize=10, color='0.3')
    else:
        ax.legend(loc='upper right', fontsize=7.5, framealpha=0.9)
        low, high = ax.get_ylim()
        ax.set_ylim(low, high + 0.45 * (high - low))
    _style(ax, 'element pass', 'entry-exit angle (deg of cage)',
           f'Per-pass entry-exit angle ({ang["passes_used"]} passes used)')


def draw_size(ax, data, ruler=None):
    """
    Draw the size estimate with uncertainty, and (on ``ruler``) its place in one spacing.

    ``ax`` shows the baseline, the corrected size with its uncertainty and the ground truth on
    a millimetre scale fitted to them; ``ruler`` (optional second axes) shows the same sizes
    on a scale of one to two element spacings with the aliasing decision and its evidence.
    """
    size, truth = data['size'], data.get('truth')
    rows = []
    if size['defect_size_mm_baseline'] is not None:
        rows.append(('baseline (uncorrected)', size['defect_size_mm_baseline'], None,
                     COLOURS['baseline']))
    if size['defect_size_mm'] is not None:
        rows.append(('corrected estimate', size['defect_size_mm'], size['uncertainty_mm'],
                     COLOURS['estimate']))
    if truth and truth.get('defect_size_mm') is not None:
        rows.append(('ground truth', truth['defect_size_mm'], None, COLOURS['truth']))
    y = np.arange(len(rows))[::-1]
    right = max([r[1] + (r[2] or 0) for r in rows] + [0.5])
    for yi, (label, value, err, colour) in zip(y, rows):
        ax.barh(yi, value, height=0.55, color=colour, alpha=0.85,
                xerr=err, capsize=5 if err else 0)
        text = f'{value:.2f}' + (f' +/- {err:.2f}' if err else '') + ' mm'
        ax.text(value + (err or 0) + 0.02 * right, yi, text, va='center', fontsize=9)
    ax.set_yticks(y)
    ax.set_yticklabels([r[0] for r in rows], fontsize=9)
    spacing = size['one_spacing_mm']
    if spacing and right > 0.6 * spacing:
        right = max(right, spacing)
        ax.axvline(spacing, color=COLOURS['spacing'], linestyle='--', linewidth=1.3,
                   label=f'one element spacing {spacing:.2f} mm')
        ax.legend(loc='lower right', fontsize=8)
    ax.set_xlim(0, 1.35 * right)
    if not rows:
        message = 'no size estimated' if size['fault_detected'] else \
            f'no outer-race fault ({size["fault_type"] or "none"}): no size'
        ax.text(0.5, 0.5, message, transform=ax.transAxes, ha='center', va='center',
                fontsize=10, color='0.3')
        ax.set_yticks([])
    _style(ax, 'defect length along the outer raceway (mm)', '', 'Size estimate')
    ax.grid(False, axis='y')
    if ruler is not None:
        _draw_spacing_ruler(ruler, size, truth)


def _draw_spacing_ruler(ax, size, truth):
    """Sizes on a scale of element spacings, with the aliasing decision and its evidence."""
    spacing = size['one_spacing_mm']
    if not spacing:
        ax.axis('off')
        return
    value, err = size['defect_size_mm'], size['uncertainty_mm']
    top = max(1.25 * spacing, 1.1 * ((value or 0) + (err or 0)),
              1.1 * (truth or {}).get('defect_size_mm', 0) or 0)
    for k in range(1, int(top // spacing) + 1):
        ax.axvline(k * spacing, color=COLOURS['spacing'], linestyle='--', linewidth=1.2)
        ax.text(k * spacing, 1.02, f'{k} spacing{"s" if k > 1 else ""}',
                transform=ax.get_xaxis_transform(),
                ha='center', va='bottom', fontsize=8)
    if value is not None:
        ax.barh(0, value, height=0.6, color=COLOURS['estimate'], alpha=0.85, xerr=err,
                capsize=4 if err else 0, label='corrected estimate')
    if truth and truth.get('defect_size_mm') is not None:
        ax.plot([truth['defect_size_mm']], [0], marker='D', color=COLOURS['truth'],
                markersize=7, linestyle='none', label='ground truth')
    ax.set_xlim(0, top)
    ax.set_ylim(-0.6, 0.6)
    ax.set_yticks([])
    ax.tick_params(labelsize=8)
    ax.set_xlabel(f'mm (one element spacing = {spacing:.2f} mm = '
                  f'{size["element_spacing_deg"]:.1f} deg of raceway)', fontsize=9)
    if not size['fault_detected'] or value is None:
        decision = ('aliasing: not assessed (no outer-race fault)' if not size['fault_detected']
                    else 'aliasing: not assessed (no size)')
    elif size['beyond_one_spacing']:
        decision = 'aliasing: LONGER than one spacing, unaliased size reported'
    elif not size.get('one_spacing_decided', True):
        decision = 'aliasing: undecided, within one spacing assumed'
    else:
        decision = 'aliasing: shorter than one spacing'
    if value is not None:
        decision += f' ({100 * value / spacing:.1f} % of one spacing)'
    evidence = ', '.join(f'{k} = {_fmt(v)}' for k, v in size['aliasing_evidence'].items())
    ax.set_title(decision + (f'\n{_wrap("evidence: " + evidence, 75)}' if evidence else ''),
                 loc='left', fontsize=8.5, pad=14)


def _fmt(value):
    if isinstance(value, float):  # (5 digits: BPFO 107.22 against 107.54 Hz kinematic)
        return f'{value:.5g}'
    return str(value)


def draw_stiffness(ax, data):
    """Draw k_yy over cage angle (intact, estimated defect, aliased alternative)."""
    from bearing_health.plotting import mark_angle_axis
    stiff = data['stiffness']
    if not stiff.get('available'):
        ax.text(0.5, 0.5, f'stiffness not drawn:\n{stiff.get("reason", "")}',
                transform=ax.transAxes, ha='center', va='center', fontsize=9, color='0.3')
        ax.set_xticks([])
        ax.set_yticks([])
        ax.set_title('Stiffness over cage angle', loc='left', fontsize=11, fontweight='bold')
        return
    colours = {'intact': COLOURS['intact'], 'estimated defect': COLOURS['defect'],
               'aliased alternative': COLOURS['aliased']}
    spacing = stiff['element_spacing_deg']
    for label, curve in stiff['curves'].items():
        # Cage angle wrapped to (-180, 180] so that the defect crossing sits at the centre.
        angle = (np.asarray(curve['cage_angle_deg']) + 180.0) % 360.0 - 180.0
        order = np.argsort(angle)
        ax.plot(angle[order], np.asarray(curve['k_yy_n_per_m'])[order] / 1e6,
                color=colours.get(label, 'k'), linewidth=1.2,
                label=f'{label}: mean {curve["mean_k_yy_n_per_m"] / 1e6:.1f} MN/m')
    ax.set_xlim(-spacing, spacing)
    mark_angle_axis(ax, defect_span_deg=stiff['defect_span_deg'], spacing_deg=spacing,
                    period_deg=spacing, defect_label='element 0 over the defect')
    ax.legend(loc='lower right', fontsize=8, framealpha=0.9)
    length = stiff['defect_length_mm']
    title = f'Stiffness k_yy at {stiff["load_n"]:.0f} N'
    if length:
        title += (f', {length:.2f} mm spall, {stiff["depth_mm"]:g} mm deep'
                  + (' (assumed)' if stiff['depth_assumed'] else ''))
    _style(ax, 'cage angle of element 0 from the defect centre (deg)', 'k_yy (MN/m)', title)


def draw_summary(ax, data):
    """Draw the estimate (and the ground truth for simulations) as a small table."""
    ax.axis('off')
    summary, truth = data['summary'], data.get('truth') or {}
    rows = [(name, summary.get(key), _truth_of(key, truth)) for name, key in (
        ('fault', 'fault_type'), ('level', 'level'),
        ('detection confidence', 'detection_confidence'),
        ('defect size (mm)', 'defect_size_mm'), ('baseline size (mm)', 'defect_size_mm_baseline'),
        ('uncertainty (mm)', 'uncertainty_mm'), ('entry-exit angle (deg)', 'entry_exit_angle_deg'),
        ('defect angle (deg)', 'defect_angle_deg'), ('beyond one spacing', 'beyond_one_spacing'),
        ('passes used', 'passes_used'))]
    header = ['', 'estimate'] + (['ground truth'] if truth else [])
    cells = [[name, _fmt(est)] + ([_fmt(tru) if tru is not None else '-'] if truth else [])
             for name, est, tru in rows]
    message = str(summary.get('message', ''))
    table = ax.table(cellText=cells, colLabels=header, cellLoc='left', colLoc='left',
                     bbox=[0.0, 0.0, 1.0, 0.78 if message else 1.0])
    table.auto_set_font_size(False)
    table.set_fontsize(9)
    ax.set_title('Estimate' + (' beside ground truth' if truth else ''), loc='left',
                 fontsize=11, fontweight='bold')
    if message:
        ax.text(0.0, 0.99, _wrap(message, 80), transform=ax.transAxes, fontsize=8.5,
                va='top', color='0.2')


def _wrap(text, width, lines=3):
    """Return ``text`` wrapped to ``width`` characters, at most ``lines`` lines."""
    return '\n'.join(textwrap.wrap(text, width)[:lines])


PANELS = (('raw', draw_raw), ('processed', draw_processed), ('spectrum', draw_spectrum),
          ('angles', draw_angles), ('size', draw_size), ('stiffness', draw_stiffness),
          ('summary', draw_summary))


def _draw_panel(fig, spec, name, data):
    """Draw panel ``name`` into the gridspec cell ``spec`` of ``fig``."""
    if name == 'size':
        cells = spec.subgridspec(2, 1, height_ratios=[2.2, 1.0], hspace=0.05)
        draw_size(fig.add_subplot(cells[0]), data, ruler=fig.add_subplot(cells[1]))
    else:
        dict(PANELS)[name](fig.add_subplot(spec), data)


def _source_path(source):
    """Return ``source`` without the reader's notes in brackets (the path they follow)."""
    # (a path may hold ' (' itself: the notes begin where the part before them exists)
    at = source.find(' (')
    while at >= 0:
        if Path(source[:at]).exists():
            return source[:at]
        at = source.find(' (', at + 2)
    return source


def _title(data):
    meta, summary = data['meta'], data['summary']
    name = Path(_source_path(meta['source'])).name or 'recording'
    parts = [name]
    if meta['bearing']:
        parts.append(meta['bearing'])
    if meta['shaft_rpm']:
        parts.append(f'{meta["shaft_rpm"]:.0f} rpm')
    if meta['load_n']:
        parts.append(f'{meta["load_n"]:.0f} N' + (' (assumed)' if meta['load_assumed'] else ''))
    verdict = f'{summary.get("level", "?")}: {summary.get("fault_type", "?")}'
    if summary.get('fault_detected') and summary.get('defect_size_mm') is not None:
        verdict += f', {summary["defect_size_mm"]:.2f} mm'
        if summary.get('uncertainty_mm') is not None:
            verdict += f' +/- {summary["uncertainty_mm"]:.2f} mm'
    return _wrap(' | '.join(parts) + '  --  ' + verdict, 125)


def _compact_png(blob):
    """Re-encode PNG bytes with an adaptive 256-colour palette (about 3x smaller, same look)."""
    try:
        from PIL import Image
    except ImportError:  # Pillow comes with matplotlib; keep the plain PNG without it
        return blob
    image = Image.open(io.BytesIO(blob)).convert('RGB')
    out = io.BytesIO()
    palette = image.quantize(colors=256, method=Image.Quantize.MEDIANCUT)
    palette.save(out, format='png', optimize=True)
    return out.getvalue()


def figure_png_bytes(data, dpi=80, compact=True):
    """Render the multi-panel report figure; return the PNG bytes (palette PNG if compact)."""
    figure_cls = _mpl()
    fig = figure_cls(figsize=(14, 17), dpi=dpi, layout='constrained')
    grid = fig.add_gridspec(5, 2, height_ratios=[1.0, 1.2, 1.2, 1.3, 1.25])
    cells = {'raw': grid[0, :], 'processed': grid[1, :], 'spectrum': grid[2, :],
             'angles': grid[3, 0], 'size': grid[3, 1], 'stiffness': grid[4, 0],
             'summary': grid[4, 1]}
    for name, _ in PANELS:
        _draw_panel(fig, cells[name], name, data)
    fig.suptitle(_title(data), fontsize=13, fontweight='bold')
    buffer = io.BytesIO()
    fig.savefig(buffer, format='png', dpi=dpi)
    return _compact_png(buffer.getvalue()) if compact else buffer.getvalue()


def panel_png_bytes(data, name, dpi=90):
    """Render one panel (``name`` from :data:`PANELS`) on its own figure; return PNG bytes."""
    figure_cls = _mpl()
    wide = name in ('raw', 'processed', 'spectrum')
    fig = figure_cls(figsize=(12, 3.6) if wide else (7.5, 4.6), dpi=dpi, layout='constrained')
    _draw_panel(fig, fig.add_gridspec(1, 1)[0], name, data)
    buffer = io.BytesIO()
    fig.savefig(buffer, format='png', dpi=dpi)
    return _compact_png(buffer.getvalue())


def render_png(data, path, dpi=80):
    """Write the multi-panel report as a PNG file; return its path."""
    path = Path(path)
    path.write_bytes(figure_png_bytes(data, dpi=dpi))
    return path


def _truth_of(key, truth):
    """Return the simulation's ground truth for an estimate field, or None."""
    if key == 'passes_used':
        return len(truth.get('exit_times_s', [])) or None
    return truth.get({'entry_exit_angle_deg': 'entry_exit_angle_deg_mean'}.get(key, key))


def render_html(data, path):
    """Write a self-contained HTML report (summary table, embedded base64 PNGs); return path."""
    path = Path(path)
    title = html.escape(_title(data))
    truth = data.get('truth') or {}

    def cells(key, value):
        known = _truth_of(key, truth) if truth else None
        return (f'<td>{html.escape(_fmt(value))}</td>'
                + (f'<td>{html.escape(_fmt(known)) if known is not None else "-"}</td>'
                   if truth else ''))
    header = '<tr><th></th><th>estimate</th>' + ('<th>ground truth</th>' if truth else '') + \
        '</tr>'
    rows = header + ''.join(f'<tr><th>{html.escape(str(k))}</th>{cells(k, v)}</tr>'
                            for k, v in data['summary'].items()
                            if not isinstance(v, (list, dict)))
    sections = []
    for name, _ in PANELS:
        if name == 'summary':
            continue
        encoded = base64.b64encode(panel_png_bytes(data, name)).decode('ascii')
        sections.append(f'<figure id="{name}"><img alt="{name} panel" '
                        f'src="data:image/png;base64,{encoded}"></figure>')
    meta = data['meta']
    document = f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>{title}</title>
<style>body{{font-family:sans-serif;max-width:1200px;margin:1em auto;color:#222}}
table{{border-collapse:collapse}}th,td{{border:1px solid #ccc;padding:2px 8px;text-align:left}}
figure{{margin:1em 0}}img{{max-width:100%}}</style></head><body>
<h1>{title}</h1>
<p>Source: {html.escape(meta['source'])}, channel {html.escape(meta['channel'])},
{meta['fs_hz']:g} Hz, {meta['duration_s']:.3f} s.</p>
<h2>Estimate</h2><table>{rows}</table>
{''.join(sections)}
</body></html>
"""
    path.write_text(document, encoding='utf-8')
    return path


def check_output_path(path):
    """Raise :class:`InputFormatError` unless ``path`` is .png/.html in an existing folder."""
    return require_output_file(path, REPORT_SUFFIXES, '--out', 'report')


def write_report(data, path):
    """Write the report in the format the suffix of ``path`` names (.png or .html)."""
    path = check_output_path(path)
    if path.suffix.lower() == '.png':
        return render_png(data, path)
    return render_html(data, path)
