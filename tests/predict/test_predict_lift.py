"""The lift task (hanging to horizontal, at rest at both ends, 0.9 s, minimum effort).

Independent checks: the three transcriptions converge to one optimum at
their own orders as the grid is refined (Hermite–Simpson 4, trapezoidal 2,
B-spline 4 in the knot spacing), measured against Hermite–Simpson on 200
intervals; multi-start finds the two local minima (elbow folded or not);
a warm start re-solves an optimum in few iterations; and the staggered fixed
point costs more effort than the coupled optimum, as it must (it is a
feasible, not an optimal, point of the coupled problem).
"""

import numpy as np
import pytest

from equipoise.prediction import BSpline, HermiteSimpson, Staggered, Trapezoidal, predict
from equipoise.prediction.tasks import lift_problem


@pytest.fixture(scope="module")
def problem():
    return lift_problem()


@pytest.fixture(scope="module")
def best(problem):
    """The global optimum basin, found by multi-start (the interpolated guess alone finds the other)."""
    return predict(problem, transcription=HermiteSimpson(50), starts=4, perturbation=1.0, explore=None)


def _J(problem, transcription, guess):
    return predict(problem, transcription=transcription, guess=guess.trajectory).objective


def test_multistart_keeps_the_best_and_reports_the_others(best):
    objs = [s.objective for s in best.starts]
    assert len(best.starts) == 4 and all(s.status == "success" for s in best.starts)
    assert best.objective == min(objs) and sum(s.best for s in best.starts) == 1
    # two distinct local minima: J ≈ 141.2 (elbow folds, θ2 up to ≈ 2.5 rad) and ≈ 171.2
    assert max(objs) - min(objs) > 20
    assert best.trajectory["theta2"].max() > 2.0


def test_transcriptions_agree_as_the_grid_is_refined(problem, best):
    J_ref = _J(problem, HermiteSimpson(200), best)
    hs = [abs(_J(problem, HermiteSimpson(N), best) - J_ref) for N in (25, 50, 100)]
    tz = [_J(problem, Trapezoidal(N), best) - J_ref for N in (25, 50, 100)]
    bs = [_J(problem, BSpline(C, 100), best) - J_ref for C in (13, 23, 53)]
    # Hermite–Simpson: error ratio 2^4 = 16 per halving (measured 18-19)
    assert hs[0] / hs[1] > 12 and hs[1] / hs[2] > 12, hs
    # trapezoidal: 2^2 = 4 per halving, from above
    assert all(e > 0 for e in tz) and all(3.5 < a / b < 4.5 for a, b in zip(tz, tz[1:])), tz
    # B-spline (knot spans 10, 20, 50): a subspace of the motions, so from above, and 4th order in the span
    assert all(e > 0 for e in bs) and bs[0] / bs[1] > 8 and bs[1] / bs[2] > 2.5**4 * 0.6, bs
    assert tz[-1] < 0.2 and bs[-1] < 0.01 and hs[-1] < 1e-4


def test_warm_start_resolves_in_few_iterations(problem, best):
    again = predict(problem, transcription=HermiteSimpson(50), guess=best)
    assert abs(again.objective - best.objective) < 1e-8 * best.objective
    assert again.iterations <= 5 < best.starts[0].iterations


def test_staggered_fixed_point_is_not_the_coupled_optimum(problem, best):
    sim = predict(problem, transcription=HermiteSimpson(50), guess=best)
    stag = predict(problem, transcription=HermiteSimpson(50), guess=best.trajectory,
                   coupling=Staggered(exchange="state", relaxation="aitken"))
    gap = stag.objective - sim.objective
    # measured ≈ 6 (4 %): far above the effort's discretization error at 50 intervals (≈ 6e-4, above)
    assert 1.0 < gap < 0.2 * sim.objective, (sim.objective, stag.objective)
    assert stag.coupling_iterations > 2 and stag.residual_history[-1] < 1e-7
