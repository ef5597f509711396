"""The folder of one prediction: a run folder (:func:`~equipoise.report.rundir.write_run`) with a prediction's report.

``DIR/`` after ``equipoise predict`` holds everything a simulate folder holds
(``trajectory.csv``/``.h5``/``.sto`` with the ``tau_<joint>`` columns,
``coordinates.mot``, ``summary.json`` with units and versions, the run
figures, ``animation.gif``), so :func:`~equipoise.report.rundir.load_run` and
``equipoise animate DIR`` read it like any run, plus the prediction's own
figures (``theta.png``, ``theta_dot.png``, ``tau.png`` and, with equipment,
``equipment.png`` and ``reaction_force.png``, against the reference where
there is one).

Its ``report.html`` leads with what was asked (task, horizon, boundary
conditions, waypoints, limits, objective terms), then what came out (status,
objective per term, peak and RMS torque per joint, constraint violation,
local minima found, solve time), then captioned figures, the animation, a
short table of the motion and the files.
"""

from __future__ import annotations

import dataclasses
import hashlib
from pathlib import Path
from typing import Mapping

import numpy as np

from equipoise.report.html import Image, KeyValues, Links, Section, Table, Text
from equipoise.report.plots import plot_overlay, plot_torques, save_figure
from equipoise.report.rundir import write_run
from equipoise.results.jsonable import finite_or_none
from equipoise.results.trajectory import Trajectory

# two starts' objectives within this relative difference are the same local minimum
SAME_MINIMUM_RTOL = 1e-6
MOTION_TABLE_ROWS = 11
MOTION_TABLE_MAX_COLUMNS = 9


def problem_file_record(path: str | Path, *, label: str, case: str | None, variant: str | None) -> dict:
    """``summary.json``'s ``target`` for a problem file: the case it names, or the file and its SHA-256."""
    if case is not None:
        return {"label": label, "case": case, "variant": variant}
    p = Path(path).resolve()
    return {"label": label, "case": None, "variant": None, "prediction": str(p),
            "prediction_sha256": hashlib.sha256(p.read_bytes()).hexdigest()}


def write_prediction(out: str | Path, problem, result, *, target: Mapping, title: str,
                     reference: Trajectory | None = None, summary: Mapping | None = None,
                     animation: bool = True) -> dict[str, Path]:
    """Write the folder of a solved prediction to ``out``; return ``{kind: path}`` as ``write_run`` does.

    ``problem`` is the :class:`~equipoise.prediction.problem.PredictionProblem`,
    ``result`` its :class:`~equipoise.prediction.result.PredictionResult`,
    ``target`` what rebuilds the system (``summary.json``'s ``target``),
    ``reference`` a simulated motion to compare with (drawn in the figures and
    as the animation's ghost), ``summary`` further entries for ``summary.json``
    (default: the result's statistics).
    """
    system = problem.system
    asked = asked_record(problem, result)
    extra = finite_or_none({"problem": problem.name, **(dict(summary) if summary is not None else result.summary()),
                     "asked": asked, "torques": torque_stats(result.trajectory, problem),
                     "local_minima": local_minima(result)})
    meta = {**result.trajectory.meta, "model": system.model.name, "target": dict(target),
            "options": {"transcription": result.transcription, "coupling": result.coupling,
                        "layout": result.layout, "starts": len(result.starts) or 1},
            "solver": {"name": "ipopt", "return_status": result.return_status, "iterations": result.iterations,
                       "wall_time_s": result.wall_time_s, "build_time_s": result.build_time_s}}
    traj = dataclasses.replace(result.trajectory, meta=meta, status=result.status)

    def plots(folder: Path) -> dict[str, Path]:
        return prediction_plots(traj, reference, folder)

    def sections(tr: Trajectory, files: Mapping[str, Path]) -> list[Section]:
        return prediction_sections(problem, result, tr, files, asked=asked, extra=extra, reference=reference)

    return write_run(traj, out, system=system, reference=reference, extra=extra, animation=animation,
                     title=title, plots=plots, sections=sections)


def prediction_plots(traj: Trajectory, ref: Trajectory | None, out: Path) -> dict[str, Path]:
    """The thesis's prediction figures (its Figures 5-2 to 5-11): θ, θ̇, r, ṙ, the reaction force, torques."""
    runs = {"prediction": traj}
    coords = traj.meta.get("coordinates", [])
    body = [c for c in coords if "." not in c]
    equip = [c for c in coords if "." in c]
    files = {"theta_png": save_figure(plot_overlay(runs, body, reference=ref, title="joint angles"), out / "theta.png"),
             "theta_dot_png": save_figure(plot_overlay(runs, [c + "_dot" for c in body], reference=ref,
                                                       title="joint rates"), out / "theta_dot.png"),
             "tau_png": save_figure(plot_torques(runs), out / "tau.png")}
    if equip:
        files["equipment_png"] = save_figure(plot_overlay(runs, [n for c in equip for n in (c, c + "_dot")],
                                                          reference=ref, title="equipment"), out / "equipment.png")
        forces = [n for n in traj.names if n.rsplit(".", 1)[-1] in ("Fx", "Fy", "Fz")
                  and float(np.max(np.abs(traj[n]))) > 1e-12]
        if forces:
            files["reaction_force_png"] = save_figure(
                plot_overlay(runs, forces, reference=ref, title="reaction force on the body"),
                out / "reaction_force.png")
    return files


