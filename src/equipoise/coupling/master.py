"""The co-simulation master: a whole run in two calls, or step by step.

:func:`cosimulate` runs a horizon as two calls: the scheme's startup block
(its first ``degree`` steps, solved together) and ONE loop over its
macro-step Function — a generated C loop (:mod:`equipoise.codegen.fastrun`), or
``mapaccum`` in CasADi's VM without a compiler — with no Python per macro
step.  :class:`CosimMaster` offers the same Functions through
``init``/``step``/``snapshot``/``restore`` for drivers and tests (one
Function call per macro step: ~30 µs each, so not for long runs).

Both start from a consistent exchange at ``t0`` (:func:`initial_exchange`):
the algebraic loop ``W = wrench(x_e, kin(x_p, W))`` converged by Aitken's
fixed-point iteration, using only ``kin`` and ``wrench``.

Safety: a run whose states become non-finite, whose energy balance error
exceeds :data:`ENERGY_BLOWUP` × its energy scale (``max(|E0|, max T,
max |V − V0|)``), or whose interface residual exceeds :data:`RESIDUAL_BLOWUP`
× its wrench scale (the largest of the initial wrench, the equipment's weight
where gravity acts and the median over the run of the largest exchanged
wrench: a loop blow-up grows the exchanged wrench itself, so the scale follows
it only once the blow-up owns half the run) raises
:class:`~.errors.CouplingDivergedError`; an iterative scheme that misses its
tolerance raises :class:`~.errors.CouplingNotConvergedError`.  Results are
never returned with NaN in them.
"""

from __future__ import annotations

import time as _time
from dataclasses import dataclass

import casadi as ca
import numpy as np

from equipoise.system.assembly import System
from equipoise.codegen.fast import FastFunction
from equipoise.codegen.fastrun import make_run
from equipoise.integrate.steppers import NonFiniteStateError
from equipoise.system.monolithic import SystemFunctions
from equipoise.dynamics.records import KIN_SIZE
from equipoise.results.trajectory import Trajectory
from equipoise.integrate.time_grid import time_grid
from equipoise.simulation.run import trajectory_from_states
from equipoise.coupling.ecco import hermite, output_grid, resolve_step_control, run_controlled
from equipoise.coupling.checks import ENERGY_BLOWUP, RESIDUAL_BLOWUP, _wrench_scale, check_run, fail
from equipoise.coupling.errors import CouplingDivergedError, CouplingNotConvergedError
from equipoise.coupling.interface import Partition, SubsystemMethod, subsystem_method, tau_nodes
from equipoise.coupling.labels import resolve_scheme
from equipoise.coupling.schemes import CouplingScheme
from equipoise.errors import InputError
from equipoise.integrate.tableau import ButcherTableau
from equipoise.system.inputs import InputLaw, check_input, check_state, is_constant
from equipoise.simulation.run import add_torque_columns
from equipoise.system.signals import PDController

def initial_exchange(part: Partition, x0, tau, *, scheme: str = "initial exchange", max_iterations: int = 200,
                     rtol: float = 1e-13, p=None):
    """Consistent records ``(W0, K0)`` at ``t0``: the loop solved by Aitken-relaxed fixed-point iteration
    (``p``: the values of the partition's carried parameters, by default the system's own)."""
    zp = part.plant_state(x0, p)
    exchange = _exchange(part)
    tau = np.asarray(tau, float).reshape(part.m)
    W, omega, r_prev = np.zeros(part.nW), 0.5, None
    for _ in range(max_iterations):
        Wn, K = exchange(zp, tau, W)
        r = Wn - W
        if not np.all(np.isfinite(r)):
            break
        if np.max(np.abs(r)) <= rtol * (1.0 + np.max(np.abs(Wn))):
            return Wn, exchange(zp, tau, Wn)[1]
        if r_prev is not None:
            dr = r - r_prev
            if dr @ dr > 0:
                omega = -omega * (r_prev @ dr) / (dr @ dr)
        W, r_prev = W + omega * r, r
    raise CouplingNotConvergedError.at_macro_step(
        scheme, 0, 0.0, f"the initial exchange did not converge in {max_iterations} Aitken iterations",
        "check the initial state and the equipment parameters")


