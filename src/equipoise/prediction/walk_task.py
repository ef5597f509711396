"""One walking step, with or without a backpack: sagittal, floating base, two legs, periodic.

The body is the sagittal de Leva model with both legs
(:func:`equipoise.model.human.human` with ``legs="both"``, ``base="floating"``):
the pelvis moves on ``pelvis_tx, pelvis_ty, pelvis_tilt`` with no actuator, and
every other joint is driven.  One step is half a gait cycle on a fixed contact
schedule: single support on the right foot for the whole step, the left foot
swinging from just behind to one step length ahead.

* Stance: the right foot lies flat on the floor, its heel at its standing
  place (:class:`~equipoise.prediction.point_contact.PointContacts` on
  ``heel_r`` and ``toe_r``: the points do not move, the ground only pushes,
  friction pyramid ``μ =`` :data:`FRICTION`), the contact forces decision
  variables entering as ``Q = Jᵀ F``.
* Swing: the left heel and toe stay above the floor at every sample, and at
  least :data:`CLEARANCE` above it at mid-step.
* Periodicity by symmetry: the final state is the initial one with the legs
  swapped (``hip_r ↔ hip_l``, knees and ankles likewise) and the pelvis
  :data:`SPEED_M_S` × duration further forward; rates likewise.  This makes the
  left foot leave the floor at ``t = 0`` and land flat one step ahead at the
  end, both at rest (the right foot's stance, mirrored), so weight passes from
  foot to foot in an instant: the step has no double support, a
  simplification of real gait's ~10 % of the cycle on both feet.
* Minimum effort ``Σ∫ tau² dt`` over the driven joints, plus
  :data:`ACCELERATION_WEIGHT` ``Σ∫ a²`` to damp the light arms and head (as
  in the box lift) and :data:`BASE_ACCELERATION_WEIGHT` ``Σ∫ a²`` over the
  pelvis's three coordinates: the contact forces cost nothing, and without it
  they (and the pelvis's accelerations, by Newton) alternate between
  Hermite-Simpson's nodes and midpoints, thousands of newtons apart, a
  pattern the collocation's quadrature cannot see; joints within anatomical
  ranges (:data:`JOINT_LIMITS`).

Backpack (``equipment="backpack"``): :data:`BACKPACK_KG` on the ``human-stand``
case's 2D spring-damper at ``back`` (``k``, damping ratio and rest offset as
there), in simultaneous coupling; its state is periodic too and its start is
the optimiser's (``equipment_initial="free"``).

:func:`step_guess` starts the solver from a plausible initial pose (both feet
flat, one step apart) interpolated to its mirror image, the swing knee bent
at mid-step.  :func:`predict_step` solves it.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from equipoise.cases.human_stand import BACKPACK, backpack_damping
from equipoise.dynamics import kernel as K
from equipoise.equipment.types import PointMassSpring
from equipoise.model.human import human
from equipoise.results.trajectory import Trajectory
from equipoise.system.assembly import System, assemble
from equipoise.prediction.constraints import CoordinateRange, PathConstraint, PathContext
from equipoise.prediction.objectives import Acceleration, Effort
from equipoise.prediction.point_contact import PointContacts
from equipoise.prediction.problem import Periodic, PredictionProblem

HEIGHT_M, MASS_KG = 1.78, 75.0
SPEED_M_S = 1.2
STEP_S = 0.55  # s: half a gait cycle at a comfortable cadence (~109 steps per minute)
BACKPACK_KG = 20.0
FRICTION = 0.8
CLEARANCE = 0.02  # m: the swinging heel and toe at mid-step
STEP_INTERVALS = 16
ACCELERATION_WEIGHT = 1e-4  # (N·m)² per (rad/s²)²: a regulariser, a few % of the effort
BASE_ACCELERATION_WEIGHT = 1.0  # (N·m)² per (m/s²)² or (rad/s²)²: see the module docstring; ~5 % of the objective
BASE = ("pelvis_tx", "pelvis_ty", "pelvis_tilt")
LEG_JOINTS = ("hip", "knee", "ankle")
JOINT_LIMITS = {  # rad: anatomical ranges (flexion positive; the ankle's is dorsiflexion)
    "pelvis_tilt": (-0.5, 0.5), "lumbar": (-0.3, 0.8), "neck": (-0.5, 0.5), "shoulder": (-0.8, 1.5),
    "elbow": (0.0, 2.4), "wrist": (-0.7, 0.7),
    **{f"{j}_{s}": lim for s in "rl" for j, lim in (("hip", (-0.6, 1.2)), ("knee", (0.0, 1.6)),
                                                     ("ankle", (-0.6, 0.6)))}}
EQUIPMENT = ("none", "backpack")


def step_system(*, equipment="none", height: float = HEIGHT_M, mass: float = MASS_KG, sex: str = "male",
                backpack_kg: float = BACKPACK_KG) -> System:
    """The two-legged sagittal body on a floating pelvis with ``equipment`` (``none``, ``backpack`` or a
    list of items)."""
    body = human(height=height, mass=mass, sex=sex, plane="sagittal", base="floating", legs="both")
    if not isinstance(equipment, str):
        return assemble(body, list(equipment))
    if equipment not in EQUIPMENT:
        raise ValueError(f"equipment must be one of {', '.join(EQUIPMENT)} or a list of items, got '{equipment}'")
    items = []
    if equipment == "backpack":
        k = BACKPACK["k"]
        items.append(PointMassSpring("backpack", "back", mass=backpack_kg, k=k,
                                     c=backpack_damping(backpack_kg, k, BACKPACK["zeta"]), dims=2,
                                     rest=BACKPACK["rest"]))
    return assemble(body, items)


def mirror_map() -> dict[str, str]:
    """Right and left leg coordinates swapped, both ways."""
    out = {}
    for j in LEG_JOINTS:
        out[f"{j}_r"], out[f"{j}_l"] = f"{j}_l", f"{j}_r"
    return out


class SwingClearance(PathConstraint):
    """The swinging foot's ``sites`` at least ``lower`` (m) above the floor ``y = 0``, at every sample
    (``times=None``) or only at the samples at ``times``."""

    def __init__(self, sites, lower: float, *, times=None, label: str = "swing clearance"):
        self.sites, self.lower, self.times, self.label = tuple(sites), float(lower), times, label

    def expression(self, ctx: PathContext) -> ca.SX:
        body = ctx.system.primary
        kins = K.sites_kinematics(body, K.forward_kinematics(body, ctx.q_body), self.sites)
        return ca.vertcat(*[k.p_WS[1] for k in kins])

    def bounds(self):
        n = len(self.sites)
        return np.full(n, self.lower), np.full(n, np.inf)

    def problems(self, problem) -> list[str]:
        out = super().problems(problem)
        have = {s.name for s in problem.system.primary.sites}
        return out + [f"constraints.{self.label}: no body site '{s}'" for s in self.sites if s not in have]


def step_problem(system: System | None = None, *, speed: float = SPEED_M_S, duration: float = STEP_S,
                 friction: float = FRICTION, name: str = "walking step") -> PredictionProblem:
    """The step of the module docstring on ``system`` (default :func:`step_system`)."""
    system = system or step_system()
    if not (np.isfinite(speed) and speed > 0 and np.isfinite(duration) and duration > 0):
        raise ValueError(f"speed and duration must be finite and > 0, got {speed} m/s, {duration} s")
    names = system.primary.coordinate_names
    limits = {c: JOINT_LIMITS[c] for c in names if c in JOINT_LIMITS}
    swing = ("heel_l", "toe_l")
    constraints = (CoordinateRange({c: v for c, v in limits.items()}),
                   SwingClearance(swing, 0.0),
                   SwingClearance(swing, CLEARANCE, times=(0.5 * duration,), label="mid-step clearance"))
    return PredictionProblem(
        system, duration,
        (Effort(), Acceleration(ACCELERATION_WEIGHT),
         Acceleration(BASE_ACCELERATION_WEIGHT, label="base acceleration", coordinates=BASE)), joint_limits=limits,
        equipment_initial="free", path_constraints=constraints, name=name,
        contacts=PointContacts(("heel_r", "toe_r"), unactuated=BASE, friction=friction),
        periodic=Periodic(mirror_map(), {"pelvis_tx": speed * duration}))


def step_length(problem: PredictionProblem) -> float:
    """The distance the pelvis advances over the step (m)."""
    return problem.periodic.shift["pelvis_tx"]


def initial_pose(problem: PredictionProblem, *, knee: float = 0.15) -> dict[str, float]:
    """Both feet flat on the floor, the right heel at its standing place and the left foot one step behind,
    the knees bent by ``knee`` (rad): the pose at ``t = 0`` of :func:`step_guess` (Gauss-Newton on the
    feet's positions)."""
    body = problem.system.primary
    names = body.coordinate_names
    L = step_length(problem)
    P = problem.contacts.points_W(body)  # heel_r, toe_r at the standing pose
    unknown = ["pelvis_tx", "pelvis_ty", "hip_r", "ankle_r", "hip_l", "ankle_l"]
    q = ca.SX.sym("q", len(names))
    kins = K.sites_kinematics(body, K.forward_kinematics(body, q), ("heel_r", "toe_r", "heel_l", "toe_l"))
    res = ca.vertcat(kins[0].p_WS[0] - P[0, 0], kins[0].p_WS[1], kins[1].p_WS[1],
                     kins[2].p_WS[0] - (P[0, 0] - L), kins[2].p_WS[1], kins[3].p_WS[1])
    idx = [names.index(c) for c in unknown]
    f = ca.Function("r", [q], [res, ca.jacobian(res, q)[:, idx]])
    x = np.zeros(len(names))
    x[names.index("knee_r")] = x[names.index("knee_l")] = knee
    x[names.index("pelvis_tx")] = -0.5 * L
    for _ in range(30):
        r, J = (np.asarray(v, float) for v in f(x))
        r = r.ravel()
        if np.max(np.abs(r)) < 1e-12:
            break
        x[idx] -= np.linalg.lstsq(J, r, rcond=None)[0]
    return dict(zip(names, x))


def step_guess(problem: PredictionProblem, *, samples: int = 41, swing_knee: float = 0.6) -> Trajectory:
    """:func:`initial_pose` interpolated linearly to its mirror image one step ahead, the swinging knee bent
    by up to ``swing_knee`` (rad) at mid-step; the equipment still at its rest offset."""
    system = problem.system
    T = problem.horizon
    t = np.linspace(0.0, T, samples)
    q0 = initial_pose(problem)
    per = problem.periodic
    qT = {c: q0[per.swap.get(c, c)] + per.shift.get(c, 0.0) for c in q0}
    bump, dbump = np.sin(np.pi * t / T), np.pi / T * np.cos(np.pi * t / T)
    cols = {}
    for c in system.primary.coordinate_names:
        a, b = q0[c], qT[c]
        cols[c] = a + (b - a) * t / T
        cols[c + "_dot"] = np.full(samples, (b - a) / T)
        if c == "knee_l":
            cols[c] = cols[c] + swing_knee * bump
            cols[c + "_dot"] = cols[c + "_dot"] + swing_knee * dbump
        cols[c + "_ddot"] = np.gradient(cols[c + "_dot"], t)
    for c in system.coordinate_names[system.primary.nq:]:
        cols[c], cols[c + "_dot"], cols[c + "_ddot"] = (np.zeros(samples) for _ in range(3))
    return Trajectory(t, cols, {}, {"guess": "mirrored stance"})


def predict_step(problem: PredictionProblem, *, intervals: int = STEP_INTERVALS, guess=None, solver=None,
                 on_iteration=None, output_times=None):
    """Solve ``problem`` by Hermite-Simpson collocation on ``intervals`` with interpolated midpoint controls
    from ``guess`` (default :func:`step_guess`; another step's trajectory, such as the solution without the
    pack, is a start that helps compare two runs in one basin).  ``output_times``: as
    :func:`~equipoise.prediction.solve.predict`'s."""
    from equipoise.prediction.collocation import HermiteSimpson
    from equipoise.prediction.solve import predict

    if intervals % 2:
        raise ValueError(f"intervals must be even (mid-step is a node), got {intervals}")
    return predict(problem, transcription=HermiteSimpson(intervals=intervals, interpolate_controls=True),
                   guess=step_guess(problem) if guess is None else guess, solver=solver,
                   on_iteration=on_iteration, explore=None, output_times=output_times)
