"""Immutable description of a kinematic tree of rigid bodies.

The description is data only: frozen dataclasses with validated NumPy
contents.  Algorithms live elsewhere as free functions over a :class:`Model`
(the Pinocchio ``Model``/``Data`` and MuJoCo ``MjModel`` pattern).

Conventions
-----------
* Every body hangs from exactly one joint; the joint's parent is another body
  or the base (``parent=None``), which is the world for a primary system and
  the attachment site's frame for an item of equipment.
* A joint's placement ``(R_PJ, p_PJ)`` is the pose of the joint frame in the
  parent body frame.  The child body frame coincides with the joint frame at
  ``q = 0`` and moves with the joint: a revolute joint rotates it about
  ``axis`` (unit, joint-frame coordinates), a prismatic joint translates it
  along ``axis``.  A fixed joint has no coordinate.
* Units are SI throughout: m, kg, kg·m², rad, N, N·m, s.
* Gravity is a world vector, ``(0, -9.81, 0)`` by default (the thesis's
  planar convention, Y up).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from types import MappingProxyType
from typing import Literal, Mapping

import numpy as np

from equipoise.errors import InvalidModelError

JointKind = Literal["revolute", "prismatic", "fixed"]

GRAVITY_Y_DOWN = (0.0, -9.81, 0.0)

JOINT_UNITS = {"revolute": ("rad", "rad/s", "rad/s²"), "prismatic": ("m", "m/s", "m/s²")}
"""Units of a joint coordinate, its rate and its acceleration, by joint kind."""


def _vec3(x, name: str) -> np.ndarray:
    a = np.array(x, dtype=float).reshape(-1)
    if a.shape != (3,):
        raise ValueError(f"{name}: expected 3 numbers, got shape {np.shape(x)}")
    a.setflags(write=False)
    return a


def _mat3(x, name: str) -> np.ndarray:
    a = np.array(x, dtype=float)
    if a.shape != (3, 3):
        raise ValueError(f"{name}: expected a 3x3 matrix, got shape {a.shape}")
    a.setflags(write=False)
    return a


def _frozen_array(x, name: str, shape) -> np.ndarray:
    return _vec3(x, name) if shape == (3,) else _mat3(x, name)


@dataclass(frozen=True, eq=False)
class Inertial:
    """Mass properties of a body in its own frame.

    ``com`` is the centre of mass in body coordinates and ``I_c`` the 3×3
    rotational inertia about the centre of mass, in body axes.
    """

    mass: float
    com: np.ndarray = field(default_factory=lambda: np.zeros(3))
    I_c: np.ndarray = field(default_factory=lambda: np.zeros((3, 3)))

    def __post_init__(self):
        object.__setattr__(self, "mass", float(self.mass))
        object.__setattr__(self, "com", _vec3(self.com, "com"))
        object.__setattr__(self, "I_c", _mat3(self.I_c, "I_c"))


@dataclass(frozen=True, eq=False)
class JointSpring:
    """Passive spring-damper on a joint coordinate.

    Generalized force ``tau = -k (q - q0) - c v`` (N·m or N).
    """

    k: float = 0.0
    c: float = 0.0
    q0: float = 0.0


@dataclass(frozen=True, eq=False)
class Joint:
    """A joint between ``parent`` (a body name, or ``None`` for the base) and ``child``."""

    name: str
    kind: JointKind
    parent: str | None
    child: str
    axis: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.0, 1.0]))
    p_PJ: np.ndarray = field(default_factory=lambda: np.zeros(3))
    R_PJ: np.ndarray = field(default_factory=lambda: np.eye(3))
    lower: float = -np.inf
    upper: float = np.inf
    effort_limit: float = np.inf
    spring: JointSpring | None = None

    def __post_init__(self):
        object.__setattr__(self, "axis", _vec3(self.axis, f"joint {self.name}.axis"))
        object.__setattr__(self, "p_PJ", _vec3(self.p_PJ, f"joint {self.name}.p_PJ"))
        object.__setattr__(self, "R_PJ", _mat3(self.R_PJ, f"joint {self.name}.R_PJ"))
        object.__setattr__(self, "lower", float(self.lower))
        object.__setattr__(self, "upper", float(self.upper))
        object.__setattr__(self, "effort_limit", float(self.effort_limit))

    @property
    def nq(self) -> int:
        return 0 if self.kind == "fixed" else 1


@dataclass(frozen=True, eq=False)
class Body:
    name: str
    inertial: Inertial


@dataclass(frozen=True, eq=False)
class Site:
    """A named point (with orientation ``R_BS``) fixed on ``body``."""

    name: str
    body: str
    p_BS: np.ndarray = field(default_factory=lambda: np.zeros(3))
    R_BS: np.ndarray = field(default_factory=lambda: np.eye(3))

    def __post_init__(self):
        object.__setattr__(self, "p_BS", _vec3(self.p_BS, f"site {self.name}.p_BS"))
        object.__setattr__(self, "R_BS", _mat3(self.R_BS, f"site {self.name}.R_BS"))



@dataclass(frozen=True, eq=False)
class Model:
    """A kinematic tree: bodies, one joint per body, sites and gravity.

    Bodies are stored in topological order (a parent before its children);
    ``joints[i]`` is the joint of ``bodies[i]``.  Coordinates are the joints
    with ``nq == 1`` in body order.
    """

    name: str
    bodies: tuple[Body, ...]
    joints: tuple[Joint, ...]
    sites: tuple[Site, ...] = ()
    gravity: np.ndarray = field(default_factory=lambda: np.array(GRAVITY_Y_DOWN))
    overrides: Mapping[tuple[str, str], object] = field(default_factory=dict)

    def __post_init__(self):
        object.__setattr__(self, "bodies", tuple(self.bodies))
        object.__setattr__(self, "joints", tuple(self.joints))
        object.__setattr__(self, "sites", tuple(self.sites))
        object.__setattr__(self, "gravity", _vec3(self.gravity, "gravity"))
        object.__setattr__(self, "overrides", MappingProxyType(dict(self.overrides)))
        problems = check_model(self)
        if problems:
            raise InvalidModelError(problems, source=f"model '{self.name}'")
        # derived, read-only lookup tables
        body_index = {b.name: i for i, b in enumerate(self.bodies)}
        parent = tuple(-1 if j.parent is None else body_index[j.parent] for j in self.joints)
        v_index, n = [], 0
        for j in self.joints:
            v_index.append(n if j.nq else -1)
            n += j.nq
        object.__setattr__(self, "_body_index", body_index)
        object.__setattr__(self, "_parent", parent)
        object.__setattr__(self, "_v_index", tuple(v_index))
        object.__setattr__(self, "_nv", n)
        # asked for several times by every call (columns, checks): a 64-joint model's names cost 0.1 ms each time
        object.__setattr__(self, "_coordinate_names", tuple(j.name for j in self.joints if j.nq))

    # --- sizes and lookups -------------------------------------------------
    @property
    def nq(self) -> int:
        return self._nv

    @property
    def nv(self) -> int:
        return self._nv

    @property
    def nbodies(self) -> int:
        return len(self.bodies)

    @property
    def parent(self) -> tuple[int, ...]:
        """Parent body index of each body (-1 for the base)."""
        return self._parent

    @property
    def v_index(self) -> tuple[int, ...]:
        """Velocity index of each body's joint, -1 for fixed joints."""
        return self._v_index

    @property
    def coordinate_names(self) -> tuple[str, ...]:
        return self._coordinate_names

    @property
    def coordinate_joints(self) -> tuple[Joint, ...]:
        return tuple(j for j in self.joints if j.nq)

    @property
    def coordinate_units(self) -> dict[str, tuple[str, str, str]]:
        """``{coordinate: (unit, rate unit, acceleration unit)}``: rad… for hinges, m… for sliders."""
        return {j.name: JOINT_UNITS[j.kind] for j in self.coordinate_joints}

    def body_index(self, name: str) -> int:
        try:
            return self._body_index[name]
        except KeyError:
            raise KeyError(f"model '{self.name}' has no body '{name}'") from None

    def site(self, name: str) -> Site:
        for s in self.sites:
            if s.name == name:
                return s
        raise KeyError(f"model '{self.name}' has no site '{name}'")

    def with_symbolic(self, overrides: Mapping[tuple[str, str], object]) -> "Model":
        """A copy whose kernel expressions use symbolic parameters (Pinocchio's ``cast``).

        Keys are ``("mass", body)``, ``("k", joint)``, ``("c", joint)`` or ``("q0", joint)`` (the
        spring's rest position; a moving joint), or ``("p_PJ", joint)`` (the joint's placement offset in
        its parent, a 3-vector); values are CasADi symbols or expressions.  A body's mass override replaces its
        mass only: the centre of mass and the rotational inertia ``I_c`` stay
        as described, as when the body is built with that mass.  The numeric
        values stay in the description and are what validation checks.
        """
        bodies = {b.name for b in self.bodies}
        joints = {j.name for j in self.joints if j.nq}  # a fixed joint has no coordinate to spring
        for kind, name in overrides:
            ok = ((kind == "mass" and name in bodies) or (kind in ("k", "c", "q0") and name in joints)
                  or (kind == "p_PJ" and name in {j.name for j in self.joints}))
            if not ok:
                raise KeyError(f"model '{self.name}': cannot override {kind!r} of {name!r}")
        return replace(self, overrides={**self.overrides, **overrides})

    def total_mass(self) -> float:
        return float(sum(b.inertial.mass for b in self.bodies))


