"""Every transcription against a closed-form optimum, and the structured derivatives against AD.

Analytic optimum: one link without gravity, ``I θ̈ = τ`` (I = m L²/3 about the
pivot), rest to rest from 0 to θf in T, minimum ∫τ² dt.  The Euler–Lagrange
equation gives θ'''' = 0, so θ(t) = θf (3 s² − 2 s³) (s = t/T), τ = I θf
(6 − 12 s)/T² and J* = 12 I² θf² / T³.  Hermite–Simpson (cubic states,
Simpson quadrature of the quadratic τ²) and cubic B-splines represent it
exactly: agreement to the solver tolerance.  Trapezoidal collocation is
second order: the objective error falls by 4 per halving of h.
"""

import casadi as ca
import numpy as np
import pytest

from equipoise import assemble, planar_chain
from equipoise.cases import get_case
from equipoise.prediction import (BSpline, Effort, HermiteSimpson, PredictionProblem, Simultaneous, Staggered,
                               StateTarget, Trapezoidal, predict)
from equipoise.prediction.formulation import Formulation
from equipoise.prediction.nlp import check_derivatives

I, THF, T = 1.0 / 3.0, 1.0, 1.0
J_STAR = 12 * I**2 * THF**2 / T**3


def _one_link_problem():
    system = assemble(planar_chain([1.0], [1.0], gravity=(0, 0, 0)))
    return PredictionProblem(system, T, (Effort(),), initial=StateTarget(0, {"theta1": 0.0}, {"theta1": 0.0}),
                             final=StateTarget(T, {"theta1": THF}, {"theta1": 0.0}))


def _closed_form(t):
    s = t / T
    return THF * (3 * s**2 - 2 * s**3), I * THF * (6 - 12 * s) / T**2


@pytest.mark.parametrize("transcription", [HermiteSimpson(10), BSpline(control_points=6, intervals=9)],
                         ids=["hermite-simpson", "bspline"])
def test_exact_transcriptions_recover_the_cubic(transcription):
    r = predict(_one_link_problem(), transcription=transcription)
    theta, tau = _closed_form(r.trajectory.time)
    # exact representation: only IPOPT's tolerance (1e-10) and round-off remain
    assert r.status == "success"
    assert abs(r.objective - J_STAR) < 1e-9
    np.testing.assert_allclose(r.trajectory["theta1"], theta, atol=1e-9)
    np.testing.assert_allclose(r.trajectory["tau_theta1"], tau, atol=1e-8)
    np.testing.assert_allclose(r.trajectory["theta1_ddot"], tau / I, atol=1e-8)


def test_trapezoidal_is_second_order():
    errs, th_errs = [], []
    for N in (10, 20, 40):
        r = predict(_one_link_problem(), transcription=Trapezoidal(N))
        errs.append(r.objective - J_STAR)
        th_errs.append(np.max(np.abs(r.trajectory["theta1"] - _closed_form(r.trajectory.time)[0])))
    slope = np.polyfit(np.log([10, 20, 40]), np.log(errs), 1)[0]
    # objective error ∝ h²: slope −2 (±0.1 for the pre-asymptotic coarse grid)
    assert -2.1 < slope < -1.9, errs
    th_slope = np.polyfit(np.log([10, 20, 40]), np.log(th_errs), 1)[0]
    assert th_slope < -1.7, th_errs
    assert errs[-1] > 0  # a discretization can only cost effort here: the error is real, not a tolerance


@pytest.mark.parametrize("transcription", [HermiteSimpson(6), Trapezoidal(6), BSpline(6, 6)],
                         ids=["hermite-simpson", "trapezoidal", "bspline"])
@pytest.mark.parametrize("coupling", [Simultaneous(), Staggered(), Staggered(exchange="state")],
                         ids=["simultaneous", "staggered-wrench", "staggered-state"])
def test_structured_derivatives_match_automatic_ones(transcription, coupling):
    """The assembled gradient, Jacobian and Hessian equal CasADi's AD of the same NLP (round-off: 1e-9)."""
    case = get_case("two-link-smd", "intermediate")
    names = case.system.primary.coordinate_names
    pr = PredictionProblem(case.system, 0.5, (Effort(),), initial=StateTarget(0, dict(zip(names, (-0.7, 0.0)))),
                           torque_limits={"theta1": 40.0})
    form = Formulation(pr, transcription, coupling)
    rng = np.random.default_rng(3)
    w = rng.normal(size=form.grid.nw)
    p = rng.normal(size=form.n_param * form.grid.times.size)
    d = check_derivatives(form.nlp, w, p, 0.8, rng.normal(size=form.nlp.ng))
    assert max(d.values()) < 1e-9, d


def test_compiled_derivatives_equal_the_virtual_machine():
    """``SolverOptions(compiled=True)``'s generated-C pointwise derivatives give the VM's values (1e-12)."""
    from equipoise.codegen.cache import find_compiler

    if find_compiler() is None:
        pytest.skip("no C compiler")
    case = get_case("two-link-smd", "intermediate")
    names = case.system.primary.coordinate_names
    pr = PredictionProblem(case.system, 0.5, (Effort(),), initial=StateTarget(0, dict(zip(names, (-0.7, 0.0)))))
    nlp = Formulation(pr, HermiteSimpson(4), Simultaneous()).nlp
    rng = np.random.default_rng(5)
    w, p, lam = rng.normal(size=nlp.nw), np.zeros(0), rng.normal(size=nlp.ng)
    vm, c = nlp.derivatives, nlp.compiled_derivatives
    for key, args in (("jac_g", (w, p)), ("hess_lag", (w, p, 0.7, lam))):
        a, b = (np.asarray(ca.densify(d[key](*args)[-1] if key == "jac_g" else d[key](*args))) for d in (vm, c))
        assert np.max(np.abs(a - b)) <= 1e-12 * max(1.0, np.max(np.abs(a))), key
