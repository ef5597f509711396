"""The equipment driven by a prescribed primary motion (the thesis's §3.4).

The body's motion is given (samples of ``q, q̇, q̈``, :class:`SampledMotion`);
the site kinematics follow from the kernel, mapped over the whole grid in one
call, and each item of equipment is stepped over the grid.  Two solvers, both
applying one step Function over the whole run in one call per item (a
generated C loop over the compiled step, :mod:`equipoise.codegen.fastrun`; ``mapaccum``
in the VM without a compiler):

``"integrated"``
    An explicit Runge–Kutta method (RK4 by default) on the item's own driven
    ODE, ``EquipmentSubsystem.ode(x_e, K)``, generic for every equipment type.
    The stages see the kinematics *at the stage times*: the body's motion is
    interpolated (quintic Hermite of ``q, q̇, q̈``, :mod:`.motion`) to
    ``t_i + c h`` and the site kinematics evaluated there, so RK4 keeps its
    fourth order.

``"frozen"``
    The thesis's per-step closed form (3.28)–(3.34), for the spring-mass-damper
    only: the coefficients are frozen at the step start and the
    constant-coefficient equation is solved exactly over the step
    (:mod:`.closed_form`, every damping regime and k̄ ≤ 0).  First order in the
    step, because the drive is held.

The frozen equation on any site
-------------------------------
The mass sits at ``p_m = p_S + r e`` with ``e = R_WS e_S`` the unit axis in
world.  With ``ω, α`` the site's angular velocity and acceleration and
``a_S`` the acceleration of the site point,

    a_m = a_S + r̈ e + 2 ṙ ω × e + r (α × e + ω × (ω × e)).

Along ``e`` the joint transmits no force, so
``m e·a_m = m e·g − k (r − r0) − c ṙ``.  Since ``e·(ω × e) = e·(α × e) = 0``
and ``e·(ω × (ω × e)) = (ω·e)² − |ω|²``:

    m r̈ + c ṙ + k̄ r = F,   k̄ = k − m (|ω|² − (ω·e)²),   F = k r0 + m e·(g − a_S).

For the thesis's planar arm (e along link 2, ω = (θ̇1 + θ̇2) z ⟂ e) this is
k̄ = k − m (θ̇1 + θ̇2)² of (3.28), and ``e·g = −g sin(θ1 + θ2)`` with
``−e·a_S = L2 (θ̇1 + θ̇2)² + L1 θ̇1² cos θ2 − L1 θ̈1 sin θ2`` gives (3.29).

Both solvers report ``r̈`` and the wrench at the samples from the item's exact
driven equations at the sample's kinematics (``EquipmentSubsystem.ode`` and
``.wrench``): with coefficients frozen at ``t_i`` the frozen equation *is* the
exact one at ``t_i``.
"""

from __future__ import annotations

import time as _time
from functools import lru_cache
from typing import Mapping

import casadi as ca
import numpy as np

from equipoise.system.assembly import System
from equipoise.dynamics import kernel as K
from equipoise.dynamics.functions import function_name
from equipoise.equipment.types import SpringMassDamper
from equipoise.integrate.staged import rk_staged_step_function, stage_inputs, stage_nodes
from equipoise.codegen.fastmap import make_map
from equipoise.codegen.fastrun import make_run
from equipoise.integrate.tableau import ButcherTableau, resolve_tableau
from equipoise.model.description import Model
from equipoise.dynamics.records import KIN_SIZE
from equipoise.results.trajectory import Trajectory, contract_columns
from equipoise.system.subsystems import EquipmentSubsystem
from equipoise.driven.closed_form import smd_transition
from equipoise.driven.motion import SampledMotion
from equipoise.errors import InputError, UnsupportedEquipmentError

SOLVERS = ("frozen", "integrated")



def frozen_coefficients(equipment: SpringMassDamper, Kv, gravity):
    """``(k̄, F)`` of ``m r̈ + c ṙ + k̄ r = F`` at the kinematics record ``Kv`` (24, see module)."""
    R = ca.reshape(Kv[3:12], 3, 3)
    e = ca.mtimes(R, ca.DM(equipment.axis.reshape(3, 1)))
    w, a_S = Kv[15:18], Kv[18:21]
    g = ca.DM(np.asarray(gravity, float).reshape(3, 1))
    m = equipment.mass
    kbar = equipment.k - m * (ca.dot(w, w) - ca.dot(w, e) ** 2)
    F = equipment.k * equipment.r0 + m * ca.dot(e, g - a_S)
    return kbar, F


def _kinematics_map(kinematics: ca.Function | None):
    """``(nu, u -> K)``: the step input and its kinematics record (identity when ``None``)."""
    if kinematics is None:
        return KIN_SIZE, lambda u: u
    return kinematics.size1_in(0), lambda u: kinematics(u)


