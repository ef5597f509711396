"""Instruction counts of the main generated Functions, for three models.

The size of a CasADi ``SX`` Function (``Function.n_instructions()``) is what
the generated C executes per call, so it is a load-independent measure of the
kernel's cost.  The models:

* ``two-link-smd``: the thesis's two-link arm with a spring-mass-damper at the tip (built-in case);
* ``chain8-smd``: an 8-link planar chain with a spring-mass-damper at the tip;
* ``tree12``: a 12-body random 3D tree (seed 7) with four items of equipment on four sites.

``model kin (every site)`` is the kinematics of every site of the body from
one forward pass; ``model kin_<site> (sum)`` the same records from one
Function per site, each walking the tree again.

Run: ``PYTHONPATH=src python benchmarks/instruction_counts.py``
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from equipoise.cases.builtin import get_case
from equipoise.dynamics.functions import model_functions
from equipoise.equipment.types import Pendulum, PointMassSpring, SpringMassDamper
from equipoise.model.builders import planar_chain
from equipoise.model.random_tree import random_tree
from equipoise.prediction.coupling import Staggered, point_dynamics
from equipoise.prediction.staggered import EquipmentResimulation
from equipoise.system.assembly import System, assemble
from equipoise.system.monolithic import SystemFunctions
from equipoise.system.subsystems import EquipmentSubsystem, PrimarySubsystem


def models() -> dict[str, System]:
    chain = planar_chain([0.5] * 8, [1.0] * 8, name="chain8")
    tree = random_tree(np.random.default_rng(7), 12, name="tree12")
    return {
        "two-link-smd": get_case("two-link-smd").system,
        "chain8-smd": assemble(chain, [SpringMassDamper("smd", "tip8", mass=0.2, k=1000.0, c=30.0)]),
        "tree12": assemble(tree, [
            SpringMassDamper("smd", "s11_0", mass=0.2, k=1000.0, c=30.0),
            Pendulum("pend", "s7_0", mass=0.3, length=0.4),
            PointMassSpring("pms", "s5_0", mass=0.1, k=500.0, c=5.0),
            SpringMassDamper("smd2", "s9_0", mass=0.2, k=800.0, c=10.0, axis=(0, 0, 1)),
        ]),
    }


def counts(system: System) -> dict[str, int]:
    """``{function: n_instructions}`` of the monolithic, subsystem and per-model Functions."""
    mono = SystemFunctions(system)
    prim = PrimarySubsystem.of(system)
    out = {
        "monolithic.ode": mono.ode.n_instructions(),
        "monolithic.outputs": mono.outputs.n_instructions(),
        "primary.ode": prim.ode.n_instructions(),
        "primary.kin": prim.kin.n_instructions(),
        "primary.coupling": prim.coupling.n_instructions(),
    }
    items = [EquipmentSubsystem.of(system, e.name) for e in system.equipment]
    out["equipment.wrench (sum)"] = sum(it.wrench.n_instructions() for it in items)
    out["equipment.feedthrough (sum)"] = sum(it.feedthrough.n_instructions() for it in items)
    out["prediction site_kin"] = EquipmentResimulation(system, 4)._functions[0].n_instructions()
    pd = point_dynamics(system, Staggered(exchange="state"))
    q, v, a, p = (ca.SX.sym(s, n) for s, n in (("q", pd.nc), ("v", pd.nc), ("a", pd.nc), ("p", pd.n_param)))
    out["prediction point (state)"] = ca.Function("pd", [q, v, a, p], list(pd.fn(q, v, a, p))).n_instructions()
    fns = model_functions(system.primary)
    out["model kin (every site)"] = fns["kin"].n_instructions()
    out["model kin_<site> (sum)"] = sum(f.n_instructions() for k, f in fns.items() if k.startswith("kin_"))
    return out


def main() -> None:
    for name, system in models().items():
        print(f"{name}: nq={system.nq}, sites on the body={len(system.primary.sites)}, "
              f"items={len(system.equipment)}")
        for fn, n in counts(system).items():
            print(f"  {fn:<26} {n:>8,}")


if __name__ == "__main__":
    main()
