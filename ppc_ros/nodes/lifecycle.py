"""Managed (lifecycle) nodes: planner, controller, plant, obstacles and global planner.

One implementation of the transitions for the five (table: docs/reference.md, "Managed
nodes"). A subclass puts in :meth:`~ManagedNode.configure` what a plain node did in its
constructor, creating its entities through the ``managed_*`` helpers; the base enables them
on activate, stops them on deactivate (after the subclass's last messages), destroys them on
cleanup and shutdown. A :class:`~ppc_ros.nodes.common.ParameterError` in configure logs the
reason and returns FAILURE (the node stays unconfigured).

Publishers are ``LifecyclePublisher`` s: ``publish`` takes the CDR bytes of the codecs as well
as messages and drops both while inactive. Subscription and timer callbacks are gated on
:attr:`ManagedNode.active` rather than made on every activation, so discovery (which
``ppc-graph`` waits for) is done by the end of configure.
"""

from __future__ import annotations

import contextlib
import traceback
from collections.abc import Callable
from typing import Any

from rcl_interfaces.msg import ParameterDescriptor
from rclpy.lifecycle import LifecycleNode, State, TransitionCallbackReturn

from ppc_ros.nodes.common import ParameterError

SUCCESS = TransitionCallbackReturn.SUCCESS
FAILURE = TransitionCallbackReturn.FAILURE
ERROR = TransitionCallbackReturn.ERROR


