"""Finite-difference checks of every derivative the kernel offers.

The kernel's Jacobians are checked against central differences of the
kernel's own *values*, so each check is independent of how the Jacobian was
built (CasADi's symbolic Jacobian, the twist's linearity in v, AD):

* ``site_jacobian`` (``jac_<site>``): position columns against
  ``(p(q + h e_k) - p(q - h e_k)) / 2h``, orientation columns against the
  SO(3) log map, ``log(R(q + h e_k) R(q - h e_k)ᵀ) / 2h``;
* time derivatives along a trajectory ``q(t) = q + t v + t² a / 2``: the site
  velocity is the derivative of the site pose, the site (classical)
  acceleration the derivative of the site velocity;
* the mass matrix is the Jacobian of RNEA with respect to ``a`` and the
  Hessian of the kinetic energy with respect to ``v`` (``∂T/∂v = M v``);
* CasADi's AD of forward and inverse dynamics (with joint springs and
  dampers), and of the driven equipment dynamics with respect to the site
  kinematics, against central differences.

Step and tolerance: central differences have truncation error
``h² |f'''| / 6`` and rounding error ``~ eps |f| / h``.  Kinematics
(``h = 1e-5``): ~1e-10 + ~1e-11 relative, tolerance 1e-7.  Dynamics
(``h = 1e-6``, the brief's step): ~1e-12 + ~1e-10 relative, amplified by the
conditioning of M (forward dynamics solves with M, cond up to ~1e3 here), so
the tolerance is 1e-6 relative to the Jacobian's scale.  RNEA is linear in
``a`` and T quadratic in ``v``, so their difference quotients are exact but
for rounding: a large step (1e-2) and tolerance 1e-9.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from equipoise import SpringMassDamper, assemble
from equipoise.cases import get_case
from equipoise.dynamics import kernel as K
from equipoise.dynamics.functions import model_functions
from equipoise.model.random_tree import random_tree
from equipoise.dynamics.records import KIN_SIZE, AttachmentKinematics

H_KIN, TOL_KIN = 1e-5, 1e-7
H_DYN, TOL_DYN = 1e-6, 1e-6


def assert_close(actual, expected, what: str, tol: float):
    actual, expected = np.asarray(actual, float), np.asarray(expected, float)
    scale = max(1.0, float(np.max(np.abs(expected), initial=0.0)))
    err = float(np.max(np.abs(actual - expected), initial=0.0))
    assert err <= tol * scale, f"{what}: max error {err:.3e} > {tol:g} x scale {scale:.3g}"


def so3_log(R: np.ndarray) -> np.ndarray:
    """Rotation vector of ``R`` (angle below π)."""
    c = np.clip((np.trace(R) - 1.0) / 2.0, -1.0, 1.0)
    angle = np.arccos(c)
    vee = 0.5 * np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    return vee if angle < 1e-12 else vee * angle / np.sin(angle)


def central(f, x: np.ndarray, h: float) -> np.ndarray:
    """Central-difference Jacobian of ``f`` (vector-valued) at ``x``, one column per entry of x."""
    cols = []
    for k in range(x.size):
        e = np.zeros_like(x)
        e[k] = h
        cols.append((np.asarray(f(x + e), float).ravel() - np.asarray(f(x - e), float).ravel()) / (2 * h))
    return np.column_stack(cols)


MODELS = {
    "random4": random_tree(np.random.default_rng(11), 4, p_fixed=0.0, springs=True),
    "random8": random_tree(np.random.default_rng(12), 8, p_fixed=0.25, springs=True, sites_per_body=1),
    "two-link-smd": get_case("two-link-smd", "intermediate").system.model,
}
FNS = {name: model_functions(m) for name, m in MODELS.items()}


def _state(model, seed=0):
    rng = np.random.default_rng(2000 + seed)
    n = model.nv
    return rng.uniform(-np.pi, np.pi, n), rng.normal(size=n), rng.normal(size=n)


def _kin(fns, site, q, v, a) -> AttachmentKinematics:
    return AttachmentKinematics.from_vector(np.asarray(fns[f"kin_{site}"](q, v, a), float))


@pytest.mark.parametrize("name", MODELS)
def test_site_jacobian_against_differences_of_the_pose(name):
    model, fns = MODELS[name], FNS[name]
    q, v, a = _state(model)
    z = np.zeros(model.nv)
    for s in model.sites:
        J = np.asarray(fns[f"jac_{s.name}"](q), float)
        J_v = central(lambda x: _kin(fns, s.name, x, z, z).p_WS, q, H_KIN)
        assert_close(J[3:], J_v, f"{s.name} J_v vs d p_WS / dq", TOL_KIN)
        cols = []
        for k in range(model.nv):
            e = np.zeros(model.nv)
            e[k] = H_KIN
            Rp, Rm = _kin(fns, s.name, q + e, z, z).R_WS, _kin(fns, s.name, q - e, z, z).R_WS
            cols.append(so3_log(Rp @ Rm.T) / (2 * H_KIN))
        assert_close(J[:3], np.column_stack(cols), f"{s.name} J_w vs log-map derivative of R_WS", TOL_KIN)
        # and J maps v to the site's twist, as site_kinematics computes it
        kin = _kin(fns, s.name, q, v, a)
        assert_close(J @ v, np.r_[kin.w_WS, kin.v_WS], f"{s.name} J v vs [w_WS; v_WS]", 1e-12)


@pytest.mark.parametrize("name", MODELS)
def test_site_velocity_and_acceleration_are_time_derivatives(name):
    """Along ``q(t) = q + t v + t² a / 2``, ``v(t) = v + t a`` (so q̈ = a)."""
    model, fns = MODELS[name], FNS[name]
    q, v, a = _state(model, 1)
    h = H_KIN

    def at(t):
        return _kin(fns, s.name, q + t * v + 0.5 * t * t * a, v + t * a, a)

    for s in model.sites:
        k0, kp, km = at(0.0), at(h), at(-h)
        assert_close(k0.v_WS, (kp.p_WS - km.p_WS) / (2 * h), f"{s.name} v_WS vs d p_WS/dt", TOL_KIN)
        assert_close(k0.w_WS, so3_log(kp.R_WS @ km.R_WS.T) / (2 * h), f"{s.name} w_WS vs d R_WS/dt", TOL_KIN)
        assert_close(k0.a_WS, (kp.v_WS - km.v_WS) / (2 * h), f"{s.name} a_WS vs d v_WS/dt", TOL_KIN)
        assert_close(k0.alpha_WS, (kp.w_WS - km.w_WS) / (2 * h), f"{s.name} alpha_WS vs d w_WS/dt", TOL_KIN)


@pytest.mark.parametrize("name", MODELS)
def test_mass_matrix_is_the_jacobian_of_rnea_and_the_hessian_of_T(name):
    model, fns = MODELS[name], FNS[name]
    q, v, a = _state(model, 2)
    M = np.asarray(fns["M"](q), float)
    assert np.allclose(M, M.T, rtol=0, atol=1e-14 * np.abs(M).max()), "M(q) is not symmetric"
    assert np.linalg.eigvalsh(M)[0] > 0, "M(q) is not positive definite"
    # id = rnea - passive forces; the passive forces do not depend on a
    assert_close(central(lambda x: fns["id"](q, v, x), a, 1e-2), M, "d id / d a vs M", 1e-9)
    T_of_v = lambda x: np.asarray(fns["energy"](q, x)[0], float).ravel()  # noqa: E731
    assert_close(central(T_of_v, v, 1e-2).ravel(), M @ v, "dT/dv vs M v", 1e-9)
    # d²T/dv²: T is quadratic in v, so the difference quotient of dT/dv is exact but for rounding
    dT = ca.Function("dT", [qs := ca.SX.sym("q", model.nv), vs := ca.SX.sym("v", model.nv)],
                     [ca.gradient(K.kinetic_energy(model, qs, vs), vs)])
    assert_close(central(lambda x: dT(q, x), v, 1e-2), M, "d²T/dv² vs M", 1e-9)


@pytest.mark.parametrize("name", MODELS)
def test_ad_of_forward_and_inverse_dynamics_against_central_differences(name):
    model, fns = MODELS[name], FNS[name]
    q, v, tau = _state(model, 3)
    n = model.nv
    qs, vs, us = (ca.SX.sym(s, n) for s in ("q", "v", "u"))
    fd_expr = fns["fd"](qs, vs, us)
    id_expr = fns["id"](qs, vs, us)
    ad = ca.Function("ad", [qs, vs, us], [ca.jacobian(e, x) for e in (fd_expr, id_expr) for x in (qs, vs, us)])
    got = [np.asarray(x, float) for x in ad(q, v, tau)]
    for k, (fname, wrt) in enumerate((f, w) for f in ("fd", "id") for w in ("q", "v", "u")):
        f = fns[fname]
        fun = {"q": lambda x: f(x, v, tau), "v": lambda x: f(q, x, tau), "u": lambda x: f(q, v, x)}[wrt]
        x0 = {"q": q, "v": v, "u": tau}[wrt]
        assert_close(got[k], central(fun, x0, H_DYN), f"AD d {fname} / d {wrt} vs central differences", TOL_DYN)


def test_ad_of_driven_equipment_dynamics_against_central_differences():
    """The equipment's driven accelerations and wrench (moving-base ABA/RNEA) w.r.t. the site kinematics."""
    prim = random_tree(np.random.default_rng(13), 3, p_fixed=0.0)
    e = SpringMassDamper("smd", "s2_0", mass=0.3, k=200.0, c=2.0, axis=[0.3, -0.4, 0.866])
    assemble(prim, [e])  # validates the attachment
    x_s, kin_s = ca.SX.sym("x", 2), ca.SX.sym("kin", KIN_SIZE)
    kin = AttachmentKinematics.from_vector(kin_s)
    out = ca.vertcat(e.rhs(x_s, kin, gravity=prim.gravity), e.wrench(x_s, kin, gravity=prim.gravity).to_vector())
    f = ca.Function("driven", [x_s, kin_s], [out])
    jac = ca.Function("driven_jacobian", [x_s, kin_s], [ca.jacobian(out, x_s), ca.jacobian(out, kin_s)])
    fk = model_functions(prim)
    qp, vp, ap = _state(prim, 4)
    kin0 = np.asarray(fk["kin_s2_0"](qp, vp, ap), float).ravel()
    x0 = np.array([0.05, -0.3])
    Jx, Jk = (np.asarray(m, float) for m in jac(x0, kin0))
    assert_close(Jx, central(lambda x: f(x, kin0), x0, H_DYN), "d (rhs, wrench) / d x_e", TOL_DYN)
    # R_WS entries are perturbed off SO(3) here: both sides see the same (extended) function of the 24 numbers
    assert_close(Jk, central(lambda k: f(x0, k), kin0, H_DYN), "d (rhs, wrench) / d kin", TOL_DYN)
