"""
Outer-race defect detection and size estimation from one vibration recording.

``estimate_recording`` chains the plain steps of physics.md C: signal checks, the given shaft
speed, AR pre-whitening, kurtogram band, squared-envelope spectrum, fault-family decision
(:mod:`bearing_health.detection`), per-pass entry/exit events (:mod:`bearing_health.events`),
baseline and path-corrected size with uncertainty and the one-spacing aliasing decision
(:mod:`bearing_health.sizing`). It never raises on a bad signal: the result says
``fault_detected = False`` and why, in ``message``.
"""

from collections import Counter
from dataclasses import dataclass, field
import math

from bearing_health import detection as det
from bearing_health import events as ev
from bearing_health import signal as sig
from bearing_health import sizing
from bearing_health.aliasing import decide_aliasing
from bearing_health.bearing import (cage_speed_rad_s, custom_geometry, fault_frequencies,
                                    preset)
from bearing_health.errors import BearingHealthError, ParameterError, SignalError
import numpy as np
from scipy import fft as sp_fft

LEVEL_OK = 'OK'
LEVEL_WARN = 'WARN'
LEVEL_ERROR = 'ERROR'
DEFAULT_LOAD_N = 1000.0
# Without a shaft speed, impact combs are searched up to a 500 Hz fundamental (4 harmonics).
UNKNOWN_SPEED_MAX_ENVELOPE_HZ = 2000.0


# Relative error of the corrected size itself (MAE 4.4 % on the simulated 1-4 mm,
# 300-3600 rpm, 0.5-5 kN grid at 15 dB, BENCHMARKS.md).
METHOD_RELATIVE_UNCERTAINTY = 0.045
# Standard uncertainty of the event markers themselves, in samples (measured against the
# simulator's truth over the 1-4 mm grid at 15 dB, BENCHMARKS.md): the exit burst stands out
# of the noise 1-4 samples after the first corner contact, the coherent de-stress onset is
# read 0-3 samples late.
EXIT_ONSET_SAMPLES = 2.5
ENTRY_ONSET_SAMPLES = 1.5
# How much more than the detection threshold (dB) a comb found only off the given speed must
# stand out to warn of a wrong speed: the wider search has ~3 x the chances of a false line.
OFF_SPEED_MARGIN_DB = 6.0
# ... and by how much it must beat the best family within the tolerance: 6 dB left 3 wrong
# fault types in 1 s CWRU windows with the speed given 2-4 % off, 3 dB none (and one of the
# 72 textbook one-race ball faults at the right speed warns of the speed instead).
OFF_SPEED_BEATS_DB = 3.0
# Lines at odd multiples of half BPFO within this of the BPFO family's own score (dB) say the
# shaft turns at half the given speed (simulated: -1.6..+1.3 dB then, -23 dB at the right speed;
# the CWRU outer-race records -29 dB).
HALF_ORDER_MARGIN_DB = 6.0
# Stretches of a record looked at for a comb its whole smears (a speed that varies).
DRIFT_STRETCHES = 4
# Odd BPFO harmonics that do not stand out, this far (dB) under even ones that do, say it turns
# at twice the given speed (simulated: 21-30 dB then; at the right speed at most 9.7 dB, a 9 mm
# spall on the nu209 whose gap is half a period).
ODD_HARMONICS_MISSING_DB = 16.0


@dataclass(frozen=True)
class EstimatorOptions:
    """
    Options of :func:`estimate_recording` (units in the names).

    ``speed_tolerance``: fraction searched around the given shaft speed for the fault lines.
    ``error_size_mm``: a detected defect at least this long raises the level to ERROR.
    ``entry_marker``: what the detected entry event marks ('onset' of the de-stress, the
    element centre crossing the entry edge, as :mod:`bearing_health.events` detects it and the
    simulator's truth confirms; or 'completion'). ``depth_mm``: known spall depth (caps the
    drop); None = unknown.
    ``defect_angle_from_load_deg``: assumed spall position from the load-zone centre.
    ``max_analysis_s``: longest stretch analysed (the first part of the recording).
    ``shaft_mass_kg``: mass of the shaft and inner ring, for the inner-ring motion that keeps
    the element pinched on the entry corner and sets its release (physics.md A3; SR 2008 use
    about 1 kg).
    ``kurtogram_levels``, ``max_ar_order``: depth of the kurtogram and the largest AR order.
    ``decide_aliasing``: run the one-spacing decision (:mod:`bearing_health.aliasing`).
    ``exit_delay``: take the Hertzian impact time of the first corner touch off the gap for
    the corrected size (:func:`bearing_health.sizing.exit_burst_delay_s`).
    ``off_speed_tolerance``: the fault lines are searched again this far off the given speed,
    and a clear comb there that beats what stands out within ``speed_tolerance`` warns that
    the given speed looks wrong (:func:`_off_speed_fits_better`; 0: no second search; 8 %
    covers a 51.2 kHz record read at 48 kHz, -6.3 %).
    ``min_passes``: fewest element passes the events are read on.
    ``detection_threshold_db``: mean comb height over the background that counts as a fault.
    ``default_load_n``: radial load assumed when neither the call nor the recording gives one
    (said in the message).
    ``size_events``: read the events and size an outer-race defect (False: detection only).
    """

    speed_tolerance: float = 0.015
    error_size_mm: float = 3.0
    entry_marker: str = 'onset'
    depth_mm: float = None
    defect_angle_from_load_deg: float = 0.0
    max_analysis_s: float = 10.0
    min_passes: int = ev.MIN_PASSES
    # 12 dB mean comb height: the healthy CWRU record peaks at 9 dB, faults measured >= 27 dB.
    detection_threshold_db: float = det.DETECTION_THRESHOLD_DB + 6.0
    default_load_n: float = DEFAULT_LOAD_N
    shaft_mass_kg: float = 1.0
    size_events: bool = True
    kurtogram_levels: int = 5
    max_ar_order: int = 40
    decide_aliasing: bool = True
    exit_delay: bool = True
    off_speed_tolerance: float = 0.08


