"""What a finished co-simulation run is checked against, and its output columns, over the whole run at once.

The checks (non-finite states, the energy balance, the interface residual, an
iterative scheme's tolerance) and the outputs (accelerations at the exchanged
records) run as NumPy over the packed states and one generated C loop each
(:mod:`equipoise.codegen.fastmap`, kept with the partition): a run's
post-processing costs a fraction of its loop.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from equipoise.codegen.fastmap import make_map
from equipoise.coupling.errors import CouplingDivergedError, CouplingNotConvergedError, diagnose
from equipoise.coupling.interface import Partition
from equipoise.dynamics.records import KIN_SIZE

ENERGY_BLOWUP = 0.5       # |energy balance error| / energy scale of the run
RESIDUAL_BLOWUP = 1000.0  # |interface residual| / wrench scale (see _wrench_scale)


def fail(cls, part, scheme, Z, n, t, tau, H, why: str, *, report: int | None = None):
    """Raise ``cls`` for macro step ``n``, diagnosed at ``Z``'s first column and its last finite one before ``n``."""
    good = [j for j in range(min(n, Z.shape[1] - 1), -1, -1) if np.all(np.isfinite(Z[:, j]))]
    cols = [scheme.unpack(part, Z[:, j:j + 1]) for j in (0, good[0] if good else 0)]
    cause, suggestion = diagnose(part, scheme, [c[0].ravel() for c in cols], cols[-1][1].ravel(),
                                 cols[-1][2].ravel(), tau, H, convergence=cls is CouplingNotConvergedError)
    raise cls.at_macro_step(scheme.label, n if report is None else report, t, f"{why}; likely cause: {cause}",
                            suggestion)


def _first(mask) -> int | None:
    idx = np.flatnonzero(mask)
    return int(idx[0]) if idx.size else None


def _first_nonfinite(Z, diag, upto: int | None = None) -> int | None:
    """The first communication point whose packed state or diagnostics (none at the first) are not finite,
    among the first ``upto`` (all by default)."""
    Z, diag = (Z, diag) if upto is None else (Z[:, :upto], diag[:, :max(upto - 1, 0)])
    s = Z.sum(axis=0)
    s[1:] += diag.sum(axis=0)
    if np.isfinite(s).all():  # a sum of finite numbers: finite, unless it overflows (then look closely)
        return None
    return _first(~np.isfinite(Z).all(axis=0) | ~np.r_[True, np.isfinite(diag).all(axis=0)])


def _weight(part: Partition) -> float:
    """The items' total weight (N) where gravity acts."""
    mass = part.cached(("equipment mass",), lambda: sum(b.inertial.mass for it in part.items
                                                        for b in it.equipment.tree(it.gravity).bodies))
    return mass * float(np.linalg.norm(part.system.primary.gravity))


def _wrench_scale(part, W0, W_max) -> tuple[float, str]:
    """The run's wrench scale and what sets it: the initial wrench, the items' weight (where gravity acts),
    or the median over the steps of the largest exchanged component (so that a gravity-free run that
    starts unloaded is not measured against zero; the median follows a blow-up only once it owns half the run)."""
    cands = [(float(np.max(np.abs(W0))), "the initial wrench"),
             (_weight(part), "the equipment's weight"),
             (float(np.median(W_max)) if np.size(W_max) else 0.0, "the median exchanged wrench")]
    value, what = max(cands, key=lambda c: c[0])
    return max(value, 1e-300), what


