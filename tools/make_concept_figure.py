#!/usr/bin/env python3
"""
Draw the README concept figure: entry/exit events of one pass, and one-spacing aliasing.

Usage::

    .venv/bin/python tools/make_concept_figure.py docs/entry_exit_concept.png

(a) One element pass over a 2 mm x 0.3 mm outer-race spall on the simulated 6205 (1800 rpm,
2 kN, no slip): the struck element's outer contact force with the entry (de-stress onset) and
exit (first exit-corner contact) events from the simulator truth, and the resonator
acceleration beneath it, raw and low-passed (physics.md A3, B).
(b) One-spacing aliasing (physics.md D4, D5): edge-crossing event trains of a 10 deg and a
50 deg spall (element spacing 40 deg) have the same entry -> next-exit gap, while the
quasi-static k_yy over the cage angle (``stiffness_sweep``, 1 kN) differs in level.
"""

import math
import sys

from bearing_health.bearing import cage_speed_rad_s, preset
from bearing_health.defect import LOAD_ZONE_ANGLE_RAD, OuterRaceDefect
from bearing_health.dynamics import simulate, SimulationParams
from bearing_health.plotting import DEFECT_COLOUR, save_png, shade_span
from bearing_health.quasistatic import stiffness_sweep
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
import numpy as np
from scipy import signal as sps

ENTRY_COLOUR = 'tab:blue'
EXIT_COLOUR = 'tab:red'
RPM = 1800.0
PASS_LOAD_N = 2000.0
ALIAS_LOAD_N = 1000.0
ALIAS_DEPTH_M = 1e-3
LOWPASS_HZ = 2500.0
HIGHPASS_HZ = 8000.0
FS_HZ = 204800.0


def simulate_pass(bearing):
    """
    Simulate the 2 mm x 0.3 mm spall at 1800 rpm, 2 kN and cut out one element pass.

    Returns
    -------
    dict
        ``t_ms`` (time from the entry event), ``force_n`` (struck element's outer contact
        force), ``acc``, ``acc_low``, ``acc_high`` (resonator acceleration: raw, low-passed,
        high-passed, m/s^2),
        ``exit_ms``, ``destress_ms``, ``entry_deg``, ``exit_deg`` (cage angle of the element
        from the load-zone centre at the events), ``defect_deg`` (spall angle), ``omega_c``.

    """
    defect = OuterRaceDefect.from_mm(2.0, 0.3)
    params = SimulationParams(bearing=bearing, defect=defect, shaft_rpm=RPM,
                              radial_load_n=PASS_LOAD_N, slip_fraction=0.0, fs_hz=FS_HZ,
                              record_element_forces=True, seed=0)
    rec = simulate(params, 0.045)
    truth = rec.truth
    k = 2                                     # a pass well after the start-up
    element = int(truth['element_index'][k])
    t_entry = truth['entry_times_s'][k]
    t = rec.start_time_s + np.arange(len(rec.signal)) / rec.fs_hz
    # Low-frequency part of the acceleration: the entry step (physics.md B).
    sos = sps.butter(4, LOWPASS_HZ, fs=rec.fs_hz, output='sos')
    acc_low = sps.sosfiltfilt(sos, rec.signal)
    # High-frequency band (the resonance the exit impact excites).
    sos = sps.butter(4, HIGHPASS_HZ, btype='highpass', fs=rec.fs_hz, output='sos')
    acc_high = sps.sosfiltfilt(sos, rec.signal)
    window = (t > t_entry - 0.6e-3) & (t < truth['exit_times_s'][k] + 1.5e-3)
    return {
        't_ms': (t[window] - t_entry) * 1e3,
        'force_n': truth['element_outer_force_n'][window, element],
        'acc': rec.signal[window],
        'acc_low': acc_low[window],
        'acc_high': acc_high[window],
        'exit_ms': (truth['exit_times_s'][k] - t_entry) * 1e3,
        'destress_ms': (truth['destress_times_s'][k] - t_entry) * 1e3,
        'entry_deg': math.degrees(truth['entry_angles_rad'][k] - LOAD_ZONE_ANGLE_RAD),
        'exit_deg': math.degrees(truth['exit_angles_rad'][k] - LOAD_ZONE_ANGLE_RAD),
        'defect_deg': math.degrees(defect.angle_rad(bearing)),
        'omega_c': cage_speed_rad_s(bearing, RPM / 60.0),
    }


