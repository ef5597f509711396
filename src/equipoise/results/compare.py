"""Comparing results: errors on a common time grid, ``errors.csv``, fitted orders.

``errors.csv`` has one schema, whatever study writes it (driven solves,
co-simulation, or a user's own comparison): :data:`ERRORS_CSV_COLUMNS`,
``case, method, dt, quantity, unit, max_abs_error, rms_error, t_at_max``
(one row per case, method, step and quantity).  :func:`fit_orders` turns such
rows into fitted orders, leaving out the steps whose error is at the
reference's own error floor.

The common grid is always the *result's* grid: the reference is sampled onto
it (:func:`sample`).  Where every result time is also a reference time (the
same grid, or a finer reference that contains it), the reference samples are
taken as they are, with no interpolation error; otherwise the reference is
interpolated by a not-a-knot cubic spline (linear with fewer than four
samples).  A result that runs outside the reference's time span is an error:
nothing is extrapolated.

Errors are ``result - reference``; per quantity, :func:`compare` reports the
largest absolute error and the RMS error ``sqrt(mean(e²))`` over the grid's
samples, with the time of the largest error.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Iterable, Mapping, Sequence

import numpy as np

from equipoise.results.table import read_rows_csv, write_rows_csv
from equipoise.results.trajectory import Trajectory

# two times closer than this (relative to the span) are the same grid point
GRID_MATCH_RTOL = 1e-9

ERROR_COLUMNS = ("quantity", "unit", "max_abs_error", "rms_error", "t_at_max")
# the key columns of every errors.csv: what was compared (the case's label), by which method, at which step
ERROR_KEY_COLUMNS = ("case", "method", "dt")
ERRORS_CSV_COLUMNS = (*ERROR_KEY_COLUMNS, *ERROR_COLUMNS)
ORDER_COLUMNS = ("case", "method", "quantity", "fitted_order", "steps_fitted", "steps_at_floor")


def sample(reference: Trajectory, t: np.ndarray, names: Sequence[str]) -> dict[str, np.ndarray]:
    """Columns ``names`` of ``reference`` at times ``t`` (exact where ``t`` hits reference samples)."""
    t = np.asarray(t, float).reshape(-1)
    tr = reference.time
    if tr.size == 0:
        raise ValueError("the reference has no samples")
    if tr.size > 1 and not np.all(np.diff(tr) > 0):
        raise ValueError("the reference's time grid is not strictly increasing")
    tol = GRID_MATCH_RTOL * max(float(tr[-1] - tr[0]), abs(float(tr[-1])), 1.0)
    if t.size and (t.min() < tr[0] - tol or t.max() > tr[-1] + tol):
        raise ValueError(f"times [{t.min():g}, {t.max():g}] s run outside the reference's "
                         f"[{tr[0]:g}, {tr[-1]:g}] s; nothing is extrapolated")
    idx = np.clip(np.searchsorted(tr, t), 0, tr.size - 1)
    left = np.clip(idx - 1, 0, tr.size - 1)
    nearest = np.where(np.abs(tr[left] - t) < np.abs(tr[idx] - t), left, idx)
    if np.all(np.abs(tr[nearest] - t) <= tol):
        return {n: reference[n][nearest] for n in names}
    if tr.size < 2:
        raise ValueError("a one-sample reference can only be compared at its own time")
    from scipy.interpolate import CubicSpline  # only off-grid samples need SciPy (the CLI starts without it)

    tq = np.clip(t, tr[0], tr[-1])  # only moves points within the rounding tolerance above
    out = {}
    for n in names:
        y = reference[n]
        out[n] = CubicSpline(tr, y)(tq) if tr.size >= 4 else np.interp(tq, tr, y)
    return out


def error_series(result: Trajectory, reference: Trajectory, quantity: str) -> np.ndarray:
    """``result[quantity] - reference[quantity]`` on the result's grid."""
    return result[quantity] - sample(reference, result.time, [quantity])[quantity]


@dataclass(frozen=True)
class QuantityError:
    quantity: str
    unit: str
    max_abs_error: float
    rms_error: float
    t_at_max: float

    def row(self, *, method: str, dt: float, case: str = "") -> dict:
        """This error as an ``errors.csv`` row (:data:`ERRORS_CSV_COLUMNS`)."""
        return {"case": case, "method": method, "dt": float(dt), "quantity": self.quantity, "unit": self.unit, "max_abs_error": self.max_abs_error,
                "rms_error": self.rms_error, "t_at_max": self.t_at_max}


@dataclass(frozen=True)
class ErrorTable:
    """Per-quantity errors of one result against a reference (in the order compared)."""

    errors: tuple[QuantityError, ...]

    def __iter__(self):
        return iter(self.errors)

    def __len__(self) -> int:
        return len(self.errors)

    def __getitem__(self, quantity: str) -> QuantityError:
        for e in self.errors:
            if e.quantity == quantity:
                return e
        raise KeyError(f"no error for '{quantity}'; compared {[e.quantity for e in self.errors]}")

    def rows(self, *, method: str, dt: float, case: str = "") -> list[dict]:
        """``errors.csv`` rows (:data:`ERRORS_CSV_COLUMNS`) of this comparison of ``method`` at step ``dt``."""
        return [e.row(method=method, dt=dt, case=case) for e in self.errors]

    def max_abs_error(self) -> float:
        """The largest ``max_abs_error`` over the quantities compared."""
        return max(e.max_abs_error for e in self.errors)


