"""The schema of scenario files: one pydantic model per section of the YAML document.

Pydantic checks the *form* only: types, shapes, required and unknown keys
(``extra="forbid"``, so a typo is an error) and finite numbers (``.nan`` and
``.inf`` are refused).  Checks of *values* that belong to one item (a mass
must be > 0, a stiffness >= 0, an axis non-zero) are each spec's
``problems()``, which returns ``(key path, message)`` pairs relative to the
item; checks across items (names, references, the tree, the initial state)
are in :mod:`equipoise.scenario.checks`, which also reuses
:func:`equipoise.model.description.check_model` for the built-in model checks.

Names (of bodies, joints, sites, equipment) are non-empty and contain no
``.``, which separates an item from its coordinates (``smd.r``), and nothing
a result file cannot hold (whitespace, ``/``, ``=``, ``,``, quotes,
backslashes: :mod:`equipoise.results.names`).

Every spec is frozen.  Numbers are SI (m, kg, kg·m², rad, N/m, N·s/m, N·m/rad, s).
"""

from __future__ import annotations

import re
from typing import Annotated, Literal, Union

import numpy as np
from pydantic import BaseModel, BeforeValidator, ConfigDict, Field

from equipoise.model.description import GRAVITY_Y_DOWN, inertia_problems

Problem = tuple[tuple, str]  # (key path relative to the item, message)

_NUMBER_TEXT = re.compile(r"\s*[-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?\s*")


def number_literal(x):
    """PyYAML reads ``1e-3`` (no dot, YAML 1.1) as a string: accept such number literals."""
    if isinstance(x, str) and _NUMBER_TEXT.fullmatch(x):
        return float(x)
    return x


def _as_tuple(x):
    return tuple(x) if isinstance(x, list) else x


def _sized(n: int):
    def convert(x):
        if isinstance(x, (list, tuple)) and len(x) != n:
            raise ValueError(f"expected {n} numbers, got {len(x)}")
        return tuple(number_literal(v) for v in x) if isinstance(x, (list, tuple)) else x
    return convert


def _matrix(x):
    if isinstance(x, (list, tuple)) and (len(x) != 3 or not all(isinstance(r, (list, tuple)) and len(r) == 3
                                                                  for r in x)):
        raise ValueError("expected a 3x3 matrix: 3 rows of 3 numbers")
    return tuple(tuple(number_literal(v) for v in r) for r in x) if isinstance(x, (list, tuple)) else x


def _inertia(x):
    """3 numbers (diagonal), 6 numbers ``[Ixx, Iyy, Izz, Ixy, Ixz, Iyz]`` or a 3×3 matrix."""
    if isinstance(x, (list, tuple)) and x and not isinstance(x[0], (list, tuple)):
        v = [number_literal(e) for e in x]
        if len(v) == 3:
            return ((v[0], 0.0, 0.0), (0.0, v[1], 0.0), (0.0, 0.0, v[2]))
        if len(v) == 6:
            xx, yy, zz, xy, xz, yz = v
            return ((xx, xy, xz), (xy, yy, yz), (xz, yz, zz))
        raise ValueError("expected 3 numbers (diagonal), 6 numbers [Ixx, Iyy, Izz, Ixy, Ixz, Iyz] "
                         f"or a 3x3 matrix, got {len(v)} numbers")
    return _matrix(x)


Number = Annotated[float, BeforeValidator(number_literal)]
Numbers = Annotated[tuple[Number, ...], BeforeValidator(_as_tuple)]
Vec3 = Annotated[tuple[float, float, float], BeforeValidator(_sized(3))]
Row = tuple[float, float, float]
Mat3 = Annotated[tuple[Row, Row, Row], BeforeValidator(_matrix)]
Inertia = Annotated[tuple[Row, Row, Row], BeforeValidator(_inertia)]
# '.' separates an item from its coordinates; the rest no result file can hold (results.names)
Name = Annotated[str, Field(min_length=1, pattern=r"^[^.\s/=,\"'\\\x00-\x1f\x7f]+$")]
ZERO3 = (0.0, 0.0, 0.0)
ZERO33 = (ZERO3, ZERO3, ZERO3)


