"""The controller node in-process, driven as other processes drive it: through its topics
(odometry, reference, e-stop, /clock, the allocator's achievable wrench), its services
(the lifecycle's, ``~/release_estop``, ``~/reset_estimates``, ``~/freeze_adaptation``,
``~/accept_navigation``) and its parameter services, with captures of what it publishes
(cmd_wrench, alpha_hat, /diagnostics, ``~/transition_event``). Nothing private of the
node is touched: an input is waited for until the node's public ``admission.received``
counter says it has taken it, and what it did is read from its outputs and its public
``state``, ``reason`` and ``rejected`` (what /diagnostics reports)."""
from __future__ import annotations

import math
from typing import Any

import numpy as np
from geometry_msgs.msg import WrenchStamped
from lifecycle_msgs.msg import TransitionEvent
from nav_msgs.msg import Odometry
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile
from rclpy.serialization import serialize_message
from std_msgs.msg import Bool, Float64MultiArray
from std_srvs.srv import SetBool, Trigger
from trajectory_msgs.msg import MultiDOFJointTrajectory

from auv_adaptive_control.controller_node import ControllerNode
from auv_common.core import frames
from auv_common.core.reference import ReferenceSample
from auv_common.ros import qos
from auv_common.ros.messages import fill_odometry, reference_message, wrench_vector
from auv_common.testing import WAIT_S, NodeUnderTest, record_qos

DT = 10_000_000
# a node clock this far behind a sample's stamp: a safe-output zero (stamped with the
# clock) never carries the stamp of a sample, so every wrench of that stamp answers it
LAG = 1_000_000
HOME = (0.0, 9.0, 9.0, 1.0)
DRIVER = QoSProfile(depth=10)                  # create_publisher(T, topic, 10)
# under every test's parameters: sim time, commanding at once, no e-stop listen window
# (the window has its own test)
ACTIVE = {'use_sim_time': True, 'autostart': True, 'estop_listen': 0.0}
# the paper's law as printed and its (unreached) limits, so that the numbers can be
# compared with the bare law and nothing clips
PAPER = {'saturation_preset': 'paper', 'adaptation': 'none'}


def samples(n: int, psi: float = math.pi / 3, velocity=(0.1, 0.0, 0.0, 0.0),
            acceleration=(0.0, 0.0, 0.0, 0.0), x0: float = 0.0) -> list[ReferenceSample]:
    """A window's points every DT from (x0, 10, 10, psi), moving as its rates say."""
    v, a = np.array(velocity, float), np.array(acceleration, float)
    start = np.array([x0, 10.0, 10.0, psi])
    out = []
    for i in range(n):
        t = i * DT / 1e9
        out.append(ReferenceSample(start + v * t + 0.5 * a * t * t, v + a * t, a.copy()))
    return out


def odometry(t_ns: int, eta=HOME, nu=(0.0, 0.0, 0.0, 0.0), frame: str = frames.WORLD_FRAME,
             child: str = frames.BODY_FRAME) -> Odometry:
    """Odometry stamped ``t_ns`` of the NED/FRD state ``eta``, ``nu``, written in the
    convention of ``frame`` and ``child`` (fill_odometry converts)."""
    msg = Odometry()
    msg.header.frame_id, msg.child_frame_id = frame, child
    return fill_odometry(msg, t_ns, np.array(eta, float), np.array(nu, float))


