"""Co-simulation schemes: how one macro step exchanges the records and steps the subsystems.

Every scheme is one generic macro step (:meth:`CouplingScheme.macro_step`)
with a few hooks.  A macro step from ``T_n`` to ``T_{n+1} = T_n + H``:

1. the body steps with its input ``W(σ)``, a polynomial through past
   exchanged wrenches (nodes ``0, −1, …``) and, for the schemes that iterate,
   a guess ``W^(k)`` of the wrench at the end (node ``1``);
2. the body's output at ``T_{n+1}`` is its site kinematics ``K' = kin(x_p',
   W_end)``, where ``W_end`` is its own input's value at ``σ = 1``
   (explicit schemes thus *lag* the algebraic loop: the site acceleration
   depends on the wrench at the same instant);
3. each item steps with its input ``K(σ)``: past kinematics, plus ``K'`` at
   node ``1`` for Gauss–Seidel ordering (body first, as in the thesis);
4. each item outputs its wrench ``W' = wrench(x_e', K')``; the interface
   residual is ``r = W' − W_end`` (zero when the exchange is consistent);
5. schemes that iterate update ``W_end`` from ``r`` and repeat 1–4 from the
   macro step's initial states (rollback is free: the step is a pure
   function of ``z``).

The master's packed state is the plant part (:mod:`.interface`) followed by
the last ``depth = p + 1`` exchanged records, newest first::

    z = [ plant | W_n, W_{n-1}, …, W_{n-p} (6E each) | K_n, …, K_{n-p} (24E each) ]

and the macro step is ONE ``casadi.Function`` ``(z, tau, H) -> (z_next,
diag)``, ``diag = [max|r|, max|W'|]``, ``tau`` the body's input at
:data:`~.interface.TAU_NODES` of the step (3m; a constant input repeated), looped over a whole horizon in one
call (see :mod:`.master`).  A scheme of degree ``p`` lacks history
for its first ``p`` steps: :meth:`CouplingScheme.startup_block` solves them
together, as one Function whose subsystems follow ONE degree-``p``
polynomial through the nodes ``T_0 … T_p`` (the unknown ``W_1 … W_p``
iterated ``STARTUP_PASSES`` times or more with the scheme's own update;
plain fixed point for the explicit schemes), so the start costs no order.
"""

from __future__ import annotations

from abc import ABC
from dataclasses import dataclass

import casadi as ca
import numpy as np

from equipoise.dynamics.records import KIN_SIZE, WRENCH_SIZE
from equipoise.errors import InputError
from equipoise.coupling.interface import Partition, lagrange_weights

STARTUP_PASSES = 4
ORDERINGS = ("jacobi", "gauss-seidel")


@dataclass(frozen=True)
class Plan:
    """Node sets of one macro step (integers: 1 = end of step, 0 = now, −j = j steps back)."""

    w_nodes: tuple[int, ...]     # the body's input polynomial
    k_nodes: tuple[int, ...]     # each item's input polynomial
    pred_nodes: tuple[int, ...]  # extrapolation of the first guess of W at node 1
    passes: int


