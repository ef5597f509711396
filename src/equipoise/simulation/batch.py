"""Batches: many parameter variants of one system, built and compiled once.

The varied parameters (equipment mass, stiffness, damping, named as
``<equipment>.<parameter>``, e.g. ``smd.k``; see each type's
``parameter_paths``) become CasADi symbols in the dynamics
(:meth:`equipoise.model.Model.with_symbolic`), so one step Function serves
every variant: ``step(x, [tau; p], h)``.  Runs go through the generated C
loop (:mod:`equipoise.codegen.fastrun`), spread over threads (the loop releases the
GIL); single evaluations over many inputs (:func:`evaluate_batch`) are one
generated C loop (:mod:`equipoise.codegen.fastmap`), split over threads when large.
"""

from __future__ import annotations

import os
import time as _time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from functools import lru_cache
from typing import Mapping, Sequence

import casadi as ca
import numpy as np

from equipoise.errors import InputError
from equipoise.system.assembly import System
from equipoise.dynamics import kernel as K
from equipoise.codegen.fastmap import make_map
from equipoise.codegen.fastrun import make_run
from equipoise.integrate.steppers import rk_step_function
from equipoise.integrate.tableau import ButcherTableau, resolve_tableau
from equipoise.system.inputs import check_state, check_tau
from equipoise.integrate.time_grid import time_grid


def parameter_overrides(system: System, names: Sequence[str]) -> tuple[ca.SX, dict]:
    """Symbols ``p`` for ``names`` and the model overrides that put them in the dynamics."""
    p = ca.SX.sym("p", len(names))
    over = {}
    by_name = {e.name: e for e in system.equipment}
    for k, full in enumerate(names):
        item, _, par = full.partition(".")
        if item not in by_name:
            raise InputError(f"batch parameter '{full}': no equipment '{item}' (have {', '.join(by_name) or 'none'})")
        paths = by_name[item].parameter_paths()
        if par not in paths:
            raise InputError(f"batch parameter '{full}': '{item}' can vary {', '.join(paths) or 'nothing'}")
        kind, element = paths[par]
        over[(kind, f"{item}.{element}")] = p[k]
    return p, over


def _variant_table(system: System, variants: Mapping[str, Sequence[float]]) -> np.ndarray:
    """``B × len(variants)`` parameter values, each checked as the item's own constructor would."""
    names = list(variants)
    if not names:
        return np.zeros((1, 0))
    columns = [np.asarray(variants[k], float).reshape(-1) for k in names]
    if len({c.size for c in columns}) != 1 or columns[0].size == 0:
        raise InputError("batch variants: every parameter needs the same number of values (at least one), got "
                         + ", ".join(f"{k}: {c.size}" for k, c in zip(names, columns)))
    _, over = parameter_overrides(system, names)  # unknown names raise here
    kinds = [kind for kind, _ in over]
    for name, kind, col in zip(names, kinds, columns):
        for b, x in enumerate(col):
            if kind == "mass" and not (np.isfinite(x) and x > 0):
                raise InputError(f"batch variant {name}[{b}] = {x}: must be > 0 (and finite)")
            if kind in ("k", "c") and not (np.isfinite(x) and x >= 0):
                raise InputError(f"batch variant {name}[{b}] = {x}: must be finite and >= 0")
    return np.column_stack(columns)


def parametric_ode(system: System, names: Sequence[str]) -> ca.Function:
    """``ode(x, u) -> xdot`` with ``u = [tau; p]``, ``p`` the parameters ``names``."""
    p, over = parameter_overrides(system, names)
    model = system.model.with_symbolic(over)
    n, m = system.nq, system.primary.nq
    x, tau = ca.SX.sym("x", 2 * n), ca.SX.sym("tau", m)
    tau_full = ca.vertcat(tau, ca.DM.zeros(n - m, 1)) if n > m else tau
    a = K.forward_dynamics(model, x[:n], x[n:], tau_full)
    return ca.Function("ode_p", [x, ca.vertcat(tau, p)], [ca.vertcat(x[n:], a)], ["x", "u"], ["xdot"])


@dataclass(frozen=True, eq=False)
class BatchResult:
    """States of every variant on the common grid: ``states[b]`` is nx × len(time)."""

    time: np.ndarray
    states: np.ndarray
    parameters: dict[str, np.ndarray]
    coordinate_names: tuple[str, ...]
    wall_time_s: float
    compiled: bool
    status: str = "success"

    def coordinate(self, name: str) -> np.ndarray:
        """Samples of coordinate ``name`` for every variant (B × N)."""
        try:
            i = self.coordinate_names.index(name)
        except ValueError:
            raise KeyError(f"no coordinate '{name}'") from None
        return self.states[:, i, :]

    def __getitem__(self, name: str) -> np.ndarray:
        """``result["smd.r"]``: the samples of a coordinate for every variant (B × N), like a Trajectory's column."""
        return self.coordinate(name)