class ControllerUnderTest(NodeUnderTest):
    """A ControllerNode with ``parameters`` (name -> value, over ACTIVE) and the test's
    peers on its context; its odometry and reference come from publishers with
    ``driver_qos``."""

    def __init__(self, context: Any, parameters: dict[str, Any] | None = None,
                 driver_qos: QoSProfile = DRIVER) -> None:
        node = ControllerNode(context=context, parameter_overrides=[
            Parameter(k, value=v) for k, v in {**ACTIVE, **(parameters or {})}.items()])
        super().__init__(node, context)
        self.commands = self.capture(WrenchStamped, 'cmd_wrench', record_qos())
        self.estimates = self.capture(Float64MultiArray, 'alpha_hat', record_qos())
        self.events = self.capture(TransitionEvent, f'{self.fqn}/transition_event',
                                   qos.LIFECYCLE_EVENTS)
        self.watch_diagnostics('adaptive control')
        self._odometry = self.publisher(Odometry, 'odom', driver_qos)
        self._reference = self.publisher(MultiDOFJointTrajectory, 'reference', driver_qos)
        self._achievable = self.publisher(WrenchStamped, 'cmd_wrench/achievable', DRIVER)
        self._estop: dict[bool, Any] = {}

    # --- inputs -------------------------------------------------------------------------
    def send_odometry(self, msg: Odometry, raw: bool = False) -> None:
        """Publish ``msg`` (as CDR bytes if ``raw``); return once the node has taken it."""
        self._send(self._odometry, 'odometry', msg, raw)

    def send_reference(self, msg: MultiDOFJointTrajectory, raw: bool = False) -> None:
        self._send(self._reference, 'reference', msg, raw)

    def odom(self, t_ns: int, **kw: Any) -> None:
        """Odometry stamped ``t_ns`` (:func:`odometry`'s keywords), taken by the node."""
        self.send_odometry(odometry(t_ns, **kw))

    def reference(self, t_ns: int, n: int = 100, frame: str = frames.WORLD_FRAME,
                  window: list[ReferenceSample] | None = None) -> None:
        """A window from ``t_ns`` (``n`` :func:`samples`, or ``window``), taken."""
        self.send_reference(reference_message(t_ns, DT, window or samples(n), frame))

    def _send(self, publisher: Any, what: str, msg: Any, raw: bool) -> None:
        received = self.node.admission.received
        before = received[what]
        publisher.publish(serialize_message(msg) if raw else msg)
        self.spin_until(lambda: received[what] > before, WAIT_S,
                        f'the controller to take the {what}')

    def achievable(self, t_ns: int, tau) -> None:
        """The allocator's achievable wrench for the command stamped ``t_ns``."""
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
            pub = self._estop[latched] = self.publisher(
                Bool, 'estop', qos.ESTOP_LATCHED if latched else DRIVER)
        pub.publish(Bool(data=value))

    # --- what it says -------------------------------------------------------------------
    def wrenches(self) -> list[tuple[int, np.ndarray]]:
        """(stamp, [X, Y, Z, N]) of every cmd_wrench so far."""
        return [wrench_vector(m) for m in self.commands.messages]

    def answers(self, t_ns: int) -> list[np.ndarray]:
        """Every wrench stamped ``t_ns``: with the node clock LAG behind the samples,
        the answers to the odometry of that stamp."""
        return [tau for t, tau in self.wrenches() if t == t_ns]

    def law_commands(self, t_ns: int) -> list[np.ndarray]:
        """The non-zero wrenches stamped ``t_ns``: the law's, where the node clock reads
        ``t_ns`` too (a safe-output zero may carry that stamp then)."""
        return [tau for tau in self.answers(t_ns) if np.any(tau)]

    def wait_answer(self, t_ns: int) -> np.ndarray:
        """The first wrench stamped ``t_ns`` (see :meth:`answers`)."""
        self.spin_until(lambda: self.answers(t_ns), WAIT_S, f'the answer to {t_ns} ns',
                        lambda: f'{self.node.state}: {self.node.reason}')
        return self.answers(t_ns)[0]

    def wait_command(self, t_ns: int) -> np.ndarray:
        """The first non-zero wrench stamped ``t_ns`` (see :meth:`law_commands`)."""
        self.spin_until(lambda: self.law_commands(t_ns), WAIT_S,
                        f'the command answering {t_ns} ns',
                        lambda: f'{self.node.state}: {self.node.reason}')
        return self.law_commands(t_ns)[0]

    def wait_zero_after(self, n: int) -> None:
        """Until a zero wrench comes after the first ``n`` commands."""
        self.spin_until(lambda: any(not np.any(tau) for _, tau in self.wrenches()[n:]),
                        WAIT_S, 'a zero wrench')

    # --- its services ---------------------------------------------------------------------
    def release_estop(self) -> Trigger.Response:
        return self.service(Trigger, 'release_estop', Trigger.Request())

    def reset_estimates(self) -> Trigger.Response:
        return self.service(Trigger, 'reset_estimates', Trigger.Request())

    def freeze(self, frozen: bool) -> SetBool.Response:
        return self.service(SetBool, 'freeze_adaptation', SetBool.Request(data=frozen))

    def accept_navigation(self) -> Trigger.Response:
        return self.service(Trigger, 'accept_navigation', Trigger.Request())
