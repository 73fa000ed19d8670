# Paper section 5, example 3: orientation degeneracy. The tool keeps pointing along +z while the tool point
# moves to (-0.0203, 0.1501, 1.0049), where the arm points straight up with q5 = 0. The literal setup is
# symmetric and shows no self-motion, so a kick on joint 4's rate at t = 2 s (the disturbance block) starts
# one: DARAC keeps q4' = -q6' != 0, HDRAC stops both.
name: example3
description: orientation degeneracy at q5 = 0; after a kick on q4', DARAC keeps self-motion, HDRAC stops it
duration: 4.0
controller:
  scheme: hdrac
  variant: dddlsm
  task: pose
  damping: rho2
  period: 0.003
  kp: 64
  kd: 16
  delta: 0.02
  orientation_error: sin
plant:
  physics_step: 0.00025
  enforce_torque_limits: false
initial:
  position: [-0.1, 0.2, 0.94]
  orientation: [1, 0, 0, 0]
  arm: right
  elbow: up
target:
  position: [-0.0203, 0.1501, 1.0049]
  orientation: [1, 0, 0, 0]
  use_orientation: true
disturbance:
  enabled: true
  time: 2.0
  joint: 4
  delta_velocity: 0.5
