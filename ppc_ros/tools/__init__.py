"""Command-line tools: the graph script, the in-process simulation, gain tuning."""
