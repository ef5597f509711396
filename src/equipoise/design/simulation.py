"""Sensitivities of a monolithic simulation to design parameters: forward sensitivities through CVODES.

::

    s = simulation_sensitivities(system, x0, ["smd.k", "smd.mass"], t_end=1.0, dt=0.01)
    s.dx["smd.k"]          # nx × N: d x(t)/dk at s.time

The assembled model's parameters are symbols (:mod:`.parameters`), the
right-hand side ``ẋ = [v; ABA(q, v, [tau; 0]; θ)]`` is integrated by CVODES
through CasADi, and CasADi differentiates the integrator by CVODES's forward
sensitivity equations (the variational equations, integrated with the state
under the same error control), one set per parameter; the tolerances default to the reference
simulation's (:func:`~equipoise.simulation.run.simulate`, ``method="reference"``).  The initial state is
held fixed.  The torques are constant (``tau``, default zero).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Sequence

import casadi as ca
import numpy as np

from equipoise.dynamics import kernel as K
from equipoise.errors import InputError
from equipoise.integrate.time_grid import time_grid
from equipoise.system.assembly import System
from equipoise.system.inputs import check_state, check_tau
from equipoise.design.parameters import DesignParameter, nominal, resolve, symbolic_model


@dataclass(frozen=True, eq=False)
class SimulationSensitivity:
    """States ``x`` (nx × N) at ``time`` and their derivatives ``dx[name]`` (nx × N) per parameter."""

    params: tuple[DesignParameter, ...]
    time: np.ndarray
    x: np.ndarray
    dx: dict[str, np.ndarray]
    state_names: tuple[str, ...]
    cpu_time_s: float
    status: str = "success"


def simulation_sensitivities(system: System, x0, parameters: Sequence[str], *, t_end: float, dt: float,
                             tau=None, rtol: float = 1e-12, atol: float = 1e-14) -> SimulationSensitivity:
    """``x(t)`` and ``dx(t)/dθ`` of the monolithic run of ``system`` from ``x0`` (see the module docstring)."""
    params = resolve(system, parameters)
    for name, tol in (("rtol", rtol), ("atol", atol)):
        if not (np.isfinite(tol) and tol > 0):
            raise InputError(f"{name} must be finite and > 0, got {tol}")
    t = time_grid(t_end, dt)
    x0 = check_state(x0, system.nx)
    n, m = system.nq, system.primary.nq
    tau_c = check_tau(tau, m)
    x, th = ca.SX.sym("x", 2 * n), ca.SX.sym("theta", len(params))
    tau_full = ca.vertcat(ca.DM(tau_c), ca.DM.zeros(n - m, 1)) if n > m else ca.DM(tau_c)
    a = K.forward_dynamics(symbolic_model(system, params, th), x[:n], x[n:], tau_full)
    opts = {"abstol": atol, "reltol": rtol, "fsens_err_con": True}
    F = ca.integrator("sens", "cvodes", {"x": x, "p": th, "ode": ca.vertcat(x[n:], a)}, 0.0, t[1:], opts)
    th_mx = ca.MX.sym("theta", len(params))
    X = F(x0=ca.DM(x0), p=th_mx)["xf"]
    G = ca.Function("xs", [th_mx], [X, ca.jacobian(ca.vec(X), th_mx)])
    c0 = time.process_time()
    Xv, Jv = G(nominal(params))
    cpu = time.process_time() - c0
    Xv = np.column_stack([x0, np.asarray(Xv, float)])
    Jv = np.asarray(Jv, float).reshape(t.size - 1, 2 * n, len(params), order="C")
    dx = {}
    for i, p in enumerate(params):
        d = np.zeros((2 * n, t.size))
        d[:, 1:] = Jv[:, :, i].T
        dx[p.name] = d
    names = tuple(system.coordinate_names) + tuple(c + "_dot" for c in system.coordinate_names)
    return SimulationSensitivity(params, t, Xv, dx, names, cpu)
