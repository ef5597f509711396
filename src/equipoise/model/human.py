"""Anthropometric human bodies built from de Leva (1996), sagittal or 3D.

:func:`human` builds an immutable :class:`~equipoise.model.Model` of a
standing human from height, mass and sex: segment masses, centres of mass,
radii of gyration and lengths from :mod:`equipoise.model.deleva`, lengths
scaled by ``height / reference stature`` and masses by ``mass``.  docs/humans.md
tables every body, coordinate and site.

Frames and the reference pose
-----------------------------
World axes: x forward, y up, z to the subject's right; gravity ``(0, -9.81, 0)``.
At ``q = 0`` the body stands upright, arms hanging, with every body frame
parallel to the world: a body's origin is the joint centre by which it hangs
from its parent, the foot's sole is at ``y = 0`` and the world origin is on
the floor below the (mid-)ankle joint centre.  Each segment's centre of mass
lies on its endpoint line, and its principal axes are the world axes, with
the de Leva radii of gyration read anatomically: *sagittal* about the
antero-posterior axis (x), *transverse* about the medio-lateral axis (z: the
one the sagittal model turns about), *longitudinal* about the segment's own
axis (y for upright segments, x for the foot).

Segments (de Leva rows, see :mod:`~equipoise.model.deleva`)
-----------------------------------------------------------
``foot`` HEEL-TTIP, ``shank`` KJC-AJC, ``thigh`` HJC-KJC, ``pelvis`` the lower
trunk OMPH-MIDH, ``torso`` the upper and middle trunk SUPR-OMPH combined
(parallel-axis theorem), ``head`` head and neck VERT-CERV, ``upper_arm``
SJC-EJC, ``forearm`` EJC-WJC, ``hand`` WJC-MET3.  The three trunk rows sum to the
whole trunk (mass and length).  Joint centres are stacked on one vertical
line: ankle, knee, hip (MIDH), lumbar (OMPH), neck (SUPR); the shoulder sits on
the trunk line at the MIDS-MIDH length above the hips.  The ankle height
closes the chain so that ``head_top`` is at ``height``: ``height`` minus the
shank, thigh, trunk and head lengths (0.060 ``height`` male, 0.089 female).

Not in de Leva, so this module's approximations: the ankle is above the point a
quarter of the foot length ahead of the heel; the 3D model's hip joint
centres are ``±0.05 height`` and its shoulder joint centres ``±0.10 height``
from the midline; ``back`` and ``chest`` are ``0.06 height`` behind and ahead of
the trunk line (half a chest depth).

The sagittal model lumps left and right limbs (their masses and inertias
added, same line of action): a symmetric lifting model.  With ``legs="both"``
it keeps the legs apart (each with one leg's masses, both in the plane ``z = 0``)
and lumps only the arms: a walking model.

Bases
-----
``base="feet"`` (sagittal only): the foot is welded to the world; coordinates
ankle, knee, hip, lumbar, neck, shoulder, elbow, wrist (the chain runs from the
foot up, so the ankle turns the shank on the foot).  ``base="pelvis"``: the
pelvis is welded at its standing pose.  ``base="floating"``: the pelvis moves on
massless intermediate bodies: ``pelvis_tx, pelvis_ty`` (and ``pelvis_tz``),
translations along the world axes, then ``pelvis_tilt`` about z (and
``pelvis_list`` about x, ``pelvis_rotation`` about y): body-fixed Z-X-Y Euler
angles, ``R_W,pelvis = Rz(tilt) Rx(list) Ry(rotation)``, OpenSim's pelvis
convention.  It is singular at ``list = ±90°`` (z and y axes aligned: the body
lying on its side), never near upright stance.  Translations are measured
from the standing pose, so ``q = 0`` stands.

Every coordinate is an anatomical angle with a sign that means the same motion
on both sides: flexion (dorsiflexion at the ankle) positive, adduction
positive, internal rotation positive; for the lumbar spine and the neck,
lateral bending positive to the right (about +x) and axial rotation positive
to the left (about +y).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal, Sequence

import numpy as np

from equipoise.model import deleva
from equipoise.model.description import GRAVITY_Y_DOWN, Body, Inertial, Joint, Model, Site

Plane = Literal["sagittal", "3d"]
BaseKind = Literal["feet", "pelvis", "floating"]

ANKLE_FROM_HEEL = 0.25
"""Horizontal position of the ankle joint centre on the foot, as a fraction of the foot length from the heel."""

HIP_HALF_WIDTH = 0.05
"""Lateral offset of each hip joint centre from the midline (3D model), as a fraction of height."""

SHOULDER_HALF_WIDTH = 0.10
"""Lateral offset of each shoulder joint centre from the midline (3D model), as a fraction of height."""

TRUNK_HALF_DEPTH = 0.06
"""Distance of the ``back`` and ``chest`` sites from the trunk line, as a fraction of height."""

X, Y, Z = np.eye(3)


@dataclass(frozen=True, eq=False)
class Segment:
    """A segment at the standing pose: mass (kg), centre of mass in world ``p_W`` (m), ``I_c`` in world axes."""

    name: str
    mass: float
    p_W: np.ndarray
    I_c: np.ndarray
    row: str


@dataclass(frozen=True)
class AnatomicalJoint:
    """A joint centre ``p_W`` between two segments; ``dofs`` are ``(coordinate, axis)`` applied in order."""

    name: str
    proximal: str
    distal: str
    p_W: np.ndarray
    dofs: tuple[tuple[str, tuple[float, float, float]], ...]


@dataclass(frozen=True)
class Landmark:
    name: str
    segment: str
    p_W: np.ndarray


@dataclass(frozen=True, eq=False)
class Anthropometry:
    """Segments, joints and sites of a standing human, before a base is chosen."""

    height: float
    mass: float
    sex: str
    plane: str
    segments: dict
    joints: tuple
    landmarks: tuple


def _principal(m: float, L: float, row: deleva.Row, *, horizontal: bool = False) -> np.ndarray:
    rs, rt, rl = (m * (r * L) ** 2 for r in (row.r_sagittal, row.r_transverse, row.r_longitudinal))
    # a horizontal segment (the foot) has its long axis along x; transverse stays about z
    return np.diag([rl, rs, rt]) if horizontal else np.diag([rs, rl, rt])


def _combine(parts: Sequence[tuple[float, np.ndarray, np.ndarray]]) -> tuple[float, np.ndarray, np.ndarray]:
    """Mass, centre of mass and inertia about it of rigidly joined parts ``(m, p, I_c)`` (parallel axes)."""
    m = sum(p[0] for p in parts)
    c = sum(p[0] * p[1] for p in parts) / m
    I = np.zeros((3, 3))
    for mi, pi, Ii in parts:
        d = pi - c
        I += Ii + mi * (d @ d * np.eye(3) - np.outer(d, d))
    return m, c, I


def anthropometry(*, height: float, mass: float, sex: str, plane: str = "sagittal",
                  legs: str = "lumped") -> Anthropometry:
    """The standing human's segments, joints and landmarks (world frame, see the module docstring)."""
    if not (np.isfinite(height) and 0.5 <= height <= 2.5):
        raise ValueError(f"height must be in metres, between 0.5 and 2.5, got {height!r}")
    if not (np.isfinite(mass) and 10.0 <= mass <= 400.0):
        raise ValueError(f"mass must be in kilograms, between 10 and 400, got {mass!r}")
    if plane not in ("sagittal", "3d"):
        raise ValueError(f"plane must be 'sagittal' or '3d', got {plane!r}")
    if legs not in ("lumped", "both"):
        raise ValueError(f"legs must be 'lumped' or 'both', got {legs!r}")
    rows = deleva.table(sex)
    frac = deleva.mass_fractions(sex)
    s = height / deleva.REFERENCE_STATURE[sex]
    L = {k: r.length * s for k, r in rows.items()}
    H = float(height)

    # joint centres on the vertical line x = 0, bottom up
    y_ankle = H - (L["shank_ajc"] + L["thigh"] + L["trunk"] + L["head_cerv"])
    y_knee = y_ankle + L["shank_ajc"]
    y_hip = y_knee + L["thigh"]
    y_omph = y_hip + L["lower_trunk"]
    y_xyph = y_omph + L["mid_trunk"]
    y_supr = y_xyph + L["upper_trunk"]
    y_vert = y_supr + L["head_cerv"]
    y_shoulder = y_hip + L["trunk_mids"]
    y_elbow = y_shoulder - L["upper_arm"]
    y_wrist = y_elbow - L["forearm"]
    y_met3 = y_wrist - L["hand"]
    x_heel = -ANKLE_FROM_HEEL * L["foot"]

    def seg_mass(k):
        return frac[k] * mass

    def upright(row, y_origin, z=0.0):
        """Mass, centre of mass and inertia of an upright segment whose origin (its top end) is at y_origin."""
        r = rows[row]
        m = seg_mass(row)
        return m, np.array([0.0, y_origin - r.com * L[row], z]), _principal(m, L[row], r)

    sides = (("", 0.0),) if plane == "sagittal" else (("_r", 1.0), ("_l", -1.0))
    # sagittal with legs="both": each leg its own chain in the plane (z = 0), the arms still lumped
    leg_sides = (("_r", 0.0), ("_l", 0.0)) if plane == "sagittal" and legs == "both" else sides
    lumped = 2.0 if plane == "sagittal" else 1.0
    lumped_leg = 1.0 if legs == "both" else lumped
    segs: dict[str, Segment] = {}

    def add(name, row, m, p, I):
        segs[name] = Segment(name, float(m), np.asarray(p, float), np.asarray(I, float), row)

    add("pelvis", "lower_trunk", *upright("lower_trunk", y_omph))
    add("torso", "upper_trunk+mid_trunk", *_combine([upright("upper_trunk", y_supr), upright("mid_trunk", y_xyph)]))
    add("head", "head_cerv", *upright("head_cerv", y_vert))
    for sfx, sign in sides:
        zs = sign * SHOULDER_HALF_WIDTH * H
        for name, row, y0 in (("upper_arm", "upper_arm", y_shoulder), ("forearm", "forearm", y_elbow),
                              ("hand", "hand", y_wrist)):
            m, p, I = upright(row, y0, zs)
            add(name + sfx, row, lumped * m, p, lumped * I)
    for sfx, sign in leg_sides:
        zh = sign * HIP_HALF_WIDTH * H
        for name, row, y0 in (("thigh", "thigh", y_hip), ("shank", "shank_ajc", y_knee)):
            m, p, I = upright(row, y0, zh)
            add(name + sfx, row, lumped_leg * m, p, lumped_leg * I)
        r = rows["foot"]
        m = lumped_leg * seg_mass("foot")
        add("foot" + sfx, "foot", m, [x_heel + r.com * L["foot"], 0.0, zh],
            _principal(m, L["foot"], r, horizontal=True))

    def P(x, y, z=0.0):
        return np.array([x, y, z], float)

    joints = []
    marks = [Landmark("head_top", "head", P(0, y_vert)),
             Landmark("back", "torso", P(-TRUNK_HALF_DEPTH * H, 0.5 * (y_supr + y_xyph))),
             Landmark("chest", "torso", P(TRUNK_HALF_DEPTH * H, 0.5 * (y_supr + y_xyph))),
             Landmark("pelvis_belt", "pelvis", P(0, y_omph))]
    if plane == "sagittal":
        joints += [AnatomicalJoint("lumbar", "pelvis", "torso", P(0, y_omph), (("lumbar", (0, 0, -1)),)),
                   AnatomicalJoint("neck", "torso", "head", P(0, y_supr), (("neck", (0, 0, -1)),))]
    else:
        joints += [AnatomicalJoint("lumbar", "pelvis", "torso", P(0, y_omph),
                                   (("lumbar_flexion", (0, 0, -1)), ("lumbar_bending", (1, 0, 0)),
                                    ("lumbar_rotation", (0, 1, 0)))),
                   AnatomicalJoint("neck", "torso", "head", P(0, y_supr),
                                   (("neck_flexion", (0, 0, -1)), ("neck_bending", (1, 0, 0)),
                                    ("neck_rotation", (0, 1, 0))))]
    def leg(sfx, sign):
        zh = sign * HIP_HALF_WIDTH * H
        hip = ((("hip_flexion" + sfx, (0, 0, 1)), ("hip_adduction" + sfx, (sign, 0, 0)),
                ("hip_rotation" + sfx, (0, sign, 0))) if plane == "3d" else (("hip" + sfx, (0, 0, 1)),))
        return ([AnatomicalJoint("hip" + sfx, "pelvis", "thigh" + sfx, P(0, y_hip, zh), hip),
                 AnatomicalJoint("knee" + sfx, "thigh" + sfx, "shank" + sfx, P(0, y_knee, zh),
                                 (("knee" + sfx, (0, 0, -1)),)),
                 AnatomicalJoint("ankle" + sfx, "shank" + sfx, "foot" + sfx, P(0, y_ankle, zh),
                                 (("ankle" + sfx, (0, 0, 1)),))],
                [Landmark("heel" + sfx, "foot" + sfx, P(x_heel, 0.0, zh)),
                 Landmark("toe" + sfx, "foot" + sfx, P(x_heel + L["foot"], 0.0, zh))])

    def arm(sfx, sign):
        zs = sign * SHOULDER_HALF_WIDTH * H
        if sfx:
            shoulder = (("shoulder_flexion" + sfx, (0, 0, 1)), ("shoulder_adduction" + sfx, (sign, 0, 0)),
                        ("shoulder_rotation" + sfx, (0, sign, 0)))
        else:
            shoulder = (("shoulder", (0, 0, 1)),)
        return ([AnatomicalJoint("shoulder" + sfx, "torso", "upper_arm" + sfx, P(0, y_shoulder, zs), shoulder),
                 AnatomicalJoint("elbow" + sfx, "upper_arm" + sfx, "forearm" + sfx, P(0, y_elbow, zs),
                                 (("elbow" + sfx, (0, 0, 1)),)),
                 AnatomicalJoint("wrist" + sfx, "forearm" + sfx, "hand" + sfx, P(0, y_wrist, zs),
                                 (("wrist" + sfx, (0, 0, 1)),))],
                [Landmark("hand" + sfx, "hand" + sfx, P(0, y_met3, zs))])

    # side by side (right leg, right arm, left leg, left arm): the order of coordinates and sites
    for i in range(len(leg_sides)):
        lj, lm = leg(*leg_sides[i])
        aj, am = arm(*sides[i]) if i < len(sides) else ([], [])
        joints += lj + aj
        marks += am + lm
    return Anthropometry(H, float(mass), sex, plane, segs, tuple(joints), tuple(marks))


