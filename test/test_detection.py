"""Tests of bearing_health.detection: fault family decision in the squared-envelope spectrum."""

import math

from bearing_health import detection as det
from bearing_health import signal as sig
from bearing_health.bearing import fault_frequencies, preset
import numpy as np
import pytest

FS = 20000.0
SHAFT_HZ = 29.95


def _impulse_train(times_s, n, fs, carrier_hz=4000.0, decay_s=3e-4, amplitudes=None):
    t = np.arange(n) / fs
    out = np.zeros(n)
    for k, t0 in enumerate(times_s):
        i = int(t0 * fs)
        m = min(n - i, int(8 * decay_s * fs))
        if m <= 0:
            continue
        tau = t[:m]
        a = 1.0 if amplitudes is None else amplitudes[k]
        out[i:i + m] += a * np.exp(-tau / decay_s) * np.sin(2 * math.pi * carrier_hz * tau)
    return out


def _spectrum(x):
    w, _ = sig.whiten(x)
    env = sig.squared_envelope(w, FS, (2000.0, 6000.0))
    return sig.envelope_spectrum(env, FS, max_hz=1000.0)


@pytest.fixture(scope='module')
def bearing():
    return preset('6205')


def test_outer_race_comb_with_speed_error(bearing):
    ff = fault_frequencies(bearing, SHAFT_HZ)
    rng = np.random.default_rng(0)
    n = int(4 * FS)
    true_bpfo = ff.bpfo_hz * 1.007  # 0.7 % speed error
    times = np.cumsum(np.full(500, 1 / true_bpfo) * (1 + 0.01 * rng.standard_normal(500)))
    x = _impulse_train(times, n, FS) + rng.normal(0, 0.2, n)
    freqs, amp = _spectrum(x)
    found = det.detect_fault(freqs, amp, bearing, SHAFT_HZ)
    assert found.fault_type == det.OUTER_RACE
    assert abs(found.fundamental_hz / true_bpfo - 1) < 0.002
    assert found.confidence > 0.5


def test_inner_race_comb_with_shaft_modulation_is_not_outer_race(bearing):
    ff = fault_frequencies(bearing, SHAFT_HZ)
    rng = np.random.default_rng(1)
    n = int(4 * FS)
    times = np.arange(0.01, 4.0, 1 / ff.bpfi_hz)
    # Load-zone modulation at the shaft speed.
    amps = 0.2 + np.clip(np.cos(2 * math.pi * SHAFT_HZ * times), 0, None)
    x = _impulse_train(times, n, FS, amplitudes=amps) + rng.normal(0, 0.1, n)
    freqs, amp = _spectrum(x)
    found = det.detect_fault(freqs, amp, bearing, SHAFT_HZ)
    assert found.fault_type == det.INNER_RACE
    assert found.scores[det.INNER_RACE].sidebands_db


def test_noise_only_is_no_fault(bearing):
    x = np.random.default_rng(2).normal(size=int(4 * FS))
    freqs, amp = _spectrum(x)
    found = det.detect_fault(freqs, amp, bearing, SHAFT_HZ, threshold_db=10.0)
    assert found.fault_type == det.NONE
    assert math.isnan(found.fundamental_hz)


def test_comb_fundamental_is_the_comb_not_a_sub_or_superharmonic():
    df = 0.25
    amp = np.random.default_rng(4).rayleigh(1.0, 8000)
    f0 = 107.3
    for k in range(1, 6):
        amp[int(round(k * f0 / df))] += 30.0
    found, score = det.strongest_comb(np.arange(amp.size) * df, amp, 10.0, 300.0)
    assert found == pytest.approx(f0, abs=df)
    assert score > 20.0
    # Noise alone: no comb stands out.
    noise = np.random.default_rng(5).rayleigh(1.0, 8000)
    _, noise_score = det.strongest_comb(np.arange(noise.size) * df, noise, 10.0, 300.0)
    assert noise_score < 10.0


