"""Human tasks with equipment: the box lift, standing on the ground.

Box lift (:func:`box_lift_problem`): the sagittal de Leva body
(:func:`equipoise.model.human.human`, feet on the ground: ``base="feet"``)
lifts a box held in the hands (a :class:`~equipoise.equipment.types.RigidPayload`
at the ``hand`` site, its centre at the grip) from ``0.2`` m to ``1.0`` m high in
``1.5`` s, at rest at both ends (``v = 0``), at minimum effort ``Σ∫ tau² dt`` (or, with
``normalized=True``, each torque divided by the joint's strength
:data:`STRENGTH_NM`), plus :data:`ACCELERATION_WEIGHT` ``Σ∫ a²``: without it the
light arms, wrist and neck, which cost almost no torque to move, chatter
between samples (tens of rad/s, even at 60 intervals).  For the same reason
the joints stay within their ranges at every sample (midpoints too) and
below :data:`MAX_RATE`.  The hands start at :data:`BOX_START` and end at
:data:`BOX_END` (world ``x, y``: ahead of the ankle, above the floor); how the
body gets there, and in what posture it starts, the optimiser chooses.  The
ground holds the feet (:class:`~equipoise.prediction.contact.GroundContact`:
unilateral, friction ``μ = 0.8``, centre of pressure between heel and toe).
Joints stay in anatomical ranges (:data:`JOINT_LIMITS`), the hands
:data:`BOX_AHEAD` ahead of the belly (``pelvis_belt``) and the head above
:data:`HEAD_ABOVE` of stature (a planar chain has no collisions: without it the
trunk would fold down through the thighs, and the box would swing through the trunk).
The ends are not also held static (``a = 0``, :class:`~equipoise.prediction.constraints.StillAt`): in
collocation the acceleration is a control, and a control fixed at one instant has no continuous
counterpart; the optimum then converged at first order under grid refinement (the constraint's effect
shrinks with the first interval) and the 20-interval effort came out 2.5 % high.  Without it the
objective converges at the transcription's order.

Equipment (``equipment=``, besides the box; a given item named ``box`` replaces it):
``"none"``, ``"backpack"`` (15 kg on a 2D
spring-damper at ``back``, 0.10 m behind it, ``k = 4000`` N/m, damping ratio
0.1, the ``human-stand`` case's pack, starting at rest in static equilibrium
in the start posture the optimiser finds: ``equipment_initial="rest"``) or a
list of :class:`~equipoise.equipment.base.Equipment` items.

Helmet head turn (:func:`head_turn_problem`): the 3D body rooted at the
pelvis (:func:`helmet_system`; ``body="human-urdf"``: example-robot-data's
36-DOF ``human.urdf``, its neck ``middle_cervical_*``) turns its head by 90° (``neck_rotation``) in
0.6 s, from standing at rest to rest, with no helmet, a 1.5 kg helmet whose
centre of mass sits 5 cm in front of the head's (a rigid payload at
``head_top``), or that helmet with a 0.3 kg device on a 3D spring mount.

Two strategies are local minima of the lift: *squat* (knees bent, trunk
upright) and *stoop* (knees straight, trunk bent).  :func:`strategy_guess`
gives a start for each; :func:`predict_lift` solves from both (one NLP, the
starts side by side: :mod:`equipoise.prediction.starts`) and reports both.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import casadi as ca
import numpy as np

from equipoise.cases.human_stand import BACKPACK, backpack_damping
from equipoise.equipment.types import PointMassSpring, RigidPayload
from equipoise.model.human import human
from equipoise.results.trajectory import Trajectory
from equipoise.system.assembly import System, assemble
from equipoise.dynamics import kernel as K
from equipoise.prediction.constraints import CoordinateRange, SiteAhead, SiteHeight, SitePosition
from equipoise.prediction.contact import GroundContact
from equipoise.prediction.objectives import Acceleration, Effort
from equipoise.prediction.point_contact import PointContacts
from equipoise.prediction.problem import PredictionProblem, StateTarget
from equipoise.prediction.solve import SolverOptions

HEIGHT_M, MASS_KG = 1.78, 75.0
BOX_KG = 10.0
LIFT_S = 1.5
BOX_START = (0.35, 0.20)  # m: hands ahead of the ankle, above the floor
BOX_END = (0.30, 1.00)
FRICTION = 0.8
JOINT_LIMITS = {  # rad: anatomical ranges (flexion positive; the ankle's is dorsiflexion)
    "ankle": (-0.6, 0.7), "knee": (0.0, 2.4), "hip": (-0.3, 2.0), "lumbar": (-0.3, 0.8),
    "neck": (-0.5, 0.5), "shoulder": (0.0, 2.5), "elbow": (0.0, 2.6), "wrist": (-0.7, 0.7)}
MAX_RATE = 8.0  # rad/s at every sample: a brisk lift's joint speeds stay below ~5 rad/s
BOX_AHEAD = 0.15  # m: the hands (the box's centre) stay this far ahead of the belly: half a 0.3 m box
HEAD_ABOVE = 0.45  # fraction of stature: the head stays above it, so the trunk cannot fold through the thighs
STRENGTH_NM = {  # N·m, both sides together: order-of-magnitude peak strengths, for normalised effort only
    "ankle": 300.0, "knee": 400.0, "hip": 400.0, "lumbar": 300.0, "neck": 60.0,
    "shoulder": 200.0, "elbow": 150.0, "wrist": 40.0}
EQUIPMENT = ("none", "backpack")
ACCELERATION_WEIGHT = 1.0  # (N·m)² per (rad/s²)²: a regulariser, a few % of the lift's objective
STRATEGIES = {  # start and end postures of the guesses (rad), joints in model order
    "squat": {"ankle": 0.55, "knee": 1.9, "hip": 1.9, "lumbar": 0.2, "shoulder": 0.35, "elbow": 0.0},
    "stoop": {"ankle": 0.15, "knee": 0.15, "hip": 1.6, "lumbar": 0.6, "shoulder": 0.9, "elbow": 0.0},
}
STAND_WITH_BOX = {"shoulder": 0.6, "elbow": 1.1}


def backpack(site: str = "back", *, mass: float = BACKPACK["mass"]) -> PointMassSpring:
    """The ``human-stand`` case's backpack: a point mass on a 2D spring-damper at ``site``."""
    k = BACKPACK["k"]
    return PointMassSpring("backpack", site, mass=mass, k=k, c=backpack_damping(mass, k, BACKPACK["zeta"]),
                           dims=2, rest=BACKPACK["rest"])


