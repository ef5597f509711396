"""Shared set-up for the thesis cross-checks: models, random states, batched kernel calls.

Tolerance used throughout: 1e-10 relative to the largest magnitude of the
compared quantity over the batch (``assert_close``).  The kernel and the
hand-written equations agree to ~1e-15 relative (round-off); a wrong or
missing term of the thesis's size shows as ≥ 1e-3.  The scale is the batch
maximum, not each entry, because some entries vanish exactly (``M_23``, the
out-of-plane components) or nearly (``cos θ`` terms at θ ≈ ±π/2), where a
per-entry relative error means nothing.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from equipoise import SpringMassDamper, System, assemble, planar_chain
from equipoise.cases import get_case
from equipoise.cases.thesis_equations import Parameters
from equipoise.dynamics import kernel as K

RTOL = 1e-10
N_STATES = 100


def assert_close(actual, expected, *, what: str):
    actual, expected = np.asarray(actual, float), np.asarray(expected, float)
    scale = max(float(np.max(np.abs(expected))), 1e-300)
    err = float(np.max(np.abs(actual - expected))) / scale
    assert err <= RTOL, f"{what}: max error {err:.3e} relative to {scale:.3e} (tolerance {RTOL:g})"


def random_parameters(rng) -> Parameters:
    """Parameters away from the tables' round values; ``r0 ≠ 0`` exercises the ``k r0`` terms."""
    u = lambda lo, hi: float(rng.uniform(lo, hi))  # noqa: E731
    return Parameters(L1=u(0.4, 2.0), m1=u(0.3, 3.0), L2=u(0.4, 2.0), m2=u(0.3, 3.0), m=u(0.05, 1.0),
                      k=u(10.0, 2000.0), c=u(0.0, 50.0), r0=u(-0.2, 0.3), g=9.81)


def parameter_sets(seed: int, table: Parameters, n_random: int = 2):
    rng = np.random.default_rng(seed)
    return [("table", table)] + [(f"random{i}", random_parameters(rng)) for i in range(n_random)]


def smd(p: Parameters, site: str) -> SpringMassDamper:
    return SpringMassDamper("smd", site, mass=p.m, k=p.k, c=p.c, r0=p.r0)


def one_link_smd_system(p: Parameters, *, point_mass: bool) -> System:
    """One link + SMD; the Table 2-2 rod is the built-in case ``one-link-smd``."""
    if not point_mass and p == Parameters.table_2_2():
        return get_case("one-link-smd").system
    return assemble(planar_chain([p.L1], [p.m1], point_mass=point_mass), [smd(p, "tip1")])


def two_link_smd_system(p: Parameters) -> System:
    """Two uniform rods + SMD; Table 3-1 is the built-in case ``two-link-smd``."""
    if p == Parameters.table_3_1():
        return get_case("two-link-smd").system
    return assemble(planar_chain([p.L1, p.L2], [p.m1, p.m2]), [smd(p, "tip2")])


def random_states(rng, n_coords: int, *, n: int = N_STATES, radial: tuple[int, ...] = ()):
    """``(q, q̇, q̈)`` batches (n, n_coords): angles in [−π, π], rates ±6 rad/s, accelerations ±40 rad/s².

    Coordinates listed in ``radial`` are the slider ``r``: ±0.3 m, ±3 m/s, ±40 m/s².
    """
    q = rng.uniform(-np.pi, np.pi, (n, n_coords))
    qd = rng.uniform(-6.0, 6.0, (n, n_coords))
    qdd = rng.uniform(-40.0, 40.0, (n, n_coords))
    for i in radial:
        q[:, i] = rng.uniform(-0.3, 0.3, n)
        qd[:, i] = rng.uniform(-3.0, 3.0, n)
    return q, qd, qdd


def evaluate(fn: ca.Function, *batches):
    """Evaluate ``fn`` on row-wise batches (n, k) at once (``Function.map``).

    Returns one array per output, shaped (n, rows) for column outputs and
    (n, rows, cols) otherwise.
    """
    n = np.asarray(batches[0]).shape[0]
    outs = fn.map(n)(*[np.asarray(b, float).reshape(n, -1).T for b in batches])
    outs = outs if isinstance(outs, tuple) else (outs,)
    result = []
    for k, o in enumerate(outs):
        rows, cols = fn.size_out(k)
        arr = np.array(o).reshape(rows, n, cols).transpose(1, 0, 2)
        result.append(arr[..., 0] if cols == 1 else arr)
    return result


def kernel_terms(model):
    """``q, v → (M, h)`` with ``M = crba`` and ``h = inverse_dynamics(q, v, 0)`` (joint springs included)."""
    n = model.nv
    q, v = ca.SX.sym("q", n), ca.SX.sym("v", n)
    return ca.Function("terms", [q, v], [K.crba(model, q), K.inverse_dynamics(model, q, v, ca.DM.zeros(n, 1))])


def kernel_residual(model):
    """``q, v, a → M a + h`` from RNEA directly (joint springs included)."""
    n = model.nv
    q, v, a = ca.SX.sym("q", n), ca.SX.sym("v", n), ca.SX.sym("a", n)
    return ca.Function("residual", [q, v, a], [K.inverse_dynamics(model, q, v, a)])


def secondary_load_function(system: System, site: str):
    """``q_p, v_p, a_p, x_e, a_e →`` the SMD's wrench on the body and ``Q = Jᵀ W``.

    Outputs: ``f_W`` (3), ``n_W`` (3, about the site), ``R_WS`` (3×3),
    ``Q`` (primary nv) and the site Jacobian ``J`` (6×nv, ``[angular; linear]``).
    ``W`` comes as ``[f; n]`` (``Wrench.to_vector``) and ``J`` as ``[angular;
    linear]``, so ``Q = J_wᵀ n + J_vᵀ f``.
    """
    body, item = system.primary, system.equipment[0]
    n = body.nv
    q, v, a = ca.SX.sym("q", n), ca.SX.sym("v", n), ca.SX.sym("a", n)
    x_e, a_e = ca.SX.sym("x_e", 2), ca.SX.sym("a_e", 1)
    kin = K.site_kinematics(body, site, q, v, a)
    W = item.wrench(x_e, kin, a_e=a_e, gravity=body.gravity).to_vector()
    f_W, n_W = W[0:3], W[3:6]
    J = K.site_jacobian(body, site, q)
    Q = ca.mtimes(J[0:3, :].T, n_W) + ca.mtimes(J[3:6, :].T, f_W)
    return ca.Function("load", [q, v, a, x_e, a_e], [f_W, n_W, kin.R_WS, Q, J])
