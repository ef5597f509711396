"""The thesis's reaction loads at B are the kernel's general wrench.

The kernel computes one wrench for any equipment, ``Equipment.wrench``: the
force ``f`` and moment ``n_B`` (about the site B) that the item exerts on
the body, world axes, from the site's kinematics.  For the two-link system
of Table 3-1 (and two random parameter sets), at 100 seeded random states
``(θ, θ̇, θ̈, r, ṙ, r̈)``:

* (3.8)–(3.12): the mass's acceleration from the kernel's forward
  kinematics, projected on the link axis ``e`` and normal ``e⊥``, is
  ``(a_r, a_θ)``;
* (3.13)–(3.15): ``f·e⊥ = F_per1``, ``−f·e = F_p1``, ``n_B·ẑ = M_B1`` (the
  thesis's signs: see ``thesis_equations.Reactions``);
* (3.16)–(3.25): ``Q = Jᵀ W`` equals the coupling terms of the full
  system's equations, ``−([(3.5)–(3.6)] − [(3.24)–(3.25)])``, and the
  corrected (3.22)–(3.23) plus ``M_B1``.

Tolerance 1e-10 relative to the batch maximum (see ``_thesis_support``).
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
from _thesis_support import (
    assert_close,
    evaluate,
    kernel_residual,
    parameter_sets,
    random_states,
    secondary_load_function,
    two_link_smd_system,
)

from equipoise.cases import thesis_equations as T
from equipoise.dynamics import kernel as K

SETS = parameter_sets(313, T.Parameters.table_3_1())


def _loads(system, q, qd, qdd):
    x_e = np.c_[q[:, 2], qd[:, 2]]
    f_W, n_W, R_WS, Q, J = evaluate(secondary_load_function(system, "tip2"),
                                    q[:, :2], qd[:, :2], qdd[:, :2], x_e, qdd[:, 2:])
    return f_W, n_W, R_WS, Q, J


def _states(seed):
    return random_states(np.random.default_rng(seed), 3, radial=(2,))


@pytest.mark.parametrize("label,p", SETS)
def test_secondary_acceleration_matches_3_10(label, p):
    """The kernel's acceleration of the mass, on ``e`` and ``e⊥``, is (a_r, a_θ) of (3.10)."""
    q, qd, qdd = _states(310)
    model = two_link_smd_system(p).model
    qs, vs, as_ = (ca.SX.sym(s, 3) for s in ("q", "v", "a"))
    fk = K.forward_kinematics(model, qs, vs, as_)
    i_mass = model.body_index("smd.mass")
    mass = K.point_kinematics(fk, i_mass, np.zeros(3))
    # the mass body's frame is link 2's frame translated along e: its x axis is e
    fn = ca.Function("acc", [qs, vs, as_], [mass.a_WS, fk.R_WB[i_mass]])
    a_W, R = evaluate(fn, q, qd, qdd)
    a_r, a_theta = T.secondary_accelerations_3_10(q, qd, qdd, p)
    assert_close(np.einsum("ni,ni->n", a_W, R[:, :, 0]), a_r, what="(3.10) a_r")
    assert_close(np.einsum("ni,ni->n", a_W, R[:, :, 1]), a_theta, what="(3.10) a_theta")
    assert_close(a_W[:, 2], 0 * a_r, what="out-of-plane acceleration")


