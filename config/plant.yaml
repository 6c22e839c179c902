# Defaults of the `plant` node (sim_node.plant_node); README has the table, `plant --help`
# prints every parameter with its unit and range. Read-only (structural) parameters can be
# set at start-up only.
plant:
  ros__parameters:
    # realtime: a wall-clock timer steps every control_period / rate seconds;
    # lockstep: step k runs only once the /wheel_torque stamped t_k has arrived.
    mode: realtime
    # torque: the skid-slip plant on /wheel_torque; velocity: a unicycle with slip that
    # tracks the Twist on cmd_vel_topic within velocity_base.* (docs/model.md)
    base: torque
    cmd_vel_topic: cmd_vel
    rate: 1.0                     # sim s per wall s (realtime mode); 5.0 = five times faster
    control_period: 0.01          # s, Ts; step k is at t_k = k * Ts
    substeps: 4                   # RK4 sub-steps per step (halving them moves 30 s < 1e-9 m)
    command_timeout: 0.1          # s (sim): no valid command stamped within this -> deadman
    deadman: brake                # brake: wheel speeds to rest within tau_max; coast: zero torque
    deadman_brake_time: 0.02      # s, time constant of the brake below the torque limit
    lockstep_timeout: 1.0         # s (wall): then step with the deadman policy and warn
    startup_republish_period: 0.25  # s (wall): lockstep, re-publish t_0 until a command
    wait_for_command: false       # realtime: hold t_0 (re-published) until the first command
    initial_x: 0.0                # m
    initial_y: 0.0                # m
    initial_theta: 0.0            # rad
    initial_v: 0.0                # m/s, wheel-derived (encoder) speed
    initial_omega: 0.0            # rad/s, wheel-derived yaw rate
    tau_max: 10.0                 # N*m per wheel
    vehicle:                      # true plant parameters (paper §IV); docs/model.md
      b: 0.76                     # m, half track width
      r: 0.29                     # m, wheel radius
      d: 0.59                     # m, centre of mass ahead of the axle
      m: 49.0                     # kg, body without wheels
      m_w: 1.9                    # kg, one wheel
      J_c: 14.0                   # kg*m^2, body yaw inertia about its centre of mass
      J: 0.008                    # kg*m^2, wheel spin inertia
      J_m: 0.0034                 # kg*m^2, wheel inertia about the vertical axis
    velocity_base:                # base: velocity only
      accel_v_max: 1.3014756040641944      # m/s^2, 2 tau_max / (r m_e): the torque-limited value
      accel_omega_max: 1.5707581404349986  # rad/s^2, 2 b tau_max / (r I_e)
      v_max: 1.0                  # m/s, command limit (above the planner's 0.45)
      omega_max: 1.5707963267948966  # rad/s, command limit (pi/2)
      bandwidth: 10.0             # 1/s, rate of the base's velocity loop
    disturbance:
      profile: paper              # paper | pwl | constant | none
      # motion: slip/skid zero at rest, the full profile at body speed >= reference_speed,
      # lateral skid signed with the direction of travel (docs/model.md, M5);
      # constant: the profile at any speed (the paper's literal model)
      scaling: motion             # motion | constant
      reference_speed: 0.45       # m/s, v_ref of the motion scaling (> 0)
      paper:                      # [eta1, eta2, mu] = a*[sin(w t), 1, 1]; tau_d = c*[cos(q t), sin(q t)]
        slip_amplitude: 0.03      # a (m/s, rad/s)
        slip_frequency: 0.2       # w (rad/s)
        torque_amplitude: 0.02    # c (N*m)
        torque_frequency: 0.4     # q (rad/s)
      pwl:                        # low-frequency piecewise-linear slip/skid; tau_d as paper
        times: [0.0, 10.0, 20.0, 30.0, 40.0]   # s, knots
        eta1: [0.0, 0.03, 0.0, -0.03, 0.0]     # m/s
        eta2: [0.03, 0.0, -0.03, 0.0, 0.03]    # rad/s
        mu: [0.0, 0.03, 0.03, 0.0, 0.0]        # m/s
        period: 40.0              # s; 0 = hold the last value after times[-1]
        torque_amplitude: 0.02    # N*m
        torque_frequency: 0.4     # rad/s
      constant:
        eta1: 0.0                 # m/s
        eta2: 0.0                 # rad/s
        mu: 0.0                   # m/s
        tau_d_r: 0.0              # N*m
        tau_d_l: 0.0              # N*m
    odom_frame: odom
    base_frame: base_link
    # publish a topic every n steps (the controller needs /odom and /joint_states every
    # step in lockstep, so those two must stay 1 there)
    clock_divider: 1
    odom_divider: 1
    joint_states_divider: 1
    disturbance_divider: 1
    diagnostics_period: 1.0       # s (sim); 0 = every step
