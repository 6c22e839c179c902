"""``ppc-graph``: run a scenario on the whole DDS graph, record it, print the summary.

Starts plant, obstacles, planner, controller and recorder, each its own process
(``python -m <module> --ros-args --params-file <run>/params.yaml``) on a ROS_DOMAIN_ID no
other run on this host uses, with localhost-only discovery (SPEC §10). One module per job:
:mod:`.layout` (nodes, start order, endpoint counts), :mod:`.budget` (deliveries per step),
:mod:`.params` (every node's parameters), :mod:`.launch` (child command and environment),
:mod:`.probe` (our DDS node), :mod:`.wait` (start-up waits), :mod:`.watcher` (end of run),
:mod:`.summary` (summary from the bag), :mod:`.result` (GraphRun, GraphError), :mod:`.run`
(``run_graph``), :mod:`.cli` (``main``), :mod:`.log` (progress lines on stderr);
``python -m ppc_ros.tools.graph`` runs ``main``.

Details: docs/system.md, "Code notes".
"""
