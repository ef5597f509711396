"""Compiled ``casadi.Function``s of a primary model.

The kernel's expressions are built once on ``SX`` symbols and wrapped as
Functions; the same Functions serve numeric evaluation, integration
(``mapaccum``), co-simulation and optimization.  All Functions are pure and
take column vectors.
"""

from __future__ import annotations

import casadi as ca

from ..model.description import Model
from . import kernel as K


def model_functions(model: Model) -> dict[str, ca.Function]:
    """Per-call Functions of a primary model: ``fd, id, M, energy`` and one ``kin_<site>``, ``jac_<site>`` per site."""
    n = model.nv
    q, v, a, tau = (ca.SX.sym(s, n) for s in ("q", "v", "a", "tau"))
    out = {
        "fd": ca.Function("fd", [q, v, tau], [K.forward_dynamics(model, q, v, tau)], ["q", "v", "tau"], ["a"]),
        "id": ca.Function("id", [q, v, a], [K.inverse_dynamics(model, q, v, a)], ["q", "v", "a"], ["tau"]),
        "M": ca.Function("M", [q], [K.crba(model, q)], ["q"], ["M"]),
        "energy": ca.Function("energy", [q, v], [K.kinetic_energy(model, q, v), K.potential_energy(model, q)],
                              ["q", "v"], ["T", "V"]),
    }
    for s in model.sites:
        kin = K.site_kinematics(model, s.name, q, v, a)
        out[f"kin_{s.name}"] = ca.Function(f"kin_{s.name}", [q, v, a], [kin.to_vector()], ["q", "v", "a"], ["kin"])
        out[f"jac_{s.name}"] = ca.Function(f"jac_{s.name}", [q], [K.site_jacobian(model, s.name, q)], ["q"], ["J"])
    return out
