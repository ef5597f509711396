# A sagittal human (75 kg, 1.78 m, feet fixed) leans forward at the hips and back up in 1 s with a
# 15 kg backpack on a 2D spring-damper: how the effort depends on the pack, where to mount it, and
# what a calmer pack costs.
#   equipoise design examples/design/human_lean_design.yaml --out out/design-human
name: lean forward and back
system: {case: human-stand, variant: backpack}
horizon: 1.0                                      # s
objectives:
  - {kind: effort, weight: 1.0}
constraints:
  initial: {q: {ankle: 0, knee: 0, hip: 0, lumbar: 0, neck: 0, shoulder: 0, elbow: 0, wrist: 0},
            v: {ankle: 0, knee: 0, hip: 0, lumbar: 0, neck: 0, shoulder: 0, elbow: 0, wrist: 0}}
  waypoints: [{time: 0.5, q: {hip: 0.5}}]         # rad
  final: {q: {ankle: 0, knee: 0, hip: 0, lumbar: 0, neck: 0, shoulder: 0, elbow: 0, wrist: 0},
          v: {ankle: 0, knee: 0, hip: 0, lumbar: 0, neck: 0, shoulder: 0, elbow: 0, wrist: 0}}
  equipment_initial: equilibrium                  # the pack at its static sag
transcription: {kind: hermite-simpson, intervals: 10}
design:
  parameters: [backpack.mass, backpack.k_x, backpack.c_x, backpack.site_x, backpack.site_y]
  codesign: {backpack.site_x: [-0.25, -0.1], backpack.site_y: [0.0, 0.45]}   # m, trunk frame: behind it, how high
  front: {second: "peak:backpack.x_ddot", points: 4, fraction: 0.5}       # m/s², along the back's x axis