def test_row_medians_ignore_nan_as_numpy():
    rng = np.random.default_rng(5)
    for rows, cols in ((4, 7), (3, 8), (2, 1), (5, 0)):
        values = rng.normal(size=(rows, cols))
        values[rng.random((rows, cols)) < 0.3] = np.nan
        if cols:
            values[0] = np.nan  # an all-NaN row: NaN
            expected = np.array([np.nan] + [np.median(r[~np.isnan(r)]) if np.any(~np.isnan(r))
                                            else np.nan for r in values[1:]])
        else:
            expected = np.full(rows, np.nan)
        assert np.array_equal(det._nanmedian_rows(values), expected, equal_nan=True)


def _rub_times(rng, period_s, duration_s, jitter=0.0005):
    """Impact times once per ``period_s`` (a rub or looseness: locked to the shaft angle)."""
    count = int(duration_s / period_s) + 1
    return 0.01 + np.cumsum(np.full(count, period_s) * (1 + jitter * rng.standard_normal(count)))


@pytest.mark.parametrize('turns', [1.0, 2.0])
def test_shaft_synchronous_impacts_are_no_bearing_fault(bearing, turns):
    # A rub once a turn (or looseness every second turn) puts lines at every (half) shaft
    # order; BPFI x 1.015 = 5.5 x lands the inner-race comb on them (11 x, 22 x).
    rng = np.random.default_rng(3)
    n = int(4 * FS)
    x = _impulse_train(_rub_times(rng, turns / SHAFT_HZ, 4.0), n, FS) + rng.normal(0, 0.2, n)
    freqs, amp = _spectrum(x)
    found = det.detect_fault(freqs, amp, bearing, SHAFT_HZ, speed_tolerance=0.015,
                             threshold_db=12.0)
    assert found.fault_type == det.NONE
    assert SHAFT_HZ in [f for f, _ in found.synchronous]  # said, and its lines not counted


def test_bearing_comb_beside_a_shaft_synchronous_comb_is_still_found(bearing):
    ff = fault_frequencies(bearing, SHAFT_HZ)
    rng = np.random.default_rng(4)
    n = int(4 * FS)
    faults = np.cumsum(np.full(500, 1 / ff.bpfo_hz) * (1 + 0.01 * rng.standard_normal(500)))
    rub = _rub_times(rng, 1.0 / SHAFT_HZ, 4.0)
    rub_amplitudes = np.full(rub.size, 0.7)
    x = (_impulse_train(faults, n, FS) + _impulse_train(rub, n, FS, amplitudes=rub_amplitudes)
         + rng.normal(0, 0.2, n))
    freqs, amp = _spectrum(x)
    found = det.detect_fault(freqs, amp, bearing, SHAFT_HZ, speed_tolerance=0.015,
                             threshold_db=12.0)
    assert found.synchronous  # the rub's comb is seen...
    assert found.fault_type == det.OUTER_RACE  # ...and the fault's lines off it still count
    assert abs(found.fundamental_hz / ff.bpfo_hz - 1) < 0.003


def test_fault_line_on_a_shaft_order_counts_when_it_stands_above_the_comb():
    # The 6203's 2 BSF is 3.99 x the shaft speed: its lines sit on the 4th, 8th... orders of
    # a rub's comb, and count only where they stand clearly above the comb's own height there.
    bearing = preset('6203')
    ff = fault_frequencies(bearing, SHAFT_HZ)
    rng = np.random.default_rng(5)
    n = int(4 * FS)
    count = int(4.0 * 2 * ff.bsf_hz)
    balls = 0.01 + np.cumsum(np.full(count, 0.5 / ff.bsf_hz)
                             * (1 + 0.005 * rng.standard_normal(count)))
    cage = 0.5 + 0.5 * np.cos(2 * math.pi * ff.ftf_hz * balls)
    rub = _rub_times(rng, 1.0 / SHAFT_HZ, 4.0)
    x = (_impulse_train(balls, n, FS, amplitudes=cage)
         + _impulse_train(rub, n, FS)
         + rng.normal(0, 0.2, n))
    freqs, amp = _spectrum(x)
    found = det.detect_fault(freqs, amp, bearing, SHAFT_HZ, speed_tolerance=0.015,
                             threshold_db=12.0)
    assert found.synchronous
    assert found.fault_type == det.BALL


