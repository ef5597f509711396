"""Direct collocation with states, accelerations and torques: trapezoidal and Hermite–Simpson.

The dynamics are imposed in implicit (inverse-dynamics) form, as OpenSim
Moco's implicit mode does: the accelerations ``a`` are decision variables,
the kinematic defects are then *linear* in ``w``, and the pointwise
constraint is ``ID(q, v, a) = [tau; 0]`` (see :mod:`.coupling`).  This is the
same discretization as the explicit one (``a = FD(q, v, tau)``), written
without a mass-matrix inverse.

Grid: ``N`` intervals of ``h = T / N``, nodes ``t_k = k h``.

Hermite–Simpson (compressed, midpoint states interpolated)
-----------------------------------------------------------
``w = [z_0, ..., z_N, m_0, ..., m_{N-1}]`` with the node blocks
``z_k = [q_k (nc), v_k (nc), a_k (nc), tau_k (nt)]`` and the midpoint blocks
``m_k = [a_k+½ (nc), tau_k+½ (nt)]``.  Samples (``S = 2N + 1``, in time
order) are the nodes and the midpoints, whose coordinates and rates are the
cubic Hermite midpoints ``q_k+½ = (q_k + q_k+1)/2 + h (v_k − v_k+1)/8`` (and
likewise ``v`` from ``a``).  Defects per interval, ``2 nc`` rows::

    q_k+1 − q_k − h/6 (v_k + 4 v_k+½ + v_k+1) = 0
    v_k+1 − v_k − h/6 (a_k + 4 a_k+½ + a_k+1) = 0

Objective quadrature: Simpson.  Between samples, ``q`` and ``v`` are the
cubic Hermite interpolants, ``a`` and ``tau`` quadratic.

Trapezoidal
-----------
``w = [z_0, ..., z_N]`` with the same node blocks; samples are the nodes
(``S = N + 1``); defects ``q_k+1 − q_k − h/2 (v_k + v_k+1)``,
``v_k+1 − v_k − h/2 (a_k + a_k+1)``; trapezoidal quadrature; ``q`` and ``v``
are quadratic between nodes, ``a`` and ``tau`` linear.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sps

from equipoise.integrate.budget import check_memory
from equipoise.prediction.transcription import (Grid, GuessFunction, Interpolant, Sizes, Transcription, Triplets, hermite,
                            hermite_coefficients, simpson_weights)


def check_grid_memory(intervals: int, sizes: Sizes, name: str) -> None:
    """Refuse a grid whose NLP cannot fit in memory (a lower bound: IPOPT's vectors alone).

    Per interval: values, rates, accelerations of every coordinate and the
    torques at a node and a midpoint; IPOPT keeps some 50 vectors of that
    length (iterates, multipliers, bounds, steps) before any Jacobian.
    """
    per_interval = 2 * (3 * sizes.nc + sizes.n_torques)
    check_memory(8.0 * 50 * per_interval * intervals, f"a {name} grid of {intervals:,} intervals",
                 hint="use fewer intervals")


def _positive_int(n, what: str) -> int:
    if int(n) != n or n < 1:
        raise ValueError(f"{what} must be a positive integer, got {n}")
    return int(n)


def _lagrange3(f0, fc, f1, s):
    """Quadratic through ``(0, f0), (½, fc), (1, f1)`` at ``s`` (arrays broadcast)."""
    return f0 * (2 * s - 1) * (s - 1) + fc * 4 * s * (1 - s) + f1 * s * (2 * s - 1)


class _NodeGrid(Grid):
    """Shared parts of the node-based collocation grids."""

    def __init__(self, horizon: float, sizes: Sizes, N: int):
        self.horizon, self.sizes, self.N = float(horizon), sizes, N
        self.h = self.horizon / N
        self.t_nodes = self.h * np.arange(N + 1)
        self.nz = 3 * sizes.nc + sizes.n_torques

    def iz(self, k: int, j: int) -> int:
        return k * self.nz + j

    def _locate(self, t: float) -> tuple[int, float]:
        t = self._check_time(t)
        k = min(int(np.floor(t / self.h + 1e-9)), self.N - 1)
        s = (t - self.t_nodes[k]) / self.h
        if abs(s) < 1e-9:
            s = 0.0
        elif abs(s - 1) < 1e-9:
            s = 1.0
        return k, s

    def _node_bounds(self, q_lo, q_hi, tau_lo, tau_hi):
        nc, nt = self.sizes.nc, self.sizes.n_torques
        lo, hi = np.full(self.nw, -np.inf), np.full(self.nw, np.inf)
        for k in range(self.N + 1):
            lo[self.iz(k, 0):self.iz(k, nc)], hi[self.iz(k, 0):self.iz(k, nc)] = q_lo, q_hi
            if nt:
                lo[self.iz(k, 3 * nc):self.iz(k, 3 * nc + nt)] = tau_lo
                hi[self.iz(k, 3 * nc):self.iz(k, 3 * nc + nt)] = tau_hi
        return lo, hi

    def value_row(self, i: int, order: int, t: float) -> sps.csr_matrix:
        """The row that reads coordinate ``i``'s derivative of ``order`` at time ``t`` from ``w``."""
        nc = self.sizes.nc
        k, s = self._locate(t)
        R = Triplets()
        if s in (0.0, 1.0):  # on a node: its own value
            R.add(0, self.iz(k + int(s), order * nc + i), 1.0)
        else:  # between nodes: the transcription's own interpolant of that value and its slope
            self._interior_row(R, k, s, order * nc + i, (order + 1) * nc + i)
        return R.matrix((1, self.nw))

    def _node_values(self, w):
        nc, nt = self.sizes.nc, self.sizes.n_torques
        Z = np.asarray(w, float)[: self.nz * (self.N + 1)].reshape(self.N + 1, self.nz).T
        return Z[:nc], Z[nc:2 * nc], Z[2 * nc:3 * nc], Z[3 * nc:3 * nc + nt]

    def _pack_nodes(self, guess: GuessFunction) -> np.ndarray:
        q, v, a, tau = guess(self.t_nodes)
        return np.vstack([q, v, a, tau]).T.reshape(-1) if self.sizes.n_torques else np.vstack([q, v, a]).T.reshape(-1)


class HermiteSimpsonGrid(_NodeGrid):
    def __init__(self, horizon: float, sizes: Sizes, N: int):
        super().__init__(horizon, sizes, N)
        nc, nt, h = sizes.nc, sizes.n_torques, self.h
        self.nm = nc + nt
        self.nw = self.nz * (N + 1) + self.nm * N
        self.times = 0.5 * h * np.arange(2 * N + 1)
        self.weights = simpson_weights(N, self.h)
        ny = self.ny
        P, D = Triplets(), Triplets()
        for k in range(N + 1):
            for j in range(self.nz):
                P.add(2 * k * ny + j, self.iz(k, j), 1.0)
        for k in range(N):
            base = (2 * k + 1) * ny
            for i in range(nc):
                for blk in (0, 1):  # q from (q, v); v from (v, a)
                    r = base + blk * nc + i
                    P.add(r, self.iz(k, blk * nc + i), 0.5), P.add(r, self.iz(k + 1, blk * nc + i), 0.5)
                    P.add(r, self.iz(k, (blk + 1) * nc + i), h / 8), P.add(r, self.iz(k + 1, (blk + 1) * nc + i), -h / 8)
            for j in range(self.nm):
                P.add(base + 2 * nc + j, self.im(k, j), 1.0)
            for i in range(nc):
                r = 2 * nc * k + i  # q defect
                D.add(r, self.iz(k + 1, i), 1.0), D.add(r, self.iz(k, i), -1.0)
                D.add(r, self.iz(k, nc + i), -h / 2), D.add(r, self.iz(k + 1, nc + i), -h / 2)
                D.add(r, self.iz(k, 2 * nc + i), -h * h / 12), D.add(r, self.iz(k + 1, 2 * nc + i), h * h / 12)
                r = 2 * nc * k + nc + i  # v defect
                D.add(r, self.iz(k + 1, nc + i), 1.0), D.add(r, self.iz(k, nc + i), -1.0)
                D.add(r, self.iz(k, 2 * nc + i), -h / 6), D.add(r, self.iz(k + 1, 2 * nc + i), -h / 6)
                D.add(r, self.im(k, i), -4 * h / 6)
        self.Phi = P.matrix((ny * (2 * N + 1), self.nw))
        self.defects = D.matrix((2 * nc * N, self.nw))
        self.layout = (f"hermite-simpson, N = {N}: w = [z_0..z_{N} (each [q, v, a, tau] = {self.nz}), "
                       f"m_0..m_{N - 1} (each [a, tau] at the midpoint = {self.nm})], nw = {self.nw}")

    def im(self, k: int, j: int) -> int:
        return self.nz * (self.N + 1) + k * self.nm + j

    def midpoint_interpolation(self, torques) -> sps.csr_matrix:
        """Rows ``tau_k+½ − (tau_k + tau_k+1)/2`` (``= 0``) for the torque variables ``torques`` (indices into
        the torque block), every interval."""
        R, nc, r = Triplets(), self.sizes.nc, 0
        for k in range(self.N):
            for j in torques:
                R.add(r, self.im(k, nc + j), 1.0)
                R.add(r, self.iz(k, 3 * nc + j), -0.5), R.add(r, self.iz(k + 1, 3 * nc + j), -0.5)
                r += 1
        return R.matrix((r, self.nw))

    def _interior_row(self, R: Triplets, k: int, s: float, value: int, slope: int) -> None:
        c0, c1, c2, c3 = hermite_coefficients(s, self.h, 0)
        R.add(0, self.iz(k, value), c0), R.add(0, self.iz(k, slope), c1)
        R.add(0, self.iz(k + 1, value), c2), R.add(0, self.iz(k + 1, slope), c3)

    def bounds(self, q_lo, q_hi, tau_lo, tau_hi):
        lo, hi = self._node_bounds(q_lo, q_hi, tau_lo, tau_hi)
        nc, nt = self.sizes.nc, self.sizes.n_torques
        if nt:
            for k in range(self.N):
                lo[self.im(k, nc):self.im(k, nc + nt)], hi[self.im(k, nc):self.im(k, nc + nt)] = tau_lo, tau_hi
        return lo, hi

    def pack(self, guess: GuessFunction) -> np.ndarray:
        _, _, a, tau = guess(self.t_nodes[:-1] + self.h / 2)
        mids = np.vstack([a, tau]).T.reshape(-1) if self.sizes.n_torques else a.T.reshape(-1)
        return np.concatenate([self._pack_nodes(guess), mids])

    def unpack(self, w: np.ndarray) -> Interpolant:
        Q, V, A, TAU = self._node_values(w)
        nc = self.sizes.nc
        M = np.asarray(w, float)[self.nz * (self.N + 1):].reshape(self.N, self.nm).T
        Ac, Tc = M[:nc], M[nc:]
        t_n, h, N = self.t_nodes, self.h, self.N

        def fn(t):
            q, _ = hermite(t_n, Q, V, t)
            v, _ = hermite(t_n, V, A, t)
            k = np.clip(np.searchsorted(t_n, t, side="right") - 1, 0, N - 1)
            s = (t - t_n[k]) / h
            a = _lagrange3(A[:, k], Ac[:, k], A[:, k + 1], s)
            tau = _lagrange3(TAU[:, k], Tc[:, k], TAU[:, k + 1], s)
            return q, v, a, tau

        return Interpolant(fn, self.horizon)


class TrapezoidalGrid(_NodeGrid):
    def __init__(self, horizon: float, sizes: Sizes, N: int):
        super().__init__(horizon, sizes, N)
        nc, h = sizes.nc, self.h
        self.nw = self.nz * (N + 1)
        self.times = self.t_nodes.copy()
        self.weights = np.full(N + 1, h)
        self.weights[[0, -1]] = h / 2
        self.Phi = sps.identity(self.nw, format="csr")  # node block order is the sample order
        D = Triplets()
        for k in range(N):
            for blk in (0, 1):
                for i in range(nc):
                    r = 2 * nc * k + blk * nc + i
                    D.add(r, self.iz(k + 1, blk * nc + i), 1.0), D.add(r, self.iz(k, blk * nc + i), -1.0)
                    D.add(r, self.iz(k, (blk + 1) * nc + i), -h / 2), D.add(r, self.iz(k + 1, (blk + 1) * nc + i), -h / 2)
        self.defects = D.matrix((2 * nc * N, self.nw))
        self.layout = f"trapezoidal, N = {N}: w = [z_0..z_{N} (each [q, v, a, tau] = {self.nz})], nw = {self.nw}"

    def _interior_row(self, R: Triplets, k: int, s: float, value: int, slope: int) -> None:
        sig = s * self.h  # x(t) = x_k + f_k σ + (f_k+1 − f_k) σ² / (2h)
        R.add(0, self.iz(k, value), 1.0)
        R.add(0, self.iz(k, slope), sig - sig**2 / (2 * self.h))
        R.add(0, self.iz(k + 1, slope), sig**2 / (2 * self.h))

    def bounds(self, q_lo, q_hi, tau_lo, tau_hi):
        return self._node_bounds(q_lo, q_hi, tau_lo, tau_hi)

    def pack(self, guess: GuessFunction) -> np.ndarray:
        return self._pack_nodes(guess)

    def unpack(self, w: np.ndarray) -> Interpolant:
        Q, V, A, TAU = self._node_values(w)
        t_n, h, N = self.t_nodes, self.h, self.N

        def fn(t):
            k = np.clip(np.searchsorted(t_n, t, side="right") - 1, 0, N - 1)
            sig = t - t_n[k]
            lin = sig / h
            q = Q[:, k] + V[:, k] * sig + (V[:, k + 1] - V[:, k]) * sig**2 / (2 * h)
            v = V[:, k] + A[:, k] * sig + (A[:, k + 1] - A[:, k]) * sig**2 / (2 * h)
            a = A[:, k] * (1 - lin) + A[:, k + 1] * lin
            tau = TAU[:, k] * (1 - lin) + TAU[:, k + 1] * lin
            return q, v, a, tau

        return Interpolant(fn, self.horizon)

    def output_times(self) -> np.ndarray:
        return 0.5 * self.h * np.arange(2 * self.N + 1)


@dataclass(frozen=True)
class _UniformCollocation(Transcription):
    """Direct collocation on ``intervals`` uniform intervals; a subclass names its grid."""

    intervals: int = 100
    name = "collocation"
    grid_type = None

    def __post_init__(self):
        _positive_int(self.intervals, f"{self.name} intervals")

    def grid(self, horizon: float, sizes: Sizes):
        check_grid_memory(self.intervals, sizes, self.name)
        return self.grid_type(horizon, sizes, self.intervals)


@dataclass(frozen=True)
class HermiteSimpson(_UniformCollocation):
    """Hermite–Simpson direct collocation on ``intervals`` uniform intervals (4th order).

    ``interpolate_controls=True`` adds the rows ``tau_k+½ = (tau_k + tau_k+1)/2`` for every torque and
    contact-force variable that is not fixed (as OpenSim Moco does by default): the midpoint accelerations
    then follow from the interpolated controls.  Without them, accelerations (and with them torques and
    contact forces) may alternate between nodes and midpoints, a pattern the Simpson defects cannot see:
    ``a_k = A``, ``a_k+½ = −A/2`` changes no state."""

    interpolate_controls: bool = False
    name = "hermite-simpson"
    grid_type = HermiteSimpsonGrid


@dataclass(frozen=True)
class Trapezoidal(_UniformCollocation):
    """Trapezoidal direct collocation on ``intervals`` uniform intervals (2nd order)."""

    name = "trapezoidal"
    grid_type = TrapezoidalGrid
