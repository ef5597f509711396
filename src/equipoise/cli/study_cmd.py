"""``equipoise study ...``: studies against the monolithic reference.

A typer sub-app (``study_app``), registered in :mod:`equipoise.cli.app` as
``study``.  Commands: ``secondary`` (§3.4) and ``primary`` (§3.5) here; ``cosim``
and ``stability`` from :mod:`equipoise.cli.cosim_cmd`, registered in
:mod:`equipoise.cli.app`.

Options that take several values (``multiple=True``: ``List[...]`` in typer)
accept them either by repeating the flag, ``--dt 0.01 --dt 0.001``, or listed
after one flag, ``--dt 0.01 0.001``: :class:`MultiValueGroup` rewrites the
second form into the first before parsing.  A listed value must be a number
for a numeric option, or one of the choices for a choice option, so a
positional argument after the list is not swallowed.
"""

from __future__ import annotations

import typing
from enum import Enum
from pathlib import Path
from typing import List, Optional

import typer
from rich.console import Console
from rich.table import Table
from typer.core import TyperGroup

from equipoise.cli.common import run_guarded


def _value_test(param):
    """A test ``str -> bool`` for one more listed value of a multiple option, or ``None`` (repeat the flag).

    Choices and numbers only; read from typer's type descriptor (typer ≥ 0.2x)
    or click's ``param.type``, whichever the installed typer provides.
    """
    td = getattr(param, "type_descriptor", None)
    choices = getattr(td, "choices", None) if td is not None else getattr(getattr(param, "type", None), "choices", None)
    if choices:
        names = {str(getattr(c, "value", c)) for c in choices}
        return lambda tok: tok in names
    if td is not None:
        item = (typing.get_args(td.annotation) or (td.annotation,))[0]
        numeric = item in (float, int)
    else:
        numeric = getattr(getattr(param, "type", None), "name", "") in ("float", "integer")
    if not numeric:
        return None

    def is_number(tok: str) -> bool:
        try:
            float(tok)
        except ValueError:
            return False
        return True

    return is_number


def expand_multi_values(command, args: list[str]) -> list[str]:
    """Rewrite ``--opt a b`` as ``--opt a --opt b`` for ``command``'s multiple-valued options."""
    multi = {o: _value_test(p) for p in getattr(command, "params", ()) if getattr(p, "multiple", False)
             for o in getattr(p, "opts", ())}
    out: list[str] = []
    opt, need_value = None, False
    for k, tok in enumerate(args):
        if tok == "--":
            return out + args[k:]
        if need_value:
            out.append(tok)
            need_value = False
            continue
        if opt is not None and multi[opt] is not None and not tok.startswith("--") and multi[opt](tok):
            out += [opt, tok]
            continue
        opt = None
        name = tok.split("=", 1)[0]
        if name in multi:
            opt, need_value = name, "=" not in tok
        out.append(tok)
    return out


class MultiValueGroup(TyperGroup):
    """A typer group whose commands' multiple-valued options also take a list after one flag."""

    def resolve_command(self, ctx, args):
        name, cmd, rest = super().resolve_command(ctx, args)
        return name, cmd, (expand_multi_values(cmd, rest) if cmd is not None else rest)


study_app = typer.Typer(cls=MultiValueGroup, no_args_is_help=True, add_completion=False,
                        help="Studies against the monolithic reference: driven solves (the thesis's §3.4, §3.5), co-simulation errors and stability limits.")
console = Console()


class SecondarySolver(str, Enum):
    frozen = "frozen"
    integrated = "integrated"


class PrimarySolver(str, Enum):
    euler = "euler"
    heun = "heun"
    rk3 = "rk3"
    rk4 = "rk4"


_DT_HELP = ("steps in seconds, one or more: --dt 0.01 0.001 or --dt 0.01 --dt 0.001 "
            "(default 0.01 0.001 0.0001)")
