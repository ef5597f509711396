"""The split subsystems reproduce the monolithic system exactly.

Independent check: the monolithic accelerations come from ABA on the grafted
tree; the split path loads the body alone with the equipment's wrench
(``Q = Jᵀ W`` inside RNEA/ABA) and drives the equipment with the body's site
kinematics.  Agreement to round-off (1e-10 relative) at random states shows
that the wrench record is the complete coupling.
"""

import numpy as np
import pytest

from equipoise import Pendulum, PointMassSpring, RigidPayload, SpringMassDamper, assemble, planar_chain
from equipoise.system.monolithic import SystemFunctions
from equipoise.system.subsystems import EquipmentSubsystem, PrimarySubsystem


def _systems():
    chain = planar_chain([0.7, 0.5, 0.6], [1.0, 0.8, 0.5])
    yield assemble(planar_chain([1.2, 0.9], [1.2, 0.8]), [SpringMassDamper("smd", "tip2", mass=0.2, k=1000, c=30)])
    yield assemble(chain, [SpringMassDamper("smd", "tip1", mass=0.3, k=500, c=5, axis=(0.6, 0.8, 0)),
                           Pendulum("pend", "tip2", mass=0.4, length=0.3, elastic=True, k_rod=800, c_rod=2),
                           PointMassSpring("pack", "tip3", mass=0.5, k=(300, 400, 500), c=1.0),
                           RigidPayload("tool", "tip3", mass=0.7, com=(0.05, 0.02, 0.0),
                                        I_c=np.diag([1e-3, 2e-3, 2.5e-3]))])


@pytest.mark.parametrize("system", list(_systems()), ids=["thesis", "four-items"])
def test_split_equals_monolithic(system):
    rng = np.random.default_rng(1)
    fns = SystemFunctions(system)
    P = PrimarySubsystem.of(system)
    items = [EquipmentSubsystem.of(system, e.name) for e in system.equipment]
    n, m = system.nq, system.primary.nq
    for _ in range(20):
        x = rng.normal(size=2 * n)
        tau = rng.normal(size=m)
        a, W = (np.asarray(v).ravel() for v in fns.outputs(x, tau))
        xp = np.r_[x[:m], x[n:n + m]]
        a_p = np.asarray(P.ode(xp, tau, W)).ravel()[m:]
        np.testing.assert_allclose(a_p, a[:m], rtol=1e-10, atol=1e-10 * (1 + np.abs(a).max()))
        Kv = np.asarray(P.kin(xp, tau, W)).ravel()
        K0, G = P.coupling(xp, tau)
        # site accelerations are affine in the wrenches, with matrix G = J M^-1 J^T
        acc = np.concatenate([Kv[24 * k + 18:24 * k + 24] for k in range(len(items))])
        acc0 = np.concatenate([np.asarray(K0).ravel()[24 * k + 18:24 * k + 24] for k in range(len(items))])
        np.testing.assert_allclose(acc0 + np.asarray(G) @ W, acc, atol=1e-9 * (1 + np.abs(acc).max()))
        for k, (e, sub) in enumerate(zip(system.equipment, items)):
            s = system.equipment_slice(e.name)
            xe = np.r_[x[s], x[n + s.start:n + s.stop]]
            Kk = Kv[24 * k:24 * (k + 1)]
            np.testing.assert_allclose(np.asarray(sub.wrench(xe, Kk)).ravel(), W[6 * k:6 * k + 6],
                                       atol=1e-9 * (1 + np.abs(W).max()))
            if e.nq:
                a_e = np.asarray(sub.ode(xe, Kk)).ravel()[e.nq:]
                np.testing.assert_allclose(a_e, a[s], rtol=1e-9, atol=1e-9 * (1 + np.abs(a).max()))


def test_feedthrough_is_the_wrench_jacobian():
    """``D = ∂W/∂[a; alpha]`` against central differences (the wrench is affine in them: step 1e-3 is exact)."""
    system = next(_systems())
    sub = EquipmentSubsystem.of(system, "smd")
    rng = np.random.default_rng(2)
    xe = rng.normal(size=2)
    Kv = rng.normal(size=24)
    Kv[3:12] = np.eye(3).reshape(-1)
    D = np.asarray(sub.feedthrough(xe, Kv))
    h = 1e-3
    for j in range(6):
        dp, dm = Kv.copy(), Kv.copy()
        dp[18 + j] += h
        dm[18 + j] -= h
        col = (np.asarray(sub.wrench(xe, dp)).ravel() - np.asarray(sub.wrench(xe, dm)).ravel()) / (2 * h)
        np.testing.assert_allclose(D[:, j], col, atol=1e-9)


def test_names_that_are_not_identifiers_build_every_function():
    """Equipment and site names may hold '-', spaces or start with a digit (only '.' is reserved);
    CasADi Function names may not.  Every Function built from them still builds and evaluates,
    and the driven solves agree with the monolithic reference as they do for plain names."""
    from equipoise.dynamics import model_functions
    from equipoise.driven import SampledMotion, drive_primary, drive_secondary
    from equipoise.model import Body, Inertial, Joint, Model, Site
    from equipoise.simulation.run import simulate

    arm = Model("arm", (Body("link", Inertial(1.0, [0.5, 0, 0], np.diag([0, 0.1, 0.1]))),),
                (Joint("theta", "revolute", None, "link"),), (Site("hand-L", "link", [1.0, 0, 0]),))
    assert {"kin_hand-L", "jac_hand-L"} <= set(model_functions(arm))
    system = assemble(arm, [SpringMassDamper("my smd", "hand-L", mass=0.2, k=400, c=4),
                            Pendulum("2nd-pack", "hand-L", mass=0.3, length=0.2)])
    for e in system.equipment:
        sub = EquipmentSubsystem.of(system, e.name)
        assert sub.ode.n_out() == 1 and sub.wrench.n_out() == 1 and sub.feedthrough.n_out() == 1
    x0 = system.initial_state([0.3])
    ref = simulate(system, x0, t_end=0.05, dt=1e-3)
    tr = drive_secondary(system, motion=SampledMotion.from_trajectory(ref, ["theta"]))
    # RK4 at 1 ms (spring pole ~45/s) against CVODES at rtol 1e-10: observed 4e-11, bound 1e-9
    np.testing.assert_allclose(tr["2nd-pack.phi"], ref["2nd-pack.phi"], atol=1e-9)
    np.testing.assert_allclose(tr["my smd.r"], ref["my smd.r"], atol=1e-9)
    one = assemble(arm, [system.equipment[0]])
    ref1 = simulate(one, one.initial_state([0.3]), t_end=0.05, dt=1e-3)
    fr = drive_secondary(one, motion=SampledMotion.from_trajectory(ref1, ["theta"]), method="frozen")
    # the frozen closed form is first order: at 1 ms its error is 1.5e-3 of the motion (observed)
    assert np.max(np.abs(fr["my smd.r"] - ref1["my smd.r"])) < 5e-3 * np.max(np.abs(ref1["my smd.r"]))
    tp = drive_primary(system, x0, motion=SampledMotion.from_trajectory(ref, ["my smd.r", "2nd-pack.phi"]))
    np.testing.assert_allclose(tp["theta"], ref["theta"], atol=1e-9)  # observed 2e-13