@pytest.mark.parametrize("label,p", SETS)
def test_reactions_are_the_kernel_wrench_3_13_3_15(label, p):
    """``f = F_per1 e⊥ − F_p1 e`` and ``n_B = M_B1 ẑ``: (3.13)–(3.15) are the wrench's components."""
    q, qd, qdd = _states(313)
    f_W, n_W, R_WS, _, _ = _loads(two_link_smd_system(p), q, qd, qdd)
    e, e_perp = R_WS[:, :, 0], R_WS[:, :, 1]
    ref = T.reactions_3_13_3_15(q, qd, qdd, p)
    assert_close(np.einsum("ni,ni->n", f_W, e_perp), ref.F_per1, what="(3.13) F_per1")
    assert_close(-np.einsum("ni,ni->n", f_W, e), ref.F_p1, what="(3.14) F_p1")
    assert_close(n_W[:, 2], ref.M_B1, what="(3.15) M_B1")
    scale = np.max(np.abs(f_W))
    assert np.max(np.abs(f_W[:, 2])) <= 1e-12 * scale and np.max(np.abs(n_W[:, :2])) <= 1e-12 * scale
    # the site frame is the thesis's link-2 frame (x2 along the link, at θ1 + θ2)
    th = q[:, 0] + q[:, 1]
    assert_close(e[:, :2], np.c_[np.cos(th), np.sin(th)], what="site axis e")


@pytest.mark.parametrize("label,p", SETS)
def test_generalized_forces_are_the_coupling_terms_3_16_3_25(label, p):
    """``Q = J_wᵀ n + J_vᵀ f`` equals the full system's extra terms and the corrected (3.22)–(3.23) + M_B1."""
    q, qd, qdd = _states(316)
    system = two_link_smd_system(p)
    _, _, _, Q, J = _loads(system, q, qd, qdd)

    # the thesis's full system minus its primary alone: (3.5)-(3.6) minus (3.24)-(3.25) left-hand sides
    thesis_coupling = (T.two_link_smd(q, qd, p).residual(qdd)[:, :2]
                       - T.two_link_3_24_3_25(q[:, :2], qd[:, :2], p).residual(qdd[:, :2]))
    assert_close(Q, -thesis_coupling, what="Q vs thesis full minus primary")

    # the same identity inside the kernel: assembled tree minus the primary's own RNEA
    (full,) = evaluate(kernel_residual(system.model), q, qd, qdd)
    (body,) = evaluate(kernel_residual(system.primary), q[:, :2], qd[:, :2], qdd[:, :2])
    assert_close(Q, -(full[:, :2] - body), what="Q vs kernel full minus primary")

    reactions = T.reactions_3_13_3_15(q, qd, qdd, p)
    assert_close(Q, T.primary_loads_3_16_3_17(q, reactions, p), what="(3.16)-(3.23) corrected")

    # (3.20)-(3.21) are the Jacobian's linear rows; both joints turn link 2 (M_B1 on each)
    assert_close(J[:, 3:5, :], T.tip_jacobian_3_20_3_21(q, p), what="(3.20)-(3.21) dr_p/dtheta")
    assert_close(J[:, 2, :], np.ones_like(J[:, 2, :]), what="angular row of J")


def test_printed_3_18_is_the_force_on_the_secondary():
    """Erratum: (3.18)'s F is −f (the primary's force on the secondary), so (3.22)–(3.23) flip sign.

    The kernel's wrench decides: F of (3.18) equals −f's in-plane part, and
    the printed Q + M_B1 misses the coupling terms that the corrected one hits.
    """
    p = T.Parameters.table_3_1()
    q, qd, qdd = _states(318)
    f_W, _, _, Q, _ = _loads(two_link_smd_system(p), q, qd, qdd)
    reactions = T.reactions_3_13_3_15(q, qd, qdd, p)
    assert_close(T.force_3_18(q, reactions), -f_W[:, :2], what="(3.18) F = -f")
    printed = T.printed_generalized_forces(q, reactions, p) + reactions.M_B1[:, None]
    assert np.max(np.abs(printed - Q)) > 0.1 * np.max(np.abs(Q))
    # at rest, link 2 horizontal, r = 0: the mass's weight pulls the tip down, Q1 = −m g (L1 + L2)
    rest = np.zeros((1, 3))
    static = T.reactions_3_13_3_15(np.array([[0.3, -0.3, 0.0]]), rest, rest, p)
    Q_static = T.primary_loads_3_16_3_17(np.array([[0.3, -0.3, 0.0]]), static, p)
    assert Q_static[0, 0] == pytest.approx(-p.m * p.g * (p.L1 * np.cos(0.3) + p.L2), rel=1e-12)
