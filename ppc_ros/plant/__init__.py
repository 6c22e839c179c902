"""The simulated vehicle (no ROS): skid-slip and velocity-base plants, slip profiles, deadman.

The models the plant node (``sim_node.plant_node``) and the in-process loop (``ppc_ros.sim``)
step; the node is a thin adapter around them.
"""
