"""
`bearing-health bench detection`: the fault-type decision on textbook signals it was not built on.

The signals come from the classic impulse-response model of a bearing fault (McFadden & Smith
1984; Randall & Antoni 2011, section 2), not from the package's simulator: impulses at the
fault rate with 1 % random jitter and +-20 % scatter, each ringing two structural resonances
(3.5 kHz, 4 % damping; 9 kHz, 3 %), an inner-race train modulated by the load zone at the shaft
rate, a ball train at 2 BSF (equal strikes on both races) or at BSF (one race's strike lost)
modulated by the cage, 1x and 2x shaft tones, white noise at an SNR of the fault component.
Healthy machines have the same tones and noise, alone, with a rub once per turn (impacts
locked to the shaft angle) or looseness every second turn. Bearings 6205, 6203 and NU209 at
600, 1797 and 3000 rpm, 12 and 48 kHz, 0 and 10 dB, 2 s. Prints, per kind, how many are read
right and what the others read as; healthy cases count as false alarms at any level but OK.
Then faults whose shaft runs 3 % slower than the speed given: they should warn that the speed
looks wrong (:func:`bearing_health.estimator._off_speed`), never read OK.
"""

from collections import Counter
import itertools
import math

from bearing_health.bearing import fault_frequencies, preset
from bearing_health.estimator import estimate_recording
from bearing_health.recording import Recording
import numpy as np
from scipy import signal as sps

RESONANCES = ((3500.0, 0.04, 1.0), (9000.0, 0.03, 0.6))  # (hertz, damping ratio, amplitude)
KINDS = {  # name: (true fault type, impulse train, shaft-locked impacts per turn, rub amplitude)
    'healthy': ('none', None, 1.0, 0.0),
    'healthy + rub (1 x)': ('none', None, 1.0, 0.5),
    'healthy + looseness (1/2 x)': ('none', None, 0.5, 0.5),
    'outer race': ('outer_race', 'outer', 1.0, 0.0),
    'inner race': ('inner_race', 'inner', 1.0, 0.0),
    'ball, 2 BSF': ('ball', 'ball2', 1.0, 0.0),
    'ball, BSF (one race)': ('ball', 'ball1', 1.0, 0.0),
    'outer race + rub': ('outer_race', 'outer', 1.0, 0.5),
    'inner race + rub': ('inner_race', 'inner', 1.0, 0.5),
}


def _times(rate_hz, duration_s, jitter, rng):
    count = int(rate_hz * duration_s) + 2
    steps = np.full(count, 1.0 / rate_hz) * (1.0 + jitter * rng.standard_normal(count))
    times = rng.uniform(0.0, 1.0 / rate_hz) + np.cumsum(steps)
    return times[times < duration_s]


def _fault_train(train, ff, duration_s, rng):
    """Return impulse times (s) and amplitudes of one fault's train (the model's F(t))."""
    if train == 'outer':
        times = _times(ff.bpfo_hz, duration_s, 0.01, rng)
        return times, np.ones(times.size)
    if train == 'inner':  # load zone: the defect turns with the shaft
        times = _times(ff.bpfi_hz, duration_s, 0.01, rng)
        return times, 0.5 * (1.0 + np.cos(2 * math.pi * ff.shaft_hz * times))
    times = _times((2.0 if train == 'ball2' else 1.0) * ff.bsf_hz, duration_s, 0.01, rng)
    cage = (ff.ftf_hz * times + rng.uniform()) % 1.0 - 0.5  # the element's cage position
    if train == 'ball2':
        return times, 0.5 * (1.0 + np.cos(2 * math.pi * cage))
    return times, np.where(np.abs(cage) < 0.25, np.cos(2 * math.pi * cage), 0.0)


