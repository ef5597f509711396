"""Actuator inputs that vary in time: a sampled signal, and a PD controller tracking a reference.

:class:`InputSignal` holds samples of a signal ``u(t)`` (one row per named
component) and interpolates between them, piecewise linearly or by a cubic
spline (not-a-knot); it is built from arrays, a Python callable (sampled on a
fine grid) or a result file (:func:`read_signal`: ``trajectory.csv``, ``.sto``,
``.mot`` or a run folder, e.g. a prediction's).  A run never calls Python per
step: the modes evaluate the interpolant on their own grids beforehand and pass
the values into the compiled loop (:mod:`equipoise.system.inputs`).

:class:`PDController` is a torque law of the state,
``tau = tau_ff(t) + Kp (q_ref(t) − q) + Kd (v_ref(t) − v)`` per body
coordinate, evaluated inside the ODE.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Callable, Sequence

import casadi as ca
import numpy as np

from equipoise.errors import InputError, ResultFileError
from equipoise.results.trajectory import Trajectory

INTERPOLATIONS = ("cubic", "quadratic", "linear")
RUN_TABLES = ("trajectory.csv", "solution.csv")  # what a run folder's samples are called (simulate, predict)


def _scipy_interpolate():
    """SciPy's interpolate module, imported when a signal is first interpolated (a constant input never is)."""
    from scipy import interpolate

    return interpolate


