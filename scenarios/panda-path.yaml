# A path of the Panda (robot/panda.urdf, 7 joints), tool orientation held: from the start's tool point
# (0.484, 0, 0.413) by waypoints to a reachable point, out to one beyond reach (1.2 m from the base, as in
# panda-unreachable.yaml), and back to the start, resting 2 s on each. The tool Jacobian is 6 x 7: its
# null space, which no task holds, is damped by HDRAC (rho_r = 1/dt there).
name: panda-path
description: Panda, tool orientation held, waypoints from a reachable pose out beyond reach and back
duration: 16.0
robot:
  urdf: robot/panda.urdf
  tool_link: tool
controller:
  scheme: hdrac
  variant: svd
  task: pose
  damping: rho2
  period: 0.003
  kp: 64
  kd: 16
  delta: 0.02
plant:
  physics_step: 0.00025
initial:
  joints: [0, -0.3, 0, -2.2, 0, 2.0, 0.8]
target:
  orientation: [0.000365, -0.998724, 0.007292, -0.049978]  # the start's tool orientation
  use_orientation: true
trajectory:
  kind: waypoints
  points:
    - [0.55, 0.1, 0.45]     # reachable
    - [1.2, 0.0, 0.4]       # beyond reach
    - [0.55, 0.1, 0.45]     # reachable again
    - [0.484047, 0.0, 0.412630]  # the start, to 1 um
  max_velocity: 0.5
  max_acceleration: 2.0
  max_jerk: 20.0
  dwell: 2.0
