"""``equipoise simulate --method cosim``, ``equipoise study cosim`` and ``equipoise study stability``.

:mod:`equipoise.cli.app` registers the two study commands on ``study_app``; heavy imports happen
inside the commands.
"""

from __future__ import annotations

import functools

import math
from enum import Enum
from pathlib import Path
from typing import List, Optional

import typer
from rich import box
from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn
from rich.table import Table
from rich.text import Text

from equipoise.cli.common import Target, UserError, preflight, resolve, run_guarded
from equipoise.cli.study_cmd import FLOOR_NOTE, order_cell

console = Console()
progress_console = Console(stderr=True)  # progress never mixes with the results on stdout

FIGURE_QUANTITIES = ("theta1", "theta2", "smd.r", "smd.r_dot", "smd.Fx", "smd.Fy")
DEFAULT_STUDY_SCHEMES = ("zoh", "extrapolate", "implicit")
DEFAULT_STABILITY_SCHEMES = ("zoh", "extrapolate", "iterate", "implicit")


def _scheme_labels() -> list[str]:
    """The scheme labels the CLI lists (iterate's constant relaxation: ``--relaxation`` is not offered)."""
    out = ["zoh", "zoh-jacobi", "zoh-gauss-seidel", "zoh-gs"]
    for p in ("", "1", "2", "3"):
        out += [f"extrapolate{p}", f"extrapolate{p}-jacobi", f"extrapolate{p}-gauss-seidel", f"extrapolate{p}-gs"]
    for p in ("", "0", "1", "2", "3"):
        out += [f"iterate{p}", f"iterate{p}-aitken", f"implicit{p}"] + [f"implicit{p}-c{c}" for c in range(4)]
    return out


SchemeName = Enum("SchemeName", {s.replace("-", "_"): s for s in _scheme_labels()}, type=str)
Variant = Enum("Variant", {v: v for v in ("vertical", "intermediate", "horizontal")}, type=str)

_SCHEME_HELP = ("scheme label(s): zoh, zoh-gauss-seidel, extrapolateP, extrapolateP-gauss-seidel, iterateP, "
                "implicitP, implicitP-cC (P: polynomial degree, C: corrections; e.g. extrapolate1, implicit2-c0)")


MAX_SUBSTEPS = 10_000  # equipment steps per macro step: beyond this a run is a mistake, not a study


def _schemes(specs, *, degree=None, ordering=None):
    from equipoise.coupling.labels import parse_scheme

    labels = [str(getattr(s, "value", s)).strip().lower() for s in specs]
    if ordering is not None and labels and all(lab.startswith(("iterate", "implicit")) for lab in labels):
        raise UserError(f"--ordering applies to zoh and extrapolate only; {', '.join(labels)} has no ordering")
    if degree is not None and labels and all(lab.startswith("zoh") for lab in labels):
        raise UserError("--degree does not apply to zoh (a zero-order hold has no polynomial)")
    try:
        return [parse_scheme(str(getattr(s, "value", s)), degree=degree, ordering=ordering) for s in specs]
    except ValueError as exc:
        raise UserError(str(exc)) from None


ECCO_OPTIONS = {"energy_rtol": "--energy-rtol", "energy_atol": "--energy-atol", "dt_min": "--dt-min",
                "dt_max": "--dt-max", "output_dt": "--output-dt"}


def reject_cosim_options(**given) -> None:
    """The co-simulation-only options, refused for the other methods."""
    names = dict(ECCO_OPTIONS, equipment_dt="--equipment-dt")
    used = [names[k] for k, v in given.items() if k in names and v is not None]
    if given.get("step_control", "fixed") != "fixed":
        used.insert(0, "--step-control")
    if used:
        raise UserError(f"{', '.join(used)} {'is' if len(used) == 1 else 'are'} for --method cosim only")


