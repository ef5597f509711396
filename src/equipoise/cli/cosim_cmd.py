"""``equipoise simulate --method cosim``, ``equipoise study cosim`` and ``equipoise study stability``."""

from __future__ import annotations

import csv
import io
from pathlib import Path

import numpy as np
from rich.console import Console
from rich.table import Table

from ..cases import INITIAL_ANGLES, get_case
from ..coupling import CouplingError, SubsystemMethod, cosimulate
from ..coupling.study import convergence_study, parse_scheme, stability_study
from ..results.atomic import atomic_write_text
from ..results.cosim_plots import plot_convergence, plot_error_history, plot_stability
from ..results.plots import plot_columns, save_figure
from ..results.trajectory import write_json
from .common import Target, UserError
from .simulate_cmd import DEFAULT_DT, write_run

ERROR_COLUMNS = ("scheme", "dt", "quantity", "max_abs_error", "rms_error")
FIGURE_QUANTITIES = ("theta1", "theta2", "smd.r", "smd.r_dot", "smd.Fx", "smd.Fy")


def _schemes(specs, *, degree=None, ordering=None):
    try:
        return [parse_scheme(s, degree=degree, ordering=ordering) for s in specs]
    except ValueError as exc:
        raise UserError(str(exc)) from None


def write_csv(path: Path, rows, columns) -> Path:
    """Rows (dicts) as CSV with the given columns, atomically; floats at full precision."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(columns)
    for r in rows:
        w.writerow([repr(float(r[c])) if isinstance(r[c], (float, np.floating)) else r[c] for c in columns])
    return atomic_write_text(path, buf.getvalue())


def run_cosim_simulate(target: Target, *, t_end, dt, scheme: str, degree, ordering, substeps: int, out: Path,
                       console: Console):
    """One co-simulation run: the monolithic run's files plus ``coupling.csv`` (per-step residual, energy)."""
    sch = _schemes([scheme], degree=degree, ordering=ordering)[0]
    t_end = target.t_end if t_end is None else t_end
    dt = (target.dt or DEFAULT_DT) if dt is None else dt
    try:
        res = cosimulate(target.system, target.x0, t_end=t_end, dt=dt, scheme=sch,
                         equipment=SubsystemMethod(substeps=substeps))
    except CouplingError as exc:
        raise UserError(str(exc)) from None
    traj = res.trajectory
    traj.meta["target"] = {"label": target.label, "case": target.case, "variant": target.variant}
    files = write_run(traj, out, extra={"coupling_steps_csv": "coupling.csv"})
    res.steps.to_csv(out / "coupling.csv")
    c, e = traj.meta["coupling"], traj.meta["energy"]
    console.print(f"[green]{target.label}[/green] ({sch.label}, H = {dt:g} s): {len(traj)} samples, max interface "
                  f"residual {c['interface_residual']['max']:.2e}, energy balance error "
                  f"{e['max_abs_balance_error_J']:.2e} J; wrote {files['trajectory'].parent}/")
    return res


def _split_values(values, case, scheme, dt):
    """Attribute trailing space-separated values (``--dt 0.01 0.001``) to --case, --scheme or --dt by kind."""
    cases, schemes, dts = list(case or []), list(scheme or []), list(dt or [])
    for v in values or []:
        if v in INITIAL_ANGLES:
            cases.append(v)
        else:
            try:
                dts.append(float(v))
            except ValueError:
                schemes.append(v)
    return cases, schemes, dts