@dataclass
class Estimate:
    """
    Result of :func:`estimate_recording` (lengths in mm, angles in degrees, frequencies in Hz).

    ``to_dict()`` gives the issue-7 JSON keys. NaN stands for "not available".
    """

    fault_detected: bool = False
    fault_type: str = det.NONE
    shaft_hz: float = float('nan')
    bpfo_hz: float = float('nan')
    detection_confidence: float = 0.0
    defect_size_mm: float = float('nan')
    defect_size_mm_baseline: float = float('nan')
    uncertainty_mm: float = float('nan')
    entry_exit_angle_deg: float = float('nan')
    defect_angle_deg: float = float('nan')
    element_spacing_deg: float = float('nan')
    beyond_one_spacing: bool = False
    passes_used: int = 0
    level: str = LEVEL_OK
    message: str = ''
    extra: dict = field(default_factory=dict)
    evidence: dict = field(default=None, repr=False, compare=False)
    bearing: object = field(default=None, repr=False, compare=False)  # (the geometry used)

    def to_dict(self):
        """Plain JSON-friendly dict (NaN becomes None)."""
        out = {}
        for key in ('fault_detected', 'fault_type', 'shaft_hz', 'bpfo_hz',
                    'detection_confidence', 'defect_size_mm', 'defect_size_mm_baseline',
                    'uncertainty_mm', 'entry_exit_angle_deg', 'defect_angle_deg',
                    'element_spacing_deg', 'beyond_one_spacing', 'passes_used', 'level',
                    'message'):
            out[key] = _clean(getattr(self, key))
        for key, value in self.extra.items():
            out[key] = _clean(value)
        if self.bearing is not None:  # (the geometry used: a replay needs it)
            out['bearing'] = _clean(self.bearing.to_dict())
        return out


def _clean(value):
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        value = float(value)
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: _clean(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_clean(v) for v in value]
    return value


def _options(options):
    known = set(EstimatorOptions.__dataclass_fields__)
    unknown = set(options) - known
    if unknown:
        raise ParameterError('options', sorted(unknown), f'known options: {sorted(known)}')
    return EstimatorOptions(**options)


def estimate_recording(recording, bearing=None, shaft_hz=None, load_n=None, geometry=None,
                       **options):
    """
    Detect an outer-race defect in ``recording`` and estimate its length.

    Parameters
    ----------
    recording : Recording
        One vibration channel with its sample rate (and, when known, speed, load, bearing).
    bearing : BearingGeometry, optional
        Overrides ``recording.bearing`` (default: the 6205 preset, said in ``message``).
    shaft_hz : float, optional
        Shaft speed, hertz; overrides the recording's. The fault lines are searched within
        +-``speed_tolerance`` of it. When neither gives it, no fault type is decided (the
        result says the envelope's strongest comb and its readings, :func:`_without_speed`).
    load_n : float, optional
        Radial load, newtons, for the path correction; overrides the recording's (default
        ``default_load_n``, said in ``message``).
    geometry : dict, optional
        Catalogue-unit geometry laid over the bearing so chosen
        (:func:`bearing_health.bearing.custom_geometry`; ``elements``, ``pitch_diameter_mm``...).
    **options
        Fields of :class:`EstimatorOptions`.

    Returns
    -------
    Estimate
        Never raises for a bad signal (``fault_detected`` False, reason in ``message``);
        raises :class:`ParameterError` for bad arguments.

    """
    opt = _options(options)
    notes = []
    if bearing is None:
        bearing = recording.bearing
    if bearing is None:
        bearing = preset('6205')
        if not geometry:
            notes.append('bearing unknown: 6205 assumed')
    if geometry:
        bearing = custom_geometry(bearing, 'given geometry', **geometry)
    result = Estimate(element_spacing_deg=bearing.element_spacing_deg, bearing=bearing)
    try:
        return _estimate(recording, bearing, shaft_hz, load_n, opt, notes, result)
    except BearingHealthError as error:
        if isinstance(error, ParameterError) and not isinstance(error, SignalError):
            raise
        result.fault_detected = False
        result.level = LEVEL_ERROR
        result.message = '; '.join(notes + [f'cannot analyse: {error}'])
        return result