def lift_system(*, equipment="none", height: float = HEIGHT_M, mass: float = MASS_KG, sex: str = "male",
                box_kg: float = BOX_KG, base: str = "feet") -> System:
    """The sagittal body on its feet with the box in its hands and ``equipment`` (see the module docstring).

    ``base="floating"``: the pelvis floats and the feet stand on contact points
    (:class:`~equipoise.prediction.point_contact.PointContacts`, in :func:`box_lift_problem`)."""
    body = human(height=height, mass=mass, sex=sex, plane="sagittal", base=base)
    if isinstance(equipment, str):
        if equipment not in EQUIPMENT:
            raise ValueError(f"equipment must be one of {', '.join(EQUIPMENT)} or a list of items, got '{equipment}'")
        extra = [backpack()] if equipment == "backpack" else []
    else:
        extra = list(equipment)
    # an item named "box" among the given ones is the box (a scenario file of the whole system)
    box = [] if box_kg <= 0 or any(e.name == "box" for e in extra) else [RigidPayload("box", "hand", mass=box_kg)]
    return assemble(body, box + extra)


def box_lift_problem(system: System | None = None, *, horizon: float = LIFT_S, start=BOX_START, end=BOX_END,
                     normalized: bool = False, friction: float = FRICTION, name: str = "box lift") -> PredictionProblem:
    """The box lift of the module docstring on ``system`` (default :func:`lift_system`)."""
    system = system or lift_system()
    names = system.primary.coordinate_names
    rest = {c: 0.0 for c in names}
    limits = {c: JOINT_LIMITS[c] for c in names if c in JOINT_LIMITS}
    strength = {c: STRENGTH_NM[c] for c in names if c in STRENGTH_NM} if normalized else {}
    standing = ca.DM.zeros(len(names))
    stature = float(np.asarray(ca.DM(K.site_kinematics(system.primary, "head_top", standing).p_WS)).ravel()[1])
    floating = system.primary.joints[0].kind != "fixed"
    ground = () if floating else (GroundContact(friction=friction),)
    constraints = (*ground,
                   CoordinateRange(limits, max_rate=MAX_RATE, rate_coordinates=names),
                   SiteHeight("head_top", HEAD_ABOVE * stature),
                   SiteAhead("hand", "pelvis_belt", BOX_AHEAD),
                   SitePosition("hand", 0.0, {"x": start[0], "y": start[1]}, label="hands at the start"),
                   SitePosition("hand", horizon, {"x": end[0], "y": end[1]}, label="hands at the end"))
    objectives = (Effort(normalized=normalized), Acceleration(ACCELERATION_WEIGHT / (STRENGTH_NM["hip"] ** 2
                                                                                     if normalized else 1.0)))
    return PredictionProblem(system, horizon, objectives, initial=StateTarget(0.0, {}, rest),
                             final=StateTarget(horizon, {}, rest), joint_limits=limits, torque_limits=strength,
                             equipment_initial="rest", path_constraints=constraints, name=name,
                             contacts=PointContacts(("heel", "toe"), friction=friction) if floating else None)


