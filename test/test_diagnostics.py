"""Estimate -> DiagnosticStatus contents: levels, names, KeyValues, the updater's life cycle."""

from bearing_health import diagnostics
from bearing_health.diagnostics import (BearingMonitor, classify, DiagnosticThresholds,
                                        ERROR, OK, STALE, WARN)
from bearing_health.errors import ParameterError
from bearing_health.estimator import estimate_recording
from bearing_health.recording import Recording
import numpy as np
import pytest

RULES = DiagnosticThresholds(warn_size_mm=1.0, error_size_mm=3.0, stale_timeout_s=2.0)


def estimate(**changes):
    base = {'fault_detected': True, 'fault_type': 'outer_race', 'shaft_hz': 30.0,
            'bpfo_hz': 107.5, 'detection_confidence': 0.97, 'defect_size_mm': 2.04,
            'defect_size_mm_baseline': 1.7, 'uncertainty_mm': 0.12,
            'beyond_one_spacing': False, 'passes_used': 98, 'message': 'ok'}
    base.update(changes)
    return base


@pytest.mark.parametrize('changes, level', [
    ({'fault_detected': False, 'defect_size_mm': None}, OK),
    ({'fault_detected': False, 'defect_size_mm': 0.3}, OK),
    ({'defect_size_mm': 0.5}, WARN),
    ({'defect_size_mm': None}, WARN),
    ({'defect_size_mm': 1.0}, WARN),
    ({'defect_size_mm': 2.99}, WARN),
    ({'defect_size_mm': 3.0}, ERROR),
    ({'defect_size_mm': 1.5, 'beyond_one_spacing': True}, ERROR),
    ({'fault_detected': False, 'defect_size_mm': 1.2}, WARN),
])
def test_levels(changes, level):
    assert classify(estimate(**changes), RULES)[0] == level


def test_thresholds_are_validated():
    with pytest.raises(ParameterError, match='error_size_mm'):
        DiagnosticThresholds(warn_size_mm=2.0, error_size_mm=1.0)
    with pytest.raises(ParameterError, match='stale_timeout_s'):
        DiagnosticThresholds(stale_timeout_s=0.0)


def test_monitor_life_cycle():
    name = diagnostics.status_name('defect_estimator', 'motor3_de')
    monitor = BearingMonitor(name, 'sensor 0', RULES, start_time_s=100.0)
    first = monitor.status(100.1)
    assert first.level == OK and first.message == diagnostics.STARTING_UP
    assert first.name == 'defect_estimator: motor3_de' and first.hardware_id == 'sensor 0'
    assert monitor.status(102.5).level == STALE
    monitor.data_received(103.0)
    collecting = monitor.status(103.1, filled_s=0.4, window_s=1.0)
    assert collecting.level == OK and '0.40 of 1.00 s' in collecting.message
    # A stream that loses data may never fill the window: no healthy-looking OK meanwhile.
    for problem in ('chunks_lost', 'time_gaps', 'malformed'):
        losing = monitor.status(103.1, counters={'chunks_received': 9, problem: 3},
                                filled_s=0.0, window_s=1.0)
        assert losing.level == WARN and problem.replace('_', ' ') in losing.message
    # Half the chunks out of order: two sources interleave on one topic and sensor id.
    mixed = monitor.status(103.1, counters={'chunks_received': 500, 'out_of_order': 250})
    assert 'two publishers with one sensor_id?' in mixed.message
    counters = {'chunks_received': 12, 'chunks_lost': 2, 'malformed': 1,
                'malformed_by_reason': {'non_finite': 1},
                'last_malformed': 'non_finite: 3 of 4096 samples are NaN or infinite'}
    monitor.estimate_ready(estimate(), 103.5, {'last_sequence': 11, 'window_s': 1.0})
    status = monitor.status(104.0, counters=counters)
    assert status.level == WARN and '2.04 +/- 0.12 mm' in status.message
    assert '2 chunks lost' in status.message and 'non_finite' in status.message
    values = status.as_dict()
    assert float(values['defect_size_mm']) == 2.04
    assert float(values['shaft_rpm']) == pytest.approx(1800.0)
    assert values['beyond_one_spacing'] == 'false' and values['fault_detected'] == 'true'
    assert values['chunks_lost'] == '2' and values['malformed_reasons'] == 'non_finite=1'
    assert values['last_sequence'] == '11'
    assert all(isinstance(key, str) and isinstance(value, str) for key, value in status.values)
    assert monitor.status(106.0).level == STALE
    assert 'defect_size_mm' in monitor.status(106.0).as_dict()


