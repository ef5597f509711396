"""Sensitivities of a predicted optimum to design parameters, from one linear solve.

At a solution ``(w*, λ*)`` of the fixed-design NLP (:mod:`.formulation`; CasADi's
convention ``L = f + λ_gᵀ g + λ_xᵀ w``):

* the envelope theorem gives ``dJ*/dθ = ∂L/∂θ = ∂f/∂θ + λ_gᵀ ∂g/∂θ``;
* the implicit function theorem on the KKT conditions restricted to the
  active set ``𝒜`` gives ``dw*/dθ`` (and ``dλ*/dθ``) from one sparse
  factorisation, one right-hand side per parameter::

      [ ∇²_ww L   J_𝒜ᵀ ] [ dw ]     [ ∇²_wθ L ]
      [ J_𝒜       0    ] [ dλ ] = − [ ∂g_𝒜/∂θ ]

  with the variables at an active bound held (``dw_i = 0``).  Every block
  is a block of the co-design NLP's exact derivatives at ``[w*; θ]``.

The active set is decided from the primal slack *and* the multiplier: an
interior-point solution leaves tiny multipliers (~1e-9) on inactive
inequalities, and taking those as active (as a test on the multiplier alone
does) pins constraints that are not binding and gives a wrong derivative.
A constraint at its bound whose multiplier is below ``lam_tol`` is *weakly
active*: the derivative then exists only one-sided, and
:attr:`Sensitivities.one_sided` says on which side of ``θ`` it holds.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import casadi as ca
import numpy as np
import scipy.sparse as sps
import scipy.sparse.linalg as spla

from equipoise.design.formulation import DesignNLP
from equipoise.errors import SensitivityError

ACTIVE_TOL = 1e-7    # slack (relative to 1 + |bound|) below which a constraint is at its bound
# multiplier (relative to 1 + the largest multiplier of the solution) above which a constraint at its bound is
# active: at a degenerate bound the interior point leaves slack and multiplier both small (their product is
# its final barrier parameter), and such a multiplier is orders of magnitude below the binding ones
LAM_TOL = 1e-4


@dataclass(frozen=True)
class ActiveSet:
    """Which inequalities and bounds are active (``+1`` upper, ``-1`` lower, ``0`` not), and which only weakly."""

    g: np.ndarray
    x: np.ndarray
    weak_g: np.ndarray   # indices of weakly active constraint rows
    weak_x: np.ndarray   # indices of weakly active bounds

    @property
    def strict(self) -> bool:
        return not (self.weak_g.size or self.weak_x.size)


def classify(val, lo, hi, lam, *, active_tol: float = ACTIVE_TOL, lam_tol: float = LAM_TOL,
             lam_scale: float | None = None):
    """``(side, weak)`` of each row: ``side`` as in :class:`ActiveSet`; equalities are ``+1``.

    ``lam_scale`` is the solution's largest multiplier (default: the largest of ``lam``).
    """
    val, lo, hi, lam = (np.asarray(a, float).ravel() for a in (val, lo, hi, lam))
    if lam_scale is None:
        lam_scale = float(np.max(np.abs(lam))) if lam.size else 0.0
    scale = lam_tol * (1.0 + lam_scale)
    eq = lo == hi
    at_lo = np.isfinite(lo) & (val - lo <= active_tol * (1 + np.abs(lo)))
    at_hi = np.isfinite(hi) & (hi - val <= active_tol * (1 + np.abs(hi)))
    strong_lo = at_lo & (lam < -scale)
    strong_hi = at_hi & (lam > scale)
    side = np.where(eq | strong_hi, 1, np.where(strong_lo, -1, 0))
    weak = np.flatnonzero(~eq & (at_lo | at_hi) & ~(strong_lo | strong_hi))
    return side, weak


@dataclass(frozen=True, eq=False)
class Sensitivities:
    """``dJ*/dθ`` (``dJ``), ``dw*/dθ`` (``dw``, nw × nθ), ``dλ_g*/dθ`` on the active rows, and the active set.

    ``one_sided[i]`` is ``""`` where the derivative with respect to parameter
    ``i`` is two-sided, ``"+"`` or ``"-"`` where it holds only for increasing
    or decreasing ``θ_i`` (a weakly active constraint), ``"?"`` where neither
    side can be assured.  ``dJ_direct`` is ``∇f·dw + ∂f/∂θ``, the same
    derivative by the chain rule (a consistency check on the linear solve).
    """

    names: tuple[str, ...]
    dJ: np.ndarray
    dJ_direct: np.ndarray
    dw: np.ndarray
    active: ActiveSet
    one_sided: tuple[str, ...]
    kkt_size: int
    cpu_time_s: float
    wall_time_s: float
    residual: float = field(default=0.0)


def _patterns(dnlp: DesignNLP):
    """The triplet rows and columns of the co-design NLP's ``triu(∇²L)`` and ``∂g/∂z`` (built once per NLP)."""
    cached = getattr(dnlp, "_kkt_patterns", None)
    if cached is None:
        fn = dnlp.codesign_functions()
        H_sp, J_sp = fn["hess_lag"].sparsity_out(0), fn["jac_g"].sparsity_out(1)
        cached = tuple(np.asarray(a, np.int64) for a in (*H_sp.get_triplet(), *J_sp.get_triplet()))
        dnlp._kkt_patterns = cached
    return cached


