"""The equipment library: each type is only its subtree (see :mod:`.base`).

* :class:`SpringMassDamper`: the thesis's secondary system, a point mass on a
  spring-damper along one axis of the site frame (prismatic joint ``r``).
* :class:`PointMassSpring`: a point mass on a 2D or 3D spring-damper, with
  isotropic or per-axis stiffness and damping (prismatic joints ``x, y[, z]``).
* :class:`Pendulum`: a rod hinged at the site (revolute ``phi``) with a point
  mass at its end; ``elastic=True`` adds a radial spring-damper ``s``.
* :class:`RigidPayload`: mass and inertia fixed to the site, no states.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

from equipoise.model.description import Body, Inertial, Joint, JointSpring, Model
from equipoise.equipment.base import Equipment

_POINT = np.zeros((3, 3))


def _unit(v, what: str) -> np.ndarray:
    a = np.asarray(v, float).reshape(3)
    n = np.linalg.norm(a)
    if not np.isfinite(n) or n < 1e-12:
        raise ValueError(f"{what}: zero-length or non-finite axis {a.tolist()}")
    return a / n


def _positive(x, what: str) -> float:
    x = float(x)
    if not np.isfinite(x) or x <= 0:
        raise ValueError(f"{what}: must be a finite number > 0, got {x}")
    return x


def _finite(x, what: str) -> float:
    x = float(x)
    if not np.isfinite(x):
        raise ValueError(f"{what}: must be a finite number, got {x}")
    return x


def _finite_array(x, what: str, shape: tuple[int, ...], *, broadcast: bool = False) -> np.ndarray:
    """``x`` as a new float array of ``shape`` (one number spread over it only with ``broadcast``), finite."""
    a = np.array(x, float)
    if broadcast and a.size == 1:
        a = np.full(shape, a.item())
    if a.shape != shape and a.size == int(np.prod(shape)) and a.ndim == 1:
        a = a.reshape(shape)
    if a.shape != shape:
        hint = " (or one number)" if broadcast else ""
        raise ValueError(f"{what}: expected shape {shape}{hint}, got {np.shape(x)}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{what}: non-finite values {a.tolist()}")
    return a


def _nonneg(x, what: str) -> float:
    x = float(x)
    if not np.isfinite(x) or x < 0:
        raise ValueError(f"{what}: must be a finite number >= 0, got {x}")
    return x


class SpringMassDamper(Equipment):
    """Point mass ``mass`` on a spring (``k``, rest length ``r0``) and damper ``c``.

    The mass sits at ``p_S + r·e`` with ``e`` the unit ``axis`` in the site
    frame; the spring force is ``k (r - r0)`` and the damper's ``c ṙ``.  The
    thesis's secondary system is ``axis=(1, 0, 0)`` at a link-tip site.
    """

    kind = "spring-mass-damper"

    def __init__(self, name: str, site: str, *, mass: float, k: float, c: float,
                 r0: float = 0.0, axis: Sequence[float] = (1.0, 0.0, 0.0)):
        super().__init__(name, site)
        self.mass = _positive(mass, f"{name}.mass")
        self.k = _nonneg(k, f"{name}.k")
        self.c = _nonneg(c, f"{name}.c")
        self.r0 = _finite(r0, f"{name}.r0")
        self.axis = _unit(axis, f"{name}.axis")

    def subtree(self, gravity) -> Model:
        body = Body("mass", Inertial(self.mass, np.zeros(3), _POINT))
        joint = Joint("r", "prismatic", None, "mass", axis=self.axis,
                      spring=JointSpring(k=self.k, c=self.c, q0=self.r0))
        return Model(self.name, (body,), (joint,), (), gravity=gravity)

    def parameters(self) -> dict:
        return {"mass": self.mass, "k": self.k, "c": self.c, "r0": self.r0, "axis": self.axis.tolist()}

    def parameter_paths(self) -> dict[str, tuple[str, str]]:
        return {"mass": ("mass", "mass"), "k": ("k", "r"), "c": ("c", "r")}


class PointMassSpring(Equipment):
    """Point mass on a 2D (``x, y``) or 3D (``x, y, z``) spring-damper in the site frame.

    ``k`` and ``c`` are scalars (isotropic) or one value per axis; ``rest`` is
    the unloaded position of the mass in the site frame.  The coordinates are
    the displacements from ``rest`` along the site axes.
    """

    kind = "point-mass-spring"

    def __init__(self, name: str, site: str, *, mass: float, k, c, dims: int = 3,
                 rest: Sequence[float] = (0.0, 0.0, 0.0)):
        super().__init__(name, site)
        if dims not in (2, 3):
            raise ValueError(f"{name}.dims: must be 2 or 3, got {dims}")
        self.dims = int(dims)
        self.mass = _positive(mass, f"{name}.mass")
        kk = _finite_array(k, f"{name}.k", (dims,), broadcast=True)
        cc = _finite_array(c, f"{name}.c", (dims,), broadcast=True)
        self.k = np.array([_nonneg(x, f"{name}.k") for x in kk])
        self.c = np.array([_nonneg(x, f"{name}.c") for x in cc])
        self.rest = _finite_array(rest, f"{name}.rest", (3,))

    def subtree(self, gravity) -> Model:
        axes = np.eye(3)[: self.dims]
        labels = "xyz"[: self.dims]
        bodies, joints = [], []
        for i, (ax, lab) in enumerate(zip(axes, labels)):
            last = i == self.dims - 1
            bname = "mass" if last else f"slider_{lab}"
            mass = self.mass if last else 0.0
            bodies.append(Body(bname, Inertial(mass, np.zeros(3), _POINT)))
            joints.append(Joint(lab, "prismatic", None if i == 0 else bodies[i - 1].name, bname,
                                axis=ax, p_PJ=self.rest if i == 0 else np.zeros(3),
                                spring=JointSpring(k=self.k[i], c=self.c[i])))
        return Model(self.name, tuple(bodies), tuple(joints), (), gravity=gravity)

    def parameters(self) -> dict:
        return {"mass": self.mass, "k": self.k.tolist(), "c": self.c.tolist(), "dims": self.dims,
                "rest": self.rest.tolist()}

    def parameter_paths(self) -> dict[str, tuple[str, str]]:
        out = {"mass": ("mass", "mass")}
        for lab in "xyz"[: self.dims]:
            out[f"k_{lab}"] = ("k", lab)
            out[f"c_{lab}"] = ("c", lab)
        return out


class Pendulum(Equipment):
    """A rod of ``length`` hinged at the site about ``axis``, point ``mass`` at its end.

    At ``phi = 0`` the rod points along ``direction`` (site frame).  The hinge
    may carry a torsional spring-damper (``k_hinge``, ``c_hinge``, rest
    ``phi0``).  With ``elastic=True`` the rod also stretches: coordinate ``s``
    (m) along the rod, stiffness ``k_rod`` and damping ``c_rod``, so the mass
    is at distance ``length + s``.  The rod itself is massless.
    """

    kind = "pendulum"

    def __init__(self, name: str, site: str, *, mass: float, length: float,
                 axis: Sequence[float] = (0.0, 0.0, 1.0), direction: Sequence[float] = (1.0, 0.0, 0.0),
                 k_hinge: float = 0.0, c_hinge: float = 0.0, phi0: float = 0.0,
                 elastic: bool = False, k_rod: float = 0.0, c_rod: float = 0.0):
        super().__init__(name, site)
        self.mass = _positive(mass, f"{name}.mass")
        self.length = _positive(length, f"{name}.length")
        self.axis = _unit(axis, f"{name}.axis")
        d = _unit(direction, f"{name}.direction")
        d = d - self.axis * float(d @ self.axis)
        self.direction = _unit(d, f"{name}.direction (perpendicular to the hinge axis)")
        self.k_hinge = _nonneg(k_hinge, f"{name}.k_hinge")
        self.c_hinge = _nonneg(c_hinge, f"{name}.c_hinge")
        self.phi0 = _finite(phi0, f"{name}.phi0")
        self.elastic = bool(elastic)
        self.k_rod = _nonneg(k_rod, f"{name}.k_rod")
        self.c_rod = _nonneg(c_rod, f"{name}.c_rod")
        if self.elastic and self.k_rod <= 0:
            raise ValueError(f"{name}.k_rod: an elastic rod needs k_rod > 0")

    def subtree(self, gravity) -> Model:
        hinge_spring = JointSpring(k=self.k_hinge, c=self.c_hinge, q0=self.phi0) \
            if (self.k_hinge or self.c_hinge) else None
        tip = self.length * self.direction
        if not self.elastic:
            bodies = (Body("bob", Inertial(self.mass, tip, _POINT)),)
            joints = (Joint("phi", "revolute", None, "bob", axis=self.axis, spring=hinge_spring),)
        else:
            bodies = (Body("rod", Inertial(0.0, np.zeros(3), _POINT)),
                      Body("bob", Inertial(self.mass, np.zeros(3), _POINT)))
            joints = (Joint("phi", "revolute", None, "rod", axis=self.axis, spring=hinge_spring),
                      Joint("s", "prismatic", "rod", "bob", axis=self.direction, p_PJ=tip,
                            spring=JointSpring(k=self.k_rod, c=self.c_rod)))
        return Model(self.name, bodies, joints, (), gravity=gravity)

    def parameters(self) -> dict:
        return {"mass": self.mass, "length": self.length, "axis": self.axis.tolist(),
                "direction": self.direction.tolist(), "k_hinge": self.k_hinge, "c_hinge": self.c_hinge,
                "phi0": self.phi0, "elastic": self.elastic, "k_rod": self.k_rod, "c_rod": self.c_rod}

    def parameter_paths(self) -> dict[str, tuple[str, str]]:
        out = {"mass": ("mass", "bob"), "k_hinge": ("k", "phi"), "c_hinge": ("c", "phi")}
        if self.elastic:
            out.update(k_rod=("k", "s"), c_rod=("c", "s"))
        return out


class RigidPayload(Equipment):
    """Mass ``mass`` with centre ``com`` and inertia ``I_c`` (site frame) fixed to the site."""

    kind = "rigid-payload"

    def __init__(self, name: str, site: str, *, mass: float, com: Sequence[float] = (0.0, 0.0, 0.0),
                 I_c=None):
        super().__init__(name, site)
        self.mass = _positive(mass, f"{name}.mass")
        self.com = _finite_array(com, f"{name}.com", (3,))
        self.I_c = np.zeros((3, 3)) if I_c is None else _finite_array(I_c, f"{name}.I_c", (3, 3))

    def subtree(self, gravity) -> Model:
        body = Body("payload", Inertial(self.mass, self.com, self.I_c))
        return Model(self.name, (body,), (Joint("weld", "fixed", None, "payload"),), (), gravity=gravity)

    def parameters(self) -> dict:
        return {"mass": self.mass, "com": self.com.tolist(), "I_c": self.I_c.tolist()}

    def parameter_paths(self) -> dict[str, tuple[str, str]]:
        return {"mass": ("mass", "payload")}
