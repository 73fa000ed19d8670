# Paper section 5, example 2: the target is outside the workspace (inside the N = 0 circle).
# DARAC oscillates at the boundary; HDRAC moves along it and comes to rest at the boundary point nearest
# the target. Orientation ignored: the controlled point is the wrist centre.
name: example2
description: target outside the workspace; DARAC oscillates at the boundary, HDRAC stops at the nearest boundary point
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
  position: [-0.05, 0.05, 0.8]
  use_orientation: false
