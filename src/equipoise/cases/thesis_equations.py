"""The thesis's closed-form equations, written out by hand in plain NumPy.

This module is the *independent* reference against which the one kernel
(:mod:`equipoise.dynamics.kernel`) is tested: nothing here calls CasADi or
the kernel.  Each function transcribes equations of Choi (2012), *Multibody
dynamics of mechanism with secondary system* (M.S. thesis, U. Iowa); the
numbers in the docstrings are the thesis's.  See ``docs/thesis-equations.md``.

Conventions (all of the thesis's, as its equations use them)
------------------------------------------------------------
* Planar, world X right, Y up, gravity ``g`` along −Y.  Angles are
  counter-clockwise positive.  ``θ1`` is link 1's angle from +X; ``θ2`` is
  measured from link 1 (relative).  Moments are the z components (CCW +).
* ``θ`` (no index) is the absolute angle of the link that carries the
  secondary system: ``θ = θ1`` (one link), ``θ = θ1 + θ2`` (two links).
  ``e = (cos θ, sin θ)`` is that link's axis (the thesis's local x2) and
  ``e⊥ = (−sin θ, cos θ)`` its normal (local y2).
* The secondary is a point mass ``m`` at ``p_m = p_B + r e``, with B the tip
  of the link.  ``r`` is the mass's position along the axis, ``Δr = r − r0``
  the spring's stretch; spring force ``k Δr``, damper force ``c ṙ``.
* Every equation of motion is written ``M(q) q̈ + h(q, q̇) = 0`` (no
  actuation): ``h`` gathers the Coriolis/centrifugal, gravity, spring and
  damper terms.  That is the sign of equipoise's
  ``inverse_dynamics(q, v, a) = M a + h`` (the torque needed for ``a``).
* States are arrays whose *last* axis is the coordinate, in equipoise's
  order: ``(θ1, r)``, ``(θ1, θ2, r)`` or ``(θ1, θ2)``.  Leading axes
  broadcast, so a batch of states is evaluated at once.

Variants
--------
* (2.5), (2.19)–(2.21) write the link's inertia about the pivot as
  ``I = m1 L²/4`` with no ``I_c``: a point mass at ``L/2``.  Those functions
  reproduce that reading (equipoise's ``planar_chain(..., point_mass=True)``);
  :func:`one_link_smd` takes ``I_c1`` to add a rod's own inertia.
  :func:`one_link_rod` is the uniform-rod pendulum, ``I = m1 L²/3``.
* Chapter 3 uses uniform rods, ``I_c = m L²/12`` (3.4).

Errata applied (each checked against an independent derivation and the kernel)
------------------------------------------------------------------------------
* (3.7), (3.26), (3.27): ``sin(θ̇1 + θ̇2)`` must read ``sin(θ1 + θ2)``, as
  (3.29) has it.
* (3.10) prints ``[Ẍm; Ÿm] = [a_r; a_θ] = Rᵀ [Ẍm; Ÿm]``; it means
  ``[a_r; a_θ] = R(θ)ᵀ [Ẍm; Ÿm]``.
* (3.18)'s ``F`` is the force that the primary exerts *on the secondary* at
  B (``F = F_p1 e − F_per1 e⊥``), not the reaction on the primary.  With the
  definitions of ``F_per1`` and ``F_p1`` under (3.25), the generalized forces
  on the primary are ``Q_i = −Fᵀ ∂r_p/∂θ_i``: (3.22) and (3.23) as printed
  have the wrong sign.  :func:`printed_generalized_forces` keeps the printed
  form; :func:`generalized_forces` is the corrected one.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

THREE_HALVES_PI = 1.5 * np.pi


@dataclass(frozen=True)
class Parameters:
    """Physical parameters (SI).  Chapter 2 ignores ``L2, m2``."""

    L1: float = 1.2
    m1: float = 1.2
    L2: float = 0.9
    m2: float = 0.8
    m: float = 0.2
    k: float = 1000.0
    c: float = 30.0
    r0: float = 0.0
    g: float = 9.81

    @classmethod
    def table_2_2(cls) -> "Parameters":
        """One link with a spring-mass-damper (Table 2-2; Table 2-1 is its link)."""
        return cls(L1=1.0, m1=1.0, L2=0.0, m2=0.0)

    @classmethod
    def table_3_1(cls) -> "Parameters":
        """Two links with a spring-mass-damper (Table 3-1)."""
        return cls()


@dataclass(frozen=True, eq=False)
class EquationTerms:
    """``M(q) q̈ + h(q, q̇) = 0``: mass matrix ``M`` (…, n, n) and bias ``h`` (…, n)."""

    M: np.ndarray
    h: np.ndarray

    def residual(self, qdd) -> np.ndarray:
        """``M q̈ + h``: what an actuator would have to supply for ``q̈``."""
        return np.einsum("...ij,...j->...i", self.M, np.asarray(qdd, float)) + self.h


def _matrix(rows) -> np.ndarray:
    """Stack nested lists of broadcastable entries into an array (…, n, n)."""
    flat = np.broadcast_arrays(*[np.asarray(x, float) for row in rows for x in row])
    n = len(rows)
    return np.stack(flat, axis=-1).reshape(flat[0].shape + (n, n))


def _vector(entries) -> np.ndarray:
    return np.stack(np.broadcast_arrays(*[np.asarray(x, float) for x in entries]), axis=-1)


def _split(x, n: int):
    x = np.asarray(x, float)
    if x.shape[-1] != n:
        raise ValueError(f"expected {n} coordinates on the last axis, got shape {x.shape}")
    return tuple(x[..., i] for i in range(n))


# --- Chapter 2: one link -------------------------------------------------------


def one_link_2_5(q, qd, p: Parameters) -> EquationTerms:
    """(2.5): ``I θ̈1 + (m1 g L1/2) cos θ1 = 0`` with ``I = m1 L1²/4``.

    The thesis's one-link pendulum: mass ``m1`` at ``L1/2`` with no inertia of
    its own (point-mass reading).  ``q = (θ1,)``.
    """
    (th,) = _split(q, 1)
    return EquationTerms(_matrix([[p.m1 * p.L1**2 / 4 + 0 * th]]),
                         _vector([p.m1 * p.g * p.L1 / 2 * np.cos(th)]))


def one_link_rod(q, qd, p: Parameters) -> EquationTerms:
    """The uniform-rod one-link pendulum (not in the thesis as such).

    ``I = m1 L1²/4 + m1 L1²/12 = m1 L1²/3`` about the pivot (parallel axes with
    the rod's own ``I_c`` of (3.4)): ``(m1 L1²/3) θ̈1 + (m1 g L1/2) cos θ1 = 0``.
    """
    (th,) = _split(q, 1)
    return EquationTerms(_matrix([[p.m1 * p.L1**2 / 3 + 0 * th]]),
                         _vector([p.m1 * p.g * p.L1 / 2 * np.cos(th)]))


def one_link_smd(q, qd, p: Parameters, *, I_c1: float = 0.0) -> EquationTerms:
    """(2.19)–(2.20): one link with the spring-mass-damper at its tip, ``q = (θ1, r)``.

    (2.19)  ``¼(L1²(4m + m1) + 8 L1 m r + 4 m r²) θ̈1 + 2 m (L1 + r) ṙ θ̇1
    = −½ g (L1 (2m + m1) + 2 m r) cos θ1``

    (2.20)  ``m r̈ + c ṙ + (k − m θ̇1²) r = m L1 θ̇1² − m g sin θ1 + k r0``

    There is no ``θ̈1``–``r̈`` coupling: the mass slides along the radius.
    ``I_c1`` (default 0, the thesis's reading) adds a rod's own inertia to the
    ``θ1θ1`` entry; ``I_c1 = m1 L1²/12`` is the uniform rod.
    """
    th, r = _split(q, 2)
    thd, rd = _split(qd, 2)
    L, m1, m, g = p.L1, p.m1, p.m, p.g
    M11 = 0.25 * (L**2 * (4 * m + m1) + 8 * L * m * r + 4 * m * r**2) + I_c1
    h1 = 2 * m * (L + r) * rd * thd + 0.5 * g * (L * (2 * m + m1) + 2 * m * r) * np.cos(th)
    h2 = p.c * rd + (p.k - m * thd**2) * r - m * L * thd**2 + m * g * np.sin(th) - p.k * p.r0
    return EquationTerms(_matrix([[M11, 0 * th], [0 * th, m + 0 * th]]), _vector([h1, h2]))


@dataclass(frozen=True, eq=False)
class OneLinkCoupling:
    """(2.22)–(2.26) for the one-link system (arrays over the batch).

    ``a_theta`` (2.22) and ``a_r`` (2.25): the mass's acceleration along
    ``e⊥`` and ``e``.  ``F_theta = m a_theta`` (2.23), ``F_r = m a_r`` (2.26).
    ``M`` (2.24): the moment about the joint A (CCW +) of the mass's
    effective force ``m a_m`` plus its weight's reaction ``−m g``,
    ``M = ẑ·[(p_m − p_A) × m (a_m − g)]``: the secondary's extra terms in the
    θ1 equation.  The moment that the secondary exerts on the link about A is
    ``−M``.
    """

    a_theta: np.ndarray
    a_r: np.ndarray
    F_theta: np.ndarray
    F_r: np.ndarray
    M: np.ndarray


def one_link_coupling(q, qd, qdd, p: Parameters) -> OneLinkCoupling:
    """(2.22)–(2.26) at ``q = (θ1, r)``, ``q̇``, ``q̈``."""
    th, r = _split(q, 2)
    thd, rd = _split(qd, 2)
    thdd, rdd = _split(qdd, 2)
    L, m, g = p.L1, p.m, p.g
    a_theta = (L + r) * thdd + 2 * rd * thd                     # (2.22)
    F_theta = a_theta * m                                        # (2.23)
    M = a_theta * (L + r) * m + g * m * (L + r) * np.cos(th)     # (2.24)
    a_r = rdd - (L + r) * thd**2                                 # (2.25)
    F_r = m * rdd - m * (L + r) * thd**2                         # (2.26)
    return OneLinkCoupling(a_theta, a_r, F_theta, F_r, M)


def driven_smd_2_12(r, rd, *, theta, theta_d, xdd, ydd, p: Parameters):
    """(2.12): ``r̈`` of the spring-mass-damper driven by a moving base.

    ``m r̈ + c ṙ + (k − m θ̇²) r = k r0 − m ẍ cos θ − m (g + ÿ) sin θ``

    ``(x, y)`` is the world position of the base point B (the attachment),
    ``θ`` the absolute angle of the axis the mass slides on (the thesis's
    ``θ_i``; its ``θ̇_l`` is ``θ̇_i``).  The base's velocity and angular
    acceleration do not enter.
    """
    m = p.m
    rhs = p.k * p.r0 - m * xdd * np.cos(theta) - m * (p.g + ydd) * np.sin(theta)
    return (rhs - p.c * rd - (p.k - m * theta_d**2) * r) / m


# --- Chapter 3: two links ------------------------------------------------------


def two_link_smd(q, qd, p: Parameters) -> EquationTerms:
    """(3.5)–(3.7): two uniform rods with the spring-mass-damper at link 2's tip.

    ``q = (θ1, θ2, r)``.  Transcribed term by term; (3.7) with the typo
    corrected: ``− m{(L2 + r)(θ̇1 + θ̇2)² + L1 θ̇1² cos θ2 − g sin(θ1 + θ2)}``.
    ``k Δr = k (r − r0)``.  The θ2 row has no ``r̈`` term.
    """
    t1, t2, r = _split(q, 3)
    d1, d2, rd = _split(qd, 3)
    L1, L2, m1, m2, m, g = p.L1, p.L2, p.m1, p.m2, p.m, p.g
    c2, s2, c12 = np.cos(t2), np.sin(t2), np.cos(t1 + t2)
    # (3.5) coefficients
    M11 = (L2**2 * m + L2**2 * m2 / 3 + L1**2 * (m + m1 / 3 + m2) + 2 * L2 * m * r + m * r**2
           + L1 * (L2 * (2 * m + m2) + 2 * m * r) * c2)
    M12 = L2**2 * (m + m2 / 3) + 2 * L2 * m * r + m * r**2 + L1 / 2 * (L2 * (2 * m + m2) + 2 * m * r) * c2
    M13 = L1 * m * s2
    h1 = (0.5 * (g * L1 * (m1 + 2 * m2) * np.cos(t1)
                 + L2 * m2 * (g * c12 - L1 * d2 * (2 * d1 + d2) * s2))
          + m * (2 * L2 * rd * d1 + 2 * L2 * rd * d2 + g * L1 * np.cos(t1) + 2 * L1 * rd * d1 * c2
                 + 2 * L1 * rd * d2 * c2 + g * L2 * c12 - 2 * L1 * L2 * d1 * d2 * s2 - L1 * L2 * d2**2 * s2
                 + r * (2 * rd * d1 + 2 * rd * d2 + g * c12 - 2 * L1 * d1 * d2 * s2 - L1 * d2**2 * s2)))
    # (3.6)
    M22 = L2**2 * m + L2**2 * m2 / 3 + 2 * L2 * m * r + m * r**2
    h2 = (0.5 * g * L2 * m2 * c12 + 0.5 * L1 * L2 * m2 * d1**2 * s2
          + m * (2 * L2 * rd * d1 + 2 * L2 * rd * d2 + g * L2 * c12 + L1 * L2 * d1**2 * s2
                 + r * (2 * rd * d1 + 2 * rd * d2 + g * c12 + L1 * d1**2 * s2)))
    # (3.7), corrected
    h3 = (p.c * rd + p.k * (r - p.r0)
          - m * ((L2 + r) * (d1 + d2) ** 2 + L1 * d1**2 * c2 - g * np.sin(t1 + t2)))
    z = 0 * t1
    M = _matrix([[M11, M12, M13], [M12, M22, z], [M13, z, m + z]])
    return EquationTerms(M, _vector([h1, h2, h3]))


def two_link_3_24_3_25(q, qd, p: Parameters) -> EquationTerms:
    """Left-hand sides of (3.24)–(3.25): the two-link primary alone, ``q = (θ1, θ2)``.

    (3.24)  ``[L1² m1/3 + L1² m2 + L2² m2/3 + L1 L2 m2 cos θ2] θ̈1
    + [L2² m2/3 + ½ L1 L2 m2 cos θ2] θ̈2 + ½ g L1 m1 cos θ1 + g L1 m2 cos θ1
    + ½ g L2 m2 cos(θ1 + θ2) − L1 L2 m2 θ̇1 θ̇2 sin θ2 − ½ L1 L2 m2 θ̇2² sin θ2``

    (3.25)  ``[L2² m2/3 + ½ L1 L2 m2 cos θ2] θ̈1 + [L2² m2/3] θ̈2
    + ½ g L2 m2 cos(θ1 + θ2) + ½ L1 L2 m2 θ̇1² sin θ2``
    """
    t1, t2 = _split(q, 2)
    d1, d2 = _split(qd, 2)
    L1, L2, m1, m2, g = p.L1, p.L2, p.m1, p.m2, p.g
    c2, s2, c12 = np.cos(t2), np.sin(t2), np.cos(t1 + t2)
    M11 = L1**2 * m1 / 3 + L1**2 * m2 + L2**2 * m2 / 3 + L1 * L2 * m2 * c2
    M12 = L2**2 * m2 / 3 + 0.5 * L1 * L2 * m2 * c2
    M22 = L2**2 * m2 / 3 + 0 * t1
    h1 = (0.5 * g * L1 * m1 * np.cos(t1) + g * L1 * m2 * np.cos(t1) + 0.5 * g * L2 * m2 * c12
          - L1 * L2 * m2 * d1 * d2 * s2 - 0.5 * L1 * L2 * m2 * d2**2 * s2)
    h2 = 0.5 * g * L2 * m2 * c12 + 0.5 * L1 * L2 * m2 * d1**2 * s2
    return EquationTerms(_matrix([[M11, M12], [M12, M22]]), _vector([h1, h2]))


def secondary_accelerations_3_10(q, qd, qdd, p: Parameters):
    """(3.8)–(3.10): ``(a_r, a_θ)``, the mass's acceleration along ``e`` and ``e⊥``.

    ``[a_r; a_θ] = R(θ1 + θ2)ᵀ [Ẍm; Ÿm]``, expanded:

    ``a_r = r̈ − (L2 + r)(θ̇1 + θ̇2)² − L1 cos θ2 θ̇1² + L1 sin θ2 θ̈1``

    ``a_θ = 2 ṙ (θ̇1 + θ̇2) + L1 sin θ2 θ̇1² + (L2 + L1 cos θ2 + r) θ̈1 + (L2 + r) θ̈2``

    (written here exactly as the thesis's term list under (3.10)).
    """
    t1, t2, r = _split(q, 3)
    d1, d2, rd = _split(qd, 3)
    dd1, dd2, rdd = _split(qdd, 3)
    L1, L2 = p.L1, p.L2
    c2, s2 = np.cos(t2), np.sin(t2)
    a_r = (-L2 * d1**2 - L1 * c2 * d1**2 - r * d1**2 - 2 * L2 * d1 * d2 - 2 * r * d1 * d2
           - L2 * d2**2 - r * d2**2 + rdd + L1 * s2 * dd1)
    a_theta = (2 * rd * d1 + L1 * s2 * d1**2 + 2 * rd * d2 + L2 * dd1 + L1 * c2 * dd1 + r * dd1
               + L2 * dd2 + r * dd2)
    return a_r, a_theta


@dataclass(frozen=True, eq=False)
class Reactions:
    """(3.11)–(3.15) at B, the tip of link 2 (arrays over the batch).

    * ``F_r = m a_r``, ``F_theta = m a_θ`` (3.11)–(3.12): the mass's
      effective force along ``e`` and ``e⊥``.
    * ``F_per1`` (3.13): the force that the secondary exerts on the primary
      at B, component along ``+e⊥`` (local y2).  ``F_per2 = −F_per1`` is the
      primary's force on the secondary along ``+e⊥``.
    * ``F_p1`` (3.14): the force on the primary at B is ``−F_p1 e``, so
      ``F_p1`` is its component along ``−e`` (``F_p1 < 0`` is the mass
      pulling B outward, as when it hangs).  ``F_p2 = −F_p1``; the force on
      the secondary is ``−F_p2 e``.
    * ``M_B1`` (3.15): the couple (CCW +) that the secondary exerts on the
      primary at B; ``M_B2 = −M_B1`` acts on the secondary.

    In vector form the wrench on the primary at B is
    ``f = F_per1 e⊥ − F_p1 e`` and ``n_B = M_B1 ẑ``.
    """

    F_r: np.ndarray
    F_theta: np.ndarray
    F_per1: np.ndarray
    F_p1: np.ndarray
    M_B1: np.ndarray


def reactions_3_13_3_15(q, qd, qdd, p: Parameters) -> Reactions:
    """(3.11)–(3.15) with ``F_g = m g``, ``θ = θ1 + θ2``, ``r`` measured from B.

    ``F_per2 = F_θ − F_g sin(3π/2 − θ) = −F_per1``,
    ``F_p2 = −F_r + F_g cos(3π/2 − θ) = −F_p1``,
    ``M_B2 = F_g r cos θ + F_θ r = −M_B1``.
    """
    t1, t2, r = _split(q, 3)
    a_r, a_theta = secondary_accelerations_3_10(q, qd, qdd, p)
    F_r, F_theta = p.m * a_r, p.m * a_theta                      # (3.11), (3.12)
    F_g = p.m * p.g
    th = t1 + t2
    F_per2 = F_theta - F_g * np.sin(THREE_HALVES_PI - th)        # (3.13)
    F_p2 = -F_r + F_g * np.cos(THREE_HALVES_PI - th)             # (3.14)
    M_B2 = F_g * r * np.cos(th) + F_theta * r                    # (3.15)
    return Reactions(F_r, F_theta, -F_per2, -F_p2, -M_B2)


def force_3_18(q, reactions: Reactions) -> np.ndarray:
    """(3.18) as printed: ``F = F_per1 (cos, sin)(3π/2 + θ) + F_p1 (cos θ, sin θ)``.

    This is ``F_p1 e − F_per1 e⊥``: the force on the *secondary* (see the
    module's errata).  Shape (…, 2).
    """
    t1, t2 = _split(np.asarray(q, float)[..., :2], 2)
    th, R = t1 + t2, reactions
    return _vector([R.F_per1 * np.cos(THREE_HALVES_PI + th) + R.F_p1 * np.cos(th),
                    R.F_per1 * np.sin(THREE_HALVES_PI + th) + R.F_p1 * np.sin(th)])


def tip_jacobian_3_20_3_21(q, p: Parameters) -> np.ndarray:
    """(3.19)–(3.21): ``∂r_p/∂θ1`` and ``∂r_p/∂θ2`` of the tip B, as columns (…, 2, 2)."""
    t1, t2 = _split(np.asarray(q, float)[..., :2], 2)
    s1, c1, s12, c12 = np.sin(t1), np.cos(t1), np.sin(t1 + t2), np.cos(t1 + t2)
    return _matrix([[-p.L1 * s1 - p.L2 * s12, -p.L2 * s12], [p.L1 * c1 + p.L2 * c12, p.L2 * c12]])


def printed_generalized_forces(q, reactions: Reactions, p: Parameters) -> np.ndarray:
    """(3.22)–(3.23) exactly as printed, ``Q_i = Fᵀ ∂r_p/∂θ_i`` with ``F`` of (3.18).

    Wrong in sign as generalized forces on the primary (see the module's
    errata); kept so that the erratum itself is tested.  Shape (…, 2).
    """
    t1, t2 = _split(np.asarray(q, float)[..., :2], 2)
    th, R = t1 + t2, reactions
    c, s = np.cos(THREE_HALVES_PI + th), np.sin(THREE_HALVES_PI + th)
    Q1 = (-(R.F_per1 * c + R.F_p1 * np.cos(th)) * (p.L1 * np.sin(t1) + p.L2 * np.sin(th))
          + (p.L1 * np.cos(t1) + p.L2 * np.cos(th)) * (R.F_p1 * np.sin(th) + R.F_per1 * s))
    Q2 = R.F_per1 * p.L2 * (-c * np.sin(th) + np.cos(th) * s)
    return _vector([Q1, Q2])


def generalized_forces(q, reactions: Reactions, p: Parameters) -> np.ndarray:
    """Corrected (3.22)–(3.23): ``Q_i = fᵀ ∂r_p/∂θ_i`` with ``f = −F`` the force on the primary."""
    return -printed_generalized_forces(q, reactions, p)


def primary_loads_3_16_3_17(q, reactions: Reactions, p: Parameters) -> np.ndarray:
    """Right-hand sides of (3.16)–(3.17), ``Q_i + M_B1``, with the corrected ``Q``.

    ``M_B1`` enters both joints because both turn link 2.  With these loads
    the primary-alone equations (3.24)–(3.25) reproduce (3.5)–(3.6):
    ``LHS_(3.24–25) = Q + M_B1``.  Shape (…, 2).
    """
    return generalized_forces(q, reactions, p) + reactions.M_B1[..., None]
