# Ours (harder): drive north through three lanes of crossing traffic, two obstacles per lane,
# lanes alternating east/west-bound. Driving straight through at full speed collides; the
# robot has to wait for gaps.
name: crossing_traffic
description: >
  Cross three lanes of traffic (y = 1.2, 2.2, 3.2 m; 0.30–0.40 m/s, two obstacles per lane,
  alternating directions) from [1.5, 0, 90°] to [1.5, 4, 90°].
start: {x: 1.5, y: 0.0, theta_deg: 90.0}
goal: {x: 1.5, y: 4.0, theta_deg: 90.0}
robot_radius: 0.3
workspace: {x_min: -0.5, x_max: 3.5, y_min: -0.5, y_max: 4.5}
time_limit_s: 60.0
obstacles:
  # lane 1, y = 1.2, east-bound at 0.35 m/s
  - {id: 11, radius: 0.2, motion: {type: linear, start: [0.0, 1.2], heading_deg: 0.0, speed: 0.35}}
  - {id: 12, radius: 0.2, motion: {type: linear, start: [-2.0, 1.2], heading_deg: 0.0, speed: 0.35}}
  # lane 2, y = 2.2, west-bound at 0.40 m/s
  - {id: 21, radius: 0.2, motion: {type: linear, start: [3.6, 2.2], heading_deg: 180.0, speed: 0.40}}
  - {id: 22, radius: 0.2, motion: {type: linear, start: [5.8, 2.2], heading_deg: 180.0, speed: 0.40}}
  # lane 3, y = 3.2, east-bound at 0.30 m/s
  - {id: 31, radius: 0.2, motion: {type: linear, start: [0.3, 3.2], heading_deg: 0.0, speed: 0.30}}
  - {id: 32, radius: 0.2, motion: {type: linear, start: [-1.7, 3.2], heading_deg: 0.0, speed: 0.30}}
disturbance: {profile: pwl}
planner: {horizon: 19}