def simulate_batch(system: System, x0=None, *, variants: Mapping[str, Sequence[float]], t_end: float,
                   dt: float, method: str | ButcherTableau = "rk4", tau=None, threads: int | None = None,
                   compile: bool | None = None) -> BatchResult:
    """Simulate every variant (equal-length arrays in ``variants``) with a fixed-step method.

    ``x0`` is one initial state (nx) or one per variant (B × nx); by default the
    system's own initial state.  ``method`` names a fixed-step method
    (``"rk4"``, ...) or is a :class:`~equipoise.integrate.ButcherTableau`.
    """
    names = list(variants)
    P = _variant_table(system, variants)
    B = P.shape[0]
    tab = resolve_tableau(method)
    t = time_grid(t_end, dt)
    nx, m = system.nx, system.primary.nq
    X0 = np.asarray(system.initial_state() if x0 is None else x0, float)
    if X0.ndim == 2 and X0.shape[0] == B:
        X0 = check_state(X0, B * nx, what="x0", alternatives=f" ({nx},) or ({B}, {nx})").reshape(B, nx)
    else:
        X0 = np.repeat(check_state(X0, nx, alternatives=f", or one state per variant ({B}, {nx})")[None, :], B, axis=0)
    tau_c = check_tau(tau, m)
    run = _batch_run(system, tuple(names), tab, compile)
    out = np.empty((B, nx, t.size))
    out[:, :, 0] = X0

    def one(b: int) -> None:
        out[b, :, 1:] = run(X0[b], np.r_[tau_c, P[b]], dt, t.size - 1, where=f"batch variant {b}")

    wall = _time.perf_counter()
    workers = threads or min(os.cpu_count() or 1, 8)
    if workers > 1 and B > 1:
        with ThreadPoolExecutor(workers) as pool:
            list(pool.map(one, range(B)))
    else:
        for b in range(B):
            one(b)
    wall = _time.perf_counter() - wall
    return BatchResult(t, out, {k: P[:, i] for i, k in enumerate(names)}, system.coordinate_names, wall,
                       run.compiled)


# compiled column loops per Function (kept with the Function, bounded): a repeated evaluate_batch generates nothing
_MAPS: dict[int, tuple[ca.Function, object]] = {}
_MAPS_MAX = 32
# below this many columns a thread pool costs more than it saves
_THREAD_MIN_COLUMNS = 4096


def _map_of(f: ca.Function, compile: bool | None):
    key = (id(f), compile)
    hit = _MAPS.get(key)
    if hit is None or hit[0] is not f:
        if len(_MAPS) >= _MAPS_MAX:
            _MAPS.pop(next(iter(_MAPS)))
        hit = _MAPS[key] = (f, make_map(f, compile=compile))
    return hit[1]


@lru_cache(maxsize=16)  # a System hashes by identity; a repeated batch generates, hashes and loads nothing
def _batch_run(system: System, names: tuple[str, ...], tab: ButcherTableau, compile: bool | None):
    return make_run(rk_step_function(parametric_ode(system, names), tab), compile=compile)


def evaluate_batch(f: ca.Function, *args, threads: int | None = None, compile: bool | None = None):
    """Evaluate ``f`` column-wise over many inputs in one call.

    Input ``i`` is ``numel_in(i)`` × n (or one column, used for every
    evaluation); the outputs are ``numel_out(j)`` × n (a list when ``f`` has
    several).  One generated C loop over ``f`` (:func:`~equipoise.codegen.fastmap.make_map`,
    kept per Function), split over ``threads`` threads for large ``n`` (the
    loop releases the GIL); CasADi's ``map`` in the VM without a compiler.
    """
    if len(args) != f.n_in():
        raise ValueError(f"{f.name()} takes {f.n_in()} inputs, got {len(args)}")
    cols = [np.asarray(a, float).reshape(f.numel_in(i), -1) for i, a in enumerate(args)]
    n = max(c.shape[1] for c in cols)
    if any(c.shape[1] not in (1, n) for c in cols):
        raise ValueError(f"{f.name()}: every input needs {n} columns or one; got {[c.shape[1] for c in cols]}")
    cols = [np.broadcast_to(c, (c.shape[0], n)) for c in cols]
    m = _map_of(f, compile)
    workers = min(threads or min(os.cpu_count() or 1, 8), max(1, n // _THREAD_MIN_COLUMNS))
    if workers <= 1:
        res = m(*cols)
    else:
        bounds = np.linspace(0, n, workers + 1).astype(int)
        with ThreadPoolExecutor(workers) as pool:
            parts = list(pool.map(lambda k: m(*[c[:, bounds[k]:bounds[k + 1]] for c in cols]), range(workers)))
        res = [np.hstack([p[j] for p in parts]) for j in range(len(parts[0]))]
    return res if len(res) > 1 else res[0]
