"""``equipoise predict`` and ``equipoise predict-sweep``.

``predict`` solves a prediction problem file, or builds a task on a built-in
case or scenario: ``free-fall`` (start state and waypoints from the
monolithic free fall; ``--objective track`` follows the reference, or
``--track FILE``) or ``lift``.  It writes a run folder
(:func:`equipoise.report.prediction.write_prediction`): ``trajectory.csv``
(with ``tau_<joint>``), ``.h5``, ``.sto``, ``coordinates.mot``,
``summary.json`` (the result's statistics, what was asked and, where a
reference exists, the maximum deviations from it), plots of prediction
against reference (the thesis's Figures 5-2 to 5-11), ``animation.gif`` and
``report.html``.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import List, Optional

import typer
from rich import box
from rich.console import Console
from rich.table import Table

from equipoise.cli.common import Target, UserError, preflight, resolve

DEFAULT_NODES = {"hermite-simpson": 180, "trapezoidal": 180, "bspline": 180}


def _transcription(kind: str, nodes: int | None, control_points: int | None):
    from equipoise.prediction import TRANSCRIPTIONS, BSpline

    if kind not in TRANSCRIPTIONS:
        raise UserError(f"unknown --transcription '{kind}'; choose one of {', '.join(TRANSCRIPTIONS)}")
    n = DEFAULT_NODES[kind] if nodes is None else nodes
    if kind == "bspline":
        if control_points is None:  # about one knot span per 4 intervals, knots on sample nodes
            spans = max(1, n // 4)
            while n % spans:
                spans -= 1
            control_points = spans + 3
        return BSpline(control_points=control_points, intervals=n)
    if control_points is not None:
        raise UserError("--control-points applies to --transcription bspline only")
    return TRANSCRIPTIONS[kind](intervals=n)


def _coupling(kind: str, relaxation: str | None, exchange: str | None, omega: float | None):
    from equipoise.prediction import Simultaneous, Staggered

    if kind == "simultaneous":
        if relaxation or exchange or omega is not None:
            raise UserError("--relaxation, --exchange and --omega apply to --coupling staggered only")
        return Simultaneous()
    if kind != "staggered":
        raise UserError(f"unknown --coupling '{kind}'; choose simultaneous or staggered")
    opts = {k: v for k, v in (("relaxation", relaxation), ("exchange", exchange), ("omega", omega)) if v is not None}
    return Staggered(**opts)


def _task(target: Target, task: str, objective: str, track: Path | None, track_mode: str = "angles"):
    """``(problem, start state for the reference, or None)`` for a case or scenario."""
    from equipoise.prediction.tasks import TASKS, free_fall_problem, lift_problem, reference_free_fall

    if task not in TASKS:
        raise UserError(f"unknown --task '{task}'; choose one of {', '.join(TASKS)}")
    if objective not in ("effort", "track"):
        raise UserError(f"unknown --objective '{objective}'; choose effort or track")
    if track is None and track_mode != "angles":
        raise UserError("--track-mode applies to --track MARKERS")
    if task == "lift":
        if objective != "effort" or track is not None:
            raise UserError("the lift task minimises effort; --objective track and --track apply to free-fall")
        return lift_problem(target.system), None
    ref = reference_free_fall(target.system, target.x0)  # 1 ms samples: the waypoints
    problem = free_fall_problem(target.system, target.x0, ref, variant=target.variant, objective=objective)
    if track is not None:
        if objective != "track":
            raise UserError("--track FILE needs --objective track")
        from dataclasses import replace

        problem = replace(problem, objectives=(_tracking(target, track, track_mode, problem.coordinates),
                                               *problem.objectives[1:]),
                          name=f"follow-mocap ({track.name})")
    return problem, target.x0


def _tracking(target: Target, track: Path, mode: str, coordinates):
    """The tracking term ``--track`` asks for: the motion's angles, or (``--track-mode markers``) the markers."""
    from equipoise.prediction import Tracking

    if mode not in ("angles", "markers"):
        raise UserError(f"unknown --track-mode '{mode}'; choose angles or markers")
    if mode == "angles":
        return Tracking(_tracked_motion(target, track), coordinates)
    if track.suffix.lower() not in (".c3d", ".trc"):
        raise UserError(f"--track-mode markers needs a marker file (.c3d, .trc), got {track.name}")
    from equipoise.prediction.markertrack import MarkerTracking
    from equipoise.results.markers import read_markers

    return MarkerTracking(target.system.primary, read_markers(track))


