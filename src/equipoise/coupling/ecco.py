"""Energy-conserving co-simulation (ECCO): the macro step sized by the energy residual of the couplings.

Sadjina et al. (2017), "Energy conservation and power bonds in co-simulations:
non-iterative adaptive step size control and error estimation".  Each coupling
is a power bond: the body feels the wrench ``W`` at a site moving with the
twist ``V = [v_WS; w_WS]``, so the power it receives is ``W·V`` and the item's
is ``−W·V``.  Each side integrates that power *as it sees it* over the macro
step (the body: its input ``W(σ)`` against its own site twist; an item: its
own wrench against its input twist ``V(σ)``; see ``power=True`` in
:mod:`.interface`), and the sum of the two views is the step's **energy
residual** ``δE`` (J): the energy the coupling created or destroyed.  It is
zero for an exact exchange and for a rigid or decoupled interface.

The error of step ``n`` is ``ε_n = |δE_n| / (atol + rtol·S_n)``.  The paper's scale
(``scale="step"``) is ``S_n = max(|ΔE_p|, |ΔE_e|)``, the energy each side saw pass through its
bond over the step; it vanishes where the bond's power passes through zero, so the step collapses
at every turning point while ``δE`` does not.  The default (``scale="peak"``) is
``S_n = max(|ΔE_p|, |ΔE_e|, P_peak·H_n)``, ``P_peak`` the largest bond power seen so far: the
residual relative to the bond's power scale (measured: 7 % and 25 % fewer macro steps than
``"step"`` for the same accuracy on the thesis's arm and on the two-mass oscillator).  The next step
follows the paper's PI controller, non-iterative (a step is never redone)::

    H_{n+1} = H_n · clip(safety · ε_n^(−k_i) · (ε_{n−1}/ε_n)^(k_p), min_factor, max_factor),

clipped to ``[dt_min, dt_max]`` and shortened to land on ``t_end``.

The whole run stays one generated C loop: the controller is part of the
compiled step, whose state carries the packed ``z`` with the time, the last
and the next step, and the last error.  Schemes whose input polynomials run
through past records (degree p > 0) assume equally spaced nodes; before each
step whose size changes, the history is re-sampled at the new spacing by the
same degree-p polynomial (as variable-step multistep methods rescale theirs),
which keeps the scheme's order.  The run is reported at its communication
points (the macro steps); :meth:`ECCO.output_dt` re-samples it onto a fixed
grid by cubic Hermite interpolation of the states (positions with their
velocities, velocities with their accelerations) and linear interpolation of
the exchanged wrenches and accelerations.
"""

from __future__ import annotations

import math
import time as _time
from dataclasses import dataclass

import casadi as ca
import numpy as np

from equipoise.codegen.fastrun import make_run
from equipoise.coupling.interface import Partition, lagrange_weights
from equipoise.coupling.schemes import CouplingScheme
from equipoise.errors import InputError, RunError
from equipoise.integrate.steppers import NonFiniteStateError

# extended loop state after the packed z: [r, max|W|, t, H_used, H_next, eps, dE, dE_p]
_EXTRA = ("interface_residual", "max_wrench", "t", "H", "H_next", "eps", "dE", "dE_p", "P_peak")
_EPS_FLOOR = 1e-10  # an exactly conserving step (rigid, decoupled) grows by max_factor, never divides by zero


