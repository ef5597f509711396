"""The ``equipoise`` command line (typer + rich).

User errors (a bad file, an unknown case, an invalid option) print a clear
message and exit with status 2, without a traceback.
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import List, Optional

import typer
from rich.console import Console
from rich.table import Table

from .common import UserError, resolve, run_guarded

app = typer.Typer(add_completion=False, no_args_is_help=True,
                  help="equipoise: bodies carrying equipment — monolithic reference, co-simulation, prediction.")
console = Console()


@app.command("cases")
def cases_cmd() -> None:
    """List the built-in cases."""
    from ..cases import CASES, INITIAL_ANGLES

    table = Table(title="built-in cases")
    table.add_column("case")
    table.add_column("description")
    for name, desc in CASES.items():
        table.add_row(name, desc)
    console.print(table)
    console.print("initial positions (--case): " + ", ".join(f"{k} (θ1 = {v:+.4f} rad)" for k, v in INITIAL_ANGLES.items()))


@app.command("simulate")
def simulate_cmd(
    target: str = typer.Argument(..., metavar="CASE_OR_YAML", help="a built-in case name or a scenario YAML file"),
    case: Optional[str] = typer.Option(None, "--case", help="initial position: vertical, intermediate or horizontal"),
    t_end: Optional[float] = typer.Option(None, "--t-end", help="horizon [s] (default: the case's, 3 s)"),
    dt: Optional[float] = typer.Option(None, "--dt", help="output interval (reference) or step (fixed-step) [s]; default 0.001"),
    method: str = typer.Option("reference", "--method",
                               help="reference (adaptive CVODES), rk4, rk3, heun, euler, or cosim (co-simulation)"),
    out: Path = typer.Option(Path("out/simulate"), "--out", help="output folder"),
    scheme: str = typer.Option("implicit", "--scheme", help="cosim: zoh, extrapolate, iterate or implicit "
                               "(labels such as zoh-gauss-seidel, extrapolate1, implicit2-c0 also work)"),
    degree: Optional[int] = typer.Option(None, "--degree", help="cosim: degree of the exchanged-signal polynomials"),
    ordering: Optional[str] = typer.Option(None, "--ordering", help="cosim (zoh, extrapolate): jacobi or gauss-seidel"),
    substeps: int = typer.Option(1, "--substeps", help="cosim: equipment internal steps per macro step"),
) -> None:
    """Simulate a case or scenario; write trajectory.csv, summary.json and plots to --out."""
    if method == "cosim":
        from .cosim_cmd import run_cosim_simulate

        return run_guarded(lambda: run_cosim_simulate(resolve(target, case), t_end=t_end, dt=dt, scheme=scheme,
                                                      degree=degree, ordering=ordering, substeps=substeps, out=out,
                                                      console=console))
    from .simulate_cmd import run_simulate

    run_guarded(lambda: run_simulate(resolve(target, case), t_end=t_end, dt=dt, method=method, out=out,
                                     console=console))


@app.command("demo")
def demo_cmd(out: Path = typer.Option(Path("out/demo"), "--out", help="output folder")) -> None:
    """The two-link + spring-mass-damper case from all three initial positions (monolithic reference, 3 s)."""
    from .simulate_cmd import run_demo

    run_guarded(lambda: run_demo(out=out, console=console))


study_app = typer.Typer(no_args_is_help=True, help="Studies: co-simulation convergence and stability.")
app.add_typer(study_app, name="study")


@study_app.command("cosim")
def study_cosim_cmd(
    target: str = typer.Argument("two-link-smd", metavar="CASE", help="a built-in case with equipment"),
    values: Optional[List[str]] = typer.Argument(None, metavar="[VALUES]...", show_default=False,
                                                 help="further values of --case/--scheme/--dt, by kind, so that "
                                                      "'--dt 0.01 0.001 0.0001' works"),
    case: Optional[List[str]] = typer.Option(None, "--case", help="initial position(s): vertical, intermediate, horizontal"),
    scheme: Optional[List[str]] = typer.Option(None, "--scheme", help="scheme(s); default zoh extrapolate implicit"),
    dt: Optional[List[float]] = typer.Option(None, "--dt", help="macro step(s) [s]; default 0.01 0.001 0.0001"),
    t_end: Optional[float] = typer.Option(None, "--t-end", help="horizon [s] (default: the case's, 3 s)"),
    degree: Optional[int] = typer.Option(None, "--degree", help="default polynomial degree of the schemes"),
    ordering: Optional[str] = typer.Option(None, "--ordering", help="default ordering: jacobi or gauss-seidel"),
    substeps: int = typer.Option(1, "--substeps", help="equipment internal steps per macro step"),
    out: Path = typer.Option(Path("out/study-cosim"), "--out", help="output folder"),
) -> None:
    """Co-simulation against the monolithic reference: DIR/errors.csv, comparison and convergence plots."""
    from .cosim_cmd import _split_values, run_cosim_study

    cases, schemes, dts = _split_values(values, case, scheme, dt)
    run_guarded(lambda: run_cosim_study(target, variants=cases, schemes=schemes, dts=dts or [0.01, 0.001, 0.0001],
                                        t_end=t_end, degree=degree, ordering=ordering, substeps=substeps, out=out,
                                        console=console))


@study_app.command("stability")
def study_stability_cmd(
    scheme: Optional[List[str]] = typer.Option(None, "--scheme", help="scheme(s); default zoh extrapolate iterate implicit"),
    mass_ratio: Optional[List[float]] = typer.Option(None, "--mass-ratio",
                                                     help="equipment / link-2 mass; default 0.01 0.1 0.3 1 10"),
    k: Optional[List[float]] = typer.Option(None, "--k", help="spring stiffness [N/m]; default 1e2 1e3 1e4 1e5"),
    steps: int = typer.Option(400, "--steps", help="macro steps a stable run must survive"),
    substeps: int = typer.Option(1, "--substeps", help="equipment internal steps per macro step"),
    h_min: float = typer.Option(1e-5, "--h-min", help="smallest macro step tried [s]"),
    h_max: float = typer.Option(0.05, "--h-max", help="largest macro step tried [s]"),
    iterations: int = typer.Option(8, "--iterations", help="bisection iterations (in log H)"),
    out: Path = typer.Option(Path("out/study-stability"), "--out", help="output folder"),
) -> None:
    """Largest stable macro step of each scheme as the equipment's mass and stiffness grow (bisection on H)."""
    from .cosim_cmd import run_stability_study

    run_guarded(lambda: run_stability_study(schemes=scheme, mass_ratios=mass_ratio or [0.01, 0.1, 0.3, 1.0, 10.0],
                                            stiffnesses=k or [1e2, 1e3, 1e4, 1e5], steps=steps, substeps=substeps,
                                            h_min=h_min, h_max=h_max, iterations=iterations, out=out,
                                            console=console))


def main() -> None:  # console-script entry point
    try:
        app()
    except UserError as exc:  # pragma: no cover - typer normally handles via run_guarded
        console.print(f"[red]error:[/red] {exc}")
        sys.exit(2)
