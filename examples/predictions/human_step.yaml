# One walking step with a 20 kg backpack as a prediction problem file: half a
# gait cycle at 1.2 m/s in 0.55 s, the right foot flat in stance (its heel and
# toe contact forces are decision variables), the left foot swinging, the
# final state the initial one with the legs swapped and the pelvis one step
# ahead, at minimum effort.  The same problem as `equipoise predict human-step
# --equipment backpack` (equipoise.prediction.walk_task.step_problem), started
# from the same mirrored-stance guess.
#   equipoise predict examples/predictions/human_step.yaml --out out/human-step-file
name: walking step (backpack)
system: {scenario: ../scenarios/human_step_backpack.yaml}
horizon: 0.55                                     # s
objectives:
  - {kind: effort, weight: 1.0}                   # Σ∫ τ² dt over the driven joints  [N²·m²·s]
  - {kind: acceleration, weight: 1.0e-4}          # Σ∫ a² dt: damps the light arm and head
  - {kind: acceleration, weight: 1.0, coordinates: [pelvis_tx, pelvis_ty, pelvis_tilt]}   # no force chatter
constraints:
  equipment_initial: free                         # the pack's start is the optimiser's (and periodic)
  contacts: {sites: [heel_r, toe_r], unactuated: [pelvis_tx, pelvis_ty, pelvis_tilt], friction: 0.8}
  periodic:
    swap: [[hip_r, hip_l], [knee_r, knee_l], [ankle_r, ankle_l]]
    shift: {pelvis_tx: 0.66}                      # m: 1.2 m/s × 0.55 s
  site_heights:                                   # the swinging foot above the floor, 2 cm at mid-step
    - {site: heel_l, above: 0.0}
    - {site: toe_l, above: 0.0}
    - {site: heel_l, above: 0.02, times: [0.275]}
    - {site: toe_l, above: 0.02, times: [0.275]}
  joint_limits:                                   # rad, anatomical ranges (flexion positive)
    pelvis_tilt: [-0.5, 0.5]
    lumbar: [-0.3, 0.8]
    neck: [-0.5, 0.5]
    shoulder: [-0.8, 1.5]
    elbow: [0.0, 2.4]
    wrist: [-0.7, 0.7]
    hip_r: [-0.6, 1.2]
    knee_r: [0.0, 1.6]
    ankle_r: [-0.6, 0.6]
    hip_l: [-0.6, 1.2]
    knee_l: [0.0, 1.6]
    ankle_l: [-0.6, 0.6]
  limits_at_every_sample: true
transcription: {kind: hermite-simpson, intervals: 16, interpolate_controls: true}
coupling: {kind: simultaneous}
guess: {kind: walking-step}
