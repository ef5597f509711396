"""The equipoise kernel against Pinocchio on random 3D trees.

Pinocchio is an independent implementation of the same algorithms (C++,
its own joint models and frame conventions), so agreement to rounding error
on random trees checks the kernel and the export at once: joint placements,
unaligned revolute/prismatic axes, fixed joints (merged into the parent's
inertia), inertias about the centre of mass, gravity, site wrenches, a moving
base, site Jacobians and site kinematics.

Tolerance: 1e-9 relative to the scale of each quantity (1e-8 for the
derivatives).  Both sides are double-precision O(N) recursions, so the
differences are rounding: ~1e-15 relative for CRBA, RNEA, kinematics and
Jacobians; ABA's result carries the conditioning of M (up to ~4e2 on these
trees), measured ≤ 5e-14, so more than four orders of margin.  A wrong sign,
axis, placement or frame gives errors of order one.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import casadi as ca
import numpy as np
import pytest

pin = pytest.importorskip("pinocchio")

from equipoise import Pendulum, PointMassSpring, RigidPayload, SpringMassDamper, assemble  # noqa: E402
from equipoise.cases import get_case  # noqa: E402
from equipoise.dynamics import kernel as K  # noqa: E402
from equipoise.export.pinocchio import to_pinocchio  # noqa: E402
from equipoise.model.random_tree import random_rotation, random_tree  # noqa: E402
from equipoise.dynamics.records import KIN_SIZE, AttachmentKinematics, Wrench  # noqa: E402

TOL = 1e-9


def assert_close(actual, expected, what: str, tol: float = TOL):
    actual, expected = np.asarray(actual, float), np.asarray(expected, float)
    scale = max(1.0, float(np.max(np.abs(expected), initial=0.0)))
    err = float(np.max(np.abs(actual - expected), initial=0.0))
    assert err <= tol * scale, f"{what}: max error {err:.3e} > {tol:g} x scale {scale:.3g}"


def _tree_with_equipment(seed: int):
    """A random primary tree carrying one item of every equipment type, assembled."""
    prim = random_tree(np.random.default_rng(seed), 4, p_fixed=0.0, sites_per_body=1)
    rng = np.random.default_rng(seed + 100)
    eq = [SpringMassDamper("smd", "s1_0", mass=0.3, k=100.0, c=1.0, axis=rng.normal(size=3)),
          Pendulum("pend", "s2_0", mass=0.5, length=0.4, axis=rng.normal(size=3), elastic=True, k_rod=50.0),
          PointMassSpring("pms", "s3_0", mass=0.4, k=[10.0, 20.0, 30.0], c=0.5, rest=[0.1, 0.0, 0.2]),
          RigidPayload("load", "s0_0", mass=1.5, com=[0.1, 0.2, 0.0], I_c=np.diag([0.02, 0.03, 0.04]))]
    return assemble(prim, eq).model


def _models():
    out = {}
    for seed, n, p_fixed in ((0, 1, 0.0), (1, 3, 0.2), (2, 5, 0.2), (3, 7, 0.3), (4, 9, 0.2), (5, 12, 0.5)):
        out[f"random{n}-seed{seed}"] = random_tree(np.random.default_rng(seed), n, p_fixed=p_fixed,
                                                   sites_per_body=2)
    # a welded root, a chain of two fixed joints between moving ones, and a fixed leaf
    out["fixed-chains"] = random_tree(
        np.random.default_rng(7), 7, kinds=["fixed", "revolute", "fixed", "fixed", "prismatic", "revolute", "fixed"],
        parents=[-1, 0, 1, 2, 3, 0, 5], sites_per_body=1)
    out["equipment"] = _tree_with_equipment(8)
    out["two-link-smd"] = get_case("two-link-smd", "intermediate").system.model
    return out


MODELS = _models()


@dataclass(frozen=True, eq=False)
class KernelFns:
    """The equipoise side, compiled once per model: symbolic site wrenches and base motion as inputs."""

    model: object

    @cached_property
    def ex(self):
        return to_pinocchio(self.model)

    @cached_property
    def ex_free(self):
        return to_pinocchio(self.model, free_base=True)

    @cached_property
    def _sym(self):
        n, ns = self.model.nv, len(self.model.sites)
        q, v, a = (ca.SX.sym(s, n) for s in "qva")
        w = ca.SX.sym("w", 6 * ns)
        return q, v, a, w, _site_wrenches(self.model, w)

    @cached_property
    def dynamics(self) -> ca.Function:
        q, v, a, w, wr = self._sym
        m = self.model
        return ca.Function("dyn", [q, v, a, w], [K.crba(m, q), K.rnea(m, q, v, a), K.aba(m, q, v, a),
                                                 K.rnea(m, q, v, a, wrenches=wr), K.aba(m, q, v, a, wrenches=wr),
                                                 K.kinetic_energy(m, q, v), K.potential_energy(m, q)])

    @cached_property
    def sites(self) -> ca.Function:
        q, v, a, _, _ = self._sym
        outs = []
        for s in self.model.sites:
            outs += [K.site_kinematics(self.model, s.name, q, v, a).to_vector(), K.site_jacobian(self.model, s.name, q)]
        return ca.Function("sites", [q, v, a], outs)

    @cached_property
    def sites_one_pass(self) -> ca.Function:
        """Every site from one forward pass at ``(q, v, a)``, and every site from ABA's own pass at ``(q, v, tau)``.

        The second reads the bodies' accelerations that ABA computed on a
        gravity base, with gravity taken out again; its ``qdd`` is returned too.
        """
        q, v, a, w, wr = self._sym
        m, names = self.model, [s.name for s in self.model.sites]
        one = K.sites_kinematics(m, K.forward_kinematics(m, q, v, a), names)
        qdd, fk = K.forward_dynamics_kinematics(m, q, v, a, wrenches=wr)
        from_aba = K.sites_kinematics(m, fk, names)
        return ca.Function("sites1", [q, v, a, w], [ca.vertcat(*[k.to_vector() for k in one]),
                                                    ca.vertcat(*[k.to_vector() for k in from_aba]), qdd])

    @cached_property
    def moving_base(self) -> ca.Function:
        """rnea (tau, base force), aba and kinetic energy with the base moving as a site does."""
        q, v, a, w, wr = self._sym
        m, kin = self.model, ca.SX.sym("kin", KIN_SIZE)
        base = K.Base.from_site(AttachmentKinematics.from_vector(kin))
        tau, f0 = K.rnea(m, q, v, a, wrenches=wr, base=base, return_base_force=True)
        return ca.Function("mb", [q, v, a, w, kin], [tau, f0, K.aba(m, q, v, a, wrenches=wr, base=base),
                                                     K.kinetic_energy(m, q, v, base=base)])


FNS = {name: KernelFns(m) for name, m in MODELS.items()}


def _state(model, seed: int):
    rng = np.random.default_rng(1000 + seed)
    n, ns = model.nv, len(model.sites)
    return (rng.uniform(-np.pi, np.pi, n), rng.normal(size=n), rng.normal(size=n), rng.normal(size=6 * ns))


def _setup(name: str, seed: int, *, free_base: bool = False):
    """The kernel's Functions, the export, fresh Pinocchio data and a random state for one model."""
    f, model = FNS[name], MODELS[name]
    ex = f.ex_free if free_base else f.ex
    return f, model, ex, ex.model, ex.model.createData(), _state(model, seed)


