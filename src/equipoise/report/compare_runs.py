"""Two runs side by side, and what the equipment costs the body.

:func:`compare_runs` reads two run folders (``equipoise predict`` or
``simulate`` output, :func:`~equipoise.report.rundir.load_run`) and measures,
for each joint with a ``tau_<joint>`` column: peak ``max|tau|``, RMS
``sqrt(∫tau² dt / T)`` and effort ``∫tau² dt`` (trapezoidal rule on each run's
own samples), and the totals; the ground reaction (``ground.Fy``,
``ground.cop_x``) and the low-back moment (``tau_lumbar``) where present; the
equipment's own coordinates and loads (``<item>.<coordinate>``,
``<item>.Fx`` ...).  "What the equipment costs" is run B minus run A: the
change in each joint's effort and peak, and in the total.

:func:`write_comparison` writes a run folder: ``comparison.json``,
``costs.csv`` (the cost table), ``report/*.png`` (torque curves overlaid,
ground reaction and centre of pressure, low-back moment, the equipment, and
``costs.png``: the at-a-glance figure, each joint's effort in A and B with
the change in per cent) and ``report.html``.  Given the two runs' systems
(``systems=``), the report also holds the two motions overlaid in one
interactive 3D view on one time slider (:func:`~equipoise.report.view3d.overlay_figure`:
A blue, B orange, the legend naming both; plotly.js embedded, so the one file
works offline and weighs about 5 MB).
"""

from __future__ import annotations

import csv
import io
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from equipoise.report.html import Html, Image, Section, Table, Text, write_report
from equipoise.report.plots import new_figure, save_figure
from equipoise.report.rundir import load_run
from equipoise.results.runfolder import run_folder
from equipoise.results.trajectory import Trajectory

LOW_BACK = "tau_lumbar"


def _integral(t, y) -> float:
    return float(np.sum(0.5 * (y[1:] + y[:-1]) * np.diff(t))) if t.size > 1 else 0.0


def joint_stats(traj: Trajectory) -> dict[str, dict[str, float]]:
    """Per joint (``tau_<joint>`` columns): ``peak``, ``rms`` and ``effort`` (``∫tau² dt``)."""
    t = traj.time
    T = float(t[-1] - t[0]) if t.size > 1 else 1.0
    out = {}
    for n in traj.names:
        if n.startswith("tau_"):
            y = np.asarray(traj[n], float)
            e = _integral(t, y * y)
            out[n[4:]] = {"peak": float(np.max(np.abs(y))), "rms": float(np.sqrt(e / T)), "effort": e}
    return out


@dataclass(frozen=True, eq=False)
class Comparison:
    """Two runs' statistics and the cost of B over A (see the module docstring)."""

    label_a: str
    label_b: str
    a: Trajectory
    b: Trajectory
    stats_a: dict
    stats_b: dict

    @property
    def joints(self) -> list[str]:
        return [j for j in self.stats_a if j in self.stats_b]

    def costs(self) -> list[dict]:
        """One row per joint and a ``total`` row: effort and peak in A and B and their changes."""
        rows = []
        for j in self.joints + ["total"]:
            if j == "total":
                ea = sum(self.stats_a[k]["effort"] for k in self.joints)
                eb = sum(self.stats_b[k]["effort"] for k in self.joints)
                pa = max((self.stats_a[k]["peak"] for k in self.joints), default=0.0)
                pb = max((self.stats_b[k]["peak"] for k in self.joints), default=0.0)
            else:
                ea, eb = self.stats_a[j]["effort"], self.stats_b[j]["effort"]
                pa, pb = self.stats_a[j]["peak"], self.stats_b[j]["peak"]
            rows.append({"joint": j, "effort_a": ea, "effort_b": eb, "effort_change": eb - ea,
                         "effort_change_pct": 100.0 * (eb - ea) / ea if ea > 0 else float("nan"),
                         "peak_a": pa, "peak_b": pb, "peak_change": pb - pa})
        return rows

    def extra(self, traj: Trajectory) -> dict:
        out = {}
        if LOW_BACK in traj:
            out["low_back_peak_Nm"] = float(np.max(np.abs(traj[LOW_BACK])))
        if "ground.Fy" in traj:
            out["ground_Fy_peak_N"] = float(np.max(traj["ground.Fy"]))
            out["cop_x_range_m"] = [float(np.nanmin(traj["ground.cop_x"])), float(np.nanmax(traj["ground.cop_x"]))]
        return out

    def to_dict(self) -> dict:
        return {"a": {"label": self.label_a, "joints": self.stats_a, **self.extra(self.a)},
                "b": {"label": self.label_b, "joints": self.stats_b, **self.extra(self.b)},
                "costs": self.costs()}


