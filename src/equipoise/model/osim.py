"""An OpenSim ``.osim`` model's skeleton as an equipoise :class:`~equipoise.model.Model` (standard-library XML).

:func:`load_osim` reads the bodies (mass, centre of mass, inertia about it), the joints with their
coordinates and axes, the markers (as sites) and gravity of an OpenSim 4 model, so that a user's OpenSim
model can carry equipment here.  ``tests/opensim/test_osim_import.py`` checks the mass matrix and bias
forces against OpenSim's own (in a subprocess) at random states, on pose2sim's
``Model_Pose2Sim_simple.osim`` among others.

Joints
------
An OpenSim joint places a frame ``F`` on its parent body and ``M`` on its child, and moves ``M`` in
``F``.  Each coordinate becomes one equipoise joint named after it, in a chain of massless bodies
(``<coordinate>_frame``) from the parent to the child.  The equipoise frame of the child body is ``M``
(after the joint's fixed turns): its mass properties, markers and children are carried over into it.

* ``PinJoint``: a hinge about ``F``'s z; ``SliderJoint``: a slider along x; ``WeldJoint``: fixed;
  ``UniversalJoint``: hinges about x, then the turned y.
* ``CustomJoint``: the ``SpatialTransform``'s translations (along axes of ``F``) come first, then its three
  rotations in order, each about its axis in the frame the previous ones turned.  An axis whose
  function is ``LinearFunction`` with slope ±1 (or a ``MultiplierFunction`` of one) moves with its
  coordinate, the intercept as a fixed offset; a ``Constant`` is a fixed offset.  An axis whose
  function is not linear (``SimmSpline``: a knee's translation following the knee angle) has no
  equivalent in a tree of one-coordinate joints: it is refused, naming the joint and axis, unless
  ``drop`` includes ``"splines"``, which freezes each such axis at its value at the coordinates'
  default values (``SimmSpline`` is evaluated as OpenSim does; other non-linear functions are refused);
  a coordinate that then moves no axis is left out.  A slope other
  than ±1, or a coordinate moving two axes, is refused.
* Other joint types (``BallJoint``, ``FreeJoint``, ``GimbalJoint``, ...) are refused, naming them.

Coordinate ranges become the joints' limits (not enforced in the dynamics, as for URDF); ``locked`` or
``prescribed`` coordinates are refused unless ``drop`` includes ``"locks"`` (they are then free).

Forces and constraints
----------------------
``SpringGeneralizedForce`` is a coordinate spring-damper, exactly a :class:`~equipoise.model.JointSpring`
(so an exported model comes back with its equipment's springs).  Muscles are refused, naming them,
unless ``drop`` includes ``"muscles"``; every other force (actuators, contact forces, other springs) unless
it includes ``"forces"``; constraints unless ``"constraints"``.  Contact geometry, display geometry, wrap
objects, controllers and probes do not change the tree's dynamics and are ignored.

Markers become sites, with the axes of the frame they are on (the body's own, in the file), so that
equipment attached to them has axes an OpenSim user can see.
"""

from __future__ import annotations

from pathlib import Path
from typing import Iterable, Mapping

import numpy as np

from equipoise.errors import InvalidModelError, ModelImportError
from equipoise.model.description import Body, Inertial, Joint, JointSpring, Model, Site
from equipoise.model.osim_xml import (IDENTITY, Frames, Pose, axis_rotation, compose, inverse, simm_spline,
                                      numbers, objects, read_document, text, transform_function)

DROPPABLE = ("muscles", "forces", "constraints", "splines", "locks")
GRAVITY_OPENSIM = (0.0, -9.80665, 0.0)
"""OpenSim's gravity when a model does not state it."""

_ROT = ("rotation1", "rotation2", "rotation3")
_TRANS = ("translation1", "translation2", "translation3")
_FIXED_AXES = {
    "PinJoint": [("rotation", (0, 0, 1))],
    "SliderJoint": [("translation", (1, 0, 0))],
    "WeldJoint": [],
    "UniversalJoint": [("rotation", (1, 0, 0)), ("rotation", (0, 1, 0))],
}


def _is_muscle(tag: str) -> bool:
    return "Muscle" in tag


