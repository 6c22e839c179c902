"""``python -m ppc_ros.tools.graph``: the ``ppc-graph`` command (:func:`.cli.main`)."""

from ppc_ros.tools.graph.cli import main

if __name__ == '__main__':
    raise SystemExit(main())