# -- what was asked -----------------------------------------------------------------------------------------

def _objective_row(o) -> list:
    what = type(o).__name__
    if what == "Effort":
        text = "Σ∫ (τ_i / limit_i)² dt (normalised by the torque limits)" if o.normalized else "Σ∫ τ_i² dt"
    elif what == "Tracking":
        text = f"Σ∫ (θ_d − θ)² dt over {', '.join(o.coordinates or ('every coordinate in the data',))}, " \
               f"θ_d from {getattr(o.data, 'source', 'motion data')}"
    else:
        text = what
    return [o.label, float(o.weight), text]


def _target_rows(problem) -> list[list]:
    rows = []
    labelled = ([("initial", problem.initial)] if problem.initial is not None else []) \
        + [(f"waypoint {i + 1}", w) for i, w in enumerate(problem.waypoints)] \
        + ([("final", problem.final)] if problem.final is not None else [])
    for where, tgt in labelled:
        for c in dict.fromkeys([*tgt.q, *tgt.v]):
            rows.append([where, tgt.time, c, tgt.q.get(c, "free"), tgt.v.get(c, "free")])
    return rows


def asked_record(problem, result) -> dict:
    """What the prediction was asked, JSON-ready (``summary.json``'s ``asked``)."""
    lo, hi = problem.q_limits()
    tau = problem.tau_limits()
    ei = problem.equipment_initial
    return {
        "task": problem.name, "model": problem.system.model.name, "horizon_s": problem.horizon,
        "transcription": result.transcription, "grid": result.layout, "coupling": result.coupling,
        "starts": len(result.starts) or 1,
        "targets": [dict(zip(("where", "time_s", "coordinate", "q", "v"), r)) for r in _target_rows(problem)],
        "joint_limits": {c: [float(a), float(b)] for c, a, b in zip(problem.coordinates, lo, hi)},
        "torque_limits": {c: float(s) for c, s in zip(problem.coordinates, tau)},
        "equipment_initial": ei if isinstance(ei, str) else {k: {"q": list(v.q), "v": list(v.v)} for k, v in ei.items()},
        "objectives": [dict(zip(("label", "weight", "integrand"), _objective_row(o))) for o in problem.objectives],
    }


# -- what came out ------------------------------------------------------------------------------------------

def torque_stats(traj: Trajectory, problem) -> dict[str, dict[str, float]]:
    """Per joint: peak ``|tau|`` and RMS ``sqrt(∫ tau² dt / T)`` (trapezoidal rule on the output grid)."""
    t = traj.time
    T = float(t[-1] - t[0])
    out = {}
    for c in problem.coordinates:
        name = f"tau_{c}"
        if name not in traj:
            continue
        tau = np.asarray(traj[name], float)
        sq = tau ** 2
        rms = float(np.sqrt(np.sum(0.5 * (sq[1:] + sq[:-1]) * np.diff(t)) / T)) if T > 0 else float(abs(tau[0]))
        out[c] = {"peak_abs": float(np.max(np.abs(tau))), "rms": rms, "unit": traj.units.get(name, "")}
    return out


def local_minima(result) -> list[dict]:
    """The distinct local minima the solve found, best first: objective, grid, and the starts that reached it.

    The solve's own list (:attr:`PredictionResult.minima`: its exploration of a
    coarse grid and the starts on the user's grid) when it has one; else the
    starts' objectives grouped to a relative tolerance.
    """
    if getattr(result, "minima", None):
        return [{"objective": float(m.objective), "grid": m.grid, "starts": list(m.starts), "best": bool(m.best)}
                for m in result.minima]
    found: list[dict] = []
    for s in result.starts:
        if s.status not in ("success", "acceptable") or not np.isfinite(s.objective):
            continue
        for m in found:
            if abs(s.objective - m["objective"]) <= SAME_MINIMUM_RTOL * max(1.0, abs(m["objective"])):
                m["starts"].append(f"#{s.index}")
                break
        else:
            found.append({"objective": float(s.objective), "starts": [f"#{s.index}"]})
    return sorted(found, key=lambda m: m["objective"])



def _limit(x) -> object:
    return "none" if x is None or (isinstance(x, float) and not np.isfinite(x)) else x


# -- the report ---------------------------------------------------------------------------------------------