def _site_wrenches(model, w):
    return {s.name: Wrench.from_vector(w[6 * k:6 * k + 6]) for k, s in enumerate(model.sites)}


def _sym_matrix(M):
    """Pinocchio's CRBA fills the upper triangle only."""
    M = np.asarray(M)
    return np.triu(M) + np.triu(M, 1).T


@pytest.mark.parametrize("seed", range(3))
@pytest.mark.parametrize("name", MODELS)
def test_mass_matrix_rnea_aba_energy(name, seed):
    f, model, ex, pm, data, (q, v, a, w) = _setup(name, seed)
    M, tau, acc, tau_w, acc_w, T, V = (np.asarray(x, float) for x in f.dynamics(q, v, a, w))
    qp, vp, ap = ex.q_to_pin(q), ex.v_to_pin(v), ex.v_to_pin(a)
    idx = ex.v_index
    assert_close(M, _sym_matrix(pin.crba(pm, data, qp))[np.ix_(idx, idx)], "CRBA M(q)")
    assert_close(tau.ravel(), ex.v_from_pin(pin.rnea(pm, data, qp, vp, ap)), "RNEA tau")
    # aba's third argument is tau: reuse the random a as an applied force
    assert_close(acc.ravel(), ex.v_from_pin(pin.aba(pm, data, qp, vp, ap)), "ABA qdd")
    pin.forwardKinematics(pm, data, qp, vp)
    fext = ex.fext(data, _site_wrenches(model, w))
    assert_close(tau_w.ravel(), ex.v_from_pin(pin.rnea(pm, data, qp, vp, ap, fext)), "RNEA tau with site wrenches")
    assert_close(acc_w.ravel(), ex.v_from_pin(pin.aba(pm, data, qp, vp, ap, fext)), "ABA qdd with site wrenches")
    assert_close(T, pin.computeKineticEnergy(pm, data, qp, vp), "kinetic energy")
    # Pinocchio leaves out bodies welded to the world (merged into the universe's inertia);
    # equipoise counts them: a constant, added back here.
    I0 = pm.inertias[0]
    V_welded = -I0.mass * float(np.dot(pm.gravity.linear, I0.lever))
    # Pinocchio has no joint springs: their energy is added in closed form, k (q - q0)² / 2.
    V_springs = sum(0.5 * j.spring.k * (q[k] - j.spring.q0) ** 2
                    for k, j in enumerate(model.coordinate_joints) if j.spring is not None)
    assert_close(V, pin.computePotentialEnergy(pm, data, qp) + V_welded + V_springs, "potential energy")


