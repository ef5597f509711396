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


def test_bare_box_lift_objective_converges_at_the_transcriptions_order():
    """The box lift without equipment on 20, 40, 80 intervals (each started from the coarser solution):
    order 3.4 observed (3.9 from 40, 80, 160).  Holding the ends static (a = 0 at one instant, a control)
    gave order 1: this bound fails for it."""
    from equipoise.prediction.human_tasks import box_lift_problem, lift_system, strategy_guess

    pr = box_lift_problem(lift_system(equipment="none"))
    guess, J = strategy_guess(pr, "stoop"), []
    for n in (20, 40, 80):
        r = predict(pr, transcription=HermiteSimpson(intervals=n), guess=guess, explore=None,
                    solver=SolverOptions(tol=1e-10))
        assert r.status == "success"
        guess = r.trajectory
        J.append(r.objective)
    (p,) = _orders(J)
    assert p >= 3.0, (J, p)
