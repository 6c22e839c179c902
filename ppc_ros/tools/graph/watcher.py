"""When a graph run is over: the in-process loop's end tests on the newest state seen."""

from __future__ import annotations

from ppc_ros.sim import StopReason
from ppc_ros.tools.graph.layout import has_mission


class Watcher:
    """Decides when the run is over from the latest /odom (same tests as the sim loop)."""

    def __init__(self, c) -> None:
        from ppc_ros.sim import _PARKED_SPEED, _PARKED_YAW_RATE

        sc = c.scenario
        self.obstacles = c.obstacles
        self.radii = [ob.radius + float(sc.robot_radius) for ob in c.obstacles]
        # a mission ends parked at whichever destination its route led to
        self.goals = ([tuple(float(v) for v in d) for d in sc.destinations]
                      if has_mission(sc) else [tuple(float(v) for v in sc.goal)])
        self.tol = (float(sc.goal_tolerance['position_m']),
                    float(sc.goal_tolerance['heading_rad']))
        self.parked = (_PARKED_SPEED, _PARKED_YAW_RATE)
        self.limit_ns = int(round(float(sc.time_limit_s) * 1e9))
        self.stop_at_goal = c.options.stop_at_goal
        self.stop_on_collision = c.options.stop_on_collision

    def parked_at(self, pose, twist) -> tuple[float, float, float] | None:
        """The goal the robot is parked at within tolerance, or None."""
        from ppc_ros.sim import _at_goal_parked

        for goal in self.goals:
            if _at_goal_parked(float(pose[0]), float(pose[1]), float(pose[2]), float(twist[0]),
                               float(twist[2]), *goal, *self.tol, *self.parked):
                return goal
        return None

    def verdict(self, t_ns: int, pose, twist) -> StopReason | str:
        """'' while running, else the StopReason."""
        t = t_ns * 1e-9
        if self.stop_on_collision:
            for ob, rr in zip(self.obstacles, self.radii, strict=True):
                x, y = ob.state(t)[:2]
                if (x - pose[0]) ** 2 + (y - pose[1]) ** 2 < rr * rr:
                    return StopReason.COLLISION
        if self.stop_at_goal and self.parked_at(pose, twist) is not None:
            return StopReason.GOAL
        if t_ns >= self.limit_ns:
            return StopReason.TIME_LIMIT
        return ''
