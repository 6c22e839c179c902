"""``ppc-bag``: inspect, replay, plot, export and repair rosbag2/MCAP recordings.

Subcommands: ``info``, ``play``, ``plot``, ``export``, ``reindex``. Bad input (not a bag,
truncated or corrupt storage, empty bag) prints one line ``ppc-bag: error: <file>: <problem>``
to stderr and exits 1; unknown message types are skipped with a one-line warning.
"""

from __future__ import annotations

import argparse
import sys
import warnings
from collections.abc import Sequence

from ppc_ros.bags.play_options import PlayOptions
from ppc_ros.errors import BagError, ConfigError
from ppc_ros.tools.options import option_help

EXIT_ERROR = 1


def _parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog='ppc-bag', description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest='command', required=True, metavar='COMMAND')

    p = sub.add_parser('info', help='metadata like `ros2 bag info`, plus the run metrics')
    p.add_argument('bag', help='bag directory or .mcap file')
    p.add_argument('--json', action='store_true', help='print JSON')
    p.add_argument('--no-metrics', action='store_true', help='skip the SPEC §6 metrics')

    def play_help(name: str, default: str = '%(default)s') -> str:
        return option_help(PlayOptions, name, default)

    p = sub.add_parser('play', help='publish the bag back onto DDS with its original timing')
    p.add_argument('bag')
    p.add_argument('--rate', type=float, default=PlayOptions.rate, help=play_help('rate'))
    p.add_argument('--loop', action='store_true', help=play_help('loop'))
    p.add_argument('--topics', nargs='+', metavar='TOPIC', help='only these topics')
    p.add_argument('--start-offset', type=float, default=PlayOptions.start_offset_s,
                   metavar='S', help=play_help('start_offset_s'))
    p.add_argument('--clock', type=float, nargs='?', const=100.0, default=PlayOptions.clock_hz,
                   metavar='HZ', help=play_help('clock_hz') + '; --clock alone: 100 Hz')
    p.add_argument('--wait-subscribers', type=float, default=PlayOptions.wait_subscribers_s,
                   metavar='S', help=play_help('wait_subscribers_s'))
    p.add_argument('--live', action='store_true', help=play_help('live'))
    p.add_argument('--port', type=int, default=PlayOptions.live_port,
                   help=play_help('live_port'))

    p = sub.add_parser('plot', help='paper-style figures as PNG')
    p.add_argument('bag')
    p.add_argument('-o', '--out', default=None,
                   help='output directory (default <bag>/plots)')
    p.add_argument('--instants', type=int, default=4,
                   help='robot/obstacle snapshots drawn on the XY plot')

    p = sub.add_parser('export', help='CSV per topic, or one time-aligned CSV')
    p.add_argument('bag')
    p.add_argument('-o', '--out', default=None, help='output directory (default <bag>/csv)')
    p.add_argument('--topics', nargs='+', metavar='TOPIC', help='only these topics')
    p.add_argument('--aligned', action='store_true',
                   help='one CSV of the main signals on the /odom time base')

    p = sub.add_parser('reindex', help='rebuild a bag whose recorder died from its chunks')
    p.add_argument('bag', help='bag directory (or .mcap file)')
    p.add_argument('-o', '--out', default=None,
                   help='write the repaired bag here instead of repairing in place')
    return ap


def _run(args: argparse.Namespace) -> int:
    if args.command == 'info':
        from ppc_ros.bags.info import run_info

        print(run_info(args.bag, as_json=args.json, metrics=not args.no_metrics))
        return 0
    if args.command == 'play':
        from ppc_ros.bags.play import play_main

        opts = PlayOptions(
            rate=args.rate, loop=args.loop, topics=args.topics,
            start_offset_s=args.start_offset, clock_hz=args.clock,
            wait_subscribers_s=args.wait_subscribers, live=args.live, live_port=args.port,
        )
        return play_main(args.bag, opts)
    if args.command == 'plot':
        from ppc_ros.bags.plot import plot_bag

        files = plot_bag(args.bag, args.out, instants=args.instants)
        for f in files:
            print(f)
        return 0
    if args.command == 'export':
        from ppc_ros.bags.export import export_aligned, export_topics

        if args.aligned:
            print(export_aligned(args.bag, args.out))
        else:
            for f in export_topics(args.bag, args.out, topics=args.topics):
                print(f)
        return 0
    if args.command == 'reindex':
        from ppc_ros.bags.reindex import reindex

        result = reindex(args.bag, args.out)
        print(result.describe())
        return 0
    raise AssertionError(args.command)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``ppc-bag``; returns the exit code."""
    args = _parser().parse_args(None if argv is None else list(argv))
    from ppc_ros.bags.reader import warn_to_stderr

    old = warnings.showwarning
    warnings.showwarning = warn_to_stderr
    try:
        return _run(args)
    except (BagError, ConfigError) as exc:
        print(f'ppc-bag: error: {exc}', file=sys.stderr)
        return EXIT_ERROR
    except KeyboardInterrupt:
        return 130
    except BrokenPipeError:  # `ppc-bag info ... | head`
        import os

        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    finally:
        warnings.showwarning = old


if __name__ == '__main__':
    raise SystemExit(main())