_TARGET = typer.Argument(..., metavar="CASE_OR_YAML", help="a built-in case name or a scenario YAML file")
_CASE = typer.Option(None, "--case", help="initial position: vertical, intermediate or horizontal (default: the case's own, see `equipoise cases`)")
_T_END = typer.Option(None, "--t-end", help="horizon in seconds (default: the case's, 3 s)")
_RTOL = typer.Option(None, "--rtol", help="reference (CVODES) relative tolerance (default 1e-14; atol = rtol/100)")
_PLOTS = typer.Option(True, "--plots/--no-plots", help="write the overlay and convergence figures")


def _print_result(res, files) -> None:
    """One table per solver: max |error| per quantity (rows) and step (columns), and the fitted order."""
    from equipoise.report.folder import write_folder_report
    for s in res.meta["solvers"]:
        table = Table(title=f"{res.label}: driven {res.kind}, {s}: max |error| against the reference")
        table.add_column("quantity", no_wrap=True)
        for dt in res.meta["dts"]:
            table.add_column(f"dt = {dt:g} s", justify="right", no_wrap=True)
        table.add_column("order", justify="right", no_wrap=True)
        for q in res.quantities:
            p = res.order(s, q)
            table.add_row(q, *(f"{res.error(dt, s, q)['max_abs_error']:.3e}" for dt in res.meta["dts"]),
                          "–" if p is None else f"{p:.2f}")
        console.print(table)
    what = "orders.csv, summary.json and figures" if "convergence" in files else "orders.csv and summary.json"
    report = write_folder_report(files["errors"].parent, f"{res.label}: driven {res.kind} study")
    console.print(f"wrote {files['errors']}, {what} to {files['errors'].parent}/")
    console.print(f"report: {report}")


def _run(kind: str, target: str, case, dt, solver, t_end, rtol, out: Path, plots: bool) -> None:
    from equipoise.studies import DEFAULT_DTS, PRIMARY_SOLVERS, study_primary, study_secondary, write_study
    from equipoise.studies.driven import REFERENCE_RTOL
    from equipoise.cli.common import resolve

    tgt = resolve(target, case)
    rtol = REFERENCE_RTOL if rtol is None else rtol
    kw = dict(t_end=tgt.t_end if t_end is None else t_end, dts=dt or DEFAULT_DTS, rtol=rtol, atol=rtol / 100,
              label=tgt.label)
    if kind == "secondary":
        res = study_secondary(tgt.system, tgt.x0, solvers=[s.value for s in solver] or None, **kw)
    else:
        res = study_primary(tgt.system, tgt.x0, solvers=[s.value for s in solver] or PRIMARY_SOLVERS, **kw)
    _print_result(res, write_study(res, out, plots=plots))


@study_app.command("secondary")
def secondary_cmd(
    target: str = _TARGET,
    case: Optional[str] = _CASE,
    dt: Optional[List[float]] = typer.Option(None, "--dt", help=_DT_HELP),
    solver: Optional[List[SecondarySolver]] = typer.Option(
        None, "--solver", help="frozen (the thesis's closed form, spring-mass-dampers only) and/or integrated (RK4); "
             "default both, or integrated alone when other equipment is attached"),
    t_end: Optional[float] = _T_END,
    rtol: Optional[float] = _RTOL,
    out: Path = typer.Option(Path("out/study-secondary"), "--out", help="output folder"),
    plots: bool = _PLOTS,
) -> None:
    """§3.4: the equipment driven by the reference's primary motion; errors.csv, orders.csv and figures."""
    run_guarded(lambda: _run("secondary", target, case, dt, solver or [], t_end, rtol, out, plots))


@study_app.command("primary")
def primary_cmd(
    target: str = _TARGET,
    case: Optional[str] = _CASE,
    dt: Optional[List[float]] = typer.Option(None, "--dt", help=_DT_HELP),
    solver: Optional[List[PrimarySolver]] = typer.Option(
        None, "--solver", help="Runge–Kutta method(s): euler, heun, rk3, rk4; default all"),
    t_end: Optional[float] = _T_END,
    rtol: Optional[float] = _RTOL,
    out: Path = typer.Option(Path("out/study-primary"), "--out", help="output folder"),
    plots: bool = _PLOTS,
) -> None:
    """§3.5: the body driven by the reference's equipment motion; errors.csv, orders.csv and figures."""
    run_guarded(lambda: _run("primary", target, case, dt, solver or [], t_end, rtol, out, plots))
