"""The Hermite–Simpson NLP written stage by stage, for a structure-exploiting solver (FATROP).

FATROP solves an optimal-control NLP by a Riccati recursion over stages,
O(N) in the horizon with small dense blocks, where IPOPT + MUMPS factorises
the whole KKT matrix.  It needs the NLP in *stage form*:

* variables ``w_s = [x_0, u_0, x_1, u_1, ..., x_N, u_N]``;
* constraints, stage by stage: ``x_k+1 − F_k(x_k, u_k)`` (the gap-closing
  rows, the coefficient of ``x_k+1`` exactly the identity), then the
  stage's own rows, which read ``x_k, u_k`` only;
* a Lagrangian Hessian without a block coupling two stages.

The compressed Hermite–Simpson grid (:mod:`.collocation`) is not in that
form: a midpoint reads both nodes of its interval, and the ``q`` defect reads
``v_k+1``.  Here each stage is one interval::

    x_k = [q_k, v_k, a_k]                      (3 nc)
    u_k = [tau_k, a_k+½, tau_k+½, d_k]         (nt + nc + nt + nc; u_N = [tau_N])

with ``d_k`` a copy of ``a_k+1``.  The gap rows, equivalent to the two
defects given ``d_k = a_k+1``, are::

    q_k+1 − (q_k + h v_k + h²/6 (a_k + 2 a_k+½))
    v_k+1 − (v_k + h/6 (a_k + 4 a_k+½ + d_k))
    a_k+1 − d_k

and every linear row of the grid (a midpoint sample, a boundary condition
between nodes) that reads node ``k+1`` is rewritten in stage ``k``'s
variables by the same three maps, so it holds the same values wherever the
gaps are closed.  The pointwise Function, the quadrature weights and the
bounds are the grid's own; :class:`StagedNLP` keeps the maps between the
grid's ``w`` and ``w_s`` and orders the constraints as FATROP reads them.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import casadi as ca
import numpy as np
import scipy.sparse as sps
from scipy.sparse.linalg import spsolve

from equipoise.errors import UnsupportedSolverError
from equipoise.prediction.collocation import HermiteSimpsonGrid
from equipoise.prediction.nlp import StructuredNLP


@dataclass(frozen=True, eq=False)
class StagedNLP:
    """A Hermite–Simpson formulation's NLP in stage form (see the module docstring).

    ``nlp``: the :class:`StructuredNLP` in ``w_s``, its constraints in stage
    order (``g_s = g_struct[order]``, ``g_struct = [A_s w_s; vec R]``);
    ``to_grid``: ``w = to_grid @ w_s``; ``from_grid``: ``w_s = from_grid @ w``;
    ``nx, nu, ng``: FATROP's stage sizes; ``lbg, ubg``: bounds of ``g_s``.
    """

    nlp: StructuredNLP
    to_grid: sps.csr_matrix
    from_grid: sps.csr_matrix
    nx: list[int]
    nu: list[int]
    ng: list[int]
    lbg: np.ndarray
    ubg: np.ndarray
    lbx: np.ndarray
    ubx: np.ndarray

    @property
    def N(self) -> int:
        return len(self.nx) - 1


class _Index:
    """Where each of the grid's variables sits in ``w_s``, and the three maps for node ``k+1``."""

    def __init__(self, grid: HermiteSimpsonGrid):
        self.g = grid
        nc, nt = grid.sizes.nc, grid.sizes.n_torques
        self.nc, self.nt, self.N = nc, nt, grid.N
        self.nx, self.nu_mid = 3 * nc, nt + grid.nm + nc
        self.stage_len = self.nx + self.nu_mid
        self.nws = self.stage_len * grid.N + self.nx + nt

    def off(self, k: int) -> int:
        return k * self.stage_len

    def node(self, k: int, j: int) -> int:
        return self.off(k) + j  # [q, v, a] then tau: the grid's node order

    def mid(self, k: int, j: int) -> int:
        return self.off(k) + self.nx + self.nt + j

    def copy(self, k: int, i: int) -> int:
        return self.off(k) + self.nx + self.nt + self.g.nm + i

    def locate(self, idx: int) -> tuple[str, int, int]:
        g = self.g
        n_nodes = g.nz * (g.N + 1)
        if idx < n_nodes:
            return "node", idx // g.nz, idx % g.nz
        return "mid", (idx - n_nodes) // g.nm, (idx - n_nodes) % g.nm

    def in_stage(self, idx: int, k: int) -> list[tuple[int, float]]:
        """The grid's variable ``idx`` as ``[(staged index, coefficient)]`` in stage ``k``."""
        kind, kk, j = self.locate(idx)
        if kind == "mid" or kk == k:
            return [(self.mid(kk, j) if kind == "mid" else self.node(kk, j), 1.0)]
        nc, h = self.nc, self.g.h
        blk, i = divmod(j, nc)
        if blk == 2:  # a_k+1 = d_k
            return [(self.copy(k, i), 1.0)]
        if blk == 1:  # v_k+1 = v_k + h/6 (a_k + 4 a_m + d_k)
            return [(self.node(k, nc + i), 1.0), (self.node(k, 2 * nc + i), h / 6),
                    (self.mid(k, i), 4 * h / 6), (self.copy(k, i), h / 6)]
        if blk == 0:  # q_k+1 = q_k + h v_k + h²/6 (a_k + 2 a_m)
            return [(self.node(k, i), 1.0), (self.node(k, nc + i), h), (self.node(k, 2 * nc + i), h * h / 6),
                    (self.mid(k, i), 2 * h * h / 6)]
        raise UnsupportedSolverError("a row reads a torque of the next node")

    def stage_of(self, cols: np.ndarray) -> int:
        ks = []
        for c in cols:
            kind, k, _ = self.locate(int(c))
            ks.append(k)
        return min(ks) if ks else 0

    def rewrite(self, M: sps.csr_matrix) -> tuple[sps.csr_matrix, np.ndarray]:
        """Each row of ``M`` (over the grid's ``w``) in its stage's variables; and each row's stage."""
        M = sps.csr_matrix(M)
        R, C, V, stages = [], [], [], np.zeros(M.shape[0], int)
        for r in range(M.shape[0]):
            cols, vals = M.indices[M.indptr[r]:M.indptr[r + 1]], M.data[M.indptr[r]:M.indptr[r + 1]]
            k = self.stage_of(cols)
            stages[r] = k
            for c, v in zip(cols, vals):
                kind, kk, _ = self.locate(int(c))
                if not (kk == k or (kind == "node" and kk == k + 1)):
                    raise UnsupportedSolverError("a row reads more than one interval")
                for cs, coef in self.in_stage(int(c), k):
                    R.append(r), C.append(cs), V.append(v * coef)
        out = sps.coo_matrix((V, (R, C)), shape=(M.shape[0], self.nws)).tocsr()
        out.sum_duplicates()
        return out, stages

    def gaps(self) -> sps.csr_matrix:
        """``3 nc`` gap rows per interval, in stage order."""
        R, C, V = [], [], []
        nc = self.nc
        for k in range(self.N):
            for blk in range(3):
                for i in range(nc):
                    r = 3 * nc * k + blk * nc + i
                    R.append(r), C.append(self.node(k + 1, blk * nc + i)), V.append(1.0)
                    for cs, coef in self.in_stage(self.g.iz(k + 1, blk * nc + i), k):
                        R.append(r), C.append(cs), V.append(-coef)
        return sps.coo_matrix((V, (R, C)), shape=(3 * nc * self.N, self.nws)).tocsr()

    def selection(self) -> tuple[sps.csr_matrix, sps.csr_matrix]:
        """``(to_grid, from_grid)``."""
        g = self.g
        rows, cols = [], []
        for idx in range(g.nw):
            kind, k, j = self.locate(idx)
            rows.append(idx), cols.append(self.mid(k, j) if kind == "mid" else self.node(k, j))
        to_grid = sps.coo_matrix((np.ones(g.nw), (rows, cols)), shape=(g.nw, self.nws)).tocsr()
        F = sps.lil_matrix((self.nws, g.nw))
        for idx, c in zip(rows, cols):
            F[c, idx] = 1.0
        for k in range(self.N):
            for i in range(self.nc):
                F[self.copy(k, i), g.iz(k + 1, 2 * self.nc + i)] = 1.0
        return to_grid, F.tocsr()


