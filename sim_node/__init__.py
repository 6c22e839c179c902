"""Simulation nodes (ROS executables): the plant and the obstacle publisher.

Their models are ROS-free and live in the core: ``ppc_ros.plant`` and ``ppc_ros.obstacles``.
"""