def inertia_problems(I: np.ndarray, where: str) -> list[str]:
    """Problems with a rotational inertia matrix: symmetry, PSD, triangle inequality."""
    out = []
    if not np.all(np.isfinite(I)):
        return [f"{where}: non-finite entries"]
    scale = max(1.0, float(np.max(np.abs(I))))
    if not np.allclose(I, I.T, atol=1e-12 * scale, rtol=0):
        out.append(f"{where}: inertia is not symmetric")
        return out
    ev = np.linalg.eigvalsh(I)
    tol = 1e-12 * scale
    if ev[0] < -tol:
        out.append(f"{where}: inertia is not positive semi-definite (eigenvalues {ev.tolist()})")
        return out
    a, b, c = ev
    if a + b < c - tol:
        out.append(
            f"{where}: principal moments {ev.tolist()} break the triangle inequality"
        )
    return out


def check_model(model: Model) -> list[str]:
    """Every problem with a model, as ``key path: message`` strings (empty if valid)."""
    p: list[str] = []
    names = [b.name for b in model.bodies]
    seen: set[str] = set()
    for i, b in enumerate(model.bodies):
        if b.name in seen:
            p.append(f"bodies[{i}].name: duplicate body name '{b.name}'")
        seen.add(b.name)
        m = b.inertial.mass
        if not np.isfinite(m):
            p.append(f"bodies[{i}].mass: non-finite value {m}")
        elif m < 0:
            p.append(f"bodies[{i}].mass: must be >= 0, got {m}")
        if not np.all(np.isfinite(b.inertial.com)):
            p.append(f"bodies[{i}].com: non-finite value")
        p += inertia_problems(b.inertial.I_c, f"bodies[{i}].inertia")
    if not np.all(np.isfinite(model.gravity)):
        p.append("gravity: non-finite value")
    if len(model.joints) != len(model.bodies):
        p.append(f"joints: {len(model.joints)} joints for {len(model.bodies)} bodies")
    jseen: set[str] = set()
    for i, j in enumerate(model.joints):
        key = f"joints[{i}]"
        if j.name in jseen:
            p.append(f"{key}.name: duplicate joint name '{j.name}'")
        jseen.add(j.name)
        if j.kind not in ("revolute", "prismatic", "fixed"):
            p.append(f"{key}.kind: unknown joint kind '{j.kind}'")
        if i < len(names) and j.child != names[i]:
            p.append(f"{key}.child: joint of body '{names[i]}' names child '{j.child}'")
        if j.parent is not None:
            if j.parent not in names:
                p.append(f"{key}.parent: no body '{j.parent}'")
            elif names.index(j.parent) >= i:
                p.append(f"{key}.parent: body '{j.parent}' must come before '{j.child}'")
        for attr in ("axis", "p_PJ", "R_PJ"):
            if not np.all(np.isfinite(getattr(j, attr))):
                p.append(f"{key}.{attr}: non-finite value")
        if j.kind != "fixed" and np.linalg.norm(j.axis) < 1e-12:
            p.append(f"{key}.axis: zero-length axis")
        elif j.kind != "fixed" and abs(np.linalg.norm(j.axis) - 1.0) > 1e-9:
            p.append(f"{key}.axis: axis must be unit length (got norm {np.linalg.norm(j.axis)})")
        R = j.R_PJ
        if np.all(np.isfinite(R)) and (
            not np.allclose(R.T @ R, np.eye(3), atol=1e-9) or np.linalg.det(R) < 0
        ):
            p.append(f"{key}.R_PJ: not a rotation matrix")
        if np.isnan(j.lower) or np.isnan(j.upper) or j.lower > j.upper:
            p.append(f"{key}.limits: lower {j.lower} > upper {j.upper}")
        if j.spring is not None:
            for attr in ("k", "c", "q0"):
                val = getattr(j.spring, attr)
                if not np.isfinite(val):
                    p.append(f"{key}.spring.{attr}: non-finite value {val}")
            if j.spring.k < 0:
                p.append(f"{key}.spring.k: must be >= 0, got {j.spring.k}")
            if j.spring.c < 0:
                p.append(f"{key}.spring.c: must be >= 0, got {j.spring.c}")
    sseen: set[str] = set()
    for i, s in enumerate(model.sites):
        if s.name in sseen:
            p.append(f"sites[{i}].name: duplicate site name '{s.name}'")
        sseen.add(s.name)
        if s.body not in names:
            p.append(f"sites[{i}].body: no body '{s.body}'")
        if not (np.all(np.isfinite(s.p_BS)) and np.all(np.isfinite(s.R_BS))):
            p.append(f"sites[{i}]: non-finite placement")
        elif not np.allclose(s.R_BS.T @ s.R_BS, np.eye(3), atol=1e-9) or np.linalg.det(s.R_BS) < 0:
            p.append(f"sites[{i}].R_BS: not a rotation matrix")
    if not p:  # the tree is sound: look for coordinates without dynamics
        p += _inertialess_coordinates(model)
    return p


