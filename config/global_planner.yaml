# Defaults of the `global_planner` node (ppc_ros.nodes.global_planner_node); docs/global_planner.md
# and `python -m ppc_ros.nodes.global_planner_node --help` list every parameter.
global_planner:
  ros__parameters:
    map: demo                 # shipped name (config/maps/<name>.yaml) or a map_server YAML path
    destinations: [34.0, 8.0, 34.0, -8.0, 22.0, 8.0]   # m, frame_id: x1, y1, x2, y2, ...
    robot_radius: 0.3         # m: inflation = robot_radius + cost_layer.margin (read-only)
    cost_layer:
      margin: 0.5             # m
      wall_weight: 9.0        # cost = 1 + wall_weight * exp(-d / wall_decay); 0: binary grid
      wall_decay: 5.0         # m
    route:
      lookahead: 4.0          # m: the last stretch (no destination switch) starts this far from the end
      corridor: 2.5           # m: farther from the path -> re-plan
      switch_margin: 1.0      # m*cost: hysteresis of the cheaper-destination switch
      heading_window: 1.5     # m
      block_range: 15.0       # m: static obstacles this far ahead on the path are drawn round (0: off)
      block_clearance: 1.0    # m
      block_speed: 0.05       # m/s: obstacles at most this fast count as static
    route_period: 0.0         # s (sim): step the route on /odom stamps that are multiples of this
    frame_id: map             # frame of map, destinations and /global_plan (read-only)
    odom_frame_id: odom       # /odom header.frame_id, taken to coincide with frame_id (read-only)
