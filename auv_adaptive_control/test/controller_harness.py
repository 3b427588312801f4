"""The controller node in-process, driven as other processes drive it: through its topics
(odometry, reference, e-stop, /clock, the allocator's achievable wrench), its services
(the lifecycle's, ``~/release_estop``, ``~/reset_estimates``, ``~/freeze_adaptation``) and
its parameter services, with captures of what it publishes (cmd_wrench, alpha_hat,
/diagnostics, ``~/transition_event``). Nothing private of the node is touched."""
from __future__ import annotations

import math
from typing import Any, Callable

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import WrenchStamped
from lifecycle_msgs.msg import TransitionEvent
from lifecycle_msgs.srv import ChangeState, GetState
from nav_msgs.msg import Odometry
from rclpy.parameter import Parameter, parameter_value_to_python
from rclpy.parameter_client import AsyncParameterClient
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Bool, Float64MultiArray
from std_srvs.srv import SetBool, Trigger
from trajectory_msgs.msg import MultiDOFJointTrajectory

from auv_adaptive_control.controller_node import ControllerNode
from auv_common.core import frames
from auv_common.core.reference import ReferenceSample
from auv_common.ros import qos
from auv_common.ros.messages import fill_odometry, reference_message, wrench_vector
from auv_common.testing import NodeUnderTest

DT = 10_000_000
WAIT_S = 10.0
# every message of a reliable publisher, nothing replayed (as a driver subscribes)
RECORD = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000,
                    reliability=ReliabilityPolicy.RELIABLE,
                    durability=DurabilityPolicy.VOLATILE)
DRIVER = QoSProfile(depth=10)                  # create_publisher(T, topic, 10)
# the defaults of these tests: sim time, commanding at once, no e-stop listen window
ACTIVE = {'use_sim_time': True, 'autostart': True, 'estop_listen': 0.0}


def samples(n: int, psi: float = math.pi / 3, velocity=(0.1, 0.0, 0.0, 0.0),
            acceleration=(0.0, 0.0, 0.0, 0.0)) -> list[ReferenceSample]:
    """A window's points every DT from (0, 10, 10, psi), moving as its rates say."""
    v, a = np.array(velocity, float), np.array(acceleration, float)
    start = np.array([0.0, 10.0, 10.0, psi])
    out = []
    for i in range(n):
        t = i * DT / 1e9
        out.append(ReferenceSample(start + v * t + 0.5 * a * t * t, v + a * t, a.copy()))
    return out


def odometry(t_ns: int, eta=(0.0, 9.0, 9.0, 1.0), nu=(0.0, 0.0, 0.0, 0.0)) -> Odometry:
    msg = Odometry()
    msg.header.frame_id, msg.child_frame_id = frames.WORLD_FRAME, frames.BODY_FRAME
    return fill_odometry(msg, t_ns, np.array(eta, float), np.array(nu, float))


