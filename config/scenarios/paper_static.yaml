# Paper §IV (static obstacles, N = 14): a slalom of four static discs near the diagonal.
name: paper_static
description: >
  Static-obstacle case: reach [3, 4, 0] from the origin past four static discs (radius 0.2 m)
  placed on alternating sides of the straight line, under the paper's sinusoidal slip and
  torque disturbance.
start: {x: 0.0, y: 0.0, theta_deg: 0.0}
goal: {x: 3.0, y: 4.0, theta_deg: 0.0}
robot_radius: 0.3
workspace: {x_min: -0.5, x_max: 3.5, y_min: -0.5, y_max: 4.5}
time_limit_s: 60.0
obstacles:
  - {id: 1, radius: 0.2, motion: {type: static, position: [1.3, 1.55]}}   # 0.11 m right of the line
  - {id: 2, radius: 0.2, motion: {type: static, position: [2.0, 3.0]}}    # 0.20 m left of it
  - {id: 3, radius: 0.2, motion: {type: static, position: [2.5, 1.8]}}
  - {id: 4, radius: 0.2, motion: {type: static, position: [0.6, 2.4]}}
disturbance: {profile: paper}   # [η1, η2, μ] = 0.03·[sin 0.2t, 1, 1], τd = 0.02·[cos 0.4t, sin 0.4t]
planner: {horizon: 14}          # paper: N = 14 for static obstacles