def _step_control(step_control: str, **options):
    """``None`` (fixed steps) or the :class:`~equipoise.coupling.ecco.ECCO` the flags ask for."""
    from equipoise.coupling.ecco import ECCO

    name = str(step_control).strip().lower()
    if name not in ("fixed", "ecco"):
        raise UserError(f"--step-control must be fixed or ecco, got '{step_control}'")
    given = {k: v for k, v in options.items() if v is not None}
    if name == "fixed":
        if given:
            opts = [ECCO_OPTIONS[k] for k in given]
            raise UserError(f"{', '.join(opts)} {'needs' if len(opts) == 1 else 'need'} --step-control ecco")
        return None
    renamed = {"energy_rtol": "rtol", "energy_atol": "atol"}
    try:
        return ECCO(**{renamed.get(k, k): float(v) for k, v in given.items()})
    except ValueError as exc:  # the option's own message, with the flag's name
        msg = str(exc)
        for k, flag in ECCO_OPTIONS.items():
            msg = msg.replace(f"ECCO: {renamed.get(k, k)} ", f"{flag} ")
        raise UserError(msg) from None


def run_cosim_simulate(target: Target, *, t_end, dt, scheme: str, degree, ordering, substeps: int, out: Path,
                       console: Console, animation: bool = True, tau=None, equipment_dt=None,
                       step_control: str = "fixed", energy_rtol=None, energy_atol=None, dt_min=None, dt_max=None,
                       output_dt=None):
    """One co-simulation run: the monolithic run's files plus ``coupling.csv`` (per-step residual, energy; with
    ECCO the macro step too) and, when the energy residual is computed, ``energy_residual.png``."""
    from equipoise.coupling import SubsystemMethod, cosimulate
    from equipoise.report.children import warm_workers
    from equipoise.report.rundir import write_run_files
    from equipoise.results.runfolder import run_folder
    from equipoise.cli.simulate_cmd import DEFAULT_DT

    sch = _schemes([scheme], degree=degree, ordering=ordering)[0]
    _check_substeps(substeps)
    if equipment_dt is not None and substeps != 1:
        raise UserError("give --substeps or --equipment-dt, not both")
    if equipment_dt is not None and not (math.isfinite(equipment_dt) and equipment_dt > 0):
        raise UserError(f"--equipment-dt must be finite and > 0, got {equipment_dt}")
    control = _step_control(step_control, energy_rtol=energy_rtol, energy_atol=energy_atol, dt_min=dt_min,
                            dt_max=dt_max, output_dt=output_dt)
    if equipment_dt is not None and control is not None and dt_max is None:
        raise UserError("--equipment-dt with --step-control ecco needs --dt-max (the sub-steps, "
                        "ceil(dt-max / equipment-dt), are unrolled in the compiled step)")
    preflight(target, out)
    t_end = target.t_end if t_end is None else t_end
    dt = (target.dt or DEFAULT_DT) if dt is None else dt
    if equipment_dt is not None:
        H = control.bounds(dt)[1] if control is not None else dt
        _check_substeps(math.ceil(H / equipment_dt * (1 - 1e-12)))
    method = SubsystemMethod(dt=equipment_dt) if equipment_dt is not None else SubsystemMethod(substeps=substeps)
    # matplotlib imports in the figures' (and the animation's) worker while this process co-simulates
    with warm_workers(system=target.system if animation else None):
        res = cosimulate(target.system, target.x0, t_end=t_end, dt=dt, scheme=sch, equipment=method,
                         tau=target.tau if tau is None else tau, step_control=control)
        traj = res.trajectory
        traj.meta["target"] = target.record()
        # picklable: it runs in the figures' worker (see report.rundir), where matplotlib is
        plots = functools.partial(_energy_residual_png, res.steps, f"{target.label}: {sch.label}")
        with run_folder(out) as tmp:  # the run and its coupling.csv: one unit
            res.steps.to_csv(tmp / "coupling.csv")
            files = write_run_files(traj, tmp, system=target.system, animation=animation,
                                    extra={"coupling_steps_csv": "coupling.csv"}, plots=plots)
    files = {k: out / p.relative_to(tmp) for k, p in files.items()}
    c, e = traj.meta["coupling"], traj.meta["energy"]
    steps = f"H = {dt:g} s" if control is None else \
        f"ECCO, {len(res.steps) - 1} macro steps of {traj.meta['solver']['macro_step']['min']:.3g} to " \
        f"{traj.meta['solver']['macro_step']['max']:.3g} s"
    residual = (f", energy residual max {c['energy_residual']['max_abs_J']:.2e} J per step"
                if "energy_residual" in c else "")
    console.print(f"[green]{target.label}[/green] ({sch.label}, {steps}): {len(traj)} samples, max interface "
                  f"residual {c['interface_residual']['max']:.2e}{residual}, energy balance error "
                  f"{e['max_abs_balance_error_J']:.2e} J; wrote {files['trajectory'].parent}/")
    console.print(f"report: {files['report']}", soft_wrap=True, highlight=False)
    over = traj.meta["solver"].get("over_tolerance")
    if over and over["steps"]:
        console.print(f"[yellow]warning[/yellow]: {over['steps']} macro steps missed the energy tolerance (largest "
                      f"ratio {over['max_ratio']:.3g}, first at t = {over['first_t']:.4g} s): the step reached "
                      "--dt-min, or grew before the residual caught up; tighten --dt-min or loosen --energy-rtol",
                      soft_wrap=True, highlight=False)
    return res


