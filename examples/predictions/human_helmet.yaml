# The helmet head turn as a prediction problem file: from standing at rest,
# turn the head by 90 degrees about the neck's axis in 0.6 s, every other
# coordinate back at 0 and at rest at the end, at minimum effort, the helmet
# (a rigid payload) on the head.  The same problem as `equipoise predict
# human-helmet --equipment helmet` (equipoise.prediction.human_tasks.head_turn_problem).
#   equipoise predict examples/predictions/human_helmet.yaml --out out/helmet-file
name: head turn (helmet)
system: {scenario: ../scenarios/human_helmet.yaml}
horizon: 0.6                                      # s
objectives:
  - {kind: effort, weight: 1.0}                   # Σ∫ τ² dt  [N²·m²·s]
  - {kind: acceleration, weight: 1.0e-3}          # Σ∫ a² dt: a light regulariser (the torques are a few N·m)
constraints:
  initial:
    q: {lumbar_flexion: 0, lumbar_bending: 0, lumbar_rotation: 0, neck_flexion: 0, neck_bending: 0, neck_rotation: 0, shoulder_flexion_r: 0, shoulder_adduction_r: 0, shoulder_rotation_r: 0, elbow_r: 0, wrist_r: 0, shoulder_flexion_l: 0, shoulder_adduction_l: 0, shoulder_rotation_l: 0, elbow_l: 0, wrist_l: 0, hip_flexion_r: 0, hip_adduction_r: 0, hip_rotation_r: 0, knee_r: 0, ankle_r: 0, hip_flexion_l: 0, hip_adduction_l: 0, hip_rotation_l: 0, knee_l: 0, ankle_l: 0}
    v: {lumbar_flexion: 0, lumbar_bending: 0, lumbar_rotation: 0, neck_flexion: 0, neck_bending: 0, neck_rotation: 0, shoulder_flexion_r: 0, shoulder_adduction_r: 0, shoulder_rotation_r: 0, elbow_r: 0, wrist_r: 0, shoulder_flexion_l: 0, shoulder_adduction_l: 0, shoulder_rotation_l: 0, elbow_l: 0, wrist_l: 0, hip_flexion_r: 0, hip_adduction_r: 0, hip_rotation_r: 0, knee_r: 0, ankle_r: 0, hip_flexion_l: 0, hip_adduction_l: 0, hip_rotation_l: 0, knee_l: 0, ankle_l: 0}
  final:
    q: {lumbar_flexion: 0, lumbar_bending: 0, lumbar_rotation: 0, neck_flexion: 0, neck_bending: 0, neck_rotation: 1.5707963267948966, shoulder_flexion_r: 0, shoulder_adduction_r: 0, shoulder_rotation_r: 0, elbow_r: 0, wrist_r: 0, shoulder_flexion_l: 0, shoulder_adduction_l: 0, shoulder_rotation_l: 0, elbow_l: 0, wrist_l: 0, hip_flexion_r: 0, hip_adduction_r: 0, hip_rotation_r: 0, knee_r: 0, ankle_r: 0, hip_flexion_l: 0, hip_adduction_l: 0, hip_rotation_l: 0, knee_l: 0, ankle_l: 0}
    v: {lumbar_flexion: 0, lumbar_bending: 0, lumbar_rotation: 0, neck_flexion: 0, neck_bending: 0, neck_rotation: 0, shoulder_flexion_r: 0, shoulder_adduction_r: 0, shoulder_rotation_r: 0, elbow_r: 0, wrist_r: 0, shoulder_flexion_l: 0, shoulder_adduction_l: 0, shoulder_rotation_l: 0, elbow_l: 0, wrist_l: 0, hip_flexion_r: 0, hip_adduction_r: 0, hip_rotation_r: 0, knee_r: 0, ankle_r: 0, hip_flexion_l: 0, hip_adduction_l: 0, hip_rotation_l: 0, knee_l: 0, ankle_l: 0}
  equipment_initial: rest
transcription: {kind: hermite-simpson, intervals: 15}
coupling: {kind: simultaneous}