def run_cosim_study(case_name: str, *, variants, schemes, dts, t_end, degree, ordering, substeps: int, out: Path,
                    console: Console) -> dict:
    """Errors of every scheme at every step against the reference, per initial position; plots."""
    if not dts or any(not (d > 0 and np.isfinite(d)) for d in dts):
        raise UserError("--dt needs one or more finite steps > 0")
    schs = _schemes(schemes or ["zoh", "extrapolate", "implicit"], degree=degree, ordering=ordering)
    variants = variants or [None]
    out.mkdir(parents=True, exist_ok=True)
    summary = {"case": case_name, "schemes": [s.label for s in schs], "dts": list(dts), "variants": {}}
    all_rows = []
    for variant in variants:
        try:
            c = get_case(case_name, variant)
        except KeyError as exc:
            raise UserError(str(exc.args[0])) from None
        v = variant or c.default_variant
        where = out if len(variants) == 1 else out / v
        T = c.t_end if t_end is None else t_end
        st = convergence_study(c.system, c.x0, t_end=T, schemes=schs, dts=sorted(dts, reverse=True),
                               substeps=substeps)
        write_csv(where / "errors.csv", st.rows, ERROR_COLUMNS)
        write_csv(where / "failures.csv", st.failures, ("scheme", "dt", "error", "macro_step", "t", "cause"))
        all_rows += [{"case": v, **r} for r in st.rows]
        names = [q for q in FIGURE_QUANTITIES if q in next(iter(st.references.values()))]
        for d, ref in st.references.items():
            runs = {lab: res.trajectory for (lab, dd), res in st.runs.items() if dd == d}
            if runs:
                save_figure(plot_columns(runs, names, reference=ref, title=f"{case_name} ({v}), H = {d:g} s"),
                            where / f"comparison_dt{d:g}.png")
                save_figure(plot_error_history(runs, ref, [q for q in names if q in ("theta1", "theta2", "smd.r")],
                                               title=f"{case_name} ({v}), H = {d:g} s"),
                            where / f"error_history_dt{d:g}.png")
        quantities = [q for q in ("theta1", "theta2", "smd.r") if q in names]
        orders = st.orders(quantities)
        for q in quantities:
            errs = {lab: st.errors(lab, q) for lab in orders}
            save_figure(plot_convergence(errs, {lab: o[q] for lab, o in orders.items()}, quantity=q,
                                         title=f"{case_name} ({v}): {q}"), where / f"convergence_{q}.png")
        summary["variants"][v] = {"orders": orders, "failures": st.failures}
        _print_table(console, f"{case_name} ({v}), max |error| over {T:g} s", st, quantities, schs, dts)
    if len(variants) > 1:
        write_csv(out / "errors_all.csv", all_rows, ("case", *ERROR_COLUMNS))
    write_json(out / "summary.json", _finite(summary))
    console.print(f"wrote {out}/")
    return summary


def _finite(obj):
    """NaN (an order fitted from fewer than two points) becomes null in JSON."""
    if isinstance(obj, dict):
        return {k: _finite(v) for k, v in obj.items()}
    if isinstance(obj, list):
        return [_finite(v) for v in obj]
    return None if isinstance(obj, float) and not np.isfinite(obj) else obj


def _print_table(console, title, st, quantities, schs, dts):
    table = Table(title=title)
    table.add_column("scheme")
    table.add_column("H [s]", justify="right")
    for q in quantities:
        table.add_column(q, justify="right")
    failed = {(f["scheme"], f["dt"]): f["error"] for f in st.failures}
    for s in schs:
        for d in sorted(dts, reverse=True):
            if (s.label, d) in failed:
                table.add_row(s.label, f"{d:g}", *["[red]" + failed[(s.label, d)] + "[/red]"] * len(quantities))
                continue
            vals = {r["quantity"]: r["max_abs_error"] for r in st.rows if r["scheme"] == s.label and r["dt"] == d}
            table.add_row(s.label, f"{d:g}", *[f"{vals[q]:.2e}" for q in quantities])
    console.print(table)


def run_stability_study(*, schemes, mass_ratios, stiffnesses, steps: int, substeps: int, h_min: float,
                        h_max: float, iterations: int, out: Path, console: Console) -> list[dict]:
    """Largest stable macro step per scheme over equipment mass ratio × stiffness; CSV, table, plot."""
    schs = _schemes(schemes or ["zoh", "extrapolate", "iterate", "implicit"])
    if not (0 < h_min < h_max):
        raise UserError("need 0 < --h-min < --h-max")
    rows = stability_study(schs, mass_ratios=mass_ratios, stiffnesses=stiffnesses, steps=steps, substeps=substeps,
                           h_min=h_min, h_max=h_max, iterations=iterations,
                           progress=lambda r, k, f: console.print(f"  mass ratio {r:g}, k = {k:g}: " + ", ".join(
                               f"{a} {b:.2g}" for a, b in f.items()), highlight=False))
    write_csv(out / "stability.csv", rows, ("scheme", "mass_ratio", "mass", "k", "H_max"))
    save_figure(plot_stability(rows, title=f"largest stable macro step ({steps} steps, equipment sub-steps "
                                           f"{substeps}; x: unstable even at {h_min:g} s)"), out / "stability.png")
    table = Table(title=f"largest stable macro step [s] (0: unstable at {h_min:g} s; {h_max:g}: stable at the cap)")
    labels = list(dict.fromkeys(r["scheme"] for r in rows))
    table.add_column("mass ratio")
    table.add_column("k [N/m]", justify="right")
    for lab in labels:
        table.add_column(lab, justify="right")
    for ratio in mass_ratios:
        for k in stiffnesses:
            vals = {r["scheme"]: r["H_max"] for r in rows if r["mass_ratio"] == ratio and r["k"] == k}
            table.add_row(f"{ratio:g}", f"{k:g}", *[f"{vals[lab]:.2g}" for lab in labels])
    console.print(table)
    console.print(f"wrote {out}/stability.csv, stability.png")
    return rows