def _estimate(recording, bearing, shaft_hz, load_n, opt, notes, result):
    fs = recording.fs_hz
    if fs is None:
        raise SignalError('sample rate unknown: give fs_hz (--fs)')
    fs = float(fs)
    x = sig.check_signal(recording.signal, fs)
    max_n = int(opt.max_analysis_s * fs)
    if x.size > max_n:
        notes.append(f'first {opt.max_analysis_s:g} s of {x.size / fs:.3g} s analysed '
                     f'(max_analysis_s)')
        x = x[:max_n]
    x, glitches = sig.repair_glitches(x)
    if glitches:
        notes.append(f'{glitches} isolated one-sample spike(s) (glitches) replaced by the mean '
                     'of their neighbours')
    from_recording = shaft_hz is None
    if from_recording:
        shaft_hz = recording.shaft_hz
    if shaft_hz is not None:
        shaft_hz = float(shaft_hz)
        if not (shaft_hz > 0 and math.isfinite(shaft_hz)):
            if from_recording:  # the file's content, not an argument: a result says so
                raise SignalError(f"the recording's shaft speed is {shaft_hz!r} Hz: it must "
                                  'be a positive number (give the speed, --rpm)')
            raise ParameterError('shaft_hz', shaft_hz, 'must be a positive number')
        ff = fault_frequencies(bearing, shaft_hz)
        result.shaft_hz = shaft_hz
        result.bpfo_hz = ff.bpfo_hz
        if x.size / fs < 8.0 / ff.bpfo_hz:
            raise SignalError(f'recording is {x.size / fs:.3g} s long: need at least 8 ball '
                              f'passes ({8.0 / ff.bpfo_hz:.3g} s)')
        nyquist_needed = 6.0 * ff.bpfi_hz
        if 0.5 * fs < nyquist_needed:
            raise SignalError(f'sample rate {fs:g} Hz is too low for the fault lines '
                              f'(need > {2 * nyquist_needed:.0f} Hz)')
        max_env_hz = min(0.5 * fs, 5.0 * ff.bpfi_hz + 2 * shaft_hz)
    else:
        max_env_hz = min(0.5 * fs, UNKNOWN_SPEED_MAX_ENVELOPE_HZ)
    whitened, ar = sig.whiten(x, max_order=opt.max_ar_order)
    spectrum = sp_fft.rfft(whitened)
    kurt = sig.fast_kurtogram(whitened, fs, max_level=opt.kurtogram_levels,
                              min_hz=max(2 * max_env_hz, 0.0), spectrum=spectrum)
    if shaft_hz is None:
        return _without_speed(whitened, spectrum, kurt, fs, bearing, max_env_hz, notes, result)
    spectra = [(band, _envelope_lines(spectrum, whitened.size, fs, band, max_env_hz, bearing,
                                      shaft_hz))
               for band in (kurt.band_hz, None)]
    decisions = _detect_in_bands(spectra, bearing, shaft_hz, opt)
    decision, band, (freqs, amp, rel_db) = max(decisions, key=lambda d: _best_score(d[0]))
    result.evidence = {'whitened': whitened, 'impact_band_hz': None, 'entry_times_s': None,
                       'exit_times_s': None}
    result.detection_confidence = decision.confidence
    result.fault_type = decision.fault_type
    result.extra = {'ar_order': ar.order, 'kurtogram_band_hz': list(kurt.band_hz),
                    'kurtosis': kurt.best_kurtosis,
                    'family_scores_db': {k: v.score_db for k, v in decision.scores.items()},
                    'load_n': None, 'defect_size_mm_corrected_short': None,
                    'spectrum_band_hz': [0.0, 0.5 * fs] if band is None else list(band)}
    if decision.synchronous:
        result.extra['synchronous_combs'] = decision.to_dict()['synchronous_combs']
        combs = ', '.join(f'every {"half" if spacing < 0.75 * shaft_hz else "shaft"} order '
                          f'{height:.0f} dB' for spacing, height in decision.synchronous)
        notes.append(f'shaft-synchronous envelope lines stand out ({combs}; a rub, looseness '
                     'or misalignment?): fault lines they explain are not counted')
    # A wrong given speed can put an inner-race (or ball) line on BPFO: its sidebands say so.
    wrong_speed = det.check_speed(freqs, amp, bearing, shaft_hz, decision, opt.speed_tolerance,
                                  rel_db=rel_db)
    if wrong_speed is not None:
        return _wrong_speed(wrong_speed, notes, result)
    slipped = None  # (the same family's stronger comb further off: its line is the fault's)
    if opt.off_speed_tolerance > opt.speed_tolerance:
        known = tuple(f for f, _ in decision.synchronous)
        off = max((_detect(spectrum_b, bearing, shaft_hz, opt.off_speed_tolerance,
                           opt.detection_threshold_db + OFF_SPEED_MARGIN_DB, known)
                   for _, _, spectrum_b in decisions), key=_best_score)
        if _off_speed_fits_better(off, decision, opt.speed_tolerance):
            return _off_speed(off, shaft_hz, opt.speed_tolerance, notes, result, decision)
        if off.fault_type == decision.fault_type != det.NONE and \
                _best_score(off) > _best_score(decision):
            slipped = off
        if decision.fault_type == det.NONE:
            drift = _speed_drift(whitened, fs, kurt.band_hz, bearing, shaft_hz, max_env_hz,
                                 opt)
            if drift is not None:
                return _varying_speed(drift, shaft_hz, notes, result)
    if decision.fault_type != det.OUTER_RACE:
        result.fault_detected = decision.fault_type != det.NONE
        if decision.fault_type == det.NONE:
            result.level = LEVEL_OK
            notes.append('no bearing fault signature in the envelope spectrum')
        else:
            result.level = LEVEL_WARN
            notes.append(f'{decision.fault_type.replace("_", " ")} signature at '
                         f'{decision.fundamental_hz:.2f} Hz: not an outer-race defect, '
                         f'not sized')
        result.message = '; '.join(notes)
        return result
    octave = _octave_factor(decision, freqs, rel_db, opt.detection_threshold_db, result)
    if octave is not None:
        return _octave_speed(decision, octave, shaft_hz, notes, result)
    result.fault_detected = True
    result.level = LEVEL_WARN
    bpfo = (slipped or decision).fundamental_hz
    result.bpfo_hz = bpfo
    # Operating speed as the cage sees it (slip included): from the located BPFO.
    shaft_eff = shaft_hz * bpfo / ff.bpfo_hz
    result.extra['bpfo_kinematic_hz'] = ff.bpfo_hz
    notes.append(f'outer-race fault: BPFO {bpfo:.2f} Hz ({100 * (bpfo / ff.bpfo_hz - 1):+.2f} % '
                 f'of kinematic)')
    if not opt.size_events:
        result.message = '; '.join(notes)
        return result
    if load_n is None:
        load_n = recording.load_n
    if load_n is None:
        load_n = opt.default_load_n
        notes.append(f'load unknown: {load_n:g} N assumed for the path correction')
    load_n = float(load_n)
    result.extra['load_n'] = load_n
    defl = sizing.operating_deflections(bearing, load_n,
                                        math.radians(opt.defect_angle_from_load_deg))
    # Expected de-stress pivot time x_d / v (physics.md A3): sets the event bands.
    omega_c = cage_speed_rad_s(bearing, shaft_eff)
    pivot_s = sizing.corner_angle_rad(bearing, defl.approach_m) / omega_c
    try:
        release_s = release_min_s = None
        if opt.entry_marker == 'onset':  # the release time counts from the de-stress onset
            release_s = sizing.release_time_s(bearing, shaft_eff, defl,
                                              math.radians(opt.defect_angle_from_load_deg),
                                              opt.shaft_mass_kg)
            # (Without the inner ring's push the element leaves once the corner clears its
            # outer contact's overlap: the earliest release.)
            release_min_s = sizing.corner_angle_rad(
                bearing, defl.approach_m * (1.0 - defl.inner_share)) / omega_c
        events = ev.detect_events(x, fs, 1.0 / bpfo,
                                  ev.EventOptions(min_passes=opt.min_passes, pivot_s=pivot_s,
                                                  release_s=release_s,
                                                  release_min_s=release_min_s),
                                  whitened=whitened, impact_band_hz=kurt.band_hz,
                                  spectrum=spectrum)
    except SignalError as error:
        notes.append(f'size not estimated: {error}')
        if 2.0 / pivot_s > 0.45 * fs:
            notes.append(f'the de-stress (pivot ~{1e3 * pivot_s:.2f} ms) needs a band up to '
                         f'~{2.0 / pivot_s:.0f} Hz: {fs:g} Hz sampling cannot resolve the '
                         f'entry event')
        result.message = '; '.join(notes)
        return result
    t0 = float(recording.start_time_s or 0.0)
    result.evidence.update({'spectrum_band_hz': result.extra['spectrum_band_hz'],
                            'entry_times_s': events.entry_times_s + t0,
                            'exit_times_s': events.exit_times_s + t0,
                            'impact_band_hz': list(events.impact_band_hz)})
    depth = None if opt.depth_mm is None else opt.depth_mm * 1e-3
    if opt.decide_aliasing:
        known = {'defect_centre_angle_rad': math.radians(opt.defect_angle_from_load_deg)}
        if depth is not None:
            known['defect_depth_m'] = depth
        aliasing, alias_note, alias_evidence = _aliasing(x, fs, bearing, shaft_eff, load_n,
                                                         events, known, defl, whitened)
        result.extra['aliasing_evidence'] = {k: v for k, v in alias_evidence.items()
                                             if isinstance(v, (bool, int, float, str))}
    else:
        aliasing, alias_note = (False, float('nan')), 'one-spacing decision not run'
        alias_evidence = {'decided': False}
    result.extra['one_spacing_decided'] = bool(alias_evidence.get('decided', False))
    if 2.0 / pivot_s > 0.45 * fs:
        notes.append(f'the sample rate limits the entry band to {events.entry_band_hz[1]:.0f} '
                     f'Hz (the de-stress needs ~{2.0 / pivot_s:.0f} Hz): event timing coarse')
    if alias_note:
        notes.append(alias_note)
    if depth is None and events.floor_landing_s is not None:
        depth = _landing_depth_m(bearing, events.floor_landing_s, shaft_eff, defl, opt, notes,
                                 result)
    path_args = (shaft_eff, defl, opt.entry_marker, depth,
                 math.radians(opt.defect_angle_from_load_deg))
    exit_delay = 0.0
    if opt.exit_delay:
        for _ in range(2):  # the delay depends (weakly) on the gap it is taken from
            exit_delay = sizing.exit_burst_delay_s(bearing, max(events.gap_s - exit_delay,
                                                                0.0), *path_args,
                                                   shaft_mass_kg=opt.shaft_mass_kg)
    result.extra['exit_delay_ms'] = exit_delay * 1e3
    size = sizing.estimate_size(bearing, events.gap_s, events.gap_spread_s, shaft_eff, defl,
                                events.passes_used, opt.entry_marker, depth,
                                math.radians(opt.defect_angle_from_load_deg), aliasing,
                                1.0 / fs, shaft_mass_kg=opt.shaft_mass_kg,
                                event_timing_s=math.hypot(EXIT_ONSET_SAMPLES,
                                                          ENTRY_ONSET_SAMPLES) / fs,
                                exit_delay_s=exit_delay)
    result.extra['bridging'] = size.details['bridging']
    if size.details['bridging']:  # no impact at the exit: no impact time was taken off
        result.extra['exit_delay_ms'] = 0.0
    result.passes_used = events.passes_used
    result.entry_exit_angle_deg = math.degrees(size.gap_angle_rad)
    result.defect_size_mm = size.reported_m * 1e3
    result.defect_size_mm_baseline = size.reported_baseline_m * 1e3
    result.uncertainty_mm = size.uncertainty_m * 1e3
    result.defect_angle_deg = math.degrees(size.reported_m / bearing.outer_race_radius_m)
    result.beyond_one_spacing = size.beyond_one_spacing
    result.extra.update({
        'defect_size_mm_corrected_short': size.corrected_m * 1e3,
        'defect_size_mm_corrected_long': size.corrected_unaliased_m * 1e3,
        'aliasing_score': size.aliasing_score,
        'gap_ms': events.gap_s * 1e3, 'gap_spread_ms': events.gap_spread_s * 1e3,
        'passes_expected': events.passes_expected,
        'impact_band_hz': list(events.impact_band_hz),
        'entry_snr': events.diagnostics.get('entry_snr'),
        'exit_shortfall_deg': math.degrees(size.correction.exit_shortfall_rad),
        'entry_pivot_deg': math.degrees(size.correction.entry_pivot_rad),
    })
    # Odd and even passes must agree on the entry; their disagreement widens the uncertainty.
    speed_mm_s = cage_speed_rad_s(bearing, shaft_eff) * bearing.outer_race_radius_m * 1e3
    disagreement_s = events.diagnostics.get('half_disagreement_s', 0.0)
    # (A half with no entry at all is inconsistent: the floor below covers it, not an inf.)
    halves_mm = speed_mm_s * disagreement_s if math.isfinite(disagreement_s) else 0.0
    # Combined standard uncertainty (GUM): the scatter between passes and halves, and the
    # method's own error, measured as its MAE over the simulated 1-4 mm grid (BENCHMARKS.md).
    result.uncertainty_mm = math.hypot(result.uncertainty_mm, halves_mm,
                                       METHOD_RELATIVE_UNCERTAINTY * result.defect_size_mm)
    if events.diagnostics.get('entry_snr', 0.0) < 3.0 or not events.diagnostics.get(
            'consistent', True):
        notes.append('entry events weak or inconsistent between passes: size unreliable')
        result.uncertainty_mm = max(result.uncertainty_mm, 0.5 * result.defect_size_mm)
    spacing_deg = result.element_spacing_deg
    if not result.beyond_one_spacing and result.defect_angle_deg > spacing_deg:
        # A "within one spacing" size longer than one spacing contradicts itself (physics.md D):
        # the defect is beyond one spacing whichever reading holds, and the decision is void.
        result.extra['one_spacing_decided'] = False
        result.level = LEVEL_ERROR
        notes.append(f'the within-one-spacing size spans {result.defect_angle_deg:.1f} deg, more '
                     f'than the {spacing_deg:.1f} deg element spacing: one-spacing decision '
                     f'contradicted, the spall is likely longer than one spacing')
    if result.defect_size_mm >= opt.error_size_mm:
        result.level = LEVEL_ERROR
    notes.append(f'size {result.defect_size_mm:.2f} +- {result.uncertainty_mm:.2f} mm '
                 f'(baseline {result.defect_size_mm_baseline:.2f} mm) from '
                 f'{events.passes_used} passes')
    if not result.extra['one_spacing_decided']:
        notes.append(f'if longer than one element spacing it would be '
                     f'{size.corrected_unaliased_m * 1e3:.2f} mm')
    result.message = '; '.join(notes)
    return result