def check_run(part, scheme, fns, t, ZD, tau, H, *, Tau=None, energy_of=None, unchecked: int | None = None):
    """Raise on divergence or non-convergence; else return ``(X, energy residual, energy dict, A)``.

    ``ZD`` is ``[Z; diag]`` (packed states over diagnostics, the first column's zero), Fortran-ordered;
    ``Tau`` the torques at its columns for the accelerations ``A`` (``tau``, the first, by default).
    ``energy_of(X) -> (T, V)`` replaces ``fns``' energy (a run whose parameters differ from the system's;
    ``A`` is then ``None``); ``unchecked``: how many leading columns may hold non-finite numbers (the others came
    from a loop that stops at the first; all by default)."""
    Z, diag = ZD[:-2], ZD[-2:, 1:]
    bad = _first_nonfinite(Z, diag, unchecked)
    if bad is not None:
        fail(CouplingDivergedError, part, scheme, Z, bad, t[bad], tau, H, "a state became non-finite")
    zp, Wn, Kn = scheme.unpack(part, Z)
    if energy_of is None:
        X, A, T, V = columns(part, scheme, fns, ZD, tau if Tau is None else Tau)
        T, V = T[0], V[0]
    else:
        X, A = columns(part, scheme, None, ZD, tau)[0], None
        T, V = energy_of(X)
    w_diss, w_in = part.quadratures(zp)
    extra = part.opaque_energy(zp, Kn) if part.opaque else 0.0
    E = T + V + (0.0 if extra is None else extra)
    res = E - E[0] + w_diss - w_in
    scale = max(abs(E[0]), float(np.max(T)), float(np.max(np.abs(V - V[0]))), 1e-300)
    r = diag[0]
    # the wrench scale is the largest of three candidates; the median's (a sort) only matters when the residual
    # exceeds the bound of the other two
    W0_max, weight = float(np.max(np.abs(Wn[:, 0]))), _weight(part)
    wscale, wwhat = ((W0_max, "the initial wrench") if W0_max >= weight else (weight, "the equipment's weight"))
    if not np.all(r <= RESIDUAL_BLOWUP * wscale):
        wscale, wwhat = _wrench_scale(part, Wn[:, 0], diag[1])
    # (mask, offset of its first entry, error, why): the energy has a value at every point, the residual per step
    checks = [(np.abs(res) > ENERGY_BLOWUP * scale if extra is not None else np.zeros(0, bool), 0,
               CouplingDivergedError,
               lambda n: f"the energy balance error blew up ({res[n]:.3g} J against an energy scale of {scale:.3g} J)"),
              (r > RESIDUAL_BLOWUP * wscale, 1, CouplingDivergedError,
               lambda n: f"the interface residual blew up ({r[n - 1]:.3g} against a wrench scale of {wscale:.3g}, "
                         f"{wwhat})")]
    if scheme.tol is not None:
        rtol, atol = scheme.tol
        checks.append((r > atol + rtol * diag[1], 1, CouplingNotConvergedError,
                       lambda n: f"the final residual {r[n - 1]:.3g} misses the tolerance "
                                 f"{atol + rtol * diag[1, n - 1]:.3g} after {scheme.passes} passes"))
    hits = [(n + off, cls, why) for mask, off, cls, why in checks if (n := _first(mask)) is not None]
    if hits:
        n, cls, why = min(hits, key=lambda h: h[0])
        fail(cls, part, scheme, Z, n, t[n], tau, H, why(n))
    energy = {"E0_J": float(E[0]), "E_end_J": float(E[-1]), "dissipated_J": float(w_diss[-1]),
              "input_work_J": float(w_in[-1]), "max_abs_balance_error_J": float(np.max(np.abs(res))),
              "max_rel_balance_error": float(np.max(np.abs(res)) / scale),
              "balance_checked": extra is not None}  # False: an FMU item reports no energy
    return X, res, energy, A


def _accelerations(part: Partition) -> ca.Function:
    """``(zp, tau, W, K) -> a`` (nq): every subsystem's accelerations at the exchanged records, one Function."""
    sysm, m, S = part.system, part.m, part.sym
    zp, tau, W, K = S.sym("zp", part.n_plant), S.sym("tau", m), S.sym("W", part.nW), S.sym("K", part.nK)
    x_p, x_e = part.split(zp)
    a = [S.zeros(1, 1) for _ in range(sysm.nq)]
    a_p = part.primary.ode(x_p, tau, W)[m:]
    for j in range(m):
        a[j] = a_p[j]
    for i, (e, it) in enumerate(zip(sysm.equipment, part.items)):
        if e.nq:
            a_e = it.ode(x_e[i], K[KIN_SIZE * i:KIN_SIZE * (i + 1)])[e.nq:2 * e.nq]
            for j, k in enumerate(range(*sysm.equipment_slice(e.name).indices(sysm.nq))):
                a[k] = a_e[j]
    return ca.Function("cosim_accelerations", [zp, tau, W, K], [ca.vertcat(*a)], {"cse": True})


def assembled_index(part: Partition) -> np.ndarray:
    """Where each assembled state ``[q; v]`` sits in the plant part of ``z`` (-1: none, zero)."""
    return part.cached(("assembled index",), lambda: np.rint(
        part.assembled_states(np.arange(1.0, part.n_plant + 1.0)[:, None])[:, 0]).astype(int) - 1)


def _columns_function(part: Partition, scheme, fns) -> ca.Function:
    """``([z; diag], tau) -> (x, a, T, V)``: the assembled state, accelerations and energies at one point
    (only ``x`` without ``fns``)."""
    S = part.sym
    nz = scheme.macro_step(part).size1_in(0)
    zd, tau = S.sym("zd", nz + 2), S.sym("tau", part.m)
    zp, W, K = scheme.unpack(part, zd)
    x = ca.vertcat(*[zp[i] if i >= 0 else S.zeros(1, 1) for i in assembled_index(part)])
    if fns is None:
        return ca.Function("cosim_states", [zd, tau], [x])
    T, V, _ = fns.energy(x)
    return ca.Function("cosim_columns", [zd, tau], [x, _accelerations(part)(zp, tau, W, K), T, V], {"cse": True})


def columns(part, scheme, fns, ZD, Tau) -> list[np.ndarray]:
    """``[X, A, T, V]`` at every column of ``ZD`` (``[X]`` without ``fns``): one generated C loop, reading the
    packed states in place (the VM with an opaque item)."""
    m, N = part.m, ZD.shape[1]
    Tau = np.asarray(Tau, float)
    Tau = np.broadcast_to(Tau.reshape(m, 1), (m, N)) if Tau.ndim == 1 else Tau  # constant, or one per point
    f = part.cached((scheme.cache_key, "columns", fns), lambda: make_map(
        _columns_function(part, scheme, fns), compile=False if part.opaque else None))
    return f(ZD, Tau)
