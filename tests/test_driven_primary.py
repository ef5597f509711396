"""§3.5: the body driven by a prescribed equipment motion.

Independent reference: the monolithic system (ABA on the grafted tree; CVODES over time).  The
split path solves the body's accelerations and the wrench together (feedthrough), so agreement
at random states to round-off shows the simultaneous solve is exact; agreement over whole runs at
the method's order shows the interpolated stages keep it.
"""

import numpy as np
import pytest

from equipoise import Pendulum, PointMassSpring, RigidPayload, SpringMassDamper, assemble, planar_chain
from equipoise.cases import get_case
from equipoise.driven import SampledMotion, drive_primary, prescribed_load_function
from equipoise.integrate.tableau import TABLEAUX
from equipoise.system.monolithic import SystemFunctions
from equipoise.simulation.run import simulate


def _four_items():
    chain = planar_chain([0.7, 0.5, 0.6], [1.0, 0.8, 0.5])
    return assemble(chain, [SpringMassDamper("smd", "tip1", mass=0.3, k=500, c=5, axis=(0.6, 0.8, 0)),
                            Pendulum("pend", "tip2", mass=0.4, length=0.3, elastic=True, k_rod=800, c_rod=2),
                            PointMassSpring("pack", "tip3", mass=0.5, k=(300, 400, 500), c=1.0),
                            RigidPayload("tool", "tip3", mass=0.7, com=(0.05, 0.02, 0.0),
                                         I_c=np.diag([1e-3, 2e-3, 2.5e-3]))])


def test_prescribed_load_is_exact_at_random_states():
    """With the equipment's (q_e, q̇_e, q̈_e) of the monolithic solution prescribed, the body's
    accelerations and every wrench equal the monolithic ones to 1e-9 relative (round-off of a
    6E × 6E solve); dropping the feedthrough (W taken at the unloaded site accelerations)
    misses by orders of magnitude more."""
    system = _four_items()
    rng = np.random.default_rng(5)
    n, m = system.nq, system.primary.nq
    tau = rng.normal(size=m)
    fns = SystemFunctions(system)
    f = prescribed_load_function(system, tau)
    for _ in range(10):
        x = rng.normal(size=2 * n)
        a, W = (np.asarray(v).ravel() for v in fns.outputs(x, tau))
        u = np.r_[x[m:n], x[n + m:], a[m:]]
        xd, W2 = (np.asarray(v).ravel() for v in f(np.r_[x[:m], x[n:n + m]], u))
        scale = 1 + np.abs(a).max()
        np.testing.assert_allclose(xd[m:], a[:m], rtol=0, atol=1e-9 * scale)
        np.testing.assert_allclose(W2, W, rtol=0, atol=1e-9 * (1 + np.abs(W).max()))


def test_feedthrough_matters():
    """The check above can fail: a wrench computed at the unloaded site acceleration is far off."""
    from equipoise.system.subsystems import PrimarySubsystem
    from equipoise.dynamics.records import AttachmentKinematics

    system = _four_items()
    rng = np.random.default_rng(6)
    n, m = system.nq, system.primary.nq
    x = rng.normal(size=2 * n)
    tau = np.zeros(m)
    a, W = (np.asarray(v).ravel() for v in SystemFunctions(system).outputs(x, tau))
    K0, _ = PrimarySubsystem.of(system).coupling(np.r_[x[:m], x[n:n + m]], tau)
    K0 = np.asarray(K0).ravel()
    e = system.equipment[0]
    s = system.equipment_slice(e.name)
    w_lag = e.wrench(np.r_[x[s], x[n + s.start:n + s.stop]], AttachmentKinematics.from_vector(K0[:24]),
                     a_e=a[s], gravity=system.primary.gravity).to_vector()
    assert np.abs(np.asarray(w_lag).ravel() - W[:6]).max() > 1e-3 * (1 + np.abs(W).max())


