"""The folder of a design study (:mod:`equipoise.design.study`), complete or absent.

``design.csv`` (the nominal and the co-designed parameters with their optimal efforts),
``sensitivities.csv`` (per parameter: ``dJ*/dp``, the elasticity, the largest change of each
joint angle and torque per unit change), ``pareto.csv`` (the front), ``tornado.png`` and
``front.png``, ``trajectory.csv`` (the nominal optimum), ``report.html`` and ``summary.json``
(what was asked, and the status of every solve).
"""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np

from equipoise.report.html import Image, KeyValues, Links, Section, Table, Text, write_report
from equipoise.report.plots import new_figure, save_figure
from equipoise.results.jsonable import finite_or_none
from equipoise.results.runfolder import run_folder

TORNADO_CHANGE = 0.1  # the tornado's bars: J* for ±10 % of each parameter (linearised)


def _write_csv(path: Path, rows: list[dict]) -> Path:
    cols = []
    for r in rows:
        cols += [k for k in r if k not in cols]
    with open(path, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=cols)
        w.writeheader()
        for r in rows:
            w.writerow({k: ("" if r.get(k) is None else r.get(k)) for k in cols})
    return path


def design_rows(study) -> list[dict]:
    names = list(dict.fromkeys([*study.spec.parameters, *study.spec.codesign]))
    nominal = {}
    src = study.sensitivity.params if study.sensitivity else ()
    src = tuple(src) + (tuple(study.codesign.params) if study.codesign else ())
    for p in src:
        nominal[p.name] = p.nominal
    rows = [{"design": "nominal", **{n: nominal.get(n) for n in names}, "objective": study.prediction.objective,
             "status": study.prediction.status}]
    if study.codesign is not None:
        c = study.codesign
        rows.append({"design": "co-design", **{n: c.theta.get(n, nominal.get(n)) for n in names},
                     "objective": c.objective, "status": c.status,
                     **{f"dJ_d{n}": g for n, g in c.gradient.items()},
                     **{f"{n}_at_bound": s for n, s in c.at_bound.items()}})
    return rows


def front_rows(front) -> list[dict]:
    return [{"epsilon": p.epsilon, "objective": p.objective, "measure": p.measure, "slope_dJ_deps": p.slope,
             **p.theta, "status": p.status, "iterations": p.iterations} for p in front.points]


def tornado_figure(sens):
    """Bars of ``J*`` at ±10 % of each parameter, linearised by the sensitivities, largest on top."""
    rows = []
    for p in sens.params:
        step = TORNADO_CHANGE * (abs(p.nominal) if p.nominal else 1.0)
        rows.append((p.name, step * sens.dJ[p.name], step, p.unit))
    rows.sort(key=lambda r: abs(r[1]))
    fig = new_figure(figsize=(6.4, 0.5 * len(rows) + 1.4))
    ax = fig.add_subplot(111)
    y = np.arange(len(rows))
    ax.barh(y, [r[1] for r in rows], color="#d62728", label="+10 %")
    ax.barh(y, [-r[1] for r in rows], color="#1f77b4", label="−10 %")
    ax.set_yticks(y, [f"{r[0]} (±{r[2]:.3g} {r[3]})" for r in rows])
    ax.axvline(0, color="black", lw=0.8)
    ax.set_xlabel(f"change of the optimal objective J* (J* = {sens.objective:.6g})")
    ax.set_title("sensitivity of the optimum (linearised)")
    ax.legend(loc="lower right", fontsize=8)
    fig.tight_layout()
    return fig


def front_figure(front):
    """The front, the objective against the second objective, with each point's slope as a tangent."""
    fig = new_figure(figsize=(6.4, 4.2))
    ax = fig.add_subplot(111)
    m, J, s = front.column("measure"), front.column("objective"), front.column("slope")
    ax.plot(m, J, "o-", color="#1f77b4", label="ε-constraint optimum")
    span = (np.ptp(m) or 1.0) * 0.08
    for i in range(m.size):
        dm = np.array([-span, span])
        ax.plot(m[i] + dm, J[i] + s[i] * dm, color="#ff7f0e", lw=1.2, label="slope dJ*/dε" if i == 0 else None)
    ax.set_xlabel(f"peak |{front.second[5:]}|" if front.second.startswith("peak:") else front.second)
    ax.set_ylabel("optimal objective J*")
    ax.set_title("trade-off front")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    return fig