def compare_runs(dir_a, dir_b, *, label_a: str | None = None, label_b: str | None = None) -> Comparison:
    """The :class:`Comparison` of two run folders (B's cost over A)."""
    a, b = load_run(dir_a), load_run(dir_b)
    return Comparison(label_a or Path(dir_a).name, label_b or Path(dir_b).name, a, b, joint_stats(a), joint_stats(b))


def _overlay(c: Comparison, names: list[str], title: str, ylabel: str, path: Path) -> Path:
    fig = new_figure(figsize=(7.5, 1.9 * max(1, len(names)) + 0.6))
    for i, n in enumerate(names):
        ax = fig.add_subplot(len(names), 1, i + 1)
        for traj, lab, style in ((c.a, c.label_a, "-"), (c.b, c.label_b, "--")):
            if n in traj:
                ax.plot(traj.time, traj[n], style, label=lab)
        ax.set_ylabel(f"{n}\n{ylabel}", fontsize=8)
        ax.grid(alpha=0.3)
        if i == 0:
            ax.set_title(title)
            ax.legend(fontsize=8)
    fig.axes[-1].set_xlabel("time [s]")
    fig.tight_layout()
    return save_figure(fig, path)


def _cost_figure(c: Comparison, path: Path) -> Path:
    rows = [r for r in c.costs() if r["joint"] != "total"]
    fig = new_figure(figsize=(7.5, 0.45 * len(rows) + 1.6))
    ax = fig.add_subplot(1, 1, 1)
    y = np.arange(len(rows))
    ax.barh(y - 0.2, [r["effort_a"] for r in rows], 0.4, label=c.label_a)
    ax.barh(y + 0.2, [r["effort_b"] for r in rows], 0.4, label=c.label_b)
    for k, r in enumerate(rows):
        pct = r["effort_change_pct"]
        ax.text(max(r["effort_a"], r["effort_b"]), k, f"  {pct:+.0f} %" if np.isfinite(pct) else "", va="center",
                fontsize=8)
    ax.set_yticks(y, [r["joint"] for r in rows])
    ax.invert_yaxis()
    tot = c.costs()[-1]
    ax.set_xlabel("effort ∫τ² dt [N²·m²·s]")
    ax.set_title(f"what it costs: total effort {tot['effort_a']:.4g} → {tot['effort_b']:.4g} "
                 f"({tot['effort_change_pct']:+.1f} %)", fontsize=10)
    ax.legend(fontsize=8, loc="lower right")
    ax.grid(axis="x", alpha=0.3)
    fig.tight_layout()
    return save_figure(fig, path)


def _equipment_columns(traj: Trajectory) -> list[str]:
    return [n for n in traj.names if "." in n and not n.startswith("ground.") and not n.endswith(("_dot", "_ddot"))
            and not n.rsplit(".", 1)[-1] in ("Fz", "Mx", "My")]


def _costs_csv(rows: list[dict]) -> str:
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=list(rows[0]))
    w.writeheader()
    w.writerows(rows)
    return buf.getvalue()