class CouplingScheme(ABC):
    """Base class of every coupling scheme.

    Contract for implementers
    -------------------------
    1. ``name`` (CLI name), ``order`` (global order of the coupling error
       when the scheme is stable and, for iterative schemes, converged) and
       ``needs``: the subsystem Functions the scheme calls, from
       ``kin``/``wrench`` (every scheme), ``coupling`` (the body's ``K0`` and
       effective inverse inertia ``G = J M⁻¹ Jᵀ``) and ``feedthrough`` (the
       item's ``D = ∂W/∂[a; alpha]``).
    2. ``degree`` p of the exchanged-signal polynomials; the master keeps
       ``depth = p + 1`` past records and starts with :meth:`startup_block`.
    3. :meth:`plan` gives the node sets and the number of passes of a
       regular step; the startup block follows from ``degree``.
    4. Hooks, all symbolic (SX) and free of Python state:
       :meth:`_primary_output` (step 2 of the module docstring),
       :meth:`_equipment_output` (step 4), :meth:`_next_guess` (step 5).
    5. :meth:`loop_bound`: the largest added-mass ratio ``ρ(−DG)`` for which
       the scheme's treatment of the algebraic loop is stable (``inf`` when
       the loop is solved); the divergence diagnosis quotes it.
    6. ``tol``: ``None``, or ``(rtol, atol)`` that the final residual of every
       macro step must meet (``|r| ≤ atol + rtol·|W|``); the master raises
       :class:`~equipoise.coupling.errors.CouplingNotConvergedError` otherwise.
    """

    name: str = "scheme"
    needs: tuple[str, ...] = ("kin", "wrench")
    degree: int = 0
    passes: int = 1
    tol: tuple[float, float] | None = None

    @property
    def order(self) -> int:
        return self.degree + 1

    @property
    def depth(self) -> int:
        return self.degree + 1

    @property
    def label(self) -> str:
        return self.name

    def options(self) -> dict:
        return {"degree": self.degree, "passes": self.passes}

    @property
    def cache_key(self) -> tuple:
        """What decides this scheme's Functions: two equal schemes (``"implicit"`` resolved twice) share them."""
        return type(self), self.label, repr(sorted(self.options().items())), self.tol, self.degree, self.passes

    def plan(self) -> Plan:
        """Node sets and passes of a regular macro step."""
        p = self.degree
        nodes = tuple(range(1, -p, -1))  # 1, 0, ..., 1-p: interpolation through the end guess
        return Plan(nodes, nodes, tuple(range(0, -p - 1, -1)), self.passes)

    def loop_bound(self) -> float:
        return 1.0

    # -- hooks -------------------------------------------------------------------
    def _primary_output(self, part: Partition, x_p, W_end, tau):
        return part.primary.kin(x_p, tau, W_end), None

    def _equipment_output(self, part: Partition, x_e, K, aux):
        W = ca.vertcat(*[it.wrench(x, K[KIN_SIZE * i:KIN_SIZE * (i + 1)]) for i, (it, x) in
                         enumerate(zip(part.items, x_e))])
        return W, K

    def _next_guess(self, k: int, W_end, r, mem):
        return W_end + r, mem

    # -- the macro step ------------------------------------------------------------
    def state_size(self, part: Partition) -> int:
        return part.n_plant + self.depth * (part.nW + part.nK)

    def initial_state(self, part: Partition, x0, W0, K0) -> np.ndarray:
        """Packed ``z`` at ``t0``: plant from ``x0``, every history slot ``(W0, K0)`` (only slot 0 is read)."""
        d = self.depth
        return np.concatenate([part.plant_state(x0), np.tile(np.asarray(W0, float).reshape(-1), d),
                               np.tile(np.asarray(K0, float).reshape(-1), d)])

    def unpack(self, part: Partition, Z: np.ndarray):
        """``(plant, W_n, K_n)`` columns of packed states ``Z`` (nz × N)."""
        h = part.n_plant
        return Z[:h], Z[h:h + part.nW], Z[h + self.depth * part.nW:h + self.depth * part.nW + part.nK]

    def macro_step(self, part: Partition) -> ca.Function:
        """ONE Function ``(z, tau, H) -> (z_next, diag)``: a regular macro step."""
        return part.cached((self.cache_key, "step"), lambda: _macro_step(self, part))

    def startup_block(self, part: Partition, n: int) -> ca.Function:
        """ONE Function ``(z0, tau (3m·n: each step's input nodes), H) -> (Z (nz × n), diag (2 × n))``: the first
        ``n ≤ p`` steps together."""
        if not 1 <= n <= self.degree:
            raise ValueError(f"{self.label}: a startup block has 1..{self.degree} steps, not {n}")
        return part.cached((self.cache_key, "startup", n), lambda: _startup_block(self, part, n))


