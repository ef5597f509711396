"""Simulation drivers for the monolithic system.

Two methods, both running the whole horizon inside CasADi in one call:

* ``"reference"``: the adaptive high-accuracy reference, CVODES (CasADi's
  ``integrator``) at ``rtol = 1e-12``, ``atol = 1e-14`` by default, sampled on the output grid
  (an undamped 10 s run keeps its energy to 3e-10 relative; rtol 1e-10 drifted 1.4e-8, at
  about half the cost);
* an explicit Runge–Kutta tableau (``"rk4"``, ``"rk3"``, ``"heun"``,
  ``"euler"``) at fixed step ``dt``, one generated C loop over the compiled step (``mapaccum`` in the VM without a compiler).

The state is augmented with two quadratures, the dissipated work and the
input work, so that every run reports its energy balance
``E(t) - E(0) + W_diss(t) - W_in(t)`` (zero for exact dynamics).  A
fixed-step run whose balance is off by more than :data:`INACCURATE_ENERGY`
of the energy scale gets status ``"inaccurate"`` and a warning in
``meta["warnings"]`` that suggests a step (:func:`energy_status`).
"""

from __future__ import annotations

import time as _time
import weakref

import casadi as ca
import numpy as np

from equipoise.system.assembly import System
from equipoise.codegen.fastmap import make_map
from equipoise.codegen.fastrun import make_run
from equipoise.system.monolithic import SystemFunctions
from equipoise.integrate.steppers import INLINE_MAX_INSTRUCTIONS, NonFiniteStateError, rk_step_function
from equipoise.integrate.tableau import TABLEAUX, ButcherTableau, resolve_tableau
from equipoise.system.inputs import InputLaw, check_input, check_monolithic, check_state
from equipoise.integrate.budget import check_memory
from equipoise.integrate.staged import rk_staged_step_function, stage_inputs, stage_nodes
from equipoise.integrate.time_grid import time_grid
from equipoise.results.trajectory import Trajectory, contract_columns
from equipoise.errors import InputError, IntegrationError

METHODS = ("reference", *TABLEAUX)



def _augmented(fns: SystemFunctions) -> ca.Function:
    x, tau = ca.SX.sym("x", fns.system.nx), ca.SX.sym("tau", fns.system.primary.nq)
    w = ca.SX.sym("w", 2)
    n, m = fns.system.nq, fns.system.primary.nq
    xdot = fns.ode(x, tau)
    _, _, p_diss = fns.energy(x)
    p_in = ca.dot(tau, x[n:n + m]) if m else 0
    return ca.Function("ode_aug", [ca.vertcat(x, w), tau], [ca.vertcat(xdot, p_diss, p_in)])


# compiled runs and column maps per SystemFunctions (immutable, so they never go stale): a repeated
# simulate() generates and hashes nothing
_COMPILED: "weakref.WeakKeyDictionary[SystemFunctions, dict]" = weakref.WeakKeyDictionary()


def _compiled(fns: SystemFunctions, key, build):
    per = _COMPILED.setdefault(fns, {})
    if key not in per:
        per[key] = build()
    return per[key]


def _columns(fns: SystemFunctions, name: str, *args, compile: bool | None = None) -> list[np.ndarray]:
    """``fns.<name>`` on every column of ``args``: one generated C loop (CasADi ``map`` without a compiler)."""
    return _compiled(fns, ("map", name, compile), lambda: make_map(getattr(fns, name), compile=compile))(*args)


