# A 3D arm (Z up): a base yawing about the vertical, a shoulder and an elbow
# pitching about their y axes.  It carries three kinds of equipment: a 3D
# point-mass spring (a suspended sensor) at the wrist, an elastic pendulum
# (a hanging cable with a load) under the upper arm, and a rigid payload
# (a battery) on the turret.
name: spatial-arm-mixed
description: a 3D three-joint arm with a point-mass spring, an elastic pendulum and a rigid payload

model:
  name: spatial-arm
  gravity: [0.0, 0.0, -9.81]
  bodies:
    - name: turret
      mass: 3.0
      com: [0.0, 0.0, 0.1]
      inertia: [0.02, 0.02, 0.015]            # diagonal, kg·m²
    - name: upper_arm
      mass: 1.5
      com: [0.3, 0.0, 0.0]
      inertia: [0.002, 0.046, 0.046]
    - name: forearm
      mass: 0.8
      com: [0.25, 0.0, 0.0]
      inertia: [0.001, 0.017, 0.017, 0.0, 0.0, 0.0]   # Ixx Iyy Izz Ixy Ixz Iyz
  joints:
    - name: yaw
      type: revolute
      parent: world
      child: turret
      axis: [0.0, 0.0, 1.0]
      spring: {k: 0.0, c: 0.2}                # viscous bearing, N·m·s/rad
    - name: shoulder
      type: revolute
      parent: turret
      child: upper_arm
      axis: [0.0, 1.0, 0.0]
      origin: {xyz: [0.0, 0.0, 0.2]}
      limits: {lower: -2.0, upper: 2.0}
    - name: elbow
      type: revolute
      parent: upper_arm
      child: forearm
      axis: [0.0, 1.0, 0.0]
      origin: {xyz: [0.6, 0.0, 0.0]}
      spring: {k: 2.0, c: 0.05, q0: 0.0}      # a compliant elbow, N·m/rad
  sites:
    - name: wrist
      body: forearm
      pos: [0.5, 0.0, 0.0]
    - name: hook
      body: upper_arm
      pos: [0.3, 0.0, -0.05]
      rpy: [0.0, 0.0, 0.0]
    - name: deck
      body: turret
      pos: [0.05, 0.0, 0.15]

equipment:
  - type: point-mass-spring
    name: sensor
    site: wrist
    mass: 0.1
    k: [400.0, 400.0, 250.0]                  # N/m along the site's x, y, z
    c: 1.5                                    # N·s/m, the same on every axis
    dims: 3
  - type: pendulum
    name: cable
    site: hook
    mass: 0.3
    length: 0.25
    axis: [0.0, 1.0, 0.0]                     # swings in the arm's plane
    direction: [0.0, 0.0, -1.0]               # hangs down at phi = 0
    c_hinge: 0.01
    elastic: true
    k_rod: 3000.0                             # N/m, cable stretch
    c_rod: 5.0
  - type: rigid-payload
    name: battery
    site: deck
    mass: 0.9
    com: [0.0, 0.0, 0.03]
    inertia: [[0.001, 0.0, 0.0], [0.0, 0.0012, 0.0], [0.0, 0.0, 0.0008]]

initial_state:
  q:
    shoulder: -0.4
    elbow: 0.8
    cable.phi: 0.2
  v:
    yaw: 0.5                                  # rad/s, the turret starts turning

horizon:
  t_end: 2.0
  dt: 0.002
