"""The frozen closed form (3.28)–(3.34) in every damping regime, against independent solutions.

Two independent references:

* the exact transition of ``ẋ = A x + b`` as the matrix exponential of the
  augmented 3 × 3 matrix, summed as a Taylor series with scaling and squaring
  in 60-digit ``decimal`` arithmetic (no regime logic, no cancellation at
  float precision);
* hand-derived float formulas per regime (the thesis's overdamped (3.32)–(3.34);
  critical ``(A + B t) e^{−αt}``; underdamped ``e^{−αt}(A cos νt + B sin νt)``;
  k̄ = 0), through the whole solver driven by a constant-coefficient drive.
"""

from decimal import Decimal, getcontext

import numpy as np
import pytest

from equipoise.driven.closed_form import regime, transition_function
from equipoise.driven.secondary import UnsupportedEquipmentError, drive_equipment, frozen_smd_step
from equipoise.equipment.types import Pendulum, SpringMassDamper
from equipoise.system.subsystems import EquipmentSubsystem

getcontext().prec = 60
TRANSITION = transition_function()


def _dec(x) -> Decimal:
    return Decimal(repr(float(x)))


def _expm_decimal(M):
    """exp(M) of a small matrix of Decimals: scaling to norm ≤ 1/4, 40 Taylor terms, squaring."""
    n = len(M)
    norm = max(sum(abs(x) for x in row) for row in M)
    j = 0
    while norm > Decimal("0.25"):
        norm /= 2
        j += 1
    s = Decimal(2) ** j
    Ms = [[x / s for x in row] for row in M]
    E = [[Decimal(int(i == k)) for k in range(n)] for i in range(n)]
    T = [row[:] for row in E]
    for p in range(1, 40):
        T = [[sum(T[i][l] * Ms[l][k] for l in range(n)) / p for k in range(n)] for i in range(n)]
        E = [[E[i][k] + T[i][k] for k in range(n)] for i in range(n)]
    for _ in range(j):
        E = [[sum(E[i][l] * E[l][k] for l in range(n)) for k in range(n)] for i in range(n)]
    return E


def exact_transition(alpha, kappa, t):
    """``(a0, a1, Φ)``: the first row of exp(t [[0, 1, 0], [−κ, −2α, 1], [0, 0, 0]]) in 60 digits."""
    a, k, T = _dec(alpha), _dec(kappa), _dec(t)
    z = Decimal(0)
    E = _expm_decimal([[z, T, z], [-k * T, -2 * a * T, T], [z, z, z]])
    return float(E[0][0]), float(E[0][1]), float(E[0][2])


def _natural_errors(alpha, kappa, t):
    got = [float(x) for x in TRANSITION(alpha, kappa, t)]
    ref = exact_transition(alpha, kappa, t)
    scale = max(1.0, abs(ref[0]))
    # natural scales: a0 ~ 1, a1 ~ t, Φ ~ t² (times the growth, for k̄ < 0)
    return [abs(got[0] - ref[0]) / scale, abs(got[1] - ref[1]) / (t * scale), abs(got[2] - ref[2]) / (t * t * scale)]


M = 0.2
# (c, k̄) of each regime, with the thesis's mass: c² = 900 against 4 m k̄
REGIMES = {
    "overdamped (thesis)": (30.0, 1000.0),
    "critical": (30.0, 1125.0),
    "near-critical below": (30.0, 1125.0 * (1 - 1e-12)),
    "near-critical above": (30.0, 1125.0 * (1 + 1e-12)),
    "underdamped": (5.0, 1000.0),
    "undamped": (0.0, 1000.0),
    "kbar = 0": (30.0, 0.0),
    "kbar = 0, undamped": (0.0, 0.0),
    "kbar tiny": (30.0, 1e-9),
    "kbar < 0": (30.0, -500.0),
    "kbar < 0, undamped": (0.0, -1000.0),
    "heavily overdamped": (3000.0, 1.0),
}
STEPS = (1e-6, 1e-4, 1e-3, 4e-3, 1e-2, 3e-2, 0.1, 0.3)


@pytest.mark.parametrize("name", list(REGIMES))
def test_transition_matches_60_digit_exponential(name):
    """Every regime and step, all three formulas: within 4e-14 of the natural scale.

    Observed worst ~2e-15 (a few ulp); the margin covers platform libm differences.
    """
    c, kbar = REGIMES[name]
    for t in STEPS:
        errs = _natural_errors(c / (2 * M), kbar / M, t)
        assert max(errs) < 4e-14, (name, t, regime(c / (2 * M), kbar / M, t), errs)