def draw_pass(axes, data):
    """Draw panel (a): force, then the acceleration (raw / low band, high band) in ms."""
    force_ax, low_ax, high_ax = axes
    t = data['t_ms']
    half = 0.5 * data['defect_deg']
    ms_per_deg = 1e3 * math.radians(1.0) / data['omega_c']
    # Times at which the element centre is over the entry / exit edge.
    edge_ms = (0.0, (2.0 * half) * ms_per_deg)
    # The cage angle is measured from the entry edge, so the edge span starts at t = 0.
    force_ax.plot(t, data['force_n'], color='k', lw=1.4, label='struck element')
    for i, ax in enumerate(axes):
        ax.set_xlim(t[0], t[-1])
        shade_span(ax, edge_ms[0], edge_ms[1], label='centre over spall' if i == 0 else None)
        ax.axvline(0.0, color=ENTRY_COLOUR, lw=1.2, ls='--')
        ax.axvline(data['exit_ms'], color=EXIT_COLOUR, lw=1.2, ls='--')
        ax.grid(alpha=0.3)
    force_ax.set_ylabel('outer contact\nforce (N)')
    top = force_ax.get_ylim()[1]
    force_ax.set_ylim(-0.13 * top, 1.3 * top)
    y_text = 1.14 * top
    force_ax.text(0.0, y_text, 'entry \n(de-stress onset) ', color=ENTRY_COLOUR, ha='right',
                  va='center', fontsize=9)
    force_ax.text(data['exit_ms'], y_text, ' exit\n (impact)', color=EXIT_COLOUR, ha='left',
                  va='center', fontsize=9)
    # Entry-exit extent vs the spall angle.
    d_theta = data['exit_deg'] - data['entry_deg']
    y_arrow = 0.30 * top
    force_ax.annotate('', xy=(data['exit_ms'], y_arrow), xytext=(0.0, y_arrow),
                      arrowprops={'arrowstyle': '<->', 'color': 'k', 'lw': 1.0})
    force_ax.text(data['exit_ms'] - 0.02, y_arrow + 0.03 * top,
                  f'entry-exit\n{d_theta:.2f} deg', ha='right', va='bottom', fontsize=9)
    y_arrow2 = 0.12 * top
    force_ax.annotate('', xy=(edge_ms[1], y_arrow2), xytext=(0.0, y_arrow2),
                      arrowprops={'arrowstyle': '<->', 'color': DEFECT_COLOUR, 'lw': 1.0})
    early = data['defect_deg'] - d_theta
    force_ax.text(edge_ms[1], y_arrow2, f'  spall {data["defect_deg"]:.2f} deg '
                  f'(ratio {d_theta / data["defect_deg"]:.2f});\n  strike {early:.2f} deg '
                  'before the\n  centre reaches the exit edge', color=DEFECT_COLOUR,
                  ha='left', va='center', fontsize=9)
    y_arrow3 = -0.07 * top
    force_ax.annotate('', xy=(edge_ms[1], y_arrow3), xytext=(data['exit_ms'], y_arrow3),
                      arrowprops={'arrowstyle': '<->', 'color': EXIT_COLOUR, 'lw': 1.0})
    force_ax.legend(loc='upper right', fontsize=8, framealpha=0.9)
    # Secondary axis: cage angle of the struck element from the load-zone centre.
    entry = data['entry_deg']
    angle = force_ax.secondary_xaxis(
        'top', functions=(lambda ms: entry + ms / ms_per_deg,
                          lambda deg: (deg - entry) * ms_per_deg))
    angle.set_xlabel('cage angle of the struck element from the load-zone centre (deg)')
    low_ax.plot(t, data['acc'], color='0.6', lw=0.7, label='raw')
    low_ax.plot(t, data['acc_low'], color='tab:green', lw=1.4,
                label=f'< {LOWPASS_HZ / 1e3:.1f} kHz')
    low_ax.set_ylabel('acceleration\n(m/s$^2$)')
    low_ax.legend(loc='lower left', fontsize=8, framealpha=0.9)
    low_ax.text(0.99, 0.95, 'entry: low-frequency step, no burst', transform=low_ax.transAxes,
                ha='right', va='top', fontsize=9,
                bbox={'fc': 'white', 'ec': 'none', 'alpha': 0.85})
    high_ax.plot(t, data['acc_high'], color='tab:purple', lw=0.8)
    peak = float(np.max(np.abs(data['acc_high'])))
    high_ax.set_ylim(-1.15 * peak, 1.75 * peak)
    high_ax.set_ylabel(f'acceleration\n> {HIGHPASS_HZ / 1e3:.0f} kHz (m/s$^2$)')
    high_ax.text(0.99, 0.95, 'exit: high-frequency burst (15 kHz resonance)',
                 transform=high_ax.transAxes, ha='right', va='top', fontsize=9,
                 bbox={'fc': 'white', 'ec': 'none', 'alpha': 0.85})
    high_ax.set_xlabel('time from the entry event (ms)')


