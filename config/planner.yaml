# Defaults of the `planner` node (ppc_ros.nodes.planner_node); README has the full table.
# Every key is a declared parameter; `python -m ppc_ros.nodes.planner_node --help` lists all.
planner:
  ros__parameters:
    # --- node ----------------------------------------------------------------------------
    # realtime: plan on a timer at `rate` (node clock, sim time with use_sim_time);
    # lockstep: plan on each /odom stamped at a planning tick (t_k a multiple of 1/rate).
    mode: realtime
    rate: 10.0                    # Hz; planner period 1/rate (read-only)
    control_period: 0.01          # s, plant step Ts; lockstep needs 1/rate = plan_every * Ts
    odom_timeout: 0.2             # s (sim): older odometry -> braking trajectory
    max_violation: 0.05           # m: a published plan violating constraints by more -> warning
    reanchor_distance: 0.1        # m: plan from the last plan at the tick while odom is this close
    reanchor_heading: 0.3         # rad: ... and this close in heading; else plan from odometry
    solver_reset_after: 5         # consecutive unconverged plans -> next plan starts cold
    obstacle_history: 16          # /obstacles messages kept to pick the latest stamped <= t_k
    obstacle_period: 0.1          # s (sim): lockstep waits for the /obstacles of the tick
    obstacle_wait_timeout: 2.0    # s (wall): bound of that wait
    odom_poll_period: 0.0005      # s (wall): lockstep, how often the tick's /odom is looked for
    frame_id: odom
    publish_path: true
    # --- NMPC (PlannerSettings) — the paper's values (SPEC §3) -----------------------------
    # Solver internals (tolerance, max_iterations, time_budget_s, direction, lbfgs_memory,
    # terminal weights, penalty/ALM settings) keep the PlannerSettings defaults unless set
    # here; `--help` lists every key with its default.
    horizon: 19                   # N stages (read-only: sizes the workspace)
    dt: 0.1                       # s, planner Euler step
    # q_theta 0.2, the paper's 0.02 x 10: the stage heading weight counts only near the goal
    # (heading_weight_radius fades it), where it makes the robot turn to the goal heading
    # before the lateral skid pushes it out of the tolerance. With 0.02 the Gauss-Newton
    # planner parked 12-24 cm beside the crossing_traffic goal in 27 of 32 sweep runs;
    # with 0.2, 278 of 280 ppc-sim sweep runs reach the goal (L-BFGS with 0.02: 272;
    # docs/planner.md).
    q_pose: [6.0, 11.0, 0.2]
    q_velocity: [0.02, 0.02]
    r_accel: [0.04, 0.04]
    v_max: 0.45                   # m/s
    omega_max: 0.7853981633974483 # rad/s (45 deg/s)
    # m/s^2; the paper's box is 3.0, but the plant's torque limit allows at most
    # 2*tau_max/(r*m_e) = 1.3 m/s^2 straight-line braking: plans at 3.0 are followed late
    # and were the largest cause of collisions in ppc-sim (docs/planner.md)
    a_v_max: 1.0
    a_omega_max: 0.7853981633974483  # rad/s^2 (45 deg/s^2)
    robot_radius: 0.3             # m
    # m and s; the PlannerSettings defaults are 0.03 and 0.15. With them 2 of the 5 shipped
    # scenarios grazed an obstacle in ppc-sim (-0.4, -0.6 mm) once the closing margin became
    # smooth, and forced_reverse still did (-0.0 mm) at 0.05 / 0.3; 0.05 / 0.5 keep every
    # scenario >= 3.8 cm clear (docs/planner.md). Planning from the last plan (reanchor_*
    # above), bench/scenario_sweep.py (5 scenarios x 8 starts): 1.0 s -> 40/40 reach the
    # goal, no collision (39/40 before the ALM fixes of da7d855); with that older planner
    # 0.8 / 0.9 / 1.1 / 1.2 s -> 37 / 37 / 37 / 30 with 2 / 2 / 2 / 5 grazing collisions
    # (docs/planner.md, parking: the closed loop is that sensitive).
    clearance_margin: 0.05
    clearance_closing_time: 1.0
    # m; a plan stalled far from the goal in front of static obstacles (a gap narrower than
    # the robot) aims at the point this far along a grid route around them: 3 of the 4
    # ppc-stress timeouts (seeds 17, 31, 50) reach their goal (docs/planner.md, detour)
    detour_lookahead: 1.0
    prediction_spread: 1.0
    # workspace: [x_min, x_max, y_min, y_max]   # m; unset = no workspace constraint