def _floating_dofs(plane: str):
    if plane == "sagittal":
        return (("pelvis_tx", "prismatic", X), ("pelvis_ty", "prismatic", Y), ("pelvis_tilt", "revolute", Z))
    return (("pelvis_tx", "prismatic", X), ("pelvis_ty", "prismatic", Y), ("pelvis_tz", "prismatic", Z),
            ("pelvis_tilt", "revolute", Z), ("pelvis_list", "revolute", X), ("pelvis_rotation", "revolute", Y))


def human(*, height: float, mass: float, sex: str, plane: Plane = "sagittal", base: BaseKind | None = None,
          legs: str = "lumped", name: str | None = None, gravity: Sequence[float] = GRAVITY_Y_DOWN) -> Model:
    """A standing human from de Leva (1996): ``height`` (m), ``mass`` (kg), ``sex`` (``"male"``/``"female"``).

    ``plane="sagittal"`` lumps the left and right limbs into one planar chain
    (joints about z); ``"3d"`` has both sides and 3-DOF hips, shoulders,
    lumbar spine and neck.  ``base``: ``"feet"`` (the sagittal default: the foot
    welded to the ground), ``"pelvis"`` (the 3D default: the pelvis welded) or
    ``"floating"`` (the pelvis on 3 (sagittal) or 6 coordinates).  ``legs="both"``
    (sagittal only) gives each leg its own chain in the plane, with one leg's
    de Leva masses (coordinates ``hip_r, knee_r, ankle_r``, ``hip_l, ...``; sites
    ``heel_r, toe_r, heel_l, toe_l``; the arms stay lumped): a walking body,
    with ``base="pelvis"`` or ``"floating"``.  See the
    module docstring for frames, signs and the Euler-angle singularity, and
    docs/humans.md for every site.
    """
    if legs not in ("lumped", "both"):
        raise ValueError(f"legs must be 'lumped' or 'both', got {legs!r}")
    if legs == "both" and plane != "sagittal":
        raise ValueError("legs='both' is the sagittal model's option; the 3D model always has both legs")
    if legs == "both" and base in (None, "feet"):
        raise ValueError("legs='both' stands on two feet, which closes a loop a foot-fixed tree cannot hold; "
                         "use base='floating' (or 'pelvis')")
    anth = anthropometry(height=height, mass=mass, sex=sex, plane=plane, legs=legs)
    base = base or ("feet" if plane == "sagittal" else "pelvis")
    if base not in ("feet", "pelvis", "floating"):
        raise ValueError(f"base must be 'feet', 'pelvis' or 'floating', got {base!r}")
    if base == "feet" and plane != "sagittal":
        raise ValueError("base='feet' welds both feet to the ground, which closes a loop the 3D tree cannot hold; "
                         "use base='pelvis' or base='floating'")
    root = "foot" if base == "feet" else "pelvis"
    name = name or f"human-{sex}-{plane}" + ("-two-legs" if legs == "both" else "")
    bodies: list[Body] = []
    joints: list[Joint] = []
    origin: dict[str, np.ndarray] = {}

    def add_body(body_name, seg: Segment | None, o_W):
        origin[body_name] = np.asarray(o_W, float)
        inertial = Inertial(0.0) if seg is None else Inertial(seg.mass, seg.p_W - o_W, seg.I_c)
        bodies.append(Body(body_name, inertial))

    root_seg = anth.segments[root]
    if root == "foot":
        o_root = next(j.p_W for j in anth.joints if j.distal == "foot")
    else:
        o_root = next(j.p_W for j in anth.joints if j.name in ("hip", "hip_r")) * np.array([1, 1, 0])
    if base == "floating":
        dofs = _floating_dofs(plane)
        parent, p_PJ = None, o_root
        for k, (coord, kind, axis) in enumerate(dofs):
            last = k == len(dofs) - 1
            child = root if last else coord + "_frame"
            add_body(child, root_seg if last else None, o_root)
            joints.append(Joint(coord, kind, parent, child, axis=axis, p_PJ=p_PJ))
            parent, p_PJ = child, np.zeros(3)
    else:
        add_body(root, root_seg, o_root)
        joints.append(Joint(f"{root}_weld", "fixed", None, root, p_PJ=o_root))

    # walk the anatomical tree depth first from the root; a joint crossed distal-to-proximal is reversed
    done = {root}

    def visit(seg_name):
        for aj in anth.joints:
            if seg_name not in (aj.proximal, aj.distal):
                continue
            other = aj.distal if aj.proximal == seg_name else aj.proximal
            if other in done:
                continue
            forward = aj.proximal == seg_name
            # the inverse of R1(q1) R2(q2) R3(q3) is R3(-q3) R2(-q2) R1(-q1): same coordinates, axes negated
            dofs = aj.dofs if forward else tuple((c, tuple(-np.asarray(a, float))) for c, a in reversed(aj.dofs))
            par = seg_name
            for k, (coord, axis) in enumerate(dofs):
                last = k == len(dofs) - 1
                child = other if last else coord + "_frame"
                add_body(child, anth.segments[other] if last else None, aj.p_W)
                joints.append(Joint(coord, "revolute", par, child, axis=axis, p_PJ=aj.p_W - origin[par]))
                par = child
            done.add(other)
            visit(other)

    visit(root)
    sites = [Site(lm.name, lm.segment, lm.p_W - origin[lm.segment]) for lm in anth.landmarks]
    return Model(name, tuple(bodies), tuple(joints), tuple(sites), gravity=np.asarray(gravity, float))


BUILTIN_HUMANS = {
    "human-male-sagittal": dict(height=1.741, mass=73.0, sex="male", plane="sagittal"),
    "human-female-sagittal": dict(height=1.735, mass=61.9, sex="female", plane="sagittal"),
    "human-male-3d": dict(height=1.741, mass=73.0, sex="male", plane="3d"),
    "human-female-3d": dict(height=1.735, mass=61.9, sex="female", plane="3d"),
}
"""Built-in bodies: de Leva's mean subjects (the sample means of his Table 4), default bases."""


def builtin_human(name: str) -> Model:
    """One of :data:`BUILTIN_HUMANS` by name."""
    try:
        kw = BUILTIN_HUMANS[name]
    except KeyError:
        raise KeyError(f"no built-in human '{name}'; choose from {', '.join(BUILTIN_HUMANS)}") from None
    return human(name=name, **kw)
