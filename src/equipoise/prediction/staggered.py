"""The staggered scheme (thesis Fig. 4-1): a fixed equipment history, re-simulation, update.

The body's NLP sees the equipment only through an exchanged history ``Z`` at
the samples (NLP parameters):

* ``exchange="wrench"`` (the thesis): ``Z`` is the wrench on the body; the
  NLP loads the body with it as a prescribed force;
* ``exchange="state"``: ``Z`` is the equipment's state ``[q_e; v_e]``; the
  NLP computes the wrench from it *and the body's own accelerations* at each
  sample, so the equipment's instantaneous inertial reaction (its
  feedthrough ``∂W/∂a``, the "added mass") is implicit in the body's solve
  and only the equipment's dynamic response is lagged.

Iteration ``k``, from ``Z_0`` = zero wrench / the equipment held at its
initial state (``initial_wrench="zero"``, as the thesis starts, "assuming
zero force"), or the equipment re-simulated on the initial guess's motion
(``"guess"``):

1. solve the body's NLP with ``Z_k`` (warm-started from iteration ``k − 1``);
2. re-simulate every item of equipment on the predicted body kinematics from
   its initial state (:class:`EquipmentResimulation`: one ``mapaccum`` call,
   RK4 with ``substeps`` steps per sample interval, the body's kinematics at
   the stage times from the transcription's interpolant);
3. ``Z̃_k`` is the re-simulated history at the samples and
   ``r_k = Z̃_k − Z_k`` the residual; stop when
   ``max|r_k| ≤ tol · max(1, max|Z̃_k|)``;
4. ``Z_k+1 = Z_k + ω_k r_k`` with ``ω = 1`` (none), ``ω`` (fixed) or
   Aitken's ``ω_k = −ω_k−1 r_k−1ᵀ (r_k − r_k−1) / |r_k − r_k−1|²``.

A residual beyond ``divergence_factor · max|r_1|``, one that has grown at
each of the last ``growth_window`` iterations, or an inner solve that fails
after the first iteration, raises
:class:`~equipoise.prediction.result.CouplingDivergedError`; running out of
iterations, or a residual that stays within 0.1 % for ``growth_window``
iterations, raises :class:`~equipoise.prediction.result.CouplingStalledError`.
Both carry the residual history.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import Callable

import casadi as ca
import numpy as np

from equipoise.system.assembly import System
from equipoise.dynamics import kernel as K
from equipoise.dynamics.records import KIN_SIZE
from equipoise.system.subsystems import EquipmentSubsystem
from equipoise.prediction.coupling import Staggered
from equipoise.prediction.result import CouplingDivergedError, CouplingStalledError, SolverFailedError
from equipoise.prediction.transcription import Interpolant, hermite


@dataclass(frozen=True, eq=False)
class Resimulated:
    """The equipment re-simulated on a step grid ``t`` (states, accelerations, wrenches)."""

    t: np.ndarray
    X: np.ndarray       # [q_e; v_e] of every item, stacked per item (Σ nx_e × len(t))
    A: np.ndarray       # a_e of every item (Σ nq_e × len(t))
    W: np.ndarray       # wrenches on the body (6E × len(t))
    slices: tuple       # per item: (q rows, v rows) in X, a rows in A

    def states_at(self, times) -> np.ndarray:
        """Every item's ``[q_e; v_e]`` (stacked as in ``X``) at ``times``."""
        q, v, _, _ = self.at(times)
        rows, oq = [], 0
        for sq, _, _ in self.slices:
            nq = sq.stop - sq.start
            rows += [q[oq:oq + nq], v[oq:oq + nq]]
            oq += nq
        return np.vstack(rows) if rows else np.zeros((0, np.size(times)))

    def at(self, times) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``(q_e, v_e, a_e, W)`` at ``times``: exact on the step grid, cubic Hermite between."""
        times = np.asarray(times, float)
        idx = np.rint(times / (self.t[1] - self.t[0])).astype(int)
        on = np.allclose(self.t[np.clip(idx, 0, self.t.size - 1)], times, rtol=0, atol=1e-12 * max(1, self.t[-1]))
        qs, vs = zip(*[(self.X[sq], self.X[sv]) for sq, sv, _ in self.slices]) if self.slices else ((), ())
        Q, V = (np.vstack(qs), np.vstack(vs)) if qs else (np.zeros((0, self.t.size)),) * 2
        if on:
            return Q[:, idx], V[:, idx], self.A[:, idx], self.W[:, idx]
        q, _ = hermite(self.t, Q, V, times)
        v, a = hermite(self.t, V, self.A, times)
        W = np.array([np.interp(times, self.t, w) for w in self.W]).reshape(self.W.shape[0], -1)
        return q, v, a, W


class EquipmentResimulation:
    """Every item of ``system`` driven by prescribed body kinematics, in CasADi calls only."""

    def __init__(self, system: System, substeps: int):
        self.system, self.substeps = system, int(substeps)
        self.items = [EquipmentSubsystem.of(system, e.name) for e in system.equipment]

    @cached_property
    def _functions(self):
        prim = self.system.primary
        n = prim.nq
        q, v, a = (ca.SX.sym(s, n) for s in "qva")
        fk = K.forward_kinematics(prim, q, v, a)  # one pass serves every site
        sites = [e.site for e in self.system.equipment]
        kin = ca.vertcat(*[k.to_vector() for k in K.sites_kinematics(prim, fk, sites)])
        kinf = ca.Function("site_kin", [q, v, a], [kin])
        nx = sum(it.nx for it in self.items)
        x, Kv, h = ca.SX.sym("x", nx), ca.SX.sym("K", KIN_SIZE * len(self.items)), ca.SX.sym("h")

        def rhs(x, Kv):
            parts, o = [], 0
            for k, it in enumerate(self.items):
                parts.append(it.ode(x[o:o + it.nx], Kv[KIN_SIZE * k:KIN_SIZE * (k + 1)]))
                o += it.nx
            return ca.vertcat(*parts)

        K0, Kh, K1 = (ca.SX.sym(s, Kv.numel()) for s in ("K0", "Kh", "K1"))
        k1 = rhs(x, K0)
        k2 = rhs(x + h / 2 * k1, Kh)
        k3 = rhs(x + h / 2 * k2, Kh)
        k4 = rhs(x + h * k3, K1)
        step = ca.Function("rk4", [x, K0, Kh, K1, h], [x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)])
        outs, o = [], 0
        for k, it in enumerate(self.items):
            Kk = Kv[KIN_SIZE * k:KIN_SIZE * (k + 1)]
            xk = x[o:o + it.nx]
            outs.append((it.ode(xk, Kk)[it.equipment.nq:], it.wrench(xk, Kk)))
            o += it.nx
        acc = ca.vertcat(*[a_ for a_, _ in outs]) if outs else ca.SX(0, 1)
        wr = ca.vertcat(*[w_ for _, w_ in outs]) if outs else ca.SX(0, 1)
        out = ca.Function("eq_out", [x, Kv], [acc, wr])
        return kinf, step, out

    def run(self, body: Interpolant, sample_times: np.ndarray, x0: dict[str, np.ndarray]) -> Resimulated:
        """Re-simulate from ``x0`` (per item) on the body motion ``body`` over the sample grid."""
        kinf, step, out = self._functions
        n_steps = (sample_times.size - 1) * self.substeps
        T = float(sample_times[-1])
        t_fine = np.linspace(0.0, T, 2 * n_steps + 1)
        q, v, a, _ = body.at(t_fine)
        m = self.system.primary.nq
        Kall = np.asarray(kinf.map(t_fine.size)(q[:m], v[:m], a[:m]), float)
        x_init = np.concatenate([x0[it.equipment.name] for it in self.items])
        dt = T / n_steps
        X = np.asarray(step.mapaccum("resim", n_steps)(x_init, Kall[:, 0:-1:2], Kall[:, 1::2], Kall[:, 2::2], dt))
        X = np.column_stack([x_init, X])
        if not np.all(np.isfinite(X)):
            raise FloatingPointError("equipment re-simulation produced non-finite states")
        Kn = Kall[:, 0::2]
        A, W = (np.asarray(z, float) for z in out.map(n_steps + 1)(X, Kn))
        slices, o, oa = [], 0, 0
        for it in self.items:
            nq = it.equipment.nq
            slices.append((slice(o, o + nq), slice(o + nq, o + 2 * nq), slice(oa, oa + nq)))
            o, oa = o + 2 * nq, oa + nq
        A = A.reshape(-1, n_steps + 1)
        return Resimulated(t_fine[0::2], X, A, W.reshape(-1, n_steps + 1), tuple(slices))


def interface_of(rs: Resimulated, exchange: str, substeps: int) -> np.ndarray:
    """The exchanged history at the samples: wrenches (6E × S) or equipment states (Σ nx_e × S)."""
    return (rs.W if exchange == "wrench" else rs.X)[:, ::substeps]


@dataclass
class StaggeredOutcome:
    solution: object            # the last inner solution (solve.RawSolution)
    resim: Resimulated
    Z: np.ndarray               # the exchanged history the last NLP used (wrenches or states × S)
    residuals: list[float]
    omegas: list[float]
    nlp_iterations: int


def _check(coupling: Staggered, residuals: list[float], k: int, omegas) -> None:
    """Raise when the residual history shows divergence or a stall."""
    res, n = residuals[-1], coupling.growth_window
    last = residuals[-(n + 1):]
    growing = len(last) == n + 1 and all(b > a for a, b in zip(last[:-1], last[1:])) and last[-1] > 1.01 * last[0]
    if not np.isfinite(res) or res > coupling.divergence_factor * residuals[0] or growing:
        why = f"growing for {n} iterations" if growing else f"first {residuals[0]:.3e}"
        raise CouplingDivergedError(f"staggered coupling diverged: residual {res:.3e} after {k} iterations ({why})",
                                    residuals=residuals, omegas=omegas)
    last = residuals[-n:]
    if len(last) == n and max(last) - min(last) <= 1e-3 * max(last):
        raise CouplingStalledError(f"staggered coupling stalled: the residual stayed at {res:.3e} "
                                   f"(within 0.1 %) for {n} iterations", residuals=residuals, omegas=omegas)


def run_staggered(coupling: Staggered, solve_inner: Callable, unpack: Callable, sample_times: np.ndarray,
                  resim: EquipmentResimulation, x0: dict[str, np.ndarray], w0: np.ndarray, *,
                  on_iteration: Callable | None = None) -> StaggeredOutcome:
    """The iteration of the module docstring.

    ``solve_inner(w0, Z, warm) -> RawSolution`` solves the body's NLP for an
    exchanged history ``Z``; ``unpack(w) -> Interpolant`` gives its motion.
    """
    S, sub, ex = sample_times.size, resim.substeps, coupling.exchange
    if coupling.initial_wrench == "guess":
        Z = interface_of(resim.run(unpack(w0), sample_times, x0), ex, sub)
    elif ex == "wrench":
        Z = np.zeros((6 * len(resim.items), S))
    else:  # the equipment held at its initial state
        Z = np.tile(np.concatenate([x0[it.equipment.name] for it in resim.items])[:, None], (1, S))
    residuals, omegas = [], []
    omega, r_prev = coupling.omega if coupling.relaxation != "none" else 1.0, None
    iters, warm = 0, None
    for k in range(1, coupling.max_iterations + 1):
        try:
            sol = solve_inner(w0, Z, warm)
        except SolverFailedError as exc:
            if k == 1:
                raise
            raise CouplingDivergedError(f"staggered coupling: the body's NLP failed at iteration {k} "
                                        f"('{exc.return_status}') as the iterates ran away",
                                        residuals=residuals, omegas=omegas) from exc
        iters += sol.iterations
        try:
            rs = resim.run(unpack(sol.w), sample_times, x0)
        except FloatingPointError as exc:
            raise CouplingDivergedError(f"staggered coupling: {exc} at iteration {k}",
                                        residuals=residuals, omegas=omegas) from exc
        Z_new = interface_of(rs, ex, sub)
        r = Z_new - Z
        res = float(np.max(np.abs(r))) if r.size else 0.0
        residuals.append(res)
        if on_iteration is not None:
            on_iteration(k, res, omega, sol)
        if res <= coupling.tol * max(1.0, float(np.max(np.abs(Z_new))) if Z_new.size else 1.0):
            omegas.append(omega)
            return StaggeredOutcome(sol, rs, Z, residuals, omegas, iters)
        _check(coupling, residuals, k, omegas)
        if coupling.relaxation == "aitken" and r_prev is not None:
            dr = (r - r_prev).reshape(-1)
            if not float(dr @ dr) > 0.0:
                raise CouplingStalledError(f"staggered coupling stalled: the residual stopped changing at "
                                           f"iteration {k}", residuals=residuals, omegas=omegas)
            omega = -omega * float(r_prev.reshape(-1) @ dr) / float(dr @ dr)
        omegas.append(omega)
        Z = Z + omega * r
        r_prev = r
        w0, warm = sol.w, sol
    raise CouplingStalledError(f"staggered coupling did not converge in {coupling.max_iterations} iterations "
                               f"(residual {residuals[-1]:.3e}, tolerance {coupling.tol:g})", residuals=residuals, omegas=omegas)
