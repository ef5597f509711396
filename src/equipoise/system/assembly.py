"""The monolithic reference: body and equipment assembled into one tree.

:func:`assemble` grafts each item's subtree onto the body that carries its
site.  The root joints of the subtree get the site's placement; bodies,
joints and coordinates are renamed ``<equipment>.<name>``.  Nothing is
written by hand for a particular case, and the primary model is not edited:
the result is a new :class:`~equipoise.model.Model`, whose coupled
accelerations the one kernel (ABA) solves simultaneously.

State layout of an assembled system: ``x = [q; v]`` with
``q = [q_primary; q_equipment_1; q_equipment_2; ...]`` in attach order.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Sequence

import numpy as np

from equipoise.equipment.base import Equipment
from equipoise.model.description import InvalidModelError, Model


@dataclass(frozen=True, eq=False)
class System:
    """A primary model with its equipment, and the assembled tree."""

    primary: Model
    equipment: tuple[Equipment, ...]
    model: Model

    @property
    def nq(self) -> int:
        return self.model.nq

    @property
    def nx(self) -> int:
        return 2 * self.model.nq

    @property
    def coordinate_names(self) -> tuple[str, ...]:
        return self.model.coordinate_names

    def equipment_slice(self, name: str) -> slice:
        """Position of an item's coordinates inside the assembled ``q`` (or ``v``)."""
        start = self.primary.nq
        for e in self.equipment:
            if e.name == name:
                return slice(start, start + e.nq)
            start += e.nq
        raise KeyError(f"no equipment '{name}'")

    def split_state(self, x):
        """``(q_p, v_p, [x_e per item])`` from an assembled state ``[q; v]``."""
        n, npq = self.nq, self.primary.nq
        q, v = x[:n], x[n:]
        parts = []
        for e in self.equipment:
            s = self.equipment_slice(e.name)
            parts.append(np.concatenate([q[s], v[s]]) if isinstance(x, np.ndarray) else _vcat(q[s], v[s]))
        return q[:npq], v[:npq], parts

    def initial_state(self, q0=None, v0=None) -> np.ndarray:
        """Assembled ``[q; v]``: primary from ``q0, v0`` (zeros by default), equipment at its defaults."""
        npq = self.primary.nq
        qp = np.zeros(npq) if q0 is None else np.asarray(q0, float).reshape(npq)
        vp = np.zeros(npq) if v0 is None else np.asarray(v0, float).reshape(npq)
        qe = [e.initial_state()[: e.nq] for e in self.equipment]
        ve = [e.initial_state()[e.nq:] for e in self.equipment]
        return np.concatenate([qp, *qe, vp, *ve])


def _vcat(a, b):
    import casadi as ca

    return ca.vertcat(a, b)


def assemble(primary: Model, equipment: Sequence[Equipment] = ()) -> System:
    """Graft every item of equipment onto ``primary`` at its site; return the :class:`System`."""
    problems = []
    names = set()
    site_names = {s.name for s in primary.sites}
    for i, e in enumerate(equipment):
        if e.name in names:
            problems.append(f"equipment[{i}].name: duplicate equipment name '{e.name}'")
        names.add(e.name)
        if e.site not in site_names:
            problems.append(f"equipment[{i}].site: no site '{e.site}' in model '{primary.name}'")
    if problems:
        raise InvalidModelError(problems, source="assembly")
    bodies, joints = list(primary.bodies), list(primary.joints)
    for e in equipment:
        tree = e.tree(primary.gravity)
        site = primary.site(e.site)
        prefix = f"{e.name}."
        for b, j in zip(tree.bodies, tree.joints):
            bodies.append(replace(b, name=prefix + b.name))
            if j.parent is None:
                R = site.R_BS @ j.R_PJ
                p = site.p_BS + site.R_BS @ j.p_PJ
                joints.append(replace(j, name=prefix + j.name, parent=site.body, child=prefix + j.child,
                                      R_PJ=R, p_PJ=p))
            else:
                joints.append(replace(j, name=prefix + j.name, parent=prefix + j.parent,
                                      child=prefix + j.child))
    model = Model(f"{primary.name}+" + "+".join(e.name for e in equipment) if equipment else primary.name,
                  tuple(bodies), tuple(joints), primary.sites, gravity=np.array(primary.gravity))
    return System(primary, tuple(equipment), model)
