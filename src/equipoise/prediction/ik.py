"""Marker-based inverse kinematics: the joint angles that put the model's marker sites on the measured markers.

Per frame ``k``, with ``p_j(q)`` the world position of marker ``j``'s site,
``m_jk`` its measured position and ``w_j`` its weight::

    q_k = argmin_q  1/2 Σ_j  w_j δ_jk ‖p_j(q) − m_jk‖²

where ``δ_jk`` is 0 when marker ``j`` dropped out of frame ``k`` (NaN), so a
missing marker simply drops its term.  Each frame is solved by
Levenberg–Marquardt (Gauss–Newton steps ``(JᵀJ + μI) Δ = −Jᵀr`` on the
weighted residuals ``r``, a step kept only when it lowers the cost, ``μ`` shrunk
after a kept step and grown after a refused one), built once on CasADi SX from
the kernel's forward kinematics.  The frames run in one CasADi ``mapaccum``:
frame ``k`` starts from the solution of frame ``k − 1`` (warm start), with no
Python loop over frames.  A frame has converged when its Gauss–Newton step
is at most ``tol``, or would lower the cost by less than ``FTOL`` relative (no
step double precision could tell from round-off: noisy markers leave a
residual); frames not yet converged get further rounds of iterations, all of
them together (``map``).

Coordinates that no marker depends on, and directions the markers do not
determine (a rank-deficient ``J``), keep their starting value: the damping
leaves them alone.  They are reported in :attr:`IKResult.undetermined`.
Joint limits are not imposed.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Mapping, Sequence

import numpy as np

from equipoise.errors import InputError
from equipoise.model.description import Model
from equipoise.prediction.mocap import MotionData
from equipoise.results.markers import MarkerData
from equipoise.results.trajectory import Trajectory

ITERATIONS_PER_ROUND = 8
# A frame has also converged when the Gauss–Newton step would lower the cost by less than this fraction:
# some hundred units of round-off of the sum of squares: no step could be seen to improve it (MINPACK's ftol);
# with 1 mm of noise this leaves under 1e-6 rad in q, against the noise's own 1e-2.
FTOL = 1e-12


@dataclass(frozen=True, eq=False)
class IKResult:
    """Joint angles per frame and how well they fit the markers.

    ``q[k, i]`` is coordinate ``coordinates[i]`` at ``time[k]``; ``residual[k, j]``
    is the distance (m) between marker ``markers[j]`` and its site at frame ``k``,
    NaN where the marker was not seen.  ``status`` is ``"success"`` when every
    frame converged, else ``"not_converged"`` (see ``converged``).
    """

    status: str
    time: np.ndarray
    coordinates: tuple[str, ...]
    q: np.ndarray
    markers: tuple[str, ...]
    sites: tuple[str, ...]
    residual: np.ndarray
    converged: np.ndarray
    step: np.ndarray                # the last Gauss–Newton step's size per frame (max over coordinates)
    unused: tuple[str, ...] = ()    # markers of the file that are not on the model
    undetermined: tuple[str, ...] = ()  # coordinates the markers do not fix (kept at their start)
    rank: int = 0                   # directions of q the markers determine (at the first frame)
    units: Mapping[str, str] = field(default_factory=dict)
    meta: dict = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        return self.status == "success"

    def coordinate(self, name: str) -> np.ndarray:
        return self.q[:, self.coordinates.index(name)]

    @property
    def rms(self) -> dict[str, float]:
        """Root-mean-square distance per marker over the frames where it was seen (m)."""
        return {m: float(np.sqrt(np.nanmean(self.residual[:, j] ** 2))) if np.isfinite(self.residual[:, j]).any()
                else float("nan") for j, m in enumerate(self.markers)}

    @property
    def max(self) -> dict[str, float]:
        """Largest distance per marker over the frames where it was seen (m)."""
        return {m: float(np.nanmax(self.residual[:, j])) if np.isfinite(self.residual[:, j]).any()
                else float("nan") for j, m in enumerate(self.markers)}

    def to_motion(self) -> MotionData:
        """The angles as the :class:`~equipoise.prediction.mocap.MotionData` a ``Tracking`` objective follows (SI)."""
        return MotionData(self.time, {c: self.q[:, i] for i, c in enumerate(self.coordinates)}, False,
                          str(self.meta.get("markers_source") or "inverse kinematics"))

    def to_trajectory(self) -> Trajectory:
        """The angles as a :class:`~equipoise.results.Trajectory` (``time`` and one column per coordinate)."""
        cols = {c: self.q[:, i] for i, c in enumerate(self.coordinates)}
        meta = {**self.meta, "coordinates": list(self.coordinates)}
        return Trajectory(self.time, cols, {c: self.units.get(c, "") for c in self.coordinates}, meta, self.status)


def marker_sites(model: Model, markers: MarkerData, sites: Mapping[str, str] | None = None) -> dict[str, str]:
    """``{marker: site}``: the mapping given, or every marker that has a site of the same name."""
    site_names = [s.name for s in model.sites]
    if sites is not None:
        bad_m = [m for m in sites if m not in markers.names]
        bad_s = [s for s in sites.values() if s not in site_names]
        if bad_m:
            raise InputError(f"{markers.source or 'markers'}: no markers {bad_m}; the file has {list(markers.names)}")
        if bad_s:
            raise InputError(f"model '{model.name}' has no sites {bad_s}; its sites are {site_names}")
        return dict(sites)
    found = {m: m for m in markers.names if m in site_names}
    if not found:
        raise InputError(f"{markers.source or 'markers'}: none of the markers {list(markers.names)} is a site of "
                         f"model '{model.name}' (sites: {site_names}); map markers to sites")
    return found


def _functions(model: Model, sites: Sequence[str]):
    """The LM iteration (``x = [q; μ]``), the convergence check and the residuals, on SX."""
    import casadi as ca

    from equipoise.dynamics.kinematics import forward_kinematics, sites_kinematics

    n, M = model.nq, len(sites)
    q, P, W, mu = ca.SX.sym("q", n), ca.SX.sym("P", 3 * M), ca.SX.sym("W", M), ca.SX.sym("mu")
    fk = forward_kinematics(model, q)
    p = ca.vertcat(*[k.p_WS for k in sites_kinematics(model, fk, sites)])
    d = ca.reshape(p - P, 3, M)
    dist = ca.sqrt(ca.sum1(d * d)).T
    r = ca.reshape(ca.repmat(ca.sqrt(W).T, 3, 1), -1, 1) * (p - P)
    J = ca.jacobian(r, q)
    cost = ca.Function("ik_cost", [q, P, W], [0.5 * ca.dot(r, r)])
    H, g = ca.mtimes(J.T, J), ca.mtimes(J.T, r)
    dq = -ca.solve(H + mu * ca.SX.eye(n), g)
    q_try = q + dq
    keep = cost(q_try, P, W) < 0.5 * ca.dot(r, r)
    x = ca.vertcat(q, mu)
    x_next = ca.vertcat(ca.if_else(keep, q_try, q),
                        ca.if_else(keep, ca.fmax(mu / 3, 1e-12), ca.fmin(mu * 4, 1e10)))
    step = ca.Function("ik_step", [x, P, W], [x_next])
    # the undamped (tiny μ) Gauss–Newton step from a solution: its size is the error left in q, and
    # the relative decrease of the cost it predicts says whether double precision could still see it
    gn = -ca.solve(H + 1e-12 * (1 + ca.trace(H)) * ca.SX.eye(n), g)
    r_gn = r + ca.mtimes(J, gn)
    f0 = ca.dot(r, r)
    check = ca.Function("ik_check", [q, P, W], [ca.mmax(ca.fabs(gn)), (f0 - ca.dot(r_gn, r_gn)) / ca.fmax(f0, 1e-300)])
    resid = ca.Function("ik_distances", [q, P], [dist])
    jac = ca.Function("ik_jacobian", [q, P, W], [J])
    xs, Ps, Ws = ca.MX.sym("x", n + 1), ca.MX.sym("P", 3 * M), ca.MX.sym("W", M)
    K = ITERATIONS_PER_ROUND
    iterate = ca.Function("ik_round", [xs, Ps, Ws], [step.fold(K)(xs, ca.repmat(Ps, 1, K), ca.repmat(Ws, 1, K))])
    return iterate, check, resid, jac


def inverse_kinematics(model: Model, markers: MarkerData, *, sites: Mapping[str, str] | None = None,
                       weights: Mapping[str, float] | None = None, q0: Sequence[float] | None = None,
                       tol: float = 1e-10, max_rounds: int = 25) -> IKResult:
    """Joint angles of ``model`` per frame of ``markers`` by weighted least squares (module docstring).

    ``sites`` maps marker names to the model's site names (default: markers
    and sites of the same name; other markers are listed in ``unused``).
    ``weights`` per marker (default 1).  ``q0`` starts the first frame
    (default: every coordinate 0, the model's reference pose).  A frame has
    converged when its Gauss–Newton step is at most ``tol`` (rad or m), or
    would lower the cost by less than ``FTOL`` (relative).
    """
    import casadi as ca

    if not (np.isfinite(tol) and tol > 0):
        raise InputError(f"tol must be a positive number (rad or m), got {tol}")
    mapping = marker_sites(model, markers, sites)
    names = tuple(mapping)
    site_names = tuple(mapping[m] for m in names)
    w = {m: 1.0 for m in names}
    for m, v in dict(weights or {}).items():
        if m not in mapping:
            raise InputError(f"a weight is given for '{m}', which is not a marker on the model ({list(names)})")
        if not (np.isfinite(v) and v >= 0):
            raise InputError(f"the weight of marker '{m}' must be a number >= 0, got {v}")
        w[m] = float(v)
    n, N = model.nq, markers.n_frames
    start = np.zeros(n) if q0 is None else np.asarray(q0, float).reshape(-1)
    if start.shape != (n,) or not np.all(np.isfinite(start)):
        raise InputError(f"q0 must hold {n} finite numbers (coordinates {list(model.coordinate_names)})")
    cols = [markers.names.index(m) for m in names]
    pos = markers.positions[:, cols]                       # N x M x 3
    seen = np.all(np.isfinite(pos), axis=2)                # N x M
    P = np.where(seen[..., None], pos, 0.0).reshape(N, -1).T  # 3M x N
    W = (seen * np.array([w[m] for m in names])).T         # M x N
    iterate, check, resid, jac = _functions(model, site_names)

    x0 = np.concatenate([start, [1e-3]])
    X = np.array(iterate.mapaccum("ik_frames", N)(x0, P, W))  # frame k starts where frame k-1 ended

    def done(cols):
        step, gain = (np.array(v).reshape(-1) for v in check.map(cols.size)(X[:n, cols], P[:, cols], W[:, cols]))
        return step, (step <= tol) | (gain <= FTOL)

    gn, converged = done(np.arange(N))
    rounds = 0
    while not converged.all() and rounds < max_rounds:
        todo = np.flatnonzero(~converged)
        X[:, todo] = np.array(iterate.map(todo.size)(X[:, todo], P[:, todo], W[:, todo]))
        gn[todo], converged[todo] = done(todo)
        rounds += 1
    q = X[:n].T.copy()
    dist = np.array(resid.map(N)(X[:n], P)).T
    dist[~seen] = np.nan
    J = np.array(jac(q[0], P[:, 0], np.where(W[:, 0] > 0, 1.0, 0.0)))
    sv = np.linalg.svd(J, compute_uv=False) if J.size else np.zeros(0)
    rank = int(np.sum(sv > 1e-9 * max(1.0, sv.max(initial=0.0))))
    undetermined = tuple(c for i, c in enumerate(model.coordinate_names) if not np.any(np.abs(J[:, i]) > 1e-12))
    units = {c: u[0] for c, u in model.coordinate_units.items()}
    unused = tuple(m for m in markers.names if m not in mapping)
    meta = {"model": model.name, "markers_source": markers.source, "marker_sites": dict(mapping),
            "weights": w, "tol": tol, "rounds": rounds, "iterations_per_round": ITERATIONS_PER_ROUND,
            "rank": rank, "casadi": ca.__version__}
    return IKResult("success" if converged.all() else "not_converged", markers.time.copy(), model.coordinate_names,
                    q, names, site_names, dist, converged, gn, unused, undetermined, rank, units, meta)
