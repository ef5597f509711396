"""Steppers: a continuous right-hand side discretized by a method.

The dynamics never know how they are discretized.  A method turns an
``ode(x, u) -> xdot`` Function into a *step* Function ``step(x, u, h) ->
x_next``; whole runs apply that step with ``mapaccum`` inside CasADi (no
Python per step), and :class:`FixedStepper` offers the same step through the
``init``/``step`` protocol for drivers and co-simulation masters.

Stepper contract
----------------
1. ``init(t0, x0)`` sets the state; it copies ``x0``.
2. ``step(u)`` advances by ``h`` holding the input ``u`` and returns the new
   state; ``t`` and ``x`` are read-only views of where the stepper is.
3. ``snapshot()``/``restore(s)`` save and roll back the state (iteration).
4. A non-finite state raises :class:`NonFiniteStateError`; nothing is reset.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from equipoise.integrate.tableau import RK4, ButcherTableau
from equipoise.errors import NonFiniteStateError



def explicit_rk(stage_rhs, x, h, tableau: ButcherTableau):
    """``x_next`` of one explicit RK step from ``x``; ``stage_rhs(i, x_i)`` is the derivative at stage ``i``."""
    k = []
    for i in range(tableau.stages):
        xi = x
        for j in range(i):
            if tableau.A[i, j]:
                xi = xi + h * tableau.A[i, j] * k[j]
        k.append(stage_rhs(i, xi))
    xn = x
    for i, bi in enumerate(tableau.b):
        if bi:
            xn = xn + h * bi * k[i]
    return xn


# Above this many operations in the ODE, a step calls it once per stage instead of inlining every stage:
# the generated C then holds the ODE once (a quarter of the code for RK4), and gcc, whose register
# allocation grows faster than linearly in a function's length, builds it about 5x faster
# (N = 32 chain: 5.0 s -> 1.1 s of gcc for a step 10 % slower); small models keep the inlined step.
INLINE_MAX_INSTRUCTIONS = 2000


def rk_step_function(ode: ca.Function, tableau: ButcherTableau = RK4, *, name: str = "step",
                     inline: bool | None = None, outputs: ca.Function | None = None) -> ca.Function:
    """``step(x, u, h)``: one explicit RK step of ``ode(x, u)`` with ``u`` held.

    ``inline=None`` inlines the stages when ``ode`` is small (at most
    :data:`INLINE_MAX_INSTRUCTIONS` operations) and calls it once per stage
    otherwise; both give the same numbers.

    ``outputs(x, u, xdot) -> y`` (an SX Function, one column) adds a second
    output, ``y`` at the step's start, given the first stage's derivative
    ``xdot = ode(x, u)``: ``step(x, u, h) -> (x_next, y)``.  An inlined step
    merges the common subexpressions of the first stage and ``y`` (``outputs``
    may then recompute what the stage computes, at no cost); a step that calls
    ``ode`` passes it ``xdot`` and calls ``outputs`` once.  ``x_next`` is bit
    for bit the step without outputs.
    """
    if inline is None:
        inline = ode.n_instructions() <= INLINE_MAX_INSTRUCTIONS
    sym = ca.SX.sym if inline else ca.MX.sym
    x, u, h = sym("x", ode.size1_in(0)), sym("u", ode.size1_in(1)), sym("h")
    if outputs is None:
        xn = explicit_rk(lambda i, xi: ode(xi, u), x, h, tableau)
        return ca.Function(name, [x, u, h], [xn], ["x", "u", "h"], ["x_next"])
    k0 = ode(x, u)
    y = ca.densify(ca.vec(outputs(x, u, k0)))
    xn = explicit_rk(lambda i, xi: k0 if i == 0 else ode(xi, u), x, h, tableau)
    return ca.Function(name, [x, u, h], [xn, y], ["x", "u", "h"], ["x_next", "y"], {"cse": True} if inline else {})


class FixedStepper:
    """Fixed-step explicit RK stepper over an ``ode(x, u)`` Function."""

    def __init__(self, ode: ca.Function, *, h: float, tableau: ButcherTableau = RK4, substeps: int = 1):
        if not (h > 0 and np.isfinite(h)):
            raise ValueError(f"step h must be finite and > 0, got {h}")
        if substeps < 1:
            raise ValueError("substeps must be >= 1")
        self.h = float(h)
        self.tableau = tableau
        self.substeps = int(substeps)
        step = rk_step_function(ode, tableau)
        # several internal steps per call, inside CasADi
        self._step = step.fold(self.substeps) if self.substeps > 1 else step
        self._nu = ode.size1_in(1)
        self.t, self.x = 0.0, None

    @property
    def order(self) -> int:
        return self.tableau.order

    def init(self, t0: float, x0) -> np.ndarray:
        self.t = float(t0)
        self.x = np.array(x0, float).reshape(-1)
        return self.x

    def step(self, u=None) -> np.ndarray:
        u = np.zeros(self._nu) if u is None else u
        hs = self.h / self.substeps
        if self.substeps > 1:
            xn = self._step(self.x, ca.repmat(ca.DM(u), 1, self.substeps), hs)
        else:
            xn = self._step(self.x, u, hs)
        xn = np.asarray(xn, float).reshape(-1)
        t = self.t + self.h
        if not np.all(np.isfinite(xn)):
            raise NonFiniteStateError(f"{self.tableau.name} stepper", t)
        self.t, self.x = t, xn
        return xn

    def snapshot(self):
        return self.t, self.x.copy()

    def restore(self, snap) -> None:
        self.t, self.x = snap[0], snap[1].copy()
