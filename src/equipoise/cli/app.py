"""The root ``equipoise`` app: the top-level commands, and every command group registered explicitly.

Command groups live in their own modules (``study_cmd``, ``cosim_cmd``, ``predict_cmd``);
none of them imports this module, and each is added here by name.
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import List, Optional

import typer
from rich.console import Console
from rich.table import Table

from equipoise.cli.common import UserError, resolve, run_guarded
from equipoise.cli.cosim_cmd import study_cosim_cmd, study_stability_cmd
from equipoise.cli.fmi_cmd import register as register_fmi
from equipoise.cli.design_cmd import register as register_design
from equipoise.cli.export_cmd import register as register_export
from equipoise.cli.human_cmd import register as register_humans
from equipoise.cli.ik_cmd import register as register_ik
from equipoise.cli.predict_cmd import register as register_predict
from equipoise.cli.human_task_cmd import register as register_compare
from equipoise.cli.study_cmd import MultiValueGroup, study_app
from equipoise.cli.sweep_cmd import register as register_sweep

# MultiValueGroup: every multiple-valued option takes a space-separated list, as the study commands do
app = typer.Typer(cls=MultiValueGroup, add_completion=False, no_args_is_help=True,
                  help="equipoise: bodies carrying equipment — monolithic reference, co-simulation, prediction.")
console = Console()


@app.command("cases")
def cases_cmd() -> None:
    """List the built-in cases."""
    from equipoise.cases import CASES, INITIAL_ANGLES
    from equipoise.cases.builtin import DEFAULT_VARIANTS, HUMAN_STAND_VARIANTS

    table = Table(title="built-in cases")
    table.add_column("case")
    table.add_column("description")
    table.add_column("default --case")
    for name, desc in CASES.items():
        table.add_row(name, desc, DEFAULT_VARIANTS[name])
    console.print(table)
    console.print("initial positions (--case): " + ", ".join(f"{k} (θ1 = {v:+.4f} rad)" for k, v in INITIAL_ANGLES.items()))
    console.print("human-stand --case: " + ", ".join(HUMAN_STAND_VARIANTS))


@app.command("simulate")
def simulate_cmd(
    target: str = typer.Argument(..., metavar="CASE_OR_YAML", help="a built-in case name or a scenario YAML file"),
    case: Optional[str] = typer.Option(None, "--case", help="initial position: vertical, intermediate or horizontal (default: the case's own, see `equipoise cases`)"),
    t_end: Optional[float] = typer.Option(None, "--t-end", help="horizon in s (default: the case's, 3 s)"),
    dt: Optional[float] = typer.Option(None, "--dt", help="output interval (reference) or step (fixed-step) in s; default 0.001"),
    method: str = typer.Option("reference", "--method",
                               help="reference (adaptive CVODES), rk4, rk3, heun, euler, or cosim (co-simulation)"),
    out: Path = typer.Option(Path("out/simulate"), "--out", help="output folder"),
    animation: bool = typer.Option(True, "--animation/--no-animation", help="write animation.gif and view3d.html"),
    scheme: str = typer.Option("implicit", "--scheme", help="cosim: zoh, extrapolate, iterate or implicit, or a label "
                               "such as zoh-gauss-seidel, extrapolate1, implicit2-c0"),
    degree: Optional[int] = typer.Option(None, "--degree", help="cosim: degree of the exchanged-signal polynomials"),
    ordering: Optional[str] = typer.Option(None, "--ordering", help="cosim (zoh, extrapolate): jacobi or gauss-seidel"),
    substeps: int = typer.Option(1, "--substeps", min=1, help="cosim: equipment internal steps per macro step"),
    equipment_dt: Optional[float] = typer.Option(None, "--equipment-dt", help="cosim (multirate): the equipment's "
                                                 "own step in s, ceil(H / it) RK4 sub-steps per macro step H "
                                                 "(with ecco: of --dt-max, which it then needs); instead of "
                                                 "--substeps"),
    step_control: str = typer.Option("fixed", "--step-control", help="cosim: fixed (--dt is the macro step) or "
                                     "ecco (the macro step sized by the couplings' energy residual; --dt is the "
                                     "first step; constant torques only)"),
    energy_rtol: Optional[float] = typer.Option(None, "--energy-rtol", help="ecco: energy residual per step "
                                                "relative to the couplings' peak power × the step (default 1e-3)"),
    energy_atol: Optional[float] = typer.Option(None, "--energy-atol", help="ecco: absolute energy residual per "
                                                "step in J (default 1e-9)"),
    dt_min: Optional[float] = typer.Option(None, "--dt-min", help="ecco: smallest macro step in s (default --dt/100)"),
    dt_max: Optional[float] = typer.Option(None, "--dt-max", help="ecco: largest macro step in s (default --dt*100)"),
    output_dt: Optional[float] = typer.Option(None, "--output-dt", help="ecco: write trajectory.csv on this fixed "
                                              "grid (cubic Hermite in the states; default: at the macro steps)"),
    tau_from: Optional[Path] = typer.Option(None, "--tau-from", metavar="FILE_OR_DIR",
                                            help="joint torques over time: a CSV/.sto with a time column and tau_<joint> "
                                            "(or <joint>) columns, or a run folder such as a prediction's (out/lift); "
                                            "interpolated as the prediction's transcription does, else "
                                            "by a cubic spline"),
    track: Optional[Path] = typer.Option(None, "--track", metavar="FILE_OR_DIR",
                                         help="PD control tracking this motion (columns <joint>, <joint>_dot); "
                                         "--tau-from is then the feedforward; not with cosim"),
    pd_kp: Optional[str] = typer.Option(None, "--pd-kp", metavar="KP[,KP...]",
                                        help="with --track: proportional gain, one or one per joint (N·m/rad)"),
    pd_kd: Optional[str] = typer.Option(None, "--pd-kd", metavar="KD[,KD...]",
                                        help="with --track: derivative gain, one or one per joint (N·m·s/rad); default 0"),
    rtol: Optional[float] = typer.Option(None, "--rtol", help="reference: CVODES relative tolerance (default 1e-12)"),
    atol: Optional[float] = typer.Option(None, "--atol", help="reference: CVODES absolute tolerance (default 1e-14)"),
) -> None:
    """Simulate a case or scenario; write trajectory.csv/.h5/.sto, states.sto, coordinates.mot, summary.json, plots,
    animation.gif and report.html to --out (cosim: also coupling.csv)."""
    from equipoise.cli.simulate_cmd import torque_input

    def tau():
        return torque_input(tau_from=tau_from, track=track, kp=pd_kp, kd=pd_kd)

    if method == "cosim":
        from equipoise.cli.cosim_cmd import run_cosim_simulate

        def cosim():
            if track is not None or rtol is not None or atol is not None:
                raise UserError("--track, --rtol and --atol are not for --method cosim")
            run_cosim_simulate(resolve(target, case), t_end=t_end, dt=dt, scheme=scheme, degree=degree,
                               ordering=ordering, substeps=substeps, out=out, console=console,
                               animation=animation, tau=tau(), equipment_dt=equipment_dt,
                               step_control=step_control, energy_rtol=energy_rtol, energy_atol=energy_atol,
                               dt_min=dt_min, dt_max=dt_max, output_dt=output_dt)

        return run_guarded(cosim)
    from equipoise.cli.simulate_cmd import run_simulate
    from equipoise.cli.cosim_cmd import reject_cosim_options

    def plain():
        reject_cosim_options(equipment_dt=equipment_dt, step_control=step_control, energy_rtol=energy_rtol,
                             energy_atol=energy_atol, dt_min=dt_min, dt_max=dt_max, output_dt=output_dt)
        run_simulate(resolve(target, case), t_end=t_end, dt=dt, method=method, out=out, console=console,
                     animation=animation, tau=tau(), rtol=rtol, atol=atol)

    run_guarded(plain)


@app.command("demo")
def demo_cmd(out: Path = typer.Option(Path("out/demo"), "--out", help="output folder"),
             animation: bool = typer.Option(True, "--animation/--no-animation", help="write animation.gif and view3d.html")) -> None:
    """The two-link + spring-mass-damper case from all three initial positions (monolithic reference, 3 s);
    prints the paths of the reports."""
    from equipoise.cli.simulate_cmd import run_demo

    run_guarded(lambda: run_demo(out=out, console=console, animation=animation))


@app.command("animate")
def animate_cmd(
    run_dir: Path = typer.Argument(..., metavar="DIR", help="a run folder written by simulate or demo"),
    out: Optional[Path] = typer.Option(None, "--out", help="output file (default: DIR/animation.<format>)"),
    reference: Optional[Path] = typer.Option(None, "--reference", help="another run folder, drawn as a ghost"),
    fps: int = typer.Option(25, "--fps", min=1, help="frames per second"),
    speed: float = typer.Option(1.0, "--speed", help="simulated seconds per second of animation"),
    fmt: str = typer.Option("gif", "--format", help="gif (Pillow) or mp4 (needs ffmpeg)"),
) -> None:
    """Animate a saved run: the mechanism as rods, its equipment as a mass on its spring."""
    from equipoise.cli.animate_cmd import run_animate

    run_guarded(lambda: run_animate(run_dir, out=out, reference=reference, fps=fps, speed=speed, fmt=fmt,
                                    console=console))


@app.command("bench")
def bench_cmd(
    names: Optional[List[str]] = typer.Argument(None, help="benchmarks to run (default: all)"),
    quick: bool = typer.Option(False, "--quick", help="smaller sizes and fewer repeats (a smoke run)"),
    out: Optional[Path] = typer.Option(None, "--out", help="also write DIR/benchmarks.json"),
) -> None:
    """Run performance benchmarks: medians over repeats, peers measured in the same run."""
    from equipoise.cli.bench_cmd import run_bench

    run_guarded(lambda: run_bench(list(names or []), quick=quick, out=out, console=console))


# the command groups, registered explicitly (their heavy imports happen inside the commands)
study_app.command("cosim")(study_cosim_cmd)
study_app.command("stability")(study_stability_cmd)
app.add_typer(study_app, name="study")
register_predict(app, console)
register_compare(app, console)
register_humans(app, console)
register_ik(app, console)
register_sweep(app, console)
register_fmi(app, console)
register_design(app, console)
register_export(app, console)


def main() -> None:  # console-script entry point
    try:
        app()
    except UserError as exc:  # pragma: no cover - typer normally handles via run_guarded
        console.print(f"[red]error:[/red] {exc}")
        sys.exit(2)