class ControllerUnderTest(NodeUnderTest):
    """A ControllerNode with ``parameters`` (name -> value) and the test's peers."""

    def __init__(self, context: Any, parameters: dict[str, Any] | None = None) -> None:
        node = ControllerNode(context=context, parameter_overrides=[
            Parameter(k, value=v) for k, v in (parameters or {}).items()])
        super().__init__(node, context)
        self.fqn = node.get_fully_qualified_name()
        self.commands = self.capture(WrenchStamped, 'cmd_wrench', RECORD)
        self.estimates = self.capture(Float64MultiArray, 'alpha_hat', RECORD)
        self.statuses = self.capture(DiagnosticArray, '/diagnostics', RECORD)
        self.events = self.capture(TransitionEvent, f'{self.fqn}/transition_event',
                                   qos.LIFECYCLE_EVENTS)
        probe = self.probe
        self._odom = probe.create_publisher(Odometry, 'odom', DRIVER)
        self._reference = probe.create_publisher(MultiDOFJointTrajectory, 'reference', DRIVER)
        self._achievable = probe.create_publisher(WrenchStamped, 'cmd_wrench/achievable',
                                                  DRIVER)
        self._clock = probe.create_publisher(Clock, '/clock', 10)
        # what the node's inputs carry, heard beside it: a message heard here is ready
        # for the node's subscription in the same wait of the executor
        self._heard = {topic: self.capture(kind, topic, qos.INPUT)
                       for topic, kind in (('odom', Odometry),
                                           ('reference', MultiDOFJointTrajectory))}
        self._estop: dict[bool, Any] = {}
        self._clients: dict[tuple[Any, str], Any] = {}
        self.parameters = AsyncParameterClient(probe, self.fqn)
        self.spin_until(lambda: all(p.get_subscription_count() for p in (
            self._odom, self._reference, self._clock)), WAIT_S, 'the controller to match')

    # --- inputs -------------------------------------------------------------------------
    def set_clock(self, t_ns: int) -> None:
        """Sim time ``t_ns`` on /clock, once the node's clock reads it."""
        msg = Clock()
        msg.clock.sec, msg.clock.nanosec = divmod(t_ns, 1_000_000_000)
        self._clock.publish(msg)
        self.spin_until(lambda: self.node.get_clock().now().nanoseconds == t_ns, WAIT_S,
                        f'the node clock at {t_ns} ns')

    def reference(self, t_ns: int, n: int = 100, frame: str = frames.WORLD_FRAME,
                  window: list[ReferenceSample] | None = None) -> None:
        self._send('reference', self._reference,
                   reference_message(t_ns, DT, window or samples(n), frame))

    def odom(self, t_ns: int, **kw) -> None:
        self._send('odom', self._odom, odometry(t_ns, **kw))

    def _send(self, topic: str, publisher: Any, msg: Any) -> None:
        """Publish ``msg``; return once the node has had it (heard beside it, then the
        callbacks ready with it run)."""
        heard = self._heard[topic]
        n = len(heard)
        publisher.publish(msg)
        self.spin_until(lambda: len(heard) > n, WAIT_S, f'{topic} to be delivered')
        for _ in range(10):
            self.executor.spin_once(timeout_sec=0.0)

    def achievable(self, t_ns: int, tau) -> None:
        msg = WrenchStamped()
        msg.header.frame_id = frames.BODY_FRAME
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(t_ns, 1_000_000_000)
        msg.wrench.force.x, msg.wrench.force.y, msg.wrench.force.z = map(float, tau[:3])
        msg.wrench.torque.z = float(tau[3])
        self._achievable.publish(msg)

    def estop(self, value: bool, latched: bool = False) -> None:
        """An e-stop message from a default-QoS publisher (or a transient-local one)."""
        pub = self._estop.get(latched)
        if pub is None:
            pub = self._estop[latched] = self.probe.create_publisher(
                Bool, 'estop', qos.ESTOP_LATCHED if latched else DRIVER)
            self.spin_until(lambda: pub.get_subscription_count() >= 1, WAIT_S,
                            'the e-stop subscription to match')
        pub.publish(Bool(data=value))

    # --- what it says -------------------------------------------------------------------
    def wrenches(self) -> list[tuple[int, np.ndarray]]:
        return [wrench_vector(m) for m in self.commands.messages]

    def answers(self, t_ns: int) -> list[np.ndarray]:
        """The law's wrenches stamped ``t_ns`` (the answers to the odometry of that stamp,
        or the commands of that time): not the safe output's zero."""
        return [tau for t, tau in self.wrenches() if t == t_ns and np.any(tau)]

    def wait_answer(self, t_ns: int) -> np.ndarray:
        self.spin_until(lambda: self.answers(t_ns), WAIT_S, f'the command answering {t_ns}')
        return self.answers(t_ns)[0]

    def status_values(self) -> list[dict[str, str]]:
        return [{kv.key: kv.value for kv in s.values} | {'_level': s.level,
                                                          '_message': s.message}
                for m in self.statuses.messages for s in m.status]

    def wait_status(self, predicate: Callable[[dict[str, str]], bool], what: str,
                    since: int = 0) -> dict[str, str]:
        """The first /diagnostics status after the ``since``-th that satisfies it."""
        found: list[dict[str, str]] = []

        def seen() -> bool:
            found[:] = [v for v in self.status_values()[since:] if predicate(v)]
            return bool(found)
        self.spin_until(seen, WAIT_S, what, lambda: str(self.status_values()[-3:]))
        return found[0]

    def wait_state(self, state: str, since: int = 0) -> dict[str, str]:
        return self.wait_status(lambda v: v['state'] == state, f'state {state}', since)

    # --- services and parameters --------------------------------------------------------
    def service(self, srv_type: Any, name: str, request: Any) -> Any:
        key = (srv_type, name)
        if key not in self._clients:
            self._clients[key] = self.probe.create_client(srv_type, f'{self.fqn}/{name}')
        return self.call(self._clients[key], request)

    def transition(self, transition_id: int = 0, label: str = '') -> bool:
        request = ChangeState.Request()
        request.transition.id, request.transition.label = transition_id, label
        return self.service(ChangeState, 'change_state', request).success

    def lifecycle(self) -> str:
        return self.service(GetState, 'get_state', GetState.Request()).current_state.label

    def release_estop(self) -> Trigger.Response:
        return self.service(Trigger, 'release_estop', Trigger.Request())

    def reset_estimates(self) -> Trigger.Response:
        return self.service(Trigger, 'reset_estimates', Trigger.Request())

    def freeze(self, frozen: bool) -> SetBool.Response:
        return self.service(SetBool, 'freeze_adaptation', SetBool.Request(data=frozen))

    def set(self, **values: Any) -> Any:
        """The SetParametersResult of setting ``values`` at once (as ``ros2 param load``)."""
        self.spin_until(lambda: self.parameters.services_are_ready(), WAIT_S,
                        'the parameter services')
        future = self.parameters.set_parameters_atomically(
            [Parameter(k, value=v) for k, v in values.items()])
        self.spin_until(future.done, WAIT_S, 'set_parameters_atomically')
        return future.result().result

    def get(self, *names: str) -> dict[str, Any]:
        self.spin_until(lambda: self.parameters.services_are_ready(), WAIT_S,
                        'the parameter services')
        future = self.parameters.get_parameters(list(names))
        self.spin_until(future.done, WAIT_S, 'get_parameters')
        return {n: parameter_value_to_python(v)
                for n, v in zip(names, future.result().values)}
