"""Mass and sanity report of a model or an assembled system.

:func:`mass_report` lists the total mass, each body's mass, share and centre
of mass (world, at a configuration), the equipment's share of the body's mass,
and warnings for values a person would not believe of a human body: a total
outside 20-200 kg, a segment far heavier than de Leva's share for it (the kind
of phantom mass that shapes left at a default density produce), a body that
holds most of the mass, a segment with mass but no rotational inertia,
left and right segments that are not mirror images (in mass or centre of
mass), or equipment heavier than half the body.  Warnings are advice: the report's
``status`` is ``"warnings"`` when there are any, ``"ok"`` otherwise.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from typing import Sequence

import casadi as ca
import numpy as np

from equipoise.dynamics import kernel as K
from equipoise.model import deleva
from equipoise.model.description import Model
from equipoise.system.assembly import System

HUMAN_MASS_RANGE = (20.0, 200.0)
"""Plausible whole-body masses (kg) of a human model."""

SEGMENT_SHARE_FACTOR = 2.5
"""A segment heavier than this many times its de Leva share of body mass is flagged (a lumped sagittal limb is 2x)."""

EQUIPMENT_SHARE_LIMIT = 0.5
"""Equipment heavier than this fraction of the body mass is flagged."""

# body-name keywords of each de Leva segment (OpenSim, URDF and MJCF spellings); the trunk is left out,
# as models split it in too many ways for a share to mean anything
_SEGMENT_WORDS = {
    "head": ("head", "skull"),
    "upper_arm": ("upperarm", "upper_arm", "humerus", "uarm"),
    "forearm": ("forearm", "lowerarm", "lower_arm", "ulna", "radius", "larm"),
    "hand": ("hand",),
    "thigh": ("thigh", "femur", "upperleg", "upper_leg"),
    "shank": ("shank", "tibia", "shin", "lowerleg", "lower_leg", "calf"),
    "foot": ("foot", "calcn", "talus", "toes"),
}
_HUMAN_WORDS = ("human", "pelvis", "thigh", "femur", "torso", "thorax", "shank", "tibia", "humerus")


@dataclass(frozen=True)
class BodyMass:
    """One body: ``mass`` (kg), ``share`` of the report's total, ``com_W`` (m, world), ``group``."""

    name: str
    mass: float
    share: float
    com_W: np.ndarray
    group: str


@dataclass(frozen=True, eq=False)
class MassReport:
    """Masses of a model or system; ``group`` is ``"body"`` or an equipment name."""

    model: str
    total_mass: float
    body_mass: float
    equipment_mass: dict[str, float]
    com_W: np.ndarray
    bodies: tuple[BodyMass, ...]
    massless: tuple[str, ...]
    warnings: tuple[str, ...] = field(default=())

    @property
    def status(self) -> str:
        return "warnings" if self.warnings else "ok"

    @property
    def equipment_share(self) -> float:
        """All equipment's mass over the body's mass."""
        return sum(self.equipment_mass.values()) / self.body_mass if self.body_mass > 0 else float("nan")

    def lines(self) -> list[str]:
        """The report as text lines (what ``equipoise inspect`` prints)."""
        out = [f"model {self.model}: total {self.total_mass:.4g} kg (body {self.body_mass:.4g} kg"
               + (f", equipment {sum(self.equipment_mass.values()):.4g} kg = {100 * self.equipment_share:.1f} % "
                  "of body mass)" if self.equipment_mass else ")"),
               f"centre of mass (world) {np.array2string(self.com_W, precision=4)} m"]
        width = max((len(b.name) for b in self.bodies), default=4)
        out.append(f"  {'body':<{width}}  {'mass kg':>9}  {'share':>6}  centre of mass (world, m)")
        for b in self.bodies:
            out.append(f"  {b.name:<{width}}  {b.mass:9.4f}  {100 * b.share:5.1f}%  "
                       f"{np.array2string(b.com_W, precision=4)}" + ("" if b.group == "body" else f"  [{b.group}]"))
        if self.massless:
            out.append(f"  {len(self.massless)} massless bodies (joint frames): {', '.join(self.massless)}")
        out += [f"warning: {w}" for w in self.warnings]
        return out


def _looks_human(model: Model) -> bool:
    names = [model.name.lower()] + [b.name.lower() for b in model.bodies]
    return sum(any(w in n for w in _HUMAN_WORDS) for n in names) >= 2 or "human" in names[0]


def _segment_of(name: str) -> str | None:
    n = name.lower()
    for seg, words in _SEGMENT_WORDS.items():
        if any(w in n for w in words):
            return seg
    return None


SYMMETRY_TOLERANCE = (0.03, 0.25)
"""A left/right pair is flagged when one centre of mass, mirrored, misses the other by more than
the larger of 0.03 m and 25 % of their distance (mirror plane fitted to all pairs at ``q``)."""

_SIDES = ((re.compile(r"(^|_)(left)(_|$)"), "right"), (re.compile(r"(^|_)(right)(_|$)"), "left"),
          (re.compile(r"(_)(l)($)"), "r"), (re.compile(r"(_)(r)($)"), "l"),
          (re.compile(r"(^)(l)(_)"), "r"), (re.compile(r"(^)(r)(_)"), "l"))