@pytest.mark.parametrize("seed", range(2))
@pytest.mark.parametrize("name", MODELS)
def test_site_kinematics_and_jacobians(name, seed):
    f, model, ex, pm, data, (q, v, a, _) = _setup(name, seed)
    qp = ex.q_to_pin(q)
    pin.forwardKinematics(pm, data, qp, ex.v_to_pin(v), ex.v_to_pin(a))
    pin.updateFramePlacements(pm, data)
    pin.computeJointJacobians(pm, data, qp)
    LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    outs = f.sites(q, v, a)
    for k, s in enumerate(model.sites):
        kin = AttachmentKinematics.from_vector(np.asarray(outs[2 * k], float))
        J = np.asarray(outs[2 * k + 1], float)
        fid = ex.site_frames[s.name]
        oMf = data.oMf[fid]
        vel = pin.getFrameVelocity(pm, data, fid, LWA)
        acc = pin.getFrameClassicalAcceleration(pm, data, fid, LWA)
        Jp = np.reshape(pin.getFrameJacobian(pm, data, fid, LWA), (6, pm.nv))[:, ex.v_index]
        assert_close(kin.p_WS, oMf.translation, f"{s.name} p_WS")
        assert_close(kin.R_WS, oMf.rotation, f"{s.name} R_WS")
        assert_close(kin.v_WS, vel.linear, f"{s.name} v_WS")
        assert_close(kin.w_WS, vel.angular, f"{s.name} w_WS")
        assert_close(kin.a_WS, acc.linear, f"{s.name} a_WS (classical)")
        assert_close(kin.alpha_WS, acc.angular, f"{s.name} alpha_WS")
        assert_close(J, np.vstack([Jp[3:], Jp[:3]]), f"{s.name} site Jacobian [J_w; J_v]")


