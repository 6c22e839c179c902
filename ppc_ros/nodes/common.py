"""What every ppc_ros node shares: DDS locality, the ``main`` wrapper, declared parameters.

Nodes are thin adapters: they declare parameters from a :class:`ParamSpec` table (so
``--help`` and the README tables come from the same data), convert messages with
``ppc_ros.conversions`` and call the algorithm objects. Node classes never spin themselves;
:func:`run_node` owns rclpy's life cycle (SPEC §10).
"""

from __future__ import annotations

import os
import sys
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from typing import Any

from ppc_ros.errors import ConfigError
from ppc_ros.settings import help_line, range_text

DDS_RANGE_VAR = 'ROS_AUTOMATIC_DISCOVERY_RANGE'


def ensure_local_dds() -> None:
    """Keep DDS discovery on this host unless the user chose otherwise (SPEC §10).

    Must run before ``rclpy.init``: the RMW reads the variable when the context starts.
    """
    os.environ.setdefault(DDS_RANGE_VAR, 'LOCALHOST')
    if 'ROS_LOG_DIR' not in os.environ and 'HOME' not in os.environ:
        os.environ['ROS_LOG_DIR'] = os.path.join('/tmp', f'ppc_ros_log_{os.getuid()}')


@dataclass(frozen=True)
class ParamSpec:
    """One declared ROS parameter.

    Attributes:
        name: parameter name.
        default: default value; its Python type fixes the parameter type.
        description: meaning, shown in ``--help`` and the descriptor.
        unit: SI unit or '' (shown in the description).
        low, high: numeric range enforced by rclpy, inclusive (None = unbounded).
        low_open, high_open: the settings class also excludes that bound (rclpy cannot).
        read_only: structural values (horizon length, memory sizes) cannot change at run time.
        choices: allowed values for a string parameter.

    """

    name: str
    default: Any
    description: str
    unit: str = ''
    low: float | None = None
    high: float | None = None
    read_only: bool = False
    choices: tuple[str, ...] = ()
    low_open: bool = False
    high_open: bool = False

    def range_text(self) -> str:
        """The range as ``[low, high]``, ``(low, high]``, ``{a, b}`` or '' (unbounded)."""
        return range_text(self.low, self.high, self.low_open, self.high_open, self.choices)

    def help_line(self) -> str:
        """One line for ``--help``: name, type, default, unit, range, meaning."""
        return help_line(self.name, type(self.default).__name__, self.default, self.unit,
                         self.range_text(), self.description,
                         ' (read-only)' if self.read_only else '')


def descriptor_for(spec: ParamSpec):
    """Build the rcl_interfaces ParameterDescriptor of a spec (ranges enforced by rclpy)."""
    from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor

    desc = ParameterDescriptor()
    desc.description = spec.description + (f' [{spec.unit}]' if spec.unit else '')
    desc.read_only = spec.read_only
    if spec.choices:
        desc.additional_constraints = 'one of: ' + ', '.join(spec.choices)
    is_int = isinstance(spec.default, int) and not isinstance(spec.default, bool)
    if spec.low is not None or spec.high is not None:
        if is_int:
            r = IntegerRange()
            r.from_value = int(spec.low if spec.low is not None else -(2**62))
            r.to_value = int(spec.high if spec.high is not None else 2**62)
            r.step = 0
            desc.integer_range = [r]
        elif isinstance(spec.default, float):
            r = FloatingPointRange()
            r.from_value = float(spec.low if spec.low is not None else -1e300)
            r.to_value = float(spec.high if spec.high is not None else 1e300)
            r.step = 0.0
            desc.floating_point_range = [r]
    return desc


