"""One NLP, several named starts: built once, solved from each start, the starts side by side on the cores.

:func:`solve_starts` builds the :class:`~equipoise.prediction.formulation.Formulation`
and its IPOPT solver once (the build is a large share of a small problem's
solve: about 0.4 s of the box lift's 1.5 s) and solves it from every given
guess, returning one :class:`~equipoise.prediction.result.PredictionResult`
per start (or the :class:`~equipoise.errors.SolverFailedError` it ended in).
Each result lists every start (``starts``) and the distinct minima found
(``minima``).

With ``parallel=True`` (the default) the starts are solved side by side in
forked workers on the cores other processes leave idle
(:func:`~equipoise.prediction.parallel.run_all`: the solver is built before
the fork, a worker only solves and sends its answer back; a worker that dies
has its start solved again here, so an error surfaces exactly as it would
without the fork; an interrupted call leaves no worker behind).  They run
one after another here where ``os.fork`` does not exist, where no core is
idle, or where an ``on_iteration`` callback is given (it must run here).
"""

from __future__ import annotations

import time
from typing import Callable, Mapping

from equipoise.errors import SolverFailedError
from equipoise.results.trajectory import Trajectory
from equipoise.prediction.coupling import Simultaneous
from equipoise.prediction.explore import LocalMinimum, distinct
from equipoise.prediction.formulation import Formulation
from equipoise.prediction.guess import trajectory_guess
from equipoise.prediction.output import solution_trajectory
from equipoise.prediction.parallel import run_all
from equipoise.prediction.problem import PredictionProblem
from equipoise.prediction.result import PredictionResult, StartReport
from equipoise.prediction.solve import SUCCESS, NLPSolver, RawSolution, SolverOptions, transcription_label
from equipoise.prediction.transcription import Transcription


def solve_starts(problem: PredictionProblem, guesses: Mapping[str, Trajectory], *, transcription: Transcription,
                 solver: SolverOptions | None = None, parallel: bool = True,
                 on_iteration: Callable | None = None) -> dict[str, PredictionResult | SolverFailedError]:
    """Solve ``problem`` (simultaneous coupling) from each ``guesses[label]``; see the module docstring."""
    if not guesses:
        raise ValueError("guesses: give at least one start")
    wall0 = time.perf_counter()
    form = Formulation(problem, transcription, Simultaneous())
    nlp = NLPSolver(form, solver or SolverOptions(), on_iteration)
    build_s = time.perf_counter() - wall0
    p = form.parameters()
    w0 = {label: form.grid.pack(trajectory_guess(form, g)) for label, g in guesses.items()}

    def job(label):
        return lambda: nlp.solve(w0[label], p)

    labels = list(guesses)
    workers = None if parallel and on_iteration is None else 1
    outcomes = dict(zip(labels, run_all([job(label) for label in labels], workers)))
    return _results(form, outcomes, build_s, transcription)


def _results(form: Formulation, outcomes: Mapping, build_s: float, transcription: Transcription) -> dict:
    """One :class:`PredictionResult` per solved start (each listing all the starts), the error per failed one."""
    solved = {k: sol for k, (sol, _) in outcomes.items() if isinstance(sol, RawSolution)}
    best = min(solved, key=lambda k: solved[k].objective) if solved else None
    reports = []
    for i, (label, (sol, wall)) in enumerate(outcomes.items()):
        if isinstance(sol, RawSolution):
            reports.append(StartReport(i, SUCCESS[sol.return_status], sol.return_status, sol.objective,
                                       sol.iterations, wall, best=label == best, label=label))
        else:
            reports.append(StartReport(i, "failed", sol.return_status, float("nan"), 0, wall, label=label))
    grid = transcription_label(transcription)
    minima = [LocalMinimum(sol.objective, grid, tuple(ls), best=i == 0)
              for i, (sol, ls) in enumerate(distinct(form, list(solved.items())))]
    problem, p = form.problem, form.parameters()
    out = {}
    for label, (sol, wall) in outcomes.items():
        if not isinstance(sol, RawSolution):
            out[label] = sol
            continue
        traj = solution_trajectory(form, sol.w, None, None, form.grid.output_times())
        traj.meta.update(problem=problem.name, transcription=transcription.name, coupling=form.coupling.name,
                         layout=form.layout, start=label)
        out[label] = PredictionResult(
            status=SUCCESS[sol.return_status], return_status=sol.return_status, objective=sol.objective,
            objective_terms=form.objective_breakdown(sol.w, p), constraint_violation=sol.violation,
            iterations=sol.iterations, coupling_iterations=0, wall_time_s=wall, build_time_s=build_s,
            trajectory=traj, transcription=transcription.name, coupling=form.coupling.name, layout=form.layout,
            w=sol.w, lam_x=sol.lam_x, lam_g=sol.lam_g, starts=list(reports), minima=list(minima),
            stats={**sol.stats, "nlp_solve_wall_time_s": sol.wall_time_s})
    return out
