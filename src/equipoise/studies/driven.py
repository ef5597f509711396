"""The thesis's §3.4 and §3.5 studies: driven solves against the monolithic reference.

* :func:`study_secondary` (§3.4, Figures 3-7 to 3-9): every item of equipment
  driven by the reference's primary motion, for each step and solver
  (``"frozen"``, ``"integrated"``); compared in its coordinates, their rates
  and accelerations (``smd.r``, ``smd.r_dot``, ``smd.r_ddot``) and its wrench on
  the body (``smd.Fx``, ...).
* :func:`study_primary` (§3.5, Figures 3-10 to 3-12): the body driven by the
  reference's equipment motion, for each step and Runge–Kutta method
  (``"rk4"``, ...); compared in the body's coordinates, rates and
  accelerations (``theta1``, ``theta1_dot``, ...).

For each step ``dt`` the reference is the monolithic system (CVODES, tight
tolerances) sampled every ``dt``; the driven solve takes its input from those
samples and steps on the same grid, so errors are taken sample by sample
(:func:`equipoise.results.compare.compare`).  Wrench components that are zero
in the reference (out of the plane of a planar case) are left out.

Results: :class:`StudyResult` (``errors.csv`` rows, fitted orders above the
reference's error floor, :mod:`equipoise.studies.reference`) and
:func:`write_study` (``errors.csv``, ``orders.csv``, ``summary.json`` and
figures).
"""

from __future__ import annotations

import time as _time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Sequence

import numpy as np

from equipoise.errors import InputError
from equipoise.system.assembly import System
from equipoise.driven.motion import SampledMotion
from equipoise.driven.primary import drive_primary
from equipoise.driven.secondary import SOLVERS as SECONDARY_SOLVERS
from equipoise.driven.secondary import drive_secondary
from equipoise.equipment.types import SpringMassDamper
from equipoise.integrate.tableau import TABLEAUX
from equipoise.results.compare import ORDER_COLUMNS, compare, fit_orders, orders_csv_rows, write_errors_csv
from equipoise.results.jsonable import write_json
from equipoise.results.table import write_rows_csv
from equipoise.results.trajectory import WRENCH_COMPONENTS, Trajectory
from equipoise.studies.reference import error_floor, reference_runs

PRIMARY_SOLVERS = tuple(TABLEAUX)  # euler, heun, rk3, rk4
DEFAULT_DTS = (0.01, 0.001, 0.0001)
REFERENCE_RTOL, REFERENCE_ATOL = 1e-14, 1e-16


@dataclass(eq=False)
class StudyResult:
    """A study's outcome: ``errors.csv`` rows (``method`` is the solver), fitted orders
    (:func:`~equipoise.results.compare.fit_orders`), the reference's error floor per quantity, the runs
    and their references."""

    kind: str
    label: str
    quantities: tuple[str, ...]
    errors: list[dict]
    orders: list[dict]
    runs: dict = field(repr=False)        # (dt, solver) -> Trajectory
    references: dict = field(repr=False)  # dt -> Trajectory
    floors: dict = field(default_factory=dict)  # quantity -> the reference's error floor
    meta: dict = field(default_factory=dict)
    status: str = "success"

    def order_record(self, solver: str, quantity: str) -> dict:
        for o in self.orders:
            if o["method"] == solver and o["quantity"] == quantity:
                return o
        raise KeyError(f"no order for ({solver}, {quantity})")

    def order(self, solver: str, quantity: str) -> float | None:
        """The fitted order, over the steps whose error is above the reference's floor."""
        return self.order_record(solver, quantity)["fitted_order"]

    def error(self, dt: float, solver: str, quantity: str) -> dict:
        for r in self.errors:
            if r["method"] == solver and r["quantity"] == quantity and np.isclose(r["dt"], dt, rtol=1e-12):
                return r
        raise KeyError(f"no error row for ({dt}, {solver}, {quantity})")


def _check(dts, solvers, allowed, what):
    dts = [float(d) for d in dts]
    if not dts or any(not (np.isfinite(d) and d > 0) for d in dts):
        raise InputError(f"steps must be finite and > 0, got {dts}")
    solvers = list(dict.fromkeys(solvers))
    bad = [s for s in solvers if s not in allowed]
    if bad or not solvers:
        raise InputError(f"unknown {what} solver(s) {bad}; choose from {', '.join(allowed)}")
    return sorted(set(dts), reverse=True), solvers


def _wrench_quantities(system: System, ref: Trajectory) -> list[str]:
    out = []
    for e in system.equipment:
        comps = [f"{e.name}.{c}" for c in WRENCH_COMPONENTS]
        scale = 1.0 + max(float(np.max(np.abs(ref[c]))) for c in comps)
        out += [c for c in comps if float(np.max(np.abs(ref[c]))) > 1e-12 * scale]
    return out


def _coordinate_quantities(names) -> list[str]:
    return [c + s for c in names for s in ("", "_dot", "_ddot")]