def _tracked_motion(target: Target, track: Path):
    """The motion ``--track`` names: a motion file, or markers (``.c3d``, ``.trc``) turned into the body's angles by IK."""
    from equipoise.prediction import read_motion

    if track.suffix.lower() not in (".c3d", ".trc"):
        return read_motion(track)
    from equipoise.errors import RunError
    from equipoise.prediction.ik import inverse_kinematics
    from equipoise.results.markers import read_markers

    ik = inverse_kinematics(target.system.primary, read_markers(track))
    if not ik.ok:
        raise RunError(f"{track}: inverse kinematics did not converge in {int((~ik.converged).sum())} frames")
    return ik.to_motion()


class _Display:
    """Rich progress: IPOPT iterations on one status line, one line per staggered iteration."""

    def __init__(self, console: Console, status):
        self.console, self.status, self.coupling_k = console, status, 0

    def ipopt(self, k, f, viol):
        self.status.update(f"IPOPT iteration {k:3d}   objective {f:.6e}   violation {viol:.1e}"
                           + (f"   (staggered iteration {self.coupling_k + 1})" if self.coupling_k else ""))

    def coupling(self, k, res, omega, sol):
        self.coupling_k = k
        self.console.print(f"  staggered {k:3d}: residual {res:.3e}  ω {omega:+.3f}  "
                           f"IPOPT {sol.iterations} iterations, objective {sol.objective:.6e}")


def run_predict(target_arg: str, *, case, task, transcription, nodes, control_points, coupling, relaxation,
                exchange, omega, objective, track, starts, out: Path, console: Console, explore: bool = True,
                track_mode: str = "angles", equipment: str | None = None, mass: float | None = None,
                height: float | None = None, body: str | None = None) -> dict:
    from equipoise.cli.common import HUMAN_TASKS
    from equipoise.cli.human_task_cmd import run_human_task
    import dataclasses

    from equipoise.prediction import predict
    from equipoise.prediction.spec import is_prediction_file, load_prediction
    from equipoise.prediction.tasks import deviations
    from equipoise.report.prediction import problem_file_record, write_prediction
    from equipoise.simulation.run import simulate

    if target_arg in HUMAN_TASKS:
        given = [opt for opt, v, default in (
            ("--case", case, None), ("--task", task, "free-fall"), ("--transcription", transcription, None),
            ("--control-points", control_points, None), ("--coupling", coupling, None),
            ("--relaxation", relaxation, None), ("--exchange", exchange, None), ("--omega", omega, None),
            ("--objective", objective, "effort"), ("--track", track, None), ("--track-mode", track_mode, "angles"),
            ("--starts", starts, None), ("--no-explore", explore, True)) if v != default]
        if given:
            raise UserError(f"{target_arg} takes --equipment, --mass, --height and --intervals only, not "
                            f"{', '.join(given)}")
        if body is not None and target_arg != "human-helmet":
            raise UserError(f"--body applies to human-helmet only, not {target_arg}")
        return run_human_task(target_arg, equipment=equipment, mass=mass, height=height, nodes=nodes, out=out,
                              console=console, body=body)
    if equipment is not None or mass is not None or height is not None or body is not None:
        raise UserError("--equipment, --mass, --height and --body apply to the human tasks (human-lift, human-helmet, human-step) only")
    for opt, v in (("--starts", starts), ("--intervals", nodes), ("--control-points", control_points)):
        if v is not None and v < 1:
            raise UserError(f"{opt} must be >= 1, got {v}")
    x0_ref, seed, solver, guess = None, 0, None, None
    if Path(target_arg).suffix.lower() in (".yaml", ".yml") and Path(target_arg).exists() \
            and is_prediction_file(target_arg):
        spec = load_prediction(target_arg)
        problem = spec.problem
        if transcription is None and control_points is None and nodes is not None \
                and spec.transcription.name != "bspline":  # the file's options (interpolate_controls) stay
            tr = dataclasses.replace(spec.transcription, intervals=nodes)
        else:
            tr = (_transcription(transcription or spec.transcription.name, nodes, control_points)
                  if (transcription or nodes is not None or control_points is not None) else spec.transcription)
        cp = _coupling(coupling, relaxation, exchange, omega) if coupling else spec.coupling
        starts, seed, solver, guess = starts or spec.starts, spec.seed, spec.solver, spec.guess
        label = problem.name
        record = problem_file_record(target_arg, label=label, case=spec.case, variant=spec.variant)
    else:
        if task == "lift" and case is not None:  # the lift starts hanging: --case would be silently ignored
            raise UserError("--case sets the free fall's start; the lift task always starts hanging (θ1 = −π/2)")
        target = resolve(target_arg, case)
        problem, x0_ref = _task(target, task, objective, track, track_mode)
        tr = _transcription(transcription or "hermite-simpson", nodes, control_points)
        cp = _coupling(coupling or "simultaneous", relaxation, exchange, omega)
        name = (target.case or target.label) if task == "lift" else target.label
        label = f"{name}: {problem.name}"
        record = {**target.record(), "label": label}
    preflight(None, out, system=problem.system)
    console.print(f"[bold]{label}[/bold] — {tr.name} ({tr.intervals} intervals), {cp.name} coupling")
    with console.status("building the NLP") as status:
        disp = _Display(console, status)
        extra = {} if explore else {"explore": None}
        result = predict(problem, transcription=tr, coupling=cp, starts=starts or 1, seed=seed, solver=solver, **extra,
                         guess=guess,
                         on_iteration=disp.ipopt, on_coupling=disp.coupling if cp.name == "staggered" else None)
    traj = result.trajectory
    summary = {"problem": problem.name, **result.summary()}
    ref = None
    if x0_ref is not None:  # the reference on the prediction's own grid
        ref = simulate(problem.system, x0_ref, t_end=problem.horizon, dt=traj.time[1] - traj.time[0])
        summary["deviations_from_reference"] = deviations(traj, ref)
    files = write_prediction(out, problem, result, target=record, title=label, reference=ref, summary=summary)
    _report(console, result, summary, files)
    return summary


