"""The folder of one run: what :func:`write_run` writes and :func:`load_run` reads back.

``DIR/`` after a run::

    trajectory.csv      the column contract (see :mod:`.trajectory`), full precision
    trajectory.h5       the same columns with units, metadata and status (:mod:`.hdf5`)
    trajectory.sto      every column for OpenSim, radians (:mod:`.opensim`)
    states.sto          coordinates and speeds as OpenSim/Moco states (:mod:`.opensim_states`;
                        when the run has every coordinate's rate)
    coordinates.mot     the coordinates for OpenSim, angles in degrees (inDegrees=yes)
    summary.json        status, metadata (model, options, solver statistics, energy
                        balance, versions, ``target``), units, final state, files
    coordinates.png     coordinates and rates against time
    equipment_loads.png the equipment's wrench on the body (when there is equipment)
    joint_torques.png   the ``tau_<joint>`` columns (when there are any)
    animation.gif       the mechanism and its equipment (when the system is given)
    view3d.html         the same as an interactive 3D view, offline (:mod:`.view3d`)
    report.html         all of the above in one self-contained page
    manifest.json       written last: size and SHA-256 of every file above

The folder is one unit (:mod:`equipoise.results.runfolder`): it is written
aside and swapped into place complete, and :func:`load_run` and
:func:`read_summary` refuse a folder whose manifest is missing or does not
match its files.

``summary.json``'s ``target`` says how to rebuild the model, which
``equipoise animate DIR`` needs: ``{"label", "case", "variant"}`` for a
built-in case, ``{"label", "scenario", "scenario_sha256"}`` for a scenario
file (its absolute path and the SHA-256 of its bytes at run time).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Callable, Mapping

import numpy as np

from equipoise.results.opensim import check_sto_labels
from equipoise.results.opensim_states import write_states_sto
from equipoise.report.children import animation_job, figures_job
from equipoise.report.html import Image, KeyValues, Links, Section, Table, Text, write_report
from equipoise.results.jsonable import write_json
from equipoise.results.runfolder import RunFolderError, run_folder, verify_run_folder, write_manifest
from equipoise.results.trajectory import Trajectory

ANIMATION = "animation.gif"


def write_run(traj: Trajectory, out: str | Path, *, system=None, reference: Trajectory | None = None,
              extra: Mapping | None = None, animation: bool = True, title: str | None = None,
              plots: Callable[[Path], Mapping[str, Path]] | None = None,
              sections: Callable[[Trajectory, Mapping[str, Path]], list[Section]] | None = None) -> dict[str, Path]:
    """Write every file of one run as the folder ``out``, as one unit; return ``{kind: path}``.

    The files go into a fresh sibling folder that replaces ``out`` only when
    complete, with its ``manifest.json`` (:func:`~equipoise.results.runfolder.run_folder`):
    an interrupted or concurrent run never leaves a folder that mixes two runs.
    ``system`` (the assembled :class:`~equipoise.system.assembly.System` that made
    ``traj``) enables the animation; ``reference`` is drawn as its ghost.
    ``extra`` entries are added to ``summary.json``.  A kind of run adds its
    own figures with ``plots(out) -> {kind: path}`` and its own report with
    ``sections(traj, files)`` (default :func:`run_sections`).
    """
    out = Path(out)
    check_sto_labels(traj.names)  # before anything is written
    with run_folder(out) as tmp:
        files = write_run_files(traj, tmp, system=system, reference=reference, extra=extra, animation=animation,
                                title=title, plots=plots, sections=sections)
    return {k: out / p.relative_to(tmp) for k, p in files.items()}


def write_run_files(traj: Trajectory, out: Path, *, system=None, reference: Trajectory | None = None,
                    extra: Mapping | None = None, animation: bool = True, title: str | None = None,
                    plots: Callable[[Path], Mapping[str, Path]] | None = None,
                    sections: Callable[[Trajectory, Mapping[str, Path]], list[Section]] | None = None,
                    manifest: bool = True) -> dict[str, Path]:
    """The files of :func:`write_run`, into the folder ``out`` that a :func:`run_folder` block holds open.

    For writers of several runs in one folder (``demo``) and of extra files
    beside a run (co-simulation's ``coupling.csv``).  ``manifest`` also writes
    ``out/manifest.json``, so that ``out`` reads as a run folder of its own.
    """
    out = Path(out)
    check_sto_labels(traj.names)
    out.mkdir(parents=True, exist_ok=True)
    files: dict[str, Path] = {}
    # the figures and the animation render in child processes (matplotlib is imported there, not here) while
    # this one writes the data files and the 3D view; the summary, report and manifest follow all of them
    label = title or traj.meta.get("target", {}).get("label")
    animated = system is not None and animation
    children = []
    try:
        gif = start_animation(system, traj, out / ANIMATION, reference=reference, title=label) if animated else None
        children = [gif] if gif is not None else []
        figures = figures_job(run_figures, traj, out, plots)
        children.append(figures)
        files.update(_data_files(traj, out))
        if animated:
            from equipoise.report.view3d import VIEW3D, write_view3d  # plotly loads only here

            view3d = write_view3d(system, traj, out / VIEW3D, reference=reference, title=label)
        files.update(figures.result())
        if animated:
            files["view3d"] = view3d
            files["animation"] = gif.result()
    except BaseException:
        for child in children:
            child.cancel()
        raise
    summary = {"status": traj.status, **traj.meta, "units": traj.units, "final_state": traj.final(),
               **dict(extra or {}), "files": sorted([p.name for p in files.values()] + ["summary.json", "report.html", "manifest.json"])}
    files["summary"] = write_json(out / "summary.json", summary)
    body = sections(traj, files) if sections is not None else run_sections(traj, files, extra=extra)
    files["report"] = write_report(out, title or run_title(traj), body, subtitle=f"status: {traj.status}")
    if manifest:
        write_manifest(out)
    return files


def _data_files(traj: Trajectory, out: Path) -> dict[str, Path]:
    """The run's data files: CSV, HDF5, OpenSim storage and motion."""
    files = {"trajectory": traj.to_csv(out / "trajectory.csv"), "trajectory_h5": traj.save(out / "trajectory.h5"),
             "trajectory_sto": traj.save(out / "trajectory.sto")}
    coords = [c for c in traj.meta.get("coordinates", []) if c in traj]
    if coords and all(c + "_dot" in traj for c in coords):
        files["states_sto"] = write_states_sto(traj, out / "states.sto", coordinates=coords)
    if coords:
        files["coordinates_mot"] = traj.save(out / "coordinates.mot", columns=coords, in_degrees=True)
    return files


def run_figures(traj: Trajectory, out: Path, plots=None) -> dict[str, Path]:
    """The run's PNG figures (coordinates, equipment loads, joint torques) and those of ``plots(out)``."""
    from equipoise.report.plots import plot_coordinates, plot_torques, plot_wrenches, save_figure, torque_columns

    files = {"coordinates_png": save_figure(plot_coordinates(traj), out / "coordinates.png")}
    if any(n.endswith(".Fx") for n in traj.names):
        files["wrenches_png"] = save_figure(plot_wrenches(traj), out / "equipment_loads.png")
    if torque_columns(traj):
        files["torques_png"] = save_figure(plot_torques({"equipoise": traj}), out / "joint_torques.png")
    if plots is not None:
        files.update(plots(out))
    return files


def start_animation(system, traj: Trajectory, path: Path, **options):
    """Start :func:`~equipoise.report.animation.animate` in a forked child (:class:`~.children.Pending`); its
    ``result()`` is the path.

    The GIF is the slowest file of a run, and needs nothing the other files
    need, so it renders on another core meanwhile; the child's error is raised
    by ``result()``.  Without ``fork`` (not Linux or macOS), or if the child dies
    without a word, the animation is rendered in this process instead.
    """
    return animation_job(system, traj, path, options)


def run_title(traj: Trajectory) -> str:
    label = traj.meta.get("target", {}).get("label") or traj.meta.get("model", "run")
    method = traj.meta.get("options", {}).get("method")
    return f"{label}: {method}" if method else str(label)


def _range_rows(traj: Trajectory, names) -> list[list]:
    rows = []
    for n in names:
        v = traj[n]
        rows.append([n, traj.units.get(n, ""), float(v[0]), float(v[-1]), float(v.min()), float(v.max())])
    return rows


def run_sections(traj: Trajectory, files: Mapping[str, Path], *, extra: Mapping | None = None) -> list[Section]:
    """The report of one run: what was run, key numbers, figures, animation and files."""
    m = traj.meta
    what = {k: m[k] for k in ("target", "model", "coordinates", "options", "solver") if k in m}
    for i, e in enumerate(m.get("equipment", [])):
        what[f"equipment[{i}]"] = e
    what["versions"] = m.get("versions")
    if extra:
        what["extra"] = dict(extra)
    sections = [Section("What was run", [KeyValues(what, "target, model, options and solver statistics")])]
    if m.get("warnings"):  # an inaccurate run says so before its numbers
        sections.append(Section("Warnings", [Text(f"status {traj.status}: {w}") for w in m["warnings"]]))
    coords = [c for c in m.get("coordinates", []) if c in traj]
    numbers = [Table(("quantity", "unit", "initial", "final", "min", "max"),
                     _range_rows(traj, coords + [c + "_dot" for c in coords if c + "_dot" in traj]),
                     "coordinates and rates")]
    loads = []
    for e in m.get("equipment", []):
        name = e["name"]
        if f"{name}.Fx" in traj:
            F = np.sqrt(sum(traj[f"{name}.{c}"] ** 2 for c in ("Fx", "Fy", "Fz")))
            M = np.sqrt(sum(traj[f"{name}.{c}"] ** 2 for c in ("Mx", "My", "Mz")))
            loads.append([name, e.get("type", ""), float(F.max()), float(M.max())])
    if loads:
        numbers.append(Table(("equipment", "type", "max |F| [N]", "max |M| [N·m]"), loads,
                             "largest reaction on the body"))
    if "energy" in m:
        numbers.append(KeyValues(m["energy"],
                                 "energy balance E(t) − E(0) + W_diss − W_in (zero for exact dynamics)"))
    sections.append(Section("Key numbers", numbers))
    captions = {"coordinates_png": "coordinates and rates against time",
                "wrenches_png": "the equipment's wrench on the body (world axes, moment about the site)",
                "torques_png": "joint torques",
                "energy_residual_png": "co-simulation: the energy residual of the couplings per macro step"}
    figs = [Image(files[k], c) for k, c in captions.items() if k in files]
    if figs:
        sections.append(Section("Figures", figs))
    if "animation" in files:
        sections.append(Section("Animation", [Image(files["animation"], "the mechanism and its equipment")]))
    if "view3d" in files:  # a page of its own (plotly.js is 4.6 MB), so this report stays small
        sections.append(Section("Links", [Links({"interactive 3D view": files["view3d"].name},
                                                "rotate, zoom, a time slider and play; works offline")]))
    links = {p.name: p.name for k, p in files.items() if k not in ("report", "view3d")}
    sections.append(Section("Files", [Links(links, "data files beside this report")]))
    return sections


def load_run(out: str | Path) -> Trajectory:
    """The trajectory of a complete run folder: ``trajectory.h5`` if listed, else ``trajectory.csv`` + ``summary.json``.

    The folder's ``manifest.json`` must match its files
    (:func:`~equipoise.results.runfolder.verify_run_folder`): an interrupted
    run, or files from two runs, are refused.
    """
    out = Path(out)
    files = verify_run_folder(out)["files"]
    if "trajectory.h5" in files:
        return Trajectory.load(out / "trajectory.h5")
    csv_path, summary_path = out / "trajectory.csv", out / "summary.json"
    if "trajectory.csv" not in files:
        raise RunFolderError(f"{out}: no trajectory.h5 or trajectory.csv: not a run folder")
    summary = json.loads(summary_path.read_text()) if "summary.json" in files else {}
    status = summary.pop("status", "success")
    units = summary.pop("units", {})
    for k in ("final_state", "files"):
        summary.pop(k, None)
    summary.setdefault("versions", None)
    return Trajectory.from_csv(csv_path, units=units, meta=summary, status=status)


def read_summary(out: str | Path) -> dict:
    """``summary.json`` of a complete run folder (checked against its manifest, as :func:`load_run`)."""
    verify_run_folder(out, need=("summary.json",))
    return json.loads((Path(out) / "summary.json").read_text())
