# The helmet head turn's system: the 3D de Leva man (75 kg, 1.78 m) rooted at
# the pelvis, a 1.5 kg helmet at head_top whose centre of mass sits 5 cm in
# front of the head's (a rigid payload).  The same system as
# `equipoise predict human-helmet --equipment helmet`.
name: human-helmet
description: 3D human rooted at the pelvis, a helmet on the head

model:
  human: {height: 1.78, mass: 75.0, sex: male, plane: 3d, base: pelvis}

equipment:
  - type: rigid-payload
    name: helmet
    site: head_top
    mass: 1.5                                # kg
    com: [0.05, -0.12422025985066054, 0.0]   # m in the site frame: the head's centre of mass, 5 cm ahead

horizon:
  t_end: 0.6
  dt: 0.01
