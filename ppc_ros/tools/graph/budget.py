"""Which messages a graph run delivers per 10 ms step: :class:`DeliveryBudget`."""

from __future__ import annotations

import os
from dataclasses import dataclass

from ppc_ros.errors import ConfigError

# Topics that only viewers and bags consume; the loop's own (/odom, /joint_states,
# /wheel_torque) always go out every step.
VIEWER_TOPICS = ('/cmd_vel', '/disturbance', '/disturbance_estimate')
WATCH_SOURCES = ('diagnostics', 'odom')


@dataclass(frozen=True)
class DeliveryBudget:
    """Which messages a run delivers per 10 ms step (docs/system.md, "delivery budget").

    Attributes:
        viewer_divider: n: viewer-only topics go out on steps k with k mod n = 0 (1 = all).
        watch: the watcher's progress source: ``'diagnostics'`` (the plant's) or ``'odom'``.
        recorder_nice: nice increment of the recorder process (0 = none).
        pin_loop: plant and controller on the last CPU, every other node on the rest.

    """

    viewer_divider: int = 5
    watch: str = 'diagnostics'
    recorder_nice: int = 0
    pin_loop: bool = False

    def cpus(self, node: str) -> set[int] | None:
        """CPUs ``node`` may run on (None = any)."""
        allowed = sorted(os.sched_getaffinity(0))
        if not self.pin_loop or len(allowed) < 2:
            return None
        return {allowed[-1]} if node in ('plant', 'controller') else set(allowed[:-1])

    def __post_init__(self) -> None:
        if not (isinstance(self.viewer_divider, int) and 1 <= self.viewer_divider <= 100000):
            raise ConfigError(f'DeliveryBudget.viewer_divider: must be an int in [1, 100000], '
                              f'got {self.viewer_divider!r}')
        if self.watch not in WATCH_SOURCES:
            raise ConfigError(f'DeliveryBudget.watch: must be one of '
                              f'{", ".join(WATCH_SOURCES)}, got {self.watch!r}')
        if not (isinstance(self.recorder_nice, int) and 0 <= self.recorder_nice <= 19):
            raise ConfigError(f'DeliveryBudget.recorder_nice: must be an int in [0, 19], '
                              f'got {self.recorder_nice!r}')

    def dividers(self, base: str = 'torque') -> dict[str, int]:
        """Topic → publish divider of the viewer-only topics.

        A velocity base has none: ``/cmd_vel`` is its command (every step) and neither
        ``/disturbance`` nor ``/disturbance_estimate`` is published.
        """
        if base == 'velocity':
            return {'/cmd_vel': 1}
        return dict.fromkeys(VIEWER_TOPICS, self.viewer_divider)