CONFIG = ConfigDict(extra="forbid", strict=True, allow_inf_nan=False, frozen=True)


class Spec(BaseModel):
    """Base of every section: strict types, no unknown keys, finite numbers, frozen.

    ``problems()`` must tolerate ``None`` in any field: a field that failed the
    schema is ``None`` when the other fields' values are checked beside it.
    """

    model_config = CONFIG

    def problems(self) -> list[Problem]:
        """Value problems of this item alone, ``(key path, message)``."""
        return []


def positive(x: float | None, key: str) -> list[Problem]:
    return [] if x is None or x > 0 else [((key,), f"must be > 0, got {x}")]


def nonnegative(x: float | None, key: str) -> list[Problem]:
    return [] if x is None or x >= 0 else [((key,), f"must be >= 0, got {x}")]


def nonzero(v, key: str) -> list[Problem]:
    return [] if v is None or np.linalg.norm(v) > 1e-12 else [((key,), f"zero-length axis {list(v)}")]


def mass_and_inertia(mass, inertia) -> list[Problem]:
    """``mass > 0``; the inertia by :func:`~equipoise.model.description.inertia_problems` (as ``check_model``)."""
    p = positive(mass, "mass")
    if inertia is not None:
        p += [(("inertia",), m.split(": ", 1)[1]) for m in inertia_problems(np.array(inertia), "inertia")]
    return p


def rotation_rpy(rpy) -> np.ndarray:
    """``R = Rz(yaw) Ry(pitch) Rx(roll)``: the URDF convention (fixed axes x, then y, then z)."""
    r, p, y = rpy
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    Rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    Ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    Rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return Rz @ Ry @ Rx


class Rotated(Spec):
    """An optional orientation: ``rpy`` (rad, URDF convention) or a 3×3 ``rotation`` matrix."""

    rpy: Vec3 | None = None
    rotation: Mat3 | None = None

    @property
    def rotation_key(self) -> str:
        return "rpy" if self.rpy is not None else "rotation"

    def R(self) -> np.ndarray:
        if self.rpy is not None:
            return rotation_rpy(self.rpy)
        return np.eye(3) if self.rotation is None else np.array(self.rotation, float)

    def problems(self) -> list[Problem]:
        if self.rpy is not None and self.rotation is not None:
            return [(("rotation",), "give rpy or rotation, not both")]
        return []


# --- the primary model ---------------------------------------------------------------------------
class Limits(Spec):
    """Joint range (rad or m); an omitted bound is unlimited."""

    lower: Number | None = None
    upper: Number | None = None

    def bounds(self) -> tuple[float, float]:
        return (-np.inf if self.lower is None else self.lower, np.inf if self.upper is None else self.upper)


class PlanarChainSpec(Spec):
    """:func:`equipoise.model.planar_chain`: uniform rods, revolute joints about z, sites ``tip<i>``."""

    lengths: Numbers
    masses: Numbers
    joint_names: Annotated[tuple[Name, ...], BeforeValidator(_as_tuple)] | None = None
    body_names: Annotated[tuple[Name, ...], BeforeValidator(_as_tuple)] | None = None
    point_mass: bool = False
    limits: Limits | None = None
    damping: Numbers | None = None

    @property
    def n(self) -> int:
        return len(self.lengths)

    def names(self) -> tuple[tuple[str, ...], tuple[str, ...]]:
        """``(joint names, body names)`` with the builder's defaults."""
        n = self.n
        return (self.joint_names or tuple(f"theta{i + 1}" for i in range(n)),
                self.body_names or tuple(f"link{i + 1}" for i in range(n)))

    def problems(self) -> list[Problem]:
        p = []
        if self.lengths is not None:
            n = self.n
            if n == 0:
                p.append((("lengths",), "needs at least one link"))
            for key in ("masses", "joint_names", "body_names", "damping"):
                val = getattr(self, key)
                if val is not None and len(val) != n:
                    p.append(((key,), f"{len(val)} {key.replace('_', ' ')} for {n} lengths"))
        for key in ("lengths", "masses"):
            p += [((key, i), m) for i, x in enumerate(getattr(self, key) or ()) for _, m in positive(x, key)]
        return p

    def counts_ok(self) -> bool:
        return self.n > 0 and all(v is None or len(v) == self.n for v in
                                  (self.masses, self.joint_names, self.body_names, self.damping))


