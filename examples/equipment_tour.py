"""A tour of the equipment library on one arm.

A three-link planar arm carries four items at once: the thesis's
spring-mass-damper on link 1, an elastic pendulum (a swinging tool) on
link 2, a 3D sprung pack and a rigid payload on link 3.  The arm's model is
built once; the items are attached, and the monolithic reference is
assembled from the same definitions.  With light damping, the energy the
system loses equals the work its dampers dissipate.
"""

import numpy as np

import equipoise as eq

arm = eq.planar_chain([0.7, 0.5, 0.6], [1.0, 0.8, 0.5])
items = [
    eq.SpringMassDamper("smd", "tip1", mass=0.3, k=500.0, c=5.0),
    eq.Pendulum("tool", "tip2", mass=0.4, length=0.3, elastic=True, k_rod=800.0, c_rod=2.0),
    eq.PointMassSpring("pack", "tip3", mass=0.5, k=(300.0, 400.0, 500.0), c=1.0),
    eq.RigidPayload("weight", "tip3", mass=0.7, com=(0.05, 0.0, 0.0), I_c=np.diag([1e-3, 2e-3, 2e-3])),
]
system = eq.assemble(arm, items)
print("coordinates:", ", ".join(system.coordinate_names))

x0 = system.initial_state(q0=[-0.3, 0.4, 0.2])
traj = eq.simulate(system, x0, t_end=1.0, dt=1e-3)

energy = traj.meta["energy"]
print(f"energy lost {energy['E0_J'] - energy['E_end_J']:.6f} J, "
      f"dissipated {energy['dissipated_J']:.6f} J, balance error {energy['max_abs_balance_error_J']:.1e} J")
print(f"peak pack force |F| = {np.hypot(traj['pack.Fx'], traj['pack.Fy']).max():.2f} N")
assert energy["max_rel_balance_error"] < 1e-7
