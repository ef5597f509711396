"""Comparing results: errors on a common time grid, ``errors.csv``, fitted orders.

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

import csv
import io
from dataclasses import dataclass
from pathlib import Path
from typing import Iterable, Mapping, Sequence

import numpy as np

from equipoise.results.atomic import atomic_write_text
from equipoise.results.trajectory import Trajectory

# two times closer than this (relative to the span) are the same grid point
GRID_MATCH_RTOL = 1e-9

ERROR_COLUMNS = ("quantity", "unit", "max_abs_error", "rms_error", "t_at_max")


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

    def row(self, **keys) -> dict:
        """This error as an ``errors.csv`` row, after the caller's key columns."""
        return {**keys, "quantity": self.quantity, "unit": self.unit, "max_abs_error": self.max_abs_error,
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

    def rows(self, **keys) -> list[dict]:
        """``errors.csv`` rows, each starting with the key columns ``keys`` (e.g. ``dt=1e-3, solver="rk4"``)."""
        return [e.row(**keys) for e in self.errors]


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


def write_errors_csv(rows: Iterable[Mapping], path: str | Path, key_columns: Sequence[str] = ()) -> Path:
    """Write ``errors.csv`` atomically: ``key_columns``, then ``quantity, unit, max_abs_error, rms_error, t_at_max``.

    ``rows`` are mappings such as :meth:`ErrorTable.rows` gives; every row
    must have every key column.  Floats are written with ``repr`` (exact).
    """
    columns = [*key_columns, *ERROR_COLUMNS]
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(columns)
    for i, r in enumerate(rows):
        missing = [c for c in columns if c not in r]
        if missing:
            raise ValueError(f"errors row {i} lacks {missing}")
        w.writerow([repr(v) if isinstance(v, float) else v for v in (r[c] for c in columns)])
    return atomic_write_text(path, buf.getvalue())


def read_errors_csv(path: str | Path) -> list[dict]:
    """Rows of an ``errors.csv``; fields that parse as numbers become floats."""
    def value(s: str):
        try:
            return float(s)
        except ValueError:
            return s

    with open(path, newline="") as fh:
        return [{k: value(v) for k, v in r.items()} for r in csv.DictReader(fh)]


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


def order_series(rows: Iterable[Mapping], *, quantity: str, step_key: str = "dt", group_key: str = "solver",
                 error_key: str = "max_abs_error") -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """``{group: (steps, errors)}`` for one quantity from ``errors.csv`` rows, sorted by step."""
    groups: dict[str, list[tuple[float, float]]] = {}
    for r in rows:
        if r["quantity"] == quantity:
            groups.setdefault(str(r[group_key]), []).append((float(r[step_key]), float(r[error_key])))
    if not groups:
        raise KeyError(f"no rows for quantity '{quantity}'")
    return {g: tuple(np.array(v) for v in zip(*sorted(pts))) for g, pts in groups.items()}