def _views(scheme, part, z):
    """Symbolic views of a packed ``z``: body and item states (with quadratures), W and K histories."""
    d, nW, nK, h0 = scheme.depth, part.nW, part.nK, part.n_plant
    Wh = [z[h0 + j * nW:h0 + (j + 1) * nW] for j in range(d)]
    Kh = [z[h0 + d * nW + j * nK:h0 + d * nW + (j + 1) * nK] for j in range(d)]
    return z[part.primary_block], [z[b] for b in part.item_blocks], Wh, Kh


def _function_name(scheme, what):
    base = "".join(ch if ch.isalnum() else "_" for ch in scheme.label).replace("__", "_")
    return f"{base}_{what}"


def _pass(scheme, part, xa_p, xa_e, W_nodes, W_end, K_nodes_of, w_nodes, k_nodes, tau, H):
    """Steps 1–4 of one pass: body step, its output, item steps, their output; returns new states and records."""
    m = part.m
    xa_p1 = part.primary_step(w_nodes)(xa_p, ca.vec(W_nodes), tau, H)
    K1, aux = scheme._primary_output(part, xa_p1[:2 * m], W_end, tau[-m:] if m else tau)  # tau at the step's end
    xa_e1 = []
    for i, it in enumerate(part.items):
        sl = slice(KIN_SIZE * i, KIN_SIZE * (i + 1))
        xa_e1.append(part.item_step(i, k_nodes)(xa_e[i], ca.vec(K_nodes_of(sl, K1[sl])), H))
    W_out, K_out = scheme._equipment_output(part, [x[:it.nx] for x, it in zip(xa_e1, part.items)], K1, aux)
    return xa_p1, xa_e1, K1, W_out, K_out


def _macro_step(scheme: CouplingScheme, part: Partition) -> ca.Function:
    plan = scheme.plan()
    S = part.sym
    z = S.sym("z", scheme.state_size(part))
    tau, H = S.sym("tau", 3 * part.m), S.sym("H")
    xa_p, xa_e, Wh, Kh = _views(scheme, part, z)

    def values(hist, nodes, end):
        return ca.horzcat(*[end if s == 1 else hist[-s] for s in nodes])

    def at_end(hist, nodes):
        return ca.mtimes(values(hist, nodes, None), ca.DM(lagrange_weights(nodes, 1.0)))

    W_end = at_end(Wh, plan.pred_nodes if 1 in plan.w_nodes else plan.w_nodes)
    wn, kn = tuple(float(s) for s in plan.w_nodes), tuple(float(s) for s in plan.k_nodes)
    mem = None
    for k in range(plan.passes):
        xa_p1, xa_e1, _, W_out, K_out = _pass(
            scheme, part, xa_p, xa_e, values(Wh, plan.w_nodes, W_end), W_end,
            lambda sl, K1: values([Kj[sl] for Kj in Kh], plan.k_nodes, K1), wn, kn, tau, H)
        r = W_out - W_end
        if k < plan.passes - 1:
            W_end, mem = scheme._next_guess(k, W_end, r, mem)
    z_next = ca.vertcat(xa_p1, *xa_e1, W_out, *Wh[:-1], K_out, *Kh[:-1])
    diag = ca.vertcat(ca.norm_inf(r), ca.norm_inf(W_out))
    return ca.Function(_function_name(scheme, "step"), [z, tau, H], [z_next, diag], ["z", "tau", "H"],
                       ["z_next", "diag"], {"cse": True})


