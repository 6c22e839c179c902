# Defaults of the `global_planner` node (ppc_ros.nodes.global_planner_node); docs/global_planner.md
# and `python -m ppc_ros.nodes.global_planner_node --help` list every parameter.
global_planner:
  ros__parameters:
    map: demo                 # shipped name (config/maps/<name>.yaml) or a map_server YAML path
    destinations: [34.0, 8.0, 34.0, -8.0, 22.0, 8.0]   # m, frame_id: x1, y1, x2, y2, ...
    inflation_radius: 0.5     # m: cells this close to an obstacle are impassable
    replan_distance: 0.5      # m: replan after the robot moved this far (0: every /odom)
    frame_id: map             # frame of map, destinations and /global_plan (read-only)
    odom_frame_id: odom       # /odom header.frame_id, taken to coincide with frame_id (read-only)
