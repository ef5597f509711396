"""Grid refinement of the human tasks: the objective converges at Hermite–Simpson's order."""

import numpy as np

from equipoise.prediction.collocation import HermiteSimpson
from equipoise.prediction.human_tasks import head_turn_problem, helmet_system
from equipoise.prediction.solve import SolverOptions, predict


def _orders(objectives):
    d = np.diff(objectives)
    return np.log2(d[:-1] / d[1:])


def test_head_turn_objective_converges_at_fourth_order():
    """8, 16, 32 intervals: Richardson's order of the objective is 4.02 (observed); the band [3.5, 4.5]
    allows the pre-asymptotic drift of a coarser first grid, and fails at Trapezoidal's 2 or a defect's 1."""
    pr = head_turn_problem(helmet_system(equipment="helmet"))
    J = []
    for n in (8, 16, 32):
        r = predict(pr, transcription=HermiteSimpson(intervals=n), explore=None, solver=SolverOptions(tol=1e-12))
        assert r.status == "success"
        J.append(r.objective)
    (p,) = _orders(J)
    assert 3.5 <= p <= 4.5, (J, p)
