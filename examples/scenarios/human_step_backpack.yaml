# The walking step's system: a sagittal de Leva man (75 kg, 1.78 m) with both
# legs on a floating pelvis, and a 20 kg backpack on springs at his back (the
# human-stand case's spring: k = 4000 N/m per axis, damping ratio 0.1).
# The same system as `equipoise predict human-step --equipment backpack`.
name: human-step-backpack
description: two-legged sagittal human on a floating pelvis, sprung backpack

model:
  human: {height: 1.78, mass: 75.0, sex: male, plane: sagittal, base: floating, legs: both}

equipment:
  - type: point-mass-spring
    name: backpack
    site: back
    mass: 20.0                      # kg
    k: 4000.0                       # N/m per axis
    c: 56.568542494923804           # N·s/m: 2 ζ sqrt(k m), ζ = 0.1
    dims: 2
    rest: [-0.10, 0.0, 0.0]         # m, behind the back

horizon:
  t_end: 0.55
  dt: 0.01
