"""The thesis's Chapter 5 prediction tasks, built from the monolithic reference.

Free fall (``free_fall_problem``): the two-link + spring-mass-damper system
from one of the thesis's initial positions.  The start state and the
waypoints come from the monolithic free fall (CVODES, rtol 1e-12), as the
thesis took them from SimMechanics: ``q`` at 0.3, 0.5 and 0.9 s and ``q̇`` at
0.9 s; the vertical case holds ``θ = (−π/2, 0)`` at rest at 0 and 0.9 s.
The free fall meets every constraint with zero torque, so it is the unique
minimum-effort motion: prediction must recover it.  ``objective="track"``
follows the reference motion instead (follow-mocap, §5.3.3) from the start
state alone, with a small effort term (weight :data:`TRACK_EFFORT_WEIGHT`)
as regularisation: tracking alone is ill-posed in direct collocation (a
zig-zag of the accelerations between samples is nearly invisible in θ and
grows without bound), and since the free fall has zero torque the effort
term does not bias the recovered motion.

Chain lift (``chain_lift_problem``): the same task on an N-link chain with
the arm's total length and mass, in 1.5 s: the scaling benchmark's problem.

Lift (``lift_problem``): from hanging (``θ1 = −π/2, θ2 = 0``) to horizontal
(``θ = 0``), at rest at both ends, in 0.9 s, at minimum effort, carrying the
equipment (which starts in static equilibrium, at rest).

:func:`deviations` compares a prediction with the reference.
"""

from __future__ import annotations

import numpy as np

from equipoise.system.assembly import System, assemble
from equipoise.cases import INITIAL_ANGLES, get_case
from equipoise.cases.builtin import SMD_PARAMETERS
from equipoise.equipment.types import SpringMassDamper
from equipoise.results.compare import compare
from equipoise.results.trajectory import Trajectory
from equipoise.simulation.run import simulate
from equipoise.prediction.mocap import MotionData
from equipoise.prediction.objectives import Effort, Tracking
from equipoise.prediction.problem import PredictionProblem, StateTarget, equipment_state_from

HORIZON = 0.9
WAYPOINT_TIMES = (0.3, 0.5, 0.9)
TASKS = ("free-fall", "lift")
TRACK_EFFORT_WEIGHT = 1e-6  # (rad² s) per (N²·m²·s): regularisation of follow-mocap


def reference_free_fall(system: System, x0, *, horizon: float = HORIZON, dt: float = 1e-3) -> Trajectory:
    """The monolithic free fall (zero torque) on ``[0, horizon]``, sampled every ``dt``."""
    return simulate(system, x0, t_end=horizon, dt=dt, method="reference")


def _at(traj: Trajectory, name: str, t: float) -> float:
    i = int(np.argmin(np.abs(traj.time - t)))
    if abs(traj.time[i] - t) > 1e-9:
        raise ValueError(f"the reference has no sample at t = {t} s")
    return float(traj[name][i])


def free_fall_problem(system: System, x0, reference: Trajectory, *, variant: str | None = None,
                      objective: str = "effort", horizon: float = HORIZON) -> PredictionProblem:
    """The free-fall recovery problem of the module docstring, from ``reference``."""
    names = system.primary.coordinate_names
    m = system.primary.nq
    x0 = np.asarray(x0, float)
    n = system.nq
    start = StateTarget(0.0, dict(zip(names, x0[:m])), dict(zip(names, x0[n:n + m])))
    eq0 = equipment_state_from(system, x0)
    if objective == "track":
        data = MotionData(reference.time, {c: reference[c] for c in names}, False, "monolithic reference")
        objectives = (Tracking(data, tuple(names)), Effort(weight=TRACK_EFFORT_WEIGHT))
        return PredictionProblem(system, horizon, objectives, initial=start,
                                 equipment_initial=eq0, name=f"follow-mocap ({variant or system.model.name})")
    if objective != "effort":
        raise ValueError(f"objective must be 'effort' or 'track', got '{objective}'")
    if variant == "vertical":
        final = StateTarget(horizon, dict(zip(names, x0[:m])), {c: 0.0 for c in names})
        return PredictionProblem(system, horizon, (Effort(),), initial=start, final=final, equipment_initial=eq0,
                                 name="free fall (vertical)")
    way = [StateTarget(t, {c: _at(reference, c, t) for c in names}) for t in WAYPOINT_TIMES if t < horizon]
    final = StateTarget(horizon, {c: _at(reference, c, horizon) for c in names},
                        {c: _at(reference, c + "_dot", horizon) for c in names})
    return PredictionProblem(system, horizon, (Effort(),), initial=start, waypoints=tuple(way), final=final,
                             equipment_initial=eq0, name=f"free fall ({variant or system.model.name})")


