"""The thesis's predictive dynamics: cubic B-spline joint profiles, torques from inverse dynamics.

Each body coordinate is a clamped cubic B-spline on ``[0, T]`` with
``control_points`` uniformly spaced control points; the control points are
the design variables.  ``q``, ``q̇`` and ``q̈`` are exact basis combinations at
any time, and the torques are *not* decision variables: they follow from
inverse dynamics at the sample points (the Hermite–Simpson grid of
``intervals`` intervals, nodes and midpoints, Simpson quadrature).

Equipment, with simultaneous coupling.  A spline cannot satisfy the
equipment's equations of motion exactly, so the equipment's coordinates get
their own representation: Hermite–Simpson collocated states on the sample
grid (nodes ``[q_e, v_e, a_e]``, midpoint accelerations), driven by the
spline's kinematics through the same pointwise inverse-dynamics constraint
(the equipment rows of ``ID`` vanish at every sample).  Fourth order, like
the body's collocation, and free of the spline's smoothing of a fast
equipment transient.  With staggered coupling the equipment is not in the
NLP at all.

Decision vector::

    w = [P_0, ..., P_{C-1},                 control points, each n_primary (control-point-major)
         z_0, ..., z_N,                     equipment nodes [q_e, v_e, a_e] (3 n_equipment each)
         m_0, ..., m_{N-1}]                 equipment midpoint accelerations (n_equipment each)

The knots are uniform and fall on sample nodes (``intervals`` must be a
multiple of ``control_points − 3``): each sample interval then holds one
polynomial piece, so the quadrature is exact whenever the integrand is a
polynomial of degree ≤ 3 there (as for a linear system's effort) and never
rewards a spline for hiding a kink between samples.

Joint limits bound the control points: by the convex-hull property of
B-splines the whole profile then stays within them (a sufficient condition).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sps
from scipy.interpolate import BSpline as _SciBSpline

from equipoise.prediction.collocation import HermiteSimpsonGrid, _positive_int, check_grid_memory
from equipoise.prediction.transcription import Grid, GuessFunction, Interpolant, Sizes, Transcription, Triplets, simpson_weights


def clamped_knots(horizon: float, n_control: int, degree: int = 3) -> np.ndarray:
    """Uniform clamped knot vector on ``[0, horizon]`` for ``n_control`` control points."""
    if n_control < degree + 1:
        raise ValueError(f"a degree-{degree} B-spline needs at least {degree + 1} control points, got {n_control}")
    interior = np.linspace(0.0, horizon, n_control - degree + 1)[1:-1]
    return np.r_[np.zeros(degree + 1), interior, np.full(degree + 1, horizon)]


class BSplineGrid(Grid):
    def __init__(self, horizon: float, sizes: Sizes, n_control: int, N: int):
        if sizes.n_torques:
            raise ValueError("the B-spline transcription computes torques from inverse dynamics (n_torques = 0)")
        self.horizon, self.sizes, self.C, self.N = float(horizon), sizes, n_control, N
        self.knots = clamped_knots(self.horizon, n_control)
        self._basis = _SciBSpline(self.knots, np.eye(n_control), 3, extrapolate=False)
        self._dbasis = [self._basis, self._basis.derivative(1), self._basis.derivative(2)]
        npr, ne, nc = sizes.n_primary, sizes.n_equipment, sizes.nc
        self.n_spline = n_control * npr
        self.eq = HermiteSimpsonGrid(horizon, Sizes(ne, 0, 0), N) if ne else None
        self.nw = self.n_spline + (self.eq.nw if self.eq else 0)
        self.h = self.horizon / N
        self.times = 0.5 * self.h * np.arange(2 * N + 1)
        self.weights = simpson_weights(N, self.h)
        ny, S = self.ny, self.times.size
        P = Triplets()
        for b in range(3):
            B = self.basis(self.times, b)  # S × C
            for j in range(S):
                for c in np.flatnonzero(B[j]):
                    for i in range(npr):
                        P.add(j * ny + b * nc + i, c * npr + i, B[j, c])
        Phi = P.matrix((ny * S, self.nw)).tocoo()
        if self.eq:
            E = self.eq.Phi.tocoo()  # rows j * 3ne + b * ne + i
            j, rem = np.divmod(E.row, 3 * ne)
            b, i = np.divmod(rem, ne)
            Phi = sps.coo_matrix((np.r_[Phi.data, E.data],
                                  (np.r_[Phi.row, j * ny + b * nc + npr + i], np.r_[Phi.col, E.col + self.n_spline])),
                                 shape=(ny * S, self.nw))
            D = self.eq.defects.tocoo()
            self.defects = sps.csr_matrix((D.data, (D.row, D.col + self.n_spline)), shape=(D.shape[0], self.nw))
        else:
            self.defects = sps.csr_matrix((0, self.nw))
        self.Phi = Phi.tocsr()
        self.layout = (f"bspline, {n_control} control points × {npr} coordinates"
                       + (f" + hermite-simpson equipment states ({self.eq.layout})" if self.eq else "")
                       + f"; samples: {S}; nw = {self.nw}")

    def basis(self, t, order: int) -> np.ndarray:
        """``len(t) × C``: the basis functions (or their ``order``-th derivatives) at ``t``."""
        t = np.clip(np.asarray(t, float), 0.0, self.horizon)
        B = self._dbasis[order](t)
        return np.nan_to_num(B, nan=0.0)

    def value_row(self, i: int, order: int, t: float) -> sps.csr_matrix:
        t = self._check_time(t)
        npr = self.sizes.n_primary
        if i >= npr:
            row = self.eq.value_row(i - npr, order, t).tocoo()
            return sps.csr_matrix((row.data, (row.row, row.col + self.n_spline)), shape=(1, self.nw))
        B = self.basis([t], order)[0]
        R = Triplets()
        for c in np.flatnonzero(B):
            R.add(0, c * npr + i, B[c])
        return R.matrix((1, self.nw))

    def bounds(self, q_lo, q_hi, tau_lo, tau_hi):
        npr = self.sizes.n_primary
        lo = np.r_[np.tile(np.asarray(q_lo, float)[:npr], self.C)]
        hi = np.r_[np.tile(np.asarray(q_hi, float)[:npr], self.C)]
        if self.eq:
            elo, ehi = self.eq.bounds(np.asarray(q_lo)[npr:], np.asarray(q_hi)[npr:], [], [])
            lo, hi = np.r_[lo, elo], np.r_[hi, ehi]
        return lo, hi

    def pack(self, guess: GuessFunction) -> np.ndarray:
        npr = self.sizes.n_primary
        q, _, _, _ = guess(self.times)
        P, *_ = np.linalg.lstsq(self.basis(self.times, 0), q[:npr].T, rcond=None)  # C × npr
        w = P.reshape(-1)
        if self.eq:
            def eq_guess(t):
                qq, vv, aa, _ = guess(t)
                return qq[npr:], vv[npr:], aa[npr:], np.zeros((0, len(t)))
            w = np.r_[w, self.eq.pack(eq_guess)]
        return w

    def control_points(self, w) -> np.ndarray:
        """``C × n_primary`` control points of a decision vector."""
        return np.asarray(w, float)[: self.n_spline].reshape(self.C, self.sizes.n_primary)

    def unpack(self, w: np.ndarray) -> Interpolant:
        P = self.control_points(w)
        eq = self.eq.unpack(np.asarray(w, float)[self.n_spline:]) if self.eq else None

        def fn(t):
            q, v, a = (P.T @ self.basis(t, b).T for b in range(3))
            if eq is not None:
                qe, ve, ae, _ = eq.at(t)
                q, v, a = np.vstack([q, qe]), np.vstack([v, ve]), np.vstack([a, ae])
            return q, v, a, None

        return Interpolant(fn, self.horizon)


@dataclass(frozen=True)
class BSpline(Transcription):
    """Cubic B-spline joint profiles with ``control_points`` per coordinate, sampled on ``intervals``."""

    control_points: int = 33
    intervals: int = 90
    name = "bspline"
    torques_are_variables = False

    def __post_init__(self):
        _positive_int(self.intervals, "bspline intervals")
        _positive_int(self.control_points, "bspline control_points")
        if self.control_points < 4:
            raise ValueError(f"a cubic B-spline needs at least 4 control points, got {self.control_points}")
        if self.intervals % (self.control_points - 3):
            raise ValueError(f"bspline: intervals ({self.intervals}) must be a multiple of the knot spans "
                             f"(control_points - 3 = {self.control_points - 3}), so that every knot is a sample "
                             "and Simpson's rule sees one polynomial piece per interval")

    def grid(self, horizon: float, sizes: Sizes) -> BSplineGrid:
        check_grid_memory(self.intervals, sizes, self.name)
        return BSplineGrid(horizon, sizes, self.control_points, self.intervals)