def _energy_residual_png(steps, title: str, where: Path) -> dict:
    """``energy_residual.png`` when the run computed the couplings' energy residual."""
    if "energy_residual" not in steps:
        return {}
    from equipoise.report.cosim_plots import plot_energy_residual
    from equipoise.report.plots import save_figure

    return {"energy_residual_png": save_figure(plot_energy_residual(steps, title=title), where / "energy_residual.png")}


def run_cosim_study(target: str, *, variants, schemes, dts, t_end, degree, ordering, substeps: int, out: Path,
                    plots: bool = True) -> dict:
    """Errors of every scheme at every step against the reference, per initial position; figures."""
    from equipoise.results.runfolder import run_folder
    from equipoise.report.folder import write_folder_report
    import numpy as np

    if not dts or any(not (d > 0 and np.isfinite(d)) for d in dts):
        raise UserError("--dt needs one or more finite steps > 0")
    schs = _schemes(schemes or DEFAULT_STUDY_SCHEMES, degree=degree, ordering=ordering)
    _check_substeps(substeps)
    variants = [getattr(v, "value", v) for v in variants] or [None]
    preflight(None, out)
    for variant in variants:
        preflight(resolve(target, variant))
    with run_folder(out) as tmp:  # one unit: the report embeds only this study's files
        summary = _cosim_study(target, tmp, variants=variants, schs=schs, dts=dts, t_end=t_end, substeps=substeps,
                               plots=plots)
    console.print(f"wrote {out}/ (errors.csv, orders.csv, failures.csv, summary.json{', figures' if plots else ''})",
                  soft_wrap=True, highlight=False)
    console.print(f"report: {out / 'report.html'}", soft_wrap=True, highlight=False)
    return summary