def _landing_depth_m(bearing, landing_s, shaft_hz, deflections, opt, notes, result):
    """
    Return the spall depth (m) a floor landing ``landing_s`` after the entry gives, or None.

    The three-event path (entry, floor landing, exit): the path model's drop at the landing is
    the depth, which then stops the drop at the exit (physics.md A3). A floor within the
    element's Hertz approach would not have unloaded it: no landing there.
    """
    depth = sizing.flight_drop_m(bearing, landing_s, shaft_hz, deflections,
                                 math.radians(opt.defect_angle_from_load_deg), opt.shaft_mass_kg)
    if not depth > deflections.approach_m:
        return None
    result.extra['depth_mm_from_landing'] = depth * 1e3
    notes.append(f'an impact {1e3 * landing_s:.2f} ms after the entry, before the exit, is read '
                 f'as the element landing on the spall floor: depth about {depth * 1e3:.2f} mm '
                 f'(more, if it was a first touch of the exit corner)')
    return depth


def _not_assessed(result, notes, note, speed_check):
    """Return ``result`` as WARN with no fault type and no size: ``note`` says why."""
    result.fault_detected = False
    result.fault_type = det.NONE
    result.detection_confidence = 0.0
    result.level = LEVEL_WARN
    result.extra['speed_check'] = speed_check
    notes.append(note)
    result.message = '; '.join(notes)
    return result