def write_comparison(c: Comparison, out, *, title: str | None = None, systems=None) -> Path:
    """Write the comparison folder (see the module docstring) and return ``out``.

    ``systems``: the :class:`~equipoise.system.assembly.System` of run A and of
    run B, for the 3D view of both motions (refused, before anything is written,
    where the two cannot be drawn together); ``None`` leaves the view out.
    """
    title = title or f"{c.label_b} vs {c.label_a}"
    view = None
    if systems is not None:
        from equipoise.report.view3d import figure_html, overlay_figure  # plotly loads only here

        system_a, system_b = systems
        view = figure_html(overlay_figure(system_a, c.a, system_b, c.b, labels=(c.label_a, c.label_b),
                                          title=f"the two motions: {c.label_a} (blue), {c.label_b} (orange)"),
                           full_html=False)
    with run_folder(out) as tmp:
        rep = tmp / "report"
        rep.mkdir()
        (tmp / "comparison.json").write_text(json.dumps(_finite(c.to_dict()), indent=2))
        rows = c.costs()
        (tmp / "costs.csv").write_text(_costs_csv(rows))
        figs = {"costs": _cost_figure(c, rep / "costs.png"),
                "torques": _overlay(c, [f"tau_{j}" for j in c.joints], "joint torques", "[N·m]", rep / "torques.png")}
        ground = [n for n in ("ground.Fy", "ground.Fx", "ground.cop_x") if n in c.a or n in c.b]
        if ground:
            figs["ground"] = _overlay(c, ground, "ground reaction and centre of pressure", "[N] / [m]",
                                      rep / "ground.png")
        if LOW_BACK in c.a or LOW_BACK in c.b:
            figs["low_back"] = _overlay(c, [LOW_BACK], "low-back moment (pelvis–trunk joint)", "[N·m]",
                                        rep / "low_back.png")
        eq = list(dict.fromkeys(_equipment_columns(c.a) + _equipment_columns(c.b)))
        if eq:
            figs["equipment"] = _overlay(c, eq, "the equipment: its coordinates and its load on the body",
                                         "[m, rad, N, N·m]", rep / "equipment.png")
        table = Table(["joint", f"effort {c.label_a}", f"effort {c.label_b}", "change", "change %",
                       f"peak {c.label_a} [N·m]", f"peak {c.label_b} [N·m]"],
                      [[r["joint"], r["effort_a"], r["effort_b"], r["effort_change"], r["effort_change_pct"],
                        r["peak_a"], r["peak_b"]] for r in rows],
                      caption="what the equipment costs: run B minus run A (effort ∫τ² dt in N²·m²·s)")
        stats = Table(["joint", f"RMS {c.label_a}", f"RMS {c.label_b}"],
                      [[j, c.stats_a[j]["rms"], c.stats_b[j]["rms"]] for j in c.joints], caption="RMS torque [N·m]")
        ex_a, ex_b = c.extra(c.a), c.extra(c.b)
        extra_rows = [[k, _fmt(ex_a.get(k)), _fmt(ex_b.get(k))] for k in dict.fromkeys([*ex_a, *ex_b])]
        sections = [Section("What the equipment costs", [Image(figs["costs"], "effort per joint, A and B"), table]),
                    Section("Torques", [stats, Image(figs["torques"], "joint torques, A solid, B dashed")])]
        if view is not None:
            sections.append(Section("The two motions", [Html(
                view, "rotate, zoom, a time slider and play; a click on a legend entry hides or shows it")]))
        if extra_rows:
            sections.append(Section("Ground and low back", [Table(["quantity", c.label_a, c.label_b], extra_rows)]
                                    + [Image(figs[k]) for k in ("ground", "low_back") if k in figs]))
        if "equipment" in figs:
            sections.append(Section("The equipment", [Image(figs["equipment"])]))
        sections.append(Section("Runs", [Text(f"A: {c.label_a}; B: {c.label_b}")]))
        write_report(tmp, title, sections)
    return Path(out)


def _fmt(v):
    return "" if v is None else (", ".join(f"{x:.4g}" for x in v) if isinstance(v, list) else v)


def _finite(obj):
    from equipoise.results.jsonable import finite_or_none

    return finite_or_none(obj)