def textbook_signal(bearing, rpm, fs_hz, duration_s, train, snr_db, rng, rub=0.0,
                    rub_per_turn=1.0):
    """Return a textbook vibration signal (arbitrary units) of one fault train (None: none)."""
    ff = fault_frequencies(bearing, rpm / 60.0)
    n = int(round(duration_s * fs_hz))
    t = np.arange(n) / fs_hz
    kernel_t = np.arange(int(0.02 * fs_hz)) / fs_hz
    kernel = sum(a * np.exp(-z * 2 * math.pi * f * kernel_t) * np.sin(2 * math.pi * f * kernel_t)
                 for f, z, a in RESONANCES if f < 0.45 * fs_hz)

    def ring(times, amplitudes):
        impulses = np.zeros(n)
        np.add.at(impulses, np.clip(np.rint(times * fs_hz).astype(int), 0, n - 1),
                  amplitudes * (0.8 + 0.4 * rng.uniform(size=times.size)))
        return sps.fftconvolve(impulses, kernel)[:n]

    fault = np.zeros(n) if train is None else ring(*_fault_train(train, ff, duration_s, rng))
    power = float(np.mean(fault ** 2)) if train is not None else float(np.mean(ring(
        *_fault_train('outer', ff, duration_s, rng)) ** 2))  # healthy: a fault's noise level
    x = fault + math.sqrt(power * 10 ** (-snr_db / 10.0)) * rng.standard_normal(n)
    x += 0.5 * np.sin(2 * math.pi * ff.shaft_hz * t) + 0.2 * np.sin(4 * math.pi * ff.shaft_hz * t)
    if rub:
        turns = _times(ff.shaft_hz * rub_per_turn, duration_s, 0.0005, rng)  # locked to angle
        x += ring(turns, np.full(turns.size, rub))
    return x


def _read(x, fs_hz, bearing, shaft_hz):
    return estimate_recording(Recording(signal=x, fs_hz=fs_hz, shaft_hz=shaft_hz,
                                        bearing=bearing), size_events=False,
                              decide_aliasing=False)


def run(args):
    """Print the fault-type figures."""
    names = ('6205', '6203') if args.quick else ('6205', '6203', 'nu209')
    grid = list(itertools.product(names, (600.0, 1797.0, 3000.0), (12000.0, 48000.0),
                                  (0.0, 10.0), range(1 if args.quick else 2)))
    print(f'fault type on textbook signals (impulse-response model, not the simulator): '
          f'{len(grid)} cases per kind ({", ".join(names)}; 600-3000 rpm; 12/48 kHz; 0/10 dB; '
          '2 s; detection only)')
    for kind, (truth, train, per_turn, rub) in KINDS.items():
        read = Counter()
        for k, (name, rpm, fs, snr, seed) in enumerate(grid):
            rng = np.random.default_rng(1000 * seed + k)
            res = _read(textbook_signal(preset(name), rpm, fs, 2.0, train, snr, rng, rub,
                                        per_turn), fs, preset(name), rpm / 60.0)
            wrong = res.fault_type != truth or (truth == 'none' and res.level != 'OK')
            read['right' if not wrong else f'{res.fault_type} ({res.level})'] += 1
        others = ', '.join(f'{v} {k}' for k, v in read.most_common() if k != 'right')
        print(f'  {kind:28s} right {read["right"]:3d}/{len(grid)}'
              + (f'; read as: {others}' if others else ''))
    print('faults with the shaft 3 % slower than the speed given (1797 rpm true, 1853 given):')
    for kind in ('outer race', 'inner race', 'ball, 2 BSF'):
        levels = Counter()
        for k, (name, _, fs, snr, seed) in enumerate(grid[::3]):
            rng = np.random.default_rng(7000 + 1000 * seed + k)
            x = textbook_signal(preset(name), 1797.0, fs, 2.0, KINDS[kind][1], snr, rng)
            res = _read(x, fs, preset(name), 1797.0 / 0.97 / 60.0)
            levels['speed warned' if 'speed looks wrong' in res.message
                   else f'{res.fault_type} ({res.level})'] += 1
        print(f'  {kind:28s} ' + ', '.join(f'{v} {k}' for k, v in levels.most_common()))
