"""
`bearing-health bench aliasing`: accuracy of the one-spacing aliasing decision.

Simulates outer-race spalls shorter and longer than one element spacing (the aliased partners
L and L + phi have the same entry -> exit timing) on the 6205 over speeds, loads and noise, and
on the nu209 roller preset, away from the boundary (|L / phi - 1| > 0.1). For each case the
decision is made twice: with the simulator's event times (as the estimator hands them over)
and with the module's own synchronisation. A second, smaller set varies what the decision
must not depend on (shaft and pedestal masses and stiffness, the measurement point, the
sensor resonance, spall depth, slip, noise, a spall off the load-zone centre), drawn at
random with a fixed seed, and a third widens those ranges (heavier shafts on softer
pedestals, shallower spalls, more noise, half on the roller). Prints the decision accuracy
(correct over all cases, undetermined counting as not correct), the coverage, the wrong
decisions, which feature decided, and the separation of each feature: the shaft-mode
frequency ratio per class read by linear prediction and by the fixed-mode fit against its
predictions (mean, spread, d'), and how often the rest-window burst fires; and the time per
decision (wall and CPU, one thread).
"""

import itertools
import math
import time

from bearing_health.aliasing import AliasingOptions, decide_aliasing
from bearing_health.bearing import cage_speed_rad_s, fault_frequencies, preset
from bearing_health.defect import OuterRaceDefect
from bearing_health.progress import Progress
import numpy as np


def _grid(quick):
    if quick:
        ball = itertools.product(('6205',), (20.0, 30.0, 60.0, 70.0), (900.0, 2400.0),
                                 (1000.0, 3000.0), (20.0,))
        roller = itertools.product(('nu209',), (15.4, 41.1), (600.0,), (2000.0,), (20.0,))
    else:
        ball = itertools.product(('6205',), (10.0, 20.0, 30.0, 50.0, 60.0, 70.0),
                                 (600.0, 1200.0, 1800.0, 3000.0),
                                 (500.0, 1000.0, 2000.0, 5000.0), (20.0, 10.0))
        roller = itertools.product(('nu209',), (7.7, 15.4, 20.6, 33.4, 41.1, 46.3),
                                   (600.0, 1800.0, 3000.0), (2000.0, 8000.0), (20.0,))
    return list(ball) + list(roller)


# Ranges of the random structure sets (uniform; stiffness and load log-uniform).
UNSEEN_RANGES = {'shorter': (0.25, 0.85), 'longer': (1.15, 1.8), 'shaft_kg': (0.7, 2.5),
                 'pedestal_kg': (3.0, 15.0), 'pedestal_n_per_m': (3e7, 3e8),
                 'resonator_n_per_m': (2e9, 9e9), 'rpm': (500.0, 3600.0),
                 'load_n': (400.0, 6000.0, 9000.0), 'snr_db': (10.0, 25.0),
                 'depth_mm': (0.3, 1.0), 'slip': (0.005, 0.02), 'centre_deg': 8.0}
WIDE_RANGES = {'shorter': (0.25, 0.88), 'longer': (1.12, 1.85), 'shaft_kg': (0.6, 3.0),
               'pedestal_kg': (2.0, 20.0), 'pedestal_n_per_m': (2e7, 5e8),
               'resonator_n_per_m': (1.5e9, 1e10), 'rpm': (400.0, 3600.0),
               'load_n': (350.0, 6500.0, 10000.0), 'snr_db': (8.0, 28.0),
               'depth_mm': (0.2, 1.2), 'slip': (0.003, 0.025), 'centre_deg': 10.0}


