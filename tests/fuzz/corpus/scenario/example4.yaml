# Paper section 5, example 4: the target is the singular point (0, 0.1501, 0.8) on the N = 0 circle, inside
# the deceleration region. At 1.2 s DARAC and HDRAC have converged; DRRAC still has about 2 mm to go.
# Orientation ignored: the controlled point is the wrist centre.
name: example4
description: target on the N = 0 circle; DRRAC converges slower than DARAC and HDRAC
duration: 2.0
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
  position: [0.0, 0.1501, 0.8]
  use_orientation: false