def staged(form) -> StagedNLP:
    """The stage form of a Hermite–Simpson ``form``; :class:`~equipoise.errors.UnsupportedSolverError` if none."""
    grid = form.grid
    if not isinstance(grid, HermiteSimpsonGrid):
        raise UnsupportedSolverError(f"solver 'fatrop' needs a Hermite–Simpson transcription, not {form.transcription.name}")
    if form.defects.shape[0] != grid.defects.shape[0]:
        raise UnsupportedSolverError("solver 'fatrop' does not take the midpoint-control rows "
                                     "(interpolate_controls=True); use IPOPT")
    ix = _Index(grid)
    nc, nt, N = ix.nc, ix.nt, ix.N
    T_old = form._targets[0]
    vals = form._targets[1]
    T_s, t_stage = ix.rewrite(T_old)
    Phi_s, _ = ix.rewrite(grid.Phi)
    G = ix.gaps()
    A_s = sps.vstack([G, T_s], format="csr")
    nr, S = form.point.size1_out(0), grid.times.size
    nG = G.shape[0]
    # constraint order: for each stage, its gaps, its targets, its samples' pointwise rows
    order, ng = [], []
    lb_struct = np.r_[np.zeros(nG), vals, np.tile(form.bounds_g[0][-nr:] if nr else [], S)]
    ub_struct = np.r_[np.zeros(nG), vals, np.tile(form.bounds_g[1][-nr:] if nr else [], S)]
    base_R = A_s.shape[0]
    for k in range(N + 1):
        if k < N:
            order += list(range(3 * nc * k, 3 * nc * (k + 1)))
        own = [nG + i for i in np.flatnonzero(t_stage == k)]
        samples = [2 * k] if k == N else [2 * k, 2 * k + 1]
        own += [base_R + s * nr + r for s in samples for r in range(nr)]
        order += own
        ng.append(len(own))
    order = np.asarray(order, int)
    nlp = StructuredNLP(form.point, Phi_s, grid.weights, A_s, row_order=order)
    to_grid, from_grid = ix.selection()
    lbx_g, ubx_g = form.bounds_x
    lbx, ubx = np.full(ix.nws, -np.inf), np.full(ix.nws, np.inf)
    sel = to_grid.tocoo()
    lbx[sel.col], ubx[sel.col] = lbx_g[sel.row], ubx_g[sel.row]
    return StagedNLP(nlp, to_grid, from_grid, [ix.nx] * (N + 1), [ix.nu_mid] * N + [nt], ng,
                     lb_struct[order], ub_struct[order], lbx, ubx)


