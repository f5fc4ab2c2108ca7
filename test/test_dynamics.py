"""Dynamic multi-body simulator (issue 4): equilibrium, spectra, events, trends, numerics."""

from dataclasses import replace
import math

from bearing_health.bearing import fault_frequencies, preset
from bearing_health.cli import main
from bearing_health.defect import OuterRaceDefect
from bearing_health.dynamics import simulate, SimulationParams, Simulator
from bearing_health.errors import ParameterError, SimulationError
from bearing_health.quasistatic import solve_equilibrium
from bearing_health.recording import load_npz_recording
import numpy as np
import pytest
from scipy import signal as sps

BAND_HZ = (10e3, 20e3)  # around the SR resonance (15 kHz)


def _band(x, fs, low, high):
    sos = sps.butter(4, [low, high], btype='bandpass', fs=fs, output='sos')
    return sps.sosfiltfilt(sos, x)


def _low(x, fs, high):
    sos = sps.butter(4, high, btype='lowpass', fs=fs, output='sos')
    return sps.sosfiltfilt(sos, x)


def _squared_envelope_spectrum(x, fs, pad=32):
    """Return (frequencies, magnitude) of the squared envelope of the resonance band."""
    env = np.abs(sps.hilbert(_band(x, fs, *BAND_HZ))) ** 2
    env = (env - env.mean()) * np.hanning(len(env))
    spectrum = np.abs(np.fft.rfft(env, pad * len(env)))
    return np.fft.rfftfreq(pad * len(env), 1.0 / fs), spectrum


def _largest_peaks(freqs, spectrum, low, high, count):
    keep = (freqs >= low) & (freqs <= high)
    f, s = freqs[keep], spectrum[keep]
    peaks, _ = sps.find_peaks(s)
    best = peaks[np.argsort(s[peaks])[::-1][:count]]
    return f[best], s[best]


def _span_deg(truth):
    ok = np.isfinite(truth['exit_times_s'])
    span = truth['exit_angles_rad'][ok] - truth['entry_angles_rad'][ok]
    return np.degrees((span + math.pi) % (2 * math.pi) - math.pi)


# --- parameters ----------------------------------------------------------------------------
@pytest.mark.parametrize('field, value', [
    ('shaft_rpm', 0.0), ('radial_load_n', -1.0), ('slip_fraction', 0.5), ('fs_hz', 10.0),
    ('snr_db', float('nan')), ('seed', -1), ('measurement_point', 'nowhere'),
    ('pedestal_mass_kg', 0.0), ('element_step_s', 0.0), ('gravity', 'yes')])
def test_bad_parameters_name_the_field(field, value):
    with pytest.raises(ParameterError) as error:
        SimulationParams(**{field: value})
    assert error.value.field == field


def test_defect_longer_than_half_the_raceway_is_refused():
    with pytest.raises(ParameterError) as error:
        SimulationParams(defect=OuterRaceDefect.from_mm(80.0, 0.3))
    assert error.value.field == 'length_m'


# --- equilibrium -------------------------------------------------------------------------
def test_static_equilibrium_matches_quasistatic_solver():
    bearing = preset('6205')
    load = 2000.0
    params = SimulationParams(defect=None, slip_fraction=0.0, gravity=False, radial_load_n=load,
                              initial_cage_angle_rad=0.0, record_element_forces=True)
    sim = Simulator(params)
    ex, ey = sim.inner_ring_displacement_m
    reference = solve_equilibrium(bearing, load, cage_angle_rad=0.0)
    assert ey == pytest.approx(reference.inner_ring_y_m, rel=0.01)
    assert abs(ex) < 0.01 * abs(reference.inner_ring_y_m)
    # Let it run over one element spacing: the dynamic displacement follows the quasi-static
    # one at each cage angle (no start-up transient, no drift).
    spacing_s = 1.0 / fault_frequencies(bearing, params.shaft_hz).bpfo_hz
    recording = sim.next_chunk(int(spacing_s * params.fs_hz))
    cage = (2 * math.pi * fault_frequencies(bearing, params.shaft_hz).ftf_hz
            * np.arange(len(recording.signal)) / params.fs_hz)
    picks = np.linspace(0, len(cage) - 1, 6).astype(int)
    for index in picks:
        expected = solve_equilibrium(bearing, load, cage_angle_rad=cage[index]).inner_ring_y_m
        assert recording.truth['inner_ring_y_m'][index] == pytest.approx(expected, rel=0.01)


