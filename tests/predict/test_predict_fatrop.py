"""FATROP on the stage form of the Hermite–Simpson NLP: the same optimum as IPOPT on the grid's own NLP.

Independent reference: IPOPT + MUMPS on the grid's NLP (its own ordering and
variables), from the same guess; the stage form's structured derivatives
are checked against CasADi's automatic ones.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from equipoise.errors import UnsupportedSolverError
from equipoise.prediction import HermiteSimpson, Trapezoidal, predict
from equipoise.prediction.coupling import Simultaneous
from equipoise.prediction.formulation import Formulation
from equipoise.prediction.guess import interpolated_guess
from equipoise.prediction.nlp import check_derivatives
from equipoise.prediction.solve import NLPSolver, SolverOptions
from equipoise.prediction.stages import staged
from equipoise.prediction.tasks import chain_lift_problem, lift_problem, thesis_free_fall


def _both(problem, intervals):
    form = Formulation(problem, HermiteSimpson(intervals), Simultaneous())
    w0, p = form.grid.pack(interpolated_guess(form)), form.parameters()
    ref = NLPSolver(form, SolverOptions()).solve(w0, p)
    fat = NLPSolver(form, SolverOptions(solver="fatrop")).solve(w0, p)
    return form, ref, fat


def _assert_same(ref, fat, *, lam_rel=1e-7):
    assert fat.objective == pytest.approx(ref.objective, rel=1e-9, abs=1e-12)
    assert np.max(np.abs(fat.w - ref.w)) < 1e-7
    assert fat.violation < 1e-9
    scale = max(np.max(np.abs(ref.lam_g)), 1e-12)
    assert np.max(np.abs(fat.lam_g - ref.lam_g)) <= lam_rel * scale + 1e-12


def test_stage_form_derivatives_match_automatic_ones():
    form = Formulation(chain_lift_problem(2), HermiteSimpson(8), Simultaneous())
    st = staged(form)
    rng = np.random.default_rng(3)
    ws = st.from_grid @ form.grid.pack(interpolated_guess(form)) + 0.01 * rng.standard_normal(st.to_grid.shape[1])
    lam = rng.standard_normal(st.nlp.ng)
    err = check_derivatives(st.nlp, ws, form.parameters(), 0.7, lam)
    assert max(err.values()) < 1e-9
    # both triangles (FATROP's Hessian) are the symmetric completion of IPOPT's upper triangle
    upper = np.asarray(ca.densify(st.nlp.derivatives["hess_lag"](ws, form.parameters(), 0.7, lam)))
    full = np.asarray(ca.densify(st.nlp.derivatives_full_hessian["hess_lag"](ws, form.parameters(), 0.7, lam)))
    assert np.allclose(full, np.triu(upper) + np.triu(upper, 1).T, rtol=0, atol=1e-12)


def test_stage_form_maps_back_to_the_grid():
    form = Formulation(chain_lift_problem(3), HermiteSimpson(6), Simultaneous())
    st = staged(form)
    w = np.random.default_rng(0).standard_normal(form.grid.nw)
    assert np.array_equal(st.to_grid @ (st.from_grid @ w), w)
    assert sum(st.nx) + sum(st.nu) == st.to_grid.shape[1]
    assert sum(st.ng) + sum(st.nx[1:]) == st.nlp.ng


@pytest.mark.parametrize("links, intervals", [(2, 20), (2, 60)])
def test_fatrop_reaches_ipopts_optimum_on_chains(links, intervals):
    _, ref, fat = _both(chain_lift_problem(links), intervals)
    _assert_same(ref, fat)


def test_fatrop_reaches_ipopts_optimum_on_the_lift():
    _, ref, fat = _both(lift_problem(), 40)
    _assert_same(ref, fat)


def test_fatrop_with_waypoints_between_nodes():
    # 25 intervals of 36 ms: the waypoints at 0.3 and 0.5 s fall inside intervals
    problem, _ = thesis_free_fall("intermediate")
    form, ref, fat = _both(problem, 25)
    assert any(abs(t / form.grid.h - round(t / form.grid.h)) > 0.1 for t in (0.3, 0.5))
    _assert_same(ref, fat, lam_rel=1e-5)


def test_predict_with_fatrop_matches_the_default_solver():
    problem = chain_lift_problem(2)
    tr = HermiteSimpson(20)
    a = predict(problem, transcription=tr, explore=None)
    b = predict(problem, transcription=tr, explore=None, solver=SolverOptions(solver="fatrop"))
    assert b.objective == pytest.approx(a.objective, rel=1e-9)
    assert np.max(np.abs(b.w - a.w)) < 1e-7


def test_fatrop_refuses_a_transcription_without_stage_form():
    form = Formulation(chain_lift_problem(2), Trapezoidal(10), Simultaneous())
    with pytest.raises(UnsupportedSolverError, match="Hermite–Simpson"):
        NLPSolver(form, SolverOptions(solver="fatrop"))


def test_unknown_solver_is_refused():
    with pytest.raises(ValueError, match="solver must be 'ipopt' or 'fatrop'"):
        SolverOptions(solver="snopt")


def test_fatrop_through_the_default_exploration_finds_the_lifts_minima():
    # the coarse exploration, the equipment-free start and the refinement all run on FATROP
    lift = lift_problem()
    a = predict(lift, transcription=HermiteSimpson(100))
    b = predict(lift, transcription=HermiteSimpson(100), solver=SolverOptions(solver="fatrop"))
    assert b.objective == pytest.approx(a.objective, rel=1e-9)
    assert [m.objective for m in b.minima] == pytest.approx([m.objective for m in a.minima], rel=1e-9)