def strategy_guess(problem: PredictionProblem, strategy: str, *, samples: int = 61) -> Trajectory:
    """A start for ``strategy`` (``squat`` or ``stoop``): from its posture to standing, a smooth blend.

    The equipment is held at its initial state; the torques follow by inverse dynamics in the solver.
    """
    if strategy not in STRATEGIES:
        raise ValueError(f"strategy must be one of {', '.join(STRATEGIES)}, got '{strategy}'")
    system = problem.system
    T = problem.horizon
    t = np.linspace(0.0, T, samples)
    s = 0.5 - 0.5 * np.cos(np.pi * t / T)  # at rest at both ends
    ds = 0.5 * np.pi / T * np.sin(np.pi * t / T)
    dds = 0.5 * (np.pi / T) ** 2 * np.cos(np.pi * t / T)
    cols = {}
    x0 = problem.equipment_x0()
    for c in system.primary.coordinate_names:
        a, b = STRATEGIES[strategy].get(c, 0.0), STAND_WITH_BOX.get(c, 0.0)
        cols[c], cols[c + "_dot"], cols[c + "_ddot"] = a + (b - a) * s, (b - a) * ds, (b - a) * dds
    for e in system.equipment:
        sl = system.equipment_slice(e.name)
        for i, c in enumerate(system.coordinate_names[sl]):
            cols[c] = np.full(samples, x0[e.name][i])
            cols[c + "_dot"] = np.full(samples, x0[e.name][e.nq + i])
            cols[c + "_ddot"] = np.zeros(samples)
    return Trajectory(t, cols, {}, {"guess": strategy})


@dataclass(frozen=True, eq=False)
class LiftSolutions:
    """Each strategy's solution (or the error it ended in), and the best."""

    results: dict  # strategy -> PredictionResult or Exception
    best: str

    @property
    def result(self):
        return self.results[self.best]

    def summary(self) -> dict:
        out = {}
        for k, r in self.results.items():
            out[k] = ({"status": "failed", "error": str(r)} if isinstance(r, Exception) else
                      {"status": r.status, "objective": r.objective, "iterations": r.iterations,
                       "wall_time_s": r.wall_time_s})
        return {"best": self.best, "strategies": out}


def predict_lift(problem: PredictionProblem, *, strategies: Sequence[str] = ("squat", "stoop"),
                 transcription=None, solver=None, parallel: bool = True, on_iteration=None) -> LiftSolutions:
    """Solve ``problem`` from each strategy's start (:func:`strategy_guess`); the lowest objective is best.

    The NLP is built once and the starts solved side by side on the cores
    (:func:`~equipoise.prediction.starts.solve_starts`; ``parallel=False``: one
    after the other).  ``solver`` defaults to :data:`LIFT_SOLVER`."""
    from equipoise.prediction.collocation import HermiteSimpson
    from equipoise.prediction.starts import solve_starts

    tr = transcription or HermiteSimpson(intervals=LIFT_INTERVALS)
    results = solve_starts(problem, {s: strategy_guess(problem, s) for s in strategies}, transcription=tr,
                           solver=solver or LIFT_SOLVER, parallel=parallel, on_iteration=on_iteration)
    ok = {k: r for k, r in results.items() if not isinstance(r, Exception)}
    if not ok:
        raise next(iter(results.values()))
    return LiftSolutions(results, min(ok, key=lambda k: ok[k].objective))