def _sample_outputs(fns: SystemFunctions, *, inline: bool) -> ca.Function:
    """``y(xa, tau, xadot)``: the accelerations, the equipment's wrenches and ``T``, ``V`` at one sample.

    For a step that inlines its stages (``inline``), ``y`` recomputes the forward dynamics and the step's
    common subexpressions merge them with its first stage.  For a step that calls the ODE, ``y`` takes the
    accelerations from the first stage's ``xadot`` and adds only the kinematics (a small second function,
    not a second copy of the ABA for gcc to compile).
    """
    n = fns.system.nx // 2
    xa, tau, xadot = (ca.SX.sym("xa", fns.system.nx + 2), ca.SX.sym("tau", fns.system.primary.nq),
                      ca.SX.sym("xadot", fns.system.nx + 2))
    x = xa[:fns.system.nx]
    if inline:
        a, wrenches = fns.outputs(x, tau)
    else:
        a = xadot[n:2 * n]
        wrenches = fns.wrench_expr(x, a)
    T, V, _ = fns.energy(x)
    return ca.Function("sample_outputs", [xa, tau, xadot], [ca.vertcat(a, wrenches, T, V)], {"cse": True})


def _first_run(fns: SystemFunctions, aug: ca.Function, tab: ButcherTableau, compile: bool | None):
    """The run of ``tab`` with every sample's output columns and energy as the step's second output: one
    loop and one library, the forward dynamics at each sample computed once (by the first stage)."""
    inline = aug.n_instructions() <= INLINE_MAX_INSTRUCTIONS
    step = rk_step_function(aug, tab, inline=inline, outputs=_sample_outputs(fns, inline=inline))
    # by default a library not in the cache yet is built in the background: the first run starts at once
    # in the VM (the same numbers) and takes the compiled loop when it is there; compile=True waits for it
    return make_run(step, compile=compile, background=compile is None)


def _split_outputs(system: System, Y: np.ndarray):
    """``(A, W, T, V)`` from the rows of :func:`_sample_outputs`."""
    n, nw = system.nq, 6 * len(system.equipment)
    return Y[:n], Y[n:n + nw], Y[n + nw], Y[n + nw + 1]


def _augmented_law(fns: SystemFunctions, law: InputLaw) -> ca.Function:
    """``ode(xa, u)``: the augmented ODE with ``tau = law(q, v, u)`` (a state feedback for a controller)."""
    aug, f = _augmented(fns), law.function()
    xa, u = ca.SX.sym("xa", aug.size1_in(0)), ca.SX.sym("u", law.nu)
    n, m = fns.system.nq, law.m
    return ca.Function(f"ode_aug_{law.kind}", [xa, u], [aug(xa, f(xa[:m], xa[n:n + m], u))])


def _reference_varying(fns, law: InputLaw, xa0, t, *, rtol, atol, max_steps):
    """CVODES over the whole horizon with the input's interpolant a function of time inside the ODE.

    One integration (as for a constant input): restarting at every sample
    would cost the run its accuracy, one restart's error per sample.  The
    cubic spline is C² at its knots, so CVODES steps across them.
    """
    aug = _augmented_law(fns, law)
    xa, ts = ca.MX.sym("xa", aug.size1_in(0)), ca.MX.sym("t")  # MX: a piecewise interpolant looks its piece up
    opts = {"abstol": atol, "reltol": rtol, "max_num_steps": max_steps}
    integ = ca.integrator("reference", "cvodes", {"x": xa, "t": ts, "ode": aug(xa, law.symbolic_u(ts))},
                          float(t[0]), t[1:], opts)
    res = integ(x0=xa0)
    st = integ.stats()
    return (np.column_stack([xa0, np.asarray(res["xf"], float)]),
            {"steps": int(st["nsteps"]) if "nsteps" in st else None,
             "rhs_evaluations": int(st["nfevals"]) if "nfevals" in st else None})


def trajectory_from_states(system: System, fns: SystemFunctions, t: np.ndarray, X: np.ndarray,
                           tau: np.ndarray, *, meta: dict | None = None, compile: bool | None = None,
                           outputs=None) -> Trajectory:
    """Build the ``trajectory.csv`` columns from states ``X`` (nx × N) and inputs ``tau`` (m × N).

    ``outputs = (A, W)`` (accelerations nq × N, wrenches 6E × N) replaces the
    monolithic outputs, for producers that computed their own (a
    co-simulation reports the wrenches it exchanged).
    """
    N = t.size
    A, Wr = _columns(fns, "outputs", X, tau, compile=compile) if outputs is None else outputs
    A, Wr = np.asarray(A, float).reshape(system.nq, N), np.asarray(Wr, float).reshape(-1, N)
    n = system.nq
    cols, units = contract_columns(system.coordinate_names, system.model.coordinate_units, X[:n], X[n:2 * n], A,
                                   [e.name for e in system.equipment], Wr)
    return Trajectory(t, cols, units, dict(meta or {}))


