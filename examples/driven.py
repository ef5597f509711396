"""Driven solves: each half of the system with the other half's motion prescribed (thesis §3.4 and §3.5).

``eq.drive_secondary`` moves the equipment alone under a known body motion
(here the reference's own), and ``eq.drive_primary`` moves the body alone
loaded by a known equipment motion.  Fed the reference's motion, each must
give back the reference's other half: that is the check.
"""

import numpy as np

import equipoise as eq

case = eq.get_case("two-link-smd", "horizontal")
system, x0 = case.system, case.x0
ref = eq.simulate(system, x0, t_end=0.5, dt=1e-3)

# §3.4: the spring-mass-damper driven by the arm's motion; "frozen" is the thesis's per-step closed form
body = eq.SampledMotion.from_trajectory(ref, system.primary.coordinate_names)
for method in ("frozen", "rk4"):
    smd = eq.drive_secondary(system, motion=body, method=method)
    err = np.abs(smd["smd.r"] - ref["smd.r"]).max()
    print(f"drive_secondary ({method:6s}): max |r − r_ref| = {err:.2e} m")
    # frozen: the body's motion held over each step, first order (measured 1.6e-5 m); rk4: 2.5e-11 m
    assert err < (1e-4 if method == "frozen" else 1e-9)

# §3.5: the arm loaded by the equipment's motion
pack = eq.SampledMotion.from_trajectory(ref, ["smd.r"])
arm = eq.drive_primary(system, x0, motion=pack, method="rk4")
err = np.abs(arm["theta1"] - ref["theta1"]).max()
print(f"drive_primary (rk4):     max |θ1 − θ1_ref| = {err:.2e} rad")
assert err < 1e-8                                       # measured 2.9e-10 rad