def _finite(obj):
    """JSON-safe: NaN and infinities become None (:func:`~equipoise.results.jsonable.finite_or_none`)."""
    from equipoise.results.jsonable import finite_or_none

    return finite_or_none(obj)


def _report(console: Console, result, summary: dict, files: dict) -> None:
    table = Table(title=f"{summary['problem']}: {result.status} ({result.return_status})")
    table.add_column("quantity")
    table.add_column("value", justify="right")
    rows = [("objective", f"{result.objective:.6e}"), ("constraint violation", f"{result.constraint_violation:.1e}"),
            ("NLP iterations", str(result.iterations)), ("coupling iterations", str(result.coupling_iterations)),
            ("solve wall time (s)", f"{result.wall_time_s:.3f}"), ("build time (s)", f"{result.build_time_s:.3f}")]
    for k, v in summary.get("deviations_from_reference", {}).items():
        rows.append((k, f"{v:.2e}"))
    for r in rows:
        table.add_row(*r)
    console.print(table)
    if len(result.starts) > 1:
        console.print("starts: " + ", ".join(f"#{s.index} {s.label} {s.status} J={s.objective:.6g}"
                                             f"{' (best)' if s.best else ''}" for s in result.starts))
    if result.exploration is not None:
        ex = result.exploration
        console.print(f"local minima on the coarse grid ({ex['grid']}): " + ", ".join(
            f"J={m['objective']:.6g} ({', '.join(m['starts'])})" for m in ex["minima"]))
    console.print("local minima on this grid: " + ", ".join(
        f"J={m.objective:.6g}{' (kept)' if m.best else ''}" for m in result.minima))
    console.print(f"wrote {files['trajectory'].parent}/: trajectory.csv, .h5, .sto, states.sto, coordinates.mot, "
                  f"summary.json, "
                  f"plots{', animation.gif' if 'animation' in files else ''}")
    console.print(f"report: {files['report']}", soft_wrap=True, highlight=False)


