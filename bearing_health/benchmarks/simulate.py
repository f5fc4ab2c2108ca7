"""
`bearing-health bench simulate`: speed and accuracy of the dynamic simulator (issue 4).

Prints, for the 6205 default (2 mm x 0.3 mm spall, 1800 rpm, 2 kN, 1 % slip, 51.2 kHz output),
in one run after JIT warm-up, on one core:

* the real-time factor (simulated seconds per wall second, and per CPU second of this process:
  the CPU figure is the one to read on a shared machine), best (and median) of three runs;
* the RMS error of the output against a fine-step reference run of the full model (every
  element integrated, steps 1/8 of the automatic ones);
* the speed ratio against scipy ``solve_ivp`` (RK45) on the full model, same window;
* the start time of a second process with the cached JIT (and Python's bytecode cache);
* the ground-truth entry-exit angle against defect length, load and speed.
"""

import math
import os
import subprocess
import sys
import tempfile
import time

from bearing_health.bearing import preset
from bearing_health.defect import OuterRaceDefect
from bearing_health.dynamics import model as mdl
from bearing_health.dynamics import simulate, SimulationParams, Simulator
import numpy as np

START_SCRIPT = ('import time; t = time.perf_counter(); '
                'from bearing_health.dynamics import SimulationParams, simulate; '
                'simulate(SimulationParams(), 0.005); '
                'print(time.perf_counter() - t)')


def _timed(function, *args):
    wall, cpu = time.perf_counter(), time.process_time()
    result = function(*args)
    return result, time.perf_counter() - wall, time.process_time() - cpu


def _rtf(params, duration_s, repeats):
    """Return (best wall RTF, best CPU RTF, median CPU RTF) over ``repeats`` runs."""
    walls, cpus = [], []
    for _ in range(repeats):
        _, wall, cpu = _timed(simulate, params, duration_s)
        walls.append(duration_s / wall)
        cpus.append(duration_s / cpu)
    return max(walls), max(cpus), float(np.median(cpus))


def _rms_error(signal, reference):
    return float(np.sqrt(np.mean((signal - reference) ** 2)) / np.sqrt(np.mean(reference ** 2)))


def _reference(params, duration_s, fraction=8):
    auto = Simulator(params).step_info
    fine = params.with_changes(quasi_static_elements=False,
                               macro_step_s=auto.macro_step_s / fraction,
                               element_step_s=auto.element_step_s / fraction)
    return simulate(fine, duration_s).signal


def _solve_ivp_signal(params, duration_s):
    """Run the full model through scipy solve_ivp (RK45); return (signal, wall s, cpu s)."""
    from scipy.integrate import solve_ivp
    sim2 = Simulator(params.with_changes(quasi_static_elements=False))
    n = int(round(duration_s * params.fs_hz))
    jitter, _ = sim2._jitter_table(sim2.cfg[mdl.OMEGA_C] * duration_s + 1.0)
    # Element start: the same static equilibrium as the fixed-step run.
    y0 = np.concatenate([sim2.y, np.zeros(2 * sim2._z)])
    for j in range(sim2._z):
        theta = sim2.elf[j, mdl.THETA]
        uj, _, _ = mdl.element_equilibrium(theta, math.cos(theta), math.sin(theta),
                                           sim2.y[mdl.XS], sim2.y[mdl.YS], sim2.y[mdl.XP],
                                           sim2.y[mdl.YP], sim2.cfg, *sim2._profile)
        y0[mdl.N_RING + j] = uj
    args = (sim2.cfg, *sim2._profile, np.ascontiguousarray(sim2.elf[:, mdl.OFF]),
            np.ascontiguousarray(sim2.eli[:, mdl.K0]), jitter, 0.0)
    times = np.arange(n) / params.fs_hz
    scale = np.concatenate([np.full(5, 1e-9), np.full(5, 1e-6), np.full(sim2._z, 1e-9),
                            np.full(sim2._z, 1e-6)])
    mdl.full_rhs(0.0, y0, *args)

    def rhs(t, state):
        return mdl.full_rhs(t, state, *args)

    wall, cpu = time.perf_counter(), time.process_time()
    result = solve_ivp(rhs, (0.0, times[-1]), y0, method='RK45', t_eval=times, rtol=1e-6,
                       atol=scale * 1e-3)
    wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
    meas = ('resonator', 'pedestal', 'pedestal_x').index(params.measurement_point)
    column = (mdl.N_RING - 1, mdl.N_RING - 2, mdl.N_RING - 3)[meas]
    signal = np.array([rhs(t, result.y[:, i])[column] for i, t in enumerate(result.t)])
    return signal, wall, cpu, result.nfev


def _angle_ratio(params, duration_s):
    recording = simulate(params, duration_s)
    truth = recording.truth
    ok = np.isfinite(truth['exit_times_s'])
    span = np.unwrap(truth['exit_angles_rad'][ok]) - np.unwrap(truth['entry_angles_rad'][ok])
    span = (span + math.pi) % (2 * math.pi) - math.pi
    return float(np.median(span) / params.defect.angle_rad(params.bearing)), int(ok.sum())


