"""One forward pass serves every site, and ABA's own pass serves the sites and the base force.

Checks of the shared pass against the per-site and per-call passes it
replaces (the physics of both is checked against Pinocchio in
``tests/validation/test_pinocchio.py``).  Tolerances: the one-pass reads are
the same expressions (1e-14); ABA's bodies carry a different rounding path
(gravity folded into the base, then taken out again), 1e-12 relative.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from equipoise.dynamics import kernel as K
from equipoise.dynamics.records import KIN_SIZE, AttachmentKinematics
from equipoise.equipment.types import Pendulum, SpringMassDamper
from equipoise.model.random_tree import random_rotation, random_tree
from equipoise.system.assembly import assemble
from equipoise.system.subsystems import PrimarySubsystem


def _close(a, b, tol, what):
    a, b = np.asarray(a, float), np.asarray(b, float)
    err, scale = np.abs(a - b).max(initial=0.0), max(1.0, np.abs(b).max(initial=0.0))
    assert err <= tol * scale, f"{what}: {err:.3e} > {tol:g} x {scale:.3g}"


def _moving_base(rng):
    kin = AttachmentKinematics(rng.normal(size=3), random_rotation(rng), *(rng.normal(size=3) for _ in range(4)))
    return K.Base.from_site(kin)


@pytest.mark.parametrize("seed", range(3))
@pytest.mark.parametrize("moving", [False, True], ids=["world", "moving-base"])
def test_aba_pass_gives_the_bodies_kinematics_at_its_accelerations(seed, moving):
    rng = np.random.default_rng(seed)
    model = random_tree(rng, 9, p_fixed=0.2, springs=True, sites_per_body=1)
    n = model.nv
    q, v, tau = (ca.DM(rng.normal(size=n)) for _ in range(3))
    base = _moving_base(rng) if moving else None
    qdd, fk = K.forward_dynamics_kinematics(model, q, v, tau, base=base)
    _close(qdd, K.forward_dynamics(model, q, v, tau, base=base), 1e-14, "qdd")
    ref = K.forward_kinematics(model, q, v, qdd, base=base)
    for i in range(model.nbodies):
        for field in ("R_WB", "p_WB", "v"):
            _close(getattr(fk, field)[i], getattr(ref, field)[i], 1e-14, f"body {i} {field}")
        _close(fk.a[i], ref.a[i], 1e-12, f"body {i} spatial acceleration")


def test_sites_from_one_pass_keep_order_and_repeats():
    model = random_tree(np.random.default_rng(4), 6, sites_per_body=2)
    rng = np.random.default_rng(5)
    q, v, a = (ca.DM(rng.normal(size=model.nv)) for _ in range(3))
    names = ["s5_1", "s0_0", "s5_1", "s3_0"]
    kins = K.sites_kinematics(model, K.forward_kinematics(model, q, v, a), names)
    assert len(kins) == len(names)
    for name, kin in zip(names, kins):
        _close(kin.to_vector(), K.site_kinematics(model, name, q, v, a).to_vector(), 1e-14, name)


def test_primary_kin_equals_per_site_kinematics_at_its_accelerations():
    prim = random_tree(np.random.default_rng(6), 8, p_fixed=0.1, sites_per_body=1)
    system = assemble(prim, [SpringMassDamper("a", "s7_0", mass=0.2, k=500.0, c=3.0),
                             Pendulum("b", "s4_0", mass=0.3, length=0.4),
                             SpringMassDamper("c", "s7_0", mass=0.1, k=300.0, c=1.0, axis=(0, 1, 0))])
    P = PrimarySubsystem.of(system)
    rng = np.random.default_rng(7)
    n = prim.nq
    x, tau, W = rng.normal(size=2 * n), rng.normal(size=n), rng.normal(size=6 * len(P.sites))
    Kx = np.asarray(P.kin(x, tau, W), float).ravel()
    a = P.ode(x, tau, W)[n:]
    for k, s in enumerate(P.sites):
        ref = K.site_kinematics(prim, s, ca.DM(x[:n]), ca.DM(x[n:]), a).to_vector()
        _close(Kx[KIN_SIZE * k:KIN_SIZE * (k + 1)], ref, 1e-12, f"item {k} at {s}")


@pytest.mark.parametrize("seed", range(3))
def test_aba_pass_gives_the_base_force_that_rnea_gives(seed):
    """The equipment's driven wrench: ABA's pass and RNEA's force pass agree with RNEA at ABA's accelerations."""
    rng = np.random.default_rng(10 + seed)
    model = random_tree(rng, 6, p_fixed=0.2, springs=True, sites_per_body=1)
    n = model.nv
    q, v, tau = (ca.DM(rng.normal(size=n)) for _ in range(3))
    base = _moving_base(rng)
    qdd, f0 = K.forward_dynamics_base_force(model, q, v, tau, base=base)
    _close(qdd, K.forward_dynamics(model, q, v, tau, base=base), 1e-14, "qdd")
    _, f0_ref = K.rnea(model, q, v, qdd, base=base, return_base_force=True)
    _close(f0, f0_ref, 1e-12, "base force")