class TapNode:
    """Raw subscriptions that no executor spins: messages wait in the middleware until taken.

    For a node that needs a per-step topic only now and then (the planner's ``/odom`` at its
    planning ticks) or can take messages in batches (the recorder): taking them when needed
    costs no executor event, thread wake-up or Python callback per message (docs/system.md,
    "Code notes"). The subscriptions belong to a helper
    node ``<node>_tap`` in the same context (same namespace and remappings) that is never
    added to an executor.
    """

    def __init__(self, node) -> None:
        import rclpy

        self.node = rclpy.create_node(f'{node.get_name()}_tap', namespace=node.get_namespace(),
                                      context=node.context, start_parameter_services=False,
                                      enable_rosout=False)

    def tap(self, msg_type, topic: str, qos) -> Tap:
        """A new :class:`Tap` on ``topic``."""
        return Tap(self.node, msg_type, topic, qos)

    def destroy(self) -> None:
        """Destroy the helper node and every tap on it."""
        self.node.destroy_node()


class Tap:
    """One raw subscription of a :class:`TapNode`."""

    def __init__(self, helper, msg_type, topic: str, qos) -> None:
        self._helper = helper
        self._type = msg_type
        self.subscription = helper.create_subscription(msg_type, topic, _ignore, qos, raw=True)

    def take_all(self) -> list[bytes]:
        """Every message waiting (oldest first), as serialised bytes."""
        return [data for data, _ in take_waiting(self.subscription, self._type)]

    def destroy(self) -> None:
        """Destroy the subscription."""
        self._helper.destroy_subscription(self.subscription)


def take_waiting(subscription, msg_type, stop_on_error: bool = False) -> list[tuple]:
    """Take every message waiting in a raw subscription's middleware queue, oldest first.

    Returns (serialised bytes, message info dict with the DDS timestamps) pairs. With
    ``stop_on_error`` an rclpy error (a context shutting down) ends the take instead of
    raising.
    """
    out = []
    take = subscription.handle.take_message
    while True:
        try:
            taken = take(msg_type, True)
        except Exception:  # noqa: BLE001 - rclpy raises RCLError variants
            if stop_on_error:
                return out
            raise
        if taken is None:
            return out
        out.append(taken)


def _ignore(_msg) -> None:
    """Callback of a :class:`Tap` subscription (never called: nothing spins it)."""


class KeyedWarnings:
    """Warnings throttled per key (at most one per ``period_s`` of wall time per key).

    A flood of one kind never hides another.
    """

    def __init__(self, logger, period_s: float = 1.0) -> None:
        self._logger = logger
        self._period_s = float(period_s)
        self._last: dict[str, float] = {}

    def __call__(self, key: str, text: str) -> None:
        """Log ``text`` unless ``key`` logged less than ``period_s`` ago."""
        import time

        now = time.monotonic()
        if now - self._last.get(key, -float('inf')) >= self._period_s:
            self._last[key] = now
            self._logger.warning(text)


class ParameterError(ConfigError):
    """A parameter value given at start-up was rejected; the message names it."""


def declare_parameters(node, specs: Iterable[ParamSpec]) -> dict[str, Any]:
    """Declare every spec on ``node`` and return ``{name: value}``.

    A spec already declared (a managed node configured again after cleanup) is not declared
    again: its current value is taken.

    Raises:
        ParameterError: an override is out of range, of the wrong type or not a choice.

    """
    from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException

    values: dict[str, Any] = {}
    for spec in specs:
        if node.has_parameter(spec.name):  # a managed node configured again keeps its values
            values[spec.name] = _checked_choice(spec, node.get_parameter(spec.name).value)
            continue
        try:
            param = node.declare_parameter(spec.name, spec.default, descriptor_for(spec))
        except (InvalidParameterValueException, InvalidParameterTypeException) as exc:
            raise ParameterError(f'parameter {spec.name!r}: {exc}') from None
        values[spec.name] = _checked_choice(spec, param.value)
    return values


def _checked_choice(spec: ParamSpec, value: Any) -> Any:
    """``value`` if ``spec`` has no choices or it is one of them, else ParameterError."""
    if spec.choices and value not in spec.choices:
        raise ParameterError(
            f'parameter {spec.name!r}: {value!r} is not one of {", ".join(spec.choices)}'
        )
    return value