def _cell(row) -> str:
    """``+gap/iterations`` for a converged staggered run, ``div/k`` or ``stall/k`` for a failed one."""
    if row.converged:
        return f"{row.gap:+.2f}/{row.coupling_iterations}" if row.coupling != "simultaneous" else f"{row.objective:.2f}"
    short = {"CouplingDivergedError": "div", "CouplingStalledError": "stall"}.get(row.outcome, row.outcome)
    return f"{short}/{row.coupling_iterations}"


def run_sweep(*, masses, stiffnesses, nodes: int, starts: int, omega: float, out: Path, console: Console) -> list:
    from equipoise.report.folder import write_folder_report
    from equipoise.results.runfolder import run_folder
    from equipoise.studies.prediction import lift_sweep, write_sweep

    def show(row):
        console.print(f"  m = {row.mass:g} kg, k = {row.k:g} N/m: {row.coupling:24s} {_cell(row)}")

    preflight(None, out)
    rows = lift_sweep(masses, stiffnesses, intervals=nodes, starts=starts, omega=omega, on_row=show)
    with run_folder(out) as tmp:  # one unit: the report embeds only this sweep's files
        write_sweep(rows, tmp)
        write_folder_report(tmp, f"lift sweep: simultaneous vs staggered, Hermite–Simpson {nodes}")
    schemes = list(dict.fromkeys(r.coupling for r in rows if r.coupling != "simultaneous"))
    table = Table(title=f"lift, Hermite–Simpson {nodes}", box=box.SIMPLE, padding=(0, 1),
                  caption="sim: simultaneous effort; W/X: staggered exchanging wrenches/states, "
                          "cells: effort gap/coupling iterations, or div(erged)/stall(ed) after k")
    short = {"staggered/wrench/": "W ", "staggered/state/": "X "}
    labels = [next((v + sc[len(k):] for k, v in short.items() if sc.startswith(k)), sc) for sc in schemes]
    for col in ("m, k", "sim", *labels):
        table.add_column(col, justify="right")
    for key in dict.fromkeys((r.mass, r.k) for r in rows):
        cells = {r.coupling: _cell(r) for r in rows if (r.mass, r.k) == key}
        table.add_row(f"{key[0]:g}, {key[1]:g}", cells.get("simultaneous", ""), *[cells.get(sc, "") for sc in schemes])
    Console(width=max(console.width, 112), file=console.file).print(table)  # wider than a pipe's 80 columns
    console.print(f"wrote {out}/sweep.json and sweep.csv")
    console.print(f"report: {out / 'report.html'}")
    return rows


