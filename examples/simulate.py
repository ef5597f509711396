"""Simulate: the monolithic reference and a fixed-step run, saved as a run folder and read back.

The thesis's two-link arm carries a spring-mass-damper at its tip and is
released from rest at θ1 = −π/4.  ``eq.simulate`` with the default
``method="reference"`` integrates the assembled equations with CVODES
(rtol 1e-10); ``method="rk4"`` steps the same equations at fixed ``dt``.
The energy balance in ``meta["energy"]`` checks the reference against
physics (no input, so energy lost equals energy dissipated), and the two
runs check each other.
"""

import tempfile
from pathlib import Path

import numpy as np

import equipoise as eq
from equipoise.report.rundir import write_run

case = eq.get_case("two-link-smd", "intermediate")          # Table 3-1 of the thesis, θ1(0) = −π/4
system, x0 = case.system, case.x0
print("coordinates:", ", ".join(system.coordinate_names))   # theta1, theta2, smd.r

ref = eq.simulate(system, x0, t_end=1.0, dt=1e-3)            # CVODES, output every 1 ms
rk4 = eq.simulate(system, x0, t_end=1.0, dt=1e-3, method="rk4")

# physics: E(t) − E(0) + dissipated work = 0 up to the integrator's tolerance
balance = ref.meta["energy"]["max_abs_balance_error_J"]
print(f"reference: energy balance error {balance:.1e} J over 1 s")
assert balance < 1e-6

# RK4 at 1 ms against the reference: fourth order (measured 1.4e-10 rad)
gap = np.abs(rk4["theta1"] - ref["theta1"]).max()
print(f"rk4 at dt = 1 ms vs reference: max |Δθ1| = {gap:.1e} rad")
assert gap < 1e-8

# a run folder: trajectory.csv/.h5/.sto, coordinates.mot, summary.json, plots, report.html;
# eq.load_run reads it back with units and metadata
with tempfile.TemporaryDirectory() as tmp:
    files = write_run(ref, Path(tmp) / "run", system=system, animation=False)
    back = eq.load_run(Path(tmp) / "run")
    print("wrote", ", ".join(sorted(p.name for p in files.values())))
    assert np.array_equal(back["smd.r"], ref["smd.r"]) and back.units["smd.r"] == "m"
