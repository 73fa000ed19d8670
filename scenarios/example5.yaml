# Paper section 5, example 5: start at the singular point (0, 0.1501, 0.8) (N = 0) and move along the
# degenerated direction to (0, 0.2, 0.8). The arm can leave the singular point only through the small
# offset from it (initial.singular_offset), so each damping factor shows a different delay: rho2 leaves
# first, then rho1 and rho4, then rho3. Run it once per damping factor (tools/hdrac launch --damping rhoN).
name: example5
description: leaving the N = 0 singular point; the delay depends on the damping factor (rho2 fastest)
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
  enforce_torque_limits: false
initial:
  position: [0.0, 0.1501, 0.8]
  orientation: [1, 0, 0, 0]
  arm: right
  elbow: up
  singular_offset: 1.0e-4
target:
  position: [0.0, 0.2, 0.8]
  use_orientation: false
