# The lift task as a prediction problem file: the thesis's two-link arm with its
# spring-mass-damper (the scenario file beside this folder), lifted from hanging
# to horizontal in 0.9 s at minimum effort, at rest at both ends.
#   equipoise predict examples/predictions/lift.yaml --out out/lift
name: lift
system: {scenario: ../scenarios/two_link_smd.yaml}
horizon: 0.9                                      # s
objectives:
  - {kind: effort, weight: 1.0}                   # Σ∫ τ² dt  [N²·m²·s]
constraints:
  initial: {q: {theta1: -1.5707963267948966, theta2: 0.0}, v: {theta1: 0.0, theta2: 0.0}}
  final: {q: {theta1: 0.0, theta2: 0.0}, v: {theta1: 0.0, theta2: 0.0}}
  equipment_initial: equilibrium                  # the mass hangs at r = m g / k
  torque_limits: {theta1: 60.0, theta2: 40.0}     # N·m
transcription: {kind: hermite-simpson, intervals: 100}
coupling: {kind: simultaneous}
starts: 4                                          # the lift has two local minima
