"""Designing the thesis lift's spring-mass-damper: sensitivities of the optimal lift, then co-design.

Run: python examples/design_lift.py
"""

from equipoise.design.api import design_sensitivities
from equipoise.design.codesign import codesign
from equipoise.prediction import HermiteSimpson
from equipoise.prediction.solve import predict
from equipoise.prediction.tasks import lift_problem

problem = lift_problem()
grid = HermiteSimpson(20)
start = predict(problem, transcription=grid)  # the optimal lift with the thesis's equipment

s = design_sensitivities(problem, ["smd.mass", "smd.k", "smd.c", "smd.site_x"], transcription=grid, start=start)
for row in s.rows():
    print(f"dJ*/d{row['parameter']:11s} = {row['dJ_dp']:+.4e} per {row['unit']:6s} "
          f"(elasticity {row['elasticity']:+.3f})")

r = codesign(problem, {"smd.k": (100, 5000), "smd.c": (1, 200), "smd.site_x": (0.2, 0.9)}, transcription=grid,
             start=start)
print(f"co-design: J* {r.nominal_objective:.4f} -> {r.objective:.4f}")
for name, value in r.theta.items():
    print(f"  {name:11s} = {value:10.4f}  dJ*/dp = {r.gradient[name]:+.2e}  {r.at_bound[name] or 'interior'}")
