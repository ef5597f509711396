"""The kernel's equations of motion equal the thesis's hand-derived ones.

For every model, at 100 seeded random states: ``crba`` equals the thesis's
mass matrix and ``inverse_dynamics(q, v, 0)`` (RNEA with ``a = 0``, joint
springs and dampers included) equals its bias terms.  The reference is
:mod:`equipoise.cases.thesis_equations`, written by hand from the thesis
without the kernel.  Tolerance: 1e-10 relative to the batch's largest entry
(see ``_thesis_support``); observed agreement is ~1e-15.

Each parameter set is the thesis's table plus two random sets: the tables'
``r0 = 0`` would hide any error in a ``k r0`` term, and round values could
hide swapped parameters.
"""

from __future__ import annotations

import numpy as np
import pytest
from _thesis_support import (
    assert_close,
    evaluate,
    kernel_residual,
    kernel_terms,
    one_link_smd_system,
    parameter_sets,
    random_states,
    secondary_load_function,
    two_link_smd_system,
)

from equipoise import assemble, planar_chain
from equipoise.cases import get_case
from equipoise.cases import thesis_equations as T

ONE_LINK_SETS = parameter_sets(21, T.Parameters.table_2_2())
TWO_LINK_SETS = parameter_sets(31, T.Parameters.table_3_1())


def _compare_terms(model, reference, q, qd, *, what: str):
    M, h = evaluate(kernel_terms(model), q, qd)
    ref = reference(q, qd)
    assert_close(M, ref.M, what=f"{what}: mass matrix")
    assert_close(h, ref.h, what=f"{what}: bias terms")


# --- (2.5) one link ------------------------------------------------------------


@pytest.mark.parametrize("label,p", ONE_LINK_SETS)
def test_one_link_point_mass_matches_2_5(label, p):
    """(2.5) with I = m1 L²/4 is the point-mass-at-L/2 reading: ``planar_chain(point_mass=True)``."""
    rng = np.random.default_rng(205)
    q, qd, _ = random_states(rng, 1)
    model = planar_chain([p.L1], [p.m1], point_mass=True)
    _compare_terms(model, lambda q, qd: T.one_link_2_5(q, qd, p), q, qd, what=f"(2.5) {label}")


@pytest.mark.parametrize("label,p", ONE_LINK_SETS)
def test_one_link_uniform_rod_matches_its_hand_formula(label, p):
    """The uniform rod, I_c = m1 L²/12: (m1 L²/3) θ̈ + (m1 g L/2) cos θ = 0 (the built-in ``one-link``)."""
    rng = np.random.default_rng(206)
    q, qd, _ = random_states(rng, 1)
    model = get_case("one-link").system.model if label == "table" else planar_chain([p.L1], [p.m1])
    _compare_terms(model, lambda q, qd: T.one_link_rod(q, qd, p), q, qd, what=f"rod pendulum {label}")


def test_point_mass_and_rod_readings_differ_by_I_c():
    """The two readings are not interchangeable: they differ by exactly m1 L²/12 on the diagonal."""
    p = T.Parameters.table_2_2()
    q = np.array([[0.3]])
    diff = T.one_link_rod(q, q, p).M - T.one_link_2_5(q, q, p).M
    assert diff[0, 0, 0] == pytest.approx(p.m1 * p.L1**2 / 12, rel=1e-14)


# --- (2.19)-(2.20) one link + SMD ----------------------------------------------


@pytest.mark.parametrize("label,p", ONE_LINK_SETS)
def test_one_link_smd_point_mass_matches_2_19_2_20(label, p):
    rng = np.random.default_rng(219)
    q, qd, _ = random_states(rng, 2, radial=(1,))
    system = one_link_smd_system(p, point_mass=True)
    _compare_terms(system.model, lambda q, qd: T.one_link_smd(q, qd, p), q, qd, what=f"(2.19)-(2.20) {label}")


@pytest.mark.parametrize("label,p", ONE_LINK_SETS)
def test_one_link_smd_uniform_rod_is_2_19_plus_I_c(label, p):
    """The built-in ``one-link-smd`` (uniform rod) is (2.19)–(2.20) with ``I_c1 = m1 L²/12`` added."""
    rng = np.random.default_rng(220)
    q, qd, _ = random_states(rng, 2, radial=(1,))
    system = one_link_smd_system(p, point_mass=False)
    I_c1 = p.m1 * p.L1**2 / 12
    _compare_terms(system.model, lambda q, qd: T.one_link_smd(q, qd, p, I_c1=I_c1), q, qd,
                   what=f"(2.19)-(2.20) rod {label}")