def _wrong_speed(check, notes, result):
    """
    Refuse the outer-race reading when the line's sidebands fit another family at another speed.

    The line sits on BPFO at the given speed, but its sidebands fit the inner-race BPFI (or
    the ball's 2 BSF) of a shaft rate outside the speed tolerance
    (:func:`bearing_health.detection.check_speed`): no fault type and no size is given, only
    the evidence and the field to check.
    """
    given_rpm = 60.0 * check.given_shaft_hz
    fit_rpm = 60.0 * check.shaft_hz
    speed_check = {
        'fitting_fault_type': check.fault_type, 'fitting_shaft_hz': check.shaft_hz,
        'fitting_rpm': fit_rpm, 'line_hz': check.line_hz, 'sideband_spacing_hz':
        check.spacing_hz, 'sideband_db': check.sideband_db, 'given_sideband_db': check.given_db,
        'median_sideband_db': check.median_db}
    family = {det.INNER_RACE: 'an inner-race', det.BALL: 'a rolling-element'}[check.fault_type]
    note = (f'the given shaft speed looks wrong: the fault line at {check.line_hz:.1f} Hz, '
            f'BPFO at --rpm {given_rpm:.0f} (shaft_hz {check.given_shaft_hz:.4g} Hz), '
            f'carries sidebands at {check.spacing_hz:.1f} Hz ({check.sideband_db:.0f} dB '
            f'over the background; {check.given_db:.0f} dB at the given shaft rate): '
            f'{family} fault at {fit_rpm:.0f} rpm fits it; check the given speed (--rpm / '
            f'shaft_hz); no fault type or size given')
    return _not_assessed(result, notes, note, speed_check)


