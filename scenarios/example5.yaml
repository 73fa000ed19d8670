# Paper section 5, example 5: start at the singular point (0, 0.1501, 0.8) (N = 0) and move along the
# degenerated direction to (0, 0.2, 0.8). The start is the singular point itself (initial.singular_offset
# 0, N about 6e-17 m): the law cannot move the arm along the degenerated direction there, and only a
# perturbation of the state frees it. On the ODE plant its own numerical error does, and each damping factor
# shows a different delay: rho2 leaves first (about 2.5 s), then rho1 and rho4 (6 s), then rho3 (9 s); on
# MuJoCo the arm stays (docs/results.md, "Why the two engines split two verdicts"); from a start 1e-9 rad
# off on joint 2 both engines leave, in the same order. Run it once per damping factor (tools/hdrac launch
# --damping rhoN). A small offset shortens the delays (1e-4 m, N = 5.5 mm: 0.34 to 0.43 s).
name: example5
description: leaving the N = 0 singular point; the delay depends on the damping factor (rho2 fastest)
duration: 12.0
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
  singular_offset: 0.0
target:
  position: [0.0, 0.2, 0.8]
  use_orientation: false
