# The fault tests' quiet scenario: example 2's arm and gains with no target, so the controller holds the
# start pose (its wrist centre and joints 4..6) by computed torque. Torques stay near gravity compensation,
# well inside the URDF's limits, which the plant enforces here (clip): a command beyond them can only come
# from bad input getting through.
name: hold
description: hold the start pose of example 2 (fault tests)
duration: 3.0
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
  enforce_torque_limits: true
initial:
  position: [-0.1, 0.2, 0.8]
  orientation: [1, 0, 0, 0]
  arm: right
  elbow: up
