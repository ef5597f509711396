"""Export an equipoise :class:`~equipoise.model.Model` (a body, or a body with its equipment) as an OpenSim ``.osim``.

The file is OpenSim 4's XML (``OpenSimDocument Version="40600"``), written with the standard library:
OpenSim need not be installed, and its users open, inspect and simulate the model in the GUI or through
its API.  ``tests/export/test_osim_export.py`` checks, with OpenSim in a subprocess where it is
installed, that OpenSim's forward simulation follows equipoise's reference and that its inverse dynamics
of an equipoise trajectory leaves no residual.

How the tree maps onto OpenSim
------------------------------
* Every body becomes a ``<Body>`` with its mass, centre of mass and inertia about the centre of mass in
  body axes (OpenSim's convention too; ``Ixy`` etc. are the tensor's off-diagonal entries).
* A revolute joint becomes a ``PinJoint`` (OpenSim turns about the joint frames' z axis), a prismatic one
  a ``SliderJoint`` (along x), a fixed one a ``WeldJoint``.  The joint's parent offset frame is the
  equipoise joint frame ``(p_PJ, R_PJ)`` turned by ``R_a``, a rotation taking z (or x) to the joint's
  axis, and its child offset frame is ``R_a`` on the child body: the child then moves exactly as
  equipoise's, and an OpenSim coordinate *is* the equipoise coordinate (radians or metres).
* A chain of sliders whose intermediate bodies are massless and unrotated (a
  :class:`~equipoise.equipment.PointMassSpring`) is one ``CustomJoint`` with a linear translation axis
  per coordinate.
* A :class:`~equipoise.model.JointSpring` (the equipment's spring-dampers, a pendulum's hinge spring) is
  a ``SpringGeneralizedForce`` on the coordinate: ``−k (q − q0) − c q̇``, exactly equipoise's.
* Names follow ``states.sto`` (:func:`equipoise.results.opensim_states.coordinate_path`): a body
  coordinate ``c`` is coordinate ``c`` of joint ``c``; the first joint of an item ``smd`` is joint
  ``smd`` with the item's coordinate (``/jointset/smd/r``), so a run's ``states.sto`` loads onto the
  exported model.  A second joint of an item (an elastic pendulum's ``s``) is joint ``pend.s``.  OpenSim
  finds a coordinate's force by the coordinate's *name*, so a short name used twice (two items with an
  ``r``) is written in full (``smd2.r``) for the second one.
* Sites become markers (``<Marker>`` at the site, on its body: a marker is a point, the site's
  orientation is not kept); the model's gravity is written.
* ``x0`` (a case's start state) becomes the coordinates' ``default_value`` and ``default_speed_value``.
* Joint limits are written as the coordinate's ``range``, unclamped (equipoise does not enforce them);
  nothing else (geometry, muscles, contacts) is added.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from equipoise.model.description import Joint, Model
from equipoise.errors import InputError
from equipoise.results.atomic import atomic_write_text

OSIM_DOCUMENT_VERSION = "40600"
"""The ``OpenSimDocument`` version written (OpenSim 4.6)."""


_INVALID = str.maketrans({c: "_" for c in "\\/*+ \t\n\r"})


def osim_name(name: str) -> str:
    """``name`` with the characters OpenSim refuses in a component's name (``\\ / * +`` and whitespace) as ``_``."""
    return name.translate(_INVALID)


def _num(x) -> str:
    return repr(float(x))


def _vec(v) -> str:
    return " ".join(_num(x) for x in v)


def euler_xyz(R: np.ndarray) -> np.ndarray:
    """Body-fixed x-y-z angles ``(a, b, c)`` with ``R = Rx(a) Ry(b) Rz(c)`` (OpenSim's ``orientation``)."""
    b = np.arctan2(R[0, 2], np.hypot(R[0, 0], R[0, 1]))
    if np.hypot(R[0, 0], R[0, 1]) < 1e-12:  # gimbal lock: put the whole turn in a
        return np.array([np.arctan2(R[2, 1], R[1, 1]), b, 0.0])
    return np.array([np.arctan2(-R[1, 2], R[2, 2]), b, np.arctan2(-R[0, 1], R[0, 0])])


