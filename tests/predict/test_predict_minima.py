"""The default prediction finds the better local minimum of the lift on every grid.

The lift has two local minima (elbow folding up, J ≈ 141.2, or down,
J ≈ 171.2); a single start from the interpolated guess lands in the worse
one at Hermite–Simpson 100, trapezoidal 100 and the B-spline default, and
in the better one at 50.  The independent reference on each grid is a
solve warm-started from the better basin's motion, found on 50 intervals
(where even the single interpolated start reaches it) and checked by its
shape (θ2 above 2 rad).  The other
grids the command line offers are checked by ``equipoise bench
prediction`` (:func:`equipoise.studies.prediction.lift_grids`).
"""

import numpy as np
import pytest

from equipoise.prediction import BSpline, HermiteSimpson, Trapezoidal, predict
from equipoise.prediction.tasks import lift_problem


@pytest.fixture(scope="module")
def problem():
    return lift_problem()


@pytest.fixture(scope="module")
def good(problem):
    r = predict(problem, transcription=HermiteSimpson(50), guess=None, starts=4, perturbation=1.0)
    assert r.trajectory["theta2"].max() > 2.0  # the elbow folds up: the better basin
    return r


@pytest.mark.parametrize("transcription", [HermiteSimpson(100), Trapezoidal(100), BSpline(48, 180)],
                         ids=["hermite-simpson-100", "trapezoidal-100", "bspline-default"])
def test_default_finds_the_better_minimum(problem, good, transcription):
    best = predict(problem, transcription=transcription, guess=good.trajectory).objective
    res = predict(problem, transcription=transcription)
    assert res.objective <= best * (1 + 1e-3), (res.objective, best)
    assert res.trajectory["theta2"].max() > 2.0


def test_minima_found_are_reported(problem):
    res = predict(problem, transcription=HermiteSimpson(100))
    summary = res.summary()
    coarse = [m["objective"] for m in summary["exploration"]["minima"]]
    # both basins seen on the coarse grid, best first, each listed once
    assert len(coarse) == 2 and coarse[0] == pytest.approx(141.2, abs=0.1) and coarse[1] == pytest.approx(171.2, abs=0.1)
    assert summary["local_minima"][0]["best"] and summary["local_minima"][0]["objective"] == res.objective
    assert {"fold +", "fold -", "interpolated"} <= {s["label"] for s in summary["exploration"]["starts"]}


def test_explore_none_is_the_single_interpolated_start(problem):
    res = predict(problem, transcription=HermiteSimpson(100), explore=None)
    assert res.exploration is None and [s.label for s in res.starts] == ["interpolated"]
    assert res.objective == pytest.approx(171.19, abs=0.01)  # the worse basin: why exploring is the default


def test_coarse_minima_within_half_of_the_best_are_refined(problem):
    """The coarse ranking does not survive refinement (8 links: the second coarse minimum, 27 % above
    the best, refines to the better fine minimum), so the defaults refine the two best within 50 %."""
    from types import SimpleNamespace

    from equipoise.prediction.coupling import Simultaneous
    from equipoise.prediction.explore import Exploration, Explored
    from equipoise.prediction.formulation import Formulation

    coarse = Formulation(problem, HermiteSimpson(10), Simultaneous())
    w = np.zeros(coarse.grid.nw)
    minima = [(SimpleNamespace(objective=j, w=w), [str(j)]) for j in (1.0, 1.4, 1.6)]
    found = Explored(coarse, [], minima, 0.0).guesses(Formulation(problem, HermiteSimpson(20), Simultaneous()),
                                                      Exploration())
    assert [label for label, _ in found] == ["refined coarse minimum 1", "refined coarse minimum 2"]
