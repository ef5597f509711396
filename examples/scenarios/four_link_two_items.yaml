# A four-link planar arm carrying two items on different links: a
# spring-mass-damper at the tip of link 4 and a rigid camera payload at the
# middle of link 2.  Joint 1 is damped; the arm starts folded.
name: four-link-two-items
description: four rods, a spring-mass-damper on link 4 and a rigid payload on link 2

model:
  planar_chain:
    lengths: [0.8, 0.7, 0.6, 0.5]   # m
    masses: [2.0, 1.5, 1.0, 0.6]    # kg
    damping: [0.5, 0.0, 0.0, 0.0]   # N·m·s/rad, joint 1 only
  sites:                            # tip1 .. tip4 come with the chain; one more:
    - name: mid2
      body: link2
      pos: [0.35, 0.0, 0.0]         # m, halfway along link 2

equipment:
  - type: spring-mass-damper
    name: smd
    site: tip4
    mass: 0.15
    k: 600.0
    c: 8.0
    axis: [1.0, 0.0, 0.0]           # along link 4
  - type: rigid-payload
    name: camera
    site: mid2
    mass: 0.4                       # kg
    com: [0.0, 0.05, 0.0]           # m, 5 cm above the link axis
    inertia: [2.0e-4, 2.0e-4, 3.0e-4]   # kg·m², principal moments about the payload's centre

initial_state:
  q:
    theta1: -0.5                    # rad
    theta2: 0.6
    theta3: 0.4
    theta4: -0.3
    smd.r: 0.01                     # m, the spring starts stretched by 1 cm

horizon:
  t_end: 2.0
  dt: 0.001