def simulate(system: System, x0, *, t_end: float, dt: float, method: str | ButcherTableau = "reference",
             tau=None, rtol: float = 1e-12, atol: float = 1e-14,
             functions: SystemFunctions | None = None, compile: bool | None = None,
             max_steps_per_output: int = 50_000) -> Trajectory:
    """Simulate the assembled ``system`` from ``x0`` over ``[0, t_end]``.

    ``method`` is ``"reference"`` (adaptive CVODES) or a fixed-step method by
    name (``"rk4"``, ``"rk3"``, ``"heun"``, ``"euler"``) or as a
    :class:`~equipoise.integrate.ButcherTableau`.  ``dt`` is the output
    interval for ``"reference"`` and the step for the fixed-step methods.

    ``tau`` is the actuator input on the primary coordinates: zeros by default,
    ``m`` numbers (held), or a function of time, checked by
    :func:`~equipoise.system.inputs.check_input`: an
    :class:`~equipoise.system.signals.InputSignal`, a callable ``tau(t)``
    (sampled every ``dt / 2``, cubic spline), a result file, run folder or
    Trajectory with ``tau_<joint>`` columns (a prediction's: interpolated as its
    transcription does, see ``docs/inputs.md``), or a
    :class:`~equipoise.system.signals.PDController` (a state feedback inside
    the ODE).  The fixed-step methods see the interpolated input at every stage
    time (:mod:`equipoise.integrate.staged`), so they keep their order; the
    reference has the interpolant (CasADi's, the same spline) as a function of
    time inside its ODE.  A time-varying input adds ``tau_<joint>``
    columns to the trajectory.  Returns a :class:`Trajectory` whose
    ``meta`` holds the options, solver statistics and the energy balance.
    Raises :class:`NonFiniteStateError` rather than return non-finite states.

    Fixed-step runs are one generated C loop over the compiled step
    (:mod:`equipoise.codegen.fastrun`) when a C compiler is present (``compile=None``,
    the default), CasADi's ``mapaccum`` in the VM otherwise or with
    ``compile=False``; both give identical numbers.  With a constant input and
    the default ``compile=None``, a step not yet in the kernel cache is compiled
    in the background while the run starts in the VM, which hands over to the
    compiled loop once it is built (``meta["solver"]["vm_steps"]`` counts the
    steps run before); ``compile=True`` waits for the compiler instead.  The output columns
    (accelerations, wrenches) and the energy come from the run itself, as its
    step's second output (with a constant input), or are evaluated over the
    whole grid by one generated C loop each (:mod:`equipoise.codegen.fastmap`).  Compiled runs
    and loops are kept per ``functions`` object, by default
    :meth:`SystemFunctions.of(system) <SystemFunctions.of>` (shared by repeated
    calls on the same system), so a repeated call generates nothing.
    """
    if not (isinstance(method, ButcherTableau) or method in METHODS):
        raise InputError(f"unknown method {method!r}; choose one of {', '.join(METHODS)} or pass a ButcherTableau")
    tab = None if method == "reference" else resolve_tableau(method)
    t = time_grid(t_end, dt)
    label = "reference" if tab is None else tab.name
    n_cols = 3 * system.nq + 6 * len(system.equipment) + 4  # outputs, energy terms, time
    # the states (with quadratures) twice (run, column stack), the output columns twice (arrays, trajectory)
    check_memory(8.0 * t.size * (2 * (system.nx + 2) + 2 * n_cols), f"a {label} run of {t.size:,} samples",
                 hint="raise dt or shorten t_end")
    check_monolithic(system, "simulate")
    fns = functions or SystemFunctions.of(system)
    x0 = check_state(x0, system.nx)
    m = system.primary.nq
    law = check_input(tau, system.primary.coordinate_names, t_end=float(t[-1]), dt=dt)
    tau_c = law.constant
    if tab is None:
        for name, tol in (("rtol", rtol), ("atol", atol)):
            if not (np.isfinite(tol) and tol > 0):
                raise InputError(f"{name} must be finite and > 0, got {tol}")
        if int(max_steps_per_output) < 1:
            raise InputError(f"max_steps_per_output must be >= 1, got {max_steps_per_output}")
    aug = _compiled(fns, "ode_aug", lambda: _augmented(fns))
    xa0 = np.concatenate([x0, [0.0, 0.0]])
    stats: dict = {"method": label}
    sampled = None  # (A, W, T, V) when the run computed them with the states
    wall = _time.perf_counter()
    if tab is None and law.kind != "constant":
        try:
            XA, extra = _reference_varying(fns, law, xa0, t, rtol=rtol, atol=atol, max_steps=max_steps_per_output)
        except RuntimeError as exc:
            raise IntegrationError(f"reference integrator (CVODES, rtol={rtol}) failed: "
                                   f"{str(exc).strip().splitlines()[-1]}; the model may be very stiff, "
                                   "or raise max_steps_per_output") from None
        stats.update(solver="cvodes", rtol=rtol, atol=atol, **extra)
    elif tab is None:
        xa, u = ca.SX.sym("xa", aug.size1_in(0)), ca.SX.sym("u", m)
        # max_num_steps bounds the internal steps between two output samples: a healthy run
        # needs a few dozen; a run that needs 50,000 is stiff or broken, and is reported.
        opts = {"abstol": atol, "reltol": rtol, "max_num_steps": max_steps_per_output}
        integ = ca.integrator("reference", "cvodes", {"x": xa, "p": u, "ode": aug(xa, u)}, 0.0, t[1:], opts)
        try:
            res = integ(x0=xa0, p=tau_c)
        except RuntimeError as exc:
            raise IntegrationError(f"reference integrator (CVODES, rtol={rtol}) failed: "
                                   f"{str(exc).strip().splitlines()[-1]}; the model may be very stiff, "
                                   "or raise max_steps_per_output") from None
        XA = np.column_stack([xa0, np.asarray(res["xf"], float)])
        st = integ.stats()
        stats.update(solver="cvodes", rtol=rtol, atol=atol,
                     steps=int(st.get("nsteps", -1)) if "nsteps" in st else None,
                     rhs_evaluations=int(st["nfevals"]) if "nfevals" in st else None)
    elif law.kind != "constant":
        run = _compiled(fns, ("staged run", tab, law.kind, compile),
                        lambda: make_run(rk_staged_step_function(_augmented_law(fns, law), tab), compile=compile))
        interior = {c: law.u_at(t[:-1] + c * dt) for c in stage_nodes(tab) if 0.0 < c < 1.0}
        U = stage_inputs(tab, law.u_at(t), interior, "input")
        XA = np.column_stack([xa0, run(xa0, U, dt, t.size - 1, where=f"{tab.name} simulation")])
        stats.update(solver="explicit-rk", tableau=tab.name, order=tab.order, step=dt, steps=t.size - 1,
                     compiled=run.compiled)
    else:
        run = _compiled(fns, ("run", tab, compile), lambda: _first_run(fns, aug, tab, compile))
        XA = np.empty((xa0.size, t.size), order="F")
        XA[:, 0] = xa0
        _, Y = run(xa0, tau_c, dt, t.size - 1, where=f"{tab.name} simulation", out=XA[:, 1:])
        sampled = _split_outputs(system, Y)
        stats.update(solver="explicit-rk", tableau=tab.name, order=tab.order, step=dt, steps=t.size - 1,
                     compiled=run.compiled and not run.last_vm_steps)
        if run.compiled and run.last_vm_steps:
            stats["vm_steps"] = run.last_vm_steps  # run in the VM while the library was being built
    stats["wall_time_s"] = _time.perf_counter() - wall
    if not np.all(np.isfinite(XA)):
        bad = int(np.argmax(~np.all(np.isfinite(XA), axis=0)))
        raise NonFiniteStateError(f"{label} simulation", float(t[bad]))
    X, W = XA[:-2], XA[-2:]
    if sampled is None:
        T, V, _ = (v.reshape(-1) for v in _columns(fns, "energy", X, compile=compile))
    else:
        T, V = sampled[2], sampled[3]
    E = T + V
    residual = E - E[0] + W[0] - W[1]
    scale = max(abs(E[0]), float(np.max(np.abs(T))), 1e-300)
    energy = {
        "E0_J": float(E[0]), "E_end_J": float(E[-1]),
        "dissipated_J": float(W[0, -1]), "input_work_J": float(W[1, -1]),
        "max_abs_balance_error_J": float(np.max(np.abs(residual))),
        "max_rel_balance_error": float(np.max(np.abs(residual)) / scale),
    }
    meta = {"model": system.model.name, "coordinates": list(system.coordinate_names),
            "equipment": [{"name": e.name, "type": e.kind, "site": e.site, **e.parameters()} for e in system.equipment],
            "options": {"t_end": t_end, "dt": dt, "method": label,
                        "tau": tau_c.tolist() if tau_c is not None else law.kind},
            "input": law.record, "solver": stats, "energy": energy}
    status, warning = energy_status(energy, tableau=tab, dt=dt)
    if warning:
        meta["warnings"] = [warning]
    n = system.nq
    Tau = law.values(t, X[:m], X[n:n + m])
    traj = trajectory_from_states(system, fns, t, X, Tau, meta=meta, compile=compile,
                                  outputs=None if sampled is None else sampled[:2])
    if law.kind != "constant":
        add_torque_columns(traj, system, Tau)
    traj.status = status
    return traj


