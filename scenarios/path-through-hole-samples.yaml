# path-through-hole.yaml's minimum-jerk line given as samples: t, x, x', x'' every 0.1 s in
# path-through-hole-samples.csv, interpolated between rows by the quintic Hermite polynomial, which
# reproduces the line's quintic time law; the run tracks like path-through-hole.yaml's.
name: path-through-hole-samples
description: path-through-hole's line as samples every 0.1 s, interpolated by quintic Hermite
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
  kind: samples
  file: path-through-hole-samples.csv
