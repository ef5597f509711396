"""Static equilibrium of the equipment with the body held still: the minimum of potential energy.

With the body held at ``q_body`` and everything at rest, the equipment's
coordinates ``q_e`` are in equilibrium where the generalized forces vanish,
``g(q_e) = ID(q, 0, 0)[equipment rows] = ∂V/∂q_e = 0``, and the equilibrium
is stable where the Hessian ``∂²V/∂q_e²`` is positive semi-definite.  Plain
Newton on ``g = 0`` fails where that Hessian is singular, as for a pendulum
pointing along a horizontal link (gravity's torque is largest there and its
derivative zero), and may converge to an unstable equilibrium.  So
:func:`static_equilibrium` *minimises* ``V`` instead:

* Newton steps on the Hessian with its eigenvalues replaced by their
  magnitudes (bounded away from zero), so every step descends; each step is
  at most 0.5 (rad or m) in every coordinate, and an Armijo backtracking line
  search on ``V`` accepts it;
* from the items' default states and, for revolute coordinates, from those
  turned by ±π/2 and π;
* of the converged points, the stable one with the lowest ``V`` is taken.

When ``∇V`` differs from ``g`` (forces that are not a potential's), the
merit function is ``½|g|²`` and its Gauss–Newton step is used instead; the
stability test is then on the symmetric part of ``∂g/∂q_e``.
:class:`~equipoise.errors.EquilibriumError` names the items that could not
be balanced and what to do instead.
"""

from __future__ import annotations

from typing import Sequence

import casadi as ca
import numpy as np

from equipoise.dynamics import kernel as K
from equipoise.errors import EquilibriumError
from equipoise.system.assembly import System

MAX_STEP = 0.5          # rad or m per Newton step, in every coordinate
MAX_ITERATIONS = 200
TURNS = (np.pi / 2, -np.pi / 2, np.pi)  # added to revolute equipment coordinates: further starts


def _functions(system: System, q_primary) -> ca.Function:
    n, m = system.nq, system.primary.nq
    qe = ca.SX.sym("qe", n - m)
    q = ca.vertcat(ca.DM(np.asarray(q_primary, float)), qe)
    g = K.inverse_dynamics(system.model, q, ca.DM.zeros(n), ca.DM.zeros(n))[m:]
    V = K.potential_energy(system.model, q)
    return ca.Function("equilibrium", [qe], [V, g, ca.jacobian(g, qe), ca.gradient(V, qe)])


def _minimise(F: ca.Function, x: np.ndarray, tol: float, potential: bool):
    """``(x, converged, g, H)`` of the descent of the module docstring from ``x``."""
    def merit(x):
        V, g, _, _ = F(x)
        return float(V) if potential else 0.5 * float(ca.sumsqr(g))

    for _ in range(MAX_ITERATIONS):
        V, g, H, _ = F(x)
        g, H = np.asarray(g, float).ravel(), np.asarray(H, float)
        if not np.all(np.isfinite(g)) or not np.all(np.isfinite(H)):
            return x, False, g, H
        if np.max(np.abs(g)) <= tol * max(1.0, float(np.max(np.abs(H)))):
            return x, True, g, H
        if potential:
            lam, U = np.linalg.eigh(0.5 * (H + H.T))
            floor = 1e-8 * max(1.0, float(np.max(np.abs(lam))))
            d = -U @ ((U.T @ g) / np.maximum(np.abs(lam), floor))
            slope = float(g @ d)
        else:
            d = -np.linalg.lstsq(H, g, rcond=None)[0]
            slope = -float(g @ g)  # the derivative of ½|g|² along the Gauss–Newton step
        big = float(np.max(np.abs(d)))
        if big > MAX_STEP:
            d, slope = d * (MAX_STEP / big), slope * (MAX_STEP / big)
        f0, alpha = merit(x), 1.0
        while alpha > 1e-10 and merit(x + alpha * d) > f0 + 1e-4 * alpha * slope:
            alpha *= 0.5
        if alpha <= 1e-10:  # no descent left: stationary to round-off, or stuck
            V, g, H, _ = F(x)
            g, H = np.asarray(g, float).ravel(), np.asarray(H, float)
            ok = np.max(np.abs(g)) <= 1e3 * tol * max(1.0, float(np.max(np.abs(H))))
            return x, bool(ok), g, H
        x = x + alpha * d
    V, g, H, _ = F(x)
    return x, False, np.asarray(g, float).ravel(), np.asarray(H, float)


def _starts(system: System) -> list[np.ndarray]:
    x0 = np.concatenate([e.initial_state()[: e.nq] for e in system.equipment])
    m = system.primary.nq
    revolute = np.array([j.kind == "revolute" for j in system.model.coordinate_joints][m:], bool)
    out = [x0]
    if revolute.any():
        out += [x0 + turn * revolute for turn in TURNS]
    return out


def static_equilibrium(system: System, q_primary: Sequence[float], *, tol: float = 1e-12) -> dict[str, np.ndarray]:
    """Every item at rest in stable static equilibrium with the body held at ``q_primary``.

    Returns ``{item: [q_e; v_e = 0]}`` (see the module docstring); raises
    :class:`~equipoise.errors.EquilibriumError` when no stable equilibrium is found.
    """
    n, m = system.nq, system.primary.nq
    if n == m:
        return {}
    F = _functions(system, q_primary)
    x_test = _starts(system)[0]
    _, g, _, dV = (np.asarray(v, float).ravel() for v in F(x_test))
    potential = bool(np.max(np.abs(g - dV)) <= 1e-9 * max(1.0, float(np.max(np.abs(g)))))
    found, worst = [], None
    for x0 in _starts(system):
        x, ok, g, H = _minimise(F, x0, tol, potential)
        if not ok:
            if worst is None or np.max(np.abs(g)) < np.max(np.abs(worst[1])):
                worst = (x, g)
            continue
        lam = np.linalg.eigvalsh(0.5 * (H + H.T))
        stable = float(lam.min()) >= -1e-9 * max(1.0, float(np.max(np.abs(lam))))
        V = float(F(x)[0])
        found.append((not stable, V, x))
    stable = [f for f in found if not f[0]]
    if not stable:
        raise _failure(system, found, worst)
    x = min(stable, key=lambda f: f[1])[2]
    out = {}
    for e in system.equipment:
        s = system.equipment_slice(e.name)
        out[e.name] = np.r_[x[s.start - m:s.stop - m], np.zeros(e.nq)]
    return out


def _failure(system: System, found, worst) -> EquilibriumError:
    m = system.primary.nq
    names = system.model.coordinate_names[m:]
    if found:  # stationary points, none stable
        items = [e.name for e in system.equipment]
        return EquilibriumError(items, "only unstable equilibria found (the potential energy has no minimum "
                                       "near the items' default states)")
    x, g = worst
    bad = {names[i].split(".")[0] for i in np.flatnonzero(np.abs(g) > 1e-6 * max(1.0, float(np.max(np.abs(g)))))}
    items = [e.name for e in system.equipment if e.name in bad] or [e.name for e in system.equipment]
    return EquilibriumError(items, f"no equilibrium found (largest residual force {float(np.max(np.abs(g))):.3g} "
                                   "N or N·m): a coordinate that neither a spring nor a stop holds against "
                                   "gravity has none")