LIFT_INTERVALS = 20
# IPOPT's adaptive barrier update: from the stoop start with the backpack the monotone one takes ~125
# iterations to the squat minimum, the adaptive one ~40 (and ~25 rather than ~37 from the squat start)
LIFT_SOLVER = SolverOptions(ipopt={"mu_strategy": "adaptive"})


def strategy_of(traj: Trajectory) -> str:
    """``squat`` where the knees start bent more than 0.8 rad, else ``stoop`` (the start posture's name)."""
    return "squat" if float(traj["knee"][0]) > 0.8 else "stoop"


def with_ground_reaction(system: System, traj: Trajectory) -> Trajectory:
    """``traj`` with ``ground.Fx``, ``ground.Fy`` (N), ``ground.Mz`` (N·m, about the world origin) and
    ``ground.cop_x`` (m) from :func:`~equipoise.prediction.contact.ground_reaction`."""
    from equipoise.prediction.contact import ground_reaction

    g = ground_reaction(system, traj)
    cols, units = dict(traj.columns), dict(traj.units)
    for k, u in (("Fx", "N"), ("Fy", "N"), ("Mz", "N·m"), ("cop_x", "m")):
        cols[f"ground.{k}"], units[f"ground.{k}"] = g[k], u
    return Trajectory(traj.time, cols, units, dict(traj.meta), status=traj.status)


# -- the helmet head turn -----------------------------------------------------------------------------
TURN_S = 0.6
TURN_RAD = np.pi / 2
HELMET_KG = 1.5
HELMET_AHEAD = 0.05  # m: the helmet's centre of mass ahead of the head's
DEVICE = {"mass": 0.3, "k": 2000.0, "zeta": 0.1, "ahead": 0.12}  # a helmet-mounted lamp on a sprung mount
HELMET_EQUIPMENT = ("none", "helmet", "helmet-device")
HELMET_INTERVALS = 15
TURN_ACCELERATION_WEIGHT = 1e-3  # (N·m)² per (rad/s²)²: the turn's torques are a few N·m, so a lighter touch


HELMET_BODIES = ("de-leva", "human-urdf")
# flexion, lateral bending, axial rotation: the de Leva body's neck, and human.urdf's cervical joints (its
# frames are ISB's: x forward, y up, z to the right, so flexion is about z and rotation about y)
NECK = {"de-leva": ("neck_flexion", "neck_bending", "neck_rotation"),
        "human-urdf": ("middle_cervical_Z", "middle_cervical_X", "middle_cervical_Y")}
HEAD = {"de-leva": ("head", "head_top"), "human-urdf": ("middle_head", "head_com")}  # the head's body, the helmet's site


def helmet_body(body: str = "de-leva", *, height: float | None = None, mass: float | None = None,
                sex: str | None = None):
    """The head turn's body: ``de-leva`` (the 3D de Leva body rooted at the pelvis, of ``height`` m and
    ``mass`` kg, default :data:`HEIGHT_M`, :data:`MASS_KG`, male) or ``human-urdf`` (example-robot-data's
    ``human.urdf``, 36 revolute coordinates, 74.71 kg as shipped, its pelvis welded, Y up, with a site
    ``head_com`` at the head's centre of mass; the ``humans`` extra)."""
    if body == "de-leva":
        return human(height=HEIGHT_M if height is None else height, mass=MASS_KG if mass is None else mass,
                     sex=sex or "male", plane="3d", base="pelvis")
    if body != "human-urdf":
        raise ValueError(f"body must be one of {', '.join(HELMET_BODIES)}, got '{body}'")
    given = [k for k, v in (("height", height), ("mass", mass), ("sex", sex)) if v is not None]
    if given:
        raise ValueError(f"height, mass and sex apply to the de Leva body only (given: {', '.join(given)}); "
                         "human.urdf is used as shipped")
    from equipoise.errors import PeerUnavailableError
    from equipoise.scenario.importer import load_model, shipped_human_urdf

    path = shipped_human_urdf()
    if path is None:
        raise PeerUnavailableError("human.urdf comes with example-robot-data: pip install 'equipoise[humans]'")
    from dataclasses import replace

    from equipoise.model.description import Site

    model = load_model(path, gravity=(0.0, -9.81, 0.0))  # URDF has no gravity; the file is Y-up
    head_body, site = HEAD["human-urdf"]
    com = model.bodies[model.body_index(head_body)].inertial.com
    return replace(model, sites=(*model.sites, Site(site, head_body, np.asarray(com, float))))


