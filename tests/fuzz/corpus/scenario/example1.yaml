# Paper section 5, example 1: an infeasible region (inside the N = 0 circle) lies between start and target.
# DARAC touches the circle several times before it reaches the target; HDRAC touches once, then slides along
# the circle. Orientation ignored: the controlled point is the wrist centre.
name: example1
description: infeasible region between start and target; DARAC bounces off the N = 0 circle, HDRAC slides along it
duration: 4.0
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