class BodySpec(Spec):
    """A rigid body: ``mass`` (kg), centre of mass ``com`` and ``inertia`` about it (body axes)."""

    name: Name
    mass: Number
    com: Vec3 = ZERO3
    inertia: Inertia = ZERO33

    def problems(self) -> list[Problem]:
        return mass_and_inertia(self.mass, self.inertia)


class Origin(Rotated):
    """Pose of a joint frame in its parent body's frame (``xyz`` in m)."""

    xyz: Vec3 = ZERO3


class SpringSpec(Spec):
    """``tau = -k (q - q0) - c v``."""

    k: Number = 0.0
    c: Number = 0.0
    q0: Number = 0.0


class JointSpec(Spec):
    """A joint from ``parent`` (a body, or ``world``) to ``child``; ``axis`` in the joint frame."""

    name: Name
    type: Literal["revolute", "prismatic", "fixed"]
    parent: Name
    child: Name
    axis: Vec3 = (0.0, 0.0, 1.0)
    origin: Origin = Origin()
    limits: Limits | None = None
    effort_limit: Number | None = None
    spring: SpringSpec | None = None

    def problems(self) -> list[Problem]:
        p = [(("origin",) + k, m) for k, m in (self.origin.problems() if self.origin else [])]
        if self.type == "fixed":
            p += [((key,), "a fixed joint has no coordinate; remove it")
                  for key in ("limits", "effort_limit", "spring") if getattr(self, key) is not None]
        if self.effort_limit is not None:
            p += positive(self.effort_limit, "effort_limit")
        return p


class SiteSpec(Rotated):
    """A named frame on ``body`` at ``pos`` (m, body frame): where equipment attaches."""

    name: Name
    body: Name
    pos: Vec3 = ZERO3


class HumanSpec(Spec):
    """:func:`equipoise.model.human.human`: a de Leva body (docs/humans.md)."""

    height: Number
    mass: Number
    sex: Literal["male", "female"]
    plane: Literal["sagittal", "3d"] = "sagittal"
    base: Literal["feet", "pelvis", "floating"] | None = None
    legs: Literal["lumped", "both"] = "lumped"


class ModelSpec(Spec):
    """The primary system: a ``planar_chain`` shorthand, a tree of ``bodies`` and ``joints``, a ``human``
    built from anthropometry, or a URDF/MJCF ``file`` (its path relative to the scenario file)."""

    name: Name | None = None
    gravity: Vec3 = GRAVITY_Y_DOWN
    human: HumanSpec | None = None
    file: str | None = None
    base: str | None = None
    drop: Annotated[tuple[str, ...], BeforeValidator(_as_tuple)] = ()
    planar_chain: PlanarChainSpec | None = None
    bodies: Annotated[tuple[BodySpec, ...], BeforeValidator(_as_tuple)] = ()
    joints: Annotated[tuple[JointSpec, ...], BeforeValidator(_as_tuple)] = ()
    sites: Annotated[tuple[SiteSpec, ...], BeforeValidator(_as_tuple)] = ()


# --- equipment -----------------------------------------------------------------------------------
class InitialSpec(Spec):
    """Initial coordinates ``q`` and velocities ``v`` by name; unlisted ones start at 0."""

    q: dict[str, Number] = Field(default_factory=dict)
    v: dict[str, Number] = Field(default_factory=dict)


