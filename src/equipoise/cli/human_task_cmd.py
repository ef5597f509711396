"""``equipoise predict human-lift|human-helmet|human-step`` and ``equipoise compare DIR_A DIR_B``.

``predict human-lift`` builds the box lift (:mod:`equipoise.prediction.human_tasks`)
on a sagittal de Leva body of ``--mass``/``--height`` with ``--equipment``
(``none``, ``backpack`` or a scenario YAML whose equipment items are put on
the body), solves it from a squat and a stoop start, keeps the better and
writes the prediction's run folder with the ground reaction columns
(``ground.Fx``, ``ground.Fy``, ``ground.Mz``, ``ground.cop_x``) and both
strategies in ``summary.json`` (``strategies``).  ``predict human-helmet``
(``--equipment none|helmet|helmet-device``, default ``helmet``) predicts the
90° head turn on the 3D de Leva body (``--body human-urdf``: on example-robot-data's
36-DOF ``human.urdf``) and reports the peak neck torques (``neck_peak_Nm``).
``predict human-step`` (``--equipment none|backpack``, default ``none``) predicts one
periodic walking step at 1.2 m/s on the two-legged sagittal body
(:mod:`equipoise.prediction.walk_task`), with the stance foot's contact forces
(``contact.heel_r.Fx`` .. ``contact.toe_r.Fy``) in the trajectory and the mean
vertical ground reaction against the weight in ``summary.json``.
``compare`` writes the
side-by-side report of two run folders (:mod:`equipoise.report.compare_runs`),
with the two motions in one 3D view (each model rebuilt from its folder's
``summary.json``, as ``animate`` does; ``--no-view3d`` leaves the view out).
"""

from __future__ import annotations

from pathlib import Path

from rich.console import Console

from equipoise.cli.common import EQUIPMENT, UserError, human_task_equipment, preflight


def _task_system(task: str, build, *, equipment: str, mass: float | None, height: float | None, out: Path,
                 body: str | None = None):
    """The task's body with its equipment, checked before any work: ``(system, record, label)``."""
    kw = {k: v for k, v in (("mass", mass), ("height", height), ("body", body)) if v is not None}
    try:
        system = build(equipment=human_task_equipment(task, equipment), **kw)
    except ValueError as exc:
        raise UserError(str(exc)) from None
    preflight(None, out, system=system)
    what = equipment if equipment in EQUIPMENT[task] else "equipment from " + Path(equipment).name
    label = f"{task} ({what}{', ' + body if body else ''})"
    record = {"label": label, "case": None, "variant": None, "human_task": task, "equipment": equipment, **kw}
    return system, record, label


def run_human_task(task: str, *, equipment: str | None, mass: float | None, height: float | None,
                   nodes: int | None, out: Path, console: Console, body: str | None = None) -> dict:
    if task == "human-step":
        return run_human_step(equipment=equipment or "none", mass=mass, height=height, nodes=nodes, out=out,
                              console=console)
    if task == "human-helmet":
        return run_human_helmet(equipment=equipment or "helmet", mass=mass, height=height, nodes=nodes, out=out,
                                console=console, body=body)
    return run_human_lift(equipment=equipment or "none", mass=mass, height=height, nodes=nodes, out=out,
                          console=console)