def _sci(value):
    """Format ``value`` as e.g. ``6.40e7``."""
    exponent = int(math.floor(math.log10(abs(value))))
    return f'{value / 10.0 ** exponent:.2f}e{exponent}'


def edge_events(defect_deg, spacing_deg, passes):
    """
    Return edge-crossing entry and exit cage rotations (deg) from the first entry.

    Element k enters at ``k * spacing`` and leaves at ``k * spacing + defect`` (physics.md D5);
    only the events inside the first ``passes`` spacings (from the first entry) are kept,
    including exits of elements that entered before the window.
    """
    end = passes * spacing_deg
    starts = np.arange(-math.ceil(defect_deg / spacing_deg) - 1, passes + 1) * spacing_deg
    entries = starts[(starts >= 0.0) & (starts < end)]
    exits = starts + defect_deg
    exits = exits[(exits >= 0.0) & (exits < end)]
    return entries, exits


def draw_aliasing(events_ax, k_ax, bearing):
    """Draw panel (b): event trains over 3 passes and k_yy over the same cage rotation."""
    spacing = bearing.element_spacing_deg
    passes = 3
    end = passes * spacing
    colours = {10.0: 'tab:purple', 50.0: 'tab:orange'}
    rows = {10.0: 1.0, 50.0: 0.0}
    for length_deg, row in rows.items():
        entries, exits = edge_events(length_deg, spacing, passes)
        events_ax.vlines(entries, row - 0.32, row + 0.32, color=ENTRY_COLOUR, lw=2.2)
        events_ax.vlines(exits, row - 0.32, row + 0.32, color=EXIT_COLOUR, lw=2.2)
        for e in entries:
            nxt = exits[exits > e]
            if len(nxt):
                events_ax.annotate('', xy=(nxt[0], row + 0.38), xytext=(e, row + 0.38),
                                   arrowprops={'arrowstyle': '<->', 'lw': 0.8})
                events_ax.text(0.5 * (e + nxt[0]), row + 0.42, f'{nxt[0] - e:.0f}',
                               ha='center', va='bottom', fontsize=8)
    events_ax.text(0.5 * end, -0.5, 'each 50 deg exit belongs to the ball that entered one '
                   'spacing earlier', ha='center', va='center', fontsize=8, color='0.3')
    events_ax.set_yticks(list(rows.values()))
    events_ax.set_yticklabels([f'{length:.0f} deg spall' for length in rows])
    events_ax.set_ylim(-0.7, 1.85)
    events_ax.set_xlim(-4.0, end)
    events_ax.plot([], [], color=ENTRY_COLOUR, lw=2.2, label='entry')
    events_ax.plot([], [], color=EXIT_COLOUR, lw=2.2, label='exit')
    events_ax.legend(loc='upper right', ncol=2, fontsize=8, framealpha=0.9)
    events_ax.set_title('edge-crossing events over 3 ball passes (gap in deg)', fontsize=10)
    events_ax.grid(axis='x', alpha=0.3)
    for length_deg, colour in colours.items():
        length_m = math.radians(length_deg) * bearing.outer_race_radius_m
        defect = OuterRaceDefect(length_m=length_m, depth_m=ALIAS_DEPTH_M)
        sweep = stiffness_sweep(bearing, ALIAS_LOAD_N, defect, cage_steps=180,
                                span_rad=bearing.element_spacing_rad)
        # Cage angle of element 0 from the load-zone centre; shift so that 0 = an entry
        # (an element centre on the entry edge, at -L/2) and repeat over the passes.
        angles = np.degrees(sweep.cage_angles_rad)
        k_yy = sweep.k_yy_n_per_m
        rel = np.mod(angles + 0.5 * length_deg, spacing)
        order = np.argsort(rel)
        rel, k_yy = rel[order], k_yy[order]
        x = np.concatenate([rel + p * spacing for p in range(passes)])
        y = np.tile(k_yy, passes)
        mean = float(np.mean(sweep.k_yy_n_per_m))
        k_ax.plot(x, y / 1e8, color=colour, lw=1.5, label=f'{length_deg:.0f} deg spall: '
                  f'mean {_sci(mean)} N/m')
        k_ax.axhline(mean / 1e8, color=colour, lw=1.0, ls='--')
    for p in range(passes + 1):
        k_ax.axvline(p * spacing, color='0.45', ls=':', lw=1.0)
    k_ax.set_xlim(-4.0, end)
    k_ax.set_ylabel('quasi-static $k_{yy}$\n($10^8$ N/m)')
    k_ax.set_xlabel(f'cage rotation from a ball entry (deg; element spacing {spacing:.0f} deg)')
    k_ax.set_ylim(0.25, 1.32)
    k_ax.legend(loc='upper center', ncol=2, fontsize=8, framealpha=0.9)
    k_ax.set_title(f'same timing, different stiffness level ({ALIAS_LOAD_N / 1e3:.0f} kN, '
                   f'{ALIAS_DEPTH_M * 1e3:.0f} mm deep; dashed: means)', fontsize=10)
    k_ax.grid(alpha=0.3)


