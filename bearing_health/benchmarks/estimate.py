"""
`bearing-health bench estimate`: accuracy of the size estimator and its throughput.

Prints, over a grid of simulated outer-race spalls (length, speed, load, slip, noise), the
error and bias of the baseline and the path-corrected sizes side by side, per speed; the
aliasing decision; the CWRU records' detection and size against their EDM diameters; and the
time to analyse a 1 s window at 51.2 kHz.
"""

import itertools
from pathlib import Path
import time

from bearing_health import sources
from bearing_health.bearing import preset
from bearing_health.estimator import estimate_recording
from bearing_health.recording import Recording
import numpy as np

CWRU = {  # file: (rpm, fs_hz, EDM diameter in mm or None)
    '1797_Normal.npz': (1797, 48000.0, None),
    '1797_OR@6_7_DE48.npz': (1797, 48000.0, 0.178),
    '1797_OR@6_21_DE48.npz': (1797, 48000.0, 0.533),
    '1797_IR_7_DE48.npz': (1797, 48000.0, 0.178),
    '1772_OR@6_7_DE12.npz': (1772, 12000.0, 0.178),
    '1772_OR@6_21_DE12.npz': (1772, 12000.0, 0.533),
    '1772_IR_7_DE12.npz': (1772, 12000.0, 0.178),
}


GRID_SEEDS = (1, 2, 3)  # noise and slip draws of the simulated grid (the table: the first)


def _data_dir():
    return Path(__file__).resolve().parents[2].parent / 'shared' / 'data' / 'cwru'


def _simulated(args):
    try:
        from bearing_health import dynamics  # noqa: F401 - the simulator is optional here
    except ImportError as error:
        print(f'simulated grid: skipped ({error})')
        return
    if args.quick:
        lengths, speeds, loads = (1.0, 2.0, 4.0), (600.0, 1800.0, 3000.0), (2000.0,)
    else:
        lengths = (0.5, 1.0, 2.0, 3.0, 4.0, 6.0, 20.0)
        speeds = (300.0, 600.0, 1200.0, 1800.0, 3000.0, 3600.0)
        loads = (500.0, 2000.0, 5000.0)
    bearing = preset('6205')
    spacing_mm = bearing.element_spacing_rad * bearing.outer_race_radius_m * 1e3
    rows = []
    print('simulated 6205 spalls (0.3 mm deep, 1 % slip, 15 dB SNR): size (mm) and error (%)')
    print(f'  {"L mm":>5} {"rpm":>5} {"load N":>6} {"corrected":>14} {"baseline":>14}  note')
    for length, rpm, load in itertools.product(lengths, speeds, loads):
        row, res = _grid_case(length, rpm, load, GRID_SEEDS[0], spacing_mm)
        if row is None:
            print(f'  {length} mm {rpm:g} rpm {load:g} N: simulation failed ({res})')
            continue
        rows.append(row)
        corr = (f'{res.defect_size_mm:5.2f} ({100 * (res.defect_size_mm / length - 1):+4.0f})'
                if np.isfinite(res.defect_size_mm) else '  not sized   ')
        base = (f'{res.defect_size_mm_baseline:5.2f} '
                f'({100 * (res.defect_size_mm_baseline / length - 1):+4.0f})'
                if np.isfinite(res.defect_size_mm_baseline) else '  not sized   ')
        note = '' if np.isfinite(res.defect_size_mm) else res.message.split('; ')[-1][:60]
        print(f'  {length:5.1f} {rpm:5.0f} {load:6.0f} {corr:>14} {base:>14}  {note}')
    print('  per speed, defects 1-4 mm (within one spacing): error % of length')
    print(f'  {"rpm":>6} {"n":>3} {"corr MAE":>9} {"corr bias":>9} {"base MAE":>9} '
          f'{"base bias":>9}')
    biases = {'corr': [], 'base': []}
    for rpm in speeds:
        sel = [r for r in rows if r[1] == rpm and 1.0 <= r[0] <= 4.0 and np.isfinite(r[3])]
        if not sel:
            continue
        corr = np.array([100 * (r[3] / r[0] - 1) for r in sel])
        base = np.array([100 * (r[4] / r[0] - 1) for r in sel])
        biases['corr'].append(np.mean(corr))
        biases['base'].append(np.mean(base))
        print(f'  {rpm:6.0f} {len(sel):3d} {np.mean(np.abs(corr)):9.1f} {np.mean(corr):9.1f} '
              f'{np.mean(np.abs(base)):9.1f} {np.mean(base):9.1f}')
    figures = _errors([r for r in rows if 1.0 <= r[0] <= 4.0])
    if figures:
        low, high = _spread_interval([r for r in rows if 1.0 <= r[0] <= 4.0
                                      and np.isfinite(r[3])], speeds)
        print(f'  1-4 mm: {figures}; speed-bias spread corrected {np.ptp(biases["corr"]):.1f} % '
              f'(resampled cases: {low:.1f}-{high:.1f} %, the 16-84 % range of a max-min that '
              f'reads high) vs baseline {np.ptp(biases["base"]):.1f} % (goals: MAE <= 5 %, '
              f'spread <= 3 %)')
    _timing_table([r for r in rows if 1.0 <= r[0] <= 4.0 and np.isfinite(r[3])], speeds, loads)
    within = [r for r in rows if 1.0 <= r[0] < spacing_mm]
    figures = _errors(within)
    if figures:
        print(f'  every size >= 1 mm within one spacing ({min(r[0] for r in within):g}-'
              f'{max(r[0] for r in within):g} mm): {figures}')
    decided = [r for r in rows if abs(r[0] / spacing_mm - 1) > 0.1]
    if decided:
        right = sum(r[5] == r[6] for r in decided)
        print(f'  aliasing decision correct: {right}/{len(decided)} away from the boundary '
              f'(bearing_health.aliasing; goal >= 95 %)')
    if not args.quick:
        _other_seeds(rows, lengths, speeds, loads, spacing_mm)


