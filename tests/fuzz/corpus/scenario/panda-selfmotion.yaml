# The Panda (robot/panda.urdf, 7 joints) moving its tool 12.5 cm to a reachable pose while its joints start
# with 0.5 rad/s along the null space of the tool Jacobian: a self-motion that moves no tool point. HDRAC
# treats the null space as degenerated (paper section 4.2: the redundant joint velocities are removed
# without affecting the end-effector); DARAC leaves it alone and the arm keeps turning in its null space.
name: panda-selfmotion
description: Panda, reachable target, start velocity in the null space; HDRAC removes it, DARAC keeps it
duration: 4.0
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
  null_speed: 0.5
target:
  position: [0.55, 0.1, 0.45]
  orientation: [0.000365, -0.998724, 0.007292, -0.049978]  # the start's tool orientation
  use_orientation: true
