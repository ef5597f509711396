"""Equipment loads follow the model's gravity, through every path.

Gravity is a property of the body's model; an item of equipment has none of
its own.  A body with gravity along −Z, with none, and with a skewed vector
carries a payload, a spring-mass-damper and a 3D point-mass spring, all held
at rest in static equilibrium.  There the loads have a closed form: each item
presses on its site with its weight ``m g`` and the moment of that weight
about the site.  The monolithic outputs, the two subsystems, the item's own
``wrench`` and the staggered prediction's pointwise dynamics must all give it.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from equipoise.dynamics import kernel as K
from equipoise.dynamics.records import KIN_SIZE, AttachmentKinematics
from equipoise.equipment.types import PointMassSpring, RigidPayload, SpringMassDamper
from equipoise.model.builders import planar_chain
from equipoise.prediction.coupling import Staggered, point_dynamics
from equipoise.system.assembly import assemble
from equipoise.system.monolithic import SystemFunctions
from equipoise.system.subsystems import EquipmentSubsystem, PrimarySubsystem

GRAVITIES = {"minus-z": (0.0, 0.0, -9.81), "zero": (0.0, 0.0, 0.0), "skewed": (1.5, -2.0, 3.0)}
Q_BODY = np.array([0.4, -0.9])


def _system(gravity):
    body = planar_chain([1.2, 0.9], [1.2, 0.8], gravity=gravity)
    return assemble(body, [
        RigidPayload("pay", "tip1", mass=0.7, com=(0.1, 0.05, -0.02)),
        SpringMassDamper("smd", "tip2", mass=0.2, k=1000.0, c=30.0, r0=0.05),
        PointMassSpring("pms", "tip2", mass=0.3, k=(400.0, 500.0, 600.0), c=2.0, rest=(0.0, 0.1, 0.0)),
    ])


def _equilibrium(system):
    """State at rest with every item in static equilibrium, and the closed-form wrench of each item."""
    g = np.asarray(system.primary.gravity, float)
    R = {s: np.asarray(K.site_kinematics(system.primary, s, ca.DM(Q_BODY)).R_WS, float) for s in ("tip1", "tip2")}
    q_items, W = [], []
    for e in system.equipment:
        R_WS = R[e.site]
        weight = e.mass * g
        if isinstance(e, RigidPayload):
            arm_S = e.com
        elif isinstance(e, SpringMassDamper):
            r = e.r0 + float(weight @ (R_WS @ e.axis)) / e.k  # the spring carries the weight's axial part
            q_items.append([r])
            arm_S = r * e.axis
        else:
            d = (R_WS.T @ weight) / e.k  # per site axis
            q_items.append(d)
            arm_S = e.rest + d
        W.append(np.r_[weight, np.cross(R_WS @ arm_S, weight)])
    n = system.nq
    x = np.r_[Q_BODY, np.concatenate(q_items), np.zeros(n)]
    return x, np.concatenate(W)


@pytest.mark.parametrize("gravity", GRAVITIES.values(), ids=GRAVITIES.keys())
def test_loads_follow_model_gravity_on_every_path(gravity):
    system = _system(gravity)
    n, m = system.nq, system.primary.nq
    x, W_ref = _equilibrium(system)
    tau_all = np.asarray(K.inverse_dynamics(system.model, ca.DM(x[:n]), ca.DM.zeros(n, 1), ca.DM.zeros(n, 1)))
    tau_all = tau_all.ravel()
    np.testing.assert_allclose(tau_all[m:], 0.0, atol=1e-12)  # the items are in equilibrium
    tau = tau_all[:m]
    tol = dict(rtol=0, atol=1e-12 * (1 + np.abs(W_ref).max()))

    # monolithic reference: at rest, and the loads are the weights
    a, W_mono = (np.asarray(o, float).ravel() for o in SystemFunctions(system).outputs(x, tau))
    np.testing.assert_allclose(a, 0.0, atol=1e-10)
    np.testing.assert_allclose(W_mono, W_ref, **tol)

    # the two subsystems: the body's site records, then each item's wrench
    q_p, v_p, x_items = system.split_state(x)
    K_sites = np.asarray(PrimarySubsystem.of(system).kin(np.r_[q_p, v_p], tau, W_ref), float).ravel()
    for k, (e, x_e) in enumerate(zip(system.equipment, x_items)):
        K_e = K_sites[KIN_SIZE * k:KIN_SIZE * (k + 1)]
        W_sub = np.asarray(EquipmentSubsystem.of(system, e.name).wrench(x_e, K_e), float).ravel()
        np.testing.assert_allclose(W_sub, W_ref[6 * k:6 * k + 6], **tol)
        direct = e.wrench(x_e, AttachmentKinematics.from_vector(K_e), gravity=system.primary.gravity)
        np.testing.assert_allclose(np.asarray(direct.to_vector(), float).ravel(), W_ref[6 * k:6 * k + 6], **tol)

    # staggered prediction, state exchange: the body's torque with the items' loads it computes itself
    pd = point_dynamics(system, Staggered(exchange="state"))
    p = np.concatenate(x_items)
    tau_pd, _ = pd.fn(ca.DM(x[:m]), ca.DM.zeros(m, 1), ca.DM.zeros(m, 1), ca.DM(p))
    np.testing.assert_allclose(np.asarray(tau_pd, float).ravel(), tau, atol=1e-10 * (1 + np.abs(tau).max()))


@pytest.mark.parametrize("method", ["accelerations", "rhs", "wrench", "energy"])
def test_gravity_is_required(method):
    """Leaving gravity out is an error, not a silent −Y default that gives wrong loads on other models."""
    item = SpringMassDamper("smd", "tip2", mass=0.2, k=1000.0, c=30.0)
    kin = AttachmentKinematics.at_rest()
    with pytest.raises(TypeError, match="gravity"):
        getattr(item, method)(np.zeros(2), kin)
    with pytest.raises(TypeError, match="gravity"):
        item.tree()
