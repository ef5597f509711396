"""Solving a prediction: IPOPT on the structured NLP, multi-start, warm starts, coupling.

:func:`predict` is the entry point::

    result = predict(problem, transcription=HermiteSimpson(100), coupling=Simultaneous())

It builds the :class:`~equipoise.prediction.formulation.Formulation` once, makes
the initial guess (interpolated through the targets, a given
:class:`~equipoise.results.Trajectory`, or a previous
:class:`~equipoise.prediction.result.PredictionResult` as a warm start with its
multipliers), solves (for staggered coupling, the whole iteration of
:mod:`.staggered`), optionally from several perturbed starts keeping the
best, and returns a :class:`~equipoise.prediction.result.PredictionResult`.
IPOPT uses the exact Hessian, assembled from the pointwise derivatives
(:mod:`.nlp`).  A failed solve raises
:class:`~equipoise.prediction.result.SolverFailedError`.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace
from typing import Callable, Mapping

import casadi as ca
import numpy as np

from equipoise.errors import InputError
from equipoise.results.trajectory import Trajectory
from equipoise.prediction.collocation import HermiteSimpson
from equipoise.prediction.coupling import Coupling, Simultaneous
from equipoise.prediction.explore import Exploration, LocalMinimum, distinct
from equipoise.prediction.explore import explore as explore_coarse
from equipoise.prediction.formulation import Formulation
from equipoise.prediction.guess import interpolated_guess, perturbed_guess, trajectory_guess
from equipoise.prediction.output import solution_trajectory
from equipoise.prediction.parallel import run_all
from equipoise.prediction.problem import PredictionProblem
from equipoise.prediction.result import PredictionResult, SolverFailedError, StartReport
from equipoise.prediction.staggered import EquipmentResimulation, run_staggered
from equipoise.prediction.transcription import Transcription

SUCCESS = {"Solve_Succeeded": "success", "Solved_To_Acceptable_Level": "acceptable",
           "Search_Direction_Becomes_Too_Small": "acceptable"}
DEFAULT_EXPLORATION = Exploration()
# IPOPT's acceptable level, used to accept a stop on a too-small search direction (see _classify)
ACCEPTABLE_DUAL_INF = 1e-6
ACCEPTABLE_CONSTR_VIOL = 1e-8


def _classify(status: str, stats: dict) -> bool:
    """Whether IPOPT's outcome is a solution.

    ``Search_Direction_Becomes_Too_Small`` is IPOPT's stop when it cannot
    improve on an iterate, typically one solved to round-off on an
    ill-conditioned problem (B-spline least squares near zero effort).  It
    counts as ``"acceptable"`` only when the last iterate meets IPOPT's
    default acceptable levels (dual infeasibility ≤ 1e-6, constraint
    violation ≤ 1e-8); otherwise it is a failure like any other.
    """
    if status in ("Solve_Succeeded", "Solved_To_Acceptable_Level"):
        return True
    if status == "Search_Direction_Becomes_Too_Small":
        it = stats.get("iterations") or {}
        inf_pr, inf_du = it.get("inf_pr") or [np.inf], it.get("inf_du") or [np.inf]
        return inf_pr[-1] <= ACCEPTABLE_CONSTR_VIOL and inf_du[-1] <= ACCEPTABLE_DUAL_INF
    return False


@dataclass(frozen=True)
class SolverOptions:
    """IPOPT settings.  ``structured=False`` lets CasADi differentiate the NLP itself (slower).

    ``compiled=True`` evaluates the pointwise Jacobian and Hessian in generated C
    (:func:`equipoise.codegen.cache.compiled`; the VM where no compiler is found):
    about 7× faster per evaluation on an 8-link chain, but the first build of a
    new problem structure costs gcc seconds to tens of seconds (then cached), so
    it is off by default.

    ``solver="fatrop"`` solves simultaneous Hermite–Simpson problems with
    FATROP (shipped with CasADi) on the NLP's stage form (:mod:`.stages`): a
    Riccati recursion over the intervals instead of a MUMPS factorisation of
    the whole KKT matrix: an iteration costs 1.35–1.55× less CPU on 2- to
    16-link chains.  From the same start it reaches IPOPT's optimum (2- and
    4-link chains, the lift), but its build makes those whole calls no
    faster, and on the 8-link chain lift it creeps (no convergence in 3000
    iterations), so IPOPT stays the default.  ``ipopt`` options are then
    FATROP's own (``tol``, ``max_iter`` and ``print_level`` are passed to
    both); FATROP starts from the primal guess alone (no multipliers) and
    ``on_iteration`` is not called.

    ``workers``: how many processes solve independent starts side by side
    (the coarse exploration's, the refined minima, the perturbed starts;
    :mod:`.parallel`): ``None`` (the default) uses the cores this process
    may use that other processes leave idle (none on a busy machine: then
    they are solved here), ``1`` solves them one after the other here.  The answer is the
    same either way (IPOPT is deterministic); a ``predict`` with
    ``on_iteration`` or staggered coupling solves its own grid's starts here.
    """

    tol: float = 1e-10
    max_iter: int = 1000
    print_level: int = 0
    linear_solver: str = "mumps"
    structured: bool = True
    compiled: bool = False
    ipopt: Mapping[str, object] = field(default_factory=dict)
    solver: str = "ipopt"
    workers: int | None = None

    def __post_init__(self):
        if self.solver not in ("ipopt", "fatrop"):
            raise InputError(f"solver must be 'ipopt' or 'fatrop', got '{self.solver}'")
        w = self.workers
        if w is not None and (isinstance(w, bool) or not isinstance(w, (int, np.integer)) or w < 1):
            raise InputError(f"workers must be None or a positive integer, got {w!r}")

    def fatrop_options(self) -> dict:
        return {"tol": self.tol, "max_iter": self.max_iter, "print_level": self.print_level, **dict(self.ipopt)}

    def options(self, *, warm: bool) -> dict:
        ip = {"tol": self.tol, "max_iter": self.max_iter, "print_level": self.print_level,
              "linear_solver": self.linear_solver, "sb": "yes"}
        if warm:
            ip.update({"warm_start_init_point": "yes", "warm_start_bound_push": 1e-9,
                       "warm_start_mult_bound_push": 1e-9, "mu_init": 1e-6})
        ip.update(dict(self.ipopt))
        return {"ipopt": ip, "print_time": False}


@dataclass(frozen=True, eq=False)
class RawSolution:
    """One IPOPT solve."""

    w: np.ndarray
    lam_x: np.ndarray
    lam_g: np.ndarray
    objective: float
    violation: float
    iterations: int
    return_status: str
    wall_time_s: float
    stats: dict


class _Progress(ca.Callback):
    """IPOPT iteration callback: calls ``fn(iteration, objective, constraint_violation)``."""

    def __init__(self, nx: int, ng: int, lbg: np.ndarray, ubg: np.ndarray, fn: Callable):
        ca.Callback.__init__(self)
        self.nx, self.ng, self.lbg, self.ubg, self.fn, self.k = nx, ng, lbg, ubg, fn, 0
        self.construct("progress", {})

    def get_n_in(self):
        return ca.nlpsol_n_out()

    def get_n_out(self):
        return 1

    def get_name_in(self, i):
        return ca.nlpsol_out(i)

    def get_name_out(self, i):
        return "ret"

    def get_sparsity_in(self, i):
        n = ca.nlpsol_out(i)
        if n == "f":
            return ca.Sparsity.scalar()
        if n in ("x", "lam_x"):
            return ca.Sparsity.dense(self.nx)
        if n in ("g", "lam_g"):
            return ca.Sparsity.dense(self.ng)
        return ca.Sparsity(0, 0)

    def eval(self, arg):
        g = np.asarray(arg[2], float).ravel()
        viol = float(np.max(np.r_[0.0, self.lbg - g, g - self.ubg]))
        self.fn(self.k, float(arg[1]), viol)
        self.k += 1
        return [0]


class NLPSolver:
    """IPOPT for one :class:`Formulation`: built once, solved many times (cold or warm)."""

    def __init__(self, form: Formulation, options: SolverOptions, on_iteration: Callable | None = None):
        self.form, self.options, self.on_iteration = form, options, on_iteration
        self._solvers: dict[bool, ca.Function] = {}
        self._callback = None
        t0 = time.perf_counter()
        self.lbx, self.ubx = form.bounds_x
        self.lbg, self.ubg = form.bounds_g
        self._staged = None
        if options.solver == "fatrop":
            from equipoise.prediction.stages import fatrop_solver, staged

            self._staged = staged(form)
            self._solvers[False] = fatrop_solver(self._staged, options.fatrop_options())
        self._get(False)
        self.build_time_s = time.perf_counter() - t0

    def _solve_fatrop(self, w0, p) -> RawSolution:
        from equipoise.prediction.stages import grid_multipliers

        st, solver = self._staged, self._solvers[False]
        t0 = time.perf_counter()
        out = solver(x0=st.from_grid @ np.asarray(w0, float), p=p, lbx=st.lbx, ubx=st.ubx, lbg=st.lbg, ubg=st.ubg)
        wall = time.perf_counter() - t0
        stats = solver.stats()
        if not stats.get("success"):
            raise SolverFailedError(f"fatrop_failed (return flag {stats.get('return_status')})", _plain(stats),
                                    solver="FATROP")
        w = st.to_grid @ np.asarray(out["x"], float).ravel()
        lam_x = st.to_grid @ np.asarray(out["lam_x"], float).ravel()
        lam_g = grid_multipliers(self.form, st, w, lam_x, np.asarray(out["lam_g"], float).ravel(), p)
        gs = np.asarray(out["g"], float).ravel()
        viol = float(np.max(np.r_[0.0, st.lbg - gs, gs - st.ubg, self.lbx - w, w - self.ubx]))
        return RawSolution(w, lam_x, lam_g, float(out["f"]), viol, int(stats.get("iter_count", 0)),
                           "Solve_Succeeded", wall, _plain(stats))

    def _get(self, warm: bool) -> ca.Function:
        if warm not in self._solvers:
            opts = self.options.options(warm=warm)
            if self.on_iteration is not None:
                if self._callback is None:
                    self._callback = _Progress(self.form.grid.nw, self.form.nlp.ng, self.lbg, self.ubg,
                                               self.on_iteration)
                opts["iteration_callback"] = self._callback
            self._solvers[warm] = self.form.nlp.solver(opts, structured=self.options.structured,
                                                       compiled=self.options.compiled)
        return self._solvers[warm]

    def solve(self, w0, p, *, warm: RawSolution | None = None) -> RawSolution:
        if self._staged is not None:  # FATROP starts from the primal guess alone
            return self._solve_fatrop(w0, p)
        solver = self._get(warm is not None)
        args = dict(x0=w0, p=p, lbx=self.lbx, ubx=self.ubx, lbg=self.lbg, ubg=self.ubg)
        if warm is not None:
            args.update(lam_x0=warm.lam_x, lam_g0=warm.lam_g)
        if self._callback is not None:
            self._callback.k = 0
        t0 = time.perf_counter()
        out = solver(**args)
        wall = time.perf_counter() - t0
        st = solver.stats()
        w, lam_x, lam_g, f, viol, status = checked_solution(out, st, self.lbx, self.ubx, self.lbg, self.ubg)
        return RawSolution(w, lam_x, lam_g, f, viol, int(st.get("iter_count", 0)), status, wall, _plain(st))


def checked_solution(out: dict, stats: dict, lbx, ubx, lbg, ubg):
    """``(x, lam_x, lam_g, f, violation, return_status)`` of an IPOPT call's ``out``; raises
    :class:`SolverFailedError` unless ``stats`` say it solved."""
    status = stats.get("return_status", "unknown")
    if not _classify(status, stats):
        raise SolverFailedError(status, _plain(stats))
    x = np.asarray(out["x"], float).ravel()
    g = np.asarray(out["g"], float).ravel()
    viol = float(np.max(np.r_[0.0, lbg - g, g - ubg, lbx - x, x - ubx]))
    return (x, np.asarray(out["lam_x"], float).ravel(), np.asarray(out["lam_g"], float).ravel(), float(out["f"]),
            viol, status)


def _plain(stats: dict) -> dict:
    """IPOPT statistics without the per-iteration arrays, JSON-ready."""
    out = {}
    for k, v in stats.items():
        if isinstance(v, (bool, int, float, str)):
            out[k] = v
    return out


@dataclass
class _Outcome:
    sol: RawSolution
    W: np.ndarray | None = None
    resim: object = None
    residuals: list = field(default_factory=list)
    omegas: list = field(default_factory=list)
    nlp_iterations: int = 0
    coupling_iterations: int = 0
    wall_time_s: float = 0.0


def _solve_once(form: Formulation, solver: NLPSolver, w0, warm, on_coupling) -> _Outcome:
    t0 = time.perf_counter()
    if isinstance(form.coupling, Simultaneous) or not form.problem.system.equipment:
        sol = solver.solve(w0, form.parameters(), warm=warm)
        return _Outcome(sol, nlp_iterations=sol.iterations, coupling_iterations=0,
                        wall_time_s=time.perf_counter() - t0)
    resim = EquipmentResimulation(form.problem.system, form.coupling.substeps)
    res = run_staggered(form.coupling, lambda w, Z, wm: solver.solve(w, form.parameters(Z), warm=wm),
                        form.grid.unpack, form.grid.times, resim, form.problem.equipment_x0(), w0,
                        on_iteration=on_coupling)
    return _Outcome(res.solution, res.Z, res.resim, res.residuals, res.omegas, res.nlp_iterations,
                    len(res.residuals), time.perf_counter() - t0)


def _base_guess(form: Formulation, guess):
    """``(guess function, warm RawSolution or None, w0 or None)``."""
    if guess is None:
        return interpolated_guess(form), None, None
    if isinstance(guess, PredictionResult):
        if guess.layout == form.layout and guess.coupling == form.coupling.name:
            warm = RawSolution(guess.w, guess.lam_x, guess.lam_g, guess.objective, guess.constraint_violation,
                               guess.iterations, guess.return_status, 0.0, {})
            return trajectory_guess(form, guess.trajectory), warm, guess.w
        return trajectory_guess(form, guess.trajectory), None, None
    if isinstance(guess, Trajectory):
        return trajectory_guess(form, guess), None, None
    raise TypeError(f"guess must be None, a Trajectory or a PredictionResult, not {type(guess).__name__}")


def _explored_starts(form, explored, exploration):
    """The refined coarse minima as ``(label, guess)`` on the user's grid."""
    return explored.guesses(form, exploration) if explored is not None else []


