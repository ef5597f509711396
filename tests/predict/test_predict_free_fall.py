"""Free-fall recovery: prediction must find the monolithic free fall (thesis Ch. 5, done right).

Independent reference: the monolithic assembly integrated by CVODES (rtol
1e-10), from which the start state and waypoints are taken, as the thesis
took them from SimMechanics.  The free fall meets every constraint with zero
torque, so it is the unique minimum-effort motion.  Thresholds are the
required ones: max |θ − θ_ref| ≤ 1e-5 rad and |r − r_ref| ≤ 1e-6 m over [0, 0.9 s],
max |τ| ≤ 1e-3 N·m.  The grid (Hermite–Simpson, 180 intervals, h = 5 ms)
resolves the equipment's fast mode (eigenvalues −50 and −100 1/s): at 90
intervals θ and τ already pass, r misses by 2×.
"""

import numpy as np
import pytest

from equipoise.cases import get_case
from equipoise.prediction import CouplingDivergedError, HermiteSimpson, Simultaneous, Staggered, predict
from equipoise.prediction.tasks import deviations, reference_free_fall, thesis_free_fall

VARIANTS = ("vertical", "intermediate", "horizontal")
THETA_TOL, R_TOL, TAU_TOL = 1e-5, 1e-6, 1e-3


def _recover(variant, coupling, *, objective="effort", intervals=180):
    problem, _ = thesis_free_fall(variant, objective=objective)
    r = predict(problem, transcription=HermiteSimpson(intervals), coupling=coupling)
    case = get_case("two-link-smd", variant)
    ref = reference_free_fall(case.system, case.x0, dt=r.trajectory.time[1] - r.trajectory.time[0])
    return r, deviations(r.trajectory, ref)


@pytest.mark.parametrize("variant", VARIANTS)
def test_simultaneous_recovers_the_free_fall(variant):
    r, d = _recover(variant, Simultaneous())
    assert r.status == "success" and r.constraint_violation < 1e-9
    assert d["max_abs_theta_error_rad"] <= THETA_TOL, d
    assert d["max_abs_smd.r_error"] <= R_TOL, d
    assert d["max_abs_tau_Nm"] <= TAU_TOL, d


@pytest.mark.parametrize("variant", VARIANTS)
@pytest.mark.parametrize("coupling", [Staggered(exchange="state", relaxation="none"),
                                      Staggered(exchange="wrench", relaxation="aitken")],
                         ids=["state-none", "wrench-aitken"])
def test_staggered_recovers_the_free_fall(variant, coupling):
    r, d = _recover(variant, coupling)
    assert r.coupling_iterations >= 2 and r.residual_history[-1] < r.residual_history[0] * 1e-5
    assert d["max_abs_theta_error_rad"] <= THETA_TOL, d
    assert d["max_abs_smd.r_error"] <= R_TOL, d
    assert d["max_abs_tau_Nm"] <= TAU_TOL, d


def test_follow_mocap_recovers_the_reference():
    """Tracking the reference from the start state alone (no waypoints, effort 1e-6 as regulariser)."""
    r, d = _recover("horizontal", Simultaneous(), objective="track")
    assert r.objective_terms["track"] < 1e-12  # ∫(θ_d − θ)² of a motion within ~1e-7 rad of θ_d
    assert d["max_abs_theta_error_rad"] <= THETA_TOL, d
    assert d["max_abs_smd.r_error"] <= R_TOL, d
    assert d["max_abs_tau_Nm"] <= TAU_TOL, d


def test_unrelaxed_wrench_staggering_diverges_on_the_thesis_case():
    """The thesis's plain iteration (wrench exchange, no relaxation) does not converge from θ1 = −π/4:
    the residual grows slowly (a mode with gain ≈ −1.03); Aitken relaxation converges (above)."""
    problem, _ = thesis_free_fall("intermediate")
    with pytest.raises(CouplingDivergedError) as info:
        predict(problem, transcription=HermiteSimpson(90), coupling=Staggered(relaxation="none"))
    res = info.value.residuals
    assert len(res) >= 7 and res[-1] > res[-2] > res[-3]


def test_vertical_case_is_rest():
    """Sanity of the task itself: hanging at rest, the free fall is rest, the equipment settles to m g / k."""
    problem, ref = thesis_free_fall("vertical")
    assert np.max(np.abs(ref["theta1"] + np.pi / 2)) < 1e-12
    assert abs(ref["smd.r"][-1] - 0.2 * 9.81 / 1000) < 1e-6
    assert not problem.waypoints and problem.final.v == {"theta1": 0.0, "theta2": 0.0}