@dataclass(frozen=True, eq=False)
class InputSignal:
    """Samples ``values`` (k × N) of ``u(t)`` at strictly increasing ``time`` (N ≥ 2), rows named ``names``.

    As a torque, the rows are the body coordinates in order, or named by them
    (then taken by name).

    ``interpolation`` is ``"cubic"`` (a not-a-knot cubic spline, the default:
    smooth signals), ``"quadratic"`` (one parabola through each sample triple
    ``0-1-2, 2-3-4, …``: exactly a Hermite–Simpson prediction's torques, whose
    samples are nodes and midpoints; needs an odd number of samples) or
    ``"linear"`` (exactly a trapezoidal prediction's).  ``source``
    says where the samples came from (recorded in a run's ``summary.json``).
    """

    time: np.ndarray
    values: np.ndarray
    names: tuple[str, ...] = ()
    interpolation: str = "cubic"
    source: dict = field(default_factory=dict)

    def __post_init__(self):
        t = np.asarray(self.time, float).reshape(-1)
        v = np.asarray(self.values, float)
        v = v.reshape(1, -1) if v.ndim == 1 else v
        where = self.source.get("file", "the input signal")
        if t.size < 2 or not np.all(np.isfinite(t)) or np.any(np.diff(t) <= 0):
            raise InputError(f"{where}: the time samples must be at least 2 finite, strictly increasing values")
        if v.ndim != 2 or v.shape[1] != t.size:
            raise InputError(f"{where}: values must be (components × {t.size} samples), got shape {v.shape}")
        if not np.all(np.isfinite(v)):
            r, c = np.argwhere(~np.isfinite(v))[0]
            raise InputError(f"{where}: sample {c} (t = {t[c]:g} s) of component {r} is {v[r, c]}: inputs must be finite")
        if self.interpolation not in INTERPOLATIONS:
            raise InputError(f"interpolation must be one of {', '.join(INTERPOLATIONS)}, got {self.interpolation!r}")
        if self.interpolation == "quadratic" and t.size % 2 == 0:
            raise InputError(f"{where}: quadratic interpolation (sample triples) needs an odd number of samples, "
                             f"got {t.size}")
        names = tuple(self.names) or tuple(f"u{i}" for i in range(v.shape[0]))
        if len(names) != v.shape[0]:
            raise InputError(f"{where}: {len(names)} names for {v.shape[0]} components")
        object.__setattr__(self, "time", t)
        object.__setattr__(self, "values", v)
        object.__setattr__(self, "names", names)

    @classmethod
    def from_callable(cls, fn: Callable, *, t_end: float, spacing: float, size: int,
                      names: Sequence[str] = ()) -> "InputSignal":
        """``fn(t) -> array of size`` sampled every ``spacing`` (or finer, to land on ``t_end``) over [0, t_end]."""
        n = max(int(np.ceil(t_end / spacing - 1e-9)), 3)
        t = np.linspace(0.0, t_end, n + 1)
        rows = []
        for tk in t:  # sampling the user's function once, before the run
            try:
                val = np.asarray(fn(float(tk)), float).reshape(-1)
            except (TypeError, ValueError) as exc:
                raise InputError(f"tau(t) at t = {tk:g} s did not return {size} numbers: {exc}") from None
            if val.size != size:
                raise InputError(f"tau(t) returned {val.size} numbers at t = {tk:g} s; it must return {size}")
            rows.append(val)
        name = getattr(fn, "__qualname__", type(fn).__name__)
        return cls(t, np.array(rows).T, tuple(names), "cubic",
                   {"kind": "callable", "callable": name, "samples": int(t.size), "spacing_s": float(t[1] - t[0])})

    @property
    def span(self) -> tuple[float, float]:
        return float(self.time[0]), float(self.time[-1])

    @property
    def degree(self) -> int:
        """The interpolant's polynomial degree: 3 (cubic, with 4 samples or more), 2 (quadratic) or 1."""
        if self.interpolation == "quadratic":
            return 2
        return 3 if self.interpolation == "cubic" and self.time.size >= 4 else 1

    @cached_property
    def _spline(self):
        if self.degree != 2:
            return _scipy_interpolate().make_interp_spline(self.time, self.values.T, k=self.degree)
        return _scipy_interpolate().PPoly(self._parabolas, self.time[::2])

    @cached_property
    def _parabolas(self) -> np.ndarray:
        """Coefficients (3 × pieces × k, highest power first, in ``t − t_2i``) of the parabola on each triple."""
        t, v = self.time, self.values.T
        a, b, c = t[0:-1:2], t[1::2], t[2::2]
        ya, yb, yc = v[0:-1:2], v[1::2], v[2::2]
        hb, hc = (b - a)[:, None], (c - a)[:, None]
        # y = ya + p s + q s², s = t − a, through (hb, yb) and (hc, yc)
        q = ((yc - ya) / hc - (yb - ya) / hb) / (hc - hb)
        p = (yb - ya) / hb - q * hb
        return np.stack([q, p, ya])

    def symbolic(self, t):
        """The same interpolant as a CasADi expression of the time ``t`` (MX, for an ODE in ``t``).

        CasADi's not-a-knot ``bspline`` interpolant is the spline :meth:`at` evaluates
        (they agree to round-off); ``linear`` for degree 1; for the parabolas, the
        piece is found by ``low`` and its coefficients looked up at that index.
        """
        if self.degree != 2:
            plugin = "bspline" if self.degree == 3 else "linear"
            f = ca.interpolant("u_of_t", plugin, [self.time.tolist()], self.values.T.ravel().tolist())
            return f(t)
        x = self.time[::2]
        n = x.size - 1
        i = ca.fmin(ca.fmax(ca.low(ca.MX(ca.DM(x)), t), 0), n - 1)
        grid = [np.arange(n, dtype=float).tolist()] if n > 1 else [[0.0, 1.0]]
        C = self._parabolas.transpose(1, 0, 2).reshape(n, -1)  # per piece: q (k), p (k), ya (k)
        table = np.vstack([C, C[-1:]]) if n == 1 else C
        base = np.r_[x[:-1], x[-2:-1]] if n == 1 else x[:-1]
        coef = ca.interpolant("pieces", "linear", grid, table.ravel().tolist())(i)
        s = t - ca.interpolant("starts", "linear", grid, base.tolist())(i)
        k = self.values.shape[0]
        return coef[:k] * s ** 2 + coef[k:2 * k] * s + coef[2 * k:]

    def _check_span(self, t: np.ndarray) -> None:
        lo, hi = self.span
        tol = 1e-9 * max(1.0, abs(hi))
        if t.size and (t.min() < lo - tol or t.max() > hi + tol):
            raise InputError(f"{self.source.get('file', 'the input signal')} covers [{lo:g}, {hi:g}] s; "
                             f"the run needs [{t.min():g}, {t.max():g}] s")

    def at(self, times) -> np.ndarray:
        """The interpolated signal at ``times`` (k × len(times)); outside the samples' span an :class:`InputError`."""
        t = np.asarray(times, float).reshape(-1)
        self._check_span(t)
        lo, hi = self.span
        return np.asarray(self._spline(np.clip(t, lo, hi)), float).reshape(t.size, -1).T

    def record(self) -> dict:
        """What ``summary.json`` says about this input."""
        return {"kind": "signal", "interpolation": self.interpolation, "components": list(self.names),
                "samples": int(self.time.size), "span_s": list(self.span), **self.source}


@dataclass(frozen=True, eq=False)
class PDController:
    """``tau = feedforward(t) + kp (q_ref(t) − q) + kd (v_ref(t) − v)``, per body coordinate, inside the ODE.

    ``reference`` is the motion to track: a :class:`~equipoise.results.Trajectory`
    or a result file or run folder holding a column per body coordinate (and
    ``<coordinate>_dot``; without it ``v_ref`` is the spline's derivative).
    ``kp`` (N·m/rad or N/m) and ``kd`` (N·m·s/rad or N·s/m) are one gain for
    every coordinate, a gain per coordinate, or a mapping coordinate → gain (the
    others 0).  ``feedforward`` is anything ``tau=`` accepts except a
    controller (None: no feedforward).  Checked when a mode runs
    (:func:`equipoise.system.inputs.check_input`).
    """

    reference: object
    kp: object
    kd: object = 0.0
    feedforward: object = None


