"""The body driven by a prescribed equipment motion (the thesis's §3.5).

The equipment's motion is given (samples of ``q_e, q̇_e, q̈_e`` for every item,
:class:`SampledMotion`); the body alone is integrated, loaded with the
wrenches that motion implies.

The wrench depends on the body's own acceleration
-------------------------------------------------
An item's wrench on the body is ``W = w(x_e, K, a_e)``: RNEA of the item's
subtree on its moving base, with the prescribed ``a_e``.  It depends on the
site's acceleration ``[a; alpha]`` inside ``K`` (the item's inertia rides on the
body), and the site's acceleration depends on ``W`` (the body is loaded by
it): a feedthrough.  Both relations are affine, exactly:

* the body: ``[a; alpha] = acc0 + G W`` with ``(K0, G) =
  PrimarySubsystem.coupling(x_p, tau)`` (``G = J M⁻¹ Jᵀ``);
* the item: ``w(K) = w(K0) + D ([a; alpha] − acc0)`` with
  ``D = ∂w/∂[a; alpha]`` at the *prescribed* ``a_e`` (not the item's driven
  feedthrough of ``EquipmentSubsystem.feedthrough``, where ``a_e`` moves with
  the site).

So each evaluation solves ``(I − D G) W = w(K0)`` (6E × 6E, ``D`` block
diagonal) and then the body's accelerations ``PrimarySubsystem.ode(x_p, tau,
W)``.  ``I − D G`` is invertible: ``−D`` is the items' spatial inertia at their
sites (positive semi-definite) and ``G`` is positive semi-definite.  This is
the exact simultaneous solution, not a lagged one; the alternative, solving
the body's equations of motion with the wrench as a linear residual in q̈,
gives the same answer at more cost.

The body is integrated with an explicit Runge–Kutta method (RK4 by default)
whose stages see the equipment motion at the stage times, interpolated by
quintic Hermite (:mod:`.motion`), so the method keeps its order.  The whole
run is one call: a generated C loop over the compiled step
(:mod:`equipoise.codegen.fastrun`), or ``mapaccum`` in the VM without a compiler.
"""

from __future__ import annotations

import time as _time
from functools import lru_cache

import casadi as ca
import numpy as np

from equipoise.system.assembly import System
from equipoise.integrate.staged import rk_staged_step_function, stage_inputs, stage_nodes
from equipoise.codegen.fastmap import make_map
from equipoise.codegen.fastrun import make_run
from equipoise.errors import InputError
from equipoise.integrate.tableau import ButcherTableau, resolve_tableau
from equipoise.system.inputs import check_state, check_tau
from equipoise.dynamics.records import KIN_SIZE, WRENCH_SIZE, AttachmentKinematics
from equipoise.results.trajectory import Trajectory, contract_columns
from equipoise.system.subsystems import ACC_SLICE, PrimarySubsystem
from equipoise.driven.motion import SampledMotion


def _equipment_names(system: System) -> tuple[str, ...]:
    return tuple(c for e in system.equipment for c in e.coordinate_names)


def prescribed_load_function(system: System, tau=None) -> ca.Function:
    """``f(x_p, u) -> (xdot_p, W)`` with ``u = [q_e; v_e; a_e]`` of every item (see the module docstring).

    ``tau`` is a constant actuator input (primary coordinates; zeros by default).
    """
    P = PrimarySubsystem.of(system)
    g = tuple(float(x) for x in system.primary.gravity)
    m = system.primary.nq
    ne = sum(e.nq for e in system.equipment)
    tau = ca.DM(check_tau(tau, m).reshape(m, 1))
    x, u = ca.SX.sym("x_p", 2 * m), ca.SX.sym("u", 3 * ne)
    qe, ve, ae = u[:ne], u[ne:2 * ne], u[2 * ne:]
    K0, G = P.coupling(x, tau)
    W0, D = [], []
    start = 0
    for k, e in enumerate(system.equipment):
        sl = slice(start, start + e.nq)
        start += e.nq
        Kk = ca.SX.sym("K", KIN_SIZE)
        w = e.wrench(ca.vertcat(qe[sl], ve[sl]), AttachmentKinematics.from_vector(Kk), a_e=ae[sl],
                     gravity=g).to_vector()
        Dk = ca.jacobian(w, Kk[ACC_SLICE])  # exact: w is affine in the site acceleration
        K0k = K0[KIN_SIZE * k:KIN_SIZE * (k + 1)]
        W0.append(ca.substitute(w, Kk, K0k))
        D.append(ca.substitute(Dk, Kk, K0k))
    E = len(system.equipment)
    if E:
        W = ca.solve(ca.DM.eye(WRENCH_SIZE * E) - ca.mtimes(ca.diagcat(*D), G), ca.vertcat(*W0))
    else:
        W = ca.SX.zeros(0, 1)
    return ca.Function("prescribed_load", [x, u], [P.ode(x, tau, W), W], ["x", "u"], ["xdot", "W"])