@pytest.mark.parametrize('seed', range(6))
def test_a_ball_striking_one_race_harder_is_a_ball_not_the_outer_race(bearing, seed):
    # Strikes once per spin (BSF: the other race's strike lost on its way to the sensor), in
    # the load zone only: the BSF comb and its FTF sidebands. 1.5 BSF is BPFO - 1.5 %, so the
    # outer-race comb finds lines at 3 BSF and 6 BSF and sidebands between (with the 2 BSF
    # comb alone, seed 5 read as outer race).
    ff = fault_frequencies(bearing, SHAFT_HZ)
    rng = np.random.default_rng(seed)
    n = int(4 * FS)
    count = int(4.0 * ff.bsf_hz)
    strikes = 0.01 + np.cumsum(np.full(count, 1.0 / ff.bsf_hz)
                               * (1 + 0.01 * rng.standard_normal(count)))
    cage = (ff.ftf_hz * strikes) % 1.0 - 0.5
    in_zone = np.where(np.abs(cage) < 0.25, np.clip(np.cos(2 * math.pi * cage), 0, None) ** 1.5,
                       0.0) * (0.8 + 0.4 * rng.uniform(size=count))
    x = _impulse_train(strikes, n, FS, amplitudes=in_zone) + rng.normal(0, 0.1, n)
    freqs, amp = _spectrum(x)
    found = det.detect_fault(freqs, amp, bearing, SHAFT_HZ, speed_tolerance=0.015,
                             threshold_db=12.0)
    assert found.fault_type == det.BALL
    assert found.fundamental_hz == pytest.approx(2.0 * ff.bsf_hz, rel=0.005)  # the 2 BSF line


@pytest.mark.parametrize('snr_db', [0.0, 20.0])
def test_an_inner_race_fault_on_a_shaft_order_is_still_an_inner_race_fault(snr_db):
    # A load zone modulates the inner-race impacts at the shaft rate: its own lines at every
    # shaft order are no rub. With 1 % slip the NU209's BPFI (8.08 x) lies on the 8th order,
    # its +-f_s sidebands on the 7th and 9th: they are the fault's, and count.
    bearing = preset('nu209')
    rate = 0.99 * fault_frequencies(bearing, SHAFT_HZ).bpfi_hz
    rng = np.random.default_rng(7)
    n = int(2 * FS)
    times = np.arange(0.005, 2.0, 1 / rate) + rng.normal(0, 0.01 / rate, int(2.0 * rate))
    zone = np.clip(np.cos(2 * math.pi * SHAFT_HZ * times), 0, None) ** 1.5
    x = _impulse_train(times, n, FS, amplitudes=zone)
    x += rng.normal(0, math.sqrt(np.mean(x ** 2) / 10 ** (snr_db / 10)), n)
    freqs, amp = _spectrum(x)
    found = det.detect_fault(freqs, amp, bearing, SHAFT_HZ, speed_tolerance=0.015,
                             threshold_db=12.0)
    assert found.fault_type == det.INNER_RACE
    assert found.fundamental_hz == pytest.approx(rate, rel=0.003)


def test_a_weak_comb_counts_only_where_another_spectrum_of_the_record_shows_it(bearing):
    # Shaft-order lines 7 dB over the background stand only ~3 dB over line windows at the
    # quarter orders (the largest of 3 noise bins): not a comb by themselves, but the same
    # machine's comb when the record's other spectrum shows it.
    df = 0.25
    freqs = np.arange(0.0, 1000.0, df)
    amp = np.random.default_rng(6).rayleigh(1.0, freqs.size)
    orders = np.rint(np.arange(1, 34) * SHAFT_HZ / df).astype(int)
    amp[orders] = 2.6 * np.median(amp)
    alone = det.detect_fault(freqs, amp, bearing, SHAFT_HZ)
    assert not alone.synchronous
    told = det.detect_fault(freqs, amp, bearing, SHAFT_HZ, known_combs_hz=(SHAFT_HZ,))
    assert [f for f, _ in told.synchronous] == [SHAFT_HZ]
    assert 6.0 <= told.synchronous[0][1] < 9.0