def run_human_helmet(*, equipment: str, mass: float | None, height: float | None, nodes: int | None,
                     out: Path, console: Console, body: str | None = None) -> dict:
    from equipoise.prediction.collocation import HermiteSimpson
    from equipoise.prediction import human_tasks as H
    from equipoise.prediction.solve import predict
    from equipoise.report.prediction import write_prediction

    if nodes is not None and nodes < 1:
        raise UserError(f"--intervals must be >= 1, got {nodes}")
    if body is not None and body not in H.HELMET_BODIES:
        raise UserError(f"--body: '{body}' is not {' or '.join(H.HELMET_BODIES)}")
    system, record, label = _task_system("human-helmet", H.helmet_system, equipment=equipment, mass=mass,
                                         height=height, out=out, body=body)
    problem = H.head_turn_problem(system)
    what = "human.urdf, 36 DOF, pelvis fixed" if body == "human-urdf" else "3D de Leva body rooted at the pelvis"
    console.print(f"[bold]{label}[/bold]: a 90° head turn in {H.TURN_S} s, {what}")
    with console.status("solving"):
        result = predict(problem, transcription=HermiteSimpson(intervals=nodes or H.HELMET_INTERVALS), explore=None)
    traj = result.trajectory
    neck = {c: float(abs(traj[f"tau_{c}"]).max()) for c in H.NECK[H.body_kind(system)]}
    summary = {"problem": problem.name, **result.summary(), "equipment": equipment, "body": body or "de-leva",
               "neck_peak_Nm": neck}
    files = write_prediction(out, problem, result, target=record, title=label, summary=summary, animation=False)
    console.print(f"objective {result.objective:.6g}, {result.iterations} iterations, {result.wall_time_s:.2f} s; "
                  "peak neck torques " + ", ".join(f"{k} {v:.2f} N·m" for k, v in neck.items()))
    console.print(f"report: {files['report']}", soft_wrap=True, highlight=False)
    return summary


def run_human_step(*, equipment: str, mass: float | None, height: float | None, nodes: int | None,
                   out: Path, console: Console) -> dict:
    import numpy as np

    from equipoise.prediction import walk_task as W
    from equipoise.report.prediction import write_prediction

    if nodes is not None and (nodes < 2 or nodes % 2):
        raise UserError(f"--intervals must be an even number >= 2 (mid-step is a node), got {nodes}")
    system, record, label = _task_system("human-step", W.step_system, equipment=equipment, mass=mass,
                                         height=height, out=out)
    problem = W.step_problem(system)
    console.print(f"[bold]{label}[/bold]: one periodic step at {W.SPEED_M_S} m/s in {W.STEP_S} s "
                  f"({W.SPEED_M_S * W.STEP_S:.2f} m), right foot in stance, two-legged sagittal body")
    with console.status("solving"):
        result = W.predict_step(problem, intervals=nodes or W.STEP_INTERVALS)
    traj = result.trajectory
    Fy = traj["contact.heel_r.Fy"] + traj["contact.toe_r.Fy"]
    weight = float(sum(b.inertial.mass for b in system.model.bodies) * -system.model.gravity[1])
    mean_Fy = float(np.trapezoid(Fy, traj.time) / problem.horizon)
    peaks = {c: float(abs(traj[f"tau_{c}"]).max()) for c in problem.coordinates if c not in W.BASE}
    summary = {"problem": problem.name, **result.summary(), "equipment": equipment, "speed_m_s": W.SPEED_M_S,
               "step_s": W.STEP_S, "step_length_m": W.step_length(problem), "mean_vertical_reaction_N": mean_Fy,
               "weight_N": weight, "peak_torque_Nm": peaks}
    files = write_prediction(out, problem, result, target=record, title=label, summary=summary, animation=False)
    console.print(f"objective {result.objective:.6g}, {result.iterations} iterations, {result.wall_time_s:.2f} s; "
                  f"mean vertical reaction {mean_Fy:.1f} N (weight {weight:.1f} N); peak stance knee "
                  f"{peaks['knee_r']:.1f} N·m")
    console.print(f"report: {files['report']}", soft_wrap=True, highlight=False)
    return summary


