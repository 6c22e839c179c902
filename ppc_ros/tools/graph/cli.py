"""``ppc-graph``'s command line: parse the options, run the graph, print the summary.

Modes: ``--lockstep`` (default; deterministic, the plant waits for each step's command and,
on planning ticks, the trajectory; the run equals ``ppc-sim``) or ``--realtime [--rate R]``
(the plant steps on a wall-clock timer scaled by R; the controller's deadline misses are
reported). ``--base velocity``: a velocity base (unicycle with slip) driven by ``/cmd_vel``.
``--live [--port P]`` adds the live view (``ppc_ros.nodes.live_node``), a Foxglove WebSocket
server fed from the <= 20 Hz topics only, outside the loop.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import sys
from collections.abc import Sequence

from ppc_ros.errors import ConfigError
from ppc_ros.tools.graph.budget import DeliveryBudget
from ppc_ros.tools.graph.launch import EXECUTORS
from ppc_ros.tools.graph.log import log
from ppc_ros.tools.graph.result import GraphError, GraphInterruptedError, GraphRun
from ppc_ros.tools.graph.run import run_graph
from ppc_ros.tools.options import option_help, option_type
from ppc_ros.tools.sim_cli import (
    add_common_arguments,
    overrides_from_args,
    print_summary,
    summary_exit_code,
)
from ppc_ros.tools.supervise import SupervisionPolicy

__all__ = ['main']

EXIT_TIMEOUT = 3  # the graph did not come up, stalled or a node died


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``ppc-graph``; returns the exit code."""
    parser = argparse.ArgumentParser(
        prog='ppc-graph',
        description='Run a scenario on the whole DDS graph (plant, obstacles, planner, '
        'controller, recorder; each its own process on an isolated localhost-only domain), '
        'record it to bags/<scenario>_<time>/ and print the summary computed from the bag. '
        'Exit code 0 only if the goal was reached without collision.',
    )
    add_common_arguments(parser)
    group = parser.add_mutually_exclusive_group()
    group.add_argument('--lockstep', dest='mode', action='store_const', const='lockstep',
                       help='deterministic: the plant waits for every command (default)')
    group.add_argument('--realtime', dest='mode', action='store_const', const='realtime',
                       help='wall-clock pacing at --rate times real time')
    parser.set_defaults(mode='lockstep')
    parser.add_argument('--rate', type=float, default=1.0,
                        help='real-time factor of --realtime (default 1.0)')
    parser.add_argument('--bag-dir', default='bags', help='where run bags go (default bags/)')
    parser.add_argument('--domain-id', type=int, default=None,
                        help='use this ROS_DOMAIN_ID instead of a free one')
    parser.add_argument('--executor', choices=EXECUTORS, default='events',
                        help="executor every node spins: the nodes' EventsExecutor (default) "
                        'or SingleThreadedExecutor (for comparison)')
    parser.add_argument('--viewer-divider', type=int, default=DeliveryBudget.viewer_divider,
                        help=option_help(DeliveryBudget, 'viewer_divider') + '; /odom, '
                        '/joint_states and /wheel_torque always go out every step')
    parser.add_argument('--startup-timeout', type=float, default=90.0,
                        help='seconds to wait for the graph to come up (default 90)')
    parser.add_argument('--respawn', action=argparse.BooleanOptionalAction, default=None,
                        help=option_help(SupervisionPolicy, 'respawn', 'on with --realtime, off '
                                         'with --lockstep'))
    parser.add_argument('--max-respawns', type=option_type(SupervisionPolicy, 'max_respawns'),
                        default=SupervisionPolicy.max_respawns,
                        help=option_help(SupervisionPolicy, 'max_respawns'))
    parser.add_argument('--heartbeat-timeout', type=option_type(SupervisionPolicy,
                                                                'stall_timeout_s'),
                        default=None, help=option_help(SupervisionPolicy, 'stall_timeout_s',
                                                       'real time max(1, 1/rate), lockstep 0'))
    parser.add_argument('--live', action='store_true',
                        help='serve the run to Foxglove over WebSocket (ws://127.0.0.1:PORT; '
                        'layout config/foxglove/ppc.json); needs the live extra')
    parser.add_argument('--port', type=int, default=8765,
                        help='TCP port of --live (default 8765)')
    parser.add_argument('--external-lifecycle', action='store_true',
                        help='start the managed nodes (obstacles, global_planner, planner, '
                        'controller, plant) unconfigured and wait, up to --startup-timeout, '
                        'for another lifecycle manager (e.g. Nav2 lifecycle_manager) to '
                        'activate them; the plant starts once the others are active. Default: '
                        'ppc-graph configures and activates them itself')
    args = parser.parse_args(list(sys.argv[1:] if argv is None else argv))
    if not (args.rate > 0.0):
        parser.error(f'--rate must be > 0, got {args.rate}')
    if not 0 < args.port <= 65535:
        parser.error(f'--port must be in [1, 65535], got {args.port}')
    # Fast DDS writes its own log lines to file descriptor 1; keep stdout for the summary
    # (so ``--json`` output parses) by pointing fd 1 at stderr while DDS runs.
    sys.stdout.flush()
    summary_out = os.fdopen(os.dup(1), 'w')
    os.dup2(2, 1)
    try:
        return _main(args, summary_out)
    finally:
        summary_out.close()


def _main(args: argparse.Namespace, summary_out) -> int:
    try:
        summary, info = run_graph(
            args.scenario, overrides_from_args(args), mode=args.mode, rate=args.rate,
            bag_root=args.bag_dir, domain_id=args.domain_id,
            startup_timeout_s=args.startup_timeout, executor=args.executor,
            budget=DeliveryBudget(viewer_divider=args.viewer_divider),
            respawn=args.respawn, max_respawns=args.max_respawns,
            heartbeat_timeout_s=args.heartbeat_timeout,
            live_port=args.port if args.live else None,
            external_lifecycle=args.external_lifecycle,
        )
    except ConfigError as exc:
        print(f'ppc-graph: error: {exc}', file=sys.stderr)
        return 2
    except GraphError as exc:
        interrupted = isinstance(exc, GraphInterruptedError)
        print(f'ppc-graph: {"" if interrupted else "error: "}{exc}', file=sys.stderr)
        if exc.info is not None:
            _report(exc.summary, exc.info, args.json, summary_out)
        return exc.exit_code if interrupted else EXIT_TIMEOUT
    except KeyboardInterrupt:
        print('ppc-graph: interrupted; every node stopped', file=sys.stderr)
        return 130
    _report(summary, info, args.json, summary_out)
    return summary_exit_code(summary)


def _report(summary: dict | None, info: GraphRun, as_json: bool, out) -> None:
    """Print the summary (when there is one) and the bag path."""
    with contextlib.redirect_stdout(out):
        if summary is not None:
            print_summary(summary, as_json)
        if not as_json:
            bag = info.bag if info.bag.exists() else None
            print(f'\nbag: {bag or "none (nothing was recorded)"}')
            if bag is not None:
                print(f'figures: ppc-bag plot {bag} (PNG files go to {bag / "plots"})')
    if info.leftover_shm:
        log(f'shared-memory files still in use by others: {", ".join(info.leftover_shm)}')


if __name__ == '__main__':
    raise SystemExit(main())