@dataclass(frozen=True)
class ECCO:
    """Energy-residual step control of the macro step (see the module docstring); keyword options.

    ``rtol``/``atol`` (J): the energy residual each step aims at, relative to the bond's energy scale
    (``scale``); ``dt_min``/``dt_max`` (s): the step's bounds (default: the initial
    ``dt`` / 100 and × 100); ``safety``, ``k_i``, ``k_p``: the PI controller; ``min_factor``,
    ``max_factor``: the most a step may shrink or grow; ``max_steps``: a run taking more raises;
    ``output_dt`` (s): re-sample the trajectory onto this fixed grid (default: report at the macro steps);
    ``scale``: what ``rtol`` is relative to, ``"peak"`` (the bond's peak power × H) or ``"step"`` (the
    energy through the bond over the step, the paper's).
    """

    rtol: float = 1e-3
    atol: float = 1e-9
    dt_min: float | None = None
    dt_max: float | None = None
    safety: float = 0.9
    k_i: float = 0.15
    k_p: float = 0.2
    min_factor: float = 0.2
    max_factor: float = 2.0
    max_steps: int = 1_000_000
    output_dt: float | None = None
    scale: str = "peak"

    def __post_init__(self):
        for name in ("rtol", "atol"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v >= 0):
                raise InputError(f"ECCO: {name} must be finite and >= 0, got {v}")
        if self.rtol == 0 and self.atol == 0:
            raise InputError("ECCO: rtol and atol cannot both be 0")
        for name in ("dt_min", "dt_max", "output_dt"):
            v = getattr(self, name)
            if v is not None and not (np.isfinite(v) and v > 0):
                raise InputError(f"ECCO: {name} must be finite and > 0, got {v}")
        if not 0 < self.safety <= 1:
            raise InputError(f"ECCO: safety must be in (0, 1], got {self.safety}")
        if not 0 < self.min_factor < 1 < self.max_factor:
            raise InputError("ECCO: need 0 < min_factor < 1 < max_factor")
        if self.k_i <= 0 or self.k_p < 0:
            raise InputError("ECCO: need k_i > 0 and k_p >= 0")
        if self.scale not in ("step", "peak"):
            raise InputError(f"ECCO: scale must be 'step' or 'peak', got {self.scale!r}")
        if int(self.max_steps) < 1:
            raise InputError("ECCO: max_steps must be >= 1")

    def bounds(self, dt: float) -> tuple[float, float]:
        """``(dt_min, dt_max)`` for an initial step ``dt``."""
        lo = dt / 100 if self.dt_min is None else self.dt_min
        hi = dt * 100 if self.dt_max is None else self.dt_max
        if lo > hi:
            raise InputError(f"ECCO: dt_min {lo:g} exceeds dt_max {hi:g}")
        return lo, hi


def resolve_step_control(control) -> ECCO | None:
    """``None`` (fixed steps), ``"ecco"`` (the defaults) or an :class:`ECCO`."""
    if control is None or isinstance(control, ECCO):
        return control
    if isinstance(control, str) and control.strip().lower() == "ecco":
        return ECCO()
    if isinstance(control, str) and control.strip().lower() in ("fixed", "none"):
        return None
    raise InputError(f"step_control must be 'ecco', 'fixed' or an ECCO, got {control!r}")


def _resample(scheme: CouplingScheme, part: Partition, z, ratio):
    """``z`` with its record history re-sampled at spacing ``ratio`` × the old one (degree-p polynomial)."""
    p = scheme.degree
    if p == 0:
        return z
    h0, d, nW, nK = part.n_plant, scheme.depth, part.nW, part.nK
    nodes = tuple(float(-j) for j in range(d))
    Wh = ca.horzcat(*[z[h0 + j * nW:h0 + (j + 1) * nW] for j in range(d)])
    Kh = ca.horzcat(*[z[h0 + d * nW + j * nK:h0 + d * nW + (j + 1) * nK] for j in range(d)])
    Wn, Kn = [Wh[:, 0]], [Kh[:, 0]]
    for j in range(1, d):
        w = lagrange_weights(nodes, -j * ratio)
        Wn.append(ca.mtimes(Wh, w))
        Kn.append(ca.mtimes(Kh, w))
    return ca.vertcat(z[:h0], *Wn, *Kn, z[h0 + d * (nW + nK):])


def _energies(part: Partition, z):
    return z[part.primary_block.stop - 1], sum(z[b.stop - 1] for b in part.item_blocks)


