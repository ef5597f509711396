"""FMI round trip: export an item as an FMI 3 FMU, import it back as equipment, co-simulate.

``export_fmu`` builds the spring-mass-damper of the two-link case as a co-simulation FMU (CasADi C
of its dynamics and wrench, RK4 inside); ``FmuEquipment`` couples that FMU to the same arm.  The
co-simulation through the FMU equals the native one, scheme for scheme, to rounding.  Needs the
``fmi`` extra (FMPy) and a C compiler.
"""

import os
import time

import numpy as np

import equipoise as eq
from equipoise.fmi import FmuEquipment, export_fmu
from equipoise.system.assembly import assemble

case = eq.get_case("two-link-smd")
path = export_fmu(case.system, "smd", "smd.fmu")                     # FMI 3 co-simulation, RK4, 1 sub-step
item = FmuEquipment("smd", "tip2", fmu=path)                         # checked against its modelDescription
system = assemble(case.system.primary, [item])
x0 = system.initial_state(case.x0[:2], case.x0[4:6])                  # the arm's state; the FMU holds the item's

print(f"load average {os.getloadavg()[0]:.1f}; item meta: jacobian from {item.parameters()['jacobian']}")
for scheme in ("zoh", "implicit3-c1"):
    t = time.process_time()
    native = eq.cosimulate(case.system, case.x0, t_end=0.5, dt=1e-3, scheme=scheme).trajectory
    t_native, t = time.process_time() - t, time.process_time()
    fmu = eq.cosimulate(system, x0, t_end=0.5, dt=1e-3, scheme=scheme).trajectory
    t_fmu = time.process_time() - t
    diff = max(float(np.abs(native[c] - fmu[c]).max()) for c in ("theta1", "theta2", "smd.Fx", "smd.Fy"))
    print(f"{scheme:13s} max |native − FMU| = {diff:.1e}   CPU native {t_native:.3f} s, through the FMU {t_fmu:.3f} s")
    assert diff < 1e-12