def fatrop_solver(st: StagedNLP, options: dict, *, name: str = "predict_fatrop") -> ca.Function:
    """FATROP on ``st`` with the structured derivatives (``options``: FATROP's own, e.g. ``tol``).

    CasADi's FATROP interface takes no ``grad_f``/``jac_g``/``hess_lag``
    options; the structured Functions are handed over through its function
    cache, under the names and signatures it would create itself.
    """
    nlp = st.nlp
    w, p, f, g = nlp.expressions
    d = nlp.derivatives_full_hessian
    lam_f, lam_g = ca.MX.sym("lam_f"), ca.MX.sym("lam_g", nlp.ng)
    _, grad = d["grad_f"](w, p)
    _, J = d["jac_g"](w, p)
    H = d["hess_lag"](w, p, lam_f, lam_g)
    cache = {
        "nlp_grad_f": ca.Function("nlp_grad_f", [w, p], [grad], ["x", "p"], ["grad_f_x"]),
        "nlp_jac_g": d["jac_g"],
        "nlp_hess_l": ca.Function("nlp_hess_l", [w, p, lam_f, lam_g], [lam_f * grad + ca.mtimes(J.T, lam_g), H],
                                  ["x", "p", "lam_f", "lam_g"], ["grad_gamma_x", "hess_gamma_x_x"]),
    }
    opts = {"structure_detection": "manual", "N": st.N, "nx": st.nx, "nu": st.nu, "ng": st.ng,
            "print_time": False, "cache": cache, "fatrop": dict(options)}
    return ca.nlpsol(name, "fatrop", {"x": w, "p": p, "f": f, "g": g}, opts)


def grid_multipliers(form, st: StagedNLP, w, lam_x, lam_gs, p) -> np.ndarray:
    """The grid NLP's ``lam_g`` (defects, targets, pointwise) at a solution of the stage form.

    The targets and the pointwise rows are the same constraints in both forms,
    so their multipliers carry over; the defects' multipliers are the least-
    squares solution of the grid NLP's stationarity, ``Dᵀ λ_D = −(∇f + Tᵀ λ_T
    + J_Rᵀ λ_R + λ_x)`` (``D`` has full row rank).
    """
    nlp_g = form.nlp
    nG = st.nlp.A.shape[0] - (nlp_g.A.shape[0] - form.grid.defects.shape[0])
    struct = np.asarray(lam_gs, float)[st.nlp._row_position]
    nd = form.grid.defects.shape[0]
    lam = np.r_[np.zeros(nd), struct[nG:]]
    d = nlp_g.derivatives
    grad = np.asarray(d["grad_f"](w, p)[1], float).ravel()
    J = _to_scipy(d["jac_g"](w, p)[1])
    rhs = -(grad + J.T @ lam + np.asarray(lam_x, float))
    D = sps.csr_matrix(form.grid.defects)
    lam[:nd] = spsolve((D @ D.T).tocsc(), D @ rhs)
    return lam


def _to_scipy(M: ca.DM) -> sps.csc_matrix:
    sp = M.sparsity()
    return sps.csc_matrix((np.asarray(M.nonzeros(), float), np.asarray(sp.row()), np.asarray(sp.colind())),
                          shape=(M.size1(), M.size2()))
