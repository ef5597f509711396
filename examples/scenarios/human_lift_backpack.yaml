# The box lift's system: a sagittal de Leva man (75 kg, 1.78 m) standing on his
# feet, a 10 kg box in his hands and a 15 kg backpack on springs at his back
# (the human-stand case's pack: k = 4000 N/m per axis, damping ratio 0.1).
# The same system as `equipoise predict human-lift --equipment backpack`.
name: human-lift-backpack
description: sagittal human, box in the hands, sprung backpack

model:
  human: {height: 1.78, mass: 75.0, sex: male, plane: sagittal, base: feet}

equipment:
  - type: rigid-payload
    name: box
    site: hand
    mass: 10.0                      # kg, its centre at the grip
  - type: point-mass-spring
    name: backpack
    site: back
    mass: 15.0                      # kg
    k: 4000.0                       # N/m per axis
    c: 48.98979485566357            # N·s/m: 2 ζ sqrt(k m), ζ = 0.1
    dims: 2
    rest: [-0.10, 0.0, 0.0]         # m, behind the back

horizon:
  t_end: 1.5
  dt: 0.01
