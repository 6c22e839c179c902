# Ours (harder): the robot drives north into a short corridor of static discs when an
# obstacle comes down the corridor head-on. It cannot pass or turn inside the corridor, so it
# has to back out; the obstacle leaves the corridor at the bottom and veers east, then the
# robot drives through to the goal.
name: forced_reverse
description: >
  Head-on obstacle in a corridor (walls of static discs at x = 1.5 ± 0.65 m, y = 1.4–2.8 m):
  the robot, already moving north at 0.3 m/s, must reverse out of the corridor to let an
  obstacle (0.40 m/s, spline path) pass, then drive on to [1.5, 4, 90°].
start: {x: 1.5, y: 1.6, theta_deg: 90.0}
goal: {x: 1.5, y: 4.0, theta_deg: 90.0}
robot_radius: 0.3
workspace: {x_min: -0.5, x_max: 3.5, y_min: -0.5, y_max: 4.5}
time_limit_s: 60.0
plant: {initial_velocity: [0.3, 0.0]}   # v (m/s), ω (rad/s): already moving into the corridor
obstacles:
  - id: 1   # head-on down the corridor, out at the bottom, then east and out of the workspace
    radius: 0.2
    motion:
      type: spline
      waypoints: [[1.5, 4.8], [1.5, 3.0], [1.5, 1.6], [1.8, 0.9], [2.8, 0.5], [4.6, 0.4]]
      speed: 0.40
  # corridor walls: discs overlap, so nothing passes between them
  - {id: 11, radius: 0.2, motion: {type: static, position: [0.85, 1.40]}}
  - {id: 12, radius: 0.2, motion: {type: static, position: [0.85, 1.75]}}
  - {id: 13, radius: 0.2, motion: {type: static, position: [0.85, 2.10]}}
  - {id: 14, radius: 0.2, motion: {type: static, position: [0.85, 2.45]}}
  - {id: 15, radius: 0.2, motion: {type: static, position: [0.85, 2.80]}}
  - {id: 21, radius: 0.2, motion: {type: static, position: [2.15, 1.40]}}
  - {id: 22, radius: 0.2, motion: {type: static, position: [2.15, 1.75]}}
  - {id: 23, radius: 0.2, motion: {type: static, position: [2.15, 2.10]}}
  - {id: 24, radius: 0.2, motion: {type: static, position: [2.15, 2.45]}}
  - {id: 25, radius: 0.2, motion: {type: static, position: [2.15, 2.80]}}
disturbance: {profile: pwl}
planner: {horizon: 19}
