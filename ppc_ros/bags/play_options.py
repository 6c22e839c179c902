"""``ppc-bag play``'s options, :class:`PlayOptions` (no ROS: ``--help`` and docs/bags.md use it).

Each field is declared once (:mod:`ppc_ros.settings`); :data:`FLAGS` names its flag, and a
bad value is reported as ``play: <flag>: expected ..., got ...``. Playback itself:
:mod:`ppc_ros.bags.play`.
"""

from __future__ import annotations

from dataclasses import dataclass

from ppc_ros.settings import check, setting

#: ``ppc-bag play`` flag of each declared field (errors name ``play: <flag>``)
FLAGS = {'rate': '--rate', 'loop': '--loop', 'start_offset_s': '--start-offset',
         'clock_hz': '--clock', 'wait_subscribers_s': '--wait-subscribers', 'live': '--live',
         'live_port': '--port'}


@dataclass(frozen=True)
class PlayOptions:
    """Playback options (see the module docstring; docs/bags.md has the table).

    Attributes:
        topics: only these topics (None = all).

    """

    rate: float = setting(1.0, 'playback speed factor', low=0.0, low_open=True, finite=False)
    loop: bool = setting(False, 'restart at the end until interrupted')
    topics: list[str] | None = None
    start_offset_s: float = setting(0.0, "skip this much of the bag's beginning", unit='s',
                                    low=0.0)
    clock_hz: float = setting(0.0, 'publish /clock from the bag timeline at this rate instead of '
                              'replaying the recorded one (0 = off)', unit='Hz', low=0.0)
    wait_subscribers_s: float = setting(0.0, 'before playing, wait up to this long for a '
                                        'subscriber on every topic', unit='s', low=0.0,
                                        finite=False)
    live: bool = setting(False, 'also serve the playback to Foxglove over WebSocket (needs the '
                         'live extra; layout config/foxglove/ppc.json)')
    live_port: int = setting(8765, 'TCP port of the live view (0 = any free port)', low=0,
                             high=65535)

    def __post_init__(self) -> None:
        check(self, self.label)

    @staticmethod
    def label(name: str) -> str:
        """The name a message gives field ``name``: ``play: <flag>``."""
        return f'play: {FLAGS[name]}'
