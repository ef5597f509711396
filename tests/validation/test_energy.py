"""Energy and power balance of the monolithic reference.

* Conservative runs (no damper, no torque): the total energy of the adaptive
  reference (CVODES at rtol 1e-10) stays constant to < 1e-8 relative over the
  3 s of the thesis's two-link + SMD case, from all three initial positions,
  both as reported in ``meta["energy"]`` and recomputed here from the saved
  trajectory.
* Damped runs: the energy lost equals the dissipated work, computed here from
  the saved trajectory (``Σ c q̇²`` integrated with Boole's rule, order 6, on
  the output grid) rather than trusting the run's built-in quadrature.
* Constant torque: the input work is ``τᵀ (q(t) - q(0))`` exactly.
* Power balance, symbolically: ``dE/dt = ∇E · ẋ = -P_diss + τᵀ v`` at random
  states and torques.

Scale of the energy errors: ``max(|E(0)|, max T)`` (as ``meta["energy"]``).
Tolerances: 1e-8 relative for the runs, set by the integrator's rtol 1e-10
accumulated over ~7000 steps (measured ≤ 1.3e-9) and by Boole's rule on a
0.5 ms grid, whose error ``~ h⁶ (2ω)⁶`` for the SMD's ω ≈ 71 rad/s is ~1e-10
relative; 1e-10 for the symbolic power balance, which is exact but for
rounding.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

import equipoise as eq
from equipoise.cases.builtin import INITIAL_ANGLES, SMD_PARAMETERS
from equipoise.model import planar_chain
from equipoise.model.random_tree import random_tree
from equipoise.system.monolithic import SystemFunctions

T_END, DT = 3.0, 5e-4


def two_link_smd(*, c: float, joint_damping=None) -> eq.System:
    prim = planar_chain([1.2, 0.9], [1.2, 0.8], name="two-link", damping=joint_damping)
    return eq.assemble(prim, [eq.SpringMassDamper("smd", "tip2", **{**SMD_PARAMETERS, "c": c})])


def states(system: eq.System, traj: eq.Trajectory) -> np.ndarray:
    """``[q; v]`` on the output grid, read back from the trajectory's named columns."""
    names = system.coordinate_names
    return np.vstack([traj.columns[c] for c in names] + [traj.columns[c + "_dot"] for c in names])


def energy_on_grid(system: eq.System, traj: eq.Trajectory):
    T, V, _ = SystemFunctions(system).energy.map(traj.time.size)(states(system, traj))
    T, V = np.asarray(T, float).ravel(), np.asarray(V, float).ravel()
    return T + V, max(abs(T[0] + V[0]), float(np.max(np.abs(T))))


def boole_cumulative(f: np.ndarray, h: float) -> np.ndarray:
    """∫ f on a uniform grid at every 4th point (Boole's rule, error O(h⁶)); ``f.size - 1`` divisible by 4."""
    assert (f.size - 1) % 4 == 0
    blocks = 2 * h / 45 * (7 * f[:-1:4] + 32 * f[1::4] + 12 * f[2::4] + 32 * f[3::4] + 7 * f[4::4])
    return np.r_[0.0, np.cumsum(blocks)]


def dissipated_power_from_columns(system: eq.System, traj: eq.Trajectory) -> np.ndarray:
    """``Σ c q̇²`` over every damped coordinate, from the trajectory's ``_dot`` columns."""
    P = np.zeros(traj.time.size)
    for j in system.model.coordinate_joints:
        if j.spring is not None and j.spring.c:
            P += j.spring.c * traj.columns[j.name + "_dot"] ** 2
    return P


@pytest.mark.parametrize("variant", INITIAL_ANGLES)
def test_conservative_energy_drift(variant):
    system = two_link_smd(c=0.0)
    traj = eq.simulate(system, system.initial_state([INITIAL_ANGLES[variant], 0.0]), t_end=T_END, dt=DT,
                       method="reference")
    reported = traj.meta["energy"]
    assert reported["dissipated_J"] == 0.0 and reported["input_work_J"] == 0.0
    assert reported["max_rel_balance_error"] < 1e-8, reported
    E, scale = energy_on_grid(system, traj)
    drift = float(np.max(np.abs(E - E[0]))) / scale
    assert drift < 1e-8, f"{variant}: energy drift {drift:.2e} relative (scale {scale:.3g} J)"
    # the motion is not trivial: the SMD oscillates (from "vertical" the links stay hanging)
    assert np.ptp(traj.columns["smd.r"]) > 1e-3


@pytest.mark.parametrize(("variant", "joint_damping"), [("vertical", None), ("intermediate", None),
                                                        ("horizontal", None), ("intermediate", [0.5, 0.3])])