@dataclass(frozen=True)
class ExtraParameter:
    """A parameter outside ``θ`` (one that changes the NLP's structure, e.g. the duration), given by the
    derivatives of the NLP's functions at the optimum: ``∂f/∂p``, ``∂g/∂p`` and ``∂(∇_w L)/∂p``."""

    name: str
    df: float
    dg: np.ndarray
    dgrad_L: np.ndarray


def sensitivities(dnlp: DesignNLP, w, theta, lam_g, lam_x, *, names=None, active_tol: float = ACTIVE_TOL,
                  lam_tol: float = LAM_TOL, extra: tuple[ExtraParameter, ...] = ()) -> Sensitivities:
    """The sensitivities of the solution ``(w, λ_g, λ_x)`` of ``dnlp``'s fixed-design NLP at ``theta``.

    ``extra`` parameters follow ``θ``'s in every output (``dJ``, ``dw``, ``one_sided``, ``names``).
    """
    t0, c0 = time.perf_counter(), time.process_time()
    nw, nth = dnlp.nw, dnlp.nth
    z = np.r_[np.asarray(w, float).ravel(), np.asarray(theta, float).ravel()]
    lam_g, lam_x = np.asarray(lam_g, float).ravel(), np.asarray(lam_x, float).ravel()
    fn = dnlp.codesign_functions()
    Hr, Hc, Jr, Jc = _patterns(dnlp)
    _, gf = fn["grad_f"](z, ca.DM(0, 1))
    g, J = fn["jac_g"](z, ca.DM(0, 1))
    Hv = np.array(fn["hess_lag"](z, ca.DM(0, 1), 1.0, lam_g).nonzeros())
    Jv = np.array(J.nonzeros())
    gf, g = np.asarray(gf, float).ravel(), np.asarray(g, float).ravel()
    big = float(max(np.max(np.abs(lam_g), initial=0.0), np.max(np.abs(lam_x), initial=0.0)))
    side_g, weak_g = classify(g, dnlp.lbg, dnlp.ubg, lam_g, active_tol=active_tol, lam_tol=lam_tol, lam_scale=big)
    side_x, weak_x = classify(w, dnlp.lbx, dnlp.ubx, lam_x, active_tol=active_tol, lam_tol=lam_tol, lam_scale=big)
    active = ActiveSet(side_g, side_x, weak_g, weak_x)
    on_th = Jc >= nw
    dJ = gf[nw:] + np.bincount(Jc[on_th] - nw, Jv[on_th] * lam_g[Jr[on_th]], minlength=nth)
    # the KKT system on the active set: free variables first, then the active rows
    free = side_x == 0
    nf = int(free.sum())
    col = np.full(nw + nth, -1, np.int64)
    col[:nw][free] = np.arange(nf)
    act = side_g != 0
    row = np.full(g.size, -1, np.int64)
    row[act] = nf + np.arange(int(act.sum()))
    n = nf + int(act.sum())
    rhs = np.zeros((n, nth + len(extra)))
    for k, e in enumerate(extra):
        rhs[:nf, nth + k] = -np.asarray(e.dgrad_L, float)[free]
        rhs[nf:, nth + k] = -np.asarray(e.dg, float)[act]
    dJ = np.r_[dJ, [e.df + float(np.asarray(e.dg, float) @ lam_g) for e in extra]]
    hw = (Hc < nw) & (col[Hr] >= 0) & (col[np.minimum(Hc, nw - 1)] >= 0)
    off = hw & (Hr != Hc)
    cross = (Hc >= nw) & (Hr < nw) & (col[Hr] >= 0)
    np.add.at(rhs, (col[Hr[cross]], Hc[cross] - nw), -Hv[cross])
    jw = (Jc < nw) & (row[Jr] >= 0) & (col[np.minimum(Jc, nw - 1)] >= 0)
    jt = on_th & (row[Jr] >= 0)
    np.add.at(rhs, (row[Jr[jt]], Jc[jt] - nw), -Jv[jt])
    K = sps.coo_matrix((np.r_[Hv[hw], Hv[off], Jv[jw], Jv[jw]],
                        (np.r_[col[Hr[hw]], col[Hc[off]], row[Jr[jw]], col[Jc[jw]]],
                         np.r_[col[Hc[hw]], col[Hr[off]], col[Jc[jw]], row[Jr[jw]]])), shape=(n, n)).tocsc()
    try:
        sol = spla.splu(K).solve(rhs) if rhs.shape[1] else np.zeros((n, 0))
    except RuntimeError as exc:  # SuperLU: "Factor is exactly singular"
        raise SensitivityError(f"the KKT matrix on the active set ({n - nf} active rows, {nw - nf} "
                               f"variables at a bound) is singular: {exc}") from None
    residual = float(np.max(np.abs(K @ sol - rhs))) if rhs.shape[1] else 0.0
    dw = np.zeros((nw, rhs.shape[1]))
    dw[free] = sol[:nf]
    dJ_direct = gf[:nw] @ dw + np.r_[gf[nw:], [e.df for e in extra]]
    dg_extra = np.column_stack([np.asarray(e.dg, float) for e in extra]) if extra else np.zeros((g.size, 0))
    one_sided = _sides(weak_g, weak_x, dnlp, g, w, (Jr, Jc, Jv), dw, dg_extra) if (weak_g.size or weak_x.size) \
        else ("",) * dw.shape[1]
    names = tuple(names) if names is not None else tuple(p.name for p in dnlp.form.params)
    names = names + tuple(e.name for e in extra)
    return Sensitivities(names, dJ, dJ_direct, dw, active, one_sided, n, time.process_time() - c0,
                         time.perf_counter() - t0, residual)


