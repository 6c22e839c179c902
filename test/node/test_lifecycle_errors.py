"""An exception inside a lifecycle transition: ERROR, on_error, back to unconfigured, alive.

In-process (one rclpy context, no executor): rclpy's ``trigger_*`` calls run the transition
callbacks of :class:`ppc_ros.nodes.lifecycle.ManagedNode` directly, so each step is checked
right after it returns.
"""

import pytest
import rclpy
from std_msgs.msg import String

from ppc_ros.nodes.lifecycle import ERROR, SUCCESS, ManagedNode

pytestmark = pytest.mark.ros


class Flaky(ManagedNode):
    """A managed node whose transition ``fail_in`` raises (until ``fail_in`` is cleared)."""

    def __init__(self, fail_in: str, context) -> None:
        self.fail_in = fail_in
        super().__init__('flaky', context=context)

    def configure(self) -> None:
        self.pub = self.managed_publisher(String, 'flaky_out', 10)
        if self.fail_in == 'configure':
            raise RuntimeError('boom in configure')

    def activate(self) -> None:
        if self.fail_in == 'activate':
            raise RuntimeError('boom in activate')

    def deactivate(self) -> None:
        if self.fail_in == 'deactivate':
            raise RuntimeError('boom in deactivate')


@pytest.fixture
def context(ros_env, monkeypatch):
    for key, value in ros_env.items():
        monkeypatch.setenv(key, value)
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    yield ctx
    rclpy.try_shutdown(context=ctx)


def _state(node) -> str:
    return node._state_machine.current_state[1]


def _publishers(node, topic='/flaky_out') -> int:
    return node.count_publishers(topic)


@pytest.mark.parametrize('fail_in', ['configure', 'activate', 'deactivate'])
def test_an_exception_in_a_transition_ends_unconfigured_and_the_node_recovers(context,
                                                                              fail_in):
    node = Flaky(fail_in, context)
    try:
        steps = {'configure': [], 'activate': ['configure'],
                 'deactivate': ['configure', 'activate']}[fail_in]
        for step in steps:
            assert getattr(node, f'trigger_{step}')() == SUCCESS, step
        assert getattr(node, f'trigger_{fail_in}')() == ERROR
        assert _state(node) == 'unconfigured'  # on_error dropped what configure made
        assert f'{fail_in} raised' in node.configure_error
        assert f'boom in {fail_in}' in node.configure_error
        assert not node.active
        assert _publishers(node) == 0
        node.fail_in = ''  # fixed: the same node configures and activates again
        assert node.trigger_configure() == SUCCESS
        assert node.trigger_activate() == SUCCESS
        assert _state(node) == 'active' and node.active
        assert _publishers(node) == 1
    finally:
        node.destroy_node()


def test_a_callback_error_is_raised_while_running_and_silent_once_the_context_closed(context):
    node = Flaky('', context)
    assert node.start() == ''

    def publish_after(_msg):
        raise RuntimeError("publisher's context is invalid")  # what publish raises then

    sub = node.managed_subscription(String, 'flaky_in', publish_after, 10)
    with pytest.raises(RuntimeError):
        sub.callback(String())  # the context is fine: a real error, the executor reports it
    rclpy.shutdown(context=context)  # what SIGINT does while a callback runs
    sub.callback(String())  # no error out of the callback: the executor has nothing to log