def _detect_in_bands(spectra, bearing, shaft_hz, opt):
    """
    Detect in each ``(band, (freqs, amp, rel_db))`` spectrum: ``(decision, band, spectrum)``.

    A synchronous comb present in one spectrum is the machine's: it is looked for in the
    others too (:func:`bearing_health.detection.detect_fault`'s ``known_combs_hz``).
    """
    def detect(spectrum, known=()):
        return _detect(spectrum, bearing, shaft_hz, opt.speed_tolerance,
                       opt.detection_threshold_db, known)

    found = [detect(spectrum) for _, spectrum in spectra]
    known = tuple(sorted({f for d in found for f, _ in d.synchronous}))
    return [(d if {f for f, _ in d.synchronous} == set(known) else detect(spectrum, known),
             band, spectrum) for d, (band, spectrum) in zip(found, spectra)]


def _detect(spectrum, bearing, shaft_hz, tolerance, threshold_db, known_combs_hz=()):
    """Return :func:`bearing_health.detection.detect_fault` of a ``(freqs, amp, rel_db)``."""
    freqs, amp, rel_db = spectrum
    return det.detect_fault(freqs, amp, bearing, shaft_hz, tolerance, threshold_db=threshold_db,
                            rel_db=rel_db, known_combs_hz=known_combs_hz)


def _best_score(detection):
    """Return the highest family score (dB) of a :class:`~bearing_health.detection.Detection`."""
    return max(score.score_db for score in detection.scores.values())


def _off_speed_fits_better(off, decision, tolerance):
    """
    Tell whether the wider search's comb beats the reading within the speed tolerance.

    It must lie beyond ``tolerance`` and stand :data:`OFF_SPEED_MARGIN_DB` over the detection
    threshold (``off`` was searched so), and :data:`OFF_SPEED_BEATS_DB` over the best family
    score within tolerance when one was found there: on the CWRU 0.021 in outer-race record
    the 1.5 x BPFO line reads inner race 19 dB at 2 % under the true speed, where its own
    comb 2 % off scores 27 dB.
    """
    if off.fault_type in (det.NONE, decision.fault_type) or abs(off.scale - 1.0) <= tolerance:
        return False  # (the same family further off: a larger slip, the fault it names)
    if decision.fault_type == det.NONE:
        return True
    return _best_score(off) >= _best_score(decision) + OFF_SPEED_BEATS_DB


def _off_speed(found, shaft_hz, tolerance, notes, result, within=None):
    """
    Warn of a clear fault comb beyond the speed tolerance over what is within: a wrong speed.

    Nothing stands out within +-``tolerance`` of the kinematic lines at the given speed, or
    only a reading ``within`` (a Detection) that the wider search's comb beats
    (:func:`_off_speed_fits_better`): a nameplate speed under a
    load that slows the machine, or a large slip. Silence would hide a fault, and the weaker
    reading would name the wrong one. Neither the fault type nor a size is given, as a wrong
    speed also moves the other families (:func:`_wrong_speed`); the level is WARN.
    """
    fit_rpm = 60.0 * shaft_hz * found.scale
    speed_check = {
        'fitting_fault_type': found.fault_type, 'fitting_shaft_hz': shaft_hz * found.scale,
        'fitting_rpm': fit_rpm, 'line_hz': found.fundamental_hz,
        'family_score_db': found.scores[found.fault_type].score_db}
    weaker = ''
    if within is not None and within.fault_type != det.NONE:
        weaker = (f' (only a weaker {within.fault_type.replace("_", " ")} reading, '
                  f'{_best_score(within):.0f} dB against {_best_score(found):.0f} dB)')
        speed_check['within_tolerance_fault_type'] = within.fault_type
    note = (f'no clear fault line within +-{100 * tolerance:.1f} % of the kinematic '
            f'frequencies at the given {60.0 * shaft_hz:.0f} rpm{weaker}, but a '
            f'{found.fault_type.replace("_", " ")} comb stands out at '
            f'{found.fundamental_hz:.2f} Hz, {100 * (found.scale - 1):+.1f} % off: the '
            f'speed looks wrong (that fault at {fit_rpm:.0f} rpm fits); check the given '
            'speed (--rpm / shaft_hz) and sample rate (--fs); no fault type or size given')
    return _not_assessed(result, notes, note, speed_check)