def _random_cases(seed, count, ranges, roller, shorter):
    """
    Random cases over what the decision must not depend on (fixed ``seed``).

    ``roller(k)`` and ``shorter(k)`` say whether case k is on the nu209 and shorter than one
    spacing; every third case has a random shaft and pedestal, every third is measured on
    the pedestal with a random sensor resonance, every fifth sits off the load-zone centre.
    """
    def log_uniform(lo, hi):
        return float(np.exp(rng.uniform(math.log(lo), math.log(hi))))

    rng = np.random.default_rng(seed)
    cases = []
    for k in range(count):
        name = 'nu209' if roller(k) else '6205'
        phi_deg = math.degrees(preset(name).element_spacing_rad)
        frac = rng.uniform(*ranges['shorter'] if shorter(k) else ranges['longer'])
        structure = {}
        if k % 3 == 1:
            structure = {'shaft_mass_kg': float(rng.uniform(*ranges['shaft_kg'])),
                         'pedestal_mass_kg': float(rng.uniform(*ranges['pedestal_kg'])),
                         'pedestal_stiffness_n_per_m': log_uniform(*ranges['pedestal_n_per_m'])}
        elif k % 3 == 2:
            structure = {'measurement_point': 'pedestal',
                         'resonator_stiffness_n_per_m': float(rng.uniform(
                             *ranges['resonator_n_per_m']))}
        low_load, ball_load, roller_load = ranges['load_n']
        cases.append({'name': name, 'length_deg': frac * phi_deg,
                      'rpm': float(rng.uniform(*ranges['rpm'])),
                      'load_n': log_uniform(low_load, ball_load if name == '6205'
                                            else roller_load),
                      'snr_db': float(rng.uniform(*ranges['snr_db'])),
                      'depth_m': float(rng.uniform(*ranges['depth_mm'])) * 1e-3,
                      'slip': float(rng.uniform(*ranges['slip'])),
                      'centre_rad': math.radians(float(rng.uniform(-ranges['centre_deg'],
                                                                   ranges['centre_deg'])))
                      if k % 5 == 0 else 0.0, 'structure': structure})
    return cases


def _unseen_grid(quick):
    """Random structures, a quarter on the nu209 (seed 7)."""
    return _random_cases(7, 8 if quick else 32, UNSEEN_RANGES, lambda k: k % 4 == 3,
                         lambda k: k % 2 == 1)