def _cosim_study(target, out: Path, *, variants, schs, dts, t_end, substeps: int, plots: bool) -> dict:
    from equipoise.report.folder import write_folder_report
    from equipoise.results.compare import ORDER_COLUMNS, orders_csv_rows, write_errors_csv
    from equipoise.results.jsonable import write_json
    from equipoise.results.table import write_rows_csv
    from equipoise.studies.cosim import FAILURE_COLUMNS, convergence_study

    summary = {"target": target, "schemes": [s.label for s in schs], "dts": sorted(dts, reverse=True), "runs": {}}
    all_rows = []
    for variant in variants:
        tgt = resolve(target, variant)
        where = out if len(variants) == 1 else out / (variant or "default")
        where.mkdir(parents=True, exist_ok=True)
        T = tgt.t_end if t_end is None else t_end
        with progress_console.status(f"{tgt.label}: {len(schs)} schemes × {len(dts)} steps"):
            st = convergence_study(tgt.system, tgt.x0, t_end=T, schemes=schs, dts=sorted(dts, reverse=True),
                                   substeps=substeps, label=tgt.label)
        quantities = [q for q in ("theta1", "theta2", "smd.r") if any(r["quantity"] == q for r in st.rows)]
        orders = st.order_records(quantities)
        write_errors_csv(st.rows, where / "errors.csv")
        write_rows_csv(orders_csv_rows(orders), where / "orders.csv", ORDER_COLUMNS)
        write_rows_csv(st.failures, where / "failures.csv", FAILURE_COLUMNS)
        all_rows += st.rows
        if plots:
            _study_figures(st, where, tgt.label, quantities, orders)
        summary["runs"][tgt.label] = {"orders": st.orders(quantities), "order_fits": orders,
                                      "error_floor": {q: st.floors.get(q) for q in quantities},
                                      "failures": st.failures,
                                      "wall_per_macro_step_us": {f"{lab} {d:g}": r.trajectory.meta["solver"]
                                                                 ["wall_per_macro_step_us"]
                                                                 for (lab, d), r in st.runs.items()}}
        _print_table(f"{tgt.label}: max |error| against the monolithic reference over {T:g} s", st, quantities,
                     schs, dts, orders)
    if len(variants) > 1:
        write_errors_csv(all_rows, out / "errors_all.csv")
    write_json(out / "summary.json", _finite(summary))
    write_folder_report(out, "co-simulation study: " + ", ".join(s.label for s in schs))
    return summary


def _study_figures(st, where: Path, label: str, quantities, orders) -> None:
    """Overlays in the manner of Figures 5-2, 5-4, 5-6, errors in time, and convergence with fitted orders."""
    from equipoise.report.plots import plot_error_time, plot_error_vs_step, plot_overlay, save_figure

    ref0 = next(iter(st.references.values()))
    names = [q for q in FIGURE_QUANTITIES if q in ref0]
    for d, ref in st.references.items():
        runs = {lab: res.trajectory for (lab, dd), res in st.runs.items() if dd == d}
        if runs:
            save_figure(plot_overlay(runs, names, reference=ref, title=f"{label}, H = {d:g} s"),
                        where / f"comparison_dt{d:g}.png")
            save_figure(plot_error_time(runs, ref, quantities, title=f"{label}, H = {d:g} s: error"),
                        where / f"error_time_dt{d:g}.png")
    rows = [r for r in st.rows if r["quantity"] in quantities]
    if rows:
        save_figure(plot_error_vs_step(rows, quantities, orders=orders, step_label="macro step H [s]",
                                       title=f"{label}: convergence"), where / "convergence.png")


def _finite(obj):
    """JSON-safe: NaN and infinities become None (:func:`~equipoise.results.jsonable.finite_or_none`)."""
    from equipoise.results.jsonable import finite_or_none

    return finite_or_none(obj)


def _compact_table(title: str, **kw) -> Table:
    """A table that fits an 80-column terminal: a rule under the header only, one space between columns."""
    return Table(title=title, box=box.SIMPLE_HEAD, padding=(0, 1), pad_edge=False, **kw)


def _print_table(title, st, quantities, schs, dts, orders) -> None:
    table = _compact_table(title)
    table.add_column("scheme", no_wrap=True)
    table.add_column(Text("H [s]"), justify="right", no_wrap=True)  # Text: "[s]" is not markup
    for q in quantities:
        table.add_column(q, justify="right", no_wrap=True)
    failed = {(f["method"], f["dt"]): f["error"] for f in st.failures}
    for s in schs:
        for d in sorted(dts, reverse=True):
            if (s.label, d) in failed:
                table.add_row(s.label, f"{d:g}", *[failed[(s.label, d)].replace("Coupling", "").replace("Error", "")]
                              * len(quantities))
                continue
            vals = {r["quantity"]: r["max_abs_error"] for r in st.rows if r["method"] == s.label and r["dt"] == d}
            table.add_row(s.label, f"{d:g}", *[f"{vals[q]:.2e}" for q in quantities])
    console.print(table)
    fits = {(o["method"], o["quantity"]): o for o in orders}
    table = _compact_table("fitted order (least-squares slope of log error against log H)")
    table.add_column("scheme", no_wrap=True)
    for q in quantities:
        table.add_column(q, justify="right", no_wrap=True)
    for s in schs:
        if any((s.label, q) in fits for q in quantities):
            table.add_row(s.label, *[order_cell(fits[(s.label, q)]) if (s.label, q) in fits else "–"
                                     for q in quantities])
    console.print(table)
    if any(o["steps_at_floor"] for o in orders):
        console.print(FLOOR_NOTE)