def _mirror_name(name: str) -> str | None:
    n = name.lower()
    for pattern, other in _SIDES:
        if pattern.search(n):
            return pattern.sub(lambda m: m.group(1) + other + m.group(3), n, count=1)
    return None


def _symmetry_warnings(rows: list[BodyMass]) -> list[str]:
    """Left/right pairs whose masses differ, or whose centres of mass are not mirror images."""
    by_name = {r.name.lower(): r for r in rows if r.group == "body"}
    pairs, seen = [], set()
    for n, r in by_name.items():
        m = _mirror_name(n)
        if m in by_name and m not in seen and n not in seen:
            seen |= {n, m}
            pairs.append((r, by_name[m]))
    out = []
    for a, b in pairs:
        if abs(a.mass - b.mass) > 0.01 * max(a.mass, b.mass):
            out.append(f"bodies '{a.name}' and '{b.name}' differ in mass: {a.mass:.4g} and {b.mass:.4g} kg")
    d = np.array([b.com_W - a.com_W for a, b in pairs])
    if len(pairs) < 3 or not np.any(d):
        return out
    # the lateral axis: the principal direction of the pairs' separations; the plane through their midpoints
    n = np.linalg.svd(d)[2][0]
    mid = np.median([n @ (a.com_W + b.com_W) / 2 for a, b in pairs])
    for a, b in pairs:
        mirrored = a.com_W - 2 * (n @ a.com_W - mid) * n
        miss = float(np.linalg.norm(mirrored - b.com_W))
        if miss > max(SYMMETRY_TOLERANCE[0], SYMMETRY_TOLERANCE[1] * float(np.linalg.norm(b.com_W - a.com_W))):
            out.append(f"bodies '{a.name}' and '{b.name}' are not mirror images: mirrored, one centre of mass "
                       f"misses the other by {miss:.3f} m (a sign slip in the file?)")
    return out


def mass_report(model_or_system: Model | System, q=None, *, human: bool | None = None,
                notes: Sequence[str] = ()) -> MassReport:
    """The :class:`MassReport` of a model or an assembled system, centres of mass at ``q`` (default zeros).

    ``human``: apply the human-body checks (default: when body names look
    human).  ``notes``: further warnings from the model's source (e.g. bodies
    whose mass came from geometry at a default density).
    """
    if isinstance(model_or_system, System):
        system, model = model_or_system, model_or_system.model
        equipment = {e.name: e for e in system.equipment}
        primary = system.primary
    else:
        model, equipment, primary = model_or_system, {}, model_or_system
    q = np.zeros(model.nq) if q is None else np.asarray(q, float).reshape(-1)
    if q.size != model.nq:
        raise ValueError(f"q has {q.size} entries, model '{model.name}' has {model.nq} coordinates")
    fk = K.forward_kinematics(model, ca.DM(q))
    total = model.total_mass()
    rows, massless = [], []
    com = np.zeros(3)
    for i, b in enumerate(model.bodies):
        m = b.inertial.mass
        if m == 0.0:
            massless.append(b.name)
            continue
        p = np.asarray(fk.p_WB[i], float).ravel() + np.asarray(fk.R_WB[i], float) @ b.inertial.com
        com += m * p
        group = b.name.split(".", 1)[0] if "." in b.name and b.name.split(".", 1)[0] in equipment else "body"
        rows.append(BodyMass(b.name, m, m / total if total > 0 else float("nan"), p, group))
    com = com / total if total > 0 else np.full(3, np.nan)
    body_mass = primary.total_mass()
    eq_mass = {name: sum(r.mass for r in rows if r.group == name) for name in equipment}
    warnings = list(notes)
    is_human = _looks_human(primary) if human is None else human
    if is_human:
        lo, hi = HUMAN_MASS_RANGE
        if not lo <= body_mass <= hi:
            warnings.append(f"body mass {body_mass:.4g} kg is outside {lo:g}-{hi:g} kg for a human")
        shares = deleva.mass_fractions("male")
        for r in rows:
            seg = _segment_of(r.name) if r.group == "body" else None
            if seg is not None and r.mass / body_mass > SEGMENT_SHARE_FACTOR * shares[seg]:
                warnings.append(f"body '{r.name}' holds {100 * r.mass / body_mass:.1f} % of the body mass, more than "
                                f"{SEGMENT_SHARE_FACTOR:g}x de Leva's {100 * shares[seg]:.2f} % for a {seg}: check for "
                                "geometry at a default density")
        for r in rows:
            if r.group == "body" and r.mass > 0.5 * body_mass:
                warnings.append(f"body '{r.name}' holds {100 * r.mass / body_mass:.0f} % of the body mass")
        warnings += _symmetry_warnings(rows)
        for b in primary.bodies:
            if b.inertial.mass > 0 and not np.any(b.inertial.I_c):
                warnings.append(f"body '{b.name}' has a mass but no rotational inertia (a point mass)")
    for name, m in eq_mass.items():
        if body_mass > 0 and m > EQUIPMENT_SHARE_LIMIT * body_mass:
            warnings.append(f"equipment '{name}' weighs {m:.4g} kg, {100 * m / body_mass:.0f} % of the body mass")
    return MassReport(model.name, total, body_mass, eq_mass, com, tuple(rows), tuple(massless), tuple(warnings))