def _exchange(part: Partition):
    """``(zp, tau, W) -> (W', K)``: one pass of the body's kinematics and the items' wrenches, one call of generated
    C with bound buffers (the VM for an opaque item's callbacks)."""
    def build():
        S = part.sym
        zp, tau, W = S.sym("zp", part.n_plant), S.sym("tau", part.m), S.sym("W", part.nW)
        x_p, x_e = part.split(zp)
        K = part.primary.kin(x_p, tau, W)
        Wn = ca.vertcat(*[it.wrench(x, K[KIN_SIZE * i:KIN_SIZE * (i + 1)])
                          for i, (it, x) in enumerate(zip(part.items, x_e))])
        return FastFunction(ca.Function("initial_exchange", [zp, tau, W], [Wn, K], {"cse": True}),
                            compile=False if part.opaque else None)

    return part.cached(("exchange",), build)


@dataclass(frozen=True, eq=False)
class CosimResult:
    """A co-simulation run: the ``trajectory`` (same columns as a monolithic run) and per-step ``steps``.

    ``steps`` columns, one value per communication point: ``interface_residual``
    (max |W' − W_end| of the final pass, N or N·m), ``energy_balance_error``
    (J, ``E − E0 + W_diss − W_in``) and ``energy_error_increment`` (J, its
    change over the macro step ending there).
    """

    trajectory: Trajectory
    steps: Trajectory


def _loop(part: Partition, scheme: CouplingScheme, compile: bool | None):
    """The regular macro steps as one :func:`~equipoise.codegen.fastrun.make_run` loop (``diag`` carried in the state)."""
    def build():
        f = scheme.macro_step(part)
        nz = f.size1_in(0)
        S = part.sym
        z, tau, H = S.sym("z", nz + 2), S.sym("tau", f.size1_in(1)), S.sym("H")
        z_next, diag = f(z[:nz], tau, H)
        ext = ca.Function(f"{f.name()}_run", [z, tau, H], [ca.vertcat(z_next, diag)], {"cse": True})
        return make_run(ext, compile=False if part.opaque else compile)  # callbacks: never compiled

    return part.cached((scheme.cache_key, "loop", compile), build)


def run_packed(part: Partition, scheme: CouplingScheme, z, N: int, dt: float, *, block, tau_block, run, tau_run,
               where: str):
    """The packed states ``Z`` (nz × N+1, from ``z``) and diagnostics (2 × N) of ``N`` macro steps: the startup
    ``block`` (its steps' inputs ``tau_block``), then ``run``, the compiled loop, over the rest (``tau_run``).

    One Fortran-ordered array ``[Z; diag]`` is filled in place: the loop writes its columns straight into it.
    Returns ``(ZD, unchecked)``: ``ZD = [Z; diag]`` (the first column's diagnostics zero), and how many leading
    columns may be non-finite (the loop stops at the first)."""
    n_b = min(scheme.degree, N)
    unchecked = N + 1
    ZD = np.empty((z.size + 2, N + 1), order="F")
    ZD[:-2, 0], ZD[-2:, 0] = z, 0.0
    if n_b:  # the first `degree` steps: one call
        Zb, Db = block(z, tau_block, dt)
        ZD[:-2, 1:n_b + 1], ZD[-2:, 1:n_b + 1] = np.asarray(Zb, float), np.asarray(Db, float)
    if N > n_b:  # every other step: one call
        def in_vm():
            Zr, Dr = scheme.macro_step(part).mapaccum(N - n_b)(ZD[:-2, n_b], tau_run, dt)
            ZD[:-2, n_b + 1:], ZD[-2:, n_b + 1:] = np.asarray(Zr, float), np.asarray(Dr, float)

        if part.opaque:  # an FMU's callbacks: in the VM, once (an FMU's steps are never replayed)
            in_vm()
        else:
            try:
                run(ZD[:, n_b], tau_run, dt, N - n_b, where=where, out=ZD[:, n_b + 1:])
                unchecked = n_b + 1
            except NonFiniteStateError:  # the loop stops at a blow-up: rerun in the VM to diagnose it
                in_vm()
    return ZD, unchecked