def _sides(weak_g, weak_x, dnlp, g, w, J_triplets, dw, dg_extra) -> tuple[str, ...]:
    """For each parameter, the side on which the derivative (weak constraints left inactive) stays feasible."""
    Jr, Jc, Jv = J_triplets
    J = sps.csr_matrix((Jv, (Jr, Jc)), shape=(g.size, dnlp.nw + dnlp.nth))
    Jw, Jth = J[:, :dnlp.nw], sps.hstack([J[:, dnlp.nw:], sps.csr_matrix(dg_extra)]).tocsr()
    out = []
    for i in range(dw.shape[1]):
        rates = []  # d(slack)/dθ_i of each weak constraint: the step keeps it feasible where the slack grows
        if weak_g.size:
            dg = Jw[weak_g] @ dw[:, i] + Jth[weak_g][:, i].toarray().ravel()
            at_hi = np.abs(dnlp.ubg[weak_g] - g[weak_g]) < np.abs(g[weak_g] - dnlp.lbg[weak_g])
            rates += list(np.where(at_hi, -dg, dg))
        if weak_x.size:
            at_hi = np.abs(dnlp.ubx[weak_x] - w[weak_x]) < np.abs(w[weak_x] - dnlp.lbx[weak_x])
            rates += list(np.where(at_hi, -dw[weak_x, i], dw[weak_x, i]))
        rates = np.asarray(rates)
        tol = 1e-9 * (1 + np.max(np.abs(dw[:, i])))
        rates = rates[np.abs(rates) > tol]  # a weak constraint the step does not move leaves both sides valid
        if not rates.size:
            out.append("")
        elif np.all(rates > 0):
            out.append("+")
        elif np.all(rates < 0):
            out.append("-")
        else:
            out.append("?")
    return tuple(out)
