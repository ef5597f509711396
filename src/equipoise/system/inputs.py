"""The one place where every mode checks its initial state and actuator input.

``simulate``, ``cosimulate``, ``simulate_batch``, the driven solves and the
co-simulation master all call these, so a bad ``x0`` or ``tau`` gets the same
:class:`~equipoise.errors.InputError` (a ``ValueError``) whichever mode is run.
A time-varying ``tau`` (a signal, a callable, a file, a PD controller; see
:mod:`equipoise.system.signals`) becomes an :class:`InputLaw` in
:func:`check_input`.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Mapping, Sequence

import casadi as ca
import numpy as np

from equipoise.errors import InputError, UnsupportedEquipmentError
from equipoise.results.trajectory import Trajectory
from equipoise.system.signals import InputSignal, PDController, read_reference, read_signal


def check_monolithic(system, mode: str) -> None:
    """Refuse a system whose equipment runs only in co-simulation (an FMU: no dynamics to assemble)."""
    only = [e.name for e in system.equipment if getattr(e, "cosim_only", False)]
    if only:
        raise UnsupportedEquipmentError(f"{mode} cannot run equipment {', '.join(repr(n) for n in only)}: an FMU item "
                                        "runs only in co-simulation (cosimulate)")


def check_state(x0, size: int, *, what: str = "x0", alternatives: str = "") -> np.ndarray:
    """``x0`` as ``size`` finite floats, else an :class:`InputError` naming ``what`` and the expected size."""
    try:
        x = np.asarray(x0, float).reshape(-1)
    except (TypeError, ValueError):
        raise InputError(f"{what} must be {size} numbers{alternatives}, got {x0!r}") from None
    if x.size != size:
        raise InputError(f"{what} has {x.size} entries; it must have {size}{alternatives}")
    if not np.all(np.isfinite(x)):
        bad = int(np.argmax(~np.isfinite(x)))
        raise InputError(f"{what}[{bad}] = {x[bad]}: the initial state must be finite")
    return x


def check_tau(tau, m: int) -> np.ndarray:
    """The constant actuator input: zeros when ``tau`` is None, else ``m`` finite numbers (one per body coordinate).

    Modes that hold the input constant call this; those that take a time-varying
    input call :func:`check_input`, which builds on it.
    """
    if tau is None:
        return np.zeros(m)
    if not is_constant(tau):
        raise InputError(f"this mode takes a constant tau ({m} numbers); got {type(tau).__name__}: "
                         "time-varying inputs and controllers are for simulate and cosimulate")
    try:
        t = np.asarray(tau, float).reshape(-1)
    except (TypeError, ValueError):
        t = None
    if t is None or t.size != m or not np.all(np.isfinite(t)):
        shown = t.tolist() if t is not None else repr(tau)
        raise InputError(f"tau must be {m} finite number{'s' if m != 1 else ''} (one per primary coordinate), "
                         f"got {shown}")
    return t


@dataclass(frozen=True, eq=False)
class InputLaw:
    """A checked ``tau=`` as the modes run it: ``tau = law(q, v, u(t))`` with a sampled ``u``.

    ``kind`` is ``"constant"`` (``constant`` holds it), ``"signal"`` (``u`` is
    the torque itself, m rows) or ``"pd"`` (``u = [tau_ff; q_ref; v_ref; kp;
    kd]``, 5m rows, the gains as constant rows so that one compiled loop serves
    every gain).  ``q, v`` are the body coordinates and their rates.
    """

    kind: str
    m: int
    constant: np.ndarray | None = None
    signals: tuple = ()
    gains: tuple = ()
    record: dict = None

    @property
    def nu(self) -> int:
        return {"constant": self.m, "signal": self.m, "pd": 5 * self.m}[self.kind]

    @property
    def knots(self) -> np.ndarray:
        """Every sample time of the signals (where a piecewise interpolant may change its polynomial)."""
        return np.unique(np.concatenate([s.time for s in self.signals])) if self.signals else np.zeros(0)

    def u_at(self, times) -> np.ndarray:
        """``u`` at ``times`` (nu × len(times))."""
        t = np.asarray(times, float).reshape(-1)
        if self.kind == "constant":
            return np.tile(self.constant[:, None], (1, t.size))
        rows = [s.at(t) for s in self.signals]
        if self.kind == "pd":
            rows += [np.tile(g[:, None], (1, t.size)) for g in self.gains]
        return np.vstack(rows)

    def symbolic_u(self, t):
        """``u(t)`` as a CasADi expression of the time (the interpolants inside a reference ODE)."""
        rows = [s.symbolic(t) for s in self.signals]
        if self.kind == "pd":
            rows += [ca.DM(g) for g in self.gains]
        return ca.vertcat(*rows)

    def function(self) -> ca.Function:
        """``tau_law(q, v, u) -> tau`` (SX, so it inlines into the ODE)."""
        m = self.m
        q, v, u = ca.SX.sym("q", m), ca.SX.sym("v", m), ca.SX.sym("u", self.nu)
        if self.kind == "pd":
            ff, qr, vr, kp, kd = (u[i * m:(i + 1) * m] for i in range(5))
            tau = ff + kp * (qr - q) + kd * (vr - v)
        else:
            tau = u
        return ca.Function("tau_law", [q, v, u], [tau], ["q", "v", "u"], ["tau"])

    def values(self, times, Q, V) -> np.ndarray:
        """The torques (m × N) applied at ``times`` in states with body coordinates ``Q``, rates ``V`` (m × N)."""
        t = np.asarray(times, float).reshape(-1)
        if self.kind == "constant":
            return self.u_at(t)
        return np.asarray(self.function().map(t.size)(Q, V, self.u_at(t)), float).reshape(self.m, t.size)


def _gains(value, joints, what) -> np.ndarray:
    m = len(joints)
    if isinstance(value, Mapping):
        unknown = sorted(set(value) - set(joints))
        if unknown:
            raise InputError(f"{what} names {', '.join(unknown)}; the body coordinates are {', '.join(joints)}")
        value = [value.get(j, 0.0) for j in joints]
    try:
        g = np.broadcast_to(np.asarray(value, float).reshape(-1), (m,)).copy()
    except (TypeError, ValueError):
        raise InputError(f"{what} must be one gain or {m} (one per body coordinate), got {value!r}") from None
    if not np.all(np.isfinite(g)):
        raise InputError(f"{what} must be finite, got {g.tolist()}")
    return g


def _torque_signal(tau, joints, *, t_end: float, dt: float) -> InputSignal:
    m = len(joints)
    if isinstance(tau, InputSignal):
        sig = tau
        if sig.values.shape[0] != m:
            raise InputError(f"tau signal has {sig.values.shape[0]} components; it must have {m} "
                             "(one per primary coordinate)")
        if set(sig.names) == set(joints) and tuple(sig.names) != tuple(joints):  # named rows: put in order
            order = [sig.names.index(j) for j in joints]
            sig = InputSignal(sig.time, sig.values[order], tuple(joints), sig.interpolation, sig.source)
    elif isinstance(tau, (str, Path, Trajectory)):
        sig = read_signal(tau, joints)
    else:  # a callable: sampled every dt/2 (RK4's stage times land on samples)
        sig = InputSignal.from_callable(tau, t_end=t_end, spacing=dt / 2, size=m, names=joints)
    sig._check_span(np.array([0.0, t_end]))
    return sig


def check_input(tau, joints: Sequence[str], *, t_end: float, dt: float) -> InputLaw:
    """``tau`` as an :class:`InputLaw` for a run over ``[0, t_end]`` (``dt``: the run's step or output interval).

    ``tau`` is None (zeros), ``m`` numbers (held), an :class:`InputSignal`, a
    callable ``tau(t) -> m numbers`` (sampled every ``dt / 2`` and interpolated
    by a cubic spline), a result file or run folder path or
    :class:`~equipoise.results.Trajectory` with ``tau_<joint>`` columns, or a
    :class:`PDController`.  ``joints`` names the body coordinates.
    """
    m = len(joints)
    if isinstance(tau, PDController):
        ff = (None if tau.feedforward is None else
              _torque_signal(tau.feedforward, joints, t_end=t_end, dt=dt) if not is_constant(tau.feedforward)
              else check_tau(tau.feedforward, m))
        ref = read_reference(tau.reference, joints)
        ref._check_span(np.array([0.0, t_end]))
        if ff is None or isinstance(ff, np.ndarray):
            c = np.zeros(m) if ff is None else ff
            ff_sig = InputSignal(np.array([0.0, t_end]), np.tile(c[:, None], (1, 2)), tuple(joints), "linear",
                                 {"kind": "constant", "value": c.tolist()})
        else:
            ff_sig = ff
        kp, kd = _gains(tau.kp, joints, "kp"), _gains(tau.kd, joints, "kd")
        rec = {"kind": "pd", "kp": dict(zip(joints, kp.tolist())), "kd": dict(zip(joints, kd.tolist())),
               "reference": ref.record(), "feedforward": ff_sig.record()}
        return InputLaw("pd", m, None, (ff_sig, ref), (kp, kd), rec)
    if is_constant(tau):
        c = check_tau(tau, m)
        return InputLaw("constant", m, c, record={"kind": "constant", "value": c.tolist()})
    sig = _torque_signal(tau, joints, t_end=t_end, dt=dt)
    return InputLaw("signal", m, None, (sig,), record=sig.record())


def is_constant(tau) -> bool:
    """Whether ``tau`` is a constant input (None or numbers), not a signal, callable, file or controller."""
    return tau is None or not (callable(tau) or isinstance(tau, (InputSignal, PDController, str, Path, Trajectory)))