# --- (3.5)-(3.7) two links + SMD -----------------------------------------------


@pytest.mark.parametrize("label,p", TWO_LINK_SETS)
def test_two_link_smd_matches_3_5_3_7(label, p):
    rng = np.random.default_rng(305)
    q, qd, _ = random_states(rng, 3, radial=(2,))
    system = two_link_smd_system(p)
    _compare_terms(system.model, lambda q, qd: T.two_link_smd(q, qd, p), q, qd, what=f"(3.5)-(3.7) {label}")


@pytest.mark.parametrize("label,p", TWO_LINK_SETS)
def test_two_link_primary_matches_lhs_3_24_3_25(label, p):
    rng = np.random.default_rng(324)
    q, qd, _ = random_states(rng, 2)
    model = two_link_smd_system(p).primary
    _compare_terms(model, lambda q, qd: T.two_link_3_24_3_25(q, qd, p), q, qd, what=f"(3.24)-(3.25) {label}")


def test_printed_3_7_typo_is_wrong():
    """(3.7) as printed, ``g sin(θ̇1 + θ̇2)``, disagrees with the kernel; ``g sin(θ1 + θ2)`` agrees.

    This pins the erratum to the kernel rather than to our reading.
    """
    p = T.Parameters.table_3_1()
    rng = np.random.default_rng(307)
    q, qd, _ = random_states(rng, 3, radial=(2,))
    _, h = evaluate(kernel_terms(two_link_smd_system(p).model), q, qd)
    corrected = T.two_link_smd(q, qd, p).h[:, 2]
    printed = corrected + p.m * p.g * (np.sin(qd[:, 0] + qd[:, 1]) - np.sin(q[:, 0] + q[:, 1]))
    assert_close(h[:, 2], corrected, what="(3.7) corrected")
    assert np.max(np.abs(h[:, 2] - printed)) > 1e-2 * np.max(np.abs(h[:, 2]))


# --- (2.21)-(2.26) the coupling terms ------------------------------------------


@pytest.mark.parametrize("label,p", ONE_LINK_SETS)
def test_coupling_terms_are_the_secondarys_moment_2_21_2_26(label, p):
    """Full-system equations minus the body alone equal the secondary's loads (2.21)–(2.26).

    θ1 row: ``[(2.19)] − [(2.5)] = M`` (2.24), the moment about the joint of the
    mass's effective force and weight.  Checked three ways at random
    ``(q, q̇, q̈)``: the thesis's own algebra, the assembled kernel system
    minus the body's kernel model, and the secondary's kernel wrench mapped
    by the tip Jacobian (``−Jᵀ W = M``).  r row: the full equation is the
    secondary's force balance along the link, ``F_r + m g sin θ + c ṙ + k Δr``
    (2.25)–(2.28).
    """
    rng = np.random.default_rng(221)
    q, qd, qdd = random_states(rng, 2, radial=(1,))
    system = one_link_smd_system(p, point_mass=True)
    ref = T.one_link_coupling(q, qd, qdd, p)

    thesis_full = T.one_link_smd(q, qd, p).residual(qdd)
    thesis_body = T.one_link_2_5(q[:, :1], qd[:, :1], p).residual(qdd[:, :1])
    assert_close(thesis_full[:, 0] - thesis_body[:, 0], ref.M, what="(2.21) thesis algebra")

    (full,) = evaluate(kernel_residual(system.model), q, qd, qdd)
    (body,) = evaluate(kernel_residual(system.primary), q[:, :1], qd[:, :1], qdd[:, :1])
    assert_close(full[:, 0] - body[:, 0], ref.M, what="(2.24) kernel full minus body")

    x_e = np.c_[q[:, 1], qd[:, 1]]
    *_, Q, _ = evaluate(secondary_load_function(system, "tip1"), q[:, :1], qd[:, :1], qdd[:, :1], x_e, qdd[:, 1:])
    assert_close(-Q[:, 0], ref.M, what="(2.24) kernel wrench, -J^T W")

    th, r, rd = q[:, 0], q[:, 1], qd[:, 1]
    balance = ref.F_r + p.m * p.g * np.sin(th) + p.c * rd + p.k * (r - p.r0)
    assert_close(full[:, 1], balance, what="(2.25)-(2.28) radial balance")