def summary_record(study) -> dict:
    s = study.spec
    f = s.front
    return finite_or_none({
        "kind": "design", "status": study.status, "problem": s.prediction.problem.name, "source": s.source,
        "asked": {"parameters": list(s.parameters), "codesign": {k: list(v) for k, v in s.codesign.items()},
                  "front": None if f is None else f.model_dump()},
        "transcription": s.prediction.transcription.name, "intervals": s.prediction.transcription.intervals,
        "nominal_objective": study.prediction.objective,
        "sensitivities": None if study.sensitivity is None else study.sensitivity.rows(),
        "codesign": None if study.codesign is None else {
            "theta": study.codesign.theta, "objective": study.codesign.objective,
            "gradient": study.codesign.gradient, "at_bound": study.codesign.at_bound},
        "solves": study.solves, "wall_time_s": study.wall_time_s})


def write_design(out: str | Path, study, *, title: str | None = None) -> dict[str, Path]:
    """Write the study's folder to ``out`` (complete or absent); return ``{kind: path}``."""
    out = Path(out)
    title = title or f"design: {study.spec.prediction.problem.name}"
    with run_folder(out) as tmp:
        files = {"design": _write_csv(tmp / "design.csv", design_rows(study)),
                 "trajectory": study.prediction.trajectory.to_csv(tmp / "trajectory.csv")}
        sections = [Section("what was asked", [KeyValues(summary_record(study)["asked"])])]
        if study.sensitivity is not None:
            rows = study.sensitivity.rows()
            files["sensitivities"] = _write_csv(tmp / "sensitivities.csv", rows)
            files["tornado"] = save_figure(tornado_figure(study.sensitivity), tmp / "tornado.png")
            cols = ["parameter", "unit", "value", "dJ_dp", "elasticity", "one_sided"]
            sections.append(Section("sensitivities of the optimum", [
                Text("dJ*/dp from the multipliers (envelope theorem); the trajectory's derivatives from one KKT "
                     "solve. A one-sided derivative (+ or −) holds only on that side (a weakly active constraint)."),
                Table(cols, [[r[c] for c in cols] for r in rows]), Image(files["tornado"])]))
        if study.codesign is not None:
            c = study.codesign
            sections.append(Section("co-design", [
                Table(["parameter", "nominal", "optimal", "dJ*/dp at the optimum", "at bound"],
                      [[p.name, p.nominal, c.theta[p.name], c.gradient[p.name], c.at_bound[p.name] or "—"]
                       for p in c.params]),
                Text(f"J* = {c.objective:.8g} (fixed design: {c.nominal_objective:.8g}); "
                     f"{c.solution.iterations} IPOPT iterations from the fixed-design optimum.")]))
        if study.front is not None:
            files["pareto"] = _write_csv(tmp / "pareto.csv", front_rows(study.front))
            files["front"] = save_figure(front_figure(study.front), tmp / "front.png")
            sections.append(Section("trade-off front", [Image(files["front"])]))
        sections.append(Section("solves", [Table(["stage", "status", "return status", "objective"],
                                                 [[s["stage"], s["status"], s.get("return_status", ""),
                                                   s.get("objective", "")] for s in study.solves])]))
        sections.append(Section("files", [Links({k: p.name for k, p in files.items()})]))
        files["report"] = write_report(tmp, title, sections, subtitle=study.spec.source)
        summary = tmp / "summary.json"
        summary.write_text(json.dumps(summary_record(study), indent=2) + "\n")
        files["summary"] = summary
    return {k: out / p.name for k, p in files.items()}