def _cosim_input(tau, system: System, *, t_end: float, dt: float) -> InputLaw:
    if isinstance(tau, PDController):
        raise InputError("co-simulation takes a constant or time-varying tau, not a controller (its feedback "
                         "would act inside the body's macro step); simulate runs a PDController")
    return check_input(tau, system.primary.coordinate_names, t_end=t_end, dt=dt)


def cosimulate(system: System, x0, *, t_end: float, dt: float, scheme: str | CouplingScheme = "implicit",
               tau=None, primary: str | ButcherTableau | SubsystemMethod = "rk4",
               equipment: str | ButcherTableau | SubsystemMethod = "rk4", partition: Partition | None = None,
               functions: SystemFunctions | None = None, compile: bool | None = None,
               step_control=None) -> CosimResult:
    """Co-simulate ``system`` from ``x0`` over ``[0, t_end]`` with macro step ``dt``, in two calls.

    ``scheme`` is a scheme label (``"zoh"``, ``"extrapolate1"``, ``"implicit2-c1"``, ...; see
    :func:`~.schemes.parse_scheme`) or a :class:`~.schemes.CouplingScheme`.  Each subsystem
    is stepped by its own method (``primary``/``equipment``: a fixed-step method's name or
    tableau, or a :class:`SubsystemMethod` with sub-steps); pass a ``partition`` to reuse
    compiled Functions across runs of one system (it then fixes both methods).  The regular steps run as one generated C loop
    over the macro-step Function when a C compiler is present
    (:mod:`equipoise.codegen.fastrun`; ``compile=False``: CasADi's ``mapaccum`` in the
    VM, identical numbers).  Raises :class:`~.errors.CouplingDivergedError` or
    :class:`~.errors.CouplingNotConvergedError` rather than return a bad run.

    ``tau`` is constant or a function of time as :func:`~equipoise.simulation.run.simulate`
    takes it (an input signal, a callable, a result file or run folder), but not a
    controller.  Over each macro step the body sees the quadratic through the input at
    the step's start, middle and end (:data:`~.interface.TAU_NODES`), passed per step
    into the compiled loop: continuous across steps, third order in ``dt``.

    ``step_control="ecco"`` (or an :class:`~.ecco.ECCO` with its options) sizes the macro
    step by the energy residual of the couplings, ``dt`` being the first step (a constant
    ``tau`` only; see :mod:`.ecco`); ``steps`` then also holds ``energy_residual`` (J),
    ``energy_residual_ratio`` and ``macro_step`` (s).  A method with its own ``dt``
    (``SubsystemMethod(dt=...)``) takes ``ceil(H / dt)`` sub-steps of the macro step ``H``
    (with ECCO, of its largest step).  A partition built with ``power=True`` reports the
    energy residual of fixed steps too.
    """
    scheme = resolve_scheme(scheme)
    control = resolve_step_control(step_control)
    if not (np.isfinite(dt) and dt > 0):
        raise InputError(f"dt must be finite and > 0, got {dt}")
    if control is not None and control.dt_max is None and partition is None and any(
            isinstance(m, SubsystemMethod) and m.dt is not None for m in (primary, equipment)):
        raise InputError("with a subsystem's own dt, energy step control needs dt_max (the sub-steps, "
                         "ceil(dt_max / dt), are unrolled in the compiled step)")
    H_sub = control.bounds(dt)[1] if control is not None else dt  # the largest macro step a sub-step divides
    part = partition or Partition.of(system, primary=subsystem_method(primary).for_step(H_sub),
                                     equipment=subsystem_method(equipment).for_step(H_sub),
                                     power=control is not None)
    if part.system is not system:
        raise InputError("partition was built for another system")
    part.check_scheme(scheme)
    if control is not None:
        return _cosimulate_controlled(system, x0, part, scheme, control, t_end=t_end, dt=dt, tau=tau,
                                      functions=functions, compile=compile)
    fns = functions or SystemFunctions.of(system)
    t = time_grid(t_end, dt)
    N = t.size - 1
    x0 = check_state(x0, system.nx)
    law = _cosim_input(tau, system, t_end=float(t[-1]), dt=dt)
    tau_c = law.u_at(t[:1])[:, 0]  # at t0: the initial exchange, and the diagnosis of a failure
    # each macro step's input nodes (3m × N), or one column for a constant
    Tau = np.tile(tau_c, 3)[:, None] if law.kind == "constant" else tau_nodes(law.u_at, t[:-1], dt)
    W0, K0 = initial_exchange(part, x0, tau_c, scheme=scheme.label)
    z = scheme.initial_state(part, x0, W0, K0)
    n_b = min(scheme.degree, N)
    block = scheme.startup_block(part, n_b) if n_b else None
    n_run = N - n_b
    run = _loop(part, scheme, compile) if n_run else None
    wall = _time.perf_counter()
    tau_block = (np.tile(Tau, (1, n_b)) if law.kind == "constant" else Tau[:, :n_b]).T.reshape(-1)
    ZD, unchecked = run_packed(part, scheme, z, N, dt, block=block, tau_block=tau_block, run=run,
                               tau_run=Tau[:, 0] if law.kind == "constant" else Tau[:, n_b:], where=scheme.label)
    wall = _time.perf_counter() - wall
    extra = {}
    if part.power:
        ep, ee = part.coupling_energies(ZD[:part.n_plant])
        extra = {"energy_residual": np.r_[0.0, np.diff(ep + ee)], "bond_energy_primary": np.r_[0.0, np.diff(ep)]}
    return _result(system, part, scheme, fns, law, t, ZD, dt=dt, t_end=t_end, wall=wall,
                   compiled=bool(run.compiled) if run is not None else False, extra_steps=extra, unchecked=unchecked)


