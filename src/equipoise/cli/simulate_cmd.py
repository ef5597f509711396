"""``equipoise simulate`` and ``equipoise demo``."""

from __future__ import annotations

from pathlib import Path

from rich.console import Console
from rich.progress import Progress, SpinnerColumn, TextColumn, TimeElapsedColumn
from rich.table import Table

from ..cases import INITIAL_ANGLES, get_case
from ..results.plots import plot_coordinates, plot_wrenches, save_figure
from ..results.trajectory import Trajectory, write_json
from ..simulate import METHODS, simulate
from .common import Target, UserError

DEFAULT_DT = 1e-3


def write_run(traj: Trajectory, out: Path, *, extra: dict | None = None) -> dict[str, Path]:
    """``trajectory.csv``, ``summary.json`` and PNG plots of one run, written atomically."""
    out.mkdir(parents=True, exist_ok=True)
    files = {"trajectory": traj.to_csv(out / "trajectory.csv")}
    summary = {"status": traj.status, **traj.meta, "final_state": traj.final(), **(extra or {})}
    files["summary"] = write_json(out / "summary.json", summary)
    files["coordinates_png"] = save_figure(plot_coordinates(traj), out / "coordinates.png")
    if any(n.endswith(".Fx") for n in traj.names):
        files["wrenches_png"] = save_figure(plot_wrenches(traj), out / "equipment_loads.png")
    return files


def run_simulate(target: Target, *, t_end, dt, method: str, out: Path, console: Console) -> Trajectory:
    if method not in METHODS:
        raise UserError(f"unknown --method '{method}'; choose one of {', '.join(METHODS)}")
    t_end = target.t_end if t_end is None else t_end
    dt = (target.dt or DEFAULT_DT) if dt is None else dt
    with Progress(SpinnerColumn(), TextColumn("{task.description}"), TimeElapsedColumn(), console=console,
                  transient=True) as prog:
        prog.add_task(f"simulating {target.label} ({method}, {t_end} s)", total=None)
        traj = simulate(target.system, target.x0, t_end=t_end, dt=dt, method=method)
    traj.meta["target"] = {"label": target.label, "case": target.case, "variant": target.variant}
    files = write_run(traj, out)
    e = traj.meta["energy"]
    console.print(f"[green]{target.label}[/green]: {len(traj)} samples, energy balance error "
                  f"{e['max_abs_balance_error_J']:.2e} J; wrote {files['trajectory'].parent}/")
    return traj


def run_demo(*, out: Path, console: Console) -> None:
    table = Table(title="two-link + spring-mass-damper, monolithic reference, 3 s")
    for col in ("case", "θ1(3 s) [rad]", "θ2(3 s) [rad]", "max |r| [m]", "max |F| [N]", "energy error [J]", "wall [s]"):
        table.add_column(col, justify="right")
    for variant in INITIAL_ANGLES:
        c = get_case("two-link-smd", variant)
        traj = simulate(c.system, c.x0, t_end=c.t_end, dt=DEFAULT_DT)
        traj.meta["target"] = {"label": f"two-link-smd ({variant})", "case": "two-link-smd", "variant": variant}
        write_run(traj, out / variant)
        F = (traj["smd.Fx"] ** 2 + traj["smd.Fy"] ** 2) ** 0.5
        table.add_row(variant, f"{traj['theta1'][-1]:+.6f}", f"{traj['theta2'][-1]:+.6f}",
                      f"{abs(traj['smd.r']).max():.3e}", f"{F.max():.4f}",
                      f"{traj.meta['energy']['max_abs_balance_error_J']:.1e}",
                      f"{traj.meta['solver']['wall_time_s']:.3f}")
    console.print(table)
    console.print(f"results: {out}/<case>/trajectory.csv, summary.json, *.png")