def _controlled_step(scheme: CouplingScheme, part: Partition, control: ECCO):
    """``(y, u = [tau; rtol; atol; dt_min; dt_max], t_end) -> y_next``: one controlled macro step (identity once
    ``t_end`` is reached).  The tolerances and bounds are inputs, so one compiled loop serves them all."""
    f = scheme.macro_step(part)
    nz, ntau = f.size1_in(0), f.size1_in(1)
    y, u, t_end = ca.SX.sym("y", nz + len(_EXTRA)), ca.SX.sym("u", ntau + 4), ca.SX.sym("t_end")
    tau, rtol, atol, dt_min, dt_max = u[:ntau], u[ntau], u[ntau + 1], u[ntau + 2], u[ntau + 3]
    z = y[:nz]
    t, H_prev, H_next, eps_prev, P_peak = y[nz + 2], y[nz + 3], y[nz + 4], y[nz + 5], y[nz + 8]
    rem = t_end - t
    done = rem <= 1e-13 * ca.fmax(ca.fabs(t_end), 1.0)
    # land on t_end without a sliver: the remainder in one step, or in two halves
    H = ca.if_else(rem <= H_next, rem, ca.if_else(rem < 2 * H_next, rem / 2, H_next))
    H = ca.if_else(done, H_prev, H)  # a harmless value on the branch that is not taken
    z1, diag = f(_resample(scheme, part, z, H / H_prev), tau, H)
    (ep0, ee0), (ep1, ee1) = _energies(part, z), _energies(part, z1)
    dEp, dEe = ep1 - ep0, ee1 - ee0
    dE = dEp + dEe
    bond = ca.fmax(ca.fabs(dEp), ca.fabs(dEe))
    P_peak1 = ca.fmax(P_peak, bond / H)
    scale = ca.fmax(bond, P_peak1 * H) if control.scale == "peak" else bond
    eps = ca.fabs(dE) / (atol + rtol * scale)
    e, e_prev = ca.fmax(eps, _EPS_FLOOR), ca.fmax(eps_prev, _EPS_FLOOR)
    factor = control.safety * e ** (-control.k_i) * (e_prev / e) ** control.k_p
    factor = ca.fmin(ca.fmax(factor, control.min_factor), control.max_factor)
    H_new = ca.fmin(ca.fmax(H * factor, dt_min), dt_max)
    y1 = ca.vertcat(z1, diag, t + H, H, H_new, eps, dE, dEp, P_peak1)
    y_next = ca.if_else(done, y, y1)
    return ca.Function(f"{f.name()}_ecco", [y, u, t_end], [y_next], {"cse": True})


def _loop(scheme, part, control, compile):
    gains = (control.safety, control.k_i, control.k_p, control.min_factor, control.max_factor, control.scale)
    return part.cached((scheme.cache_key, "ecco", gains, compile),
                       lambda: make_run(_controlled_step(scheme, part, control), compile=compile))