def _result(system, part, scheme, fns, law, t, ZD, *, dt, t_end, wall, compiled, extra_steps,
            extra_solver=None, resample=None, unchecked=None) -> CosimResult:
    """The checked :class:`CosimResult` of ``ZD = [Z; diag]`` (packed states over diagnostics, Fortran-ordered)
    at communication points ``t``."""
    N, t_steps = t.size - 1, t
    tau_c = law.u_at(t[:1])[:, 0]
    tau_t = law.u_at(t)  # the torques at the communication points
    X, res, energy, A = check_run(part, scheme, fns, t, ZD, tau_c, dt, unchecked=unchecked,
                                  Tau=tau_c if law.kind == "constant" else tau_t)
    Wn, diag = scheme.unpack(part, ZD[:-2])[1], ZD[-2:, 1:]
    solver = {"method": "cosim", "scheme": scheme.label, "order": scheme.order, "needs": list(scheme.needs),
              "passes_per_step": scheme.passes, "macro_step": dt, "macro_steps": N,
              "primary": {"tableau": part.primary_method.tableau.name, "substeps": part.primary_method.substeps},
              "equipment": {"tableau": part.equipment_method.tableau.name,
                            "substeps": part.equipment_method.substeps},
              "compiled": compiled, "wall_time_s": wall, "wall_per_macro_step_us": 1e6 * wall / max(N, 1),
              **(extra_solver or {})}
    inc = np.r_[0.0, np.diff(res)]
    r = np.r_[0.0, diag[0]]
    coupling = {"interface_residual": {"max": float(r.max()), "mean": float(r[1:].mean()) if N else 0.0,
                                       "final": float(r[-1])},
                "energy_error_per_step": {"max_abs_J": float(np.max(np.abs(inc))),
                                          "mean_abs_J": float(np.mean(np.abs(inc[1:]))) if N else 0.0},
                "energy_balance_error": {"max_abs_J": energy["max_abs_balance_error_J"], "final_J": float(res[-1])}}
    meta = {"model": system.model.name, "coordinates": list(system.coordinate_names),
            "equipment": [{"name": e.name, "type": e.kind, "site": e.site, **e.parameters()} for e in system.equipment],
            "options": {"t_end": t_end, "dt": dt, "method": "cosim", "scheme": scheme.name,
                        "scheme_options": scheme.options(),
                        "tau": law.constant.tolist() if law.kind == "constant" else law.kind},
            "input": law.record,
            "solver": solver, "energy": energy, "coupling": coupling}
    if "energy_residual" in extra_steps:
        er = np.asarray(extra_steps["energy_residual"], float)
        coupling["energy_residual"] = {"max_abs_J": float(np.max(np.abs(er))), "sum_abs_J": float(np.sum(np.abs(er))),
                                       "sum_J": float(np.sum(er))}
    if resample is not None:  # onto a fixed output grid (see ecco.output_dt)
        t, X, A, Wn, tau_t = resample(t, X, A, Wn)
    traj = trajectory_from_states(system, fns, t, X, tau_t, meta=meta, outputs=(A, Wn))
    if law.kind != "constant":
        add_torque_columns(traj, system, tau_t)
    units = {"interface_residual": "N", "energy_balance_error": "J", "energy_error_increment": "J",
             "energy_residual": "J", "energy_residual_ratio": "1", "bond_energy_primary": "J", "macro_step": "s"}
    cols = {"interface_residual": r, "energy_balance_error": res, "energy_error_increment": inc, **extra_steps}
    per_step = Trajectory(t_steps, cols, {k: units[k] for k in cols}, {"scheme": scheme.label})
    return CosimResult(traj, per_step)


