"""``equipoise study ...``: studies against the monolithic reference.

A typer sub-app (``study_app``), registered in :mod:`equipoise.cli.app` as
``study``.  Commands: ``secondary`` (§3.4) and ``primary`` (§3.5) here; ``cosim``
and ``stability`` from :mod:`equipoise.cli.cosim_cmd`, registered in
:mod:`equipoise.cli.app`.

Options that take several values (``multiple=True``: ``List[...]`` in typer)
accept them by repeating the flag, ``--dt 0.01 --dt 0.001``, listed after one
flag, ``--dt 0.01 0.001`` (the documented form), or comma-separated,
``--dt 0.01,0.001``: :class:`MultiValueGroup` rewrites the other forms into
the first before parsing.  A listed value must be a number for a numeric
option, or one of the choices for a choice option, so a positional argument
after the list is not swallowed.  The root ``equipoise`` app uses the same
group, so ``predict-sweep --masses 0.2 0.5`` reads like ``study --dt``.
"""

from __future__ import annotations

import typing
from enum import Enum
from pathlib import Path
from typing import List, Optional

import typer
from rich import box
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


def _split_commas(test, tok: str) -> list[str]:
    """``"0.2,0.5"`` as ``["0.2", "0.5"]`` when every part is a value of the option, else ``[tok]``."""
    if test is None or "," not in tok:
        return [tok]
    parts = [p.strip() for p in tok.split(",") if p.strip()]
    return parts if parts and all(test(p) for p in parts) else [tok]


def expand_multi_values(command, args: list[str]) -> list[str]:
    """Rewrite ``--opt a b`` and ``--opt a,b`` as ``--opt a --opt b`` for ``command``'s multiple-valued options."""
    multi = {o: _value_test(p) for p in getattr(command, "params", ()) if getattr(p, "multiple", False)
             for o in getattr(p, "opts", ())}
    out: list[str] = []
    opt, need_value = None, False
    for k, tok in enumerate(args):
        if tok == "--":
            return out + args[k:]
        if need_value:
            vals = _split_commas(multi[opt], tok)
            out.append(vals[0])
            for v in vals[1:]:
                out += [opt, v]
            need_value = False
            continue
        if opt is not None and multi[opt] is not None and not tok.startswith("--"):
            vals = _split_commas(multi[opt], tok)
            if all(multi[opt](v) for v in vals):
                for v in vals:
                    out += [opt, v]
                continue
        opt = None
        name, eq, value = tok.partition("=")
        if name in multi:
            opt, need_value = name, not eq
            if eq:
                vals = _split_commas(multi[name], value)
                out += [tok] if len(vals) == 1 else [t for v in vals for t in (name, v)]
                continue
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


def order_cell(record: dict) -> str:
    """A fitted order for a table: ``–`` when none, ``*`` when steps at the reference's floor were left out."""
    p = record["fitted_order"]
    if p is None:
        return "–*" if record["steps_at_floor"] else "–"
    return f"{p:.2f}*" if record["steps_at_floor"] else f"{p:.2f}"


FLOOR_NOTE = ("* fitted without the steps whose error is at the reference's own error floor "
              "(the difference from a reference at 10× its tolerances)")


def _print_result(res, files, report: Path) -> None:
    """One table per solver: max |error| per quantity (rows) and step (columns), and the fitted order."""
    floored = False
    for s in res.meta["solvers"]:
        table = Table(title=f"{res.label}: driven {res.kind}, {s}: max |error|", box=box.SIMPLE_HEAD,
                      padding=(0, 1), pad_edge=False)
        table.add_column("quantity", no_wrap=True)
        for dt in res.meta["dts"]:
            table.add_column(f"dt {dt:g} s", justify="right", no_wrap=True)
        table.add_column("order", justify="right", no_wrap=True)
        for q in res.quantities:
            rec = res.order_record(s, q)
            floored = floored or bool(rec["steps_at_floor"])
            table.add_row(q, *(f"{res.error(dt, s, q)['max_abs_error']:.3e}" for dt in res.meta["dts"]),
                          order_cell(rec))
        console.print(table)
    if floored:
        console.print(FLOOR_NOTE)
    what = "orders.csv, summary.json and figures" if "convergence" in files else "orders.csv and summary.json"
    console.print(f"wrote {files['errors']}, {what} to {files['errors'].parent}/", soft_wrap=True, highlight=False)
    console.print(f"report: {report}", soft_wrap=True, highlight=False)


def _run(kind: str, target: str, case, dt, solver, t_end, rtol, out: Path, plots: bool) -> None:
    from equipoise.report.folder import write_folder_report
    from equipoise.results.runfolder import run_folder
    from equipoise.studies import DEFAULT_DTS, PRIMARY_SOLVERS, study_primary, study_secondary, write_study
    from equipoise.studies.driven import REFERENCE_RTOL
    from equipoise.cli.common import preflight, resolve

    tgt = resolve(target, case)
    preflight(tgt, out)
    rtol = REFERENCE_RTOL if rtol is None else rtol
    kw = dict(t_end=tgt.t_end if t_end is None else t_end, dts=dt or DEFAULT_DTS, rtol=rtol, atol=rtol / 100,
              label=tgt.label)
    if kind == "secondary":
        res = study_secondary(tgt.system, tgt.x0, solvers=[s.value for s in solver] or None, **kw)
    else:
        res = study_primary(tgt.system, tgt.x0, solvers=[s.value for s in solver] or PRIMARY_SOLVERS, **kw)
    with run_folder(out) as tmp:  # one unit: the report embeds only this study's files
        files = write_study(res, tmp, plots=plots)
        write_folder_report(tmp, f"{res.label}: driven {res.kind} study")
    _print_result(res, {k: out / p.relative_to(tmp) for k, p in files.items()}, out / "report.html")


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
