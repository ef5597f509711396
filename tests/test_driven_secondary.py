"""§3.4: the equipment driven by a prescribed primary motion.

Independent references: the thesis's own scalar equation (3.27)–(3.29) integrated by SciPy
(DOP853), the monolithic system (CVODES) for every equipment type, and exact polynomials for the
interpolation.  Orders are fitted slopes of log max error against log step.
"""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from equipoise import Pendulum, PointMassSpring, RigidPayload, SpringMassDamper, assemble, planar_chain
from equipoise.cases import get_case
from equipoise.driven import SampledMotion, UnsupportedEquipmentError, drive_secondary, frozen_coefficients
from equipoise.driven.secondary import site_kinematics_function
from equipoise.simulation.run import simulate

L1, L2, M, K, C, G = 1.2, 0.9, 0.2, 1000.0, 30.0, 9.81


def _order(dts, errs):
    return float(np.polyfit(np.log(dts), np.log(errs), 1)[0])


def _thesis_F(th1, th2, w1, w2, a1, r0=0.0):
    """(3.29), with sin(θ1 + θ2) as the text's erratum says."""
    return (L2 * M * (w1 + w2) ** 2 + L1 * M * w1**2 * np.cos(th2) - L1 * M * a1 * np.sin(th2)
            - M * G * np.sin(th1 + th2) + K * r0)


def test_frozen_coefficients_reduce_to_thesis_3_28_and_3_29():
    """k̄ = k − m(θ̇1+θ̇2)², F = (3.29) at random states of the thesis arm, to 1e-12 relative."""
    arm = planar_chain([L1, L2], [1.2, 0.8])
    kin = site_kinematics_function(arm, "tip2")
    rng = np.random.default_rng(3)
    for r0 in (0.0, 0.04):
        eq = SpringMassDamper("smd", "tip2", mass=M, k=K, c=C, r0=r0)
        for _ in range(20):
            q, v, a = rng.normal(size=2) * 2, rng.normal(size=2) * 3, rng.normal(size=2) * 10
            kbar, F = (float(x) for x in frozen_coefficients(eq, kin(np.r_[q, v, a]), arm.gravity))
            assert kbar == pytest.approx(K - M * (v[0] + v[1]) ** 2, rel=1e-12, abs=1e-12)
            assert F == pytest.approx(_thesis_F(q[0], q[1], v[0], v[1], a[0], r0), rel=1e-12, abs=1e-12)


def _smooth_drive(t):
    """A smooth prescribed arm motion: q, q̇, q̈ (2 × len(t)) in closed form."""
    w1, w2 = 2.1, 3.3
    q = np.array([-np.pi / 4 + 0.6 * np.sin(w1 * t), 0.4 * np.sin(w2 * t + 0.2)])
    v = np.array([0.6 * w1 * np.cos(w1 * t), 0.4 * w2 * np.cos(w2 * t + 0.2)])
    a = np.array([-0.6 * w1**2 * np.sin(w1 * t), -0.4 * w2**2 * np.sin(w2 * t + 0.2)])
    return q, v, a


def _thesis_reference(t_out):
    """r(t) of (3.27) driven by :func:`_smooth_drive`, DOP853 at rtol 1e-12 (no kernel involved)."""
    def rhs(t, x):
        q, v, a = _smooth_drive(np.array([t]))
        kbar = K - M * (v[0, 0] + v[1, 0]) ** 2
        F = _thesis_F(q[0, 0], q[1, 0], v[0, 0], v[1, 0], a[0, 0])
        return [x[1], (F - C * x[1] - kbar * x[0]) / M]

    sol = solve_ivp(rhs, (0.0, t_out[-1]), [0.0, 0.0], method="DOP853", rtol=1e-12, atol=1e-15, t_eval=t_out)
    return sol.y[0]


@pytest.fixture(scope="module")
def thesis_system():
    return assemble(planar_chain([L1, L2], [1.2, 0.8]), [SpringMassDamper("smd", "tip2", mass=M, k=K, c=C)])