def body_kind(system: System) -> str:
    """``de-leva`` or ``human-urdf``: which of :data:`HELMET_BODIES` ``system``'s body is (by its neck)."""
    names = set(system.primary.coordinate_names)
    for kind, neck in NECK.items():
        if set(neck) <= names:
            return kind
    raise ValueError(f"{system.primary.name}: no neck coordinates of {' or '.join(HELMET_BODIES)} "
                     f"({', '.join(NECK['de-leva'])})")


def helmet_system(*, equipment="helmet", body: str = "de-leva", height: float | None = None,
                  mass: float | None = None, sex: str | None = None) -> System:
    """:func:`helmet_body` with ``equipment``: ``none``, ``helmet`` (a
    :class:`~equipoise.equipment.types.RigidPayload` of :data:`HELMET_KG` on the head, at ``head_top`` on
    the de Leva body, its centre :data:`HELMET_AHEAD` in front of the head's centre of mass) or
    ``helmet-device`` (also a point mass on a 3D spring-damper, :data:`DEVICE`, in front of the helmet), or a
    list of items."""
    model = helmet_body(body, height=height, mass=mass, sex=sex)
    if not isinstance(equipment, str):
        return assemble(model, list(equipment))
    if equipment not in HELMET_EQUIPMENT:
        raise ValueError(f"equipment must be one of {', '.join(HELMET_EQUIPMENT)} or a list of items, "
                         f"got '{equipment}'")
    head_body, site_name = HEAD[body]
    site = model.site(site_name)
    head = model.bodies[model.body_index(head_body)].inertial
    com_S = np.asarray(head.com, float) - np.asarray(site.p_BS, float) + [HELMET_AHEAD, 0.0, 0.0]
    items = []
    if equipment != "none":
        items.append(RigidPayload("helmet", site_name, mass=HELMET_KG, com=com_S))
    if equipment == "helmet-device":
        d = DEVICE
        items.append(PointMassSpring("device", site_name, mass=d["mass"], k=d["k"],
                                     c=backpack_damping(d["mass"], d["k"], d["zeta"]), dims=3,
                                     rest=com_S + [d["ahead"] - HELMET_AHEAD, 0.0, 0.0]))
    return assemble(model, items)


def head_turn_problem(system: System | None = None, *, horizon: float = TURN_S, angle: float = TURN_RAD,
                      name: str = "head turn") -> PredictionProblem:
    """Standing posture (every coordinate 0) to the head turned by ``angle`` about the neck's axis
    (``neck_rotation``; on ``human.urdf``, ``middle_cervical_Y``), in ``horizon`` s, at rest at both ends, at minimum effort with the
    acceleration regulariser of the lift; the equipment starts at rest (``equipment_initial="rest"``)."""
    system = system or helmet_system()
    names = system.primary.coordinate_names
    rest = {c: 0.0 for c in names}
    turn = NECK[body_kind(system)][2]
    final = {c: (angle if c == turn else 0.0) for c in names}
    objectives = (Effort(), Acceleration(TURN_ACCELERATION_WEIGHT))
    return PredictionProblem(system, horizon, objectives, initial=StateTarget(0.0, dict(rest), rest),
                             final=StateTarget(horizon, final, rest), equipment_initial="rest", name=name)