def test_energy_lost_equals_dissipated_work(variant, joint_damping):
    system = two_link_smd(c=SMD_PARAMETERS["c"], joint_damping=joint_damping)
    traj = eq.simulate(system, system.initial_state([INITIAL_ANGLES[variant], 0.0]), t_end=T_END, dt=DT,
                       method="reference")
    E, scale = energy_on_grid(system, traj)
    W = boole_cumulative(dissipated_power_from_columns(system, traj), DT)
    lost = E[0] - E[::4]
    assert W[-1] > 1e-3, "the run dissipates next to nothing: the check would be empty"
    err = float(np.max(np.abs(lost - W))) / scale
    assert err < 1e-8, f"energy lost vs dissipated work (Boole on the grid): {err:.2e} relative"
    built_in = traj.meta["energy"]["dissipated_J"]
    assert abs(built_in - W[-1]) < 1e-8 * scale, (built_in, W[-1])


def test_input_work_of_a_constant_torque():
    """With ``c = 0`` and constant ``τ``, ``E(t) - E(0) = τᵀ (q(t) - q(0))``: no quadrature at all."""
    system = two_link_smd(c=0.0)
    tau = np.array([3.0, -1.5])
    traj = eq.simulate(system, system.initial_state([INITIAL_ANGLES["intermediate"], 0.0]), t_end=T_END,
                       dt=DT, method="reference", tau=tau)
    E, scale = energy_on_grid(system, traj)
    q = np.vstack([traj.columns["theta1"], traj.columns["theta2"]])
    work = tau @ (q - q[:, :1])
    err = float(np.max(np.abs(E - E[0] - work))) / scale
    assert err < 1e-8, f"E(t) - E(0) vs tau^T (q(t) - q(0)): {err:.2e} relative"
    assert abs(traj.meta["energy"]["input_work_J"] - work[-1]) < 1e-8 * scale


def _systems():
    prim = random_tree(np.random.default_rng(21), 4, p_fixed=0.25, springs=True)
    rng = np.random.default_rng(22)
    items = [eq.Pendulum("pend", "s1_0", mass=0.5, length=0.4, axis=rng.normal(size=3), k_hinge=3.0,
                         c_hinge=0.2, elastic=True, k_rod=80.0, c_rod=0.7),
             eq.PointMassSpring("pms", "s2_0", mass=0.4, k=[10.0, 20.0, 30.0], c=[0.1, 0.2, 0.3]),
             eq.RigidPayload("load", "s3_0", mass=1.5, com=[0.1, 0.2, 0.0], I_c=np.diag([0.02, 0.03, 0.04]))]
    return {"two-link-smd-damped": two_link_smd(c=30.0, joint_damping=[0.5, 0.3]),
            "random-tree-equipment": eq.assemble(prim, items)}


@pytest.mark.parametrize("name", ["two-link-smd-damped", "random-tree-equipment"])
def test_power_balance_symbolic(name):
    """``dE/dt`` by the chain rule along the ODE equals ``-P_diss + τᵀ v``: at random states, exactly."""
    system = _systems()[name]
    fns = SystemFunctions(system)
    n, m = system.nq, system.primary.nq
    x, tau = ca.SX.sym("x", 2 * n), ca.SX.sym("tau", m)
    T, V, P = fns.energy(x)
    dE = ca.jtimes(T + V, x, fns.ode(x, tau))
    terms = ca.Function("power", [x, tau], [dE, -P, ca.dot(tau, x[n:n + m]), ca.jtimes(T, x, fns.ode(x, tau))])
    rng = np.random.default_rng(23)
    for _ in range(5):
        xv = np.r_[rng.uniform(-1.0, 1.0, n), rng.normal(size=n)]
        dE_v, mP, pin_, dT = (float(v) for v in terms(xv, rng.normal(size=m)))
        scale = max(1.0, abs(dT), abs(mP), abs(pin_))
        assert abs(dE_v - (mP + pin_)) <= 1e-10 * scale, (dE_v, mP, pin_)
        assert mP < 0, "the dampers must dissipate at a moving state"


def test_default_reference_keeps_an_undamped_run_s_energy_over_10_s():
    """The default tolerances (rtol 1e-12, atol 1e-14): 3.0e-10 relative over 10 s of the undamped
    horizontal case (rtol 1e-10 drifted 1.4e-8, 1e-11 2.2e-9)."""
    system = two_link_smd(c=0.0)
    traj = eq.simulate(system, system.initial_state([INITIAL_ANGLES["horizontal"], 0.0]), t_end=10.0, dt=1e-3)
    E, scale = energy_on_grid(system, traj)
    assert np.max(np.abs(E - E[0])) / scale < 1e-9
    assert traj.meta["solver"]["rtol"] == 1e-12 and traj.meta["solver"]["atol"] == 1e-14