def test_transition_random_sample_covers_all_formulas():
    """500 seeded random (αt, discriminant, t), both signs of μ², each formula used; same bound."""
    rng = np.random.default_rng(7)
    used = set()
    for _ in range(500):
        A = 10 ** rng.uniform(-4, 2.5) * (rng.random() < 0.9)
        s = rng.choice([-1.0, 1.0]) * 10 ** rng.uniform(-14, 2.5)
        G = 0.0 if rng.random() < 0.1 else A * A - s
        t = 10 ** rng.uniform(-4, 0)
        alpha, kappa = A / t, G / t**2
        used.add(regime(alpha, kappa, t))
        assert max(_natural_errors(alpha, kappa, t)) < 4e-14, (A, G, t)
    assert used == {1, 2, 3}


@pytest.mark.parametrize("alpha,kappa,t", [
    (1.0, 0.0, 0.5 - 1e-13), (1.0, 0.0, 0.5 + 1e-13),                 # rho = 1 boundary (kbar = 0)
    (2.0, 4.0 - 1e-12, 0.5 - 1e-14), (2.0, 4.0 - 1e-12, 0.5 + 1e-14),  # rho = 1 boundary, near critical
    (3.0, 9.0 - 0.25, 1.0 - 1e-13), (3.0, 9.0 - 0.25, 1.0 + 1e-13),   # s = 1/4 boundary
])
def test_transition_is_continuous_across_formula_boundaries(alpha, kappa, t):
    """Either side of a switch the exact value changes by ~1e-13 relative: the formulas agree to 4e-14."""
    assert max(_natural_errors(alpha, kappa, t)) < 4e-14


# ---------------------------------------------------------------------------------------------
# the whole frozen solver on a constant-coefficient drive, against hand-derived closed forms


def _analytic(c, k, omega, F, r0, v0, t):
    """r(t), ṙ(t) of m r̈ + c ṙ + k̄ r = F, k̄ = k − m ω², by the textbook formula of each regime."""
    kbar = k - M * omega**2
    alpha = c / (2 * M)
    disc = c * c - 4 * M * kbar
    if kbar == 0.0:  # no spring: r̈ + 2α ṙ = f
        f = F / M
        if alpha == 0.0:
            return r0 + v0 * t + f * t * t / 2, v0 + f * t
        vinf = f / (2 * alpha)
        decay = np.exp(-2 * alpha * t)
        return r0 + vinf * t + (v0 - vinf) * (1 - decay) / (2 * alpha), vinf + (v0 - vinf) * decay
    rp = F / kbar  # (3.31)
    if disc > 0:  # thesis (3.32)-(3.34), with k̄ in (3.34) (the text writes k_i)
        beta = np.sqrt(disc) / (2 * M)
        l1, l2 = -alpha + beta, -alpha - beta
        C1 = (r0 * l2 - v0 - rp * l2) / (l2 - l1)
        C2 = (r0 * l1 - v0 - rp * l1) / (l1 - l2)
        return (C1 * np.exp(l1 * t) + C2 * np.exp(l2 * t) + rp,
                l1 * C1 * np.exp(l1 * t) + l2 * C2 * np.exp(l2 * t))
    A = r0 - rp
    if disc == 0:
        B = v0 + alpha * A
        e = np.exp(-alpha * t)
        return rp + (A + B * t) * e, (B - alpha * (A + B * t)) * e
    nu = np.sqrt(-disc) / (2 * M)
    B = (v0 + alpha * A) / nu
    e = np.exp(-alpha * t)
    cs, sn = np.cos(nu * t), np.sin(nu * t)
    return rp + e * (A * cs + B * sn), e * ((-alpha * A + nu * B) * cs + (-alpha * B - nu * A) * sn)


def _spinning_site(omega, t):
    """Kinematics records (24 × len(t)) of a site at the origin spinning at constant ω about z."""
    K = np.zeros((24, t.size))
    ct, st = np.cos(omega * t), np.sin(omega * t)
    R = np.zeros((3, 3, t.size))
    R[0, 0], R[0, 1], R[1, 0], R[1, 1], R[2, 2] = ct, -st, st, ct, 1.0
    K[3:12] = R.reshape(9, t.size, order="F")
    K[17] = omega
    return K


# (c, k, ω, r0): the regimes again, k̄ = k − m ω² set through the spin where it can be
DRIVES = {
    "overdamped (thesis)": (30.0, 1000.0, 0.0, 0.05),
    "critical": (30.0, 1125.0, 0.0, 0.05),
    "underdamped": (5.0, 1000.0, 0.0, 0.05),
    "undamped": (0.0, 1000.0, 0.0, 0.05),
    "spin to kbar < 0": (30.0, 1000.0, np.sqrt(7500.0), 0.05),
    "spin to kbar < 0, undamped": (0.0, 1000.0, np.sqrt(7500.0), 0.05),
    "spin to overdamped": (5.0, 2000.0, np.sqrt(9000.0), 0.05),
}