@pytest.mark.parametrize('clearance_um, load_n',
                         [(50.0, 10.0), (20.0, 1.0), (200.0, 50.0), (1000.0, 2000.0)])
def test_static_start_inside_a_clearance_matches_quasistatic_solver(clearance_um, load_n):
    # A large clearance under a light load: the shaft must travel through the clearance and
    # slide along one contact to the next (the static start had stopped there).
    bearing = replace(preset('6205'), radial_clearance_m=clearance_um * 1e-6)
    params = SimulationParams(bearing=bearing, defect=None, slip_fraction=0.0, gravity=False,
                              radial_load_n=load_n, initial_cage_angle_rad=0.0)
    ex, ey = Simulator(params).inner_ring_displacement_m
    reference = solve_equilibrium(bearing, load_n, cage_angle_rad=0.0)
    assert ey == pytest.approx(reference.inner_ring_y_m, rel=0.01)
    assert abs(ex - reference.inner_ring_x_m) < 0.01 * abs(reference.inner_ring_y_m)


@pytest.mark.parametrize('clearance_um, load_n, length_mm',
                         [(50.0, 10.0, None), (50.0, 10.0, 2.0), (0.0, 2000.0, 60.0),
                          (1000.0, 2000.0, 2.0)])
def test_static_start_has_no_start_up_transient(clearance_um, load_n, length_mm):
    bearing = replace(preset('6205'), radial_clearance_m=clearance_um * 1e-6)
    defect = None if length_mm is None else OuterRaceDefect.from_mm(length_mm, 0.3)
    params = SimulationParams(bearing=bearing, defect=defect, radial_load_n=load_n,
                              shaft_rpm=1200.0, slip_fraction=0.01, seed=1)
    signal = simulate(params, 0.1).signal
    head = int(0.01 * params.fs_hz)
    assert np.max(np.abs(signal[:head])) < 3.0 * np.max(np.abs(signal[head:]))


def test_total_element_load_balances_the_radial_load():
    params = SimulationParams(defect=None, gravity=False, record_element_forces=True)
    recording = Simulator(params).next_chunk(200)
    truth = recording.truth
    z = params.bearing.n_elements
    angles = -math.pi / 2 + params.bearing.element_spacing_rad * np.arange(z)
    # Element 0 is at the load-zone centre +- small slip: sum Q_j sin(theta_j) ~ -load.
    vertical = truth['element_inner_force_n'][0] @ np.sin(angles)
    assert vertical == pytest.approx(-params.radial_load_n, rel=0.02)


# --- spectra -------------------------------------------------------------------------------
@pytest.mark.parametrize('slip, tolerance', [(0.0, 0.001), (0.01, 0.01)])
def test_squared_envelope_peaks_at_bpfo_harmonics(slip, tolerance):
    params = SimulationParams(slip_fraction=slip, seed=3)
    recording = simulate(params, 0.5)
    bpfo = fault_frequencies(params.bearing, params.shaft_hz).bpfo_hz
    freqs, spectrum = _squared_envelope_spectrum(recording.signal, params.fs_hz)
    peaks, _ = _largest_peaks(freqs, spectrum, 0.5 * bpfo, 5.5 * bpfo, 3)
    for peak in peaks:
        k = max(1, round(peak / bpfo))
        assert peak == pytest.approx(k * bpfo, rel=tolerance)