def _check_forces(model_el, path: Path, drop: set[str]) -> dict[str, JointSpring]:
    """Coordinate springs by coordinate name; muscles, other forces and constraints refused unless dropped."""
    springs, muscles, others = {}, [], []
    for f in objects(model_el, "ForceSet"):
        name = f.get("name") or "?"
        if f.tag == "SpringGeneralizedForce":
            where = f"{path}: SpringGeneralizedForce {name}"
            springs[text(f, "coordinate")] = JointSpring(
                k=float(numbers(f, "stiffness", 1, where, default=[0.0])[0]),
                c=float(numbers(f, "viscosity", 1, where, default=[0.0])[0]),
                q0=float(numbers(f, "rest_length", 1, where, default=[0.0])[0]))
        elif _is_muscle(f.tag):
            muscles.append(f"{f.tag} {name}")
        else:
            others.append(f"{f.tag} {name}")
    constraints = [f"{c.tag} {c.get('name') or '?'}" for c in objects(model_el, "ConstraintSet")]
    problems = []
    for what, items, key in (("muscles", muscles, "muscles"), ("forces", others, "forces"),
                             ("constraints", constraints, "constraints")):
        if items and key not in drop:
            shown = ", ".join(items[:8]) + (f" and {len(items) - 8} more" if len(items) > 8 else "")
            problems.append(f"{len(items)} {what} ({shown}); a tree has no equivalent, pass drop=('{key}',) to "
                            "load the skeleton without them")
    if problems:
        raise ModelImportError(f"{path}: " + "; ".join(problems))
    return springs


class _Builder:
    """The equipoise bodies and joints, grown joint by joint from the ground."""

    def __init__(self, path: Path, drop: set[str], springs: dict[str, JointSpring]):
        self.path, self.drop, self.springs = path, drop, springs
        self.bodies: list[Body] = []
        self.joints: list[Joint] = []
        self.to_eq: dict[str | None, Pose] = {None: IDENTITY}  # OpenSim body frame -> its equipoise frame
        self.used: set[str] = set()
        self.spring_used: set[str] = set()

    def fresh(self, stem: str) -> str:
        out, k = stem, 1
        while out in self.used:
            out, k = f"{stem}{k}", k + 1
        self.used.add(out)
        return out

    def axes(self, jel, where: str) -> list[tuple[str, str, np.ndarray, tuple]]:
        """``(kind, coordinate or '', axis, function)`` per transform axis, translations first."""
        coords = [c.get("name") for c in jel.findall("coordinates/Coordinate")]
        if jel.tag in _FIXED_AXES:
            spec = _FIXED_AXES[jel.tag]
            if len(coords) != len(spec):
                raise ModelImportError(f"{where}: a {jel.tag} has {len(spec)} coordinates, this one {len(coords)}")
            out = [(k, c, np.array(a, float), ("linear", 1.0, 0.0)) for (k, a), c in zip(spec, coords)]
            return sorted(out, key=lambda t: t[0] != "translation")
        if jel.tag != "CustomJoint":
            raise ModelImportError(f"{where}: not supported (PinJoint, SliderJoint, WeldJoint, "
                                   "UniversalJoint and CustomJoint are); express it as a CustomJoint")
        st = jel.find("SpatialTransform")
        out = []
        for names, kind in ((_TRANS, "translation"), (_ROT, "rotation")):
            for n in names:
                ta = None if st is None else st.find(f"TransformAxis[@name='{n}']")
                if ta is None:
                    continue
                w = f"{where}, {n}"
                cs = text(ta, "coordinates").split()
                axis = numbers(ta, "axis", 3, w)
                norm = float(np.linalg.norm(axis))
                if norm < 1e-12:
                    raise ModelImportError(f"{w}: zero axis")
                fn = transform_function(ta, w)
                if len(cs) > 1:
                    raise ModelImportError(f"{w}: a function of {len(cs)} coordinates ({', '.join(cs)}) has no "
                                           "equivalent in a tree of one-coordinate joints")
                out.append((kind, cs[0] if cs else "", axis / norm, fn))
        return out

    def default(self, jel, coord: str) -> float:
        for c in jel.findall("coordinates/Coordinate"):
            if c.get("name") == coord:
                return float(numbers(c, "default_value", 1, f"{self.path}: coordinate {coord}", default=[0.0])[0])
        return 0.0

    def add(self, jel, parent: str | None, X_PF: Pose, child: str, X_CM: Pose, child_inertial: Inertial) -> None:
        jname = jel.get("name") or "?"
        where = f"{self.path}: {jel.tag} {jname}"
        coord_el = {c.get("name"): c for c in jel.findall("coordinates/Coordinate")}
        for cname, c in coord_el.items():
            if text(c, "locked") == "true" or text(c, "prescribed") == "true":
                if "locks" not in self.drop:
                    raise ModelImportError(f"{where}: coordinate {cname} is locked or prescribed; a tree has no "
                                           "equivalent, pass drop=('locks',) to load it as a free coordinate")
        moving, seen = [], {}
        pending = compose(self.to_eq[parent], X_PF)  # the next joint frame in the current equipoise frame
        current = parent
        for kind, coord, axis, fn in self.axes(jel, where):
            w = f"{where}, {kind} axis {axis.tolist()}"
            if fn[0] == "spline" or fn[0] == "other":
                if fn[0] == "other" or "splines" not in self.drop:
                    what = fn[1] if fn[0] == "other" else "a spline"
                    raise ModelImportError(f"{w}: its function is {what}, not linear; a tree of one-coordinate "
                                           "joints has no equivalent; pass drop=('splines',) to freeze it at the "
                                           "coordinates' default values")
                fn = ("constant", simm_spline(fn[1], fn[2], self.default(jel, coord)) if coord else fn[2][0])
            if fn[0] == "linear" and not coord:
                fn = ("constant", fn[2])
            if fn[0] == "constant":
                value = fn[1]
                if kind == "translation":
                    pending = (pending[0], pending[1] + pending[0] @ (axis * value))
                else:
                    pending = (pending[0] @ axis_rotation(axis, value), pending[1])
                continue
            slope, intercept = fn[1], fn[2]
            if abs(abs(slope) - 1.0) > 1e-12:
                raise ModelImportError(f"{w}: coordinate {coord} moves it with slope {slope}; only ±1 has an "
                                       "equivalent in an equipoise joint")
            if coord in seen:
                raise ModelImportError(f"{w}: coordinate {coord} moves two axes ({seen[coord]} and this one)")
            seen[coord] = kind
            R, p = pending
            if kind == "translation":
                p = p + R @ (axis * intercept)
            else:
                R = R @ axis_rotation(axis, intercept)
            moving.append((coord, "prismatic" if kind == "translation" else "revolute", slope * axis, R, p))
            pending = IDENTITY  # a slider does not turn its frame: later translations stay along F's axes
        if not moving:
            j = Joint(self.fresh(jname), "fixed", current, child, R_PJ=pending[0], p_PJ=pending[1])
            self.joints.append(j)
            self.bodies.append(Body(child, child_inertial))
        for k, (coord, kind, axis, R, p) in enumerate(moving):
            last = k == len(moving) - 1
            body = child if last else self.fresh(f"{coord}_frame")
            spring = self.springs.get(coord)
            if spring is not None:
                self.spring_used.add(coord)
            c = coord_el.get(coord)
            lo, hi = (numbers(c, "range", 2, f"{where}: coordinate {coord}", default=[-np.inf, np.inf])
                      if c is not None and c.find("range") is not None else (-np.inf, np.inf))
            self.joints.append(Joint(coord, kind, current, body, axis=axis, p_PJ=p, R_PJ=R, lower=min(lo, hi),
                                     upper=max(lo, hi), spring=spring))
            self.bodies.append(Body(body, Inertial(0.0) if not last else child_inertial))
            current = body
        # the child's equipoise frame is M after the fixed turns left over: its data there
        X_EC = compose(pending if moving else IDENTITY, inverse(X_CM))
        self.to_eq[child] = X_EC
        self.bodies[-1] = Body(child, _carry(child_inertial, X_EC))


