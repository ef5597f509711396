"""The folder of one inverse-kinematics run (``equipoise ik``), written as one unit.

``DIR/`` after a run::

    ik.csv          time and every coordinate (rad or m), full precision
    ik.mot          the same for OpenSim, angles in degrees (inDegrees=yes)
    residuals.csv   time, then each marker's distance from its site (m), empty where it was not seen
    summary.json    status, model, markers and sites, per-marker RMS and largest residual,
                    coordinates the markers do not determine, convergence, files
    ik.png          the coordinates against time
    residuals.png   each marker's residual against time
    report.html     all of the above in one page
    manifest.json   size and SHA-256 of every file
"""

from __future__ import annotations

from pathlib import Path
from typing import Mapping

import numpy as np
from matplotlib.figure import Figure

from equipoise.prediction.ik import IKResult
from equipoise.report.html import Image, KeyValues, Links, Section, Table, Text, write_report
from equipoise.report.plots import plot_overlay, save_figure
from equipoise.results.atomic import atomic_write_text
from equipoise.results.jsonable import write_json
from equipoise.results.runfolder import run_folder


def residuals_csv(result: IKResult) -> str:
    """``time`` and one column per marker (m), an empty cell where the marker was not seen."""
    rows = [",".join(["time", *result.markers])]
    for t, row in zip(result.time, result.residual):
        rows.append(",".join([repr(float(t)), *("" if np.isnan(d) else repr(float(d)) for d in row)]))
    return "\n".join(rows) + "\n"


def ik_summary(result: IKResult, extra: Mapping | None = None) -> dict:
    return {"status": result.status, **result.meta, **dict(extra or {}),
            "coordinates": list(result.coordinates), "units": dict(result.units),
            "frames": int(result.time.size), "frames_converged": int(result.converged.sum()),
            "largest_step": float(result.step.max(initial=0.0)),
            "residual_rms_m": result.rms, "residual_max_m": result.max,
            "unused_markers": list(result.unused), "undetermined_coordinates": list(result.undetermined)}


def _plot_residuals(result: IKResult) -> Figure:
    fig = Figure(figsize=(7, 3.2))
    ax = fig.add_subplot()
    for j, m in enumerate(result.markers):
        ax.plot(result.time, result.residual[:, j] * 1e3, label=m)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("distance to site (mm)")
    ax.set_title("marker residuals")
    ax.legend(fontsize=7, ncol=3)
    fig.tight_layout()
    return fig


def write_ik_run(result: IKResult, out: str | Path, *, extra: Mapping | None = None,
                 title: str | None = None) -> dict[str, Path]:
    """Write the folder ``out`` (module docstring) for ``result``; return ``{kind: path}``."""
    out = Path(out)
    traj = result.to_trajectory()
    with run_folder(out) as tmp:
        files = {"ik": traj.to_csv(tmp / "ik.csv"),
                 "ik_mot": traj.save(tmp / "ik.mot", in_degrees=True),
                 "residuals": atomic_write_text(tmp / "residuals.csv", residuals_csv(result)),
                 "ik_png": save_figure(plot_overlay({"ik": traj}, list(result.coordinates), title="coordinates"),
                                       tmp / "ik.png"),
                 "residuals_png": save_figure(_plot_residuals(result), tmp / "residuals.png")}
        summary = ik_summary(result, extra)
        summary["files"] = sorted([p.name for p in files.values()] + ["summary.json", "report.html", "manifest.json"])
        files["summary"] = write_json(tmp / "summary.json", summary)
        rows = [[m, s, f"{result.rms[m] * 1e3:.4g}", f"{result.max[m] * 1e3:.4g}",
                 f"{int(np.isfinite(result.residual[:, j]).sum())}/{result.time.size}"]
                for j, (m, s) in enumerate(zip(result.markers, result.sites))]
        notes = []
        if result.undetermined:
            notes.append(Text("No marker moves with " + ", ".join(result.undetermined) +
                              ": kept at the starting value."))
        if result.unused:
            notes.append(Text("Markers not on the model (not used): " + ", ".join(result.unused) + "."))
        body = [Section("markers", [Table(["marker", "site", "RMS mm", "max mm", "frames seen"], rows), *notes]),
                Section("coordinates", [Image(files["ik_png"])]),
                Section("residuals", [Image(files["residuals_png"])]),
                Section("run", [KeyValues({k: summary[k] for k in ("status", "model", "frames", "frames_converged",
                                                                   "largest_step", "rank", "tol")}),
                                Links({p.name: p.name for p in files.values()})])]
        files["report"] = write_report(tmp, title or f"inverse kinematics: {result.meta.get('model', '')}", body,
                                       subtitle=f"status: {result.status}")
    return {k: out / p.relative_to(tmp) for k, p in files.items()}
