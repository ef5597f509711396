"""Exact transition of the constant-coefficient spring-mass-damper, every regime.

Over one step the thesis freezes the coefficients of the driven
spring-mass-damper, (3.28): ``m r̈ + c ṙ + k̄ r = F``.  With

    α = c / (2m) ≥ 0,    κ = k̄ / m (any sign),    f = F / m,

the exact solution after a time ``t`` from ``(r, ṙ)`` is the affine map

    r(t) = a0 r + a1 ṙ + Φ f
    ṙ(t) = −κ a1 r + (a0 − 2α a1) ṙ + a1 f

where, with the eigenvalues λ = −α ± μ, μ² = α² − κ (the discriminant):

* ``a1 = e^{−αt} sinh(μt)/μ`` is the impulse response (``= t e^{−αt}`` when
  critically damped, ``e^{−αt} sin(νt)/ν`` when underdamped, ν² = −μ²);
* ``a0 = e^{−αt} (cosh(μt) + α sinh(μt)/μ)`` the response to a unit
  displacement;
* ``Φ = ∫₀ᵗ a1 = (1 − a0)/κ`` the response to a unit constant force
  (``t²/2 − …`` and finite at κ = 0, where the thesis's particular solution
  F/k̄ (3.31) does not exist).

All three are entire functions of α, κ and t, but no single formula
evaluates them without cancellation everywhere, so :func:`smd_transition`
chooses between three, with ``A = αt``, ``γ = κt²``, ``s = μ²t² = A² − γ``
and ``ρ = A + √|γ|``:

1. ``ρ ≤ 1`` (a short step on the system's time scale): the Taylor series of
   the three responses in dimensionless time, summed to ``SERIES_TERMS``
   terms (remainder below 2⁻⁵⁴, at most ~8 ulp lost to alternating terms);
2. ``ρ > 1`` and ``s ≥ 1/4`` (real eigenvalues at least ``1/t`` apart:
   overdamped, or k̄ < 0, the growing solutions): exponentials of the two
   real eigenvalues, the slow one as ``λ₁ = −κ/(α + μ)`` (no cancellation),
   and Φ as the second divided difference of ``e^{zt}`` over ``{0, λ₁, λ₂}``
   taken across its two outermost points (loses at most a factor ~3);
3. otherwise (``s < 1/4``: near-critical, critical or underdamped, with
   ``γ ≥ 9/64``): ``cosh(μt)`` and ``sinh(μt)/(μt)`` as entire functions of
   ``s`` (their series for ``|s| ≤ 1/4``, ``cos``/``sin`` below), and
   ``Φ = (1 − a0)/κ``, exact to a few ulp of ``t²`` since ``γ ≥ 9/64``.

So the critical and near-critical cases (``s → 0``) never divide by μ, and
k̄ = 0 never divides by k̄.  The frozen solver builds one of these per step
(:func:`equipoise.driven.secondary.frozen_smd_step`).
"""

from __future__ import annotations

import math

import casadi as ca

SERIES_TERMS = 26  # regime 1: rho <= 1 => |lambda t| <= 2, and 2^26/26! < 2e-19
_TRIG_TERMS = 10   # cosh/sinh(x)/x series for |s| <= 1/4: 0.25^10/20! ~ 4e-25


def _series_responses(A, G):
    """``(Z(1), Y(1), P(1))`` for ``x'' + 2A x' + G x = 0`` in time u ∈ [0, 1] by Taylor series.

    Z: Z(0)=1, Z'(0)=0; Y: Y(0)=0, Y'(0)=1; P = ∫Y.  Coefficients obey
    ``x_{n+2} = −(2A (n+1) x_{n+1} + G x_n) / ((n+2)(n+1))``.
    """
    z = [1.0, 0.0]
    y = [0.0, 1.0]
    for n in range(SERIES_TERMS - 2):
        d = 1.0 / ((n + 2) * (n + 1))
        z.append(-(2 * A * (n + 1) * z[n + 1] + G * z[n]) * d)
        y.append(-(2 * A * (n + 1) * y[n + 1] + G * y[n]) * d)
    Z = sum(reversed(z[1:]), z[0])  # smallest terms first
    Y = sum(reversed(y[1:]), y[0])
    P = sum(reversed([y[n] / (n + 1) for n in range(1, SERIES_TERMS)]), 0.0)
    return Z, Y, P


