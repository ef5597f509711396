"""How the equipment enters the prediction: simultaneous or staggered coupling.

Both write the equations of motion pointwise, in inverse-dynamics form, from
the one kernel (:func:`equipoise.dynamics.kernel.inverse_dynamics`).

:class:`Simultaneous` (the default)
    The represented coordinates are all of the assembled system's,
    ``q = [q_body; q_equipment]``.  The equipment's coordinates are
    unactuated and its springs and dampers are passive joint forces, so at
    every sample ``ID(model, q, v, a) = [tau; 0]``: the body rows give the
    torques, the equipment rows are the equipment's collocated dynamics.
    The optimiser sees how the motion changes the equipment's reaction.

:class:`Staggered` (the thesis's Fig. 4-1)
    Only the body is in the NLP, loaded by a *fixed* history of equipment
    wrenches ``W(t_j)`` (NLP parameters): ``tau = ID(body, q, v, a; W)``;
    or, exchanging states, ``W = wrench(x_e(t_j), kinematics(q, v, a))``
    from a fixed history of equipment states.
    Between NLP solves the equipment is re-simulated on the predicted
    kinematics and the wrench history updated (:mod:`.staggered`).  The
    fixed point is in general not the coupled optimum: the optimiser never
    sees ``∂W/∂q``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import casadi as ca
import numpy as np

from equipoise.system.assembly import System
from equipoise.dynamics import kernel as K
from equipoise.dynamics.records import WRENCH_SIZE
from equipoise.system.subsystems import site_wrenches

RELAXATIONS = ("none", "fixed", "aitken")
EXCHANGES = ("wrench", "state")


@dataclass(frozen=True)
class Simultaneous:
    """Equipment states are decision variables; its dynamics are collocation constraints."""

    name = "simultaneous"


@dataclass(frozen=True)
class Staggered:
    """Solve with a fixed wrench history, re-simulate the equipment, update, repeat.

    ``relaxation``: ``"none"`` (``W ← W̃``), ``"fixed"`` (``W ← W + ω (W̃ − W)``)
    or ``"aitken"`` (Irons–Tuck dynamic ``ω``, starting from ``omega``).
    Converged when ``max|W̃ − W| ≤ tol · max(1, max|W̃|)``.  Raises
    :class:`~equipoise.prediction.result.CouplingDivergedError` when the residual
    grows past ``divergence_factor`` times its first value or at each of the
    last ``growth_window`` iterations, or an inner solve fails, and :class:`~equipoise.prediction.result.CouplingStalledError` after
    ``max_iterations``.  ``substeps`` (even) RK4 steps per sample interval
    re-simulate the equipment.  ``initial_wrench``: ``"zero"`` (the thesis's
    first iteration) or ``"guess"`` (the equipment re-simulated on the initial
    guess's motion, e.g. a warm start from a simultaneous solution).
    ``exchange``: ``"wrench"`` (the thesis: the body is loaded by a fixed
    wrench history) or ``"state"`` (the body sees a fixed equipment-state
    history and computes the wrench with its own accelerations; see
    :mod:`.staggered`).
    """

    relaxation: str = "aitken"
    omega: float = 0.5
    tol: float = 1e-8
    max_iterations: int = 60
    divergence_factor: float = 1e3
    growth_window: int = 6
    substeps: int = 4
    initial_wrench: str = "zero"
    exchange: str = "wrench"
    name = "staggered"

    def __post_init__(self):
        problems = []
        if self.relaxation not in RELAXATIONS:
            problems.append(f"relaxation '{self.relaxation}' is not one of {', '.join(RELAXATIONS)}")
        if not (np.isfinite(self.omega) and 0 < self.omega <= 1.5):
            problems.append(f"omega must lie in (0, 1.5], got {self.omega}")
        if not (np.isfinite(self.tol) and self.tol > 0):
            problems.append(f"tol must be > 0, got {self.tol}")
        if int(self.max_iterations) != self.max_iterations or self.max_iterations < 1:
            problems.append(f"max_iterations must be a positive integer, got {self.max_iterations}")
        if not self.divergence_factor > 1:
            problems.append(f"divergence_factor must be > 1, got {self.divergence_factor}")
        if int(self.growth_window) != self.growth_window or self.growth_window < 2:
            problems.append(f"growth_window must be an integer >= 2, got {self.growth_window}")
        if int(self.substeps) != self.substeps or self.substeps < 2 or self.substeps % 2:
            problems.append(f"substeps must be an even integer >= 2, got {self.substeps}")
        if self.exchange not in EXCHANGES:
            problems.append(f"exchange must be one of {', '.join(EXCHANGES)}, got '{self.exchange}'")
        if self.initial_wrench not in ("zero", "guess"):
            problems.append(f"initial_wrench must be 'zero' or 'guess', got '{self.initial_wrench}'")
        if problems:
            raise ValueError("staggered coupling: " + "; ".join(problems))


Coupling = Simultaneous | Staggered


@dataclass(frozen=True, eq=False)
class PointDynamics:
    """The equations of motion at one sample, for one coupling.

    ``fn(q, v, a, p) -> (tau, residual)``: ``q, v, a`` are the represented
    coordinates (``nc``), ``p`` the ``n_param`` coupling parameters (the
    wrenches for staggered), ``tau`` the body's torques that realise the
    motion, ``residual`` the equipment rows that must vanish.
    """

    nc: int
    n_primary: int
    n_param: int
    fn: Callable


def point_dynamics(system: System, coupling: Coupling) -> PointDynamics:
    """The pointwise inverse dynamics of ``system`` under ``coupling``."""
    m = system.primary.nq
    if isinstance(coupling, Simultaneous):
        model = system.model

        n = system.nq

        def fn(q, v, a, p):
            tau = K.inverse_dynamics(model, q, v, a)
            # explicit row ranges: CasADi slices a 1×1 matrix's x[1:] as 1×0, not 0×1
            return tau[0:m], (tau[m:n] if n > m else ca.SX(0, 1))

        return PointDynamics(system.nq, m, 0, fn)
    sites = tuple(e.site for e in system.equipment)
    primary = system.primary
    if coupling.exchange == "wrench":
        def fn(q, v, a, p):
            wr = site_wrenches(sites, p) if sites else None
            return K.inverse_dynamics(primary, q, v, a, wrenches=wr), ca.SX(0, 1)

        return PointDynamics(m, m, WRENCH_SIZE * len(sites), fn)
    gravity = tuple(float(g) for g in primary.gravity)

    def fn(q, v, a, p):
        W, o = [], 0
        kins = K.sites_kinematics(primary, K.forward_kinematics(primary, q, v, a), sites)  # one pass, every site
        for e, kin in zip(system.equipment, kins):
            W.append(e.wrench(p[o:o + e.nx], kin, gravity=gravity).to_vector())
            o += e.nx
        wr = site_wrenches(sites, ca.vertcat(*W)) if sites else None
        return K.inverse_dynamics(primary, q, v, a, wrenches=wr), ca.SX(0, 1)

    return PointDynamics(m, m, sum(e.nx for e in system.equipment), fn)