def test_convergence_orders_on_a_smooth_drive(thesis_system):
    """Frozen: first order (fitted slope in [0.9, 1.1]); integrated RK4: fitted slope ≥ 3.5.

    The reference is the thesis's scalar equation, so this also checks the kernel's driven SMD
    against (3.27) over a whole run.
    """
    dts = [0.01, 0.005, 0.0025, 0.00125]
    errs = {"frozen": [], "integrated": []}
    for dt in dts:
        t = np.linspace(0.0, 1.0, int(round(1.0 / dt)) + 1)
        motion = SampledMotion(t, ("theta1", "theta2"), *_smooth_drive(t))
        ref = _thesis_reference(t)
        for s in errs:
            tr = drive_secondary(thesis_system, motion=motion, method="frozen" if s == "frozen" else "rk4")
            errs[s].append(np.abs(tr["smd.r"] - ref).max())
    p_frozen, p_rk4 = _order(dts, errs["frozen"]), _order(dts, errs["integrated"])
    assert 0.9 <= p_frozen <= 1.1, (errs, p_frozen)
    assert p_rk4 >= 3.5, (errs, p_rk4)
    assert errs["integrated"][-1] < 1e-3 * errs["frozen"][-1]


@pytest.fixture(scope="module")
def horizontal():
    c = get_case("two-link-smd", "horizontal")
    ref = simulate(c.system, c.x0, t_end=3.0, dt=1e-3, rtol=1e-13, atol=1e-15)
    return c, ref


def test_driven_secondary_reproduces_the_monolithic_solution(horizontal):
    """Horizontal case, 3 s, dt = 1 ms, the monolithic primary motion as the drive.

    Integrated (RK4): r within 1e-8 m (observed 1.9e-9), ṙ 1e-6, r̈ 1e-4, force 2.5e-5 N;
    frozen: first order, so halving the step halves the error (ratio in [1.8, 2.2]).
    """
    c, ref = horizontal
    motion = SampledMotion.from_trajectory(ref, ("theta1", "theta2"))
    tr = drive_secondary(c.system, motion=motion, method="rk4")
    for q, tol in (("smd.r", 1e-8), ("smd.r_dot", 1e-6), ("smd.r_ddot", 1e-4), ("smd.Fx", 2.5e-5),
                   ("smd.Fy", 2.5e-5), ("smd.Mz", 2e-7)):
        assert np.abs(tr[q] - ref[q]).max() < tol, q
    coarse = SampledMotion(ref.time[::2], motion.names, motion.q[:, ::2], motion.v[:, ::2], motion.a[:, ::2])
    e1 = np.abs(drive_secondary(c.system, motion=motion, method="frozen")["smd.r"] - ref["smd.r"]).max()
    e2 = np.abs(drive_secondary(c.system, motion=coarse, method="frozen")["smd.r"] - ref["smd.r"][::2]).max()
    assert 1.8 <= e2 / e1 <= 2.2, (e1, e2)


def _arm_with(items):
    return assemble(planar_chain([0.7, 0.5], [1.0, 0.8]), items)


def test_pendulum_with_the_integrated_solver():
    """Generic equipment: an elastic pendulum (hinge and rod) driven by the monolithic arm motion.

    Each coordinate reaches RK4's order (fitted ≥ 3.5) and 1e-6 at dt = 2.5 ms; the frozen solver
    refuses it with a clear error.
    """
    pend = Pendulum("pend", "tip2", mass=0.4, length=0.3, c_hinge=0.02, elastic=True, k_rod=800, c_rod=2)
    system = _arm_with([pend])
    x0 = system.initial_state([-0.3, 0.4])
    dts = [0.01, 0.005, 0.0025]
    errs = {q: [] for q in ("pend.phi", "pend.s", "pend.phi_dot", "pend.Fx", "pend.Fy")}
    for dt in dts:
        ref = simulate(system, x0, t_end=1.0, dt=dt, rtol=1e-13, atol=1e-15)
        tr = drive_secondary(system, motion=SampledMotion.from_trajectory(ref, system.primary.coordinate_names))
        for q in errs:
            errs[q].append(np.abs(tr[q] - ref[q]).max())
    for q, e in errs.items():
        assert _order(dts, e) >= 3.5, (q, e)
    assert errs["pend.phi"][-1] < 1e-6 and errs["pend.s"][-1] < 1e-6
    with pytest.raises(UnsupportedEquipmentError, match="pendulum"):
        drive_secondary(system, motion=SampledMotion.from_trajectory(ref, system.primary.coordinate_names),
                        method="frozen")