def _phi1(z):
    """``(e^z − 1)/z``, entire: series near 0, ``expm1`` elsewhere."""
    small = ca.fabs(z) < 0.5
    ser = 1.0
    term = 1.0
    for j in range(2, 16):  # 0.5^15/16! ~ 1.5e-18
        term = term * z / j
        ser = ser + term
    zs = ca.if_else(small, 1.0, z)
    return ca.if_else(small, ser, ca.expm1(zs) / zs)


def _cosh_sinhc(s):
    """``(cosh √s, sinh(√s)/√s)`` for any real ``s`` (cos, sin(x)/x for s < 0), entire in s."""
    # Horner forms: C = Σ s^n/(2n)!, S = Σ s^n/(2n+1)!
    c_ser = 1.0
    s_ser = 1.0
    for n in reversed(range(1, _TRIG_TERMS)):
        c_ser = 1.0 + s * c_ser / ((2 * n - 1) * (2 * n))
        s_ser = 1.0 + s * s_ser / ((2 * n) * (2 * n + 1))
    nu = ca.sqrt(ca.fmax(-s, 0.25))
    x = ca.sqrt(ca.fmax(s, 0.25))
    c_big = ca.if_else(s < 0, ca.cos(nu), ca.cosh(x))
    s_big = ca.if_else(s < 0, ca.sin(nu) / nu, ca.sinh(x) / x)
    small = ca.fabs(s) <= 0.25
    return ca.if_else(small, c_ser, c_big), ca.if_else(small, s_ser, s_big)


def smd_transition(alpha, kappa, t):
    """``(a0, a1, Φ)`` of the module docstring, as CasADi expressions (``alpha ≥ 0``, ``t > 0``)."""
    A = alpha * t
    G = kappa * t * t
    s = A * A - G
    rho = A + ca.sqrt(ca.fabs(G))

    # 1. series in dimensionless time
    Z, Y, P = _series_responses(A, G)
    r1 = (Z, t * Y, t * t * P)

    # 2. two real eigenvalues, well separated (s >= 1/4)
    mu_t = ca.sqrt(ca.fmax(s, 0.25))
    l1 = -G / (A + mu_t)  # lambda1 * t, the slow one (> 0 when kbar < 0)
    l2 = -A - mu_t        # lambda2 * t
    E1, E2 = ca.exp(l1), ca.exp(l2)
    w = 2 * mu_t          # (lambda1 - lambda2) t >= 1
    a1_t = (E1 - E2) / w  # a1 / t
    a0_2 = (l1 * E2 - l2 * E1) / w
    p1 = _phi1(l1)
    # f[0, l1, l2] across the outermost pair: (0, l2) when l1 <= 0, (l1, l2) when l1 > 0
    l2_safe = ca.if_else(l2 < 0, l2, -1.0)
    P2 = ca.if_else(G >= 0, (a1_t - p1) / l2_safe, (p1 - _phi1(l2)) / w)
    r2 = (a0_2, t * a1_t, t * t * P2)

    # 3. cosh/sinh entire in the discriminant (critical, near-critical, underdamped)
    C, Sc = _cosh_sinhc(s)
    eA = ca.exp(-A)
    a0_3 = eA * (C + A * Sc)
    G_safe = ca.if_else(ca.fabs(G) > 0.1, G, 1.0)
    r3 = (a0_3, t * eA * Sc, t * t * (1 - a0_3) / G_safe)

    out = []
    for x1, x2, x3 in zip(r1, r2, r3):
        out.append(ca.if_else(rho <= 1.0, x1, ca.if_else(s >= 0.25, x2, x3)))
    return tuple(out)


def transition_function() -> ca.Function:
    """``smd_transition`` as a Function ``(alpha, kappa, t) -> (a0, a1, Phi)`` (for tests and inspection)."""
    a, k, t = ca.SX.sym("alpha"), ca.SX.sym("kappa"), ca.SX.sym("t")
    return ca.Function("smd_transition", [a, k, t], list(smd_transition(a, k, t)),
                       ["alpha", "kappa", "t"], ["a0", "a1", "Phi"])


def regime(alpha: float, kappa: float, t: float) -> int:
    """Which formula :func:`smd_transition` uses (1, 2 or 3), for tests and docs."""
    A, G = alpha * t, kappa * t * t
    if A + math.sqrt(abs(G)) <= 1.0:
        return 1
    return 2 if A * A - G >= 0.25 else 3