def _cosimulate_controlled(system, x0, part, scheme, control, *, t_end, dt, tau, functions, compile) -> CosimResult:
    """:func:`cosimulate` with its macro step sized by :mod:`.ecco`."""
    if not (np.isfinite(t_end) and t_end > 0):
        raise InputError(f"t_end must be finite and > 0, got {t_end}")
    fns = functions or SystemFunctions.of(system)
    x0 = check_state(x0, system.nx)
    law = _cosim_input(tau, system, t_end=float(t_end), dt=dt)
    if law.kind != "constant":
        raise InputError("energy step control (ECCO) takes a constant tau; a time-varying input needs fixed steps")
    tau_c = law.constant.astype(float).reshape(-1)
    W0, K0 = initial_exchange(part, x0, tau_c, scheme=scheme.label)
    z = scheme.initial_state(part, x0, W0, K0)
    n_b = min(scheme.degree, int(np.floor(t_end / dt + 1e-9)))
    block = scheme.startup_block(part, n_b) if n_b else None
    t, Z, diag, steps, compiled, wall = run_controlled(scheme, part, control, z, np.tile(tau_c, 3), t_end=t_end,
                                                       dt=dt, block=block, compile=compile)
    ZD = np.empty((Z.shape[0] + 2, Z.shape[1]), order="F")
    ZD[:-2], ZD[-2:, 0], ZD[-2:, 1:] = Z, 0.0, diag
    H = steps["macro_step"][1:]
    ratio = steps["energy_residual_ratio"][1:]
    over = np.flatnonzero(ratio > 1.0)  # steps taken at dt_min (or before the controller could react) over tolerance
    extra_solver = {"step_control": {"name": "ecco", **{k: v for k, v in vars(control).items()}},
                    "over_tolerance": {"steps": int(over.size), "max_ratio": float(ratio.max()) if ratio.size else 0.0,
                                       "first_t": float(t[1:][over[0]]) if over.size else None},
                    "macro_step": {"first": dt, "min": float(H.min()) if H.size else dt,
                                   "max": float(H.max()) if H.size else dt,
                                   "bounds": list(control.bounds(dt))},
                    "output": ("the macro steps" if control.output_dt is None else
                               f"every {control.output_dt:g} s: cubic Hermite in the states, linear in the "
                               "accelerations and wrenches")}
    resample = None
    if control.output_dt is not None:
        def resample(t, X, A, Wn):
            to = output_grid(t_end, control.output_dt)
            nq = system.nq
            Q = hermite(t, X[:nq], X[nq:], to)
            V = hermite(t, X[nq:], A, to)
            Ai = np.vstack([np.interp(to, t, a) for a in A])
            Wi = np.vstack([np.interp(to, t, w) for w in Wn])
            return to, np.vstack([Q, V]), Ai, Wi, law.u_at(to)
    return _result(system, part, scheme, fns, law, t, ZD, dt=dt, t_end=t_end, wall=wall, compiled=compiled,
                   extra_steps=steps, extra_solver=extra_solver, resample=resample)