def add_torque_columns(traj: Trajectory, system: System, Tau: np.ndarray) -> None:
    """``tau_<joint>`` columns (as a prediction writes them) for the torques ``Tau`` (m × N) applied."""
    for i, j in enumerate(system.primary.coordinate_joints):
        traj.columns[f"tau_{j.name}"] = np.asarray(Tau[i], float)
        traj.units[f"tau_{j.name}"] = "N·m" if j.kind == "revolute" else "N"


# A fixed-step run whose energy balance is off by more than this fraction of the energy scale
# (max(|E(0)|, max T)) did not follow the dynamics: its numbers are not an answer.
INACCURATE_ENERGY = 1e-2


def energy_status(energy: dict, *, tableau: ButcherTableau | None, dt: float) -> tuple[str, str | None]:
    """``("success", None)``, or ``("inaccurate", warning)`` for a fixed-step run whose energy balance exploded.

    The warning names the figure and suggests a step from the method's order
    (the balance error of an order-``p`` method scales as ``dt**p``): the step
    that would bring it to a tenth of the threshold.  The adaptive reference
    (``tableau=None``) is controlled by its tolerances and is not judged here.
    """
    rel = energy["max_rel_balance_error"]
    if tableau is None or not rel > INACCURATE_ENERGY:
        return "success", None
    p, method = tableau.order, tableau.name
    suggested = dt * min(1.0, (0.1 * INACCURATE_ENERGY / rel) ** (1.0 / p)) if np.isfinite(rel) else dt / 100
    return "inaccurate", (f"{method} at dt = {dt:g} s: the energy balance is off by {rel:.3g} of the energy scale "
                          f"({energy['max_abs_balance_error_J']:.3g} J), more than {INACCURATE_ENERGY:g}: the step is "
                          f"too large for these dynamics; try dt <= {suggested:.2g} s or method 'reference'")
