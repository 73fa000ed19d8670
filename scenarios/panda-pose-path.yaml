# A path of the Panda (robot/panda.urdf, 7 joints) that turns the tool while it moves: from the start's tool
# pose (0.484, 0, 0.413), tool z down, to a point with the tool turned 60 degrees about the vertical, to one
# with it turned back 30 degrees and tilted 30 degrees (a 94 degree turn), and back to the start's pose,
# resting 1 s on each. Each segment's translation and rotation are timed together by Ruckig (the angle
# along the geodesic from one orientation to the next), within the rotational limits below; the law tracks
# R_d(t), omega_d, omega_d' (docs/control-laws.md, "Trajectories").
name: panda-pose-path
description: Panda, pose task, waypoints that turn the tool by 60 and 94 degrees while moving, and back
duration: 10.0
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
  points:   # [x, y, z, qw, qx, qy, qz]
    - [0.55, 0.1, 0.45, 0.025305090, -0.868566036, -0.493046762, -0.043099702]    # 60 deg about z
    - [0.45, -0.1, 0.5, 0.080878743, 0.942517782, -0.253227794, -0.202471095]     # -30 about z, 30 about y
    - [0.484047, 0.0, 0.412630, 0.000365, -0.998724, 0.007292, -0.049978]         # the start's pose
  max_velocity: 0.5
  max_acceleration: 2.0
  max_jerk: 20.0
  max_angular_velocity: 1.0
  max_angular_acceleration: 4.0
  max_angular_jerk: 40.0
  dwell: 1.0