def run_controlled(scheme: CouplingScheme, part: Partition, control: ECCO, z0, tau3, *, t_end: float, dt: float,
                   block=None, compile: bool | None = None):
    """The adaptive run from packed ``z0``: ``(t, Z, diag, steps dict, compiled, wall s)``.

    ``block``: the scheme's startup block over its first ``degree`` steps at ``dt`` (equal steps), or None.
    Chunks of the compiled loop run until ``t_end``: Python per chunk, never per step.
    """
    dt_min, dt_max = control.bounds(dt)
    nz = z0.size
    wall = _time.perf_counter()
    cols = [np.r_[z0, 0.0, 0.0, 0.0, dt, dt, 1.0, 0.0, 0.0, 0.0][:, None]]
    if block is not None:
        n_b = block.size2_out(0)
        Zb, Db = (np.asarray(a, float) for a in block(z0, np.tile(tau3, n_b), dt))
        ep, ee = _energies(part, np.c_[z0, Zb])
        dEp, dEe = np.diff(ep), np.diff(ee)
        dE = dEp + dEe
        bond = np.maximum(np.abs(dEp), np.abs(dEe))
        P_peak = np.maximum.accumulate(bond / dt)
        eps = np.abs(dE) / (control.atol + control.rtol * (np.maximum(bond, P_peak * dt)
                                                             if control.scale == "peak" else bond))
        tb = dt * np.arange(1, n_b + 1)
        cols.append(np.vstack([Zb, Db, tb, np.full(n_b, dt), np.full(n_b, dt), eps, dE, dEp, P_peak]))
    run = _loop(scheme, part, control, compile)
    u = np.r_[tau3, control.rtol, control.atol, dt_min, dt_max]
    y, taken, n_start = cols[-1][:, -1], 0, cols[-1].shape[1] - 1 if len(cols) > 1 else 0
    while y[nz + 2] < t_end * (1 - 1e-13):
        if taken >= control.max_steps:
            raise RunError(f"ECCO: more than {control.max_steps} macro steps before t = {t_end:g} s "
                           f"(at t = {y[nz + 2]:.6g} s, step {y[nz + 3]:.3g} s); loosen rtol/atol or raise dt_min")
        # undershoot: steps past t_end are identities that still cost a step; the first chunk is short
        # (the step grows from dt), later ones follow the mean step so far
        H_est = max(y[nz + 4], y[nz + 2] / max(taken + n_start, 1), dt_min)
        n = int(min(max(0.8 * (t_end - y[nz + 2]) / H_est + 4, 8), 64 if taken == 0 else 4096,
                    control.max_steps - taken + 1))
        try:
            Y = run(y, u, t_end, n, where=f"{scheme.label} (ECCO)")
        except NonFiniteStateError:  # rerun this chunk in the VM to keep the non-finite column for the diagnosis
            Y = np.asarray(run.step.mapaccum(n)(y, u, t_end), float)
            bad = int(np.argmax(~np.all(np.isfinite(Y), axis=0)))
            cols.append(Y[:, :bad + 1])
            break
        fin = np.flatnonzero(Y[nz + 2] >= t_end * (1 - 1e-13))
        k = int(fin[0]) + 1 if fin.size else n
        cols.append(Y[:, :k])
        taken += k
        y = Y[:, k - 1]
    wall = _time.perf_counter() - wall
    Y = np.hstack(cols)
    t = Y[nz + 2].copy()
    if np.all(np.isfinite(t)):
        t[-1] = t_end if abs(t[-1] - t_end) <= 1e-12 * max(abs(t_end), 1.0) else t[-1]
    steps = {"macro_step": Y[nz + 3] * (np.arange(Y.shape[1]) > 0), "energy_residual": Y[nz + 6],
             "energy_residual_ratio": Y[nz + 5], "bond_energy_primary": Y[nz + 7]}
    steps["energy_residual"][0] = steps["energy_residual_ratio"][0] = 0.0
    return t, Y[:nz], Y[nz:nz + 2, 1:], steps, bool(run.compiled), wall


def hermite(t, X, V, t_out):
    """Cubic Hermite interpolation of ``X`` (rows, columns at ``t``) with derivatives ``V`` at ``t_out``."""
    t_out = np.asarray(t_out, float)
    i = np.clip(np.searchsorted(t, t_out, side="right") - 1, 0, t.size - 2)
    h = t[i + 1] - t[i]
    s = (t_out - t[i]) / h
    h00, h10, h01, h11 = 2 * s**3 - 3 * s**2 + 1, s**3 - 2 * s**2 + s, -2 * s**3 + 3 * s**2, s**3 - s**2
    return h00 * X[:, i] + h10 * h * V[:, i] + h01 * X[:, i + 1] + h11 * h * V[:, i + 1]


def output_grid(t_end: float, output_dt: float) -> np.ndarray:
    n = max(int(math.ceil(t_end / output_dt - 1e-9)), 1)
    return np.minimum(np.arange(n + 1) * output_dt, t_end)