class EquipmentSpec(Spec):
    """Common keys of every item: ``name``, ``site`` and an optional ``initial`` state."""

    name: Name
    site: Name
    initial: InitialSpec | None = None

    def coordinates(self) -> tuple[str, ...] | None:
        """The item's own coordinate names (the joints of its subtree); ``None`` if not known."""
        return ()

    def parameters(self) -> dict:
        """Keyword arguments of the equipment type's constructor."""
        return self.model_dump(exclude={"type", "name", "site", "initial"})

    def _rates(self, *keys: str) -> list[Problem]:
        p = positive(self.mass, "mass")
        for key in keys:
            val = getattr(self, key)
            for i, x in enumerate(val if isinstance(val, tuple) else (val,)):
                p += [((key, i) if isinstance(val, tuple) and len(val) > 1 else k, m)
                      for k, m in nonnegative(x, key)]
        return p


class SpringMassDamperSpec(EquipmentSpec):
    """:class:`equipoise.SpringMassDamper`: a point mass on a spring-damper along ``axis``."""

    type: Literal["spring-mass-damper"]
    mass: Number
    k: Number
    c: Number
    r0: Number = 0.0
    axis: Vec3 = (1.0, 0.0, 0.0)

    def coordinates(self) -> tuple[str, ...]:
        return ("r",)

    def problems(self) -> list[Problem]:
        return self._rates("k", "c") + nonzero(self.axis, "axis")


class PointMassSpringSpec(EquipmentSpec):
    """:class:`equipoise.PointMassSpring`: a point mass on a 2D/3D spring-damper (``k``, ``c`` scalar or per axis)."""

    type: Literal["point-mass-spring"]
    mass: Number
    k: Annotated[tuple[Number, ...], BeforeValidator(lambda x: _as_tuple(x) if isinstance(x, list) else (x,))]
    c: Annotated[tuple[Number, ...], BeforeValidator(lambda x: _as_tuple(x) if isinstance(x, list) else (x,))]
    dims: Literal[2, 3] = 3
    rest: Vec3 = ZERO3

    def coordinates(self) -> tuple[str, ...] | None:
        return None if self.dims is None else tuple("xyz"[: self.dims])

    def problems(self) -> list[Problem]:
        p = self._rates("k", "c")
        for key in ("k", "c"):
            if None not in (getattr(self, key), self.dims) and len(getattr(self, key)) not in (1, self.dims):
                p.append(((key,), f"give one value or {self.dims} (dims), got {len(getattr(self, key))}"))
        return p


class PendulumSpec(EquipmentSpec):
    """:class:`equipoise.Pendulum`: a massless rod with a point mass, hinged about ``axis``."""

    type: Literal["pendulum"]
    mass: Number
    length: Number
    axis: Vec3 = (0.0, 0.0, 1.0)
    direction: Vec3 = (1.0, 0.0, 0.0)
    k_hinge: Number = 0.0
    c_hinge: Number = 0.0
    phi0: Number = 0.0
    elastic: bool = False
    k_rod: Number = 0.0
    c_rod: Number = 0.0

    def coordinates(self) -> tuple[str, ...] | None:
        return None if self.elastic is None else ("phi", "s") if self.elastic else ("phi",)

    def problems(self) -> list[Problem]:
        p = self._rates("k_hinge", "c_hinge", "k_rod", "c_rod") + positive(self.length, "length")
        p += nonzero(self.axis, "axis") + nonzero(self.direction, "direction")
        if self.axis is not None and self.direction is not None:
            a, d = np.asarray(self.axis), np.asarray(self.direction)
            if np.linalg.norm(a) > 1e-12 and np.linalg.norm(d) > 1e-12 and \
                    np.linalg.norm(np.cross(a, d)) < 1e-9 * np.linalg.norm(a) * np.linalg.norm(d):
                p.append((("direction",), f"parallel to the hinge axis {list(self.axis)}"))
        if self.elastic and self.k_rod is not None and not self.k_rod > 0:
            p.append((("k_rod",), "an elastic rod needs k_rod > 0"))
        if self.elastic is False:
            p += [((key,), "has no effect unless elastic: true") for key in ("k_rod", "c_rod")
                  if getattr(self, key) not in (0, None)]
        return p