def prediction_sections(problem, result, traj: Trajectory, files: Mapping[str, Path], *, asked: dict, extra: dict,
                        reference: Trajectory | None = None) -> list[Section]:
    """The prediction's report: what was asked, what came out, figures, animation, the motion, files."""
    lo, hi = problem.q_limits()
    tau_lim = problem.tau_limits()
    ei = asked["equipment_initial"]
    ask = [KeyValues({"task": problem.name, "model": asked["model"], "horizon [s]": problem.horizon,
                      "transcription": result.transcription, "grid": result.layout.split(":")[0],
                      "coupling": result.coupling,
                      "starts": asked["starts"],
                      "equipment initial state": ei if isinstance(ei, str) else "given per item"},
                     "the problem and how it was transcribed"),
           Table(("term", "weight", "integrand"), [_objective_row(o) for o in problem.objectives],
                 "objective J = Σ weight · term")]
    targets = _target_rows(problem)
    ask.append(Table(("where", "time [s]", "coordinate", "q [rad or m]", "q̇ [rad/s or m/s]"), targets,
                     "boundary conditions and waypoints (free: not prescribed)") if targets
               else Text("No boundary conditions or waypoints are prescribed."))
    ask.append(Table(("coordinate", "lower", "upper", "|τ| limit"),
                     [[c, float(a), float(b), _limit(float(s))] for c, a, b, s in zip(problem.coordinates, lo, hi, tau_lim)],
                     "joint limits [rad or m] and torque limits [N·m or N]"))
    eq0 = problem.equipment_x0()
    if eq0:
        ask.append(Table(("item", "initial q", "initial q̇"),
                         [[k, [float(x) for x in v[:len(v) // 2]], [float(x) for x in v[len(v) // 2:]]]
                          for k, v in eq0.items()], f"the equipment's initial state ({ei if isinstance(ei, str) else 'given'})"))
    sections = [Section("What was asked", ask)]

    came = [KeyValues({"status": f"{result.status} (IPOPT: {result.return_status})",
                       "objective J": result.objective, "constraint violation": result.constraint_violation,
                       "NLP iterations": result.iterations, "coupling iterations": result.coupling_iterations,
                       "solve wall time [s]": result.wall_time_s, "NLP build time [s]": result.build_time_s},
                      "status and statistics")]
    if result.objective_terms:
        came.append(Table(("term", "weighted value"), [[k, float(v)] for k, v in result.objective_terms.items()],
                          "objective per term"))
    tq = extra["torques"]
    if tq:
        came.append(Table(("joint", "unit", "peak |τ|", "RMS τ"),
                          [[c, d["unit"], d["peak_abs"], d["rms"]] for c, d in tq.items()],
                          "torque per joint (RMS: sqrt of ∫τ² dt / T)"))
    minima = extra["local_minima"]
    searched = len(result.starts) > 1 or getattr(result, "exploration", None) is not None
    if searched and minima:
        came.append(Table(("local minimum", "objective J", "grid", "starts that found it"),
                          [[i + 1, m["objective"], m.get("grid", ""), ", ".join(map(str, m["starts"]))]
                           for i, m in enumerate(minima)],
                          "distinct local minima the solve found (the best is kept)"))
    elif not searched:
        came.append(Text("One start: other local minima were not searched for."))
    dev = extra.get("deviations_from_reference")
    if dev:
        came.append(KeyValues(dev, "largest deviations from the monolithic reference on the same grid"))
    sections.append(Section("What came out", came))

    against = " against the monolithic reference" if reference is not None else ""
    captions = {
        "theta_png": f"Joint angles of the predicted motion{against}.",
        "theta_dot_png": f"Joint rates of the predicted motion{against}.",
        "tau_png": "Joint torques of the prediction, the NLP's controls.",
        "equipment_png": f"The equipment's coordinates and rates{against}.",
        "reaction_force_png": f"Reaction force of the equipment on the body (world axes){against}.",
    }
    figs = [Image(files[k], c) for k, c in captions.items() if k in files]
    if figs:
        sections.append(Section("Figures", figs))
    if "animation" in files:
        sections.append(Section("Animation", [Image(files["animation"], "The predicted motion"
                                                    + (" (the reference as a ghost)" if reference is not None else ""))]))
    sections.append(Section("The motion", [_motion_table(traj, problem)]))
    links = {p.name: p.name for k, p in files.items() if k != "report"}
    sections.append(Section("Files", [Links(links, "data files beside this report; trajectory.csv has every sample")]))
    return sections


def _motion_table(traj: Trajectory, problem) -> Table:
    """Coordinates and torques at a few evenly spaced times: a table that fits the page."""
    coords = [c for c in traj.meta.get("coordinates", []) if c in traj]
    cols = (coords + [f"tau_{c}" for c in problem.coordinates if f"tau_{c}" in traj])[:MOTION_TABLE_MAX_COLUMNS - 1]
    idx = np.unique(np.linspace(0, len(traj.time) - 1, MOTION_TABLE_ROWS).round().astype(int))
    head = ["time [s]"] + [f"{c} [{traj.units.get(c, '')}]" for c in cols]
    rows = [[float(traj.time[i])] + [float(traj[c][i]) for c in cols] for i in idx]
    return Table(head, rows, f"{len(idx)} of {len(traj.time)} samples (every sample in trajectory.csv)")
