# Paper §IV-A.2 (Fig. 5): obstacles on nonlinear trajectories approach suddenly; the robot
# stops and reverses before going on. One model of each kind: circular arc, weave, spline.
name: paper_nonlinear
description: >
  Nonlinear-trajectory case: reach [3, 4, 0] from the origin while an obstacle on a circle
  sweeps onto the path at t ≈ 4 s, another weaves across it, and a third loops on a closed
  spline around the middle of the route.
start: {x: 0.0, y: 0.0, theta_deg: 0.0}
goal: {x: 3.0, y: 4.0, theta_deg: 0.0}
robot_radius: 0.3
workspace: {x_min: -0.5, x_max: 3.5, y_min: -0.5, y_max: 4.5}
time_limit_s: 60.0
obstacles:
  - id: 1   # circle of radius 1 m about (1.5, 2), reaches (0.9, 1.2) on the diagonal at t ≈ 4 s
    radius: 0.2
    motion: {type: arc, center: [1.5, 2.0], radius: 1.0, speed: 0.30, start_angle_deg: 164.0,
             direction: ccw}
  - id: 2   # weaves ±0.3 m about a line heading 200°, crossing the diagonal near (1.7, 2.2)
    radius: 0.2
    motion: {type: weave, start: [3.8, 3.0], heading_deg: 200.0, speed: 0.25, amplitude: 0.3,
             wavelength: 1.5}
  - id: 3   # closed loop (≈ 4.5 m) around the middle of the route at 0.2 m/s
    radius: 0.2
    motion:
      type: spline
      waypoints: [[1.8, 3.2], [2.8, 2.6], [2.2, 1.6], [1.2, 2.2]]
      speed: 0.20
      loop: true
disturbance: {profile: pwl}
planner: {horizon: 19}
