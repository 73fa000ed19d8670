# The UR5 (robot/ur5.urdf) reaching for a tool point beyond its reach, tool orientation held: the arm
# stretches toward the workspace boundary, where the tool Jacobian is singular. HDRAC comes to rest at the
# boundary; DARAC keeps crossing it.
name: ur5-unreachable
description: UR5, target beyond reach; HDRAC rests at the boundary, DARAC oscillates across it
duration: 5.0
robot:
  urdf: robot/ur5.urdf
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
  joints: [0, -1.2, 1.5, -1.9, -1.57, 0]
target:
  position: [1.1, -0.4, 0.3]  # 1.2 m from the shoulder: beyond reach in any orientation
  orientation: [0.010606, -0.707035, 0.707027, -0.010043]  # the start's tool orientation
  use_orientation: true