class RigidPayloadSpec(EquipmentSpec):
    """:class:`equipoise.RigidPayload`: ``mass``, ``com`` and ``inertia`` (site frame) fixed to the site."""

    type: Literal["rigid-payload"]
    mass: Number
    com: Vec3 = ZERO3
    inertia: Inertia = ZERO33

    def parameters(self) -> dict:
        return {"mass": self.mass, "com": self.com, "I_c": self.inertia}

    def problems(self) -> list[Problem]:
        return mass_and_inertia(self.mass, self.inertia)


class FmuEquipmentSpec(EquipmentSpec):
    """:class:`equipoise.fmi.FmuEquipment`: an FMI 3 or FMI 2 co-simulation FMU (``file``, relative to the scenario file)
    with the mapping of its variables onto the records (``inputs``: kinematics names, ``outputs``: wrench names, to
    FMU variable names; by default the FMU's variables of those names); co-simulation only."""

    type: Literal["fmu"]
    file: str
    inputs: dict[str, str] | None = None
    outputs: dict[str, str] | None = None
    energy: str | None = None
    dissipated_work: str | None = None
    start: dict[str, Number] | None = None
    jacobian: Literal["auto", "finite-differences"] = "auto"

    def parameters(self) -> dict:
        return {"fmu": self.file, "inputs": self.inputs, "outputs": self.outputs, "energy": self.energy,
                "dissipated_work": self.dissipated_work, "start": self.start, "jacobian": self.jacobian}

    def problems(self) -> list[Problem]:
        return []


EQUIPMENT_TYPES = {"spring-mass-damper": SpringMassDamperSpec, "point-mass-spring": PointMassSpringSpec,
                   "pendulum": PendulumSpec, "rigid-payload": RigidPayloadSpec, "fmu": FmuEquipmentSpec}
AnyEquipment = Annotated[Union[SpringMassDamperSpec, PointMassSpringSpec, PendulumSpec, RigidPayloadSpec,
                               FmuEquipmentSpec], Field(discriminator="type")]


# --- the document --------------------------------------------------------------------------------
class HorizonSpec(Spec):
    """``t_end`` (s) and the optional output interval or step ``dt`` (s)."""

    t_end: Number
    dt: Number | None = None

    def problems(self) -> list[Problem]:
        p = positive(self.t_end, "t_end")
        if self.dt is not None:
            p += positive(self.dt, "dt")
            ratio = self.t_end / self.dt if self.t_end is not None and self.dt > 0 and self.t_end > 0 else None
            if ratio is not None and not ratio < 1e12:
                p.append((("dt",), f"t_end / dt = {ratio:.3g} steps: too many to store"))
            elif ratio is not None:
                n = round(ratio)
                if n < 1 or abs(n * self.dt - self.t_end) > 1e-9 * max(1.0, self.t_end):
                    p.append((("dt",), f"t_end = {self.t_end} is not a whole multiple of dt = {self.dt}"))
        return p


class ScenarioDocument(Spec):
    """A whole scenario file."""

    name: Name | None = None
    description: str | None = None
    model: ModelSpec
    equipment: Annotated[tuple[AnyEquipment, ...], BeforeValidator(_as_tuple)] = ()
    initial_state: InitialSpec = InitialSpec()
    horizon: HorizonSpec


def field_names() -> set[str]:
    """Every key the schema knows (for 'did you mean' hints)."""
    out: set[str] = set()
    for cls in (ScenarioDocument, ModelSpec, PlanarChainSpec, BodySpec, JointSpec, Origin, Limits,
                SpringSpec, SiteSpec, InitialSpec, HorizonSpec, *EQUIPMENT_TYPES.values()):
        out |= set(cls.model_fields)
    return out