def _startup_block(scheme: CouplingScheme, part: Partition, n: int) -> ca.Function:
    S = part.sym
    z = S.sym("z", scheme.state_size(part))
    tau, H = S.sym("tau", 3 * part.m * n), S.sym("H")  # sub-step j's input nodes: tau[3m j : 3m (j+1)]
    xa_p0, xa_e0, Wh, Kh = _views(scheme, part, z)
    W0, K0, nW, d = Wh[0], Kh[0], part.nW, scheme.depth
    Wg, Kg = [W0] * (n + 1), [K0] * (n + 1)  # node values over the block; node 0 is known
    mem = None
    passes = max(scheme.passes, STARTUP_PASSES)
    for k in range(passes):
        xa_p, xa_e, Wout, Kout, res, states = xa_p0, list(xa_e0), [W0], [K0], [], []
        for j in range(n):  # sub-step j: T_j -> T_{j+1}, nodes 0..n at σ = i - j
            rel = tuple(float(i - j) for i in range(n + 1))

            def k_nodes(sl, K1, j=j):
                return ca.horzcat(*[Kout[i][sl] if i <= j else K1 if i == j + 1 else Kg[i][sl] for i in range(n + 1)])

            tau_j = tau[3 * part.m * j:3 * part.m * (j + 1)]
            xa_p, xa_e, _, W_out, K_out = _pass(scheme, part, xa_p, xa_e, ca.horzcat(*Wg), Wg[j + 1], k_nodes,
                                                rel, rel, tau_j, H)
            Wout.append(W_out)
            Kout.append(K_out)
            res.append(W_out - Wg[j + 1])
            states.append(ca.vertcat(xa_p, *xa_e))
        if k < passes - 1:
            Wv, mem = scheme._next_guess(k, ca.vertcat(*Wg[1:]), ca.vertcat(*res), mem)
            Wg = [W0] + [Wv[j * nW:(j + 1) * nW] for j in range(n)]
            Kg = Kout
    cols, diags = [], []
    for j in range(1, n + 1):
        hist_W = [Wout[max(j - i, 0)] for i in range(d)]
        hist_K = [Kout[max(j - i, 0)] for i in range(d)]
        cols.append(ca.vertcat(states[j - 1], *hist_W, *hist_K))
        diags.append(ca.vertcat(ca.norm_inf(res[j - 1]), ca.norm_inf(Wout[j])))
    return ca.Function(_function_name(scheme, f"startup{n}"), [z, tau, H], [ca.horzcat(*cols), ca.horzcat(*diags)],
                       ["z", "tau", "H"], ["Z", "diag"], {"cse": True})


def _extrapolation_loop_bound(p: int) -> float:
    """Largest μ such that ``e_{n+1} = −μ Σ c_j e_{n−j}`` (degree-p extrapolation weights) is stable."""
    c = lagrange_weights(range(0, -p - 1, -1), 1.0)

    def stable(mu):
        return np.max(np.abs(np.roots(np.r_[1.0, mu * c]))) < 1.0

    lo, hi = 0.0, 1.0
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if stable(mid) else (lo, mid)
    return lo


class ZOH(CouplingScheme):
    """The thesis's scheme: zero-order hold both ways, the algebraic loop lagged by one exchange.

    Order 1.  Needs ``kin`` and ``wrench``.  ``ordering="jacobi"``: both
    subsystems step from the records exchanged at ``T_n``;
    ``"gauss-seidel"``: the body steps first and each item holds the body's
    new kinematics ``K_{n+1}`` (Choi 2012, §4.3–4.4).  Stable only while the
    added-mass ratio ``ρ(−DG) < 1`` and ``H`` resolves the interface stiffness.
    """

    name = "zoh"

    def __init__(self, *, ordering: str = "jacobi"):
        if ordering not in ORDERINGS:
            raise ValueError(f"ordering must be one of {', '.join(ORDERINGS)}, got '{ordering}'")
        self.ordering = ordering

    @property
    def label(self) -> str:
        return f"zoh-{self.ordering}"

    def options(self) -> dict:
        return {"ordering": self.ordering}

    def plan(self) -> Plan:
        return Plan((0,), (1,) if self.ordering == "gauss-seidel" else (0,), (0,), 1)


