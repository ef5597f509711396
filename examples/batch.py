"""Batch: many parameter variants of one system through one compiled step (or co-simulation loop).

``eq.simulate_batch`` makes the varied equipment parameters symbols of one
compiled RK4 step and runs every variant through it.  Each variant must
match a plain ``eq.simulate`` of a system built with that parameter value:
the check below rebuilds the stiffest variant and compares.
"""

import numpy as np

import equipoise as eq

arm = eq.planar_chain([1.2, 0.9], [1.2, 0.8])
stiffness = [250.0, 1000.0, 4000.0]                     # N/m


def system_with(k):
    return eq.assemble(arm, [eq.SpringMassDamper("smd", "tip2", mass=0.2, k=k, c=5.0)])


system = system_with(1000.0)
x0 = system.initial_state(q0=[0.0, 0.0])                # horizontal, at rest
batch = eq.simulate_batch(system, x0, variants={"smd.k": stiffness}, t_end=0.5, dt=1e-3)
for k, r in zip(stiffness, np.abs(batch["smd.r"]).max(axis=1)):
    print(f"k = {k:6.0f} N/m: max |r| = {r * 1e3:.2f} mm")

single = eq.simulate(system_with(stiffness[-1]), x0, t_end=0.5, dt=1e-3, method="rk4")
gap = np.abs(batch["smd.r"][-1] - single["smd.r"]).max()
print(f"batch variant vs its own simulate: max |Δr| = {gap:.1e} m")
assert gap < 1e-12                                      # the same RK4 on the same numbers

# the same variants co-simulated: body and spring-mass-damper stepped apart, one compiled loop for all
cobatch = eq.cosimulate_batch(system, x0, variants={"smd.k": stiffness}, t_end=0.5, dt=1e-3, scheme="implicit")
alone = eq.cosimulate(system_with(stiffness[-1]), x0, t_end=0.5, dt=1e-3, scheme="implicit").trajectory
gap = np.abs(cobatch["smd.r"][-1] - alone["smd.r"]).max()
print(f"co-simulated variant vs its own cosimulate: max |Δr| = {gap:.1e} m; "
      f"vs the monolithic run: {np.abs(cobatch['smd.r'] - batch['smd.r']).max():.1e} m")
assert gap < 1e-12