def thesis_free_fall(variant: str, *, objective: str = "effort", dt: float = 1e-3):
    """``(problem, reference)`` for the two-link + SMD case from ``variant``'s initial position."""
    if variant not in INITIAL_ANGLES:
        raise KeyError(f"unknown initial position '{variant}'; choose one of {', '.join(INITIAL_ANGLES)}")
    case = get_case("two-link-smd", variant)
    ref = reference_free_fall(case.system, case.x0, dt=dt)
    return free_fall_problem(case.system, case.x0, ref, variant=variant, objective=objective), ref


def lift_system(*, mass: float | None = None, k: float | None = None, c: float | None = None) -> System:
    """The two-link arm (Table 3-1) with a spring-mass-damper of the given (default: thesis) parameters."""
    base = get_case("two-link-smd", "vertical").system
    p = dict(SMD_PARAMETERS)
    p.update({key: val for key, val in (("mass", mass), ("k", k), ("c", c)) if val is not None})
    return assemble(base.primary, [SpringMassDamper("smd", "tip2", **p)])


def lift_problem(system: System | None = None, *, horizon: float = HORIZON) -> PredictionProblem:
    """The lift task of the module docstring."""
    system = system or lift_system()
    names = system.primary.coordinate_names
    q0 = {names[0]: -np.pi / 2, **{c: 0.0 for c in names[1:]}}
    rest = {c: 0.0 for c in names}
    return PredictionProblem(system, horizon, (Effort(),), initial=StateTarget(0.0, q0, rest),
                             final=StateTarget(horizon, {c: 0.0 for c in names}, rest),
                             equipment_initial="equilibrium", name="lift")


CHAIN_HORIZON = 1.5


def chain_system(n_links: int, *, length: float = 2.1, mass: float = 2.0) -> System:
    """A planar chain of ``n_links`` equal rods (the thesis arm's total length and mass) with the
    thesis's spring-mass-damper at its tip, sliding along the last link."""
    if int(n_links) != n_links or n_links < 1:
        raise ValueError(f"n_links must be a positive integer, got {n_links}")
    n = int(n_links)
    from equipoise.model.builders import planar_chain

    prim = planar_chain([length / n] * n, [mass / n] * n, name=f"chain{n}")
    return assemble(prim, [SpringMassDamper("smd", f"tip{n}", **SMD_PARAMETERS)])


def chain_lift_problem(n_links: int, *, horizon: float = CHAIN_HORIZON, **chain) -> PredictionProblem:
    """The lift on an ``n_links`` chain (:func:`chain_system`): hanging to horizontal, at rest at both
    ends, in ``horizon`` s, at minimum effort, the equipment starting in static equilibrium."""
    return lift_problem(chain_system(n_links, **chain), horizon=horizon)


def deviations(pred: Trajectory, ref: Trajectory) -> dict[str, float]:
    """Maximum deviations of a prediction from a reference, on the prediction's grid.

    Built on :func:`equipoise.results.compare.compare` (the reference is taken
    as is where the times coincide, else interpolated by a cubic spline).
    Keys: ``max_abs_theta_error_rad`` and ``max_abs_theta_dot_error_rad_s``
    (body coordinates), ``max_abs_<coord>_error`` and ``..._dot_error`` for
    every equipment coordinate, ``max_abs_force_error_N`` (equipment force
    components), ``max_abs_tau_Nm`` (the prediction's torques).
    """
    coords = pred.meta.get("coordinates") or [n for n in pred.names if n + "_dot" in pred.columns]
    body = [c for c in coords if "." not in c]
    equip = [c for c in coords if "." in c]
    forces = [n for n in pred.names if n.rsplit(".", 1)[-1] in ("Fx", "Fy", "Fz") and n in ref]
    names = body + [c + "_dot" for c in body] + [n for c in equip for n in (c, c + "_dot")] + forces
    err = {e.quantity: e.max_abs_error for e in compare(pred, ref, names)}
    out = {"max_abs_theta_error_rad": max((err[c] for c in body), default=0.0),
           "max_abs_theta_dot_error_rad_s": max((err[c + "_dot"] for c in body), default=0.0)}
    for c in equip:
        out[f"max_abs_{c}_error"], out[f"max_abs_{c}_dot_error"] = err[c], err[c + "_dot"]
    if forces:
        out["max_abs_force_error_N"] = max(err[f] for f in forces)
    taus = [n for n in pred.names if n.startswith("tau_")]
    out["max_abs_tau_Nm"] = max((float(np.max(np.abs(pred[n]))) for n in taus), default=0.0)
    return out