def frozen_smd_step(sub: EquipmentSubsystem, kinematics: ca.Function | None = None) -> ca.Function:
    """``step(x_e, u, h)``: the exact solution over ``h`` of the SMD equation frozen at ``K(u)``.

    ``kinematics(u) -> K`` maps the step input to the site's record (default:
    ``u`` is the record).
    """
    eq = sub.equipment
    if not isinstance(eq, SpringMassDamper):
        raise UnsupportedEquipmentError(
            f"the frozen closed-form solver applies to the 1-DOF spring-mass-damper only; "
            f"'{eq.name}' is a {eq.kind}: use an integrated method such as method='rk4'")
    nu, kin = _kinematics_map(kinematics)
    x, u, h = ca.SX.sym("x_e", 2), ca.SX.sym("u", nu), ca.SX.sym("h")
    kbar, F = frozen_coefficients(eq, kin(u), sub.gravity)
    alpha, kappa, f = eq.c / (2 * eq.mass), kbar / eq.mass, F / eq.mass
    a0, a1, Phi = smd_transition(alpha, kappa, h)
    r, rd = x[0], x[1]
    xn = ca.vertcat(a0 * r + a1 * rd + Phi * f, -kappa * a1 * r + (a0 - 2 * alpha * a1) * rd + a1 * f)
    return ca.Function(function_name(eq.name, "frozen_step"), [x, u, h], [xn], ["x", "u", "h"], ["x_next"])


def site_kinematics_function(model: Model, site: str) -> ca.Function:
    """``kin(u) -> K``: the site's kinematics record from the primary's ``u = [q; v; a]``."""
    n = model.nq
    u = ca.SX.sym("u", 3 * n)
    K_S = K.site_kinematics(model, site, u[:n], u[n:2 * n], u[2 * n:]).to_vector()
    return ca.Function(function_name("kin", site), [u], [K_S], ["u"], ["K"])


def _driven_functions(sub: EquipmentSubsystem, kinematics: ca.Function | None):
    """``ode(x, u)`` and ``outputs(x, u) -> (a, W)`` of the item driven by the input ``u``."""
    nu, kin = _kinematics_map(kinematics)
    x, u = ca.SX.sym("x_e", sub.nx), ca.SX.sym("u", nu)
    Kv = kin(u)
    xdot = sub.ode(x, Kv)
    ode = ca.Function(function_name(sub.equipment.name, "driven_ode"), [x, u], [xdot], ["x", "u"], ["xdot"])
    out = ca.Function("outputs", [x, u], [xdot[sub.equipment.nq:], sub.wrench(x, Kv)], ["x", "u"], ["a", "W"])
    return ode, out


@lru_cache(maxsize=32)  # items, kinematics Functions and methods hash by identity: a repeated drive builds nothing
def _compiled_item(equipment, gravity, kinematics, solver: str, tableau, compile):
    """The item's compiled run (``None`` without states) and its outputs over many columns."""
    sub = EquipmentSubsystem(equipment, gravity)
    ode, outputs = _driven_functions(sub, kinematics)
    run = None
    if solver == "frozen":
        run = make_run(frozen_smd_step(sub, kinematics), compile=compile)
    elif equipment.nx:
        run = make_run(rk_staged_step_function(ode, tableau), compile=compile)
    return run, make_map(outputs, compile=compile)


@lru_cache(maxsize=32)
def _site_kinematics(system: System, site: str) -> ca.Function:
    return site_kinematics_function(system.primary, site)


def _item_columns(sub: EquipmentSubsystem, X, A, W) -> tuple[dict, dict]:
    eq = sub.equipment
    units = dict(zip(eq.coordinate_names, eq.tree(sub.gravity).coordinate_units.values()))
    return contract_columns(eq.coordinate_names, units, X[:eq.nq], X[eq.nq:2 * eq.nq], A, [eq.name], W)


def _solver(method) -> tuple[str, ButcherTableau | None]:
    """``("frozen", None)`` or ``("integrated", tableau)`` from a ``method=`` argument."""
    if isinstance(method, str) and method == "frozen":
        return "frozen", None
    return "integrated", resolve_tableau(method)


