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
samples and steps on the same grid, so errors are taken sample by sample.
Wrench components that are zero in the reference (out of the plane of a
planar case) are left out.

Results: :class:`StudyResult` (rows of :func:`error_rows`, fitted orders) and
:func:`write_study` (``errors.csv``, ``orders.csv``, ``summary.json`` and
figures).
"""

from __future__ import annotations

import csv
import io
import time as _time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Sequence

import numpy as np

from equipoise.system.assembly import System
from equipoise.driven.motion import SampledMotion
from equipoise.driven.primary import drive_primary
from equipoise.driven.secondary import SOLVERS as SECONDARY_SOLVERS
from equipoise.driven.secondary import drive_secondary
from equipoise.equipment.types import SpringMassDamper
from equipoise.integrate.tableau import TABLEAUX
from equipoise.results.atomic import atomic_write_text
from equipoise.results.jsonable import write_json
from equipoise.results.trajectory import WRENCH_COMPONENTS, Trajectory
from equipoise.simulation.run import simulate

PRIMARY_SOLVERS = tuple(TABLEAUX)  # euler, heun, rk3, rk4
DEFAULT_DTS = (0.01, 0.001, 0.0001)
ERROR_COLUMNS = ("dt", "solver", "quantity", "max_abs_error", "rms_error")
REFERENCE_RTOL, REFERENCE_ATOL = 1e-14, 1e-16


def error_rows(reference: Trajectory, result: Trajectory, quantities: Sequence[str], *, dt: float,
               solver: str) -> list[dict]:
    """One ``errors.csv`` row per quantity: max and RMS of ``result − reference`` over the common samples."""
    if result.time.shape != reference.time.shape or np.max(np.abs(result.time - reference.time)) > 1e-9 * dt:
        raise ValueError("result and reference must share their time grid")
    rows = []
    for q in quantities:
        e = result[q] - reference[q]
        rows.append({"dt": float(dt), "solver": solver, "quantity": q,
                     "max_abs_error": float(np.max(np.abs(e))), "rms_error": float(np.sqrt(np.mean(e * e)))})
    return rows


def fit_orders(rows: Sequence[dict]) -> list[dict]:
    """Per solver and quantity: the least-squares slope of log(max error) against log(dt).

    Also the order between consecutive steps.  Needs two steps or more with
    non-zero errors; otherwise ``fitted_order`` is ``None``.
    """
    out = []
    keys = dict.fromkeys((r["solver"], r["quantity"]) for r in rows)
    for solver, q in keys:
        pts = sorted((r["dt"], r["max_abs_error"]) for r in rows if r["solver"] == solver and r["quantity"] == q)
        pts = [(d, e) for d, e in pts if e > 0]
        order, pair = None, []
        if len(pts) >= 2:
            x, y = np.log([p[0] for p in pts]), np.log([p[1] for p in pts])
            order = float(np.polyfit(x, y, 1)[0])
            pair = [float((y[i + 1] - y[i]) / (x[i + 1] - x[i])) for i in range(len(pts) - 1)]
        out.append({"solver": solver, "quantity": q, "fitted_order": order,
                    "steps": [p[0] for p in pts], "orders_between_steps": pair})
    return out


@dataclass(eq=False)
class StudyResult:
    """A study's outcome: error rows, fitted orders, the runs and their references."""

    kind: str
    label: str
    quantities: tuple[str, ...]
    errors: list[dict]
    orders: list[dict]
    runs: dict = field(repr=False)        # (dt, solver) -> Trajectory
    references: dict = field(repr=False)  # dt -> Trajectory
    meta: dict = field(default_factory=dict)
    status: str = "success"

    def order(self, solver: str, quantity: str) -> float | None:
        for o in self.orders:
            if o["solver"] == solver and o["quantity"] == quantity:
                return o["fitted_order"]
        raise KeyError(f"no order for ({solver}, {quantity})")

    def error(self, dt: float, solver: str, quantity: str) -> dict:
        for r in self.errors:
            if r["solver"] == solver and r["quantity"] == quantity and np.isclose(r["dt"], dt, rtol=1e-12):
                return r
        raise KeyError(f"no error row for ({dt}, {solver}, {quantity})")


def _check(dts, solvers, allowed, what):
    dts = [float(d) for d in dts]
    if not dts or any(not (np.isfinite(d) and d > 0) for d in dts):
        raise ValueError(f"--dt: steps must be finite and > 0, got {dts}")
    solvers = list(dict.fromkeys(solvers))
    bad = [s for s in solvers if s not in allowed]
    if bad or not solvers:
        raise ValueError(f"unknown {what} solver(s) {bad}; choose from {', '.join(allowed)}")
    return sorted(set(dts), reverse=True), solvers


