# A horizontal circle that leaves the workspace: centre (0.48, 0.28, 0.30), radius 0.34 m, about +z. Its
# far side passes 66 mm beyond the reach sphere (|x| = 0.878296 m) over a 94 degree arc. The wrist centre
# starts on the circle's point nearest the base; the phase rate ramps up over 0.5 s, one turn takes 4 s at
# full rate, the rate ramps down over 0.5 s, then the set-point rests for 1 s. RAC diverges at the sphere;
# HDRAC follows the sphere close to the projected set-point; DARAC leaps off it. Orientation ignored.
name: circle-beyond-reach
description: horizontal circle 66 mm beyond the reach sphere over a 94 degree arc
duration: 6.0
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
  position: [0.186315, 0.108684, 0.3]
  orientation: [1, 0, 0, 0]
  arm: right
  elbow: up
trajectory:
  kind: circle
  center: [0.48, 0.28, 0.30]
  radius: 0.34
  normal: [0, 0, 1]
  period: 4.0
  turns: 1
  ramp: 0.5
