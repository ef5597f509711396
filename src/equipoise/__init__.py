"""equipoise: how bodies move when they carry equipment, and what the equipment does back.

The primary system (a kinematic tree) carries equipment (secondary systems)
attached at sites.  One dynamics kernel, written once on CasADi symbols,
serves the monolithic reference, co-simulation and predictive dynamics.

Each mode has one name here, and they share their conventions: the system
first, then ``x0`` (the initial state ``[q; v]``), then keyword-only
options; a fixed-step integrator is ``method=`` (a name such as ``"rk4"`` or
a :class:`~equipoise.integrate.ButcherTableau`).

==========================  ============================================================
``simulate``                the monolithic reference (CVODES) or a fixed-step run
``cosimulate``              body and equipment stepped apart, coupled by a ``scheme``
``drive_secondary``         the equipment driven by a known body motion (thesis §3.4)
``drive_primary``           the body loaded by a known equipment motion (thesis §3.5)
``predict``                 predictive dynamics: an optimal motion with the equipment coupled in
``simulate_batch``          many parameter variants through one compiled step
``cosimulate_batch``        many co-simulation variants through one compiled loop
``run_sweep``               many variants of any mode, resumable, on processes or Dask
``load_run``                a saved run folder back as a :class:`Trajectory`
==========================  ============================================================

Bodies: ``planar_chain``, ``human`` (de Leva), ``load_model`` (URDF/MJCF), ``mass_report``;
inputs over time: ``InputSignal``, ``PDController``.

Names are imported on first use, so ``import equipoise`` stays light.
"""

from __future__ import annotations

import importlib

__version__ = "0.1.0"

# name -> module that defines it (imported on first access)
_EXPORTS = {
    # model and equipment
    "Body": "equipoise.model.description", "Inertial": "equipoise.model.description",
    "Joint": "equipoise.model.description", "JointSpring": "equipoise.model.description",
    "Model": "equipoise.model.description", "Site": "equipoise.model.description",
    "planar_chain": "equipoise.model.builders", "human": "equipoise.model.human",
    "load_model": "equipoise.scenario.importer", "mass_report": "equipoise.system.mass_report",
    "Equipment": "equipoise.equipment.base", "Pendulum": "equipoise.equipment.types",
    "PointMassSpring": "equipoise.equipment.types", "RigidPayload": "equipoise.equipment.types",
    "SpringMassDamper": "equipoise.equipment.types",
    "AttachmentKinematics": "equipoise.dynamics.records", "Wrench": "equipoise.dynamics.records",
    "System": "equipoise.system.assembly", "assemble": "equipoise.system.assembly",
    # inputs
    "get_case": "equipoise.cases.builtin", "load_scenario": "equipoise.scenario.loader",
    "SampledMotion": "equipoise.driven.motion",
    "InputSignal": "equipoise.system.signals", "PDController": "equipoise.system.signals",
    # the modes
    "simulate": "equipoise.simulation.run", "simulate_batch": "equipoise.simulation.batch",
    "cosimulate": "equipoise.coupling.master", "cosimulate_batch": "equipoise.coupling.variants",
    "drive_secondary": "equipoise.driven.secondary",
    "drive_primary": "equipoise.driven.primary", "predict": "equipoise.prediction.solve",
    "PredictionProblem": "equipoise.prediction.problem",
    "load_sweep": "equipoise.sweeps.spec", "run_sweep": "equipoise.sweeps.runner",
    # results
    "Trajectory": "equipoise.results.trajectory", "load_run": "equipoise.report.rundir",
    # errors
    "EquipoiseError": "equipoise.errors", "InputError": "equipoise.errors", "RunError": "equipoise.errors",
    "InvalidModelError": "equipoise.errors",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str):
    try:
        module = _EXPORTS[name]
    except KeyError:
        raise AttributeError(f"module 'equipoise' has no attribute '{name}'") from None
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value  # later lookups skip this function
    return value


def __dir__():
    return sorted(set(globals()) | set(_EXPORTS))