def _carry(inertial: Inertial, X: Pose) -> Inertial:
    R, p = X
    I = R @ inertial.I_c @ R.T
    return Inertial(inertial.mass, R @ inertial.com + p, 0.5 * (I + I.T))


def _inertial(bel, where: str) -> Inertial:
    mass = float(numbers(bel, "mass", 1, where, default=[0.0])[0])
    com = numbers(bel, "mass_center", 3, where, default=[0, 0, 0])
    if bel.find("inertia") is not None:
        xx, yy, zz, xy, xz, yz = numbers(bel, "inertia", 6, where)
    else:
        xx, yy, zz, xy, xz, yz = (float(numbers(bel, f"inertia_{k}", 1, where, default=[0.0])[0])
                                  for k in ("xx", "yy", "zz", "xy", "xz", "yz"))
    return Inertial(mass, com, np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]]))


def clip_inertia(I: np.ndarray) -> np.ndarray:
    """``I`` with its largest principal moment lowered to the sum of the other two where it exceeds it.

    The least change to the largest moment that makes a tensor physical (a rigid body's moments obey the
    triangle inequality); OpenSim accepts such tensors, equipoise's model check does not.
    """
    ev, V = np.linalg.eigh(0.5 * (I + I.T))
    if ev[2] <= ev[0] + ev[1]:
        return np.array(I, float)
    ev = np.array([ev[0], ev[1], ev[0] + ev[1]])
    out = V @ np.diag(ev) @ V.T
    return 0.5 * (out + out.T)


