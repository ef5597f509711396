"""Initial guesses: interpolated through the targets, from a trajectory, or perturbed for multi-start.

A guess is a function of time returning ``(q, v, a, tau)`` for the
represented coordinates (see :mod:`.transcription`); the grid packs it into a
decision vector.  Torques are always made consistent with the guessed motion
by inverse dynamics (with zero wrench for staggered coupling's first solve),
so IPOPT starts on the dynamics constraints' torque rows.

* :func:`interpolated_guess`: for each body coordinate, linear interpolation
  through the boundary and waypoint values of ``q`` (constant beyond the
  first and last; 0 where none is given); ``v`` interpolates the prescribed
  rates where any are given, else it is the slope of ``q``; ``a = 0``.  The
  equipment is held at its initial state.
* :func:`trajectory_guess`: the columns of a :class:`~equipoise.results.Trajectory`
  (``c``, ``c_dot``, ``c_ddot``) interpolated linearly.
* :func:`perturbed_guess`: adds ``Σ_j c_j sin(jπ t / T)`` (``j = 1..3``,
  ``c_j ~ N(0, (amplitude / j)²)``, a seeded generator) to each body
  coordinate, with its exact rates and accelerations.
"""

from __future__ import annotations

import numpy as np

from equipoise.results.trajectory import Trajectory
from equipoise.prediction.formulation import Formulation
from equipoise.prediction.transcription import GuessFunction


def with_torques(form: Formulation, q, v, a):
    nt = form.sizes.n_torques
    if not nt:
        return q, v, a, np.zeros((0, q.shape[1]))
    p = np.zeros((form.dynamics.n_param, q.shape[1]))
    tau = np.asarray(form.torque_function.map(q.shape[1])(q, v, a, p), float).reshape(nt, -1)
    return q, v, a, tau


def _equipment_rows(form: Formulation, t: np.ndarray):
    """Equipment coordinates held at their initial state (simultaneous coupling only)."""
    ne = form.sizes.n_equipment
    if not ne:
        return np.zeros((0, t.size)), np.zeros((0, t.size))
    x0 = form.problem.equipment_x0()
    qs, vs = [], []
    for e in form.problem.system.equipment:
        qs.append(x0[e.name][: e.nq]), vs.append(x0[e.name][e.nq:])
    return np.tile(np.concatenate(qs)[:, None], (1, t.size)), np.tile(np.concatenate(vs)[:, None], (1, t.size))


def interpolated_guess(form: Formulation) -> GuessFunction:
    pr = form.problem
    q_pts = {c: {} for c in pr.coordinates}
    v_pts = {c: {} for c in pr.coordinates}
    for tgt in pr.targets():
        for c, x in tgt.q.items():
            q_pts[c][tgt.time] = x
        for c, x in tgt.v.items():
            v_pts[c][tgt.time] = x

    def fn(t):
        t = np.asarray(t, float)
        q, v = [], []
        for c in pr.coordinates:
            v_q = np.zeros_like(t)
            if q_pts[c]:
                tt, xx = np.array(sorted(q_pts[c].items())).T
                q.append(np.interp(t, tt, xx))
                if tt.size > 1:
                    k = np.clip(np.searchsorted(tt, t, side="right") - 1, 0, tt.size - 2)
                    v_q = (np.diff(xx) / np.diff(tt))[k]
            else:
                q.append(np.zeros_like(t))
            v.append(np.interp(t, *np.array(sorted(v_pts[c].items())).T) if v_pts[c] else v_q)
        qe, ve = _equipment_rows(form, t)
        Q, V = np.vstack([np.array(q).reshape(-1, t.size), qe]), np.vstack([np.array(v).reshape(-1, t.size), ve])
        return with_torques(form, Q, V, np.zeros_like(Q))

    return fn


def trajectory_guess(form: Formulation, traj: Trajectory) -> GuessFunction:
    names = form.problem.system.coordinate_names[: form.sizes.nc]
    missing = [c for c in names if c not in traj]
    if missing:
        raise ValueError(f"the guess trajectory has no column for {', '.join(missing)}")

    def col(name, t):
        return np.interp(t, traj.time, traj[name]) if name in traj else np.zeros_like(t)

    def fn(t):
        t = np.asarray(t, float)
        Q = np.array([col(c, t) for c in names])
        V = np.array([col(c + "_dot", t) for c in names])
        A = np.array([col(c + "_ddot", t) for c in names])
        return with_torques(form, Q, V, A)

    return fn


def perturbed_guess(form: Formulation, base: GuessFunction, rng: np.random.Generator,
                    amplitude: float) -> GuessFunction:
    T = form.problem.horizon
    m = form.sizes.n_primary
    c = rng.normal(size=(m, 3)) * (amplitude / np.arange(1, 4))

    def fn(t):
        t = np.asarray(t, float)
        q, v, a, _ = base(t)
        q, v, a = q.copy(), v.copy(), a.copy()
        for j in range(1, 4):
            w = j * np.pi / T
            q[:m] += c[:, j - 1:j] * np.sin(w * t)
            v[:m] += c[:, j - 1:j] * w * np.cos(w * t)
            a[:m] -= c[:, j - 1:j] * w * w * np.sin(w * t)
        return with_torques(form, q, v, a)

    return fn
