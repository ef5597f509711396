# The thesis's two-link case (Choi 2012, Table 3-1): two uniform rods in the
# vertical plane, a spring-mass-damper at the tip of link 2 sliding along the
# link, released at rest from the intermediate position θ1 = −π/4, θ2 = 0.
# The same system as the built-in case `equipoise simulate two-link-smd`.
name: two-link-smd
description: two rods with a spring-mass-damper at the tip of link 2 (Table 3-1)

model:
  name: two-link
  gravity: [0.0, -9.81, 0.0]        # m/s², planar convention: Y up
  planar_chain:                     # uniform rods, revolute joints about z, sites tip1, tip2
    lengths: [1.2, 0.9]             # m
    masses: [1.2, 0.8]              # kg
    joint_names: [theta1, theta2]   # θ2 is relative to link 1

equipment:
  - type: spring-mass-damper
    name: smd
    site: tip2
    mass: 0.2                       # kg
    k: 1000.0                       # N/m
    c: 30.0                         # N·s/m (c² = 900 > 4mk = 800: overdamped)
    r0: 0.0                         # m, spring rest length
    axis: [1.0, 0.0, 0.0]           # along link 2

initial_state:
  q:
    theta1: -0.7853981633974483     # rad, −π/4 (the float nearest to it)
  # unlisted coordinates and all velocities start at 0

horizon:
  t_end: 3.0                        # s
  dt: 0.001                         # s, output interval (reference) or step (fixed-step)
