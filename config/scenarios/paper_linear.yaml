# Paper §IV-A.1 (Fig. 3–4): four obstacles on straight lines cross the diagonal start → goal.
# Three come from the paper; the fourth (id 4) is ours: it crosses left to right at y = 2.5.
name: paper_linear
description: >
  Khan & Guivant 2022, Fig. 3: reach [3, 4, 0] from the origin while four moving obstacles
  (radius 0.2 m) on straight lines cross the path; the robot slows down, reverses and turns.
start: {x: 0.0, y: 0.0, theta_deg: 0.0}
goal: {x: 3.0, y: 4.0, theta_deg: 0.0}
robot_radius: 0.3
workspace: {x_min: -0.5, x_max: 3.5, y_min: -0.5, y_max: 4.5}   # 4 m × 5 m
time_limit_s: 60.0
obstacles:
  - id: 1   # Fig. 3a: the robot slows down and turns left
    radius: 0.2
    motion: {type: linear, start: [3.5, 1.5], heading_deg: 180.0, speed: 0.40}
  - id: 2   # Fig. 3b: the robot reverses, then goes on
    radius: 0.2
    motion: {type: linear, start: [4.0, 0.0], heading_deg: 135.0, speed: 0.35}
  - id: 3   # Fig. 3c: the robot changes direction
    radius: 0.2
    motion: {type: linear, start: [3.0, 4.0], heading_deg: 255.0, speed: 0.10}
  - id: 4   # ours: crosses the diagonal near (1.9, 2.5) at t ≈ 12 s
    radius: 0.2
    motion: {type: linear, start: [-0.5, 2.5], heading_deg: 0.0, speed: 0.20}
disturbance: {profile: pwl}     # paper: low-frequency piecewise-linear slip for dynamic cases
planner: {horizon: 19}          # paper: N = 19 with dynamic obstacles
