"""Sensitivities of a co-simulated run to equipment parameters: the exact derivative of the discrete map.

::

    s = cosimulation_sensitivities(system, x0, ["smd.k", "smd.mass"], t_end=1.0, dt=1e-3, scheme="implicit")
    s.dx["smd.k"]          # nx × N: d x(T_n)/dk at the communication points

A co-simulation is a discrete map ``z_{n+1} = F(z_n)`` (the scheme's macro
step), with the varied parameters carried in the items' states
(:class:`~equipoise.coupling.variants.CosimVariants`).  Its forward
sensitivity ``S_n = dz_n/dp`` follows the variational recursion
``S_{n+1} = (∂F/∂z) S_n``, built with CasADi's forward mode (``jtimes``) into
one augmented step and run as ONE generated C loop, like the run itself.  It
is the derivative of the co-simulated trajectory as computed, coupling error
included, not of the continuous motion (for that, :mod:`.simulation`).

``S_0`` holds the parameters' own unit directions and the derivative of the
consistent initial exchange ``W0 = g(W0, p)`` by the implicit function
theorem, ``dW0/dp = (I − ∂g/∂W)⁻¹ ∂g/∂p``, with ``K0`` and the history
slots following from it.  The startup block is differentiated the same way.
Parameters: the items' masses, stiffnesses and dampings (``parameter_paths``).
"""

from __future__ import annotations

import time
from typing import Sequence

import casadi as ca
import numpy as np

from equipoise.codegen.fastrun import make_run
from equipoise.coupling.interface import SubsystemMethod
from equipoise.coupling.master import initial_exchange
from equipoise.coupling.schemes import CouplingScheme
from equipoise.coupling.variants import CosimVariants
from equipoise.design.parameters import resolve
from equipoise.design.simulation import SimulationSensitivity
from equipoise.dynamics.records import KIN_SIZE
from equipoise.errors import InputError
from equipoise.integrate.tableau import ButcherTableau
from equipoise.integrate.time_grid import time_grid
from equipoise.system.assembly import System
from equipoise.system.inputs import check_state, check_tau


def _exchange_jacobian(part, tau, np_: int):
    """``(z_plant, W) -> (∂g/∂W, ∂g/∂p, ∂kin/∂W)`` of the exchange ``g(W) = wrench(x_e, kin(x_p, W))``."""
    zp, W = ca.SX.sym("zp", part.n_plant), ca.SX.sym("W", part.nW)
    x_p, x_e = part.split(zp)
    K = part.primary.kin(x_p, ca.DM(tau), W)
    g = ca.vertcat(*[it.wrench(x, K[KIN_SIZE * i:KIN_SIZE * (i + 1)]) for i, (it, x) in enumerate(zip(part.items, x_e))])
    dg_dz = ca.jacobian(g, zp)  # ∂g/∂p: the columns of the parameters' slots of z
    dg_dp = ca.horzcat(*[dg_dz[:, int(j)] for j in part.parameter_index]) if np_ else ca.SX.zeros(part.nW, 0)
    return ca.Function("exchange_jac", [zp, W], [ca.jacobian(g, W), dg_dp, ca.jacobian(K, W)])


def _initial_sensitivity(runner: CosimVariants, x0, tau, W0, K0, p) -> np.ndarray:
    """``dz_0/dp`` (nz × np): the parameters' slots, and the initial exchange by the implicit function theorem."""
    part, scheme = runner.partition, runner.scheme
    n_p = len(runner.names)
    zp0 = part.plant_state(x0, p)
    dgW, dgp, dKW = (np.asarray(a, float) for a in _exchange_jacobian(part, tau, n_p)(zp0, W0))
    dW = np.linalg.solve(np.eye(part.nW) - dgW, dgp)
    dK = dKW @ dW
    S_plant = np.zeros((part.n_plant, n_p))
    S_plant[part.parameter_index, np.arange(n_p)] = 1.0
    d = scheme.depth
    return np.vstack([S_plant, np.tile(dW, (d, 1)), np.tile(dK, (d, 1))])


