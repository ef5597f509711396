"""Design parameters: named equipment quantities that enter a prediction's NLP as symbols.

A parameter is named ``<item>.<quantity>``:

* ``mass``, ``k``, ``c`` and the other names of the item's ``parameter_paths``
  (e.g. ``k_x``, ``k_hinge``): a body's mass (kg) or a joint spring's
  stiffness (N/m, N·m/rad) and damping (N·s/m, N·m·s/rad);
* ``r0`` (spring-mass-damper) or ``phi0`` (pendulum): the spring's rest position (m, rad);
* ``site_x``, ``site_y``, ``site_z``: the mount position, the item's site in
  its body's frame (m); moving it moves the item's root joints.

:func:`resolve` checks the names once and returns :class:`DesignParameter`
records; :func:`symbolic_model` gives the assembled model with the
parameters replaced by CasADi expressions (:meth:`~equipoise.model.Model.with_symbolic`),
so one NLP serves every value.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import casadi as ca
import numpy as np

from equipoise.errors import InputError
from equipoise.system.assembly import System

_REST = {"r0": "r", "phi0": "phi"}
_SITE_AXES = {"site_x": 0, "site_y": 1, "site_z": 2}
UNITS = {"mass": "kg", "k": "N/m", "c": "N s/m", "q0": "m", "p_PJ": "m"}
ROTATIONAL_UNITS = {"k": "N m/rad", "c": "N m s/rad", "q0": "rad"}


@dataclass(frozen=True)
class DesignParameter:
    """One parameter: its name, the model quantity it replaces, its nominal value and the admissible range."""

    name: str
    kind: str            # "mass", "k", "c", "q0" or "p_PJ"
    targets: tuple[str, ...]  # the body (mass) or the joints it acts on, in the assembled model
    nominal: float
    lower: float         # the physically admissible range (mass > 0, k, c >= 0)
    upper: float
    axis: int = -1       # for a mount position: the site axis
    unit: str = ""


def _quantities(item) -> list[str]:
    names = list(item.parameter_paths())
    tree = item._layout()
    for q, joint in _REST.items():
        if any(j.name == joint and j.spring is not None for j in tree.joints) and q in item.parameters():
            names.append(q)
    return names + list(_SITE_AXES)


def resolve(system: System, names: Sequence[str], *, where: str = "parameters",
            skip: Sequence[str] = ()) -> tuple[DesignParameter, ...]:
    """The :class:`DesignParameter` of each name; an unknown or repeated name raises one :class:`InputError`.

    Names in ``skip`` (parameters handled elsewhere, such as the duration) are passed over; the error
    messages keep every name's position in ``names``.
    """
    items = {e.name: e for e in system.equipment}
    model = system.model
    out, seen = [], set()
    for k, full in enumerate(names):
        full = str(full)
        key = f"{where}[{k}]"
        if full in seen:
            raise InputError(f"{key}: parameter '{full}' is named twice")
        seen.add(full)
        if full in skip:
            continue
        item_name, _, q = full.partition(".")
        if item_name not in items:
            raise InputError(f"{key}: '{full}' names no equipment '{item_name}' "
                             f"(have {', '.join(items) or 'none'}; a parameter is <item>.<quantity>)")
        item = items[item_name]
        if q not in _quantities(item):
            raise InputError(f"{key}: '{item_name}' ({item.kind}) has no design parameter '{q}'; "
                             f"it has {', '.join(_quantities(item))}")
        if q in _SITE_AXES:
            ax = _SITE_AXES[q]
            site = system.primary.site(item.site)
            roots = tuple(f"{item.name}.{j.name}" for j in item._layout().joints if j.parent is None)
            out.append(DesignParameter(full, "p_PJ", roots, float(site.p_BS[ax]), -np.inf, np.inf, ax, "m"))
            continue
        kind, element = ("q0", _REST[q]) if q in _REST else item.parameter_paths()[q]
        target = f"{item.name}.{element}"
        if kind == "mass":
            nominal, lo, unit = model.bodies[model.body_index(target)].inertial.mass, 0.0, "kg"
        else:
            joint = next(j for j in model.joints if j.name == target)
            nominal = getattr(joint.spring, kind)
            lo = -np.inf if kind == "q0" else 0.0
            unit = (ROTATIONAL_UNITS if joint.kind == "revolute" else UNITS)[kind]
        out.append(DesignParameter(full, kind, (target,), float(nominal), lo, np.inf, -1, unit))
    return tuple(out)


def symbolic_model(system: System, params: Sequence[DesignParameter], theta):
    """The assembled model with ``params`` replaced by the entries of ``theta`` (CasADi expressions)."""
    model = system.model
    over = {}
    joints = {j.name: j for j in model.joints}
    for i, par in enumerate(params):
        if par.kind == "p_PJ":
            e = np.zeros((3, 1))
            e[par.axis] = 1.0
            shift = ca.DM(e) * (theta[i] - par.nominal)  # the site moves in its body's frame
            for jn in par.targets:
                base = over.get(("p_PJ", jn), ca.DM(joints[jn].p_PJ.reshape(3, 1)))
                over[("p_PJ", jn)] = base + shift
        else:
            over[(par.kind, par.targets[0])] = theta[i]
    return model.with_symbolic(over)


def nominal(params: Sequence[DesignParameter]) -> np.ndarray:
    return np.array([p.nominal for p in params], float)