def _inertialess_coordinates(model: Model) -> list[str]:
    """Moving joints whose subtree gives their coordinate no inertia at any configuration.

    A slider whose subtree has no mass, or a hinge whose subtree has neither
    mass nor rotational inertia, has a zero row in the mass matrix: the
    dynamics are singular everywhere (ABA divides by zero).
    """
    index = {b.name: i for i, b in enumerate(model.bodies)}
    mass = [b.inertial.mass for b in model.bodies]
    inertia = [float(np.abs(b.inertial.I_c).sum()) for b in model.bodies]
    for i in reversed(range(len(model.bodies))):
        parent = model.joints[i].parent
        if parent is not None:
            mass[index[parent]] += mass[i]
            inertia[index[parent]] += inertia[i]
    out = []
    for i, j in enumerate(model.joints):
        if j.kind == "prismatic" and mass[i] == 0:
            out.append(f"joints[{i}]: coordinate '{j.name}' moves no mass (body '{j.child}' and its subtree "
                       "are massless): its mass matrix row is zero")
        elif j.kind == "revolute" and mass[i] == 0 and inertia[i] == 0:
            out.append(f"joints[{i}]: coordinate '{j.name}' moves no mass or inertia (body '{j.child}' and its "
                       "subtree have none): its mass matrix row is zero")
    return out
