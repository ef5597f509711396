"""URDF and MJCF files into an equipoise :class:`~equipoise.model.Model`, through MuJoCo's own compiler.

:func:`load_model` parses the file with ``mujoco.MjSpec``, compiles it and
reads the compiled ``MjModel``: its body tree, joint types, axes and anchors,
and the compiled mass properties.  One compiler serves both formats, so the
file's own conventions (MJCF degrees or radians per ``<compiler angle>``, URDF
radians, ``<default>`` classes, inertias from geoms, ``euler``/``axisangle``
orientations) are resolved exactly as MuJoCo resolves them.

Known traps, each handled here and tested in tests/humans/test_importer.py:

* **Fixed links are not fused.** MuJoCo fuses static bodies by default for
  URDF, the world-fixed root link included, which drops its mass;
  ``fusestatic`` is turned off, and every link stays a body (a link without a
  joint becomes a fixed joint).
* **Massless links load.** MuJoCo refuses moving bodies lighter than
  ``mjMINVAL``; the file is compiled twice, with mass and inertia bounds of
  ``1e-15`` and ``2e-15``, and every mass or principal moment that the bound
  changed is read as the zero the file gave.  The model's own check then
  refuses a coordinate that moves no mass or inertia at all, naming it.
* **Inertias** are compiled to principal moments plus a rotation
  (``body_inertia``, ``body_iquat``): the tensor is rebuilt as ``R diag Rᵀ``
  about ``body_ipos``.
* **Joint anchors and references.** An equipoise joint turns its child frame
  about an axis through the frame's origin at ``q = 0``; a MuJoCo joint has an
  anchor (``pos``) and a reference (``ref``).  The equipoise body frame sits at
  the anchor and the joint placement absorbs ``ref``, so an equipoise
  coordinate *is* MuJoCo's ``qpos`` and springs keep ``springref``.  A body
  with several joints becomes a chain of massless bodies, one per joint
  (``<joint>_frame``), applied in MuJoCo's order.
* **Free joints** become a floating base of six coordinates, ``<body>_tx,
  _ty, _tz`` along the world axes, then ``<body>_rz, _rx, _ry`` about the
  body's own z, x, y axes (body-fixed Z-X-Y Euler angles, singular at
  ``_rx = ±90°``), measured from the file's pose.  Ball joints are refused.
* **Equality constraints** (joint couplings, welds, connects) have no tree
  equivalent: refused, naming the elements, unless ``drop`` includes
  ``"equalities"``.  Likewise ``"armature"`` (rotor inertia, which equipoise's
  bodies do not have), ``"frictionloss"``, ``"gravcomp"``, ``"fluid"`` and
  passive ``"tendons"``: each is refused unless dropped, never silently lost.

Contacts, geoms' collision properties, actuators and sensors are not part of
the tree's dynamics and are ignored.  Gravity is the file's.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path
from typing import Iterable, Mapping

import numpy as np

from equipoise.errors import InvalidModelError, ModelImportError, PeerUnavailableError
from equipoise.model.description import Body, Inertial, Joint, JointSpring, Model, Site

FORMATS = {".urdf": "URDF", ".xml": "MJCF", ".mjcf": "MJCF"}
DROPPABLE = ("equalities", "armature", "frictionloss", "gravcomp", "fluid", "tendons")
BOUND = 1e-15
"""The mass and inertia bound of the first compile (MuJoCo's ``mjMINVAL``); the second uses twice it."""


def _mujoco():
    try:
        import mujoco
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise PeerUnavailableError("loading URDF or MJCF needs the 'mujoco' package (pip install mujoco)") from exc
    return mujoco


def _quat_to_matrix(q) -> np.ndarray:
    w, x, y, z = np.asarray(q, float) / np.linalg.norm(q)
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def _rot(axis, angle) -> np.ndarray:
    a = np.asarray(axis, float)
    K = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * K @ K


@dataclass(frozen=True)
class ImportOptions:
    """How a file becomes a tree: ``base`` (``None``, ``"floating"`` or a root body to weld) and ``drop``."""

    base: str | None = None
    drop: tuple[str, ...] = ()


def _spec(path: Path, opts: ImportOptions, bound: float):
    """The file's MjSpec with equipoise's compiler settings and the requested edits."""
    mujoco = _mujoco()
    try:
        spec = mujoco.MjSpec.from_file(str(path))
    except Exception as exc:  # MuJoCo's parser: a malformed file
        raise ModelImportError(f"{path}: MuJoCo cannot parse this file: {exc}") from None
    spec.compiler.fusestatic = False
    spec.compiler.boundmass = bound
    spec.compiler.boundinertia = bound
    spec.compiler.balanceinertia = False
    spec.compiler.settotalmass = -1
    problems = []
    dropped = set(opts.drop)

    def refuse(what, names, key):
        problems.append(f"{what}: {', '.join(names)}; a tree has no equivalent, pass drop=('{key}',) to load "
                        f"the model without them")

    if spec.equalities:
        eqs = []
        for e in spec.equalities:
            objs = [o for o in (e.name1, e.name2) if o]
            kind = str(e.type).split("_")[-1].lower()
            eqs.append(f"{kind} {' - '.join(objs) or e.name or '?'}")
        if "equalities" in dropped:
            for e in list(spec.equalities):
                spec.delete(e)
        else:
            refuse("equality constraints couple", eqs, "equalities")
    for attr, key in (("armature", "armature"), ("frictionloss", "frictionloss")):
        joints = [j for j in spec.joints if float(getattr(j, attr)) != 0.0]
        if joints and key in dropped:
            for j in joints:
                setattr(j, attr, 0.0)
        elif joints:
            refuse(f"joints with {attr}", [j.name or "?" for j in joints], key)
    grav = [b for b in spec.bodies if float(b.gravcomp) != 0.0]
    if grav and "gravcomp" in dropped:
        for b in grav:
            b.gravcomp = 0.0
    elif grav:
        refuse("bodies with gravity compensation", [b.name or "?" for b in grav], "gravcomp")
    if spec.option.density != 0 or spec.option.viscosity != 0:
        if "fluid" in dropped:
            spec.option.density = spec.option.viscosity = 0.0
        else:
            refuse("fluid forces (option density/viscosity)", ["option"], "fluid")
    tendons = [t for t in spec.tendons if np.any(np.asarray(t.stiffness) != 0) or np.any(np.asarray(t.damping) != 0)]
    if tendons and "tendons" in dropped:
        for t in tendons:
            t.stiffness, t.damping = np.zeros_like(np.asarray(t.stiffness)), np.zeros_like(np.asarray(t.damping))
    elif tendons:
        refuse("passive tendons (stiffness or damping)", [t.name or "?" for t in tendons], "tendons")
    balls = [j.name or "?" for j in spec.joints if j.type == mujoco.mjtJoint.mjJNT_BALL]
    if balls:
        problems.append(f"ball joints {', '.join(balls)}: no 3-DOF joint in an equipoise tree; replace each by "
                        "three hinges")
    if problems:
        raise ModelImportError(f"{path}: " + "; ".join(problems))
    _set_base(spec, path, opts.base)
    return spec


def _set_base(spec, path: Path, base: str | None) -> None:
    """Weld a root body, or give root bodies a six-coordinate floating base (free joints always get one)."""
    mujoco = _mujoco()
    roots = list(spec.worldbody.bodies)
    posed = None  # the compiled root poses, where a floating base needs them
    if base not in (None, "floating") and base not in {b.name for b in roots}:
        names = ", ".join(b.name or "?" for b in roots)
        raise ModelImportError(f"{path}: base '{base}' is not a body attached to the world; the tree cannot be "
                               f"re-rooted here: choose 'floating' or one of the root bodies: {names}")
    for body in roots:
        free = [j for j in body.joints if j.type == mujoco.mjtJoint.mjJNT_FREE]
        for j in free:
            spec.delete(j)
        if body.name == base or (not free and base != "floating"):
            continue  # welded to the world
        if not free and list(body.joints):
            raise ModelImportError(f"{path}: root body '{body.name}' already has joints; a floating base goes on a "
                                   "body welded to the world or with a free joint")
        if posed is None:
            posed = _compile(spec.copy(), path)
        # the body's orientation in the world as compiled (euler, axisangle, enclosing frames resolved)
        bid = mujoco.mj_name2id(posed, mujoco.mjtObj.mjOBJ_BODY, body.name) if body.name else -1
        R0 = _quat_to_matrix(posed.body_quat[bid] if bid > 0 else body.quat)
        stem = body.name or "root"
        # explicit attributes, so that the file's <default> joint class does not apply to these joints
        plain = dict(limited=mujoco.mjtLimited.mjLIMITED_FALSE, armature=0.0, damping=0.0, stiffness=0.0,
                     frictionloss=0.0, springref=0.0, ref=0.0, pos=[0.0, 0.0, 0.0])
        # translations along the world axes (body axes R0ᵀ e_i), then body-fixed z, x, y rotations
        for axis, sfx in ((0, "tx"), (1, "ty"), (2, "tz")):
            body.add_joint(name=f"{stem}_{sfx}", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=R0[axis, :], **plain)
        for axis, sfx in (((0, 0, 1), "rz"), ((1, 0, 0), "rx"), ((0, 1, 0), "ry")):
            body.add_joint(name=f"{stem}_{sfx}", type=mujoco.mjtJoint.mjJNT_HINGE, axis=axis, **plain)


def _compile(spec, path: Path):
    try:
        return spec.compile()
    except Exception as exc:
        raise ModelImportError(f"{path}: MuJoCo cannot compile this model: {exc}") from None


def compile_mujoco(path, *, base: str | None = None, drop: Iterable[str] = (), bound: float = BOUND):
    """The compiled ``mujoco.MjModel`` that :func:`load_model` reads (same edits), e.g. for cross-checks."""
    path, opts = _check_args(path, base, drop)
    return _compile(_spec(path, opts, bound), path)


def _check_args(path, base, drop) -> tuple[Path, ImportOptions]:
    path = Path(path)
    if path.suffix.lower() not in FORMATS:
        raise ModelImportError(f"{path}: unknown model format '{path.suffix}'; expected one of "
                               f"{', '.join(FORMATS)}")
    if not path.is_file():
        raise ModelImportError(f"{path}: no such file")
    bad = sorted(set(drop) - set(DROPPABLE))
    if bad:
        raise ModelImportError(f"drop: unknown {', '.join(bad)}; choose from {', '.join(DROPPABLE)}")
    return path, ImportOptions(base, tuple(drop))


def load_model(path, *, base: str | None = None, drop: Iterable[str] = (), name: str | None = None,
               sites: Mapping[str, tuple] | None = None, gravity=None, clip_inertias: bool = False) -> Model:
    """The equipoise :class:`Model` of a URDF (``.urdf``), MJCF (``.xml``, ``.mjcf``) or OpenSim (``.osim``) file.

    An ``.osim`` file is read by :func:`equipoise.model.osim.load_osim` (no MuJoCo involved): its
    ``drop`` names are that module's, ``base`` does not apply and ``clip_inertias`` only applies there.

    ``base``: ``None`` keeps the file's base (a URDF root link is welded to the
    world; an MJCF free joint becomes a six-coordinate floating base);
    ``"floating"`` gives every root body a floating base; a root body's name
    welds that body to the world.  ``drop`` names features to discard instead
    of refusing the file (see :data:`DROPPABLE` and the module docstring).
    ``sites`` adds named sites, ``{site: (body, p_B)}`` or ``(body, p_B, R_B)``
    with the placement in the file's frame of that body (MJCF ``<site>``
    elements are read as well).  ``gravity`` (a world vector) replaces the
    file's: URDF has no gravity, and MuJoCo (like Pinocchio) then assumes
    ``(0, 0, -9.81)``, which is wrong for a Y-up (ISB) model such as
    example-robot-data's ``human.urdf`` (pass ``gravity=(0, -9.81, 0)``).
    """
    if Path(path).suffix.lower() == ".osim":
        return _load_osim(Path(path), base=base, drop=drop, name=name, sites=sites, gravity=gravity,
                          clip_inertias=clip_inertias)
    if clip_inertias:
        raise ModelImportError(f"{path}: clip_inertias applies to OpenSim .osim files")
    path, opts = _check_args(path, base, drop)
    m1 = _compile(_spec(path, opts, BOUND), path)
    m2 = _compile(_spec(path, opts, 2 * BOUND), path)
    try:
        model = _to_model(m1, m2, name or _model_name(m1, path), sites or {})
        return model if gravity is None else replace(model, gravity=np.asarray(gravity, float))
    except InvalidModelError as exc:
        raise InvalidModelError(exc.problems, source=str(path)) from None


def _load_osim(path: Path, *, base, drop, name, sites, gravity, clip_inertias) -> Model:
    """An OpenSim ``.osim`` file: :func:`equipoise.model.osim.load_osim`."""
    from equipoise.model.osim import load_osim

    if base is not None:
        raise ModelImportError(f"{path}: base applies to URDF and MJCF files; an OpenSim model has its own base "
                               "(its ground joint)")
    return load_osim(path, drop=drop, name=name, gravity=gravity, sites=sites, clip_inertias=clip_inertias)


def _model_name(m, path: Path) -> str:
    mujoco = _mujoco()
    return mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_MODEL, 0) or path.stem