class Extrapolate(ZOH):
    """Polynomial extrapolation (degree p = 1, 2, 3) of the exchanged records; the loop lagged.

    Order p + 1.  Needs ``kin`` and ``wrench``.  The body's wrench and each
    item's kinematics over ``[T_n, T_{n+1}]`` extrapolate the last ``p + 1``
    records (Gauss–Seidel: each item interpolates through the body's new
    ``K_{n+1}`` instead).  The loop is closed with the extrapolated wrench,
    so an added mass is amplified by the extrapolation weights: stable only
    for ``ρ(−DG)`` below :meth:`loop_bound` (1/3 for p = 1, 1/7 for p = 2),
    whatever ``H``.  The thesis's cases (ρ ≈ 0.83) are beyond it.
    """

    name = "extrapolate"

    def __init__(self, *, degree: int = 2, ordering: str = "jacobi"):
        super().__init__(ordering=ordering)
        if degree not in (1, 2, 3):
            raise ValueError(f"extrapolate: degree must be 1, 2 or 3, got {degree}")
        self.degree = int(degree)

    @property
    def label(self) -> str:
        return f"extrapolate{self.degree}-{self.ordering}"

    def options(self) -> dict:
        return {"degree": self.degree, "ordering": self.ordering}

    def plan(self) -> Plan:
        back = tuple(range(0, -self.degree - 1, -1))
        k = tuple(range(1, -self.degree, -1)) if self.ordering == "gauss-seidel" else back
        return Plan(back, k, back, 1)

    def loop_bound(self) -> float:
        return _extrapolation_loop_bound(self.degree)


class Iterate(CouplingScheme):
    """Fixed-point (waveform) iteration of each macro step, with rollback and relaxation.

    Order p + 1 once converged.  Needs ``kin`` and ``wrench``.  Each pass
    re-steps both subsystems from the step's initial states (Gauss–Seidel,
    body first) with inputs interpolated through the current end guess
    ``W^(k)`` (degree p), then relaxes ``W^(k+1) = W^(k) + ω_k r_k``: a
    constant ``ω`` (``relaxation=0.5``) or Aitken's dynamic relaxation
    (``relaxation="aitken"``, ``ω_0 = omega0``).  The number of passes is
    fixed (``max_iterations``, inside the Function); the final residual of
    every step is recorded and the master raises if it misses ``tol``.
    Constant ω converges iff ``ω < 2/(1 + ρ(−DG))``.
    """

    name = "iterate"

    def __init__(self, *, degree: int = 3, relaxation: float | str = "aitken", omega0: float = 0.5,
                 max_iterations: int = 8, rtol: float = 1e-6, atol: float = 1e-9):
        if degree not in (0, 1, 2, 3):
            raise ValueError(f"iterate: degree must be 0..3, got {degree}")
        if relaxation != "aitken" and not (isinstance(relaxation, (int, float)) and 0 < relaxation <= 2):
            raise ValueError(f"iterate: relaxation must be 'aitken' or a number in (0, 2], got {relaxation!r}")
        if max_iterations < 1:
            raise ValueError("iterate: max_iterations must be >= 1")
        self.degree, self.relaxation, self.omega0 = int(degree), relaxation, float(omega0)
        self.passes = int(max_iterations)
        self.tol = (float(rtol), float(atol))

    @property
    def label(self) -> str:
        rel = "aitken" if self.relaxation == "aitken" else f"w{self.relaxation:g}"
        return f"iterate{self.degree}-{rel}"

    def options(self) -> dict:
        return {"degree": self.degree, "relaxation": self.relaxation, "omega0": self.omega0,
                "max_iterations": self.passes, "rtol": self.tol[0], "atol": self.tol[1]}

    def _next_guess(self, k, W_end, r, mem):
        if self.relaxation != "aitken":
            return W_end + float(self.relaxation) * r, None
        if mem is None:
            omega = ca.DM(self.omega0)
        else:
            omega_prev, r_prev = mem
            dr = r - r_prev
            den = ca.dot(dr, dr)
            omega = ca.if_else(den > 0, -omega_prev * ca.dot(r_prev, dr) / (den + (den == 0)), omega_prev)
        return W_end + omega * r, (omega, r)

    def loop_bound(self) -> float:
        return np.inf if self.relaxation == "aitken" else 2.0 / float(self.relaxation) - 1.0