def _align(u: np.ndarray, axis: np.ndarray) -> np.ndarray:
    """A rotation taking the unit vector ``u`` to the unit ``axis`` (identity when equal)."""
    c = float(u @ axis)
    w = np.cross(u, axis)
    s = float(np.linalg.norm(w))
    if s < 1e-15:
        if c > 0:
            return np.eye(3)
        # opposite: half a turn about any axis perpendicular to u
        p = np.cross(u, [1.0, 0.0, 0.0] if abs(u[0]) < 0.9 else [0.0, 1.0, 0.0])
        p /= np.linalg.norm(p)
        return 2.0 * np.outer(p, p) - np.eye(3)
    k = w / s
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + s * K + (1 - c) * K @ K


@dataclass(frozen=True)
class _OsimJoint:
    """One OpenSim joint: the equipoise joints it stands for (several for a merged chain)."""

    name: str
    kind: str  # PinJoint, SliderJoint, WeldJoint or CustomJoint
    parts: tuple[Joint, ...]
    child: str  # the OpenSim child body (the last part's child)


def _chain(model: Model, i: int) -> int:
    """How many joints from ``joints[i]`` on make one ``CustomJoint`` (1: none to merge).

    A chain merges when its inner bodies are massless, bare (one child, no sites) and its inner joints sit
    at their parent's origin unrotated, with up to three sliders first (OpenSim translates in the parent
    frame) and then up to three hinges (turned in sequence, each about an axis of the frame the previous
    ones turned), each group's axes independent.  OpenSim refuses chains of massless bodies, and the
    floating bases and 3-DOF joints of equipoise's humans are such chains.
    """
    joints, n = model.joints, 1
    while i + n < len(joints) and joints[i].kind != "fixed":
        prev, nxt, inner = joints[i + n - 1], joints[i + n], model.bodies[i + n - 1]
        children = [j for j in joints if j.parent == prev.child]
        if not (nxt.kind != "fixed" and nxt.parent == prev.child and len(children) == 1
                and inner.inertial.mass == 0.0 and not np.any(inner.inertial.I_c)
                and not any(s.body == inner.name for s in model.sites)
                and np.array_equal(nxt.R_PJ, np.eye(3)) and not np.any(nxt.p_PJ)
                and not (prev.kind == "revolute" and nxt.kind == "prismatic")):
            break
        group = [j.axis for j in joints[i:i + n + 1] if j.kind == nxt.kind]
        if len(group) > 3 or np.linalg.matrix_rank(np.array(group), tol=1e-9) < len(group):
            break
        n += 1
    return n


def _spare_axes(used: list[np.ndarray]) -> list[np.ndarray]:
    """Unit axes completing ``used`` (independent unit vectors) to three independent ones."""
    out = list(used)
    for e in np.eye(3):
        if len(out) == 3:
            break
        if np.linalg.matrix_rank(np.array(out + [e]), tol=1e-6) == len(out) + 1:
            out.append(e)
    return out[len(used):]


def _plan(model: Model) -> tuple[list[_OsimJoint], dict[str, tuple[str, str]]]:
    """The OpenSim joints, and each equipoise coordinate's ``(joint, coordinate)`` names there."""
    out, coords, used_coord = [], {}, set()
    first_of_item: set[str] = set()
    i = 0
    while i < len(model.joints):
        n = _chain(model, i)
        parts = model.joints[i:i + n]
        j0 = parts[0]
        item, dot, short = j0.name.partition(".")
        if dot and item not in first_of_item:
            jname = osim_name(item)
            first_of_item.add(item)
        elif n > 1 and not dot:  # a body's 3-DOF joint or floating base: named after its body, as in OpenSim
            jname = osim_name(parts[-1].child)
        else:
            jname = osim_name(j0.name)
        if n > 1:
            kind = "CustomJoint"
        else:
            kind = {"revolute": "PinJoint", "prismatic": "SliderJoint", "fixed": "WeldJoint"}[j0.kind]
        for j in parts:
            if j.kind == "fixed":
                continue
            s = j.name.partition(".")[2] or j.name
            cname = osim_name(s if osim_name(s) not in used_coord else j.name)
            used_coord.add(cname)
            coords[j.name] = (jname, cname)
        out.append(_OsimJoint(jname, kind, tuple(parts), parts[-1].child))
        i += n
    for what, names in (("joint", [j.name for j in out]), ("coordinate", [c for _, c in coords.values()]),
                        ("body", [osim_name(b.name) for b in model.bodies]),
                        ("marker", [osim_name(s.name) for s in model.sites])):
        clash = sorted({n for n in names if names.count(n) > 1})
        if clash:
            raise ValueError(f"model '{model.name}': OpenSim {what} names {clash} are not unique once "
                             "written for OpenSim (characters \\ / * + and spaces become _)")
    return out, coords