@pytest.mark.parametrize("seed", range(2))
@pytest.mark.parametrize("name", MODELS)
def test_sites_from_one_forward_pass(name, seed):
    """All sites read from one pass equal the per-site passes (1e-14), and Pinocchio's frames.

    Also the sites read from ABA's own pass (``forward_dynamics_kinematics``):
    Pinocchio's frames at the accelerations ABA returned.
    """
    f, model, ex, pm, data, (q, v, a, w) = _setup(name, seed)
    one, from_aba, qdd = (np.asarray(o, float).ravel() for o in f.sites_one_pass(q, v, a, w))
    per_site = f.sites(q, v, a)
    qp = ex.q_to_pin(q)
    LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    for k, s in enumerate(model.sites):
        rows = slice(KIN_SIZE * k, KIN_SIZE * (k + 1))
        assert_close(one[rows], np.asarray(per_site[2 * k], float).ravel(), f"{s.name}: one pass vs per site", 1e-14)
    pin.forwardKinematics(pm, data, qp, ex.v_to_pin(v), ex.v_to_pin(qdd))
    pin.updateFramePlacements(pm, data)
    for k, s in enumerate(model.sites):
        kin = AttachmentKinematics.from_vector(from_aba[KIN_SIZE * k:KIN_SIZE * (k + 1)])
        fid = ex.site_frames[s.name]
        vel = pin.getFrameVelocity(pm, data, fid, LWA)
        acc = pin.getFrameClassicalAcceleration(pm, data, fid, LWA)
        assert_close(kin.p_WS, data.oMf[fid].translation, f"{s.name} p_WS from ABA's pass")
        assert_close(kin.R_WS, data.oMf[fid].rotation, f"{s.name} R_WS from ABA's pass")
        assert_close(kin.v_WS, vel.linear, f"{s.name} v_WS from ABA's pass")
        assert_close(kin.w_WS, vel.angular, f"{s.name} w_WS from ABA's pass")
        assert_close(kin.a_WS, acc.linear, f"{s.name} a_WS from ABA's pass")
        assert_close(kin.alpha_WS, acc.angular, f"{s.name} alpha_WS from ABA's pass")


@pytest.mark.parametrize("name", ["random5-seed2", "fixed-chains", "equipment"])
def test_moving_base_against_free_flyer(name):
    """Equipoise's moving base (how equipment is driven) against a Pinocchio free-flyer root.

    The base's motion is drawn as free-flyer ``(q, v, a)`` in Pinocchio, and its
    attachment kinematics are read off Pinocchio's frame, so ``Base.from_site``
    is checked too.  The free flyer's generalized force is the spatial force the
    base transmits to the tree (local frame, ``[f; n]``).
    """
    f, model, ex, pm, data, _ = _setup(name, 0, free_base=True)
    rng = np.random.default_rng(5)
    X_W0 = pin.SE3(random_rotation(rng), rng.normal(size=3))
    vb, ab = rng.normal(size=6), rng.normal(size=6)
    for seed in range(2):
        q, v, a, w = _state(model, seed)
        qp, vp, ap = ex.q_to_pin(q, pin.SE3ToXYZQUAT(X_W0)), ex.v_to_pin(v, vb), ex.v_to_pin(a, ab)
        pin.forwardKinematics(pm, data, qp, vp, ap)
        LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        vel, acc = pin.getVelocity(pm, data, 1, LWA), pin.getClassicalAcceleration(pm, data, 1, LWA)
        kin = AttachmentKinematics(X_W0.translation, X_W0.rotation, vel.linear, vel.angular, acc.linear, acc.angular)
        tau, f0, qdd, T = (np.asarray(x, float).ravel() for x in f.moving_base(q, v, a, w, kin.to_vector()))
        fext = ex.fext(data, _site_wrenches(model, w))
        tau_p = pin.rnea(pm, data, qp, vp, ap, fext)
        assert_close(tau, ex.v_from_pin(tau_p), "moving-base RNEA tau")
        assert_close(f0, np.r_[tau_p[3:6], tau_p[0:3]], "force of the base on the tree")
        # ABA on a prescribed base: Pinocchio's inverse dynamics of the result returns the applied forces
        tau_back = pin.rnea(pm, data, qp, vp, ex.v_to_pin(qdd, ab), fext)
        assert_close(ex.v_from_pin(tau_back), a, "moving-base ABA qdd (through Pinocchio's RNEA)")
        assert_close(T, pin.computeKineticEnergy(pm, data, qp, vp), "moving-base kinetic energy")