@lru_cache(maxsize=16)  # a System hashes by identity: a repeated drive generates, hashes and loads nothing
def _compiled_primary(system: System, tau: tuple[float, ...], tableau: ButcherTableau, compile: bool | None):
    """The compiled run of the driven body and its outputs ``(xdot, W)`` over many columns."""
    f = prescribed_load_function(system, np.asarray(tau, float))
    xs, us = f.sx_in()
    ode = ca.Function("ode", [xs, us], [f(xs, us)[0]], ["x", "u"], ["xdot"])
    run = make_run(rk_staged_step_function(ode, tableau), compile=compile)
    return run, make_map(f, compile=compile)


def drive_primary(system: System, x0, *, motion: SampledMotion, method: str | ButcherTableau = "rk4", tau=None,
                  compile: bool | None = None) -> Trajectory:
    """The body of ``system`` from ``x0`` (its ``[q; v]``), loaded by the prescribed equipment ``motion`` (§3.5).

    ``method`` names the fixed-step method (``"rk4"``, ...) or is a
    :class:`~equipoise.integrate.ButcherTableau`; its stages see the motion
    interpolated (quintic Hermite) at their own times.
    ``motion`` holds every item's coordinates (in system order, named
    ``<item>.<coord>``) on the output grid; ``x0`` is the body's initial
    state, or an assembled state from which the body's part is taken.
    Returns the body's columns (``c, c_dot, c_ddot``) and each item's wrench
    on the body, named as in ``trajectory.csv``.  The run is one generated C
    loop over the compiled step when a compiler is present (``compile=None``),
    ``mapaccum`` in the VM otherwise or with ``compile=False``: the same numbers.
    """
    names = _equipment_names(system)
    if tuple(motion.names) != names:
        raise InputError(f"motion has coordinates {list(motion.names)}; the equipment has {list(names)}")
    tableau = resolve_tableau(method)
    m = system.primary.nq
    if np.size(x0) == system.nx != 2 * m:  # an assembled state: keep the body's part
        x0 = np.asarray(x0, float).reshape(-1)
        x0 = np.r_[x0[:m], x0[system.nq:system.nq + m]]
    x0 = check_state(x0, 2 * m, alternatives=f" (the body's [q; v]), or the system's {system.nx}")
    t = motion.time
    h = np.diff(t)
    run, outputs = _compiled_primary(system, tuple(check_tau(tau, m)), tableau, compile)
    samples = np.vstack([motion.q, motion.v, motion.a])
    interior = {c: np.vstack(motion.at_fraction(c)) for c in stage_nodes(tableau) if 0.0 < c < 1.0}
    U = stage_inputs(tableau, samples, interior, "equipment motion")
    wall = _time.perf_counter()
    X = np.column_stack([x0, run(x0, U, h, h.size, where=f"driven primary ({tableau.name})", t0=t[0])])
    wall = _time.perf_counter() - wall
    Xd, W = (np.asarray(v, float) for v in outputs(X, samples))
    cols, units = contract_columns(system.primary.coordinate_names, system.primary.coordinate_units, X[:m],
                                   X[m:2 * m], Xd[m:2 * m], [e.name for e in system.equipment],
                                   W.reshape(-1, t.size))
    meta = {"driven": "primary", "tableau": tableau.name, "steps": int(h.size), "wall_time_s": wall,
            "compiled": run.compiled}
    return Trajectory(t, cols, units, meta)
