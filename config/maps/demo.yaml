# Demo map for the global_planner node (ROS map_server format): 200 x 100 cells at 0.2 m,
# covering x in [-4, 36] m, y in [-10, 10] m of the map frame. Four buildings, walls around.
image: demo.pgm
resolution: 0.2
origin: [-4.0, -10.0, 0.0]
negate: 0
occupied_thresh: 0.65
free_thresh: 0.196