def _grid_case(length_mm, rpm, load_n, seed, spacing_mm):
    """
    Simulate and estimate one grid case: ``(row, result)``, or ``(None, error)``.

    The row is ``(length, rpm, load, corrected, baseline, beyond, truly beyond, timing)``.
    """
    from bearing_health.defect import OuterRaceDefect
    from bearing_health.dynamics import SimulationParams, simulate
    params = SimulationParams(defect=OuterRaceDefect.from_mm(length_mm, 0.3), shaft_rpm=rpm,
                              radial_load_n=load_n, slip_fraction=0.01, snr_db=15.0, seed=seed)
    try:
        rec = simulate(params, max(0.5, 40.0 / (rpm / 60.0 * 3.58)))
    except Exception as error:  # noqa: B902 - report and go on with the grid
        return None, error
    res = estimate_recording(rec)
    return (length_mm, rpm, load_n, res.defect_size_mm, res.defect_size_mm_baseline,
            res.beyond_one_spacing, length_mm > spacing_mm,
            _timing_errors_ms(res, rec.truth)), res


def _other_seeds(rows, lengths, speeds, loads, spacing_mm):
    """
    Print the grid's figures on its other noise and slip draws, and pooled.

    One draw's speed-bias spread moves by several % with the seed (a few cases at 300 rpm
    read a floor landing or a first touch, whichever the noise favours), and a one-spacing
    decision near a threshold flips: the pooled figures over :data:`GRID_SEEDS` are the
    steadier ones.
    """
    print(f'  the grid on other noise and slip draws (seeds {GRID_SEEDS}), 1-4 mm: corrected '
          'MAE, speed-bias spread and per-speed bias (%); one-spacing decision away from the '
          'boundary')
    pooled = []
    for seed in GRID_SEEDS:
        if seed == GRID_SEEDS[0]:
            seed_rows = list(rows)
        else:
            results = [_grid_case(*case, seed, spacing_mm)
                       for case in itertools.product(lengths, speeds, loads)]
            seed_rows = [row for row, _ in results if row is not None]
            failed = len(results) - len(seed_rows)
            if failed:
                print(f'  seed {seed}: {failed} simulation(s) failed, left out')
        pooled += seed_rows
        _seed_line(f'seed {seed}', seed_rows, speeds, spacing_mm)
    _seed_line('pooled', pooled, speeds, spacing_mm)
    low, high = _spread_interval([r for r in pooled if 1.0 <= r[0] <= 4.0
                                  and np.isfinite(r[3])], speeds)
    print(f'  pooled speed-bias spread resampled: {low:.1f}-{high:.1f} % (16-84 %)')


