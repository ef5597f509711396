"""Runge–Kutta steps whose input is given at every stage time, not held.

:func:`~equipoise.integrate.steppers.rk_step_function` holds the input ``u``
over a step.  When ``u`` is a prescribed, time-varying signal (the attachment
kinematics driving an item of equipment, or the equipment motion loading the
body), holding it costs the method its order: the stages see ``u(t)``
instead of ``u(t + c_i h)``, an ``O(h)`` error.  Here the step takes ``u`` at
each of the tableau's distinct nodes ``c`` (sorted), stacked:

    step(x, U, h) -> x_next,    U = [u(t + c_1 h); u(t + c_2 h); ...]

so the method keeps its order as long as the stage inputs are accurate to
``O(h^p)``.  :func:`stage_inputs` stacks sampled inputs in that layout for a
whole run (one column per step).
"""

from __future__ import annotations

from typing import Mapping

import casadi as ca
import numpy as np

from equipoise.integrate.steppers import explicit_rk
from equipoise.integrate.tableau import RK4, ButcherTableau


def stage_nodes(tableau: ButcherTableau) -> tuple[float, ...]:
    """The tableau's distinct nodes, sorted (RK4: ``(0, 0.5, 1)``)."""
    return tuple(sorted({float(c) for c in tableau.c}))


def rk_staged_step_function(ode: ca.Function, tableau: ButcherTableau = RK4, *,
                            name: str = "staged_step") -> ca.Function:
    """``step(x, U, h)``: one explicit RK step of ``ode(x, u)`` with ``u`` given at each node (see module)."""
    nx, nu = ode.size1_in(0), ode.size1_in(1)
    nodes = stage_nodes(tableau)
    x = ca.SX.sym("x", nx)
    U = ca.SX.sym("U", nu * len(nodes))
    h = ca.SX.sym("h")
    slots = [nodes.index(float(c)) for c in tableau.c]  # stage i reads the input at its node
    xn = explicit_rk(lambda i, xi: ode(xi, U[nu * slots[i]:nu * (slots[i] + 1)]), x, h, tableau)
    return ca.Function(name, [x, U, h], [xn], ["x", "U", "h"], ["x_next"])


def stage_inputs(tableau: ButcherTableau, samples: np.ndarray, interior: Mapping[float, np.ndarray] | None,
                 what: str = "input") -> np.ndarray:
    """The staged step's input: ``u`` at every node of ``tableau``, stacked (``(nu·nodes) × N``).

    ``samples`` is ``nu × (N+1)``; ``interior[c]`` is ``nu × N`` at ``t_i + c h_i``.
    """
    U = []
    for c in stage_nodes(tableau):
        if c == 0.0:
            U.append(samples[:, :-1])
        elif c == 1.0:
            U.append(samples[:, 1:])
        elif interior is None or c not in interior:
            raise ValueError(f"{tableau.name} needs the {what} at t_i + {c} h_i (interior[{c}])")
        else:
            U.append(np.asarray(interior[c], float).reshape(samples.shape[0], samples.shape[1] - 1))
    return np.vstack(U)
