"""Simulation of the assembled (monolithic) system: one run, or many parameter variants at once.

* :mod:`.run`: :func:`simulate` (the adaptive reference or a fixed-step tableau), the whole run in one call;
* :mod:`.batch`: :func:`simulate_batch`, many variants through one compiled step.
"""

from equipoise.simulation.batch import BatchResult, evaluate_batch, parametric_ode, simulate_batch
from equipoise.simulation.run import METHODS, IntegrationError, simulate, trajectory_from_states

__all__ = ["BatchResult", "IntegrationError", "METHODS", "evaluate_batch", "parametric_ode", "simulate",
           "simulate_batch", "trajectory_from_states"]