def test_value_formatting_round_trips():
    for value in (2.0401234567891234, 0.1, 1e-12, 17, True, False):
        assert diagnostics.parse_value(diagnostics.format_value(value)) == value
    assert diagnostics.format_value(float('nan')) == ''
    assert diagnostics.parse_value('') is None


def test_one_line_is_readable():
    monitor = BearingMonitor('est: b', 'hw', RULES, 0.0)
    monitor.data_received(0.5)
    monitor.estimate_ready(estimate(defect_size_mm=3.4), 0.6)
    line = monitor.status(1.0).one_line()
    assert line.startswith('[ERROR] est: b:') and 'defect_size_mm=3.4' in line


def test_signal_that_cannot_be_analysed_is_not_ok():
    # Estimator results for a constant (dead sensor) or clipped window carry level ERROR.
    dead = estimate_recording(Recording(signal=np.zeros(48000), fs_hz=48000.0, shaft_hz=30.0))
    level, message = classify(dead.to_dict(), RULES)
    assert level == ERROR and 'constant' in message
    healthy = estimate(fault_detected=False, defect_size_mm=None, level='OK',
                       message='no bearing fault signature in the envelope spectrum')
    assert classify(healthy, RULES)[0] == OK


def test_a_window_that_could_not_be_judged_is_a_warning():
    # No shaft speed, or one the fault line's sidebands contradict: WARN, never a healthy OK.
    unknown = estimate(fault_detected=False, fault_type='none', defect_size_mm=None,
                       level='WARN', message='the given shaft speed looks wrong: check --rpm')
    level, message = classify(unknown, RULES)
    assert level == WARN and message.startswith('not assessed') and '--rpm' in message


def test_an_unsized_window_of_the_same_fault_keeps_the_last_sized_level():
    # CWRU's 0.021 in record relayed in 2 s windows: one in three finds the outer-race fault
    # but no impact train to time it by, and the status flapped ERROR -> WARN -> ERROR.
    monitor = BearingMonitor('defect_estimator: de', 'sensor 0', RULES, start_time_s=0.0)
    monitor.data_received(1.0)
    monitor.estimate_ready(estimate(defect_size_mm=3.4), 1.0)
    assert monitor.status(1.1).level == ERROR
    monitor.estimate_ready(estimate(defect_size_mm=None), 2.0)
    held = monitor.status(2.1)
    assert held.level == ERROR and '3.40' in held.message and 'unsized' in held.message
    assert float(held.as_dict()['size_held_s']) == pytest.approx(1.1)
    assert held.as_dict()['defect_size_mm'] == ''  # (this window's own figure: none)
    # Not past the hold, not for another fault type, not when nothing is found.
    monitor.data_received(11.4)
    assert monitor.status(11.5).level == WARN
    monitor.estimate_ready(estimate(defect_size_mm=3.4), 12.0)
    monitor.estimate_ready(estimate(defect_size_mm=None, fault_type='inner_race'), 13.0)
    assert monitor.status(13.1).level == WARN
    monitor.estimate_ready(estimate(fault_detected=False, defect_size_mm=None), 13.2)
    assert monitor.status(13.3).level == OK
    off = BearingMonitor('n', 'h', DiagnosticThresholds(size_hold_s=0.0), start_time_s=0.0)
    off.data_received(1.0)
    off.estimate_ready(estimate(defect_size_mm=3.4), 1.0)
    off.estimate_ready(estimate(defect_size_mm=None), 2.0)
    assert off.status(2.1).level == WARN


def test_chunks_that_arrive_but_are_refused_are_no_silent_stale():
    # max_chunk_samples below the chunk size, or sensor_id set to another sensor: the status
    # said "no vibration data received" while chunks kept arriving.
    monitor = BearingMonitor('defect_estimator: de', 'sensor 0', RULES, start_time_s=0.0)
    refused = {'chunks_received': 0, 'malformed': 62, 'last_malformed': 'oversized: 4096'}
    status = monitor.status(5.0, counters=refused)
    assert status.level == ERROR and '62 chunks refused (last: oversized)' in status.message
    other = monitor.status(5.0, counters={'chunks_received': 0, 'other_sensor': 40})
    assert other.level == ERROR and 'other sensor ids' in other.message
    assert monitor.status(5.0, counters={'chunks_received': 0}).level == STALE
    # The level rules are part of every status, estimate or not.
    assert monitor.status(5.0).as_dict()['error_size_mm'] == '3.0'
    # An old refusal does not make a later quiet spell an ERROR: it is STALE.
    later = BearingMonitor('defect_estimator: de', 'sensor 0', RULES, start_time_s=0.0)
    assert later.status(1.0, counters={'malformed': 1}).level == OK  # (starting up)
    later.data_received(2.0)
    assert later.status(100.0, counters={'malformed': 1}).level == STALE
