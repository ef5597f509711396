# The box lift as a prediction problem file: lift a 10 kg box from 0.2 m to
# 1.0 m high in 1.5 s, feet on the ground, with a sprung 15 kg backpack, at
# minimum effort.  The same problem as `equipoise predict human-lift
# --equipment backpack` (equipoise.prediction.human_tasks.box_lift_problem),
# solved here from the interpolated guess (the built-in task also starts from
# a squat and a stoop and keeps the better).
#   equipoise predict examples/predictions/human_lift.yaml --out out/human-lift
name: human lift (backpack)
system: {scenario: ../scenarios/human_lift_backpack.yaml}
horizon: 1.5                                      # s
objectives:
  - {kind: effort, weight: 1.0}                   # Σ∫ τ² dt  [N²·m²·s]
  - {kind: acceleration, weight: 1.0}             # Σ∫ a² dt: keeps the light arm and neck from chattering
constraints:
  initial: {v: {ankle: 0, knee: 0, hip: 0, lumbar: 0, neck: 0, shoulder: 0, elbow: 0, wrist: 0}}
  final: {v: {ankle: 0, knee: 0, hip: 0, lumbar: 0, neck: 0, shoulder: 0, elbow: 0, wrist: 0}}
  equipment_initial: rest                         # the pack at rest in the start posture found
  ground: {friction: 0.8}                         # unilateral, friction pyramid, CoP heel to toe
  sites:
    - {site: hand, time: 0.0, position: {x: 0.35, y: 0.20}}   # m: the box on the floor, ahead of the feet
    - {site: hand, time: 1.5, position: {x: 0.30, y: 1.00}}
  site_heights: [{site: head_top, above: 0.801}]  # 0.45 of stature: the trunk cannot fold through the thighs
  site_ahead: [{site: hand, of: pelvis_belt, by: 0.15}]   # the box stays before the belly
  joint_limits:                                   # rad, anatomical ranges
    ankle: [-0.6, 0.7]
    knee: [0.0, 2.4]
    hip: [-0.3, 2.0]
    lumbar: [-0.3, 0.8]
    neck: [-0.5, 0.5]
    shoulder: [0.0, 2.5]
    elbow: [0.0, 2.6]
    wrist: [-0.7, 0.7]
  limits_at_every_sample: true
  max_rate: 8.0                                   # rad/s
transcription: {kind: hermite-simpson, intervals: 20}
coupling: {kind: simultaneous}