def parse_help(argv: Sequence[str], name: str, summary: str, specs: Iterable[ParamSpec]) -> None:
    """Handle ``--help``/``-h`` before rclpy starts: print usage and parameters, exit 0."""
    user_args = list(argv[1:])
    if '--ros-args' in user_args:
        user_args = user_args[: user_args.index('--ros-args')]
    if not any(a in ('-h', '--help') for a in user_args):
        return
    lines = [
        f'usage: {name} [--ros-args -p NAME:=VALUE ... --params-file config/{name}.yaml]',
        '',
        summary,
        '',
        'parameters:',
    ]
    lines += [s.help_line() for s in specs]
    print('\n'.join(lines))
    raise SystemExit(0)


def guard_sim_clock() -> None:
    """Make rclpy's sim-time source ignore a ``/clock`` it cannot hold, instead of dying.

    rclpy's ``TimeSource`` turns every ``/clock`` into a ``Time``, which raises on a negative
    value; raised in the executor, that ends the node. The guarded callback logs the message
    (throttled, 5 s) and keeps the clock where it was. Idempotent; patches the class once.
    """
    from rclpy.time_source import TimeSource

    original = TimeSource.clock_callback
    if getattr(original, 'ppc_guarded', False):
        return

    def clock_callback(self, msg) -> None:
        try:
            original(self, msg)
        except ValueError as exc:
            node = self._get_node()
            if node is not None:
                node.get_logger().warning(
                    f'/clock ignored: {exc} (sec={msg.clock.sec}, '
                    f'nanosec={msg.clock.nanosec})', throttle_duration_sec=5.0)

    clock_callback.ppc_guarded = True
    TimeSource.clock_callback = clock_callback


def run_node(
    make_node: Callable[[], Any],
    argv: Sequence[str] | None = None,
    executor: str = 'events',
) -> int:
    """Run one node until SIGINT/SIGTERM or shutdown; return the process exit code.

    Args:
        make_node: builds the node (after ``rclpy.init``); may raise ParameterError. A
            :class:`~ppc_ros.nodes.lifecycle.ManagedNode` with ``autostart`` is configured and
            activated (configure failing: exit code 2, the reason on stderr).
        argv: command line including ``--ros-args``; ``sys.argv`` when None.
        executor: ``'events'`` (rclpy.experimental.EventsExecutor, cheaper per message) or
            ``'single'`` (SingleThreadedExecutor).

    """
    ensure_local_dds()
    import rclpy
    from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor

    argv = list(sys.argv if argv is None else argv)
    rclpy.init(args=argv)
    guard_sim_clock()  # before the node subscribes /clock (use_sim_time)
    node = None
    code = 0
    try:
        try:
            node = make_node()
        except ParameterError as exc:
            print(f'error: {exc}', file=sys.stderr)
            return 2
        except Exception:
            if not rclpy.ok():
                return 0  # SIGINT/SIGTERM arrived while the node was being built
            raise
        if getattr(node, 'autostart', False):  # a ManagedNode: configure + activate now
            reason = node.start()
            if reason:
                if not rclpy.ok():
                    return 0  # a signal during configure (the numba warm-up) failed it
                print(f'error: {reason}', file=sys.stderr)
                return 2
        if executor == 'events':
            from rclpy.experimental import EventsExecutor

            ex = EventsExecutor()
        else:
            ex = SingleThreadedExecutor()
        ex.add_node(node)
        # EventsExecutor.spin() does not return when a signal shuts the context down
        # (rclpy 7.1); spin_once in a loop sees the shutdown within the timeout.
        # a managed node's shutdown transition ends the loop (its answer is sent by then)
        while rclpy.ok() and not getattr(node, 'finalized', False):
            ex.spin_once(timeout_sec=0.1)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except Exception:
        # rclpy raises RCLError ('context is not valid') when a signal lands between its ok()
        # check and building the wait set; after shutdown that is a normal exit.
        if rclpy.ok():
            raise
    finally:
        if node is not None:
            close = getattr(node, 'close', None)
            if callable(close):
                close()
            node.destroy_node()
        rclpy.try_shutdown()
    return code

