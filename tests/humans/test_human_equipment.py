"""A de Leva human carrying each equipment type, against MuJoCo (instantaneous dynamics).

The assembled tree (human + equipment grafted at its sites) is exported to MJCF
and MuJoCo's forward dynamics compared with equipoise's at random states: the
human's massless intermediate bodies (multi-DOF joints, the floating base) go
through the exporter's mjMINVAL floor.  Tolerance 1e-9 relative to the largest
acceleration (measured 8.6e-13 in 3D, 2.2e-14 sagittal).
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco")

from equipoise.dynamics import kernel as K  # noqa: E402
from equipoise.equipment.types import Pendulum, PointMassSpring, RigidPayload, SpringMassDamper  # noqa: E402
from equipoise.export.mujoco import load, state_map  # noqa: E402
from equipoise.model.human import human  # noqa: E402
from equipoise.system.assembly import assemble  # noqa: E402


def _systems():
    body3d = human(height=1.75, mass=70.0, sex="female", plane="3d", base="floating")
    yield "3d", assemble(body3d, [
        PointMassSpring("pack", "back", mass=15.0, k=[3000.0, 2500.0, 2000.0], c=[60.0, 50.0, 40.0]),
        SpringMassDamper("tool", "hand_r", mass=1.5, k=800.0, c=10.0, axis=[0.0, -1.0, 0.0]),
        Pendulum("bag", "pelvis_belt", mass=2.0, length=0.3, axis=[0, 0, 1], direction=[0, -1, 0], k_hinge=5.0,
                 c_hinge=0.5),
        RigidPayload("helmet", "head_top", mass=1.4, com=[0.0, 0.02, 0.0], I_c=np.diag([0.01, 0.012, 0.011])),
    ])
    sag = human(height=1.78, mass=75.0, sex="male")
    yield "sagittal", assemble(sag, [PointMassSpring("pack", "back", mass=15.0, k=[3000.0, 3000.0], c=[60.0, 60.0],
                                                     dims=2)])


@pytest.mark.parametrize("label,system", list(_systems()), ids=lambda x: x if isinstance(x, str) else "")
def test_human_with_equipment_against_mujoco(label, system):
    model = system.model
    mj = load(model)
    d = mujoco.MjData(mj)
    smap = state_map(model, mj)
    n = model.nv
    q, v, tau = (ca.SX.sym(s, n) for s in ("q", "v", "tau"))
    fd = ca.Function("fd", [q, v, tau], [K.forward_dynamics(model, q, v, tau)])
    rng = np.random.default_rng(7)
    worst = 0.0
    for _ in range(20):
        x = np.r_[rng.uniform(-0.8, 0.8, n), rng.normal(0, 1, n)]
        u = rng.normal(0, 10, n)
        d.qpos[:], d.qvel[:] = smap.to_mujoco(x)
        d.qfrc_applied[:] = smap.forces_to_mujoco(u)
        mujoco.mj_forward(mj, d)
        a = fd(x[:n], x[n:], u).full().ravel()
        a_mj = smap.velocities_from_mujoco(d.qacc)
        worst = max(worst, float(np.max(np.abs(a - a_mj)) / np.max(np.abs(a_mj))))
    print(f"{label}: worst relative acceleration difference {worst:.2e}")
    assert worst <= 1e-9, worst
