"""Live view: the run as Foxglove messages (``scene``) on a Foxglove WebSocket server (``view``)."""