def _names(m, obj, n: int, stem: str) -> list[str]:
    mujoco = _mujoco()
    return [mujoco.mj_id2name(m, obj, i) or f"{stem}{i}" for i in range(n)]


def _to_model(m1, m2, name: str, extra_sites: Mapping[str, tuple]) -> Model:
    """Read the compiled model ``m1``; ``m2`` (bounds doubled) tells which masses and moments the bound raised."""
    mujoco = _mujoco()
    bnames = _names(m1, mujoco.mjtObj.mjOBJ_BODY, m1.nbody, "body")
    jnames = _names(m1, mujoco.mjtObj.mjOBJ_JOINT, m1.njnt, "joint")
    used = set(bnames) | set(jnames)

    def fresh(stem):
        out, k = stem, 1
        while out in used:
            out, k = f"{stem}{k}", k + 1
        used.add(out)
        return out

    hinge, slide = int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE)
    bodies, joints = [], []
    offset = {0: np.zeros(3)}  # equipoise frame origin of each MuJoCo body, in that body's coordinates
    eq_name = {0: None}
    for b in range(1, m1.nbody):
        P = int(m1.body_parentid[b])
        R_Pb = _quat_to_matrix(m1.body_quat[b])
        p_Pb = np.asarray(m1.body_pos[b], float) - offset[P]
        parent = eq_name[P]
        adr, num = int(m1.body_jntadr[b]), int(m1.body_jntnum[b])
        if num == 0:
            joints.append(Joint(fresh(f"{bnames[b]}_weld"), "fixed", parent, bnames[b], p_PJ=p_Pb, R_PJ=R_Pb))
            off = np.zeros(3)
        a_prev = np.zeros(3)
        for k, j in enumerate(range(adr, adr + num)):
            jt = int(m1.jnt_type[j])
            if jt not in (hinge, slide):
                raise ModelImportError(f"joint '{jnames[j]}' of type {mujoco.mjtJoint(jt).name}: only hinges and "
                                       "slides inside the tree")
            axis = np.asarray(m1.jnt_axis[j], float)
            a = np.asarray(m1.jnt_pos[j], float)
            ref = float(m1.qpos0[m1.jnt_qposadr[j]])
            R_base, p_PJ = (R_Pb, p_Pb + R_Pb @ a) if k == 0 else (np.eye(3), a - a_prev)
            if jt == hinge:
                kind, R_PJ = "revolute", R_base @ _rot(axis, -ref)
            else:
                kind, R_PJ, p_PJ = "prismatic", R_base, p_PJ - R_base @ axis * ref
            last = k == num - 1
            child = bnames[b] if last else fresh(f"{jnames[j]}_frame")
            d = int(m1.jnt_dofadr[j])
            k_s, c_s = float(m1.jnt_stiffness[j]), float(m1.dof_damping[d])
            spring = JointSpring(k=k_s, c=c_s, q0=float(m1.qpos_spring[m1.jnt_qposadr[j]])) if k_s or c_s else None
            lo, hi = (m1.jnt_range[j] if m1.jnt_limited[j] else (-np.inf, np.inf))
            joints.append(Joint(jnames[j], kind, parent, child, axis=axis, p_PJ=p_PJ, R_PJ=R_PJ, lower=lo, upper=hi,
                                spring=spring))
            if not last:
                bodies.append(Body(child, Inertial(0.0)))
            parent, a_prev = child, a
            off = a
        mass = 0.0 if m1.body_mass[b] != m2.body_mass[b] else float(m1.body_mass[b])
        moments = np.where(m1.body_inertia[b] != m2.body_inertia[b], 0.0, m1.body_inertia[b])
        R_I = _quat_to_matrix(m1.body_iquat[b])
        I_c = R_I @ np.diag(moments) @ R_I.T
        bodies.append(Body(bnames[b], Inertial(mass, np.asarray(m1.body_ipos[b], float) - off, 0.5 * (I_c + I_c.T))))
        offset[b], eq_name[b] = off, bnames[b]
    sites = []
    snames = _names(m1, mujoco.mjtObj.mjOBJ_SITE, m1.nsite, "site")
    for s in range(m1.nsite):
        b = int(m1.site_bodyid[s])
        if b == 0:
            continue  # a world site moves with nothing
        sites.append(Site(snames[s], bnames[b], np.asarray(m1.site_pos[s], float) - offset[b],
                          _quat_to_matrix(m1.site_quat[s])))
    index = {n: i for i, n in enumerate(bnames)}
    for sname, (bname, p_B, *R_B) in extra_sites.items():
        if bname not in index or index[bname] == 0:
            raise ModelImportError(f"sites.{sname}: no body '{bname}' in the model")
        sites.append(Site(sname, bname, np.asarray(p_B, float) - offset[index[bname]], *R_B))
    gravity = np.zeros(3) if m1.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_GRAVITY else m1.opt.gravity
    return Model(name, tuple(bodies), tuple(joints), tuple(sites), gravity=np.asarray(gravity, float))


