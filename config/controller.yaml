# Defaults of the `controller` node (ppc_ros.nodes.controller_node); README has the table.
# Two owners: the node keys (first block) are the node's; the control-law keys (second
# block) are ControllerSettings fields, rewritten by `ppc-tune`.
controller:
  ros__parameters:
    # --- node ----------------------------------------------------------------------------
    # realtime: compute on each /odom + /joint_states pair (same stamp);
    # lockstep: on planning ticks also wait for the /reference_trajectory stamped t_k.
    mode: realtime
    planner_period: 0.1           # s; planning ticks are stamps that are multiples of it
    reference_timeout: 0.3        # s (sim): older plan is stale -> the contingency below
    follow_stale_plan: true       # stale plan followed to its last stage, then a stop from there
    odom_timeout: 0.1             # s (sim): older state -> zero torque
    reference_wait_timeout: 2.0   # s (wall): lockstep bound of the wait for the plan
    brake_accel_v: 3.0            # m/s^2, deceleration of the stop reference
    brake_accel_omega: 0.7853981633974483  # rad/s^2
    diagnostics_period: 0.1       # s (sim) between /diagnostics (and on watchdog changes)
    base_frame: base_link
    # publish /cmd_vel, /disturbance_estimate (viewers/bags only) on every n-th step
    cmd_vel_divider: 1
    disturbance_estimate_divider: 1
    # odom_joint_states: pose from /odom, wheel rates from /joint_states; plant_state: both
    # from the one /plant_state message (what ppc-graph runs)
    state_input: odom_joint_states
    hold: false                   # true: take inputs, compute nothing until set false
    # --- control law (ControllerSettings): k_x, k_y, k_theta written by ppc-tune ------------
    # ppc-tune: seed 0, references straight,circle,figure_eight,reversing, paper disturbance, ISE 0.4301 -> 0.3636
    k_x: 8.41505448491715
    k_y: 51.21288843681318
    k_theta: 5.15795556175337
    k_theta_rest: 5.0             # 1/s, heading gain at v_r = 0 (ControllerSettings default 1.0;
                                  # see docs/controller.md §2, rest gain)
    k_v: 10.0
    k_omega: 10.0
    eso_bandwidth: 40.0
    use_eso: true
    control_period: 0.01
    tau_max: 10.0
    nominal_mass_scale: 1.0
    nominal_inertia_scale: 1.0
    # lateral-skid compensation (docs/controller.md §2b); skid_observer_bandwidth 0 = off.
    # On: the planner plans from its last plan (planner reanchor_*), so the crab offset is
    # not demanded anew after every re-plan (when it re-planned from the measured heading,
    # all 5 shipped scenarios collided with it on). Off, the skid turns the heading 0.05-0.1
    # rad away from the parked reference and paper_nonlinear never parks.
    skid_observer_bandwidth: 5.0  # rad/s, mu estimate from the pose
    skid_lever_gain: 5.0          # s, along-track lever at v_r ~ 0 while turning
    skid_crab_speed: 0.1          # m/s, regularisation of the crab angle at v_r -> 0
    skid_lever_leak: 1.0          # 1/s, lever decay where it is not needed
    skid_lever_cross_gain: 0.5    # 1/s, cross-track feedback through the lever
    # torque ripple at the 10 Hz replanning rate (docs/controller.md §5b): low-pass the
    # plan's stepwise acceleration in the feed-forward; slower command observer
    feedforward_time_constant: 0.1    # s (0 = unfiltered, the paper's law)
    command_observer_bandwidth: 10.0  # rad/s (0 = eso_bandwidth)
