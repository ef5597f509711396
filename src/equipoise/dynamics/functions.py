"""Compiled ``casadi.Function``s of a primary model.

The kernel's expressions are built once on ``SX`` symbols and wrapped as
Functions; the same Functions serve numeric evaluation, integration
(``mapaccum``), co-simulation and optimization.  All Functions are pure and
take column vectors.
"""

from __future__ import annotations

import re

import casadi as ca

from equipoise.model.description import Model
import equipoise.dynamics.kernel as K


def function_name(*parts: str) -> str:
    """A valid ``casadi.Function`` name from ``parts`` joined by ``_``.

    CasADi names (C symbols in generated code) start with a letter and hold
    letters, digits and single underscores; model and equipment names may
    hold anything but '.'.  Every other character becomes ``_``, runs of
    ``_`` collapse, and a name that does not start with a letter gets an
    ``f_`` prefix: ``("2nd-pack", "ode") -> "f_2nd_pack_ode"``.
    """
    s = re.sub(r"[^A-Za-z0-9]+", "_", "_".join(parts)).strip("_") or "f"
    return s if s[0].isalpha() else f"f_{s}"


def model_functions(model: Model) -> dict[str, ca.Function]:
    """Per-call Functions of a primary model.

    ``fd, id, M, energy``; ``kin``: the kinematics records of every site
    (24 per site, in ``model.sites`` order) from one forward pass; and one
    ``kin_<site>``, ``jac_<site>`` per site.
    """
    n = model.nv
    q, v, a, tau = (ca.SX.sym(s, n) for s in ("q", "v", "a", "tau"))
    out = {
        "fd": ca.Function("fd", [q, v, tau], [K.forward_dynamics(model, q, v, tau)], ["q", "v", "tau"], ["a"]),
        "id": ca.Function("id", [q, v, a], [K.inverse_dynamics(model, q, v, a)], ["q", "v", "a"], ["tau"]),
        "M": ca.Function("M", [q], [K.crba(model, q)], ["q"], ["M"]),
        "energy": ca.Function("energy", [q, v], [K.kinetic_energy(model, q, v), K.potential_energy(model, q)],
                              ["q", "v"], ["T", "V"]),
    }
    names = [s.name for s in model.sites]
    kins = K.sites_kinematics(model, K.forward_kinematics(model, q, v, a), names)
    out["kin"] = ca.Function("kin", [q, v, a], [ca.vertcat(*[k.to_vector() for k in kins]) if kins else ca.SX(0, 1)],
                             ["q", "v", "a"], ["K"])
    for s in model.sites:
        kin = K.site_kinematics(model, s.name, q, v, a)
        out[f"kin_{s.name}"] = ca.Function(function_name("kin", s.name), [q, v, a], [kin.to_vector()],
                                           ["q", "v", "a"], ["kin"])
        out[f"jac_{s.name}"] = ca.Function(function_name("jac", s.name), [q], [K.site_jacobian(model, s.name, q)],
                                           ["q"], ["J"])
    return out
