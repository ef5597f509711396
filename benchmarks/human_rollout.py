"""A whole RK4 run of a 36-DOF human, equipoise against ``mujoco.rollout`` at equal accuracy.

example-robot-data's ``human.urdf`` (the ``humans`` extra), imported by
``equipoise.load_model`` and compiled by MuJoCo itself from the same file
(``scenario.importer.compile_mujoco``); both at RK4, dt = 1e-4, 0.5 s, from
one random pose at rest, contacts and constraints off.  Times are CPU time of
this process (``time.process_time``), the two calls alternating in each of
three rounds; the public calls are timed (``equipoise.simulate`` with all its
output columns, ``mujoco.rollout.rollout`` with a preallocated state buffer).
Accuracy: each final pose against the adaptive reference, and the two against
each other.  Run: ``python benchmarks/human_rollout.py``.
"""

import os
import time

import mujoco
import numpy as np
from mujoco import rollout
import equipoise as eq
from equipoise.scenario.importer import compile_mujoco, shipped_human_urdf
p = shipped_human_urdf()
if p is None:
    raise SystemExit("human.urdf not found: pip install -e '.[humans]'")
print(f"load average {os.getloadavg()[0]:.2f}")
model = eq.load_model(p)            # MuJoCo's default gravity (-z) for both sides
m = compile_mujoco(p)
m.opt.integrator = mujoco.mjtIntegrator.mjINT_RK4
m.opt.timestep = 1e-4
m.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONTACT | mujoco.mjtDisableBit.mjDSBL_CONSTRAINT
print("nv", m.nv, model.nq, "grav", model.gravity, m.opt.gravity)
sysm = eq.assemble(model)
rng = np.random.default_rng(0)
q0 = rng.uniform(-0.3, 0.3, model.nq)
x0 = np.r_[q0, np.zeros(model.nq)]
T = 0.5; N = int(T / 1e-4)
d = mujoco.MjData(m)
state0 = np.zeros(mujoco.mj_stateSize(m, mujoco.mjtState.mjSTATE_FULLPHYSICS))
d.qpos[:] = q0; mujoco.mj_getState(m, d, state0, mujoco.mjtState.mjSTATE_FULLPHYSICS)
out = np.empty((1, N, state0.size))
eq.simulate(sysm, x0, t_end=T, dt=1e-4, method="rk4")  # build
for r in range(3):
    t = time.process_time(); tr = eq.simulate(sysm, x0, t_end=T, dt=1e-4, method="rk4"); te = time.process_time() - t
    t = time.process_time(); rollout.rollout(m, d, state0[None, :], nstep=N, state=out); tm = time.process_time() - t
    print(f"equipoise simulate(rk4) {te*1e3:.1f} ms, mujoco.rollout {tm*1e3:.1f} ms, ratio {tm/te:.2f}")
qe = np.array([tr[c][-1] for c in sysm.coordinate_names])
qm = out[0, -1, 1:1 + m.nq]
ref = eq.simulate(sysm, x0, t_end=T, dt=T, method="reference")
qr = np.array([ref[c][-1] for c in sysm.coordinate_names])
print("final |dq| equipoise-mujoco", np.abs(qe - qm).max(), "vs ref: eq", np.abs(qe - qr).max(), "mj", np.abs(qm - qr).max())
