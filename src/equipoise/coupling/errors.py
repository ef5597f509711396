"""Typed co-simulation failures, and the diagnosis of their likely cause.

A co-simulation that diverges never returns its states: the master raises

* :class:`CouplingDivergedError` when a state becomes non-finite, or the
  energy balance or the interface residual blows up;
* :class:`CouplingNotConvergedError` when an iterative scheme's final
  residual misses its tolerance;

both naming the scheme, the macro step, its time, the likely cause and a
suggestion.  :func:`diagnose` finds the cause:

1. the added-mass ratio ``ρ = ρ(−D G)`` of the algebraic loop against the
   scheme's :meth:`~.schemes.CouplingScheme.loop_bound` (no step size helps);
2. a subsystem stepper beyond its own stability limit (``|λ| h`` of its
   Jacobian against the tableau's real-axis limit; sub-stepping helps);
3. otherwise the explicit coupling of a stiff interface (a smaller macro
   step, or ``implicit``).
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from equipoise.dynamics.records import KIN_SIZE
from equipoise.errors import CouplingDivergedError, CouplingError, CouplingNotConvergedError, FmuError

# |λ h| extent of explicit RK stability regions on the negative real axis, by order
RK_REAL_LIMIT = {1: 2.0, 2: 2.0, 3: 2.51, 4: 2.79}





def loop_ratio(part, z_plant, tau) -> float:
    """``ρ(−D G)`` at a plant state: the added-mass ratio of the algebraic loop (0: no feedthrough)."""
    x_p, x_e = part.split(np.asarray(z_plant, float).ravel())
    K0, G = part.primary.coupling(x_p, tau)
    K0 = np.asarray(K0, float).ravel()
    D = np.zeros((part.nW, part.nW))
    for i, (it, x) in enumerate(zip(part.items, x_e)):
        D[6 * i:6 * i + 6, 6 * i:6 * i + 6] = np.asarray(it.feedthrough(x, K0[KIN_SIZE * i:KIN_SIZE * (i + 1)]))
    return float(np.max(np.abs(np.linalg.eigvals(D @ np.asarray(G, float)))))


def _loop_ratio_or_nan(part, z_plant, tau) -> float:
    """:func:`loop_ratio`, or NaN where an FMU item cannot be put back into that state to be asked."""
    try:
        return loop_ratio(part, z_plant, tau)
    except FmuError:
        return float("nan")


def _stepper_ratio(ode, fixed, x, h: float) -> float:
    """``max |λ| h`` of ``∂ode(x, *fixed)/∂x`` at ``x``: where a subsystem's sub-step ``h`` sits."""
    xs = ca.SX.sym("x", ode.size1_in(0))
    J = np.asarray(ca.Function("J", [xs], [ca.jacobian(ode(xs, *fixed), xs)])(x), float)
    return float(np.max(np.abs(np.linalg.eigvals(J)))) * h if J.size else 0.0


def diagnose(part, scheme, z_plants, W, K, tau, H, *, convergence: bool = False) -> tuple[str, str]:
    """``(cause, suggestion)`` from plant states ``z_plants`` (the initial one, then the last finite one)
    and the last finite records ``W``, ``K``; ``convergence`` for an iteration that missed its tolerance.

    An item that failed on its own (an FMU's error, kept as ``failure``) raises that error instead."""
    for it in part.items:
        if getattr(it, "failure", None) is not None:
            raise it.failure
    if convergence:
        rho = _loop_ratio_or_nan(part, z_plants[0], tau)
        return (f"{scheme.passes} passes do not contract the interface residual enough (added-mass ratio "
                f"ρ(−DG) = {rho:.3g} at t0; scalar relaxation contracts slowly when ρ is large)",
                "raise max_iterations, loosen rtol, reduce --dt, or use --scheme implicit")
    bound = scheme.loop_bound()
    for zp, when in zip(z_plants, ("at t0", "at the last finite state")):
        rho = _loop_ratio_or_nan(part, zp, tau)
        if rho >= bound:
            return (f"the algebraic loop is unstable: the added-mass ratio ρ(−DG) = {rho:.3g} {when} exceeds "
                    f"{bound:.3g}, the bound of {scheme.label}'s lagged loop, at any macro step",
                    "use --scheme implicit (solves the loop with G and D), or iterate (converges it, slowly when "
                    "ρ is large)")
    x_p, x_e = part.split(np.asarray(z_plants[-1], float).ravel())
    lim_p = RK_REAL_LIMIT.get(part.primary_method.tableau.order, 2.0)
    lim_e = RK_REAL_LIMIT.get(part.equipment_method.tableau.order, 2.0)
    r_p = _stepper_ratio(part.primary.ode, (tau, W), x_p, H / part.primary_method.substeps)
    if r_p > lim_p:
        return (f"the body's own stepper is unstable (|λ| h = {r_p:.3g} > {lim_p})",
                "reduce --dt or give the body more sub-steps")
    for i, (it, x) in enumerate(zip(part.items, x_e)):
        r_e = _stepper_ratio(it.ode, (K[KIN_SIZE * i:KIN_SIZE * (i + 1)],), x, H / part.equipment_method.substeps)
        if r_e > lim_e:
            return (f"the stepper of '{it.equipment.name}' is unstable (|λ| h = {r_e:.3g} > {lim_e})",
                    "increase --substeps (equipment internal steps per macro step) or reduce --dt")
    return (f"the explicit coupling of a stiff interface is unstable at H = {H:g} s (added-mass ratio "
            f"ρ = {rho:.3g}, within {scheme.label}'s bound {bound:.3g})",
            "reduce --dt (e.g. by 4x) or use --scheme implicit")
