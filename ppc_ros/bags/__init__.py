"""Bag reading, writing and analysis (rosbag2 layout, MCAP storage)."""