def load_osim(path, *, drop: Iterable[str] = (), name: str | None = None, gravity=None,
              sites: Mapping[str, tuple] | None = None, clip_inertias: bool = False) -> Model:
    """The equipoise :class:`Model` of an OpenSim 4 ``.osim`` file (see the module docstring).

    ``drop`` names what to discard (or, for ``"splines"``, freeze) instead of refusing the file:
    any of :data:`DROPPABLE`.  ``gravity`` (a world vector) replaces the file's.  ``sites`` adds named
    sites, ``{site: (body, p_B)}`` or ``(body, p_B, R_B)`` in the file's frame of that body, beside the
    file's markers (which become sites).  OpenSim accepts
    inertias whose principal moments break the triangle inequality (pose2sim's toes), which no rigid
    body has; they are refused, naming the bodies, unless ``clip_inertias`` lowers each such largest
    moment to the sum of the other two (:func:`clip_inertia`).
    """
    path = Path(path)
    drop = set(drop)
    bad = sorted(drop - set(DROPPABLE))
    if bad:
        raise ModelImportError(f"drop: unknown {', '.join(bad)}; choose from {', '.join(DROPPABLE)}")
    if not path.is_file():
        raise ModelImportError(f"{path}: no such file")
    mel = read_document(path)
    springs = _check_forces(mel, path, drop)
    frames = Frames(mel, path)
    inertials = {b.get("name"): _inertial(b, f"{path}: body {b.get('name')}") for b in objects(mel, "BodySet")}
    if clip_inertias:
        inertials = {b: Inertial(i.mass, i.com, clip_inertia(i.I_c)) for b, i in inertials.items()}
    by_child: dict[str, tuple] = {}
    for jel in objects(mel, "JointSet"):
        jname = jel.get("name") or "?"
        where, owner = f"{path}: {jel.tag} {jname}", f"/jointset/{jname}"
        P, X_PF = frames.on_body(frames.resolve(owner, text(jel, "socket_parent_frame"), where), where)
        C, X_CM = frames.on_body(frames.resolve(owner, text(jel, "socket_child_frame"), where), where)
        if C is None:
            raise ModelImportError(f"{where}: its child is the ground; reverse the joint")
        if C in by_child:
            raise ModelImportError(f"{where}: body {C} already has joint {by_child[C][0].get('name')}; a closed "
                                   "loop has no tree equivalent")
        by_child[C] = (jel, P, X_PF, X_CM)
    orphans = [b for b in inertials if b not in by_child]
    if orphans:
        raise ModelImportError(f"{path}: bodies without a joint: {', '.join(orphans)}")
    builder = _Builder(path, drop, springs)
    builder.used.update(inertials)
    builder.used.update(c.get("name") for c in mel.iter("Coordinate"))
    todo = list(by_child)  # file order, except that a body waits for its parent
    while True:
        ready = next((C for C in todo if by_child[C][1] is None or by_child[C][1] in builder.to_eq), None)
        if ready is None:
            break
        jel, P, X_PF, X_CM = by_child[ready]
        builder.add(jel, P, X_PF, ready, X_CM, inertials[ready])
        todo.remove(ready)
    unreached = sorted(set(by_child) - set(builder.to_eq))
    if unreached:
        raise ModelImportError(f"{path}: bodies not connected to the ground: {', '.join(unreached)}")
    unknown = sorted(set(springs) - builder.spring_used)
    if unknown:
        raise ModelImportError(f"{path}: SpringGeneralizedForce on {', '.join(unknown)}: no such moving coordinate")
    markers = []
    for mk in objects(mel, "MarkerSet"):
        where = f"{path}: marker {mk.get('name')}"
        B, X_BF = frames.on_body(frames.resolve(f"/markerset/{mk.get('name')}", text(mk, "socket_parent_frame"),
                                                where), where)
        if B is None:
            continue  # a marker on the ground moves with nothing
        R, p = compose(builder.to_eq[B], X_BF)  # a marker's axes: those of the frame it is on
        markers.append(Site(mk.get("name"), B, R @ numbers(mk, "location", 3, where) + p, R))
    for sname, (bname, p_B, *R_B) in (sites or {}).items():
        if bname not in inertials:
            raise ModelImportError(f"sites.{sname}: no body '{bname}' in the model")
        R, p = builder.to_eq[bname]
        R_BS = np.asarray(R_B[0], float) if R_B else np.eye(3)
        markers.append(Site(sname, bname, R @ np.asarray(p_B, float) + p, R @ R_BS))
    g = numbers(mel, "gravity", 3, f"{path}: model", default=GRAVITY_OPENSIM) if gravity is None else gravity
    try:
        return Model(name or mel.get("name") or path.stem, tuple(builder.bodies), tuple(builder.joints),
                     tuple(markers), gravity=np.asarray(g, float))
    except InvalidModelError as exc:
        index = {i: b.name for i, b in enumerate(builder.bodies)}
        problems = [p + (f" (body {index[int(p[7:p.index(']')])]}; clip_inertias=True lowers the largest moment "
                         "to the sum of the other two)" if p.startswith("bodies[") and "triangle" in p else "")
                    for p in exc.problems]
        raise InvalidModelError(problems, source=str(path)) from None