def _table(path: Path) -> Trajectory:
    """A result file or a run folder (its ``trajectory.csv``, or a prediction's ``solution.csv``) as a Trajectory."""
    if path.is_dir():
        path = next((path / n for n in RUN_TABLES if (path / n).is_file()), path / RUN_TABLES[0])
    if not path.exists():
        raise ResultFileError(f"{path}: no such file")
    try:
        return Trajectory.load(path)
    except (KeyError, ValueError) as exc:
        if isinstance(exc, InputError):
            raise
        raise ResultFileError(f"{path}: {exc}") from None


def _source_of(source) -> tuple[Trajectory, str, str | None]:
    """``(table, where it came from, the prediction's transcription if it was one)``."""
    if isinstance(source, Trajectory):
        return source, str(source.meta.get("source", "the reference trajectory")), source.meta.get("transcription")
    path = Path(source)
    tab = _table(path)
    transcription = tab.meta.get("transcription")
    summary = path / "summary.json" if path.is_dir() else path.with_name("summary.json")
    if transcription is None and summary.is_file():
        try:
            data = json.loads(summary.read_text(encoding="utf-8"))
        except (OSError, ValueError):
            data = {}
        transcription = data.get("transcription") if isinstance(data, dict) else None
    where = next((path / n for n in RUN_TABLES if (path / n).is_file()), path) if path.is_dir() else path
    return tab, str(where), transcription


# a prediction's torques between its samples, exactly: Hermite–Simpson's are quadratic through
# node, midpoint, node; trapezoidal's linear
_TRANSCRIPTION_INTERPOLATION = {"hermite-simpson": "quadratic", "trapezoidal": "linear"}


def read_signal(source, joints: Sequence[str], *, interpolation: str | None = None) -> InputSignal:
    """Torques per body coordinate from a file, run folder or :class:`Trajectory`.

    Columns ``tau_<joint>`` (as prediction writes them) or, in a file that is
    not a motion (no ``<joint>_dot`` columns), the joint names themselves.
    ``interpolation`` defaults to the prediction's own when the source is one
    (its ``meta`` or the folder's ``summary.json`` names the transcription:
    Hermite–Simpson quadratic, trapezoidal linear), else cubic.
    """
    tab, where, transcription = _source_of(source)
    if interpolation is None:
        interpolation = _TRANSCRIPTION_INTERPOLATION.get(str(transcription), "cubic")
        if interpolation == "quadratic" and tab.time.size % 2 == 0:
            interpolation = "cubic"  # not a node-midpoint grid
    cols = []
    for j in joints:
        if f"tau_{j}" in tab:
            cols.append(tab[f"tau_{j}"])
        elif j in tab and f"{j}_dot" not in tab:
            cols.append(tab[j])
        else:
            raise InputError(f"{where}: no torque column for '{j}' (expected 'tau_{j}'); columns are "
                             f"{', '.join(tab.names)}")
    src = {"kind": "file", "file": where, **({"transcription": transcription} if transcription else {})}
    return InputSignal(tab.time, np.vstack(cols), tuple(joints), interpolation, src)


def read_reference(source, coordinates: Sequence[str]) -> InputSignal:
    """The motion ``[q_ref; v_ref]`` (2m rows) of the body coordinates from a file, folder or Trajectory."""
    if isinstance(source, InputSignal):
        if source.values.shape[0] != 2 * len(coordinates):
            raise InputError(f"a PD reference signal has rows [q_ref; v_ref] ({2 * len(coordinates)}), "
                             f"got {source.values.shape[0]}")
        return source
    tab, where, _ = _source_of(source)
    missing = [c for c in coordinates if c not in tab]
    if missing:
        raise InputError(f"{where}: the reference has no column for {', '.join(missing)}; columns are "
                         f"{', '.join(tab.names)}")
    Q = np.vstack([tab[c] for c in coordinates])
    derived = [c for c in coordinates if f"{c}_dot" not in tab]
    if derived:
        spline = _scipy_interpolate().make_interp_spline(tab.time, Q.T, k=min(3, tab.time.size - 1))
        dQ = np.asarray(spline.derivative()(tab.time)).T
    V = np.vstack([tab[f"{c}_dot"] if f"{c}_dot" in tab else dQ[i] for i, c in enumerate(coordinates)])
    src = {"kind": "file", "file": where}
    if derived:
        src["velocity_from_spline_derivative"] = derived
    return InputSignal(tab.time, np.vstack([Q, V]), (*coordinates, *(f"{c}_dot" for c in coordinates)), "cubic", src)
