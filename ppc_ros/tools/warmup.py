"""``ppc-warmup``: compile every numba kernel of the package once, into numba's cache.

numba compiles a kernel at its first call and caches the machine code next to the source
(``__pycache__``, or ``NUMBA_CACHE_DIR``); later processes load it in milliseconds. Run once
after an install (``./dev`` does), the first ``ppc-graph`` or ``ppc-sim`` then loads instead
of compiling. The planner's kernels compile in a second process while this one compiles the
controller, the plants and the grid planner (two cores: about the time of the planner alone).
``--if-stale`` compiles only when no kernel of the package is cached (a fresh install, or
the import of ``ppc_ros`` just dropped a cache its sources outdated); ``./dev`` runs it
before the tools that start many processes.
"""

from __future__ import annotations

import argparse
import multiprocessing
import sys
import time

from ppc_ros.kernel_cache import cached_kernels


def compile_planner() -> None:
    """The NMPC planner with the shipped settings (its constructor compiles every kernel)."""
    from ppc_ros.planning import NmpcPlanner, PlannerSettings
    from ppc_ros.shipped_config import shipped_settings

    NmpcPlanner(PlannerSettings.from_dict(shipped_settings('planner', PlannerSettings)))


def compile_loop() -> None:
    """Controller (both outputs), skid-slip and velocity plants, PPQ-Dijkstra, ppc-stress."""
    import numpy as np

    from ppc_ros.control import ControllerSettings, TrackingController
    from ppc_ros.control.closed_loop import run_tracking
    from ppc_ros.control.trajectories import reference_profile
    from ppc_ros.global_planning.ppq import ppq_dijkstra
    from ppc_ros.plant.velocity_plant import VelocityPlant
    from ppc_ros.stress import generate_scenario

    run_tracking(reference_profile('circle'), duration=0.05)
    controller = TrackingController(ControllerSettings(output='cmd_vel'))
    controller.step([0.0, 0.0, 0.0], [0.0, 0.0], [0.0, 0.0, 0.0], [0.1, 0.0], [0.0, 0.0])
    VelocityPlant().step([0.1, 0.1], 0.01)
    ppq_dijkstra(np.ones((4, 4)), [(0, 0)])
    generate_scenario(0)  # the witness search's lattice kernel


def warm_up() -> float:
    """Compile everything (planner in a spawned process); return the wall time (s)."""
    start = time.perf_counter()
    ctx = multiprocessing.get_context('spawn')
    planner = ctx.Process(target=compile_planner, name='ppc-warmup-planner')
    planner.start()
    try:
        compile_loop()
    finally:
        planner.join()
    if planner.exitcode != 0:
        raise RuntimeError(f'ppc-warmup: compiling the planner failed (exit code '
                           f'{planner.exitcode})')
    return time.perf_counter() - start


def main(argv: list[str] | None = None) -> int:
    """Compile and say how long it took."""
    parser = argparse.ArgumentParser(prog='ppc-warmup', description=__doc__.split('\n\n')[0])
    parser.add_argument('--if-stale', action='store_true',
                        help='compile only when no kernel of the package is cached')
    args = parser.parse_args(argv)
    if args.if_stale and cached_kernels():
        return 0
    print('ppc-warmup: compiling the numba kernels into the cache', file=sys.stderr)
    seconds = warm_up()
    print(f'ppc-warmup: kernels compiled and cached in {seconds:.1f} s', file=sys.stderr)
    return 0


if __name__ == '__main__':
    sys.exit(main())