def _wide_grid(quick):
    """
    Random cases over wider structures than ``_unseen_grid`` (seed 1515, half on the nu209).

    Heavier shafts (to 3 kg) on softer or heavier pedestals (2e7-5e8 N/m, 2-20 kg), 0.2-1.2 mm
    deep spalls, 8-28 dB, 400-3600 rpm, up to 10 kN on the roller: where a pedestal mode near
    the shaft mode compresses (or mode coupling amplifies) the frequency shift beyond what the
    decision assumes, so its wrong count is the honest one.
    """
    return _random_cases(1515, 8 if quick else 32, WIDE_RANGES, lambda k: k % 2 == 1,
                         lambda k: (k // 2) % 2 == 1)


def _simulate(name, length_deg, rpm, load_n, snr_db, seed, depth_m=0.5e-3, slip=0.01,
              centre_rad=0.0, structure=None):
    from bearing_health.dynamics import simulate, SimulationParams
    bearing = preset(name)
    defect = OuterRaceDefect(length_m=math.radians(length_deg) * bearing.outer_race_radius_m,
                             depth_m=depth_m, centre_angle_rad=centre_rad)
    params = SimulationParams(bearing=bearing, defect=defect, shaft_rpm=rpm,
                              radial_load_n=load_n, slip_fraction=slip, snr_db=snr_db,
                              seed=seed, **(structure or {}))
    bpfo = fault_frequencies(bearing, rpm / 60.0).bpfo_hz
    return bearing, simulate(params, max(0.3, 45.0 / bpfo))


def _gap_rad(bearing, rpm, truth):
    entries = np.sort(truth['entry_times_s'])
    exits = np.sort(truth['exit_times_s'])
    j = np.searchsorted(exits, entries)
    ok = j < exits.size
    gaps = exits[j[ok]] - entries[ok]
    return float(np.median(gaps)) * cage_speed_rad_s(bearing, rpm / 60.0)


def _summary(label, rows):
    total = len(rows)
    decided = [r for r in rows if r['decision'] is not None]
    correct = sum(r['decision'] == r['long'] for r in decided)
    if not total:
        return
    acc_decided = 100.0 * correct / len(decided) if decided else float('nan')
    print(f'  {label:<34} correct {correct:3d}/{total:<3d} = {100.0 * correct / total:5.1f} % '
          f'| decided {len(decided):3d} ({100.0 * len(decided) / total:5.1f} %), of which '
          f'{acc_decided:5.1f} % correct; wrong {len(decided) - correct} '
          f'(target >= 95 % correct, none wrong)')


def _sources(rows):
    counts = {}
    for r in rows:
        counts[r['source']] = counts.get(r['source'], 0) + 1
    return ', '.join(f'{k} {v}' for k, v in sorted(counts.items(), key=lambda kv: -kv[1]))


def _separation(rows):
    _ratio_separation(rows, 'all cases')
    # Linear prediction decides from AliasingOptions.min_cycles periods per window.
    limit = AliasingOptions().min_cycles
    resolved = [r for r in rows if r['cycles'] >= limit]
    _ratio_separation(resolved, f'windows >= {limit:g} mode periods')
    _ratio_separation(rows, 'fixed-mode fit, all cases', key='free_ratio')
    short = [r for r in rows if r['cycles'] < limit]
    _ratio_separation(short, f'fixed-mode fit, windows < {limit:g} periods', key='free_ratio')
    fires_long = [r['burst'] >= r['burst_thr'] for r in rows if r['long']]
    burst_short = [r['burst'] for r in rows if not r['long'] and np.isfinite(r['burst'])]
    if fires_long:
        print(f'    rest-window burst: fires in {100.0 * np.mean(fires_long):.0f} % of the longer '
              f'cases; largest value in shorter cases {max(burst_short, default=math.nan):.2f} '
              f'(threshold >= {min(r["burst_thr"] for r in rows):.2f})')


def _ratio_separation(rows, label, key='ratio'):
    def stats(values):
        v = np.array([x for x in values if np.isfinite(x)])
        return (float(np.mean(v)), float(np.std(v)), v.size) if v.size else (math.nan,) * 3
    short = stats(math.log(r[key]) for r in rows if not r['long'])
    long_ = stats(math.log(r[key]) for r in rows if r['long'])
    pred_s = stats(math.log(r['pred_short']) for r in rows)
    pred_l = stats(math.log(r['pred_long']) for r in rows)
    pooled = math.sqrt(0.5 * (short[1] ** 2 + long_[1] ** 2))
    d_prime = abs(short[0] - long_[0]) / pooled if pooled > 0 else math.nan
    print(f'    frequency ratio f_gap/f_rest ({label}): shorter {math.exp(short[0]):.3f} '
          f'(log sd {short[1]:.3f}, n={short[2]}), longer {math.exp(long_[0]):.3f} '
          f'(log sd {long_[1]:.3f}, n={long_[2]}); d-prime = {d_prime:.1f}; predicted '
          f'{math.exp(pred_s[0]):.3f} / {math.exp(pred_l[0]):.3f}')


def _row(bearing, length_deg, decision):
    ev = decision.evidence
    return {'long': length_deg > math.degrees(bearing.element_spacing_rad),
            'decision': decision.beyond_one_spacing,
            'ratio': ev.get('freq_ratio_measured', math.nan),
            'pred_short': ev.get('freq_ratio_short', math.nan),
            'pred_long': ev.get('freq_ratio_long', math.nan),
            'burst': ev.get('rest_burst_ratio', math.nan),
            'burst_thr': ev.get('rest_burst_threshold', math.inf),
            'cycles': min(ev.get('gap_window_cycles', 0.0), ev.get('rest_window_cycles', 0.0)),
            'free_ratio': ev.get('short_window_ratio_measured', math.nan),
            'source': ev.get('decided_by', 'undetermined') if decision.beyond_one_spacing
            is not None else 'undetermined'}


def _label(name, key):
    return f'{name}, ' + ('event times given' if key == 'events' else 'own synchronisation')


def _decide(bearing, rec, rpm, load_n, events):
    gap = _gap_rad(bearing, rpm, rec.truth)
    kwargs = ({'exit_times_s': rec.truth['exit_times_s'],
               'entry_times_s': rec.truth['entry_times_s']} if events else {})
    started, cpu = time.perf_counter(), time.process_time()
    decision = decide_aliasing(rec.signal, rec.fs_hz, bearing, rpm / 60.0, load_n, gap,
                               **kwargs)
    return decision, (time.perf_counter() - started, time.process_time() - cpu)


def run(args):
    """Print aliasing-decision accuracy and per-feature separation over a simulated grid."""
    quick = getattr(args, 'quick', False)
    grid = _grid(quick)
    unseen = _unseen_grid(quick)
    wide = _wide_grid(quick)
    by_bearing = {}
    unseen_rows = {}
    wide_rows = {}
    times = []
    print(f'aliasing decision: {len(grid)} simulated cases (0.5 mm deep spalls, 1 % slip), '
          f'|L/phi - 1| > 0.1, plus {len(unseen)} on unseen structures and {len(wide)} on '
          f'wider ones')
    with Progress(len(grid) + len(unseen) + len(wide), 'aliasing grid',
                  getattr(args, 'quiet', False)) as progress:
        for seed, (name, length_deg, rpm, load_n, snr_db) in enumerate(grid):
            bearing, rec = _simulate(name, length_deg, rpm, load_n, snr_db, seed + 1)
            assert abs(length_deg / math.degrees(bearing.element_spacing_rad) - 1.0) > 0.1
            for key, events in (('events', True), ('own', False)):
                decision, seconds = _decide(bearing, rec, rpm, load_n, events)
                times.append(seconds)
                by_bearing.setdefault((name, key), []).append(_row(bearing, length_deg,
                                                                   decision))
            progress.update(1)
        for cases, rows, base in ((unseen, unseen_rows, 9000), (wide, wide_rows, 9500)):
            for k, case in enumerate(cases):
                bearing, rec = _simulate(case['name'], case['length_deg'], case['rpm'],
                                         case['load_n'], case['snr_db'], base + k,
                                         depth_m=case['depth_m'], slip=case['slip'],
                                         centre_rad=case['centre_rad'],
                                         structure=case['structure'])
                if not 0.0 < _gap_rad(bearing, case['rpm'], rec.truth) < \
                        bearing.element_spacing_rad:
                    progress.update(1)
                    continue  # the entry-exit gap itself reaches one spacing: no decision
                for key, events in (('events', True), ('own', False)):
                    decision, seconds = _decide(bearing, rec, case['rpm'], case['load_n'],
                                                events)
                    times.append(seconds)
                    rows.setdefault((case['name'], key), []).append(
                        _row(bearing, case['length_deg'], decision))
                progress.update(1)
    print('decision accuracy (undetermined counts as not correct):')
    for (name, key), group in sorted(by_bearing.items()):
        _summary(_label(name, key), group)
    print('  unseen structures (random masses, stiffness, measurement point, depth, slip, '
          'noise, centre):')
    for (name, key), group in sorted(unseen_rows.items()):
        _summary(_label(name, key), group)
    print('  wider structures (heavier shafts, softer pedestals, 0.2-1.2 mm, 8-28 dB, '
          '400-3600 rpm):')
    for (name, key), group in sorted(wide_rows.items()):
        _summary(_label(name, key), group)
    for (name, key), group in sorted(by_bearing.items()):
        if key == 'events':
            print(f'  decided by ({name}, event times given): {_sources(group)}')
    for name in sorted({n for n, _ in by_bearing}):
        print(f'  feature separation, {name} (event times given):')
        _separation(by_bearing[(name, 'events')])
    # The first call loads the compiled kernels; wall time also counts what else runs on
    # the machine, CPU time of this process does not.
    wall, cpu = np.array(times[1:]).T
    print(f'decision time: {1e3 * float(np.mean(wall)):.1f} ms per call (mean wall), '
          f'{1e3 * float(np.median(wall)):.1f} ms (median); CPU {1e3 * float(np.mean(cpu)):.1f} '
          f'ms (mean), {1e3 * float(np.median(cpu)):.1f} ms (median); {len(times)} calls')
    return 0