def drive_equipment(sub: EquipmentSubsystem, time, samples, *, method: str | ButcherTableau = "rk4",
                    interior: Mapping[float, np.ndarray] | None = None, kinematics: ca.Function | None = None,
                    x0=None, compile: bool | None = None) -> Trajectory:
    """Step one item over ``time`` (N+1) driven by its site's kinematics.

    ``samples`` (nu × (N+1)) is the driving input at the samples and
    ``interior[c]`` (nu × N) at ``t_i + c h_i`` for every interior node ``c``
    of the method's tableau (not for ``"frozen"``; RK4 needs ``c = 0.5``).  The input
    is the site's kinematics record (nu = 24), or whatever ``kinematics(u) ->
    K`` maps to it (the primary's ``[q; v; a]`` in :func:`drive_secondary`).
    ``x0`` defaults to the item's initial state.  Returns the item's columns
    (coordinates with ``_dot``/``_ddot``, wrench on the body) on ``time``.

    The run is one generated C loop over the compiled step when a compiler is
    present (``compile=None``), ``mapaccum`` in CasADi's VM otherwise or with
    ``compile=False``: the same numbers (:mod:`equipoise.codegen.fastrun`).
    """
    solver, tableau = _solver(method)
    t = np.asarray(time, float).reshape(-1)
    h = np.diff(t)
    nu, _ = _kinematics_map(kinematics)
    S = np.asarray(samples, float).reshape(nu, t.size)
    eq = sub.equipment
    x0 = eq.initial_state() if x0 is None else np.asarray(x0, float).reshape(eq.nx)
    run, outputs = _compiled_item(eq, sub.gravity, kinematics, solver, tableau, compile)
    U = None  # an item without states (a rigid payload) has nothing to step
    if solver == "frozen":
        U = S[:, :-1]
    elif eq.nx:
        U = stage_inputs(tableau, S, interior, "site kinematics")
    wall = _time.perf_counter()
    X = np.zeros((0, t.size)) if run is None else \
        np.column_stack([x0, run(x0, U, h, h.size, where=f"driven {eq.name} ({solver})", t0=t[0])])
    wall = _time.perf_counter() - wall
    A, W = outputs(X, S)
    A = np.asarray(A, float).reshape(eq.nq, t.size)
    W = np.asarray(W, float).reshape(6, t.size)
    cols, units = _item_columns(sub, X, A, W)
    meta = {"solver": solver, "tableau": tableau.name if solver == "integrated" else None,
            "steps": int(h.size), "wall_time_s": wall,
            "compiled": run is not None and run.compiled}
    return Trajectory(t, cols, units, {"driven": {eq.name: meta}})


def drive_secondary(system: System, x0: Mapping[str, np.ndarray] | None = None, *, motion: SampledMotion,
                    method: str | ButcherTableau = "rk4", compile: bool | None = None) -> Trajectory:
    """Every item of ``system`` driven by the prescribed primary ``motion`` (§3.4).

    ``motion`` holds the primary's coordinates (in model order) on the output
    grid; ``x0`` maps item names to initial states (default: each item's
    own).  ``method`` is ``"frozen"`` (the thesis's per-step closed form,
    spring-mass-dampers only) or a fixed-step method by name (``"rk4"``, ...)
    or as a :class:`~equipoise.integrate.ButcherTableau`, whose stages see the
    interpolated motion.  Returns the items' columns, named as in
    ``trajectory.csv``.  ``compile`` as in :func:`drive_equipment`.
    """
    names = system.primary.coordinate_names
    if tuple(motion.names) != tuple(names):
        raise InputError(f"motion has coordinates {list(motion.names)}; the primary has {list(names)}")
    solver, tableau = _solver(method)
    subs = [EquipmentSubsystem.of(system, e.name) for e in system.equipment]
    x0 = dict(x0 or {})
    unknown = sorted(set(x0) - {e.name for e in system.equipment})
    if unknown:
        raise InputError(f"x0 names no item '{unknown[0]}'; the items are {', '.join(e.name for e in system.equipment)}")
    for e in system.equipment:
        if e.name in x0 and np.size(x0[e.name]) != e.nx:
            raise InputError(f"x0 of '{e.name}' must have its {e.nx} states [q_e; v_e], got {np.size(x0[e.name])}")
    if solver == "frozen":
        for s in subs:
            frozen_smd_step(s)  # raises a clear error for other types, before any work
    samples = np.vstack([motion.q, motion.v, motion.a])
    interior = {}
    if solver == "integrated":
        interior = {c: np.vstack(motion.at_fraction(c)) for c in stage_nodes(tableau) if 0.0 < c < 1.0}
    cols, units, meta = {}, {}, {}
    for s in subs:
        tr = drive_equipment(s, motion.time, samples, method=method, interior=interior,
                             kinematics=_site_kinematics(system, s.equipment.site),
                             x0=x0.get(s.equipment.name), compile=compile)
        cols.update(tr.columns)
        units.update(tr.units)
        meta.update(tr.meta["driven"])
    return Trajectory(motion.time, cols, units, {"driven": meta, "solver": solver,
                                                "tableau": tableau.name if solver == "integrated" else None})