@pytest.mark.parametrize("name", list(DRIVES))
def test_frozen_solver_is_exact_for_constant_coefficients(name):
    """Frozen coefficients are exact when the drive is constant: any step, every sample, to 1e-12.

    The bound is relative to max |r| over the run (k̄ < 0 grows ~e^7); the step errors are a few ulp
    each and 50 steps accumulate them.
    """
    c, k, omega, r0 = DRIVES[name]
    eq = SpringMassDamper("smd", "s", mass=M, k=k, c=c, r0=r0)
    sub = EquipmentSubsystem(eq, (0.0, 0.0, -9.81))  # gravity ⟂ the spring axis: F = k r0
    t = np.linspace(0.0, 0.5, 51)
    x0 = np.array([0.01, -0.3])
    tr = drive_equipment(sub, t, _spinning_site(omega, t), method="frozen", x0=x0)
    r_ex, v_ex = _analytic(c, k, omega, k * r0, x0[0], x0[1], t)
    scale = np.abs(r_ex).max()
    np.testing.assert_allclose(tr["smd.r"], r_ex, rtol=0, atol=1e-12 * scale)
    np.testing.assert_allclose(tr["smd.r_dot"], v_ex, rtol=0, atol=1e-12 * np.abs(v_ex).max())


def test_frozen_solver_exact_without_a_spring():
    """k̄ = 0 exactly (k = 0), a force from gravity along the axis: the thesis's F/k̄ does not exist."""
    eq = SpringMassDamper("smd", "s", mass=M, k=0.0, c=30.0)
    sub = EquipmentSubsystem(eq, (-9.81, 0.0, 0.0))
    t = np.linspace(0.0, 0.5, 51)
    tr = drive_equipment(sub, t, _spinning_site(0.0, t), method="frozen", x0=[0.02, 0.1])
    r_ex, v_ex = _analytic(30.0, 0.0, 0.0, M * -9.81, 0.02, 0.1, t)
    np.testing.assert_allclose(tr["smd.r"], r_ex, rtol=0, atol=1e-13 * np.abs(r_ex).max())
    np.testing.assert_allclose(tr["smd.r_dot"], v_ex, rtol=0, atol=1e-13 * np.abs(v_ex).max())


@pytest.mark.parametrize("side", [-1.0, 1.0])
def test_frozen_solver_near_critical_agrees_with_the_critical_formula(side):
    """Stiffness 1e-12 relative either side of critical: the solution differs from the critical
    one by ~1e-12 relative (observed 1.0e-12), so it must match to 1e-11.  The thesis's
    overdamped formula (3.32)–(3.34), dividing by λ₁ − λ₂ ≈ 1.5e-4 against α = 75, is off by
    4e-11 here and would fail."""
    k = 1125.0 * (1 + side * 1e-12)
    eq = SpringMassDamper("smd", "s", mass=M, k=k, c=30.0, r0=0.05)
    sub = EquipmentSubsystem(eq, (0.0, 0.0, -9.81))
    t = np.linspace(0.0, 0.2, 21)
    tr = drive_equipment(sub, t, _spinning_site(0.0, t), method="frozen", x0=[0.01, -0.3])
    r_c, v_c = _analytic(30.0, 1125.0, 0.0, k * 0.05, 0.01, -0.3, t)
    np.testing.assert_allclose(tr["smd.r"], r_c, rtol=0, atol=1e-11 * np.abs(r_c).max())
    np.testing.assert_allclose(tr["smd.r_dot"], v_c, rtol=0, atol=1e-11 * np.abs(v_c).max())


def test_integrated_solver_converges_at_fourth_order_on_the_same_drive():
    """RK4 on a constant-coefficient drive (underdamped): error slope ≥ 3.8 (exact order 4)."""
    c, k, omega, r0 = 5.0, 1000.0, 0.0, 0.05
    sub = EquipmentSubsystem(SpringMassDamper("smd", "s", mass=M, k=k, c=c, r0=r0), (0.0, 0.0, -9.81))
    errs, dts = [], [4e-3, 2e-3, 1e-3]
    for dt in dts:
        t = np.linspace(0.0, 0.4, int(round(0.4 / dt)) + 1)
        K = _spinning_site(omega, t)
        mid = _spinning_site(omega, t[:-1] + dt / 2)
        tr = drive_equipment(sub, t, K, interior={0.5: mid}, method="rk4", x0=[0.01, -0.3])
        errs.append(np.abs(tr["smd.r"] - _analytic(c, k, omega, k * r0, 0.01, -0.3, t)[0]).max())
    order = np.polyfit(np.log(dts), np.log(errs), 1)[0]
    assert order >= 3.8, (errs, order)


def test_frozen_solver_rejects_other_equipment():
    sub = EquipmentSubsystem(Pendulum("pend", "s", mass=1.0, length=0.3), (0.0, -9.81, 0.0))
    with pytest.raises(UnsupportedEquipmentError, match="spring-mass-damper only"):
        frozen_smd_step(sub)
