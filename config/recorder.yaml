# Defaults of the `recorder` node (ppc_ros.nodes.recorder_node); README has the table.
recorder:
  ros__parameters:
    # Bag directory to create; empty = bags/<scenario or "run">_<UTC time>.
    output: ''
    # SPEC §5 topics (types known up front, so nothing after start-up is missed).
    topics:
      - /clock
      - /odom
      - /joint_states
      - /plant_state
      - /goal_pose
      - /obstacles
      - /obstacle_markers
      - /reference_trajectory
      - /controller/reference
      - /plan
      - /cmd_vel
      - /wheel_torque
      - /disturbance
      - /disturbance_estimate
      - /map
      - /global_plan
      - /diagnostics
    record_all: false
    queue_depth: 1000
    discovery_period: 0.2      # s, steady clock
    flush_period: 0.5          # s; a SIGKILL loses at most about this much
    compression: true          # zstd MCAP chunks
    # Stored in metadata.yaml custom_data for the bag metrics (ppc-bag info).
    scenario: ''
    robot_radius: 0.3          # m
    goal_position_tolerance: 0.05  # m
    goal_heading_tolerance: 0.05   # rad
    # the run's planner acceleration limits, stored as ppc_ros.planner.* for ppc-bag plot
    planner_a_v_max: 0.0       # m/s^2; 0 = not stored
    planner_a_omega_max: 0.0   # rad/s^2; 0 = not stored
    # '/topic:n,...' publish dividers of the run, stored as custom_data ppc_ros.publish_dividers
    publish_dividers: ''