def predict(problem: PredictionProblem, *, transcription: Transcription | None = None,
            coupling: Coupling | None = None, guess=None, starts: int = 1, seed: int = 0,
            perturbation: float = 0.5, solver: SolverOptions | None = None, output_times=None,
            on_iteration: Callable | None = None, on_coupling: Callable | None = None,
            explore: Exploration | None = DEFAULT_EXPLORATION) -> PredictionResult:
    """Solve ``problem`` (see the module docstring).

    Without a ``guess``, simultaneous coupling first explores the problem on
    a coarse grid (:mod:`.explore`: the interpolated guess, the body folded
    each way, the equipment-free solution) and solves the best distinct
    coarse minima on the user's grid, keeping the best; ``explore=None``
    solves the interpolated guess alone.  ``starts > 1`` adds perturbed
    starts (:func:`~equipoise.prediction.guess.perturbed_guess` of the
    interpolated guess, ``perturbation`` rad, generator seeded by ``seed``).
    Every start on the user's grid is reported in ``result.starts``, the
    distinct minima in ``result.minima``, the coarse starts in
    ``result.exploration``.  ``on_iteration(k, objective, violation)`` is
    called at each IPOPT iteration, ``on_coupling(k, residual, omega,
    solution)`` at each staggered iteration.  ``output_times`` defaults to
    the grid's fine grid.  Independent starts are solved side by side in
    forked workers on idle cores (``SolverOptions.workers``), with the
    answer of one process.
    """
    if int(starts) != starts or starts < 1:
        raise ValueError(f"starts must be a positive integer, got {starts}")
    transcription = transcription or HermiteSimpson()
    coupling = coupling or Simultaneous()
    options = solver or SolverOptions()
    wall0 = time.perf_counter()
    explored, solvers = None, {}

    def make_solver(f):
        own = f.transcription == transcription  # the user's grid: its own options
        opts = options if own else replace(options, max_iter=min(options.max_iter, explore.max_iter))
        solvers[f] = NLPSolver(f, opts, on_iteration if own else None)
        return solvers[f]

    if explore is not None and guess is None and isinstance(coupling, Simultaneous):
        if isinstance(transcription, HermiteSimpson) and transcription.intervals <= explore.intervals:
            explore = replace(explore, intervals=transcription.intervals)  # explore on the user's grid itself
        on_own_grid = isinstance(transcription, HermiteSimpson) and transcription.intervals == explore.intervals
        here = on_iteration is not None and on_own_grid  # the callback runs in this process, never a worker
        explored = explore_coarse(problem, explore, make_solver, workers=1 if here else options.workers)
    # on the user's own grid the exploration's solutions are final: nothing to refine
    same_grid = explored is not None and explored.coarse.transcription == transcription
    t_build = time.perf_counter()
    form = explored.coarse if same_grid else Formulation(problem, transcription, coupling)
    nlp_solver = solvers.get(form) or NLPSolver(form, options, on_iteration)
    build_time = time.perf_counter() - t_build
    base, warm, w_warm = _base_guess(form, guess)
    reports, outcomes, errors = [], [], []
    if same_grid:
        candidates = []
        for label, out, wall_s in explored.starts:
            k = len(reports)
            if isinstance(out, Exception):
                status = out.return_status if isinstance(out, SolverFailedError) else type(out).__name__
                reports.append(StartReport(k, "failed", status, float("nan"), 0, wall_s, label=label))
                errors.append(out)
                continue
            reports.append(StartReport(k, SUCCESS[out.return_status], out.return_status, out.objective,
                                       out.iterations, wall_s, label=label))
            outcomes.append((k, _Outcome(out, nlp_iterations=out.iterations, wall_time_s=wall_s)))
    else:
        candidates = _explored_starts(form, explored, explore) or [("interpolated" if guess is None else "given", base)]
    rng = np.random.default_rng(seed)
    candidates += [(f"perturbed {s}", perturbed_guess(form, base, rng, perturbation)) for s in range(1, int(starts))]
    n_total = len(candidates) + len(reports)

    def job(s, g):
        w0 = w_warm if (s == 0 and w_warm is not None) else form.grid.pack(g)
        return lambda: _solve_once(form, nlp_solver, w0, warm if s == 0 else None, on_coupling)

    first = len(reports)
    jobs = [job(s, g) for s, (_, g) in enumerate(candidates, start=first)]
    if n_total == 1 and jobs:  # a lone start's failure is the call's
        done = [(jobs[0](), 0.0)]
    else:  # an iteration callback or the staggered iteration needs this process
        here = on_iteration is not None or not (isinstance(coupling, Simultaneous) or not problem.system.equipment)
        done = run_all(jobs, 1 if here else options.workers)
    for s, ((label, _), (oc, wall_s)) in enumerate(zip(candidates, done), start=first):
        if isinstance(oc, Exception):
            status = oc.return_status if isinstance(oc, SolverFailedError) else type(oc).__name__
            reports.append(StartReport(s, "failed", status, float("nan"), 0, wall_s, label=label))
            errors.append(oc)
            continue
        reports.append(StartReport(s, SUCCESS[oc.sol.return_status], oc.sol.return_status, oc.sol.objective,
                                   oc.nlp_iterations, oc.wall_time_s, label=label))
        outcomes.append((s, oc))
    if not outcomes:
        raise errors[0]
    s_best, best = min(outcomes, key=lambda so: so[1].sol.objective)
    reports = [replace(r, best=r.index == s_best) for r in reports]
    wall = time.perf_counter() - wall0
    groups = distinct(form, [(reports[s].label, oc.sol) for s, oc in outcomes])
    minima = [LocalMinimum(sol.objective, transcription_label(transcription), tuple(labels), best=i == 0)
              for i, (sol, labels) in enumerate(groups)]
    p_final = form.parameters(best.W)
    traj = solution_trajectory(form, best.sol.w, best.W, best.resim,
                               form.grid.output_times() if output_times is None else np.asarray(output_times, float))
    traj.meta.update(problem=problem.name, transcription=transcription.name, coupling=coupling.name,
                     layout=form.layout)
    return PredictionResult(
        status=SUCCESS[best.sol.return_status], return_status=best.sol.return_status, objective=best.sol.objective,
        objective_terms=form.objective_breakdown(best.sol.w, p_final), constraint_violation=best.sol.violation,
        iterations=best.nlp_iterations, coupling_iterations=best.coupling_iterations,
        wall_time_s=best.wall_time_s if n_total == 1 and explored is None else wall, build_time_s=build_time,
        trajectory=traj, transcription=transcription.name, coupling=coupling.name, layout=form.layout, w=best.sol.w,
        lam_x=best.sol.lam_x, lam_g=best.sol.lam_g, residual_history=best.residuals, omega_history=best.omegas,
        starts=reports, minima=minima, exploration=None if same_grid else _exploration_report(explored),
        stats={**best.sol.stats, "nlp_solve_wall_time_s": best.sol.wall_time_s})


def transcription_label(tr: Transcription) -> str:
    extra = f", {tr.control_points} control points" if hasattr(tr, "control_points") else ""
    return f"{tr.name} ({tr.intervals} intervals{extra})"


def _exploration_report(explored) -> dict | None:
    """The coarse starts and minima, JSON-ready (``None`` when there was no exploration)."""
    if explored is None:
        return None
    grid = f"{transcription_label(explored.coarse.transcription)}, coarse"
    starts = []
    for i, (label, out, wall_s) in enumerate(explored.starts):
        if isinstance(out, Exception):
            status = out.return_status if isinstance(out, SolverFailedError) else type(out).__name__
            starts.append(StartReport(i, "failed", status, float("nan"), 0, wall_s, label=label).to_dict())
        else:
            starts.append(StartReport(i, SUCCESS[out.return_status], out.return_status, out.objective,
                                      out.iterations, wall_s, label=label).to_dict())
    minima = [LocalMinimum(sol.objective, grid, tuple(labels), best=i == 0).to_dict()
              for i, (sol, labels) in enumerate(explored.minima)]
    return {"grid": grid, "starts": starts, "minima": minima, "wall_time_s": explored.wall_time_s}
