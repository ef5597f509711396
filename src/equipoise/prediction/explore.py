"""Finding the better local minimum cheaply: diverse starts on a coarse grid, the best refined.

Minimum-effort problems of jointed bodies have several local minima (an
elbow folding one way or the other); which one a single start reaches
depends on the grid, so a user who changes the grid would silently get a
different motion.  :func:`explore` solves the problem on a coarse
Hermite–Simpson grid (simultaneous coupling, a few tenths of a second)
from several structurally different guesses:

* the interpolated guess (:func:`~equipoise.prediction.guess.interpolated_guess`);
* *folds*: every body coordinate after the first gets a half-sine bump of
  ``± fold`` rad (all the same sign: the chain curls one way, then the
  other) and, with three or more body coordinates, alternating signs
  (a zig-zag), on top of the interpolated guess;
* the equipment-free problem's solution (the body alone: a homotopy start
  that ignores the equipment's pull).

The distinct coarse minima (:func:`distinct`) are ranked by objective and
the best ``refine`` of them become guesses on the user's grid
(:func:`interpolant_guess`), where :func:`~equipoise.prediction.solve.predict`
solves each and keeps the best.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, replace

import numpy as np

from equipoise.errors import CouplingError, SolverFailedError
from equipoise.system.assembly import assemble
from equipoise.prediction.collocation import HermiteSimpson
from equipoise.prediction.coupling import Simultaneous
from equipoise.prediction.formulation import Formulation
from equipoise.prediction.guess import with_torques, interpolated_guess
from equipoise.prediction.parallel import run_all
from equipoise.prediction.transcription import GuessFunction, Interpolant


@dataclass(frozen=True)
class Exploration:
    """How :func:`predict <equipoise.prediction.solve.predict>` looks for the better minimum.

    ``intervals``: the coarse Hermite–Simpson grid; ``fold``: the bump
    amplitude of the fold guesses (rad, revolute coordinates; prismatic
    ones are not folded); ``refine``: at most how many distinct coarse
    minima are solved on the user's grid, those whose objective lies within
    ``refine_within`` (relative) of the best coarse one, since the ranking
    can change with the grid (8-link chain: the coarse minimum 27 % above the
    best refines to the better fine one); ``equipment_free``:
    also start from the body-alone solution; ``max_iter``: IPOPT's iteration limit for each coarse
    start (a start that needs more is dropped: it would cost more than the solve it serves).
    """

    intervals: int = 30
    fold: float = 2.0
    refine: int = 2
    refine_within: float = 0.5
    equipment_free: bool = True
    max_iter: int = 300

    def __post_init__(self):
        for name in ("intervals", "refine", "max_iter"):
            v = getattr(self, name)
            if int(v) != v or v < 1:
                raise ValueError(f"Exploration.{name} must be a positive integer, got {v}")
        if not (np.isfinite(self.fold) and self.fold >= 0):
            raise ValueError(f"Exploration.fold must be a finite number >= 0, got {self.fold}")
        if not (np.isfinite(self.refine_within) and self.refine_within >= 0):
            raise ValueError(f"Exploration.refine_within must be a finite number >= 0, got {self.refine_within}")


@dataclass(frozen=True)
class LocalMinimum:
    """A distinct local minimum: its objective, on which grid, and which starts reached it."""

    objective: float
    grid: str
    starts: tuple[str, ...]
    best: bool = False

    def to_dict(self) -> dict:
        return {"objective": self.objective, "grid": self.grid, "starts": list(self.starts), "best": self.best}


def fold_guess(form: Formulation, base: GuessFunction, signs: np.ndarray) -> GuessFunction:
    """``base`` plus ``signs_i · sin(π t / T)`` on each body coordinate (with exact rates and accelerations)."""
    T = form.problem.horizon
    m = form.sizes.n_primary
    c = np.asarray(signs, float).reshape(m, 1)
    w = np.pi / T

    def fn(t):
        t = np.asarray(t, float)
        q, v, a, _ = base(t)
        q, v, a = q.copy(), v.copy(), a.copy()
        q[:m] += c * np.sin(w * t)
        v[:m] += c * w * np.cos(w * t)
        a[:m] -= c * w * w * np.sin(w * t)
        return with_torques(form, q, v, a)

    return fn


def interpolant_guess(form: Formulation, interp: Interpolant, nc: int) -> GuessFunction:
    """A guess for ``form`` from a solution of another grid (``nc`` coordinates represented there).

    Coordinates the source lacks (equipment, when it was the body alone) are
    held at the interpolated guess's values; the torques follow from inverse
    dynamics, so they are consistent with the motion.
    """
    n_target = form.sizes.nc
    fallback = interpolated_guess(form)

    def fn(t):
        t = np.asarray(t, float)
        q, v, a, _ = interp.at(t)
        if nc < n_target:
            qb, vb, ab, _ = fallback(t)
            q, v, a = (np.vstack([x[:nc], y[nc:]]) for x, y in ((q, qb), (v, vb), (a, ab)))
        return with_torques(form, q[:n_target], v[:n_target], a[:n_target])

    return fn


def fold_patterns(form: Formulation, amplitude: float) -> list[tuple[str, np.ndarray]]:
    """``(label, bump amplitudes)`` of the fold guesses (see the module docstring)."""
    rot = np.array(form.problem.rotational, bool)
    m = rot.size
    if m < 2 or amplitude == 0:
        return []
    distal = np.r_[0.0, np.ones(m - 1)] * rot
    out = [("fold +", amplitude * distal), ("fold -", -amplitude * distal)]
    if m >= 3:
        alt = distal * np.where(np.arange(m) % 2, 1.0, -1.0)
        out += [("zig-zag +", amplitude * alt), ("zig-zag -", -amplitude * alt)]
    return out


def same_minimum(form: Formulation, w1, j1: float, w2, j2: float) -> bool:
    """Whether two solutions are one minimum: objectives within 1e-4 relative and motions within 1e-2 rad."""
    if abs(j1 - j2) > 1e-4 * max(abs(j1), abs(j2), 1e-12):
        return False
    m = form.sizes.n_primary
    q1, q2 = form.samples(w1)[:m], form.samples(w2)[:m]
    return float(np.max(np.abs(q1 - q2))) <= 1e-2


def distinct(form: Formulation, solved: list[tuple[str, object]]) -> list[tuple[object, list[str]]]:
    """Group ``(label, RawSolution)`` pairs into distinct minima, best first: ``[(solution, labels)]``."""
    groups: list[tuple[object, list[str]]] = []
    for label, sol in sorted(solved, key=lambda ls: ls[1].objective):
        for rep, labels in groups:
            if same_minimum(form, rep.w, rep.objective, sol.w, sol.objective):
                labels.append(label)
                break
        else:
            groups.append((sol, [label]))
    return groups


def equipment_free(problem):
    """The same task for the body alone (the homotopy start); ``None`` when there is no equipment."""
    if not problem.system.equipment:
        return None
    return replace(problem, system=assemble(problem.system.primary, []), equipment_initial="default")


@dataclass(frozen=True, eq=False)
class Explored:
    """What :func:`explore` found: the coarse formulation, every coarse start, the distinct minima."""

    coarse: Formulation
    starts: list  # (label, RawSolution or the exception, wall time s)
    minima: list  # [(RawSolution, labels)], best first
    wall_time_s: float

    def guesses(self, form: Formulation, exploration: Exploration) -> list[tuple[str, GuessFunction]]:
        """The coarse minima within ``refine_within`` of the best (at most ``refine``) as guesses on ``form``."""
        if not self.minima:
            return []
        best = self.minima[0][0].objective
        keep = [(sol, labels) for sol, labels in self.minima
                if sol.objective <= best + exploration.refine_within * max(abs(best), 1e-12)]
        nc = self.coarse.sizes.nc
        return [(f"refined coarse minimum {i + 1}", interpolant_guess(form, self.coarse.grid.unpack(sol.w), nc))
                for i, (sol, _) in enumerate(keep[: int(exploration.refine)])]


def explore(problem, exploration: Exploration, make_solver, *, workers: int | None = None) -> Explored:
    """Solve ``problem`` on the coarse grid from every start of the module docstring.

    ``make_solver(form) -> NLPSolver``; failed starts are kept in the report.
    The starts run side by side on up to ``workers`` processes
    (:func:`~equipoise.prediction.parallel.run_all`; ``None``: the idle cores).
    """
    t_start = time.perf_counter()
    tr = HermiteSimpson(intervals=int(exploration.intervals))
    coarse = Formulation(problem, tr, Simultaneous())
    base = interpolated_guess(coarse)
    starts: list[tuple[str, GuessFunction]] = [("interpolated", base)]
    starts += [(label, fold_guess(coarse, base, c)) for label, c in fold_patterns(coarse, exploration.fold)]
    free = equipment_free(problem) if exploration.equipment_free else None
    ff = Formulation(free, tr, Simultaneous()) if free is not None else None
    free_solver = make_solver(ff) if ff is not None else None
    solver = make_solver(coarse)  # both built here, before any worker is forked
    p = coarse.parameters()

    def coarse_job(g):
        return lambda: solver.solve(coarse.grid.pack(g), p)

    def free_job():  # the body alone, then the coarse problem from its solution
        sol = free_solver.solve(ff.grid.pack(interpolated_guess(ff)), ff.parameters())
        g = interpolant_guess(coarse, ff.grid.unpack(sol.w), ff.sizes.nc)
        try:
            return "solved", coarse_job(g)()
        except (SolverFailedError, CouplingError) as exc:
            return "solved", exc

    jobs = ([free_job] if ff is not None else []) + [coarse_job(g) for _, g in starts]
    done = run_all(jobs, workers)  # the two-solve job first: it is the longest
    labels = [label for label, _ in starts]
    if ff is not None:
        (out, wall), done = done[0], done[1:]
        if isinstance(out, Exception):  # reported first, as it failed before any coarse start
            labels, done = ["equipment-free (body alone)"] + labels, [(out, wall)] + done
        else:
            labels, done = labels + ["equipment-free"], done + [(out[1], wall)]
    report = [(label, out, wall) for label, (out, wall) in zip(labels, done)]
    solved = [(label, out) for label, out, _ in report if not isinstance(out, Exception)]
    return Explored(coarse, report, distinct(coarse, solved), time.perf_counter() - t_start)