DEFAULT_DENSITY = 1000.0
"""MuJoCo's geom density when a file gives neither mass nor density (kg/m³, water)."""


def density_notes(path) -> list[str]:
    """Bodies whose mass MuJoCo computes from geoms at its default density: advice for :func:`mass_report`.

    A shape left at the default density gives the body the mass of water of
    that volume, a phantom mass in an anthropometric model.
    """
    mujoco = _mujoco()
    path, _ = _check_args(path, None, ())
    spec = mujoco.MjSpec.from_file(str(path))
    mode = spec.compiler.inertiafromgeom
    if mode == mujoco.mjtInertiaFromGeom.mjINERTIAFROMGEOM_FALSE:
        return []
    out = []
    for b in spec.bodies[1:]:
        if b.explicitinertial and mode != mujoco.mjtInertiaFromGeom.mjINERTIAFROMGEOM_TRUE:
            continue
        lo, hi = spec.compiler.inertiagrouprange
        geoms = [g for g in b.geoms if lo <= g.group <= hi and np.isnan(g.mass) and g.density == DEFAULT_DENSITY]
        if geoms:
            out.append(f"body '{b.name}': mass from {len(geoms)} geom(s) at MuJoCo's default density "
                       f"{DEFAULT_DENSITY:g} kg/m³ (no mass or density given in the file)")
    return out


def shipped_human_urdf():
    """example-robot-data's ``human.urdf`` (36 revolute DOF, 74.71 kg) where that package is installed, else None.

    Its frames are Y-up, but URDF carries no gravity: load it with
    ``gravity=(0, -9.81, 0)`` (see docs/humans.md).
    """
    import importlib.metadata

    try:
        dist = importlib.metadata.distribution("example-robot-data")
    except importlib.metadata.PackageNotFoundError:
        return None
    p = Path(dist.locate_file("cmeel.prefix/share/example-robot-data/robots/human_description/robots/human.urdf"))
    return p if p.is_file() else None
