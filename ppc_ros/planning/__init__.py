"""NMPC planner: the optimal control problem, PANOC and its numba kernels."""
