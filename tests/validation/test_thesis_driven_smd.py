"""(2.12): the spring-mass-damper driven by a moving base, against ``Equipment.accelerations``.

The thesis's general secondary equation,
``m r̈ + c ṙ + (k − m θ̇²) r = k r0 − m ẍ cos θ − m (g + ÿ) sin θ``,
holds for any prescribed planar motion of the base point ``(x, y)`` and the
axis angle ``θ``.  The kernel drives the same item by Featherstone's moving
base (``Base.from_site``).  At 100 seeded random base motions, with random
base position, velocity and angular acceleration too (which must not enter),
the two ``r̈`` agree to 1e-10 relative (see ``_thesis_support``).

A second test takes the same item off the plane: for a random 3D site
motion the hand-derived radial balance
``r̈ = e·(g − a_B) + r (|ω|² − (ω·e)²) − (k (r − r0) + c ṙ)/m``
(the particle's acceleration ``a_B + r̈ e + 2 ṙ ω×e + r (α×e + ω×(ω×e))``
projected on ``e``) generalizes (2.12), which it reduces to for ``ω = θ̇ ẑ``.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
from _thesis_support import N_STATES, assert_close, evaluate, parameter_sets, smd

from equipoise.cases import thesis_equations as T
from equipoise.dynamics.records import KIN_SIZE, AttachmentKinematics

SETS = parameter_sets(212, T.Parameters.table_2_2())


def _driven_acceleration(item, p):
    x_e, kin = ca.SX.sym("x_e", 2), ca.SX.sym("kin", KIN_SIZE)
    a = item.accelerations(x_e, AttachmentKinematics.from_vector(kin), gravity=(0.0, -p.g, 0.0))
    return ca.Function("a_e", [x_e, kin], [a])


def _rot_z(th):
    c, s, z, o = np.cos(th), np.sin(th), np.zeros_like(th), np.ones_like(th)
    return np.stack([np.stack([c, -s, z], -1), np.stack([s, c, z], -1), np.stack([z, z, o], -1)], -2)


def _kin_vectors(p_WS, R_WS, v, w, a, alpha):
    return np.concatenate([p_WS, R_WS.transpose(0, 2, 1).reshape(-1, 9), v, w, a, alpha], axis=1)


@pytest.mark.parametrize("label,p", SETS)
def test_driven_smd_matches_2_12(label, p):
    rng = np.random.default_rng(2012)
    n = N_STATES
    th, th_d, th_dd = (rng.uniform(-np.pi, np.pi, n), rng.uniform(-8, 8, n), rng.uniform(-50, 50, n))
    planar = lambda lo, hi: np.c_[rng.uniform(lo, hi, (n, 2)), np.zeros(n)]  # noqa: E731
    p_WS, v_WS, a_WS = planar(-2, 2), planar(-5, 5), planar(-60, 60)
    z = np.zeros((n, 3))
    w, alpha = z.copy(), z.copy()
    w[:, 2], alpha[:, 2] = th_d, th_dd
    r, rd = rng.uniform(-0.3, 0.3, n), rng.uniform(-3, 3, n)
    kin = _kin_vectors(p_WS, _rot_z(th), v_WS, w, a_WS, alpha)
    (a_e,) = evaluate(_driven_acceleration(smd(p, "tip1"), p), np.c_[r, rd], kin)
    ref = T.driven_smd_2_12(r, rd, theta=th, theta_d=th_d, xdd=a_WS[:, 0], ydd=a_WS[:, 1], p=p)
    assert_close(a_e[:, 0], ref, what=f"(2.12) {label}")


def test_driven_smd_in_3d_matches_the_radial_balance():
    p = SETS[1][1]  # random parameters: r0 != 0
    rng = np.random.default_rng(2013)
    n = N_STATES
    R = np.linalg.qr(rng.normal(size=(n, 3, 3)))[0]
    R *= np.sign(np.linalg.det(R))[:, None, None]  # proper rotations
    p_WS, v_WS, w, a_WS, alpha = (rng.uniform(-s, s, (n, 3)) for s in (2, 5, 6, 60, 50))
    r, rd = rng.uniform(-0.3, 0.3, n), rng.uniform(-3, 3, n)
    kin = _kin_vectors(p_WS, R, v_WS, w, a_WS, alpha)
    (a_e,) = evaluate(_driven_acceleration(smd(p, "tip1"), p), np.c_[r, rd], kin)
    e = R[:, :, 0]
    g = np.array([0.0, -p.g, 0.0])
    we = np.einsum("ni,ni->n", w, e)
    ref = (np.einsum("ni,ni->n", g - a_WS, e) + r * (np.einsum("ni,ni->n", w, w) - we**2)
           - (p.k * (r - p.r0) + p.c * rd) / p.m)
    assert_close(a_e[:, 0], ref, what="3D radial balance")
