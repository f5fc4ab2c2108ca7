"""
Nonlinear multi-body dynamic model of a defective rolling-element bearing (issue 4).

Public API: :class:`SimulationParams`, :func:`simulate`, :class:`Simulator`; see
:mod:`bearing_health.dynamics.model` for the physics and numerics.
"""

from bearing_health.dynamics.params import MEASUREMENT_POINTS, SimulationParams
from bearing_health.dynamics.simulator import simulate, Simulator, StepInfo, TRUTH_KEYS

__all__ = ['MEASUREMENT_POINTS', 'SimulationParams', 'simulate', 'Simulator', 'StepInfo',
           'TRUTH_KEYS']