@pytest.mark.parametrize("name", ["random7-seed3", "fixed-chains", "equipment"])
def test_casadi_derivatives_against_pinocchio(name):
    """CasADi's AD of the kernel against Pinocchio's analytical RNEA and ABA derivatives."""
    f, model, ex, pm, data, (q, v, a, _) = _setup(name, 0)
    qs, vs, as_, _, _ = f._sym
    exprs = [K.rnea(model, qs, vs, as_), K.aba(model, qs, vs, as_)]
    jac = ca.Function("dyn_jacobians", [qs, vs, as_], [ca.jacobian(e, x) for e in exprs for x in (qs, vs)]
                      + [ca.jacobian(exprs[1], as_)])
    dtau_dq, dtau_dv, dqdd_dq, dqdd_dv, dqdd_dtau = (np.asarray(x, float) for x in jac(q, v, a))
    qp, vp, ap = ex.q_to_pin(q), ex.v_to_pin(v), ex.v_to_pin(a)
    idx = np.ix_(ex.v_index, ex.v_index)
    rq, rv, _ = pin.computeRNEADerivatives(pm, data, qp, vp, ap)
    assert_close(dtau_dq, np.asarray(rq)[idx], "d tau / d q", tol=1e-8)
    assert_close(dtau_dv, np.asarray(rv)[idx], "d tau / d v", tol=1e-8)
    aq, av, Minv = pin.computeABADerivatives(pm, data, qp, vp, ap)
    assert_close(dqdd_dq, np.asarray(aq)[idx], "d qdd / d q", tol=1e-8)
    assert_close(dqdd_dv, np.asarray(av)[idx], "d qdd / d v", tol=1e-8)
    assert_close(dqdd_dtau, _sym_matrix(Minv)[idx], "d qdd / d tau = M^-1", tol=1e-8)


def test_export_orders_coordinates_by_name():
    """Pinocchio needs depth-first joints: a tree listed breadth first comes back reordered, mapped by name."""
    model = random_tree(np.random.default_rng(9), 5, kinds=["revolute"] * 5, parents=[-1, -1, 0, 1, 0])
    ex = to_pinocchio(model)
    pin_names = [ex.model.names[j] for j in range(1, ex.model.njoints)]
    assert pin_names == ["j0", "j2", "j4", "j1", "j3"]
    assert [pin_names[k] for k in ex.v_index] == list(model.coordinate_names)


def test_export_refuses_a_joint_named_like_pinocchios_universe():
    from dataclasses import replace

    model = random_tree(np.random.default_rng(10), 2, kinds=["revolute"] * 2)
    bad = replace(model, joints=(replace(model.joints[0], name="universe"), model.joints[1]))
    with pytest.raises(ValueError, match="reserved"):
        to_pinocchio(bad)


def test_export_refuses_symbolic_overrides():
    """A model whose masses or springs are symbols has no numeric value to export: refused (as by
    the MuJoCo export), never exported silently with the description's numbers."""
    from equipoise import planar_chain

    model = planar_chain([1.0, 0.8], [1.0, 0.5]).with_symbolic({("mass", "link1"): ca.SX.sym("m")})
    with pytest.raises(ValueError, match="symbolic overrides"):
        to_pinocchio(model)
