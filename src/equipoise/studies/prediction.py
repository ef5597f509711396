"""Studies on the lift task: simultaneous against staggered over equipment mass and stiffness;
the default's minimum on every grid the command line offers.

For every ``(mass, k)`` the simultaneous problem is solved from several
starts (the best kept: the lift has distinct local minima, elbow folded or
not), then staggered coupling for each exchange (``wrench``, the thesis's;
``state``) and relaxation (``none``, ``fixed``, ``aitken``), warm-started
from the simultaneous solution's motion with the thesis's zero initial
wrench.  Each row records whether it converged, how (or why not), the
iterations, the effort and its gap to the simultaneous optimum.

This is a study (minutes), run from the command line
(``equipoise predict-sweep``), not a unit test.

:func:`lift_grids` solves the lift with the defaults on each of
:data:`LIFT_GRIDS` and compares the objective with the better basin's on
the same grid (a solve warm-started from its motion on Hermite–Simpson 50).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Callable, Sequence

import numpy as np

from equipoise.prediction.bspline import BSpline
from equipoise.prediction.collocation import HermiteSimpson, Trapezoidal
from equipoise.prediction.coupling import RELAXATIONS, Staggered
from equipoise.prediction.result import CouplingError, SolverFailedError
from equipoise.prediction.solve import predict
from equipoise.prediction.tasks import lift_problem, lift_system
from equipoise.results.jsonable import write_json
from equipoise.results.table import write_rows_csv

EXCHANGES = ("wrench", "state")


@dataclass(frozen=True)
class SweepRow:
    mass: float
    k: float
    coupling: str          # "simultaneous" or "staggered/<exchange>/<relaxation>"
    converged: bool
    outcome: str           # "converged", an error type, or a solver status
    objective: float
    gap: float             # objective minus the simultaneous optimum (nan when not converged)
    iterations: int        # NLP iterations (summed over coupling iterations)
    coupling_iterations: int
    wall_time_s: float
    detail: str = ""

    def to_dict(self) -> dict:
        return dict(self.__dict__)


def lift_sweep(masses: Sequence[float] = (0.2, 0.5, 1.0, 1.5, 2.0), stiffnesses: Sequence[float] = (1e2, 1e3, 1e4),
               *, intervals: int = 100, starts: int = 4, omega: float = 0.5,
               exchanges: Sequence[str] = EXCHANGES, relaxations: Sequence[str] = RELAXATIONS,
               on_row: Callable[[SweepRow], None] | None = None) -> list[SweepRow]:
    """The sweep of the module docstring; ``on_row`` sees each row as it is done."""
    rows: list[SweepRow] = []

    def emit(row):
        rows.append(row)
        if on_row is not None:
            on_row(row)

    tr = HermiteSimpson(intervals)
    for mass in masses:
        for k in stiffnesses:
            problem = lift_problem(lift_system(mass=mass, k=k))
            t0 = time.perf_counter()
            try:
                sim = predict(problem, transcription=tr, starts=starts, perturbation=1.0)
            except SolverFailedError as exc:
                emit(SweepRow(mass, k, "simultaneous", False, exc.return_status, np.nan, np.nan, 0, 0,
                              time.perf_counter() - t0))
                continue
            others = [round(m.objective, 6) for m in sim.minima]
            emit(SweepRow(mass, k, "simultaneous", True, "converged", sim.objective, 0.0, sim.iterations, 0,
                          time.perf_counter() - t0, detail=f"local minima found: {others}"))
            for ex in exchanges:
                for rel in relaxations:
                    t0 = time.perf_counter()
                    label = f"staggered/{ex}/{rel}"
                    try:
                        r = predict(problem, transcription=tr, guess=sim.trajectory,
                                    coupling=Staggered(relaxation=rel, omega=omega, exchange=ex))
                    except CouplingError as exc:
                        emit(SweepRow(mass, k, label, False, type(exc).__name__, np.nan, np.nan, 0,
                                      len(exc.residuals), time.perf_counter() - t0,
                                      detail=f"last residual {exc.residuals[-1]:.3e}" if exc.residuals else str(exc)))
                        continue
                    except SolverFailedError as exc:
                        emit(SweepRow(mass, k, label, False, exc.return_status, np.nan, np.nan, 0, 0,
                                      time.perf_counter() - t0))
                        continue
                    emit(SweepRow(mass, k, label, True, "converged", r.objective, r.objective - sim.objective,
                                  r.iterations, r.coupling_iterations, time.perf_counter() - t0))
    return rows


def write_sweep(rows: Sequence[SweepRow], out: str | Path) -> dict[str, Path]:
    """``sweep.json`` (NaN as null) and ``sweep.csv`` (one row per :class:`SweepRow`, empty cells for NaN)."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    dicts = [{k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in r.to_dict().items()}
             for r in rows]
    columns = [f.name for f in fields(SweepRow)]
    return {"json": write_json(out / "sweep.json", dicts), "csv": write_rows_csv(dicts, out / "sweep.csv", columns)}
# the grids the command line offers: Hermite–Simpson and trapezoidal at 50-400 intervals, B-spline at its
# default (180 intervals, 45 spans) and at 20-200 spans
LIFT_GRIDS = ([HermiteSimpson(n) for n in (50, 100, 180, 400)] + [Trapezoidal(n) for n in (50, 100, 180, 400)]
              + [BSpline(spans + 3, intervals) for spans, intervals in
                 ((45, 180), (20, 180), (50, 200), (100, 200), (150, 300), (200, 200))])


@dataclass(frozen=True)
class GridRow:
    grid: str
    objective: float       # the default predict's
    best_known: float      # the better basin's, on the same grid
    minima: tuple          # distinct minima the default found (on the user's grid and the coarse one)
    wall_time_s: float

    @property
    def relative_gap(self) -> float:
        return (self.objective - self.best_known) / abs(self.best_known)


def lift_grids(grids=None) -> list[GridRow]:
    """The default lift prediction on every grid (see the module docstring)."""
    from equipoise.prediction.solve import transcription_label

    problem = lift_problem()
    good = predict(problem, transcription=HermiteSimpson(50), explore=None)  # the better basin here
    rows = []
    for tr in LIFT_GRIDS if grids is None else grids:
        t0 = time.perf_counter()
        res = predict(problem, transcription=tr)
        wall = time.perf_counter() - t0
        ref = predict(problem, transcription=tr, guess=good.trajectory).objective
        seen = [m.objective for m in res.minima] + [m["objective"] for m in res.exploration["minima"]]
        rows.append(GridRow(transcription_label(tr), res.objective, min(ref, res.objective),
                            tuple(round(j, 3) for j in seen), wall))
    return rows
