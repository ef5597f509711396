"""``equipoise simulate`` and ``equipoise demo``."""

from __future__ import annotations

from pathlib import Path

from rich import box
from rich.console import Console
from rich.progress import Progress, SpinnerColumn, TextColumn, TimeElapsedColumn
from rich.table import Table
from rich.text import Text as RichText

from equipoise.cases import INITIAL_ANGLES
from equipoise.report.children import warm_workers
from equipoise.report.html import Image, Links, Section, Table as ReportTable, Text, write_report
from equipoise.report.rundir import write_run, write_run_files
from equipoise.results.runfolder import run_folder
from equipoise.results.trajectory import Trajectory
from equipoise.simulation.run import METHODS, simulate
from equipoise.system.signals import PDController
from equipoise.cli.common import Target, UserError, preflight, resolve

DEFAULT_DT = 1e-3

__all__ = ["DEFAULT_DT", "run_demo", "run_simulate", "write_run"]


def _gains(text: str | None, flag: str):
    if text is None:
        return None
    try:
        vals = [float(x) for x in text.replace(",", " ").split()]
    except ValueError:
        vals = []
    if not vals:
        raise UserError(f"{flag} takes one gain or one per joint, comma-separated (e.g. 400,200), got '{text}'")
    return vals[0] if len(vals) == 1 else vals


def torque_input(*, tau_from: Path | None, track: Path | None, kp: str | None, kd: str | None):
    """``tau=`` for a run from the command line: None, a torque file or folder, or a PD controller."""
    if track is None:
        if kp is not None or kd is not None:
            raise UserError("--pd-kp and --pd-kd need --track FILE (the motion to track)")
        return tau_from
    if kp is None:
        raise UserError("--track needs --pd-kp (and usually --pd-kd)")
    kd_vals = _gains(kd, "--pd-kd")
    return PDController(reference=track, kp=_gains(kp, "--pd-kp"), kd=0.0 if kd_vals is None else kd_vals,
                        feedforward=tau_from)


def run_simulate(target: Target, *, t_end, dt, method: str, out: Path, console: Console,
                 animation: bool = True, tau=None, rtol: float | None = None, atol: float | None = None) -> Trajectory:
    if method not in METHODS:
        raise UserError(f"unknown --method '{method}'; choose one of {', '.join(METHODS)} or cosim")
    preflight(target, out)
    tau = target.tau if tau is None else tau
    if method != "reference" and (rtol is not None or atol is not None):
        raise UserError("--rtol and --atol set the reference's tolerances; a fixed-step method has none")
    tols = {k: v for k, v in (("rtol", rtol), ("atol", atol)) if v is not None}
    t_end = target.t_end if t_end is None else t_end
    dt = (target.dt or DEFAULT_DT) if dt is None else dt
    # matplotlib imports in the figures' (and the animation's) worker while this process simulates
    with warm_workers(system=target.system if animation else None):
        with Progress(SpinnerColumn(), TextColumn("{task.description}"), TimeElapsedColumn(), console=console,
                      transient=True) as prog:
            prog.add_task(f"simulating {target.label} ({method}, {t_end} s)", total=None)
            traj = simulate(target.system, target.x0, t_end=t_end, dt=dt, method=method, tau=tau, **tols)
        traj.meta["target"] = target.record()
        extra, line = None, None
        if target.key_numbers is not None:  # the case's own summary (human-stand: posture and sway)
            key, numbers, line = target.key_numbers(traj, target.system)
            extra = {key: numbers}
        files = write_run(traj, out, system=target.system, animation=animation, extra=extra)
    e = traj.meta["energy"]
    console.print(f"[green]{target.label}[/green]: {len(traj)} samples, energy balance error "
                  f"{e['max_abs_balance_error_J']:.2e} J; wrote {files['trajectory'].parent}/")
    if line:
        console.print(line, highlight=False)
    for w in traj.meta.get("warnings", []):
        console.print(f"[yellow]warning:[/yellow] status {traj.status}: {w}", highlight=False)
    console.print(f"report: {files['report']}", soft_wrap=True, highlight=False)
    return traj


DEMO_COLUMNS = ("case", "θ1(3 s) [rad]", "θ2(3 s) [rad]", "max |r| [m]", "max |F| [N]", "energy error [J]",
                "wall [s]")


def run_demo(*, out: Path, console: Console, animation: bool = True) -> list[Path]:
    """Simulate the three initial positions; write each run's folder and report, and an overview report."""
    table = Table(title="two-link + spring-mass-damper, monolithic reference, 3 s", box=box.SIMPLE_HEAD,
                  padding=(0, 1), pad_edge=False)
    for col in DEMO_COLUMNS:  # units on a line of their own (as Text: "[rad]" is not markup), within 80 columns
        table.add_column(RichText(col.replace(" [", "\n[")), justify="left" if col == "case" else "right",
                         no_wrap=col == "case")
    rows, runs, reports = [], {}, []
    preflight(None, out)
    with warm_workers(), run_folder(out) as tmp:  # the three runs and the overview: one unit
        overview = _demo_runs(tmp, table, rows, runs, reports, console=console, animation=animation)
    console.print(f"results: {out}/<case>/trajectory.csv, trajectory.h5, .sto, .mot, summary.json, *.png, "
                  f"{'animation.gif, ' if animation else ''}report.html")
    paths = [out / p.relative_to(tmp) for p in [overview, *reports]]
    for p in paths:
        console.print(f"report: {p}", soft_wrap=True, highlight=False)
    return paths


def _demo_runs(out: Path, table, rows, runs, reports, *, console: Console, animation: bool) -> Path:
    from equipoise.report.plots import plot_overlay

    for variant in INITIAL_ANGLES:
        target = resolve("two-link-smd", variant)
        traj = simulate(target.system, target.x0, t_end=target.t_end, dt=DEFAULT_DT)
        traj.meta["target"] = target.record()
        files = write_run_files(traj, out / variant, system=target.system, animation=animation)
        reports.append(files["report"])
        runs[variant] = traj
        F = (traj["smd.Fx"] ** 2 + traj["smd.Fy"] ** 2) ** 0.5
        row = [variant, float(traj["theta1"][-1]), float(traj["theta2"][-1]), float(abs(traj["smd.r"]).max()),
               float(F.max()), traj.meta["energy"]["max_abs_balance_error_J"], traj.meta["solver"]["wall_time_s"]]
        rows.append(row)
        table.add_row(variant, f"{row[1]:+.6f}", f"{row[2]:+.6f}", f"{row[3]:.3e}", f"{row[4]:.4f}",
                      f"{row[5]:.1e}", f"{row[6]:.3f}")
    console.print(table)
    overview = write_report(out, "demo: two-link + spring-mass-damper from three initial positions", [
        Section("What was run", [Text(
            "The thesis's two-link arm carrying a spring-mass-damper at the tip of link 2 (Table 3-1), "
            "released from rest at θ1(0) = −π/2 (vertical), −π/4 (intermediate) and 0 (horizontal), "
            "θ2(0) = 0; monolithic reference (CVODES, rtol 1e-12), 3 s, output every 1 ms.")]),
        Section("Key numbers", [ReportTable(DEMO_COLUMNS, rows, "final angles, largest loads, energy balance")]),
        Section("Figures", [Image(plot_overlay(runs, ["theta1", "theta2", "smd.r"],
                                               title="the three initial positions"),
                                  "coordinates of the three runs")]),
        Section("Runs", [Links({f"{v}: report": Path(v) / "report.html" for v in INITIAL_ANGLES},
                               "each run's own report, data files and animation")]),
    ])
    return overview
