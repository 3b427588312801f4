"""The standard lifecycle interface of a node, served on public rclpy API over
:class:`auv_common.core.lifecycle.LifecycleMachine`: the services ``~/change_state``,
``~/get_state``, ``~/get_available_states``, ``~/get_available_transitions``,
``~/get_transition_graph`` and the topic ``~/transition_event``, with the types and names
of rclcpp's and rclpy's lifecycle nodes, so ``ros2 lifecycle`` and lifecycle managers
drive it unchanged.

Why not rclpy's LifecycleNode: rclpy 7.1 triggers a requested transition without
checking that the current state has it; an invalid request (activate while active) raises
inside its service callback and ends the node. Here every request is checked first and
answered, refused or not.
"""
from __future__ import annotations

from typing import Callable

from lifecycle_msgs.msg import State, TransitionDescription, TransitionEvent
from lifecycle_msgs.msg import Transition as TransitionMsg
from lifecycle_msgs.srv import ChangeState, GetAvailableStates, GetAvailableTransitions, GetState
from rclpy.node import Node

from auv_common.core.lifecycle import GRAPH, STATE_LABELS, LifecycleMachine, Transition
from auv_common.ros import qos


def _description(t: Transition) -> TransitionDescription:
    return TransitionDescription(
        transition=TransitionMsg(id=t.id, label=t.label),
        start_state=State(id=t.start, label=t.start_label),
        goal_state=State(id=t.goal, label=t.goal_label))


class LifecycleInterface:
    """Serves ``machine`` as the lifecycle of ``node`` and publishes each of its steps on
    ``~/transition_event``, then hands it to ``on_step``."""

    def __init__(self, node: Node, machine: LifecycleMachine,
                 on_step: Callable[[Transition], None] | None = None) -> None:
        self._node = node
        self.machine = machine
        self._on_step = on_step
        self._events = node.create_publisher(TransitionEvent, '~/transition_event',
                                             qos.LIFECYCLE_EVENTS)
        machine.on_step = self._publish_step
        node.create_service(ChangeState, '~/change_state', self._on_change_state)
        node.create_service(GetState, '~/get_state', self._on_get_state)
        node.create_service(GetAvailableStates, '~/get_available_states',
                            self._on_get_available_states)
        node.create_service(GetAvailableTransitions, '~/get_available_transitions',
                            self._on_get_available_transitions)
        node.create_service(GetAvailableTransitions, '~/get_transition_graph',
                            self._on_get_transition_graph)

    def request(self, transition_id: int, label: str = '') -> bool:
        """A transition asked for by the node itself (autostart, the e-stop); logged."""
        ok, message = self.machine.request(transition_id, label)
        if ok:
            self._node.get_logger().info(f'lifecycle {message}')
        else:
            self._node.get_logger().warning(f'lifecycle request refused: {message}')
        return ok

    def _publish_step(self, t: Transition) -> None:
        event = TransitionEvent(timestamp=self._node.get_clock().now().nanoseconds,
                                transition=TransitionMsg(id=t.id, label=t.label),
                                start_state=State(id=t.start, label=t.start_label),
                                goal_state=State(id=t.goal, label=t.goal_label))
        self._events.publish(event)
        if self._on_step is not None:
            self._on_step(t)

    def _on_change_state(self, request: ChangeState.Request, response: ChangeState.Response):
        response.success = self.request(request.transition.id, request.transition.label)
        return response

    def _on_get_state(self, _request, response: GetState.Response):
        response.current_state = State(id=self.machine.state, label=self.machine.label)
        return response

    def _on_get_available_states(self, _request, response: GetAvailableStates.Response):
        response.available_states = [State(id=i, label=label)
                                     for i, label in STATE_LABELS.items()]
        return response

    def _on_get_available_transitions(self, _request,
                                      response: GetAvailableTransitions.Response):
        response.available_transitions = [_description(t) for t in self.machine.available()]
        return response

    def _on_get_transition_graph(self, _request, response: GetAvailableTransitions.Response):
        response.available_transitions = [_description(t) for t in GRAPH]
        return response