def _frame(parent_el, name: str, parent_path: str, p, R) -> None:
    f = ET.SubElement(parent_el, "PhysicalOffsetFrame", name=name)
    ET.SubElement(f, "socket_parent").text = parent_path
    ET.SubElement(f, "translation").text = _vec(p)
    ET.SubElement(f, "orientation").text = _vec(euler_xyz(R))


def _coordinate(parent_el, name: str, j: Joint, q0: float, v0: float) -> None:
    c = ET.SubElement(parent_el, "Coordinate", name=name)
    ET.SubElement(c, "default_value").text = _num(q0)
    ET.SubElement(c, "default_speed_value").text = _num(v0)
    if np.isfinite(j.lower) and np.isfinite(j.upper):
        ET.SubElement(c, "range").text = f"{_num(j.lower)} {_num(j.upper)}"
    ET.SubElement(c, "clamped").text = "false"
    ET.SubElement(c, "locked").text = "false"


def _linear_axis(parent_el, tag: str, coord: str | None, axis) -> None:
    ta = ET.SubElement(parent_el, "TransformAxis", name=tag)
    ET.SubElement(ta, "coordinates").text = coord or ""
    ET.SubElement(ta, "axis").text = _vec(axis)
    if coord:
        fn = ET.SubElement(ta, "LinearFunction", name="function")
        ET.SubElement(fn, "coefficients").text = "1 0"
    else:
        fn = ET.SubElement(ta, "Constant", name="function")
        ET.SubElement(fn, "value").text = "0"


def osim_coordinates(model: Model) -> dict[str, str]:
    """Each equipoise coordinate's OpenSim path in :func:`to_osim`'s file (``/jointset/<joint>/<coordinate>``)."""
    _, coords = _plan(model)
    return {c: f"/jointset/{j}/{n}" for c, (j, n) in coords.items()}