def test_no_defect_gives_no_bpfo_line():
    params = SimulationParams(slip_fraction=0.0, seed=4)
    clean = simulate(params, 0.5)
    faulty = simulate(params.with_changes(snr_db=10.0), 0.5)
    noise = float(np.std(faulty.signal - clean.signal))
    healthy = simulate(params.with_changes(defect=None, noise_rms_m_s2=noise), 0.5)
    healthy_clean = simulate(params.with_changes(defect=None), 0.5)
    bpfo = fault_frequencies(params.bearing, params.shaft_hz).bpfo_hz
    lines, ratios = [], []
    for recording in (faulty, healthy, clean, healthy_clean):
        freqs, spectrum = _squared_envelope_spectrum(recording.signal, params.fs_hz)
        near = np.abs(freqs - bpfo) < 2.0
        floor = np.median(spectrum[(freqs > 0.3 * bpfo) & (freqs < 6 * bpfo)])
        lines.append(spectrum[near].max())
        ratios.append(lines[-1] / floor)
    # At the same noise level the defect stands out and the healthy bearing does not.
    assert ratios[0] > 8.0
    assert ratios[1] < 4.0
    # Without noise the healthy bearing's only BPFO content is the tiny varying-compliance
    # ripple: many orders of magnitude below the defect's line.
    assert lines[3] < 1e-6 * lines[2]


# --- entry / exit events ---------------------------------------------------------------
def test_exit_impact_dominates_the_resonance_band_and_entry_is_low_frequency():
    params = SimulationParams(slip_fraction=0.0, seed=5, radial_load_n=2000.0,
                              defect=OuterRaceDefect.from_mm(3.0, 0.3), shaft_rpm=1200.0)
    recording = simulate(params, 0.3)
    fs = params.fs_hz
    high = _band(recording.signal, fs, *BAND_HZ)
    low = _low(recording.signal, fs, 5000.0)
    truth = recording.truth
    ok = np.isfinite(truth['exit_times_s'])
    assert ok.sum() >= 10
    window = 0.3e-3
    for entry, exit_ in zip(truth['entry_times_s'][ok], truth['exit_times_s'][ok]):
        width = min(window, exit_ - entry - 0.05e-3)
        assert width > 0.1e-3
        a = int(entry * fs)
        b = int(exit_ * fs)
        n = int(width * fs)
        entry_high = np.sum(high[a:a + n] ** 2)
        exit_high = np.sum(high[b:b + n] ** 2)
        entry_low = np.sum(low[a:a + n] ** 2)
        assert exit_high >= 5.0 * entry_high
        assert entry_low > entry_high


def test_truth_events_are_ordered_and_inside_the_defect():
    params = SimulationParams(slip_fraction=0.01, seed=6)
    recording = simulate(params, 0.2)
    truth = recording.truth
    assert len(truth['entry_times_s']) >= 15
    half = 0.5 * params.defect.angle_rad(params.bearing)
    centre = -math.pi / 2 + params.defect.centre_angle_rad
    assert np.allclose(truth['entry_angles_rad'], centre - half)
    assert np.all(truth['exit_times_s'] > truth['entry_times_s'])
    assert np.all(truth['exit_angles_rad'] < centre + half)
    assert np.all(truth['peak_exit_force_n'] > 0.0)
    # The re-stress (exit-corner load back to half the entry load) follows the first contact
    # and completes well within the pass.
    restress = truth['restress_times_s']
    assert np.isfinite(restress).mean() > 0.9
    ok = np.isfinite(restress)
    assert np.all(restress[ok] >= truth['exit_times_s'][ok])
    assert np.all(restress[ok] - truth['exit_times_s'][ok] < 0.5 / params.shaft_hz)
    # One pass per element spacing in time: element indices cycle downwards.
    steps = np.diff(truth['element_index']) % params.bearing.n_elements
    assert np.all(steps == params.bearing.n_elements - 1)


