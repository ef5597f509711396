"""Co-design and trade-off fronts on the thesis lift: first-order conditions, warm equals cold, slopes."""

from dataclasses import replace

import numpy as np
import pytest

from equipoise.design.codesign import codesign
from equipoise.design.pareto import pareto_front
from equipoise.design.solve import solve_codesign
from equipoise.errors import InputError
from equipoise.prediction.collocation import HermiteSimpson
from equipoise.prediction.guess import interpolated_guess
from equipoise.prediction.solve import predict
from equipoise.prediction.tasks import lift_problem
from test_design_sensitivity import _moved

TR = HermiteSimpson(20)
BOUNDS = {"smd.k": (100.0, 5000.0), "smd.c": (1.0, 200.0), "smd.site_x": (0.2, 0.9)}


@pytest.fixture(scope="module")
def lift():
    problem = lift_problem()
    return problem, predict(problem, transcription=TR)


@pytest.fixture(scope="module")
def design(lift):
    problem, start = lift
    return codesign(problem, BOUNDS, transcription=TR, start=start)


def test_co_design_improves_on_the_fixed_design_and_meets_the_first_order_conditions(design):
    r = design
    assert r.status == "success" and r.objective < r.nominal_objective - 1.0
    assert r.at_bound == {"smd.k": "upper", "smd.c": "upper", "smd.site_x": ""}
    # stationary inside the bounds; at an upper bound J* still falls as the parameter grows
    assert abs(r.gradient["smd.site_x"]) * 0.7 < 1e-8 * r.objective
    assert r.gradient["smd.k"] < 0 and r.gradient["smd.c"] < 0


def test_the_co_design_optimum_is_stationary_for_independent_re_solves(lift, design):
    # central differences of full predictions (numbers, no symbols) around the optimal mount position
    problem = lift[0]
    system = problem.system
    for name in ("smd.k", "smd.c"):
        system = _moved(system, name, design.theta[name])
    x, h, J = design.theta["smd.site_x"], 1e-3, []
    for s in (1, -1):
        p = replace(problem, system=_moved(system, "smd.site_x", x + s * h))
        J.append(predict(p, transcription=TR, guess=lift[1]).objective)
    slope = (J[0] - J[1]) / (2 * h)
    nominal_slope = 67.0  # dJ*/dx at the nominal mount, for scale
    assert abs(slope) < 1e-4 * nominal_slope
    at = predict(replace(problem, system=_moved(system, "smd.site_x", x)), transcription=TR, guess=lift[1])
    assert at.objective == pytest.approx(design.objective, rel=1e-8)


def test_bad_bounds_are_one_input_error_naming_the_key(lift):
    problem, start = lift
    with pytest.raises(InputError, match=r"bounds\.smd\.k: need finite lower < upper"):
        codesign(problem, {"smd.k": (10.0, 1.0)}, transcription=TR, start=start)
    with pytest.raises(InputError, match=r"bounds\.smd\.mass: lower bound 0.0 is outside"):
        codesign(problem, {"smd.mass": (0.0, 1.0)}, transcription=TR, start=start)
    with pytest.raises(InputError, match=r"bounds\[0\]: .*no design parameter 'spring'"):
        codesign(problem, {"smd.spring": (0.0, 1.0)}, transcription=TR, start=start)


@pytest.fixture(scope="module")
def front(lift):
    problem, start = lift
    return pareto_front(problem, "peak:smd.r_ddot", points=5, fraction=0.4, transcription=TR, start=start)


def test_a_front_point_equals_its_epsilon_constrained_problem_solved_cold(front):
    nlp, k = front.nlp, 3
    point, sol = front.points[k], front.solutions[k]
    from equipoise.design.pareto import measure_rows

    rows = measure_rows(nlp, "smd.r_ddot")
    w0 = nlp.form.grid.pack(interpolated_guess(nlp.form))
    cold = solve_codesign(nlp, np.zeros(0), w0, np.zeros(0), np.zeros(0), rows=rows, rows_lower=-point.epsilon,
                          rows_upper=point.epsilon)
    assert cold.objective == pytest.approx(point.objective, rel=1e-9)
    assert np.max(np.abs(cold.w - sol.w)) < 1e-6 * np.max(np.abs(sol.w))


def test_the_front_trades_effort_for_a_lower_peak_and_its_slope_matches_differences(lift, front):
    J, eps, meas = front.column("objective"), front.column("epsilon"), front.column("measure")
    assert np.all(np.diff(J) > 0) and np.all(meas <= eps * (1 + 1e-8))
    assert np.allclose(meas[1:], eps[1:], rtol=1e-7)  # below the unconstrained peak the bound is active
    assert abs(front.points[0].slope) < 1e-4  # the unconstrained optimum: the bound is only just reached
    k, p = 3, front.points[3]
    h = 1e-4 * p.epsilon
    Jpm = []
    nlp = front.nlp
    from equipoise.design.pareto import measure_rows

    rows = measure_rows(nlp, "smd.r_ddot")
    sol = front.solutions[k]
    for s in (1, -1):
        e = p.epsilon + s * h
        r = solve_codesign(nlp, np.zeros(0), sol.w, np.zeros(0), np.zeros(0), rows=rows, rows_lower=-e,
                           rows_upper=e, lam_g0=sol.lam_g, lam_x0=sol.lam_x)
        Jpm.append(r.objective)
    assert p.slope == pytest.approx((Jpm[0] - Jpm[1]) / (2 * h), rel=1e-5)


def test_a_carried_mass_front_has_the_sensitivity_as_its_slope(lift):
    problem, start = lift
    f = pareto_front(problem, "smd.mass", values=[0.2, 0.3], transcription=TR, start=start)
    from equipoise.design.api import design_sensitivities

    s = design_sensitivities(problem, ["smd.mass"], transcription=TR, start=start)
    assert f.points[0].objective == pytest.approx(s.objective, rel=1e-10)
    assert f.points[0].slope == pytest.approx(s.dJ["smd.mass"], rel=1e-8)
    assert f.points[1].measure == 0.3 and f.points[1].objective > f.points[0].objective
