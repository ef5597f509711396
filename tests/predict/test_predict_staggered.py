"""Staggered coupling: its re-simulation, its divergence on heavy equipment, and typed failures.

Documented behaviour (docs/prediction.md): on the lift task with a 2 kg
spring-mass-damper the unrelaxed iteration diverges for either exchange (the
equipment's inertia is comparable to the arm's effective inertia at the
tip, the added-mass instability of partitioned schemes); with 1 kg the
state exchange stalls unrelaxed and converges with fixed or Aitken
relaxation, both to the same fixed point.
"""

import numpy as np
import pytest

from equipoise.cases import get_case
from equipoise.prediction import (CouplingDivergedError, CouplingError, HermiteSimpson, SolverFailedError, Staggered,
                               predict)
from equipoise.prediction.staggered import EquipmentResimulation
from equipoise.prediction.tasks import lift_problem, lift_system, reference_free_fall
from equipoise.prediction.transcription import Interpolant, hermite


def test_resimulation_reproduces_the_monolithic_equipment():
    """Driven by the monolithic reference's body motion, RK4 re-simulation reproduces CVODES's r(t).

    Body kinematics: cubic Hermite through the 0.5 ms reference; RK4 at 0.625 ms (4 substeps of
    2.5 ms).  Compared at the steps that are reference samples (no interpolation of the reference).
    """
    case = get_case("two-link-smd", "horizontal")
    ref = reference_free_fall(case.system, case.x0, dt=5e-4)
    Q = np.array([ref["theta1"], ref["theta2"]])
    V = np.array([ref["theta1_dot"], ref["theta2_dot"]])
    A = np.array([ref["theta1_ddot"], ref["theta2_ddot"]])

    def body(t):
        q, _ = hermite(ref.time, Q, V, t)
        v, a = hermite(ref.time, V, A, t)
        return q, v, a, None

    samples = np.linspace(0, 0.9, 361)
    rs = EquipmentResimulation(case.system, 4).run(Interpolant(body, 0.9), samples, {"smd": np.zeros(2)})
    r_ref = np.interp(rs.t, ref.time, ref["smd.r"])
    on = np.abs(rs.t / 5e-4 - np.round(rs.t / 5e-4)) < 1e-6  # the steps that are reference samples
    assert np.max(np.abs(rs.X[0, on] - r_ref[on])) < 1e-9  # measured 4e-11 m
    W_ref = np.array([np.interp(rs.t, ref.time, ref[f"smd.{c}"]) for c in ("Fx", "Fy")])
    # the wrench: k r plus the inertial terms, with the interpolated body acceleration (measured 9e-8 N)
    assert np.max(np.abs(rs.W[:2, on] - W_ref[:, on])) < 1e-6


@pytest.mark.parametrize("exchange", ["wrench", "state"])
def test_heavy_equipment_diverges_unrelaxed(exchange):
    problem = lift_problem(lift_system(mass=2.0, k=1e3))
    with pytest.raises(CouplingDivergedError) as info:
        predict(problem, transcription=HermiteSimpson(30), coupling=Staggered(exchange=exchange, relaxation="none"))
    res = info.value.residuals
    assert len(res) >= 3 and res[-1] > 10 * res[0]


def test_relaxation_converges_where_the_plain_iteration_stalls():
    problem = lift_problem(lift_system(mass=1.0, k=1e3))
    base = predict(problem, transcription=HermiteSimpson(50), starts=4, perturbation=1.0)
    with pytest.raises(CouplingError):
        predict(problem, transcription=HermiteSimpson(50), guess=base.trajectory,
                coupling=Staggered(exchange="state", relaxation="none", max_iterations=25))
    fixed = predict(problem, transcription=HermiteSimpson(50), guess=base.trajectory,
                    coupling=Staggered(exchange="state", relaxation="fixed", omega=0.5))
    aitken = predict(problem, transcription=HermiteSimpson(50), guess=base.trajectory,
                     coupling=Staggered(exchange="state", relaxation="aitken"))
    # one fixed point, whichever relaxation finds it (tolerance 1e-8 on the states: 1e-6 relative effort)
    assert abs(fixed.objective - aitken.objective) < 1e-6 * aitken.objective
    assert aitken.objective > base.objective + 1.0  # and it is not the coupled optimum
    assert len(aitken.omega_history) == aitken.coupling_iterations


def test_solver_failure_is_typed():
    """Torque limits too small to lift the arm: IPOPT reports infeasibility, with its statistics."""
    problem = lift_problem()
    from dataclasses import replace

    tight = replace(problem, torque_limits={"theta1": 0.5, "theta2": 0.5})
    with pytest.raises(SolverFailedError) as info:
        predict(tight, transcription=HermiteSimpson(20))
    assert info.value.return_status in ("Infeasible_Problem_Detected", "Restoration_Failed")
    assert info.value.stats["iter_count"] > 0 and info.value.stats["success"] is False


def test_staggered_options_are_validated():
    with pytest.raises(ValueError, match="relaxation"):
        Staggered(relaxation="magic")
    with pytest.raises(ValueError, match="substeps"):
        Staggered(substeps=3)