def run_stability_study(*, schemes, mass_ratios, stiffnesses, steps: int, substeps: int, h_min: float,
                        h_max: float, iterations: int, out: Path, plots: bool = True) -> list[dict]:
    """Largest stable macro step per scheme over equipment mass ratio × stiffness; CSV, table, figure."""
    from equipoise.results.runfolder import run_folder
    from equipoise.report.folder import write_folder_report
    from equipoise.studies.cosim import stability_study
    from equipoise.report.cosim_plots import plot_stability
    from equipoise.report.plots import save_figure
    from equipoise.results.jsonable import write_json
    from equipoise.results.table import write_rows_csv

    schs = _schemes(schemes or DEFAULT_STABILITY_SCHEMES)
    _check_substeps(substeps)
    if not (0 < h_min < h_max):
        raise UserError("need 0 < --h-min < --h-max")
    bad = [f"--mass-ratio {r:g}" for r in mass_ratios if not (math.isfinite(r) and r > 0)]
    bad += [f"--k {k:g}" for k in stiffnesses if not (math.isfinite(k) and k > 0)]
    if bad:
        raise UserError(f"mass ratios and stiffnesses must be finite and > 0: {', '.join(bad)}")
    total = len(mass_ratios) * len(stiffnesses) * (len(schs) + 1)
    preflight(None, out)
    with Progress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(),
                  console=progress_console, transient=True) as bar:
        task = bar.add_task("stability limits", total=total)

        def advance(row):
            bar.update(task, advance=1, description=f"mass ratio {row['mass_ratio']:g}, k = {row['k']:g} N/m")

        rows = stability_study(schs, mass_ratios=mass_ratios, stiffnesses=stiffnesses, steps=steps,
                               substeps=substeps, h_min=h_min, h_max=h_max, iterations=iterations, progress=advance)
    with run_folder(out) as tmp:  # one unit: the report embeds only this study's files
        write_rows_csv(rows, tmp / "stability.csv", ("scheme", "mass_ratio", "mass", "k", "H_max"))
        write_json(tmp / "summary.json", {"schemes": [s.label for s in schs], "steps": steps, "substeps": substeps,
                                          "h_min": h_min, "h_max": h_max, "iterations": iterations, "rows": rows})
        if plots:
            save_figure(plot_stability(rows, h_min=h_min, title=f"largest stable macro step ({steps} steps, "
                                                               f"equipment sub-steps {substeps}; x: unstable at "
                                                               f"{h_min:g} s)"), tmp / "stability.png")
        write_folder_report(tmp, "co-simulation stability study")
    _print_stability(rows, mass_ratios, stiffnesses, h_min, h_max)
    console.print(f"wrote {out}/ (stability.csv, summary.json{', stability.png' if plots else ''})",
                  soft_wrap=True, highlight=False)
    console.print(f"report: {out / 'report.html'}", soft_wrap=True, highlight=False)
    return rows


def _check_substeps(substeps: int) -> None:
    if not 1 <= substeps <= MAX_SUBSTEPS:
        raise UserError(f"--substeps must be between 1 and {MAX_SUBSTEPS:,}, got {substeps:,}")