def run_human_lift(*, equipment: str, mass: float | None, height: float | None, nodes: int | None,
                   out: Path, console: Console) -> dict:
    from equipoise.prediction.collocation import HermiteSimpson
    from equipoise.prediction import human_tasks as H
    from equipoise.report.prediction import write_prediction

    if nodes is not None and nodes < 1:
        raise UserError(f"--intervals must be >= 1, got {nodes}")
    system, record, label = _task_system("human-lift", H.lift_system, equipment=equipment, mass=mass,
                                         height=height, out=out)
    problem = H.box_lift_problem(system)
    console.print(f"[bold]{label}[/bold]: {H.BOX_KG:g} kg box from {H.BOX_START[1]} m to {H.BOX_END[1]} m "
                  f"in {H.LIFT_S} s, squat and stoop starts")
    with console.status("solving"):
        sols = H.predict_lift(problem, transcription=HermiteSimpson(intervals=nodes or H.LIFT_INTERVALS))
    result = sols.result
    traj = H.with_ground_reaction(system, result.trajectory)
    import dataclasses

    result = dataclasses.replace(result, trajectory=traj)
    strategies = {k: {**v, **({"posture": H.strategy_of(sols.results[k].trajectory)}
                              if v["status"] != "failed" else {})} for k, v in sols.summary()["strategies"].items()}
    summary = {"problem": problem.name, **result.summary(), "equipment": equipment, "strategies": strategies,
               "kept_start": sols.best, "posture": H.strategy_of(traj)}
    files = write_prediction(out, problem, result, target=record, title=label, summary=summary, animation=False)
    for k, v in strategies.items():
        console.print(f"  start {k}: {v['status']}" + (f", objective {v['objective']:.6g}, posture {v['posture']}, "
                                                      f"{v['wall_time_s']:.2f} s" if v["status"] != "failed" else ""))
    console.print(f"kept: {sols.best} start ({summary['posture']}), objective {result.objective:.6g}; "
                  f"peak low-back moment {abs(traj['tau_lumbar']).max():.1f} N·m")
    console.print(f"report: {files['report']}", soft_wrap=True, highlight=False)
    return summary


def register(app, console: Console) -> None:
    """Add ``compare`` to the typer ``app``."""
    import typer

    from equipoise.cli.common import run_guarded

    @app.command("compare")
    def compare_cmd(
        dir_a: Path = typer.Argument(..., metavar="DIR_A", help="the baseline run folder (e.g. without equipment)"),
        dir_b: Path = typer.Argument(..., metavar="DIR_B", help="the run folder to compare (e.g. with equipment)"),
        out: Path = typer.Option(Path("out/compare"), "--out", help="output folder"),
        view3d: bool = typer.Option(True, "--view3d/--no-view3d",
                                    help="overlay the two motions in an interactive 3D view in report.html (the "
                                         "models are rebuilt from each run's summary.json)"),
    ) -> None:
        """Side by side: the two motions in one 3D view, torques, peak/RMS/effort per joint, ground reaction, low
        back, the equipment, and what B costs over A (costs.csv, comparison.json, report/*.png, report.html in
        --out)."""
        def run():
            from equipoise.errors import IncompatibleRunsError, PeerUnavailableError
            from equipoise.report.compare_runs import compare_runs, write_comparison

            for d in (dir_a, dir_b):
                if not d.is_dir():
                    raise UserError(f"{d}: no such run folder")
                target = out.resolve()
                if target == d.resolve() or d.resolve() in target.parents:
                    raise UserError(f"--out {out}: inside the run folder {d}, which the comparison would replace; "
                                    "choose another folder")
            c = compare_runs(dir_a, dir_b)
            if not c.joints:
                raise UserError(f"{dir_a} and {dir_b} share no tau_<joint> columns: nothing to compare")
            systems = None
            if view3d:
                from equipoise.cli.animate_cmd import run_system

                try:
                    systems = tuple(run_system(d, tr)[0] for d, tr in ((dir_a, c.a), (dir_b, c.b)))
                except (UserError, PeerUnavailableError) as exc:  # a body that cannot be rebuilt here
                    raise UserError(f"{exc}; --no-view3d compares the runs without the 3D view") from None
            try:
                write_comparison(c, out, systems=systems)
            except IncompatibleRunsError as exc:  # the two bodies cannot share one view
                raise UserError(f"{exc}; --no-view3d compares the runs without the 3D view") from None
            tot = c.costs()[-1]
            console.print(f"total effort {tot['effort_a']:.6g} ({c.label_a}) -> {tot['effort_b']:.6g} ({c.label_b}): "
                          f"{tot['effort_change_pct']:+.1f} %")
            import math

            for r in c.costs()[:-1]:
                pct = r["effort_change_pct"]
                console.print(f"  {r['joint']:16s} effort " + (f"{pct:+7.1f} %" if math.isfinite(pct) else "    n/a  ")
                              + f"   peak {r['peak_a']:8.2f} -> {r['peak_b']:8.2f} N·m")
            console.print(f"report: {out / 'report.html'}", soft_wrap=True, highlight=False)

        run_guarded(run)
