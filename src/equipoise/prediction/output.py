"""A solution on a fine time grid, as a :class:`~equipoise.results.Trajectory`.

Columns: those of ``trajectory.csv`` (``time``; ``c, c_dot, c_ddot`` for
every coordinate of the assembled system; ``<item>.Fx .. .Mz``, the wrench on
the body) plus ``tau_<joint>`` for every body coordinate.  The body comes from
the transcription's interpolant.  With simultaneous coupling the equipment
does too and its wrench follows from its collocated motion; with staggered
coupling both come from the last re-simulation.  Torques are the NLP's (their
interpolant) for direct collocation, and inverse dynamics of the interpolated
motion for B-splines.
"""

from __future__ import annotations

import numpy as np

from equipoise.results.trajectory import Trajectory, contract_columns
from equipoise.prediction.formulation import Formulation


def solution_trajectory(form: Formulation, w, W, resim, times) -> Trajectory:
    """The solution ``w`` (with the staggered wrenches ``W`` and re-simulation ``resim``) at ``times``."""
    system = form.problem.system
    times = np.asarray(times, float)
    q, v, a, tau = form.grid.unpack(w).at(times)
    N = times.size
    E = len(system.equipment)
    if form.simultaneous or not E:  # (an item without states, a rigid payload, is in the tree)
        Q, V, A = q, v, a
        Wr = np.asarray(form.wrench_function.map(N)(np.vstack([Q, V]), A), float).reshape(6 * E, N)
        p_dyn = np.zeros((form.dynamics.n_param, N))
    else:
        qe, ve, ae, Wr = resim.at(times)
        Q, V, A = np.vstack([q, qe]), np.vstack([v, ve]), np.vstack([a, ae])
        p_dyn = Wr if form.coupling.exchange == "wrench" else resim.states_at(times)
    if tau is None:
        nc = form.sizes.nc
        tau = np.asarray(form.torque_function.map(N)(Q[:nc], V[:nc], A[:nc], p_dyn), float).reshape(-1, N)
    cols, unit = contract_columns(system.coordinate_names, system.model.coordinate_units, Q, V, A,
                                  [e.name for e in system.equipment], Wr)
    for i, j in enumerate(system.primary.coordinate_joints):
        cols[f"tau_{j.name}"], unit[f"tau_{j.name}"] = tau[i], "N·m" if j.kind == "revolute" else "N"
    if form.problem.contacts is not None:  # the contact forces, after the torques in each sample's block
        m = system.primary.nq
        for k, name in enumerate(form.problem.contacts.force_names()):
            cols[name], unit[name] = tau[m + k], "N"
    return Trajectory(times, cols, unit, {"coordinates": list(system.coordinate_names)})