def to_osim(model, *, x0=None) -> str:
    """The OpenSim 4 ``.osim`` XML of ``model`` (a :class:`Model`, or a System: its assembled tree).

    ``x0`` (``[q; v]`` of the tree, e.g. a case's start state) becomes the coordinates' default values
    and speeds, the state OpenSim opens and simulates the model from; zeros by default.
    """
    fmus = [e.name for e in getattr(model, "equipment", ()) if hasattr(e, "cosim_subsystem")]
    if fmus:
        raise InputError(f"an FMU item has no bodies to write as OpenSim's ({', '.join(fmus)}): export the system "
                         "without it")
    model = getattr(model, "model", model)
    joints, coords = _plan(model)
    n = model.nq
    x = np.zeros(2 * n) if x0 is None else np.asarray(x0, float).reshape(-1)
    if x.shape != (2 * n,) or not np.all(np.isfinite(x)):
        raise InputError(f"x0 must hold {2 * n} finite numbers ([q; v] of {list(model.coordinate_names)})")
    start = {c: (x[i], x[n + i]) for i, c in enumerate(model.coordinate_names)}
    skipped = {j.child for oj in joints for j in oj.parts[:-1]}  # a merged chain's inner, massless bodies
    doc = ET.Element("OpenSimDocument", Version=OSIM_DOCUMENT_VERSION)
    m = ET.SubElement(doc, "Model", name=osim_name(model.name))
    ET.SubElement(m, "gravity").text = _vec(model.gravity)
    ET.SubElement(m, "Ground", name="ground")
    objs = ET.SubElement(ET.SubElement(m, "BodySet", name="bodyset"), "objects")
    for b in model.bodies:
        if b.name in skipped:
            continue
        el = ET.SubElement(objs, "Body", name=osim_name(b.name))
        I = b.inertial.I_c
        ET.SubElement(el, "mass").text = _num(b.inertial.mass)
        ET.SubElement(el, "mass_center").text = _vec(b.inertial.com)
        ET.SubElement(el, "inertia").text = _vec([I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2]])
    jobjs = ET.SubElement(ET.SubElement(m, "JointSet", name="jointset"), "objects")
    forces = []
    for oj in joints:
        j0 = oj.parts[0]
        el = ET.SubElement(jobjs, oj.kind, name=oj.name)
        ET.SubElement(el, "socket_parent_frame").text = f"{oj.name}_parent"
        ET.SubElement(el, "socket_child_frame").text = f"{oj.name}_child"
        if oj.kind == "PinJoint":
            R_a = _align(np.array([0.0, 0.0, 1.0]), j0.axis)
        elif oj.kind == "SliderJoint":
            R_a = _align(np.array([1.0, 0.0, 0.0]), j0.axis)
        else:
            R_a = np.eye(3)
        moving = [j for j in oj.parts if j.kind != "fixed"]
        if moving:
            cs = ET.SubElement(el, "coordinates")
            for j in moving:
                _coordinate(cs, coords[j.name][1], j, *start[j.name])
        if oj.kind == "CustomJoint":
            st = ET.SubElement(el, "SpatialTransform")
            for kind, tags in (("revolute", ("rotation1", "rotation2", "rotation3")),
                               ("prismatic", ("translation1", "translation2", "translation3"))):
                group = [j for j in oj.parts if j.kind == kind]
                axes = [j.axis for j in group] + _spare_axes([j.axis for j in group])
                for k, tag in enumerate(tags):
                    _linear_axis(st, tag, coords[group[k].name][1] if k < len(group) else None, axes[k])
        frames = ET.SubElement(el, "frames")
        parent_path = "/ground" if j0.parent is None else f"/bodyset/{osim_name(j0.parent)}"
        _frame(frames, f"{oj.name}_parent", parent_path, j0.p_PJ, j0.R_PJ @ R_a)
        _frame(frames, f"{oj.name}_child", f"/bodyset/{osim_name(oj.child)}", np.zeros(3), R_a)
        for j in moving:
            if j.spring is not None and (j.spring.k or j.spring.c):
                forces.append((j, coords[j.name][1]))
    fobjs = ET.SubElement(ET.SubElement(m, "ForceSet", name="forceset"), "objects")
    for j, cname in forces:
        f = ET.SubElement(fobjs, "SpringGeneralizedForce", name=osim_name(f"{j.name}_spring"))
        ET.SubElement(f, "coordinate").text = cname
        ET.SubElement(f, "stiffness").text = _num(j.spring.k)
        ET.SubElement(f, "rest_length").text = _num(j.spring.q0)
        ET.SubElement(f, "viscosity").text = _num(j.spring.c)
    mobjs = ET.SubElement(ET.SubElement(m, "MarkerSet", name="markerset"), "objects")
    for s in model.sites:
        mk = ET.SubElement(mobjs, "Marker", name=osim_name(s.name))
        ET.SubElement(mk, "socket_parent_frame").text = f"/bodyset/{osim_name(s.body)}"
        ET.SubElement(mk, "location").text = _vec(s.p_BS)
        ET.SubElement(mk, "fixed").text = "true"
    ET.indent(doc, space="\t")
    return '<?xml version="1.0" encoding="UTF-8" ?>\n' + ET.tostring(doc, encoding="unicode") + "\n"


def write_osim(model, path, *, x0=None) -> Path:
    """Write :func:`to_osim` of ``model`` (a :class:`Model` or a System) to ``path``, atomically."""
    path = Path(path)
    atomic_write_text(path, to_osim(model, x0=x0))
    return path