def _seed_line(label, rows, speeds, spacing_mm):
    """Print one line: the 1-4 mm MAE, speed-bias spread and biases; the decisions right."""
    within = [r for r in rows if 1.0 <= r[0] <= 4.0]
    sized = [r for r in within if np.isfinite(r[3])]
    errors = {rpm: [100 * (r[3] / r[0] - 1) for r in sized if r[1] == rpm] for rpm in speeds}
    biases = {rpm: np.mean(e) for rpm, e in errors.items() if e}
    mae = np.mean([abs(100 * (r[3] / r[0] - 1)) for r in sized]) if sized else float('nan')
    per_speed = ' '.join(f'{rpm:.0f}:{bias:+.1f}' for rpm, bias in biases.items())
    decided = [r for r in rows if abs(r[0] / spacing_mm - 1) > 0.1]
    right = sum(r[5] == r[6] for r in decided)
    spread = np.ptp(list(biases.values())) if biases else float('nan')
    print(f'  {label:>8}: {len(sized)}/{len(within)} sized, MAE {mae:.1f} %, spread '
          f'{spread:.1f} %  ({per_speed}); one-spacing {right}/'
          f'{len(decided)} = {100 * right / max(len(decided), 1):.1f} %')


def _timing_errors_ms(res, truth):
    """
    Return (exit, entry, modelled exit delay) timing in ms against the simulator's truth.

    Median over passes of the exit reading minus the first exit-corner contact and of the
    entry reading minus the element centre's crossing of the entry edge; the delay the path
    model takes off the gap (``exit_delay_ms``). NaN where the events were not read.
    """
    evidence = res.evidence or {}
    exits, entries = evidence.get('exit_times_s'), evidence.get('entry_times_s')
    if exits is None or entries is None or not len(exits):
        return (float('nan'),) * 3
    ok = np.isfinite(truth['exit_times_s'])
    true_exits, true_entries = truth['exit_times_s'][ok], truth['entry_times_s'][ok]
    i = np.clip(np.searchsorted(true_exits, exits), 1, true_exits.size - 1)
    i = np.where(np.abs(true_exits[i - 1] - exits) < np.abs(true_exits[i] - exits), i - 1, i)
    return (1e3 * float(np.median(exits - true_exits[i])),
            1e3 * float(np.median(entries - true_entries[i])),
            float(res.extra.get('exit_delay_ms', float('nan'))))


def _timing_table(rows, speeds, loads, fs_hz=51200.0):
    """
    Print the event readings' timing errors per speed and load (1-4 mm), over the lengths.

    Gap error = exit error - entry error - modelled exit delay: what the path model gets
    wrong about the gap, as the median over the lengths and the largest. At 3600 rpm one
    51.2 kHz sample is 0.07 mm of a 2 mm spall's gap, and the correction about doubles it.
    """
    print('  event timing against the simulated truth, 1-4 mm (ms; medians over lengths of '
          'the per-pass medians; gap error = exit - entry - delay, also in samples, and the '
          'largest over lengths)')
    print(f'  {"rpm":>6} {"load N":>6} {"exit":>7} {"entry":>7} {"delay":>7} {"gap err":>7} '
          f'{"samples":>7} {"largest":>7}')
    for rpm, load in itertools.product(speeds, loads):
        errors = np.array([r[7] for r in rows if r[1] == rpm and r[2] == load])
        if not errors.size or not np.any(np.isfinite(errors[:, 0])):
            continue
        gaps = errors[:, 0] - errors[:, 1] - errors[:, 2]
        exit_ms, entry_ms, delay_ms = np.nanmedian(errors, axis=0)
        gap_ms, worst_ms = np.nanmedian(gaps), gaps[np.nanargmax(np.abs(gaps))]
        print(f'  {rpm:6.0f} {load:6.0f} {exit_ms:+7.3f} {entry_ms:+7.3f} {delay_ms:7.3f} '
              f'{gap_ms:+7.3f} {gap_ms * 1e-3 * fs_hz:+7.2f} {worst_ms:+7.3f}')