def build_figure():
    """Return the two-panel concept figure (Agg canvas)."""
    bearing = preset('6205')
    fig = Figure(figsize=(13.0, 7.2), layout='constrained')
    FigureCanvasAgg(fig)
    left, right = fig.subfigures(1, 2, width_ratios=[1.1, 1.0], wspace=0.04)
    axes_a = left.subplots(3, 1, sharex=True, height_ratios=[1.4, 1.0, 1.0])
    left.suptitle('(a) one ball pass: 6205, 2 mm x 0.3 mm outer-race spall, 1800 rpm, 2 kN',
                  fontsize=11)
    draw_pass(axes_a, simulate_pass(bearing))
    events_ax, k_ax = right.subplots(2, 1, sharex=True, height_ratios=[1.0, 1.6])
    right.suptitle('(b) one-spacing aliasing: 10 deg vs 50 deg spall (6205)', fontsize=11)
    draw_aliasing(events_ax, k_ax, bearing)
    return fig


def main(argv=None):
    """Write the figure to the path given on the command line; return the exit code."""
    argv = sys.argv[1:] if argv is None else argv
    if len(argv) != 1:
        print('usage: make_concept_figure.py OUTPUT.png', file=sys.stderr)
        return 2
    path = save_png(build_figure(), argv[0])
    print(path)
    return 0


if __name__ == '__main__':
    sys.exit(main())
