# The Panda (robot/panda.urdf, 7 joints) reaching for a tool point beyond its reach, tool orientation
# held. The tool Jacobian is 6 x 7: its null space is a degenerated direction at every configuration, which
# HDRAC damps (rho_r = 1/dt there) along with the boundary singularity; DARAC damps neither velocity.
name: panda-unreachable
description: Panda, target beyond reach; HDRAC rests at the boundary, DARAC oscillates across it
duration: 5.0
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
  position: [1.2, 0, 0.4]    # 1.2 m from the shoulder: beyond reach in any orientation
  orientation: [0.000365, -0.998724, 0.007292, -0.049978]  # the start's tool orientation
  use_orientation: true