class ManagedNode(LifecycleNode):
    """Lifecycle base: subclasses implement :meth:`configure` and optionally the other hooks.

    Args:
        name: the node name.
        context: the rclpy context (None: the default one).

    The ``autostart`` parameter (bool, default true, read-only) makes :func:`run_node`
    configure and activate the node at start (a bad parameter then exits with code 2);
    false leaves it unconfigured for a lifecycle manager.
    """

    def __init__(self, name: str, context=None) -> None:
        super().__init__(name, context=context)
        self.autostart = bool(self.declare_parameter(
            'autostart', True, ParameterDescriptor(
                description='configure and activate at start; false: stay unconfigured '
                'until a lifecycle manager drives the transitions', read_only=True)).value)
        self.configure_error = ''  # why the last configure failed ('' if it did not)
        self.finalized = False  # the shutdown transition ran: run_node exits
        self._active = False
        self._publishers_made: list = []
        self._subscriptions_made: list = []
        self._timers_made: list[tuple[Any, bool]] = []  # (timer, started on activation)
        self._parameter_callbacks: list = []
        self._owned: list = []  # other objects with destroy() (helper nodes)

    # --- hooks of the subclasses ----------------------------------------------------------
    def configure(self) -> None:
        """Declare and validate parameters, build algorithms, create the ROS entities.

        Raises:
            ParameterError: a parameter is invalid (the message names it).

        """
        raise NotImplementedError

    def activate(self) -> None:
        """Runs once the publishers are enabled (e.g. publish a start state)."""

    def deactivate(self) -> None:
        """Last messages before the publishers are disabled; reset any wait in progress."""

    # --- what configure creates -----------------------------------------------------------
    @property
    def active(self) -> bool:
        """True between activate and deactivate (callbacks run only then)."""
        return self._active

    @contextlib.contextmanager
    def _quiet_at_shutdown(self):
        """Let a callback's error through unless the context closed under it.

        SIGINT shuts the context down while a callback may be running; its next publish then
        raises "publisher's context is invalid", which the executor would log as FATAL.
        """
        try:
            yield
        except Exception:
            if self.context.ok():
                raise

    def managed_publisher(self, msg_type, topic: str, qos):
        """A lifecycle publisher (enabled while active; accepts messages and CDR bytes)."""
        pub = self.create_lifecycle_publisher(msg_type, topic, qos)
        self._publishers_made.append(pub)
        return pub

    def managed_subscription(self, msg_type, topic: str, callback: Callable[[Any], None], qos,
                             raw: bool = False):
        """A subscription whose callback runs only while the node is active."""
        def gated(msg) -> None:
            if self._active:
                with self._quiet_at_shutdown():
                    callback(msg)

        sub = self.create_subscription(msg_type, topic, gated, qos, raw=raw)
        self._subscriptions_made.append(sub)
        return sub

    def managed_timer(self, period_s: float, callback: Callable[[], None], clock=None,
                      periodic: bool = True):
        """A timer created cancelled, stopped on deactivation.

        ``periodic`` timers start on activation; the others (one-shot waits) are started by
        the node's own callbacks.
        """
        def gated() -> None:
            if self._active:
                with self._quiet_at_shutdown():
                    callback()

        timer = self.create_timer(period_s, gated, clock=clock, autostart=False)
        self._timers_made.append((timer, periodic))
        return timer

    def managed_parameters_callback(self, callback) -> None:
        """An on-set-parameters callback, removed at cleanup."""
        self.add_on_set_parameters_callback(callback)
        self._parameter_callbacks.append(callback)

    def own(self, obj):
        """Destroy ``obj`` (anything with ``destroy()``) at cleanup; returns it."""
        self._owned.append(obj)
        return obj

    # --- transitions ----------------------------------------------------------------------
    def start(self) -> str:
        """Configure and activate (``autostart``); returns '' or why configure failed."""
        if self.trigger_configure() != SUCCESS:
            return self.configure_error or 'configure failed'
        if self.trigger_activate() != SUCCESS:
            return 'activate failed'
        return ''

    def on_configure(self, state: State) -> TransitionCallbackReturn:
        """Run :meth:`configure`; a ParameterError: FAILURE with the reason logged."""
        self.configure_error = ''
        try:
            self.configure()
        except ParameterError as exc:
            self.configure_error = str(exc)
            self.get_logger().error(f'configure failed: {exc}')
            self._destroy_entities()
            return FAILURE
        except Exception:  # noqa: BLE001 - rclpy would swallow it without a word
            return self._error('configure')
        self.get_logger().info('configured')
        return SUCCESS

    def on_activate(self, state: State) -> TransitionCallbackReturn:
        """Enable the publishers, start the periodic timers, run :meth:`activate`."""
        try:
            super().on_activate(state)  # enables the lifecycle publishers
            self._active = True
            for timer, periodic in self._timers_made:
                if periodic:
                    timer.reset()
            self.activate()
        except Exception:  # noqa: BLE001
            return self._error('activate')
        self.get_logger().info('active')
        return SUCCESS

    def on_deactivate(self, state: State) -> TransitionCallbackReturn:
        """Stop callbacks and timers, run :meth:`deactivate`, disable the publishers."""
        try:
            self._stop()
        except Exception:  # noqa: BLE001
            return self._error('deactivate')
        self.get_logger().info('inactive')
        return SUCCESS

    def on_cleanup(self, state: State) -> TransitionCallbackReturn:
        """Destroy what configure made; back to unconfigured."""
        self._destroy_entities()
        self.get_logger().info('cleaned up: unconfigured')
        return SUCCESS

    def on_shutdown(self, state: State) -> TransitionCallbackReturn:
        """From any state: deactivate if active, destroy everything, end ``run_node``."""
        try:
            if self._active:
                self._stop()
        finally:
            self._destroy_entities()
            self.finalized = True
        self.get_logger().info(f'shut down from {state.label}')
        return SUCCESS

    def on_error(self, state: State) -> TransitionCallbackReturn:
        """After an exception in a transition: drop everything, back to unconfigured."""
        self._destroy_entities()
        return SUCCESS

    def _error(self, transition: str) -> TransitionCallbackReturn:
        self.configure_error = f'{transition} raised: {traceback.format_exc(limit=3)}'
        self.get_logger().error(f'{transition} failed:\n{traceback.format_exc()}')
        self._active = False
        return ERROR

    def _stop(self) -> None:
        """Callbacks off, timers stopped, the node's last messages, publishers off."""
        self._active = False
        for timer, _ in self._timers_made:
            timer.cancel()
        self.deactivate()
        super().on_deactivate(None)  # disables the lifecycle publishers

    def _destroy_entities(self) -> None:
        self._active = False
        for timer, _ in self._timers_made:
            self.destroy_timer(timer)
        for sub in self._subscriptions_made:
            self.destroy_subscription(sub)
        for pub in self._publishers_made:
            self.destroy_lifecycle_publisher(pub)
        for cb in self._parameter_callbacks:
            self.remove_on_set_parameters_callback(cb)
        for obj in self._owned:
            obj.destroy()
        self._timers_made, self._subscriptions_made, self._publishers_made = [], [], []
        self._parameter_callbacks, self._owned = [], []

    def close(self) -> None:
        """Destroy what configure made (``run_node`` calls this before exiting)."""
        self._destroy_entities()