def run(args):
    """Print the simulator figures."""
    quick = getattr(args, 'quick', False)
    params = SimulationParams()
    duration = 0.25 if quick else 1.0
    print(f'model: {params.bearing.name}, defect 2 mm x 0.3 mm, {params.shaft_rpm:g} rpm, '
          f'{params.radial_load_n:g} N, slip {params.slip_fraction:g}, fs {params.fs_hz:g} Hz')
    simulate(params, 0.01)  # JIT warm-up
    info = Simulator(params).step_info
    print(f'steps: macro {info.macro_step_s * 1e6:.3f} us ({info.macro_steps_per_sample}/sample,'
          f' highest structural mode {info.highest_structural_hz / 1e3:.1f} kHz), element '
          f'{info.element_step_s * 1e6:.3f} us ({info.element_substeps} sub-steps, element '
          f'radial mode {info.element_mode_hz / 1e3:.1f} kHz)')
    repeats = 3
    wall, cpu, cpu_median = _rtf(params, duration, repeats)
    print(f'real-time factor: {wall:.2f} (wall), {cpu:.2f} (CPU; median {cpu_median:.2f}) over '
          f'{duration:g} s simulated, best of {repeats}')
    healthy = params.with_changes(defect=None)
    wall_h, cpu_h, cpu_h_median = _rtf(healthy, duration, repeats)
    print(f'real-time factor, healthy bearing: {wall_h:.2f} (wall), {cpu_h:.2f} (CPU; median '
          f'{cpu_h_median:.2f})')
    window = 0.1 if quick else 0.25
    fast = simulate(params, window).signal
    reference = _reference(params, window)
    print(f'RMS error vs fine-step full-model reference ({window:g} s): '
          f'{100 * _rms_error(fast, reference):.3f} %')
    full = simulate(params.with_changes(quasi_static_elements=False), window).signal
    print(f'  of which the quasi-static far elements: {100 * _rms_error(fast, full):.3f} % '
          f'(full model at the automatic steps vs the fast model)')
    ivp_window = 0.005 if quick else 0.02
    ivp, ivp_wall, ivp_cpu, nfev = _solve_ivp_signal(params, ivp_window)
    _, wall_f, cpu_f = _timed(simulate, params, ivp_window)
    _, wall_full, cpu_full = _timed(simulate, params.with_changes(quasi_static_elements=False),
                                    ivp_window)
    ref_ivp = simulate(params.with_changes(quasi_static_elements=False), ivp_window).signal
    print(f'solve_ivp RK45 (full model, numba right-hand side, rtol 1e-6) over {ivp_window:g} s:'
          f' {ivp_cpu:.2f} s CPU, {nfev} evaluations; speed ratio {ivp_cpu / cpu_f:.0f}x '
          f'(fast model), {ivp_cpu / cpu_full:.0f}x (full model, same fixed-step integrator); '
          f'RMS difference solve_ivp vs full fixed-step {100 * _rms_error(ref_ivp, ivp):.2f} %')
    start, inside, floor = _second_process_start(bytecode_cache=True)
    print(f'second-process start with cached JIT (import + 5 ms simulation): {inside:.2f} s '
          f'in-process, {start:.2f} s including the interpreter; numba alone (import + first '
          f'call of one cached function): {floor:.2f} s in-process')
    if os.environ.get('PYTHONDONTWRITEBYTECODE'):
        start, inside, floor = _second_process_start(bytecode_cache=False)
        print(f'  as launched here (PYTHONDONTWRITEBYTECODE set: every module recompiled from '
              f'source): {inside:.2f} s in-process, {start:.2f} s with the interpreter, numba '
              f'alone {floor:.2f} s')
    if quick:
        return 0
    print('entry-exit angle / defect angle (median over passes, 0.3 mm deep, 1 s each):')
    bearing = preset('6205')
    print('  length_mm  load_n   rpm   ratio  passes')
    for length in (1.0, 2.0, 3.0):
        for load in (1000.0, 2000.0, 4000.0):
            for rpm in (600.0, 1500.0, 3000.0):
                case = SimulationParams(bearing=bearing,
                                        defect=OuterRaceDefect.from_mm(length, 0.3),
                                        radial_load_n=load, shaft_rpm=rpm, slip_fraction=0.0)
                ratio, passes = _angle_ratio(case, 1.0 if rpm < 1000 else 0.5)
                print(f'  {length:9.1f} {load:7.0f} {rpm:5.0f}  {ratio:6.3f}  {passes:4d}')
    return 0


FLOOR_SCRIPT = ('import time; t = time.perf_counter(); import numba; '
                'from bearing_health.defect import _wrap; _wrap(1.0); '
                'print(time.perf_counter() - t)')


def _second_process_start(bytecode_cache=True):
    """
    Return (wall incl. interpreter, in-process, numba floor in-process), best of three.

    ``bytecode_cache`` runs the children as an installed package runs, with Python's bytecode
    cache (in a temporary PYTHONPYCACHEPREFIX, filled by a first untimed run, so that no .pyc
    lands in the source tree) even when this process has PYTHONDONTWRITEBYTECODE set.
    """
    env = dict(os.environ)
    with tempfile.TemporaryDirectory(prefix='bh_pycache_') as prefix:
        if bytecode_cache:
            env.pop('PYTHONDONTWRITEBYTECODE', None)
            env['PYTHONPYCACHEPREFIX'] = prefix
            for script in (START_SCRIPT, FLOOR_SCRIPT):
                subprocess.run([sys.executable, '-c', script], check=True, env=env,
                               capture_output=True, text=True)
        best, inside, floor = math.inf, math.inf, math.inf
        for _ in range(3):
            started = time.perf_counter()
            done = subprocess.run([sys.executable, '-c', START_SCRIPT], check=True, env=env,
                                  capture_output=True, text=True)
            best = min(best, time.perf_counter() - started)
            inside = min(inside, float(done.stdout.split()[-1]))
            done = subprocess.run([sys.executable, '-c', FLOOR_SCRIPT], check=True, env=env,
                                  capture_output=True, text=True)
            floor = min(floor, float(done.stdout.split()[-1]))
    return best, inside, floor