def register(app, console: Console) -> None:
    """Add ``predict`` and ``predict-sweep`` to the typer ``app`` (imports stay lazy)."""
    from equipoise.cli.common import run_guarded

    @app.command("predict")
    def predict_cmd(
        target: str = typer.Argument(..., metavar="CASE_OR_YAML",
                                     help="a built-in case, a scenario YAML, a prediction problem YAML, or a human task: human-lift, human-helmet, human-step"),
        case: Optional[str] = typer.Option(None, "--case", help="free fall's initial position: vertical, intermediate or horizontal (default: the case's own, see `equipoise cases`); not with --task lift, which starts hanging"),
        task: str = typer.Option("free-fall", "--task", help="free-fall (recover the monolithic free fall) or lift"),
        transcription: Optional[str] = typer.Option(None, "--transcription",
                                                    help="hermite-simpson (default), trapezoidal or bspline"),
        nodes: Optional[int] = typer.Option(None, "--intervals", "--nodes", help="intervals of the grid (default 180; human-lift 20, human-helmet 15, human-step 16; --nodes is an alias)"),
        control_points: Optional[int] = typer.Option(None, "--control-points",
                                                     help="B-spline control points per joint (default about intervals/4 + 3; intervals must be a multiple of control points - 3)"),
        coupling: Optional[str] = typer.Option(None, "--coupling", help="simultaneous (default) or staggered"),
        relaxation: Optional[str] = typer.Option(None, "--relaxation", help="staggered: none, fixed or aitken (default)"),
        exchange: Optional[str] = typer.Option(None, "--exchange", help="staggered: wrench (default, the thesis) or state"),
        omega: Optional[float] = typer.Option(None, "--omega", help="staggered: relaxation factor (default 0.5)"),
        objective: str = typer.Option("effort", "--objective", help="free-fall: effort or track (follow-mocap)"),
        track: Optional[Path] = typer.Option(None, "--track", help="motion to track (.csv, .sto, .mot), or markers (.c3d, .trc: the body's angles by inverse kinematics), for --objective track"),
        track_mode: str = typer.Option("angles", "--track-mode", help="with --track MARKERS: angles (track the inverse kinematics' angles) or markers (track the markers themselves on the body's sites)"),
        starts: Optional[int] = typer.Option(None, "--starts", help="starts on the grid (default 1; more add perturbed starts, the best is kept)"),
        explore: bool = typer.Option(True, "--explore/--no-explore", help="first explore a coarse grid from several starts and refine its best minima (default; simultaneous coupling)"),
        equipment: Optional[str] = typer.Option(None, "--equipment", help="human-lift: none (default) or backpack; human-helmet: none, helmet (default) or helmet-device; human-step: none (default) or backpack; or a scenario YAML whose equipment goes on the body"),
        mass: Optional[float] = typer.Option(None, "--mass", help="human tasks: body mass in kg (default 75)"),
        height: Optional[float] = typer.Option(None, "--height", help="human tasks: stature in m (default 1.78)"),
        body: Optional[str] = typer.Option(None, "--body", help="human-helmet: de-leva (default: the 3D de Leva body, of --mass and --height) or human-urdf (example-robot-data's 36-DOF human.urdf as shipped; the humans extra)"),
        out: Path = typer.Option(Path("out/predict"), "--out", help="output folder"),
    ) -> None:
        """Predict a motion by optimization; write trajectory.csv/.h5/.sto, states.sto, coordinates.mot, summary.json, plots,
        animation.gif (not for the human tasks: `equipoise animate DIR` makes one) and report.html to --out."""
        run_guarded(lambda: run_predict(target, case=case, task=task, transcription=transcription, nodes=nodes,
                                        control_points=control_points, coupling=coupling, relaxation=relaxation,
                                        exchange=exchange, omega=omega, objective=objective, track=track,
                                        starts=starts, explore=explore, out=out, console=console,
                                        track_mode=track_mode, equipment=equipment, mass=mass, height=height,
                                        body=body))

    @app.command("predict-sweep")
    def predict_sweep_cmd(
        masses: Optional[List[float]] = typer.Option(
            None, "--masses", help="equipment masses in kg, one or more: --masses 0.2 0.5 (default 0.2 0.5 1 1.5 2)"),
        stiffnesses: Optional[List[float]] = typer.Option(
            None, "--stiffness", help="spring stiffnesses in N/m, one or more (default 1e2 1e3 1e4)"),
        nodes: int = typer.Option(100, "--intervals", "--nodes", help="Hermite–Simpson intervals (--nodes is an alias)"),
        starts: int = typer.Option(4, "--starts", help="starts of each simultaneous solve"),
        omega: float = typer.Option(0.5, "--omega", help="relaxation factor (fixed) / first factor (Aitken)"),
        out: Path = typer.Option(Path("out/predict-sweep"), "--out", help="output folder"),
    ) -> None:
        """Lift task: simultaneous vs staggered (each exchange and relaxation) over equipment mass and stiffness.

        Lists are space-separated as in `equipoise study` (--masses 0.2 0.5); commas are read the same."""
        def check(values, flag):
            bad = [v for v in values if not (math.isfinite(v) and v > 0)]
            if bad:  # k = 0 has no static equilibrium to start the lift from; a mass must be > 0
                raise UserError(f"{flag}: every value must be finite and > 0, got {', '.join(f'{v:g}' for v in bad)}")
            return values

        run_guarded(lambda: run_sweep(masses=check(masses or [0.2, 0.5, 1.0, 1.5, 2.0], "--masses"),
                                      stiffnesses=check(stiffnesses or [1e2, 1e3, 1e4], "--stiffness"),
                                      nodes=nodes, starts=starts, omega=omega, out=out, console=console))