def _print_stability(rows, mass_ratios, stiffnesses, h_min: float, h_max: float) -> None:
    """Each result once: one table per stiffness, schemes down, equipment/link-2 mass ratios across."""
    labels = list(dict.fromkeys(r["scheme"] for r in rows))
    H = {(r["scheme"], r["mass_ratio"], r["k"]): r["H_max"] for r in rows}
    console.print(f"largest stable macro step H [s] (0: unstable at {h_min:g} s; {h_max:g}: the cap)", markup=False,
                  highlight=False)
    for k in stiffnesses:
        table = _compact_table(f"k = {k:g} N/m")
        table.add_column("scheme \\ mass ratio", no_wrap=True)
        for ratio in mass_ratios:
            table.add_column(f"{ratio:g}", justify="right", no_wrap=True)
        for lab in labels:
            table.add_row(lab, *[f"{H[(lab, ratio, k)]:.2g}" for ratio in mass_ratios])
        console.print(table)


def study_cosim_cmd(
    target: str = typer.Argument(..., metavar="CASE_OR_YAML", help="a built-in case or scenario with equipment"),
    case: Optional[List[Variant]] = typer.Option(None, "--case", help="initial position(s), one or more (default: the case's own, see `equipoise cases`)"),
    scheme: Optional[List[SchemeName]] = typer.Option(None, "--scheme", show_choices=False,
                                                      help=_SCHEME_HELP + "; default zoh extrapolate implicit"),
    dt: Optional[List[float]] = typer.Option(None, "--dt", help="macro step(s) in s; default 0.01 0.001 0.0001"),
    t_end: Optional[float] = typer.Option(None, "--t-end", help="horizon in s (default: the case's, 3 s)"),
    degree: Optional[int] = typer.Option(None, "--degree", help="polynomial degree where a label gives none"),
    ordering: Optional[str] = typer.Option(None, "--ordering", help="jacobi or gauss-seidel where a label gives none"),
    substeps: int = typer.Option(1, "--substeps", min=1, help="equipment internal steps per macro step"),
    out: Path = typer.Option(Path("out/study-cosim"), "--out", help="output folder"),
    plots: bool = typer.Option(True, "--plots/--no-plots", help="write the comparison and convergence figures"),
) -> None:
    """Co-simulation against the monolithic reference: errors.csv, Figures 5-2/5-4/5-6-style overlays,
    errors in time and convergence with fitted orders."""
    run_guarded(lambda: run_cosim_study(target, variants=case or [], schemes=scheme, dts=dt or [0.01, 0.001, 0.0001],
                                        t_end=t_end, degree=degree, ordering=ordering, substeps=substeps, out=out,
                                        plots=plots))


def study_stability_cmd(
    scheme: Optional[List[SchemeName]] = typer.Option(None, "--scheme", show_choices=False,
                                                      help=_SCHEME_HELP + "; default zoh extrapolate iterate implicit"),
    mass_ratio: Optional[List[float]] = typer.Option(
        None, "--mass-ratio", help="equipment / link-2 mass; default 0.01 0.1 0.25 1 10 (0.25: the thesis)"),
    k: Optional[List[float]] = typer.Option(None, "--k", help="spring stiffness in N/m; default 1e2 1e3 1e4 1e5"),
    steps: int = typer.Option(400, "--steps", min=1, help="macro steps a stable run must survive"),
    substeps: int = typer.Option(1, "--substeps", min=1, help="equipment internal steps per macro step"),
    h_min: float = typer.Option(1e-5, "--h-min", help="smallest macro step tried, s"),
    h_max: float = typer.Option(0.05, "--h-max", help="largest macro step tried, s"),
    iterations: int = typer.Option(8, "--iterations", min=1, help="bisection iterations (in log H)"),
    out: Path = typer.Option(Path("out/study-stability"), "--out", help="output folder"),
    plots: bool = typer.Option(True, "--plots/--no-plots", help="write stability.png"),
) -> None:
    """Largest stable macro step of each scheme as the equipment's mass and stiffness grow (bisection on H)."""
    run_guarded(lambda: run_stability_study(schemes=scheme, mass_ratios=mass_ratio or [0.01, 0.1, 0.25, 1.0, 10.0],
                                            stiffnesses=k or [1e2, 1e3, 1e4, 1e5], steps=steps, substeps=substeps,
                                            h_min=h_min, h_max=h_max, iterations=iterations, out=out, plots=plots))
