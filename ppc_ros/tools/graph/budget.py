"""Which messages a graph run delivers per 10 ms step: :class:`DeliveryBudget`."""

from __future__ import annotations

import os
from dataclasses import dataclass

from ppc_ros.settings import check, setting

# Topics that only viewers and bags consume; the loop's own (/odom, /joint_states,
# /wheel_torque) always go out every step.
VIEWER_TOPICS = ('/cmd_vel', '/disturbance', '/disturbance_estimate')
WATCH_SOURCES = ('diagnostics', 'odom')


@dataclass(frozen=True)
class DeliveryBudget:
    """Which messages a run delivers per 10 ms step (docs/system.md, "delivery budget")."""

    viewer_divider: int = setting(5, 'viewer-only topics (/cmd_vel, /disturbance, '
                                  '/disturbance_estimate) go out on steps k with k mod n = 0',
                                  unit='steps', low=1, high=100_000)
    watch: str = setting('diagnostics', "the watcher's progress source: the plant's "
                         '/diagnostics or every /odom', choices=WATCH_SOURCES)
    recorder_nice: int = setting(0, 'nice increment of the recorder process (0 = none)', low=0,
                                 high=19)
    pin_loop: bool = setting(False, 'plant and controller on the last CPU, every other node on '
                             'the rest (needs >= 2 CPUs)')

    def __post_init__(self) -> None:
        check(self)

    def cpus(self, node: str) -> set[int] | None:
        """CPUs ``node`` may run on (None = any)."""
        allowed = sorted(os.sched_getaffinity(0))
        if not self.pin_loop or len(allowed) < 2:
            return None
        return {allowed[-1]} if node in ('plant', 'controller') else set(allowed[:-1])

    def dividers(self, base: str = 'torque') -> dict[str, int]:
        """Topic → publish divider of the viewer-only topics.

        A velocity base has none: ``/cmd_vel`` is its command (every step) and neither
        ``/disturbance`` nor ``/disturbance_estimate`` is published.
        """
        if base == 'velocity':
            return {'/cmd_vel': 1}
        return dict.fromkeys(VIEWER_TOPICS, self.viewer_divider)
