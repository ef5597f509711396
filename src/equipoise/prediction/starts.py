"""One NLP, several named starts: built once, solved from each start, the starts side by side on the cores.

:func:`solve_starts` builds the :class:`~equipoise.prediction.formulation.Formulation`
and its IPOPT solver once (the build is a large share of a small problem's
solve: about 0.4 s of the box lift's 1.5 s) and solves it from every given
guess, returning one :class:`~equipoise.prediction.result.PredictionResult`
per start (or the :class:`~equipoise.errors.SolverFailedError` it ended in).
Each result lists every start (``starts``) and the distinct minima found
(``minima``).

With ``parallel=True`` (the default) and more than one core, the starts after
the first are solved in forked copies of this process, the first in this
process meanwhile: the solver is built before the fork, so a child only
solves (IPOPT, silent) and pickles its answer: it takes no lock that another
thread of this process could hold at the fork (the BLAS worker pools that
NumPy starts re-create themselves in a child).  The starts run one after
another where ``os.fork`` does not exist, where this process may use one core
only, or where an ``on_iteration`` callback is given (it must run here).  A
child sends its solution back through a pipe; a child that dies, or fails
with anything but IPOPT's own failure, has its start solved again here, so an
error surfaces exactly as it would without the fork.  Children die with this
process (``PR_SET_PDEATHSIG`` on Linux) and are killed and reaped if this
process is interrupted: none is left behind.  IPOPT is deterministic, so a
start's solution is the same either way; only the wall time changes (on a
machine whose cores are busy, little: the processes share their CPU slice).
"""

from __future__ import annotations

import os
import pickle
import signal
import time
from typing import Callable, Mapping

from equipoise.errors import SolverFailedError
from equipoise.results.trajectory import Trajectory
from equipoise.prediction.coupling import Simultaneous
from equipoise.prediction.explore import LocalMinimum, distinct
from equipoise.prediction.formulation import Formulation
from equipoise.prediction.guess import trajectory_guess
from equipoise.prediction.output import solution_trajectory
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

    def solve(label):
        t0 = time.perf_counter()
        try:
            return nlp.solve(w0[label], p), time.perf_counter() - t0
        except SolverFailedError as exc:
            return exc, time.perf_counter() - t0

    labels = list(guesses)
    if parallel and len(labels) > 1 and on_iteration is None and can_fork():
        # while the children solve, build what the results need (Functions cached on the formulation)
        outcomes = _forked(solve, labels, meanwhile=lambda: (form.objective_terms, form.wrench_function))
    else:
        outcomes = {label: solve(label) for label in labels}
    return _results(form, outcomes, build_s, transcription)


def can_fork() -> bool:
    """Whether forking is available and useful: ``os.fork`` exists and this process may run on two cores."""
    if not hasattr(os, "fork"):
        return False
    try:
        cores = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        cores = os.cpu_count() or 1
    return cores >= 2


def _die_with_parent(parent: int, libc) -> None:
    try:
        libc.prctl(1, int(signal.SIGKILL))  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass
    if os.getppid() != parent:  # the parent died before the line above took effect
        os._exit(1)


def _child(solve, label, fd: int, parent: int, libc) -> None:
    """In the forked child: solve ``label``, write ``("ok", solution, wall)``, ``("failed", status, stats,
    solver, wall)`` or ``("error",)`` to ``fd``; never return."""
    try:
        _die_with_parent(parent, libc)
        signal.signal(signal.SIGINT, signal.SIG_DFL)
        try:
            out, wall = solve(label)
            msg = (("failed", out.return_status, out.stats, out.solver, wall) if isinstance(out, SolverFailedError)
                   else ("ok", out, wall))
        except BaseException:  # the parent solves it again and raises the error itself
            msg = ("error",)
        data = pickle.dumps(msg, protocol=pickle.HIGHEST_PROTOCOL)
        with os.fdopen(fd, "wb") as f:
            f.write(data)
    finally:
        os._exit(0)


def _read_all(fd: int) -> bytes:
    chunks = []
    while True:
        b = os.read(fd, 1 << 16)
        if not b:
            return b"".join(chunks)
        chunks.append(b)


def _forked(solve, labels: list[str], meanwhile: Callable | None = None) -> dict:
    """``labels[1:]`` in forked children, ``labels[0]`` here, then ``meanwhile()`` here before waiting for the
    children; ``{label: (RawSolution or error, wall)}``."""
    import sys

    for stream in (sys.stdout, sys.stderr):
        stream.flush()
    try:  # loaded before the fork: a child imports nothing
        import ctypes

        libc = ctypes.CDLL(None)
    except (ImportError, OSError):
        libc = None
    parent, children = os.getpid(), {}
    try:
        for label in labels[1:]:
            r, w = os.pipe()
            pid = os.fork()
            if pid == 0:
                os.close(r)
                _child(solve, label, w, parent, libc)
            os.close(w)
            children[label] = (pid, r)
        outcomes = {labels[0]: solve(labels[0])}
        if meanwhile is not None:
            meanwhile()
        for label, (pid, r) in list(children.items()):
            try:
                data = _read_all(r)
            finally:
                os.close(r)
            os.waitpid(pid, 0)
            del children[label]
            msg = pickle.loads(data) if data else ("error",)
            if msg[0] == "ok":
                outcomes[label] = (msg[1], msg[2])
            elif msg[0] == "failed":
                outcomes[label] = (SolverFailedError(msg[1], msg[2], solver=msg[3]), msg[4])
            else:  # the child died or hit an unexpected error: solve it here, where the error surfaces
                outcomes[label] = solve(label)
        return {label: outcomes[label] for label in labels}
    finally:
        for pid, r in children.values():  # interrupted: leave no child behind
            try:
                os.kill(pid, signal.SIGKILL)
                os.waitpid(pid, 0)
            except (ProcessLookupError, ChildProcessError):
                pass
            try:
                os.close(r)
            except OSError:
                pass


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
