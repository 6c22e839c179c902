# Defaults of the `obstacles` node (sim_node.obstacle_node); README has the full table.
# `python -m sim_node.obstacle_node --help` lists every parameter.
obstacles:
  ros__parameters:
    scenario: paper_linear    # shipped name (config/scenarios/<name>.yaml) or a YAML path (read-only)
    rate: 20.0                # Hz of sim time (period 1/rate rounded to whole ns; read-only).
                              # The lockstep planner waits for the multiple of its
                              # obstacle_period (0.1 s): keep 1/rate a divisor of it.
    frame_id: odom            # world frame of the obstacle states (read-only)
    clock_qos: reliable       # /clock subscription: reliable (lockstep) or best_effort (read-only)
    publish_markers: true     # also publish /obstacle_markers (MarkerArray)
    marker_horizon: 1.0       # s: velocity arrow length = speed * marker_horizon
    wait_for_subscribers: 0   # hold the first sim-time cloud until this many readers matched
                              # (ppc-graph sets it; read-only)
    subscriber_wait_timeout: 10.0  # s of wall time: longest such hold (read-only)
