# A path through the infeasible region: example 1's start to its target as a minimum-jerk line over 2 s.
# The line enters the N = 0 cylinder (r_xy < d2 - d3 = 0.1501 m) 115 mm deep; 68 % of it lies inside, and
# the set-point is inside from 0.62 s to 1.42 s. RAC diverges there; the damped schemes slide along the
# cylinder and catch up once the set-point is reachable again. Orientation ignored: the wrist centre.
name: path-through-hole
description: minimum-jerk line from example 1's start to its target, through the N = 0 cylinder
duration: 5.0
controller:
  scheme: hdrac
  variant: dddlsm
  task: position
  damping: rho2
  period: 0.003
  kp: 64
  kd: 16
  delta: 0.02
plant:
  physics_step: 0.00025
  enforce_torque_limits: false
initial:
  position: [-0.1, 0.2, 0.8]
  orientation: [1, 0, 0, 0]
  arm: right
  elbow: up
target:
  position: [0.15, -0.15, 0.6]
  use_orientation: false
trajectory:
  kind: line
  to: [0.15, -0.15, 0.6]
  duration: 2.0