def _sensitivity_step(f: ca.Function, n_p: int) -> ca.Function:
    """``([z; vec S], tau, H) -> [z'; vec((∂F/∂z) S)]``: the macro step and its variational step together."""
    nz = f.size1_in(0)
    z, S = ca.SX.sym("z", nz), ca.SX.sym("S", nz, n_p)
    tau, H = ca.SX.sym("tau", f.size1_in(1)), ca.SX.sym("H")
    z_next = f(z, tau, H)[0]
    return ca.Function(f"{f.name()}_sens", [ca.vertcat(z, ca.vec(S)), tau, H],
                       [ca.vertcat(z_next, ca.vec(ca.jtimes(z_next, z, S)))], {"cse": True})


def cosimulation_sensitivities(system: System, x0, parameters: Sequence[str], *, t_end: float, dt: float,
                               scheme: str | CouplingScheme = "implicit", tau=None,
                               primary: str | ButcherTableau | SubsystemMethod = "rk4",
                               equipment: str | ButcherTableau | SubsystemMethod = "rk4",
                               compile: bool | None = None) -> SimulationSensitivity:
    """``x(T_n)`` and ``dx(T_n)/dp`` of the co-simulated run of ``system`` (see the module docstring)."""
    params = resolve(system, parameters)
    by_item = {e.name: e for e in system.equipment}
    for prm in params:
        item, _, quantity = prm.name.partition(".")
        if quantity not in by_item[item].parameter_paths():
            raise InputError(f"co-simulation sensitivities: '{prm.name}' is not carried by the co-simulation; "
                             f"'{item}' can vary {', '.join(by_item[item].parameter_paths())} there")
    names = [p.name for p in params]
    runner = CosimVariants.of(system, names, scheme=scheme, primary=primary, equipment=equipment, compile=compile)
    part, sch = runner.partition, runner.scheme
    x0 = check_state(x0, system.nx)
    tau_c = check_tau(tau, system.primary.nq)
    p = np.array([prm.nominal for prm in params])
    t = time_grid(t_end, dt)
    N, n_p = t.size - 1, len(names)
    c0 = time.process_time()
    X = runner.run(x0, p, t_end=t_end, dt=dt, tau=tau_c)  # the run itself, with cosimulate's checks
    W0, K0 = initial_exchange(part, x0, tau_c, scheme=sch.label, p=p)
    z0 = sch.initial_state(part, x0, W0, K0)
    z0[part.parameter_index] = p
    S = [_initial_sensitivity(runner, x0, tau_c, W0, K0, p)]
    Tau = np.tile(tau_c, 3)
    nz = z0.size
    n_b = min(sch.degree, N)
    z_last = z0
    if n_b:  # the startup block, differentiated once in the VM
        block = sch.startup_block(part, n_b)
        zs = ca.SX.sym("z0", nz)
        Zb = block(zs, ca.DM(np.tile(Tau, n_b)), dt)[0]
        J = ca.Function("startup_jac", [zs], [Zb, ca.jacobian(ca.vec(Zb), zs)])
        Zv, Jv = (np.asarray(a, float) for a in J(z0))
        Jv = Jv.reshape(nz, n_b, nz, order="F")  # d Zb[:, k] / d z0 (vec is column-major)
        for k in range(n_b):
            S.append(Jv[:, k, :] @ S[0])
        z_last = Zv[:, -1]
    if N > n_b:
        key = (sch.cache_key, "sensitivity loop", n_p, compile)
        loop = part.cached(key, lambda: make_run(_sensitivity_step(sch.macro_step(part), n_p), compile=compile))
        ZS = loop(np.r_[z_last, S[-1].reshape(-1, order="F")], Tau, dt, N - n_b, where=f"{sch.label} sensitivity")
        for k in range(ZS.shape[1]):
            S.append(ZS[nz:, k].reshape(nz, n_p, order="F"))
    cpu = time.process_time() - c0
    dx = {}
    for i, name in enumerate(names):
        cols = np.column_stack([s[:part.n_plant, i] for s in S])
        dx[name] = part.assembled_states(cols)
    state_names = tuple(system.coordinate_names) + tuple(c + "_dot" for c in system.coordinate_names)
    return SimulationSensitivity(params, t, X, dx, state_names, cpu)
