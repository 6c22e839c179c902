"""Client side of managed nodes: the ``lifecycle_msgs`` services a lifecycle manager calls.

Used by ``ppc-graph`` (configure and activate its nodes) and the node tests. The caller owns
the rclpy node and spins it; this module only makes the requests.
"""

from __future__ import annotations

from lifecycle_msgs.msg import Transition
from lifecycle_msgs.srv import ChangeState, GetState

# transition label -> lifecycle_msgs/Transition id (the ones a manager sends)
TRANSITIONS: dict[str, int] = {
    'configure': Transition.TRANSITION_CONFIGURE,
    'activate': Transition.TRANSITION_ACTIVATE,
    'deactivate': Transition.TRANSITION_DEACTIVATE,
    'cleanup': Transition.TRANSITION_CLEANUP,
    'unconfigured_shutdown': Transition.TRANSITION_UNCONFIGURED_SHUTDOWN,
    'inactive_shutdown': Transition.TRANSITION_INACTIVE_SHUTDOWN,
    'active_shutdown': Transition.TRANSITION_ACTIVE_SHUTDOWN,
}
# primary state labels of lifecycle_msgs/State
UNCONFIGURED, INACTIVE, ACTIVE = 'unconfigured', 'inactive', 'active'


class LifecycleClients:
    """``/<node>/change_state`` and ``/<node>/get_state`` clients on one rclpy node.

    Args:
        node: the caller's rclpy node (spun by the caller).

    """

    def __init__(self, node) -> None:
        self._node = node
        self._clients: dict[tuple[str, str], object] = {}

    def _client(self, srv_type, name: str, service: str):
        key = (name, service)
        if key not in self._clients:
            self._clients[key] = self._node.create_client(srv_type, f'/{name}/{service}')
        return self._clients[key]

    def ready(self, name: str) -> bool:
        """Whether ``name``'s change_state and get_state services are discovered."""
        return (self._client(ChangeState, name, 'change_state').service_is_ready()
                and self._client(GetState, name, 'get_state').service_is_ready())

    def change_state(self, name: str, transition: str):
        """Request ``transition`` (a key of :data:`TRANSITIONS`); a future of the response.

        The response's ``success`` says whether the node took the transition.

        Raises:
            KeyError: an unknown transition label.

        """
        req = ChangeState.Request()
        req.transition.id = TRANSITIONS[transition]
        return self._client(ChangeState, name, 'change_state').call_async(req)

    def get_state(self, name: str):
        """A future of ``name``'s GetState response (``current_state.label``)."""
        return self._client(GetState, name, 'get_state').call_async(GetState.Request())

    def destroy(self) -> None:
        """Destroy every client."""
        for client in self._clients.values():
            self._node.destroy_client(client)
        self._clients.clear()
