"""The benchmark's MuJoCo model: the export (:mod:`equipoise.export.mujoco`) set up for speed.

The export's own options serve its cross-checks (it turns energy on); for a
timing, MuJoCo should do the least its dynamics allow: ``integrator=RK4``,
the time step, contacts and constraints disabled, energy computation off.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from equipoise.export.mujoco import MIN_INERTIA, StateMap, load, state_map
from equipoise.model.description import Model


@dataclass(frozen=True, eq=False)
class MujocoModel:
    """A compiled ``MjModel`` and its state map, with MuJoCo's full-physics state conversions."""

    model: object
    smap: StateMap
    note: str

    def initial_state(self, data, x0) -> np.ndarray:
        """MuJoCo's full physics state for equipoise ``x0`` (time 0)."""
        import mujoco

        mujoco.mj_resetData(self.model, data)
        data.qpos[:], data.qvel[:] = self.smap.to_mujoco(x0)
        spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
        out = np.empty(mujoco.mj_stateSize(self.model, spec))
        mujoco.mj_getState(self.model, data, out, spec)
        return out

    def state_from_full(self, row) -> np.ndarray:
        """Equipoise ``[q; v]`` from one full-physics state (it starts with time, qpos, qvel)."""
        nq, nv = self.model.nq, self.model.nv
        row = np.asarray(row, float)
        return self.smap.from_mujoco(row[1:1 + nq], row[1 + nq:1 + nq + nv])

    def state_from_data(self, data) -> np.ndarray:
        return self.smap.from_mujoco(data.qpos, data.qvel)


def benchmark_model(model: Model, *, timestep: float) -> MujocoModel:
    import mujoco

    m = load(model, timestep=timestep, integrator="RK4")
    m.opt.enableflags &= ~int(mujoco.mjtEnableBit.mjENBL_ENERGY)
    m.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONTACT) | int(mujoco.mjtDisableBit.mjDSBL_CONSTRAINT)
    note = (f"RK4, timestep {timestep:g}, contacts/constraints disabled, energy off; the export raises point "
            f"masses' moments of inertia to {MIN_INERTIA:g} (MuJoCo's floor)")
    return MujocoModel(m, state_map(model, m), note)