def compare(result: Trajectory, reference: Trajectory, quantities: Iterable[str] | None = None) -> ErrorTable:
    """Max-abs and RMS error of ``result`` against ``reference``, per quantity, on the result's grid.

    ``quantities`` defaults to every column the two have in common (in the
    result's order); a named quantity missing from either is a ``KeyError``.
    """
    names = [n for n in result.names if n in reference] if quantities is None else list(quantities)
    for n in names:
        result[n], reference[n]  # KeyError with the available columns
    ref = sample(reference, result.time, names)
    out = []
    for n in names:
        e = result[n] - ref[n]
        if e.size == 0:
            raise ValueError("the result has no samples")
        k = int(np.argmax(np.abs(e)))
        out.append(QuantityError(n, result.units.get(n, reference.units.get(n, "")), float(abs(e[k])),
                                 float(np.sqrt(np.mean(e * e))), float(result.time[k])))
    return ErrorTable(tuple(out))


def write_errors_csv(rows: Iterable[Mapping], path: str | Path) -> Path:
    """Write ``errors.csv`` atomically, columns :data:`ERRORS_CSV_COLUMNS`, floats in ``repr`` (exact).

    ``rows`` are mappings such as :meth:`ErrorTable.rows` gives; a row that
    lacks a column is a ``ValueError``.
    """
    return write_rows_csv(rows, path, ERRORS_CSV_COLUMNS)


def read_errors_csv(path: str | Path) -> list[dict]:
    """Rows of an ``errors.csv``; fields that parse as numbers become floats."""
    return read_rows_csv(path)


def fit_loglog(steps: Sequence[float], errors: Sequence[float]) -> tuple[float, float]:
    """Least-squares line ``log10 e = p log10 h + c`` through positive data: ``(p, c)``."""
    h = np.asarray(steps, float).reshape(-1)
    e = np.asarray(errors, float).reshape(-1)
    if h.size != e.size or h.size < 2:
        raise ValueError(f"need at least two (step, error) pairs of equal length, got {h.size} and {e.size}")
    if not (np.all(np.isfinite(h)) and np.all(np.isfinite(e)) and np.all(h > 0) and np.all(e > 0)):
        raise ValueError("steps and errors must be finite and > 0 to fit an order on log-log axes")
    if np.unique(h).size < 2:
        raise ValueError("need at least two distinct steps to fit an order")
    p, c = np.polyfit(np.log10(h), np.log10(e), 1)
    return float(p), float(c)


def fit_order(steps: Sequence[float], errors: Sequence[float]) -> float:
    """Observed order of convergence: the least-squares slope of log(error) against log(step)."""
    return fit_loglog(steps, errors)[0]


def order_series(rows: Iterable[Mapping], *, quantity: str, step_key: str = "dt", group_key: str = "method",
                 error_key: str = "max_abs_error") -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """``{group: (steps, errors)}`` for one quantity from ``errors.csv`` rows, sorted by step."""
    groups: dict[str, list[tuple[float, float]]] = {}
    for r in rows:
        if r["quantity"] == quantity:
            groups.setdefault(str(r[group_key]), []).append((float(r[step_key]), float(r[error_key])))
    if not groups:
        raise KeyError(f"no rows for quantity '{quantity}'")
    return {g: tuple(np.array(v) for v in zip(*sorted(pts))) for g, pts in groups.items()}


def fit_orders(rows: Iterable[Mapping], *, floors: Mapping[str, float] | None = None) -> list[dict]:
    """Fitted orders of ``errors.csv`` rows, per case, method and quantity (:func:`fit_order` of max errors).

    ``floors`` maps a quantity to the reference's error floor: a step whose
    error is at or below it measures the reference, not the method, and is
    left out of the fit (listed in ``steps_at_floor``).  Steps with a zero or
    non-finite error are left out too.  ``fitted_order`` is ``None`` with
    fewer than two distinct steps left; ``orders_between_steps`` are the
    slopes between consecutive fitted steps.
    """
    floors = floors or {}
    groups: dict[tuple, list[tuple[float, float]]] = {}
    for r in rows:
        groups.setdefault((r["case"], r["method"], r["quantity"]), []).append(
            (float(r["dt"]), float(r["max_abs_error"])))
    out = []
    for (case, method, q), pts in groups.items():
        pts.sort()
        floor = floors.get(q)
        usable = [(h, e) for h, e in pts if np.isfinite(e) and e > 0]
        at_floor = [h for h, e in usable if floor is not None and e <= floor]
        fitted = [(h, e) for h, e in usable if h not in at_floor]
        h, e = np.array([p[0] for p in fitted]), np.array([p[1] for p in fitted])
        order = fit_order(h, e) if np.unique(h).size >= 2 else None
        between = [float(np.log(e[i + 1] / e[i]) / np.log(h[i + 1] / h[i])) for i in range(h.size - 1)]
        out.append({"case": case, "method": method, "quantity": q, "fitted_order": order,
                    "steps_fitted": h.tolist(), "steps_at_floor": at_floor, "orders_between_steps": between,
                    "error_floor": floor})
    return out


def orders_csv_rows(orders: Iterable[Mapping]) -> list[dict]:
    """:func:`fit_orders`'s records as ``orders.csv`` rows (:data:`ORDER_COLUMNS`: counts of steps)."""
    return [{"case": o["case"], "method": o["method"], "quantity": o["quantity"], "fitted_order": o["fitted_order"],
             "steps_fitted": len(o["steps_fitted"]), "steps_at_floor": len(o["steps_at_floor"])} for o in orders]
