"""Co-simulate: body and equipment stepped apart, coupled by a scheme, against the monolithic reference.

``eq.cosimulate`` steps the arm and its spring-mass-damper as two
subsystems that exchange the site's motion and the equipment's wrench at
each macro step ``dt``.  A zero-order hold (``"zoh"``) uses last step's
wrench and is first order in ``dt``; the ``"implicit"`` scheme solves the
coupling within the step and follows the reference as closely as RK4 on the
whole system does.  Both are measured against the monolithic reference.
"""

import numpy as np

import equipoise as eq

case = eq.get_case("two-link-smd", "horizontal")
system, x0 = case.system, case.x0
ref = eq.simulate(system, x0, t_end=0.5, dt=1e-3)

errors = {}
for scheme in ("zoh", "implicit"):
    run = eq.cosimulate(system, x0, t_end=0.5, dt=1e-3, scheme=scheme)   # RK4 in each subsystem
    errors[scheme] = float(np.abs(run.trajectory["smd.r"] - ref["smd.r"]).max())
    print(f"{scheme:9s} max |r − r_ref| = {errors[scheme]:.2e} m over 0.5 s at H = 1 ms")

assert errors["implicit"] < 1e-9                      # coupled within the step: RK4-level (measured 3.7e-11 m)
assert errors["implicit"] < errors["zoh"] / 1e3       # the hold's lag costs orders of magnitude (zoh: 1.2e-5 m)
