# Designing the thesis lift's spring-mass-damper: how the optimal lift's effort depends on the
# equipment, which suspension and mount minimise it, and what a calmer payload costs.
#   equipoise design examples/design/lift_design.yaml --out out/design
name: lift
system: {scenario: ../scenarios/two_link_smd.yaml}
horizon: 0.9                                      # s
objectives:
  - {kind: effort, weight: 1.0}                   # Σ∫ τ² dt  [N²·m²·s]
constraints:
  initial: {q: {theta1: -1.5707963267948966, theta2: 0.0}, v: {theta1: 0.0, theta2: 0.0}}
  final: {q: {theta1: 0.0, theta2: 0.0}, v: {theta1: 0.0, theta2: 0.0}}
  equipment_initial: equilibrium                  # the mass hangs at r = m g / k
transcription: {kind: hermite-simpson, intervals: 30}
design:
  parameters: [smd.mass, smd.k, smd.c, smd.site_x, duration]   # dJ*/dp and the trajectory's derivatives
  codesign: {smd.k: [100, 5000], smd.c: [1, 200], smd.site_x: [0.2, 0.9]}   # N/m, N s/m, m along link 2
  front: {second: "peak:smd.r_ddot", points: 6, fraction: 0.3}   # effort against the payload's peak acceleration