def _references(system, x0, t_end, dts, rtol, atol):
    return {dt: simulate(system, x0, t_end=t_end, dt=dt, rtol=rtol, atol=atol) for dt in dts}


def _wrench_quantities(system: System, ref: Trajectory) -> list[str]:
    out = []
    for e in system.equipment:
        comps = [f"{e.name}.{c}" for c in WRENCH_COMPONENTS]
        scale = 1.0 + max(float(np.max(np.abs(ref[c]))) for c in comps)
        out += [c for c in comps if float(np.max(np.abs(ref[c]))) > 1e-12 * scale]
    return out


def _coordinate_quantities(names) -> list[str]:
    return [c + s for c in names for s in ("", "_dot", "_ddot")]


def _run_study(kind, label, system, refs, solvers, quantities, solve) -> StudyResult:
    runs, rows, walls = {}, [], {}
    for dt, ref in refs.items():
        for s in solvers:
            t0 = _time.perf_counter()
            runs[(dt, s)] = solve(ref, s)
            walls[f"{s}@{dt:g}"] = _time.perf_counter() - t0
            rows += error_rows(ref, runs[(dt, s)], quantities, dt=dt, solver=s)
    meta = {"kind": kind, "label": label, "dts": list(refs), "solvers": list(solvers),
            "quantities": list(quantities), "wall_time_s": walls}
    return StudyResult(kind, label, tuple(quantities), rows, fit_orders(rows), runs, refs, meta)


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
    refs = _references(system, x0, t_end, dts, rtol, atol)
    quantities = _coordinate_quantities(c for e in system.equipment for c in e.coordinate_names)
    quantities += _wrench_quantities(system, refs[dts[-1]])
    prim = system.primary.coordinate_names
    sys_x0 = np.asarray(x0, float)
    x0_items = {e.name: np.r_[sys_x0[system.equipment_slice(e.name)],
                              sys_x0[system.nq:][system.equipment_slice(e.name)]] for e in system.equipment}

    def solve(ref, solver):
        return drive_secondary(system, x0_items, motion=SampledMotion.from_trajectory(ref, prim),
                               method="frozen" if solver == "frozen" else "rk4")

    res = _run_study("secondary", label, system, refs, solvers, quantities, solve)
    res.meta.update(t_end=t_end, reference={"solver": "cvodes", "rtol": rtol, "atol": atol})
    return res


def study_primary(system: System, x0, *, t_end: float = 3.0, dts: Sequence[float] = DEFAULT_DTS,
                  solvers: Sequence[str] = PRIMARY_SOLVERS, rtol: float = REFERENCE_RTOL,
                  atol: float = REFERENCE_ATOL, label: str = "") -> StudyResult:
    """§3.5: the body driven by the reference's equipment motion (see the module docstring)."""
    dts, solvers = _check(dts, solvers, PRIMARY_SOLVERS, "primary")
    refs = _references(system, x0, t_end, dts, rtol, atol)
    quantities = _coordinate_quantities(system.primary.coordinate_names)
    items = [c for e in system.equipment for c in e.coordinate_names]

    def solve(ref, solver):
        return drive_primary(system, x0, motion=SampledMotion.from_trajectory(ref, items), method=solver)

    res = _run_study("primary", label, system, refs, solvers, quantities, solve)
    res.meta.update(t_end=t_end, reference={"solver": "cvodes", "rtol": rtol, "atol": atol})
    return res


def _csv_text(rows: Sequence[dict], columns: Sequence[str]) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(columns)
    for r in rows:
        w.writerow([repr(r[c]) if isinstance(r[c], float) else ("" if r[c] is None else r[c]) for c in columns])
    return buf.getvalue()


def write_study(result: StudyResult, out: str | Path, *, plots: bool = True) -> dict[str, Path]:
    """``errors.csv``, ``orders.csv``, ``summary.json`` and (``plots``) one overlay figure per step
    (``<kind>_dt<dt>.png``) and the convergence figure (``convergence.png``)."""
    from equipoise.studies.figures import plot_error_vs_step, plot_overlay
    from equipoise.report.plots import save_figure

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    files = {"errors": atomic_write_text(out / "errors.csv", _csv_text(result.errors, ERROR_COLUMNS)),
             "orders": atomic_write_text(out / "orders.csv",
                                         _csv_text(result.orders, ("solver", "quantity", "fitted_order")))}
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
    files["convergence"] = save_figure(plot_error_vs_step(result.errors, result.orders, result.quantities,
                                                          title=f"{result.label}: driven {result.kind}"),
                                       out / "convergence.png")
    return files
