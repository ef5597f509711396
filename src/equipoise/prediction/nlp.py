"""Structured NLPs: a linear sampling of the decision vector and one pointwise Function.

Every transcription in :mod:`equipoise.prediction` writes its NLP in one form::

    min_w   f(w) = Σ_j c_j ℓ(y_j, p_j)
    s.t.    lb_A ≤ A w ≤ ub_A                        (linear: defects, boundary conditions, waypoints)
            lb_r ≤ r(y_j, p_j) ≤ ub_r,  j = 0..S-1   (pointwise: dynamics, path constraints)
            lbx ≤ w ≤ ubx
    with    y_j = Φ_j w                              (the sample values at time t_j)

``y_j`` holds the coordinates, rates and accelerations (and, for direct
collocation, the torques) at sample ``j``.  The transcriptions make every
sample value *linear* in the decision vector ``w`` (accelerations are
decision variables, midpoints are Hermite interpolants, B-spline values are
basis combinations), so all nonlinearity sits in one small ``SX`` Function
``point(y, p) -> (r, ℓ)`` mapped over the samples, and the exact derivatives
are constant sparse maps of its pointwise derivatives:

* ``∇f = Φᵀ vec(c_j ∇_y ℓ_j)``;
* ``∂g/∂w = [A; blockdiag(∂r_j/∂y) Φ]``;
* ``∇²L = Φᵀ blockdiag(∇²_y (σ c_j ℓ_j + λ_jᵀ r_j)) Φ`` (the linear rows add nothing).

The assembly matrices (from the pointwise nonzeros to the global nonzeros)
are computed once with SciPy; at each IPOPT call CasADi evaluates the mapped
pointwise derivatives and one sparse product.  Nothing is unrolled per node
and nothing is expanded: building is fast, and so is every evaluation.
:func:`check_derivatives` compares the structured derivatives against
CasADi's automatic ones on the same NLP.

Constraint vector: ``g = [A w; vec(R)]`` with ``R = [r(y_0, p_0), ..., r(y_{S-1}, p_{S-1})]``
(sample-major: the ``nr`` rows of sample 0, then sample 1, ...).
Parameter vector: ``p = vec(P)``, ``P`` is ``n_param × S`` (sample-major).

``row_order`` (optional, default: the order above) permutes the constraints:
``g = [A w; vec(R)][row_order]``, for a solver that reads them in another
order (FATROP reads them stage by stage, :mod:`.stages`); the multipliers
``lam_g`` then follow the same order.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import casadi as ca
import numpy as np
import scipy.sparse as sps


def to_dm(A: sps.spmatrix) -> ca.DM:
    """A SciPy sparse matrix as a CasADi ``DM`` with the same sparsity."""
    A = sps.csc_matrix(A)
    A.sort_indices()
    sp = ca.Sparsity(A.shape[0], A.shape[1], A.indptr.tolist(), A.indices.tolist())
    return ca.DM(sp, A.data.tolist())


def _pattern_keys(rows: np.ndarray, cols: np.ndarray, nrow: int) -> np.ndarray:
    return cols.astype(np.int64) * nrow + rows.astype(np.int64)


@dataclass(frozen=True)
class _Assembly:
    """Global sparsity and the map ``global_nz = T @ block_nz (+ const)``."""

    sparsity: ca.Sparsity
    T: ca.DM
    const: ca.DM | None


def _assemble(nrow: int, ncol: int, rows, cols, vals, src, n_src, const=None) -> _Assembly:
    """Global pattern of entries ``(rows, cols)`` whose values are ``Σ vals · block_nz[src]``.

    ``const = (rows, cols, vals)`` adds constant entries (the linear rows).
    """
    rows, cols = np.asarray(rows, np.int64), np.asarray(cols, np.int64)
    all_r, all_c = rows, cols
    if const is not None:
        all_r, all_c = np.r_[rows, const[0]], np.r_[cols, const[1]]
    keys = np.unique(_pattern_keys(all_r, all_c, nrow))  # sorted: column-major order
    pc, pr = keys // nrow, keys % nrow
    colind = np.searchsorted(pc, np.arange(ncol + 1))
    sp = ca.Sparsity(nrow, ncol, colind.tolist(), pr.tolist())
    pos = np.searchsorted(keys, _pattern_keys(rows, cols, nrow))
    T = sps.coo_matrix((vals, (pos, src)), shape=(keys.size, n_src))
    cvec = None
    if const is not None and len(const[0]):
        cpos = np.searchsorted(keys, _pattern_keys(np.asarray(const[0]), np.asarray(const[1]), nrow))
        cvec = np.zeros(keys.size)
        np.add.at(cvec, cpos, const[2])
        cvec = ca.DM(cvec)
    return _Assembly(sp, to_dm(T), cvec)


def _row_pairs(Pa: sps.csr_matrix, Pb: sps.csr_matrix):
    """For each row j, every pair of a nonzero of ``Pa[j]`` with one of ``Pb[j]``.

    Returns ``(j, col_a, col_b, val_a * val_b)`` arrays.
    """
    la, lb = np.diff(Pa.indptr), np.diff(Pb.indptr)
    row_of_a = np.repeat(np.arange(Pa.shape[0]), la)
    rep = lb[row_of_a]
    total = int(rep.sum())
    a_entry = np.repeat(np.arange(Pa.nnz), rep)
    first = np.repeat(np.cumsum(rep) - rep, rep)
    b_entry = np.repeat(Pb.indptr[row_of_a], rep) + (np.arange(total) - first)
    return (row_of_a[a_entry], Pa.indices[a_entry], Pb.indices[b_entry], Pa.data[a_entry] * Pb.data[b_entry])


@dataclass(frozen=True, eq=False)
class StructuredNLP:
    """An NLP in the structured form of the module docstring.

    ``point(y, p) -> (r, l)`` is an ``SX`` Function; ``Phi`` has ``ny * S``
    rows (sample-major), ``A`` the linear rows, ``c`` the ``S`` quadrature
    weights of the objective.
    """

    point: ca.Function
    Phi: sps.csr_matrix
    c: np.ndarray
    A: sps.csr_matrix
    row_order: np.ndarray | None = None

    @cached_property
    def _row_position(self) -> np.ndarray:
        """Where each row of ``[A w; vec(R)]`` lands in ``g``."""
        if self.row_order is None:
            return np.arange(self.ng)
        pos = np.empty(self.ng, np.int64)
        pos[np.asarray(self.row_order, np.int64)] = np.arange(self.ng)
        return pos

    @property
    def ny(self) -> int:
        return self.point.size1_in(0)

    @property
    def n_param(self) -> int:
        return self.point.size1_in(1)

    @property
    def nr(self) -> int:
        return self.point.size1_out(0)

    @property
    def S(self) -> int:
        return self.c.size

    @property
    def nw(self) -> int:
        return self.Phi.shape[1]

    @property
    def ng(self) -> int:
        return self.A.shape[0] + self.nr * self.S

    @cached_property
    def _pointwise(self):
        y, p = ca.SX.sym("y", self.ny), ca.SX.sym("p", self.n_param)
        r, ell = self.point(y, p)
        ry = ca.jacobian(r, y)
        ly = ca.gradient(ell, y)
        sigma, lam = ca.SX.sym("sigma"), ca.SX.sym("lam", self.nr)
        H = ca.hessian(sigma * ell + ca.dot(lam, r), y)[0]
        H = ca.sparsify(H)
        jac = ca.Function("point_jac", [y, p], [ca.vertcat(*ry.nonzeros()) if ry.nnz() else ca.SX(0, 1)])
        grad = ca.Function("point_grad", [y, p], [ly])
        hess = ca.Function("point_hess", [y, p, sigma, lam], [ca.vertcat(*H.nonzeros()) if H.nnz() else ca.SX(0, 1)])
        return ry.sparsity(), H.sparsity(), jac, grad, hess

    def _block_rows(self, b: int) -> sps.csr_matrix:
        """``S × nw``: row ``j`` is the row of ``Phi`` giving entry ``b`` of ``y_j``."""
        return self.Phi[np.arange(self.S) * self.ny + b]

    @cached_property
    def _jac_assembly(self) -> _Assembly:
        sp_ry = self._pointwise[0]
        rr, cc = sp_ry.get_triplet()
        nnz, nl, S = len(rr), self.A.shape[0], self.S
        R, C, V, SRC = [], [], [], []
        for e, (a, b) in enumerate(zip(rr, cc)):
            P = self._block_rows(b).tocoo()
            R.append(nl + P.row * self.nr + a)
            C.append(P.col)
            V.append(P.data)
            SRC.append(P.row * nnz + e)
        A = self.A.tocoo()
        cat = (lambda xs: np.concatenate(xs) if xs else np.zeros(0, np.int64))
        pos = self._row_position
        return _assemble(self.ng, self.nw, pos[cat(R).astype(np.int64)], cat(C), cat(V), cat(SRC).astype(np.int64),
                         nnz * S, const=(pos[A.row], A.col, A.data))

    @cached_property
    def _hess_assembly(self) -> _Assembly:
        return self._hess_pattern(upper=True)

    @cached_property
    def _hess_assembly_full(self) -> _Assembly:
        return self._hess_pattern(upper=False)

    def _hess_pattern(self, *, upper: bool) -> _Assembly:
        sp_h = self._pointwise[1]
        rr, cc = sp_h.get_triplet()
        nnz = len(rr)
        R, C, V, SRC = [], [], [], []
        blocks = {}
        for e, (a, b) in enumerate(zip(rr, cc)):
            Pa = blocks.setdefault(a, self._block_rows(a).tocsr())
            Pb = blocks.setdefault(b, self._block_rows(b).tocsr())
            j, c1, c2, v = _row_pairs(Pa, Pb)
            keep = c1 <= c2 if upper else np.ones(c1.size, bool)  # IPOPT reads the upper triangle
            R.append(c1[keep]), C.append(c2[keep]), V.append(v[keep]), SRC.append(j[keep] * nnz + e)
        cat = (lambda xs: np.concatenate(xs) if xs else np.zeros(0))
        return _assemble(self.nw, self.nw, cat(R), cat(C), cat(V), cat(SRC).astype(np.int64), nnz * self.S)

    # -- the NLP functions -------------------------------------------------------
    @cached_property
    def _symbols(self):
        return ca.MX.sym("w", self.nw), ca.MX.sym("p", self.n_param * self.S)

    def _Y(self, w):
        return ca.reshape(ca.mtimes(to_dm(self.Phi), w), self.ny, self.S)

    def _P(self, p):
        return ca.reshape(p, self.n_param, self.S)

    @cached_property
    def expressions(self):
        """``(w, p, f, g)`` as MX, for nlpsol (and for the automatic-derivative check)."""
        w, p = self._symbols
        Rm, Lm = self.point.map(self.S)(self._Y(w), self._P(p))
        f = ca.densify(ca.mtimes(Lm, ca.DM(self.c)))
        g = ca.densify(ca.vertcat(ca.mtimes(to_dm(self.A), w), ca.vec(Rm)))
        if self.row_order is not None:
            g = g[[int(i) for i in self.row_order]]
        return w, p, f, g

    @cached_property
    def derivatives(self) -> dict[str, ca.Function]:
        """The structured ``grad_f``, ``jac_g`` and ``hess_lag`` Functions (nlpsol's signatures)."""
        return self._derivatives(False)

    @cached_property
    def derivatives_full_hessian(self) -> dict[str, ca.Function]:
        """:attr:`derivatives` with ``hess_lag`` giving both triangles of ``∇²L`` (for solvers other than IPOPT)."""
        return self._derivatives(False, full=True)

    @cached_property
    def compiled_derivatives(self) -> dict[str, ca.Function]:
        """:attr:`derivatives` with the pointwise Jacobian and Hessian in generated C (the codegen cache)."""
        return self._derivatives(True)

    def _derivatives(self, compiled: bool, full: bool = False) -> dict[str, ca.Function]:
        w, p, f, g = self.expressions
        _, _, jac, grad, hess = self._pointwise
        if compiled:  # the two large ones; the gradient of the integrand is a few instructions
            from equipoise.codegen.cache import compiled as to_c

            jac, hess = to_c(jac), to_c(hess)
        Y, P = self._Y(w), self._P(p)
        c_row = ca.DM(self.c.reshape(1, -1))
        LY = grad.map(self.S)(Y, P)
        gf = ca.mtimes(to_dm(self.Phi.T), ca.vec(LY * ca.repmat(c_row, self.ny, 1)))
        grad_f = ca.Function("nlp_grad_f", [w, p], [f, gf], ["x", "p"], ["f", "grad_f_x"])
        ja = self._jac_assembly
        nz = ca.mtimes(ja.T, ca.vec(jac.map(self.S)(Y, P)))
        if ja.const is not None:
            nz = nz + ja.const
        jac_g = ca.Function("nlp_jac_g", [w, p], [g, ca.MX(ja.sparsity, nz)], ["x", "p"], ["g", "jac_g_x"])
        lam_f, lam_g = ca.MX.sym("lam_f"), ca.MX.sym("lam_g", self.ng)
        pt_rows = self._row_position[self.A.shape[0]:]
        lam_pt = ca.reshape(lam_g[[int(i) for i in pt_rows]] if self.row_order is not None
                            else lam_g[self.A.shape[0]:], self.nr, self.S)
        ha = self._hess_assembly_full if full else self._hess_assembly
        hnz = ca.mtimes(ha.T, ca.vec(hess.map(self.S)(Y, P, lam_f * c_row, lam_pt)))
        hess_lag = ca.Function("nlp_hess_l", [w, p, lam_f, lam_g], [ca.MX(ha.sparsity, hnz)],
                               ["x", "p", "lam_f", "lam_g"], ["hess_gamma_x_x" if full else "triu_hess_gamma_x_x"])
        return {"grad_f": grad_f, "jac_g": jac_g, "hess_lag": hess_lag}

    def solver(self, options: dict, *, name: str = "predict", structured: bool = True,
               compiled: bool = False) -> ca.Function:
        """An IPOPT ``nlpsol`` for this NLP; ``structured=False`` lets CasADi differentiate instead;
        ``compiled=True`` evaluates the pointwise derivatives in generated C."""
        w, p, f, g = self.expressions
        opts = dict(options)
        if structured:
            opts.update(self.compiled_derivatives if compiled else self.derivatives)
        return ca.nlpsol(name, "ipopt", {"x": w, "p": p, "f": f, "g": g}, opts)


def check_derivatives(nlp: StructuredNLP, w, p, lam_f: float, lam_g) -> dict[str, float]:
    """Largest absolute difference between the structured and CasADi's automatic derivatives."""
    wx, px, f, g = nlp.expressions
    auto_grad = ca.Function("ag", [wx, px], [ca.gradient(f, wx)])
    auto_jac = ca.Function("aj", [wx, px], [ca.jacobian(g, wx)])
    lf, lg = ca.MX.sym("lf"), ca.MX.sym("lg", nlp.ng)
    auto_hess = ca.Function("ah", [wx, px, lf, lg], [ca.triu(ca.hessian(lf * f + ca.dot(lg, g), wx)[0])])
    d = nlp.derivatives
    out = {}
    gs = np.asarray(d["grad_f"](w, p)[1]).ravel()
    out["grad_f"] = float(np.max(np.abs(gs - np.asarray(auto_grad(w, p)).ravel())))
    Js = d["jac_g"](w, p)[1]
    out["jac_g"] = float(np.max(np.abs(np.asarray(ca.densify(Js)) - np.asarray(ca.densify(auto_jac(w, p))))))
    Hs = d["hess_lag"](w, p, lam_f, lam_g)
    out["hess_lag"] = float(np.max(np.abs(np.asarray(ca.densify(Hs)) -
                                          np.asarray(ca.densify(auto_hess(w, p, lam_f, lam_g))))))
    return out