def test_several_items_on_several_sites():
    """SMD on link 1 (oblique axis), a 3D spring pack and a rigid payload on link 2: every item
    driven separately matches the monolithic system, to 3e-9 m at dt = 1 ms (observed 3e-10).

    The payload has no states: its wrench depends on the site kinematics alone, which come from
    the reference's own samples, so it agrees to round-off (1e-12 N)."""
    items = [SpringMassDamper("smd", "tip1", mass=0.3, k=500, c=5, axis=(0.6, 0.8, 0)),
             PointMassSpring("pack", "tip2", mass=0.5, k=(300, 400, 500), c=1.0),
             RigidPayload("tool", "tip2", mass=0.7, com=(0.05, 0.02, 0.0), I_c=np.diag([1e-3, 2e-3, 2.5e-3]))]
    system = _arm_with(items)
    x0 = system.initial_state([0.2, -0.5])
    ref = simulate(system, x0, t_end=0.5, dt=1e-3, rtol=1e-13, atol=1e-15)
    tr = drive_secondary(system, motion=SampledMotion.from_trajectory(ref, system.primary.coordinate_names))
    for q in ("smd.r", "pack.x", "pack.y", "pack.z"):
        assert np.abs(tr[q] - ref[q]).max() < 3e-9, q
    for q in ("tool.Fx", "tool.Fy", "tool.Mz"):
        assert np.abs(tr[q] - ref[q]).max() < 1e-12, q


def test_hermite_interpolation_orders():
    """Quintic Hermite at interior points: q, q̇, q̈ errors fall as h⁶, h⁵, h⁴ (fitted ≥ 5.7, 4.7, 3.7)."""
    f = (lambda t: np.sin(3 * t) + np.exp(0.5 * t), lambda t: 3 * np.cos(3 * t) + 0.5 * np.exp(0.5 * t),
         lambda t: -9 * np.sin(3 * t) + 0.25 * np.exp(0.5 * t))
    hs = [0.2, 0.1, 0.05]
    for c in (0.5, 0.3):
        errs = []
        for h in hs:
            t = np.arange(0.0, 2.0 + h / 2, h)
            mo = SampledMotion(t, ("x",), f[0](t)[None], f[1](t)[None], f[2](t)[None])
            got = mo.at_fraction(c)
            tc = t[:-1] + c * h
            errs.append([np.abs(g[0] - fk(tc)).max() for g, fk in zip(got, f)])
        errs = np.array(errs)
        for d, p_min in enumerate((5.7, 4.7, 3.7)):
            assert _order(hs, errs[:, d]) >= p_min, (c, d, errs[:, d])
    exact = SampledMotion(np.array([0.0, 1.0]), ("x",), [[1.0, 2.0]], [[0.0, 0.5]], [[1.0, -1.0]])
    np.testing.assert_array_equal(exact.at_fraction(1.0)[0], [[2.0]])


def test_motion_and_solver_errors(thesis_system):
    t = np.linspace(0.0, 0.1, 11)
    with pytest.raises(ValueError, match="strictly increasing"):
        SampledMotion(t[::-1], ("theta1", "theta2"), *_smooth_drive(t))
    motion = SampledMotion(t, ("theta1", "theta2"), *_smooth_drive(t))
    with pytest.raises(ValueError, match="unknown fixed-step method"):
        drive_secondary(thesis_system, motion=motion, method="midpoint")
    wrong = SampledMotion(t, ("a", "b"), *_smooth_drive(t))
    with pytest.raises(ValueError, match="the primary has"):
        drive_secondary(thesis_system, motion=wrong)
    with pytest.raises(ValueError, match=r"x0 names no item 'smdd'"):  # a typo is not ignored
        drive_secondary(thesis_system, {"smdd": np.array([0.01, 0.0])}, motion=motion)
    with pytest.raises(ValueError, match="x0 of 'smd'"):
        drive_secondary(thesis_system, {"smd": np.array([0.01, 0.0, 0.0])}, motion=motion)