def _errors(rows):
    """Return the sized count, corrected and baseline MAE of grid rows as text ('' if none)."""
    sized = [r for r in rows if np.isfinite(r[3])]
    if not sized:
        return ''
    corr = np.array([abs(r[3] / r[0] - 1) for r in sized])
    base = np.array([abs(r[4] / r[0] - 1) for r in sized])
    return (f'{len(sized)}/{len(rows)} sized; corrected MAE {100 * corr.mean():.1f} % '
            f'({100 * np.mean(corr < 0.1):.0f} % within 10 %), baseline MAE '
            f'{100 * base.mean():.1f} %')


def _spread_interval(rows, speeds, draws=2000, seed=0):
    """
    Return the 16th and 84th percentiles (%) of the speed-bias spread over resampled cases.

    The cases of each speed are drawn again with replacement (bootstrap, Efron 1979): with
    about a dozen cases a speed, the spread of the per-speed mean errors is itself uncertain.
    """
    rng = np.random.default_rng(seed)
    errors = [np.array([100 * (r[3] / r[0] - 1) for r in rows if r[1] == rpm])
              for rpm in speeds]
    errors = [e for e in errors if e.size]
    spreads = [np.ptp([rng.choice(e, e.size).mean() for e in errors]) for _ in range(draws)]
    return tuple(float(v) for v in np.percentile(spreads, [16, 84]))


def _cwru():
    folder = _data_dir()
    if not folder.is_dir():
        print(f'CWRU: data folder absent ({folder})')
        return
    print('CWRU drive-end records (size vs EDM pit diameter; load unknown, 1000 N assumed; '
          'first 3 s / whole record):')
    for name, (rpm, fs, edm) in CWRU.items():
        rec = sources.read_input(folder / name, channel='DE', fs_hz=fs)
        parts = []
        for seconds in (3.0, 10.0):
            res = estimate_recording(rec, bearing=preset('6205'), shaft_hz=rpm / 60.0,
                                     max_analysis_s=seconds, decide_aliasing=False)
            if np.isfinite(res.defect_size_mm):
                parts.append(f'{res.defect_size_mm:.2f} +- {res.uncertainty_mm:.2f} mm '
                             f'(baseline {res.defect_size_mm_baseline:.2f})')
            elif res.fault_type == 'outer_race':
                parts.append('not sized: ' + res.message.split('size not estimated: ')[-1][:50])
            else:
                parts.append('-')
        print(f'  {name:24s} {res.fault_type:10s} conf {res.detection_confidence:.2f} '
              f'BPFO {res.bpfo_hz:7.2f} Hz  EDM {edm if edm else "-"} mm')
        print(f'      3 s: {parts[0]}   10 s: {parts[1]}')
    print('  (an EDM pit of 0.18-0.53 mm is not a spall the ball drops into: the event-timing '
          'size overestimates it; only the order of the two 48 kHz records is asserted)')


def _throughput():
    from bearing_health.dynamics import simulate, SimulationParams
    rec = simulate(SimulationParams(snr_db=15.0, seed=1), 1.0)
    plain = Recording(signal=rec.signal, fs_hz=rec.fs_hz, shaft_hz=rec.shaft_hz,
                      load_n=rec.load_n, bearing=rec.bearing)
    for label, options in (('detection + events + size', {'decide_aliasing': False}),
                           ('with the one-spacing decision', {})):
        estimate_recording(plain, **options)
        times, cpu = [], []
        for _ in range(7):
            start, start_cpu = time.perf_counter(), time.process_time()
            estimate_recording(plain, **options)
            times.append(time.perf_counter() - start)
            cpu.append(time.process_time() - start_cpu)
        # CPU time counts every thread of the process (BLAS may use a second core).
        print(f'throughput ({label}): 1 s at {rec.fs_hz:g} Hz analysed in '
              f'{1e3 * min(times):.0f} ms wall (median {1e3 * float(np.median(times)):.0f} ms), '
              f'{1e3 * min(cpu):.0f} ms CPU (median {1e3 * float(np.median(cpu)):.0f} ms); '
              f'target <= 50 ms on one core')


def run(args):
    """Print the estimator benchmark figures."""
    _cwru()
    _throughput()
    _simulated(args)