def _octave_factor(decision, freqs, rel_db, threshold_db, result):
    """
    Return 0.5 or 2 when the BPFO comb looks to be at the wrong octave of the speed, or None.

    :func:`bearing_health.detection.octave_lines_db`: half orders within
    :data:`HALF_ORDER_MARGIN_DB` of the family's score (and over ``threshold_db``), or odd
    harmonics :data:`ODD_HARMONICS_MISSING_DB` under even ones over ``threshold_db``.
    """
    half_db, odd_db, even_db = det.octave_lines_db(freqs, rel_db, decision.fundamental_hz)
    result.extra['octave_lines_db'] = {'half_orders': half_db, 'odd_harmonics': odd_db,
                                       'even_harmonics': even_db}
    if half_db >= max(threshold_db,
                      decision.scores[det.OUTER_RACE].score_db - HALF_ORDER_MARGIN_DB):
        return 0.5
    if threshold_db <= even_db and even_db - odd_db >= ODD_HARMONICS_MISSING_DB:
        return 2.0
    return None


def _octave_speed(decision, factor, shaft_hz, notes, result):
    """
    Refuse the outer-race reading of a comb at the wrong octave of the given speed.

    A spall at the given speed makes neither lines at half orders of BPFO nor a comb without
    its odd harmonics (:func:`_octave_factor`): the size would come from every other pass, or
    from half of each. Neither the fault type nor a size is given; the level is WARN.
    """
    fit_hz = factor * shaft_hz
    speed_check = {'fitting_fault_type': det.OUTER_RACE, 'fitting_shaft_hz': fit_hz,
                   'fitting_rpm': 60.0 * fit_hz, 'line_hz': factor * decision.fundamental_hz,
                   **result.extra['octave_lines_db']}
    lines = ('has lines at odd multiples of its half' if factor < 1.0
             else 'lacks its odd harmonics')
    note = (f'the BPFO comb at {decision.fundamental_hz:.2f} Hz {lines}, which one spall '
            f'at the given {60.0 * shaft_hz:.0f} rpm cannot make: the shaft looks to turn '
            f'at {"half" if factor < 1.0 else "twice"} that ({60.0 * fit_hz:.0f} rpm); '
            'check the given speed (--rpm / shaft_hz) and sample rate (--fs); no fault '
            'type or size given')
    return _not_assessed(result, notes, note, speed_check)


def _envelope_lines(spectrum, n, fs, band_hz, max_env_hz, bearing, shaft_hz):
    """
    Return ``(freqs, amp, rel_db)``: the envelope spectrum of a band and its lines' heights.

    ``spectrum`` is the rfft of ``n`` whitened samples; ``rel_db`` is the spectrum over its
    local background (:func:`bearing_health.detection.relative_db`), which the detection and
    the speed checks read.
    """
    env, env_fs = sig.squared_envelope_decimated(spectrum, n, fs, band_hz, max_env_hz)
    freqs, amp = sig.envelope_spectrum(env, env_fs, max_hz=max_env_hz)
    return freqs, amp, det.relative_db(freqs, amp, bearing, shaft_hz)


def _speed_drift(whitened, fs, band_hz, bearing, shaft_hz, max_env_hz, opt):
    """
    Return the :class:`~bearing_health.detection.Detection` of each stretch, or None.

    A shaft that speeds up or slows down by a few % over the record smears every fault line
    of its envelope spectrum (the fourth BPFO harmonic of a 4 % ramp at 1800 rpm spreads over
    17 Hz) until none stands out: a faulty bearing had read OK. Each of
    :data:`DRIFT_STRETCHES` stretches (of 8 passes at least) holds a near-steady speed; the
    same fault family standing out in at least two of them with the off-speed search's margin,
    or in three at the detection threshold, at fitted speeds further apart than the speed
    tolerance, says the speed varies (a CWRU outer-race record warped to a 4 % ramp read the
    family in all four stretches, at speeds 1 % apart, 12-17 dB: under the margin's 18).
    """
    size = whitened.size // DRIFT_STRETCHES
    if size / fs * fault_frequencies(bearing, shaft_hz).bpfo_hz < ev.MIN_PASSES:
        return None
    found = [_detect(_envelope_lines(sp_fft.rfft(whitened[k * size:(k + 1) * size]), size, fs,
                                     band_hz, max_env_hz, bearing, shaft_hz),
                     bearing, shaft_hz, opt.off_speed_tolerance, opt.detection_threshold_db)
             for k in range(DRIFT_STRETCHES)]
    strong = opt.detection_threshold_db + OFF_SPEED_MARGIN_DB
    kinds = Counter(d.fault_type for d in found if d.fault_type != det.NONE)
    for kind, _ in kinds.most_common():  # (a tie: the first stretch's, not a hash's)
        same = [d for d in found if d.fault_type == kind]
        if len(same) < 3:
            same = [d for d in same if d.scores[kind].score_db >= strong]
        scales = [d.scale for d in same]
        if len(scales) >= 2 and max(scales) - min(scales) > opt.speed_tolerance:
            return [d if any(d is kept for kept in same) else None for d in found]
    return None


