"""Simulation nodes: the skid-slip plant and the obstacle publisher (no ROS in the models)."""