class Implicit(CouplingScheme):
    """Interface-Jacobian (Newton) corrector: the algebraic loop solved at every exchange.

    Order p + 1 (p = 3, the default: fourth, as the subsystems' RK4).  Needs ``kin``, ``wrench``,
    ``coupling`` (the body's ``K0`` and ``G = J M⁻¹ Jᵀ``) and ``feedthrough``
    (each item's ``D``).  The site accelerations are ``acc0 + G W`` and each
    wrench is affine in them, ``W = w0 + D (acc − acc0)``, so the Newton step
    with the interface Jacobian ``I − D G`` solves the loop exactly::

        W* = (I − D G)⁻¹ w0,    K* = K0 + S G W*

    at the new states.  Pass 1 steps with the end wrench extrapolated from
    the last p + 1 records (an explicit step whose loop is solved, not
    lagged); each further pass (``corrections``) re-steps both subsystems
    with inputs interpolated through the corrected ``W*`` (rollback) and
    solves again.  The final residual ``|W* − W_end|`` is recorded; with
    ``rtol`` given, the master raises if a step misses it.
    """

    name = "implicit"
    needs = ("kin", "wrench", "coupling", "feedthrough")

    def __init__(self, *, degree: int = 3, corrections: int = 1, rtol: float | None = None, atol: float = 1e-9):
        if degree not in (0, 1, 2, 3):
            raise ValueError(f"implicit: degree must be 0..3, got {degree}")
        if corrections < 0:
            raise ValueError("implicit: corrections must be >= 0")
        self.degree, self.passes = int(degree), int(corrections) + 1
        self.tol = None if rtol is None else (float(rtol), float(atol))

    @property
    def label(self) -> str:
        return f"implicit{self.degree}-c{self.passes - 1}"

    def options(self) -> dict:
        return {"degree": self.degree, "corrections": self.passes - 1,
                "rtol": None if self.tol is None else self.tol[0]}

    def loop_bound(self) -> float:
        return np.inf

    def _primary_output(self, part, x_p, W_end, tau):
        K0, G = part.primary.coupling(x_p, tau)
        return K0 + ca.mtimes(part.acc_selector, ca.mtimes(G, W_end)), (K0, G)

    def _equipment_output(self, part, x_e, K, aux):
        K0, G = aux
        w0, D = [], []
        for i, (it, x) in enumerate(zip(part.items, x_e)):
            Ki = K0[KIN_SIZE * i:KIN_SIZE * (i + 1)]
            w0.append(it.wrench(x, Ki))
            D.append(it.feedthrough(x, Ki))
        A = ca.DM.eye(WRENCH_SIZE * part.E) - ca.mtimes(ca.diagcat(*D), G)
        W = ca.solve(A, ca.vertcat(*w0))
        return W, K0 + ca.mtimes(part.acc_selector, ca.mtimes(G, W))


SCHEMES = {"zoh": ZOH, "extrapolate": Extrapolate, "iterate": Iterate, "implicit": Implicit}


def make_scheme(name: str, **options) -> CouplingScheme:
    """A scheme by CLI name with its keyword options (unknown options are errors)."""
    try:
        cls = SCHEMES[name]
    except KeyError:
        raise InputError(f"unknown scheme '{name}'; choose one of {', '.join(SCHEMES)}") from None
    return cls(**options)