@pytest.mark.parametrize("variant", ["intermediate", "horizontal"])
def test_driven_primary_reproduces_the_monolithic_motion(variant):
    """The thesis's arm, 3 s, the monolithic r(t) prescribed, RK4 at dt = 1 ms: θ within 2e-9 rad
    (observed ≤ 6.1e-10, horizontal), θ̇ within 5e-8 rad/s (1.2e-8), force 2e-7 N (4.4e-8)."""
    c = get_case("two-link-smd", variant)
    ref = simulate(c.system, c.x0, t_end=3.0, dt=1e-3, rtol=1e-13, atol=1e-15)
    tr = drive_primary(c.system, c.x0, motion=SampledMotion.from_trajectory(ref, ["smd.r"]))
    for q, tol in (("theta1", 2e-9), ("theta2", 2e-9), ("theta1_dot", 5e-8), ("theta2_dot", 5e-8),
                   ("smd.Fx", 2e-7), ("smd.Fy", 2e-7)):
        assert np.abs(tr[q] - ref[q]).max() < tol, q


@pytest.mark.parametrize("method", ["euler", "heun", "rk3", "rk4"])
def test_driven_primary_reaches_each_methods_order(method):
    """Fitted slope of log max |θ error| over dt = 10, 5, 2.5 ms within 0.35 of the method's order
    (the interpolated equipment motion would cap it at 1 if it were held over the step)."""
    c = get_case("two-link-smd", "intermediate")
    tab = TABLEAUX[method]
    dts, errs = [0.01, 0.005, 0.0025], []
    for dt in dts:
        ref = simulate(c.system, c.x0, t_end=1.0, dt=dt, rtol=1e-13, atol=1e-15)
        tr = drive_primary(c.system, c.x0, motion=SampledMotion.from_trajectory(ref, ["smd.r"]), method=tab)
        errs.append(max(np.abs(tr[q] - ref[q]).max() for q in ("theta1", "theta2")))
    order = float(np.polyfit(np.log(dts), np.log(errs), 1)[0])
    assert abs(order - tab.order) < 0.35, (errs, order)


def test_driven_primary_input_errors():
    c = get_case("two-link-smd", "intermediate")
    t = np.linspace(0.0, 0.1, 11)
    z = np.zeros((1, t.size))
    with pytest.raises(ValueError, match="the equipment has"):
        drive_primary(c.system, c.x0, motion=SampledMotion(t, ("r",), z, z, z))
    with pytest.raises(ValueError, match="x0 has 3 entries"):
        drive_primary(c.system, [0.0, 0.0, 0.0], motion=SampledMotion(t, ("smd.r",), z, z, z))
    with pytest.raises(ValueError, match="tau must be 2 finite"):
        drive_primary(c.system, c.x0, motion=SampledMotion(t, ("smd.r",), z, z, z), tau=[0.0, np.inf])


@pytest.mark.parametrize("items", [[RigidPayload("tool", "tip2", mass=0.5, com=(0.05, 0.0, 0.0),
                                                 I_c=np.diag([1e-3, 2e-3, 2e-3]))], []],
                         ids=["rigid-payload-only", "no-equipment"])
def test_driven_primary_with_no_equipment_coordinates(items):
    """Equipment without coordinates (a rigid payload), or none: the motion has no coordinates,
    the body is loaded by the payload's inertia alone; RK4 at 1 ms against CVODES: θ within 1e-9
    rad (observed 1.6e-11), the wrench within 1e-8 N (observed 3e-10)."""
    system = assemble(planar_chain([1.0, 0.8], [1.0, 0.5]), items)
    x0 = system.initial_state([0.3, 0.1])
    ref = simulate(system, x0, t_end=0.5, dt=1e-3, rtol=1e-12, atol=1e-14)
    tr = drive_primary(system, x0, motion=SampledMotion.from_trajectory(ref, []))
    for q in ("theta1", "theta2"):
        np.testing.assert_allclose(tr[q], ref[q], atol=1e-9)
    for comp in ("Fx", "Fy", "Mz") if items else ():
        np.testing.assert_allclose(tr[f"tool.{comp}"], ref[f"tool.{comp}"], atol=1e-8)