def _varying_speed(drift, shaft_hz, notes, result):
    """
    Warn that a fault comb stands out in stretches of the record whose speeds differ.

    No fault type or size is given (the events need a steady pass period); the level is WARN.
    """
    kind = next(d.fault_type for d in drift if d is not None)
    stretch_rpm = [None if d is None else 60.0 * shaft_hz * d.scale for d in drift]
    rpms = [rpm for rpm in stretch_rpm if rpm is not None]
    speed_check = {'fitting_fault_type': kind, 'stretch_rpm': stretch_rpm}
    note = (f'no fault line stands out over the whole record, but a '
            f'{kind.replace("_", " ")} comb does in {len(rpms)} of {len(drift)} '
            f'stretches of it, at {min(rpms):.0f}-{max(rpms):.0f} rpm: the speed varies '
            f'over the record and smears the lines; analyse a steadier stretch (or shorter '
            f'windows, window_s) or order-track it; no fault type or size given')
    return _not_assessed(result, notes, note, speed_check)


def _without_speed(whitened, spectrum, kurt, fs, bearing, max_env_hz, notes, result):
    """
    Refuse the fault decision when no shaft speed is given; say what the envelope shows.

    A comb at f0 is the outer-race BPFO, the inner-race BPFI or the ball's 2 BSF at three
    different speeds, and the raw spectrum's strongest comb is as often a fault family (or a
    subharmonic of one) as the shaft: on the CWRU records and the simulator alike, guessing
    the speed gave the wrong fault type or none. A healthy bearing's varying compliance
    makes a ball-pass comb too. So only the strongest comb and its three readings are said.
    """
    env, env_fs = sig.squared_envelope_decimated(spectrum, whitened.size, fs, kurt.band_hz,
                                                 max_env_hz)
    freqs, amp = sig.envelope_spectrum(env, env_fs, max_hz=max_env_hz)
    f0, score = det.strongest_comb(freqs, amp, 2.0, max_env_hz / 4.0)
    ratios = fault_frequencies(bearing, 1.0)
    readings = {det.OUTER_RACE: f0 / ratios.bpfo_hz, det.INNER_RACE: f0 / ratios.bpfi_hz,
                det.BALL: f0 / (2.0 * ratios.bsf_hz)}
    result.fault_detected = False
    result.level = LEVEL_WARN
    result.extra = {'kurtogram_band_hz': list(kurt.band_hz), 'kurtosis': kurt.best_kurtosis,
                    'envelope_comb_hz': f0, 'envelope_comb_db': score,
                    'speed_readings_rpm': {k: 60.0 * v for k, v in readings.items()}}
    said = ', '.join(f'{k.replace("_", " ")} at {60.0 * v:.0f} rpm' for k, v in readings.items())
    notes.append(f'shaft speed unknown: give it (--rpm, or shaft_hz in the recording) to '
                 f'decide the fault type; the strongest envelope comb is at {f0:.2f} Hz '
                 f'({score:.1f} dB), a fault line there would be {said}')
    result.message = '; '.join(notes)
    return result


def _aliasing(x, fs, bearing, shaft_hz, load_n, events, known, deflections=None, whitened=None):
    """
    Return ``((beyond_one_spacing, confidence), note, evidence)``: the one-spacing decision.

    Uses :func:`bearing_health.aliasing.decide_aliasing` (physics.md D5). When it cannot
    decide, the defect is taken as within one spacing (timing alone cannot tell), the message
    says so and gives the size it would have if longer. ``known``: spall depth and position
    when the user gives them (the stiffness predictions depend on both); ``deflections``: the
    operating deflections at that load and position, ``whitened`` the pre-whitened ``x``
    (reuse).
    """
    gap_angle = cage_speed_rad_s(bearing, shaft_hz) * events.gap_s
    try:
        decision = decide_aliasing(x, fs, bearing, shaft_hz, load_n, gap_angle,
                                   exit_times_s=events.exit_times_s,
                                   entry_times_s=events.entry_times_s,
                                   deflections=deflections, whitened=whitened, **known)
    except BearingHealthError as error:
        return ((False, float('nan')), f'one-spacing decision failed ({error}): within one '
                'spacing assumed', {'decided': False})
    evidence = dict(decision.evidence or {})
    evidence['decided'] = decision.beyond_one_spacing is not None
    note = ''
    if decision.beyond_one_spacing is None:
        note = ('one-spacing decision undecided'
                + (f' ({decision.reason})' if getattr(decision, 'reason', '') else '')
                + ': within one spacing assumed')
    elif decision.beyond_one_spacing:
        note = (f'defect longer than one element spacing (confidence '
                f'{decision.confidence:.2f}): unaliased size reported')
    return sizing.aliasing_decision(decision), note, evidence
