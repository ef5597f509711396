# The thesis's two-link arm released from horizontal, over the spring-mass-damper's stiffness and damping:
# how far does the mass travel, and how hard does it pull on the arm?
name: smd-design
base: {case: two-link-smd, variant: horizontal}
mode: simulate
options: {t_end: 3.0, dt: 0.001, method: rk4}
parameters:
  smd.k: {range: [250, 4000], count: 9, scale: log}
  smd.c: {values: [5, 15, 30, 60]}
sampling: grid
outputs: [max_abs:smd.r, final:theta1, rms:smd.r_dot]
batch: 36