def test_entry_exit_angle_grows_with_length_and_shrinks_with_load():
    def span(length_mm, load_n):
        params = SimulationParams(slip_fraction=0.0, radial_load_n=load_n,
                                  defect=OuterRaceDefect.from_mm(length_mm, 0.3))
        return float(np.median(_span_deg(simulate(params, 0.12).truth)))

    lengths = [span(length, 2000.0) for length in (1.0, 2.0, 3.0)]
    assert lengths[0] < lengths[1] < lengths[2]
    loads = [span(2.0, load) for load in (500.0, 2000.0, 6000.0)]
    assert loads[0] > loads[1] > loads[2]
    # The finite element strikes before its centre reaches the exit edge (physics.md F9).
    assert lengths[1] < math.degrees(OuterRaceDefect.from_mm(2.0, 0.3).angle_rad(
        preset('6205')))


def test_defect_longer_than_one_spacing_holds_two_elements_at_times():
    bearing = preset('6205')
    spacing_mm = bearing.element_spacing_rad * bearing.outer_race_radius_m * 1e3
    params = SimulationParams(slip_fraction=0.0, defect=OuterRaceDefect.from_mm(
        1.25 * spacing_mm, 0.3))
    truth = simulate(params, 0.1).truth
    entries, exits = truth['entry_times_s'], truth['exit_times_s']
    assert len(entries) >= 5
    # The next element enters before the previous one strikes the exit corner.
    assert np.any(entries[1:] < exits[:-1])
    short = simulate(params.with_changes(defect=OuterRaceDefect.from_mm(2.0, 0.3)), 0.1).truth
    assert not np.any(short['entry_times_s'][1:] < short['exit_times_s'][:-1])


def test_cylindrical_roller_bearing_runs():
    params = SimulationParams(bearing=preset('nu209'), radial_load_n=5000.0, shaft_rpm=1500.0)
    recording = simulate(params, 0.1)
    assert np.all(np.isfinite(recording.signal))
    assert len(recording.truth['entry_times_s']) >= 5
    assert np.all(_span_deg(recording.truth) > 0.0)


# --- numerics and streaming ---------------------------------------------------------------
def test_reproducible_for_a_seed_and_seed_matters():
    params = SimulationParams(slip_fraction=0.02, snr_db=20.0, seed=7)
    a = simulate(params, 0.05).signal
    b = simulate(params, 0.05).signal
    c = simulate(params.with_changes(seed=8), 0.05).signal
    assert np.array_equal(a, b)
    assert not np.allclose(a, c)


def test_chunks_continue_the_batch_run_exactly():
    params = SimulationParams(slip_fraction=0.01, seed=9)
    batch = simulate(params, 0.04)
    sim = Simulator(params)
    chunks = [sim.next_chunk(n) for n in (100, 1, 523, 1424)]
    assert chunks[2].start_time_s == pytest.approx(101 / params.fs_hz)
    streamed = np.concatenate([chunk.signal for chunk in chunks])
    assert np.allclose(streamed, batch.signal, rtol=0, atol=1e-9 * np.abs(batch.signal).max())
    entries = np.concatenate([chunk.truth['entry_times_s'] for chunk in chunks])
    assert np.allclose(np.sort(entries), batch.truth['entry_times_s'][:len(entries)])


def test_update_changes_speed_and_defect_live():
    params = SimulationParams(slip_fraction=0.0)
    sim = Simulator(params)
    first = sim.next_chunk(int(0.1 * params.fs_hz))
    sim.update(shaft_rpm=3600.0)
    second = sim.next_chunk(int(0.1 * params.fs_hz))
    gap1 = np.median(np.diff(first.truth['entry_times_s']))
    gap2 = np.median(np.diff(second.truth['entry_times_s']))
    assert gap1 / gap2 == pytest.approx(2.0, rel=0.01)
    assert second.shaft_hz == pytest.approx(60.0)
    sim.update(defect=None)
    healthy = sim.next_chunk(int(0.05 * params.fs_hz))
    assert len(healthy.truth['entry_times_s']) == 0
    assert np.all(np.isfinite(healthy.signal))