class CosimMaster:
    """``init``/``step``/``snapshot``/``restore`` over the scheme's macro-step Functions.

    1. ``init(t0, x0)`` makes the consistent initial exchange and packs ``z``.
    2. ``step()`` advances one macro step (one Function call) and returns the
       assembled state; a non-finite state raises
       :class:`~.errors.CouplingDivergedError`; nothing is reset.
    3. ``snapshot()``/``restore(s)`` save and roll back the master's state.
    """

    def __init__(self, system: System, scheme: str | CouplingScheme = "implicit", *, dt: float, tau=None,
                 primary: str | ButcherTableau | SubsystemMethod = "rk4",
                 equipment: str | ButcherTableau | SubsystemMethod = "rk4", t_end: float | None = None):
        if not (np.isfinite(dt) and dt > 0):
            raise InputError(f"dt must be finite and > 0, got {dt}")
        self.part = Partition(system, primary=subsystem_method(primary).for_step(dt),
                              equipment=subsystem_method(equipment).for_step(dt))
        self.scheme, self.H = resolve_scheme(scheme), float(dt)
        self.part.check_scheme(self.scheme)
        if t_end is None and not is_constant(tau):
            raise InputError("CosimMaster needs t_end= with a time-varying tau (the input is sampled and "
                             "checked over [0, t_end])")
        self.law = _cosim_input(tau, system, t_end=dt if t_end is None else float(t_end), dt=dt)
        self.tau = self.law.u_at(np.zeros(1))[:, 0]
        self.t, self.n, self.z, self.residual, self._ahead = 0.0, 0, None, 0.0, []

    def init(self, t0: float, x0) -> np.ndarray:
        x0 = check_state(x0, self.part.system.nx)
        W0, K0 = initial_exchange(self.part, x0, self.tau, scheme=self.scheme.label)
        self.t, self.n, self.residual, self._ahead = float(t0), 0, 0.0, []
        self.z = self.scheme.initial_state(self.part, x0, W0, K0)
        return self.x

    def step(self) -> np.ndarray:
        if self.n == 0 and self.scheme.degree:  # the startup block yields the first `degree` steps at once
            starts = self.t + self.H * np.arange(self.scheme.degree)
            Z, D = self.scheme.startup_block(self.part, self.scheme.degree)(
                self.z, tau_nodes(self.law.u_at, starts, self.H).T.reshape(-1), self.H)
            self._ahead = list(zip(np.asarray(Z, float).T, np.asarray(D, float).T))
        if self._ahead:
            zn, dg = self._ahead.pop(0)
        else:
            zn, dg = self.scheme.macro_step(self.part)(self.z, tau_nodes(self.law.u_at, [self.t], self.H), self.H)
            zn, dg = np.asarray(zn, float).ravel(), np.asarray(dg, float).ravel()
        if not (np.all(np.isfinite(zn)) and np.all(np.isfinite(dg))):
            fail(CouplingDivergedError, self.part, self.scheme, np.c_[self.z, zn], 1, self.t + self.H, self.tau,
                  self.H, "a state became non-finite", report=self.n + 1)
        self.z, self.n, self.t, self.residual = zn, self.n + 1, self.t + self.H, float(dg[0])
        return self.x

    @property
    def x(self) -> np.ndarray:
        """The assembled state ``[q; v]`` now."""
        return self.part.assembled_states(self.z[:self.part.n_plant, None])[:, 0]

    @property
    def records(self) -> tuple[np.ndarray, np.ndarray]:
        """The records ``(W, K)`` exchanged at the current communication point."""
        _, W, K = self.scheme.unpack(self.part, self.z[:, None])
        return W[:, 0], K[:, 0]

    def snapshot(self):
        return self.t, self.n, self.z.copy(), list(self._ahead)

    def restore(self, snap) -> None:
        self.t, self.n, self.z, self._ahead = snap[0], snap[1], snap[2].copy(), list(snap[3])