def _run_study(kind, label, system, x0, refs, solvers, quantities, solve, *, t_end, rtol, atol) -> StudyResult:
    runs, rows, walls = {}, [], {}
    for dt, ref in refs.items():
        for s in solvers:
            t0 = _time.perf_counter()
            runs[(dt, s)] = solve(ref, s)
            walls[f"{s}@{dt:g}"] = _time.perf_counter() - t0
            if runs[(dt, s)].time.shape != ref.time.shape:
                raise ValueError("a driven solve must share its reference's time grid")
            rows += compare(runs[(dt, s)], ref, quantities).rows(method=s, dt=dt, case=label)
    finest = min(refs)
    floors = error_floor(system, x0, refs[finest], quantities, t_end=t_end, dt=finest, rtol=rtol, atol=atol)
    meta = {"kind": kind, "label": label, "dts": list(refs), "solvers": list(solvers),
            "quantities": list(quantities), "wall_time_s": walls, "t_end": t_end,
            "reference": {"solver": "cvodes", "rtol": rtol, "atol": atol}, "error_floor": floors}
    return StudyResult(kind, label, tuple(quantities), rows, fit_orders(rows, floors=floors), runs, refs,
                       floors, meta)


def study_secondary(system: System, x0, *, t_end: float = 3.0, dts: Sequence[float] = DEFAULT_DTS,
                    solvers: Sequence[str] | None = None, rtol: float = REFERENCE_RTOL,
                    atol: float = REFERENCE_ATOL, label: str = "") -> StudyResult:
    """§3.4: the equipment driven by the reference's primary motion (see the module docstring).

    ``solvers`` defaults to both where every item is a spring-mass-damper, else ``("integrated",)``
    (the frozen closed form exists for the SMD only; asking for it otherwise raises).
    """
    if not system.equipment:
        raise ValueError(f"model '{system.primary.name}' carries no equipment: there is nothing to drive")
    if solvers is None:
        all_smd = all(isinstance(e, SpringMassDamper) for e in system.equipment)
        solvers = SECONDARY_SOLVERS if all_smd else ("integrated",)
    dts, solvers = _check(dts, solvers, SECONDARY_SOLVERS, "secondary")
    refs = reference_runs(system, x0, t_end=t_end, dts=dts, rtol=rtol, atol=atol)
    quantities = _coordinate_quantities(c for e in system.equipment for c in e.coordinate_names)
    quantities += _wrench_quantities(system, refs[dts[-1]])
    prim = system.primary.coordinate_names
    sys_x0 = np.asarray(x0, float)
    x0_items = {e.name: np.r_[sys_x0[system.equipment_slice(e.name)],
                              sys_x0[system.nq:][system.equipment_slice(e.name)]] for e in system.equipment}

    def solve(ref, solver):
        return drive_secondary(system, x0_items, motion=SampledMotion.from_trajectory(ref, prim),
                               method="frozen" if solver == "frozen" else "rk4")

    return _run_study("secondary", label, system, x0, refs, solvers, quantities, solve, t_end=t_end, rtol=rtol,
                      atol=atol)


def study_primary(system: System, x0, *, t_end: float = 3.0, dts: Sequence[float] = DEFAULT_DTS,
                  solvers: Sequence[str] = PRIMARY_SOLVERS, rtol: float = REFERENCE_RTOL,
                  atol: float = REFERENCE_ATOL, label: str = "") -> StudyResult:
    """§3.5: the body driven by the reference's equipment motion (see the module docstring)."""
    dts, solvers = _check(dts, solvers, PRIMARY_SOLVERS, "primary")
    refs = reference_runs(system, x0, t_end=t_end, dts=dts, rtol=rtol, atol=atol)
    quantities = _coordinate_quantities(system.primary.coordinate_names)
    items = [c for e in system.equipment for c in e.coordinate_names]

    def solve(ref, solver):
        return drive_primary(system, x0, motion=SampledMotion.from_trajectory(ref, items), method=solver)

    return _run_study("primary", label, system, x0, refs, solvers, quantities, solve, t_end=t_end, rtol=rtol,
                      atol=atol)


def write_study(result: StudyResult, out: str | Path, *, plots: bool = True) -> dict[str, Path]:
    """``errors.csv``, ``orders.csv``, ``summary.json`` and (``plots``) one overlay figure per step
    (``<kind>_dt<dt>.png``) and the convergence figure (``convergence.png``)."""
    from equipoise.report.plots import plot_error_vs_step, plot_overlay, save_figure

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    files = {"errors": write_errors_csv(result.errors, out / "errors.csv"),
             "orders": write_rows_csv(orders_csv_rows(result.orders), out / "orders.csv", ORDER_COLUMNS)}
    files["summary"] = write_json(out / "summary.json", {"status": result.status, **result.meta,
                                                         "orders": result.orders})
    if not plots:
        return files
    for dt, ref in result.references.items():
        runs = {s: tr for (d, s), tr in result.runs.items() if d == dt}
        files[f"overlay_{dt:g}"] = save_figure(
            plot_overlay(runs, result.quantities, reference=ref,
                         title=f"{result.label}: driven {result.kind}, dt = {dt:g} s"),
            out / f"{result.kind}_dt{dt:g}.png")
    files["convergence"] = save_figure(plot_error_vs_step(result.errors, result.quantities, orders=result.orders,
                                                          title=f"{result.label}: driven {result.kind}"),
                                       out / "convergence.png")
    return files