def test_step_comes_from_the_contact_frequency():
    light = Simulator(SimulationParams(radial_load_n=500.0)).step_info
    heavy = Simulator(SimulationParams(radial_load_n=8000.0)).step_info
    for info in (light, heavy):
        omega = 2 * math.pi * info.element_mode_hz
        assert omega * info.element_step_s <= 0.45 + 1e-9
        assert info.macro_step_s * info.macro_steps_per_sample == pytest.approx(1 / 51200)
    assert heavy.element_mode_hz > light.element_mode_hz
    assert heavy.element_step_s < light.element_step_s


def test_unstable_step_raises_naming_the_parameter():
    params = SimulationParams(element_step_s=2e-5, macro_step_s=2e-5)
    with pytest.raises(SimulationError, match='element_step_s'):
        simulate(params, 0.05)


def test_cli_writes_npz_with_metadata_and_truth(tmp_path):
    out = tmp_path / 'sim.npz'
    status = main(['simulate', '--bearing', '6205', '--rpm', '1800', '--load-n', '2000',
                   '--defect-length-mm', '2', '--defect-depth-mm', '0.3', '--duration-s', '0.05',
                   '--fs', '51200', '--seed', '1', '--out', str(out), '--quiet'])
    assert status == 0
    recording = load_npz_recording(out)
    assert recording.fs_hz == 51200.0
    assert recording.shaft_hz == pytest.approx(30.0)
    assert recording.load_n == 2000.0
    assert recording.bearing == preset('6205')
    assert recording.defect.length_m == pytest.approx(2e-3)
    assert len(recording.signal) == 2560
    assert len(recording.truth['entry_times_s']) == len(recording.truth['exit_times_s']) >= 4


def test_cli_rejects_bad_values_in_one_line(capsys):
    assert main(['simulate', '--out', 'x.npz', '--defect-length-mm', '90']) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and 'length_m' in err[0]


def test_model_outer_contact_is_the_lead_kernel():
    # The integrator's fast path (precomputed corners, angles by rotation) must be the same
    # contact as bearing_health.defect.outer_contact, to round-off, across the defect.
    from bearing_health.defect import defect_profile, outer_contact
    from bearing_health.dynamics import model as mdl

    params = SimulationParams(defect=OuterRaceDefect.from_mm(3.0, 0.3, entry_edge_angle_deg=40.0))
    sim = Simulator(params)
    profile = defect_profile(params.bearing, params.defect)
    geom, floor_theta, floor_depth = sim._profile
    cfg = sim.cfg
    rng = np.random.default_rng(2)
    touched = 0
    for _ in range(300):
        theta = cfg[mdl.CENTRE] + rng.uniform(cfg[mdl.KZ_LO], cfg[mdl.KZ_HI])
        u = rng.uniform(-5e-6, 60e-6)
        px, py = rng.uniform(-3e-6, 3e-6, 2)
        c, s = math.cos(theta), math.sin(theta)
        result = mdl.element_forces(theta, c, s, u, 0.0, 0.0, 0.0, 0.0, 0.0, px, py, 0.0, 0.0,
                                    cfg, geom, floor_theta, floor_depth)
        pen, n_r, n_t, theta_outer = result[4], result[2], result[3], result[6]
        rho = cfg[mdl.R_PITCH] + u - (px * c + py * s)
        expected = outer_contact(theta_outer, rho, cfg[mdl.R_EL], profile.params,
                                 profile.floor_theta, profile.floor_depth)
        assert pen == pytest.approx(expected[0], abs=1e-15)
        if expected[0] > 1e-12:
            touched += 1
            assert n_r == pytest.approx(expected[1], abs=1e-9)
            assert n_t == pytest.approx(expected[2], abs=1e-9)
    assert touched > 30
