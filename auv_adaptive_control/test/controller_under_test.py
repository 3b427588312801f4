"""A controller node of the test process driven through its topics and services: its
inputs published by a probe node on the same context (each message waited for until
the controller has taken it), its outputs captured as a subscriber gets them."""
import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import Odometry
from rclpy.parameter import Parameter
from rclpy.serialization import serialize_message
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import Trigger
from trajectory_msgs.msg import MultiDOFJointTrajectory

from auv_adaptive_control.controller_node import ControllerNode
from auv_common.ros import qos
from auv_common.ros.messages import wrench_vector
from auv_common.testing import NodeUnderTest

WAIT_S = 10.0
# on sim time, configured and activated at once, fed at once (the e-stop listen window
# has its own test)
ACTIVE = [Parameter('use_sim_time', value=True), Parameter('autostart', value=True),
          Parameter('estop_listen', value=0.0)]


class Loop:
    """The controller under test and the probe's publishers, captures and clients."""

    def __init__(self, context, overrides=()) -> None:
        self.node = ControllerNode(context=context,
                                   parameter_overrides=[*ACTIVE, *overrides])
        self.nut = NodeUnderTest(self.node, context)
        probe = self.nut.probe
        self.commands = self.nut.capture(WrenchStamped, 'cmd_wrench', qos.COMMAND)
        self.estimates = self.nut.capture(Float64MultiArray, 'alpha_hat', qos.ESTIMATE)
        self.diagnostics = self.nut.capture(DiagnosticArray, '/diagnostics', 10)
        self._odom = probe.create_publisher(Odometry, 'odom', 10)
        self._ref = probe.create_publisher(MultiDOFJointTrajectory, 'reference', 10)
        self._accept = probe.create_client(Trigger, 'controller/accept_navigation')
        self.nut.spin_until(lambda: self._odom.get_subscription_count() > 0
                            and self._ref.get_subscription_count() > 0, WAIT_S,
                            'the controller subscribed to odom and reference')

    def close(self) -> None:
        self.nut.close()

    def at(self, t_ns: int) -> None:
        self.node.get_clock().set_ros_time_override(rclpy.time.Time(nanoseconds=t_ns))

    def _send(self, pub, what: str, msg, raw: bool) -> None:
        before = self.node.admission.received[what]
        pub.publish(serialize_message(msg) if raw else msg)
        self.nut.spin_until(lambda: self.node.admission.received[what] > before, WAIT_S,
                            f'the controller to take the {what}')

    def odom(self, msg, raw: bool = False) -> None:
        """Publish one odometry message; return once the controller has taken it."""
        self._send(self._odom, 'odometry', msg, raw)

    def ref(self, msg, raw: bool = False) -> None:
        self._send(self._ref, 'reference', msg, raw)

    def answers(self, t_ns: int) -> list[WrenchStamped]:
        return [m for m in self.commands.messages if wrench_vector(m)[0] == t_ns]

    def answer(self, t_ns: int) -> np.ndarray:
        """The wrench answering the sample stamped ``t_ns`` (waits for it)."""
        self.nut.spin_until(lambda: self.answers(t_ns), WAIT_S, f'the answer to {t_ns} ns',
                            lambda: f'{self.node.state}: {self.node.reason}')
        return wrench_vector(self.answers(t_ns)[0])[1]

    def zero_since(self, n: int) -> None:
        """Until a zero wrench comes after the first ``n`` commands."""
        self.nut.spin_until(lambda: any(not np.any(wrench_vector(m)[1])
                                        for m in self.commands.messages[n:]), WAIT_S,
                            'a zero wrench')

    def status(self, predicate, what: str) -> DiagnosticStatus:
        def found():
            return [s for a in self.diagnostics.messages for s in a.status if predicate(s)]
        self.nut.spin_until(found, WAIT_S, what)
        return found()[0]

    def accept_navigation(self) -> Trigger.Response:
        return self.nut.call(self._accept, Trigger.Request())
