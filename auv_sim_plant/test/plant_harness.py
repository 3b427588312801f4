"""The plant node in-process, driven as a controller and an allocator drive it: commands
on ``cmd_wrench`` (CDR bytes, as the controller sends them) and thruster setpoints,
captures of what it publishes (odom, /clock, odom/trail, the lockstep allocation's
setpoints and achievable wrench). Nothing private of the node is touched: what it did is
read from its outputs and its public ``rejected_commands``, ``config`` and ``done``."""
from __future__ import annotations

from typing import Any, Callable, Iterator

import numpy as np
import pytest
from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import Odometry, Path
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Float64MultiArray

from auv_common.core.timebase import stamp_to_ns
from auv_common.ros import qos, topics
from auv_common.ros.messages import wrench_bytes
from auv_common.testing import WAIT_S, NodeUnderTest, record_qos
from auv_sim_plant.plant_node import PlantNode

DT_NS = 10_000_000
# under every test's parameters: nothing is sent again while a test looks (a resend is
# a test of its own), setpoints stay fresh however slow the machine
QUIET = {'resend_period': 60.0, 'command_timeout': 60.0}


class PlantUnderTest(NodeUnderTest):
    """A PlantNode with ``parameters`` (over QUIET) and the test's peers. It starts
    stepping once :meth:`connect` has made a command publisher (its start condition,
    with the odometry capture made here)."""

    def __init__(self, context: Any, **parameters: Any) -> None:
        node = PlantNode(context=context, parameter_overrides=[
            Parameter(k, value=v) for k, v in {**QUIET, **parameters}.items()])
        super().__init__(node, context)
        self.odometry = self.capture(Odometry, topics.ODOM, record_qos())
        self.clock = self.capture(Clock, topics.CLOCK, record_qos())
        self.trail = self.capture(Path, topics.ODOM_TRAIL, record_qos())
        self.setpoints_out, self.normalized, self.achievable = (
            self.capture(kind, topic, record_qos()) for kind, topic in (
                (Float64MultiArray, topics.THRUSTER_SETPOINTS),
                (Float64MultiArray, topics.THRUSTER_NORMALIZED),
                (WrenchStamped, topics.CMD_WRENCH_ACHIEVABLE)))
        self._commands = None
        self._setpoints = None

    def connect(self) -> None:
        """The controller's command publisher: the plant starts (t = 0 goes out)."""
        self._commands = self.publisher(WrenchStamped, topics.CMD_WRENCH, qos.COMMAND)

    def command(self, t_ns: int, tau=(20.0, 0.0, 0.0, 0.0),
                frame: str = 'base_link_frd') -> None:
        """A body wrench [X, Y, Z, N] (FRD values, written in ``frame``'s convention)
        stamped ``t_ns``, as CDR bytes."""
        self.send_command(wrench_bytes(t_ns, np.array(tau, float), frame))

    def send_command(self, msg: WrenchStamped | bytes) -> None:
        self._commands.publish(msg)

    def setpoints(self, values) -> None:
        """Thruster setpoints (N), as allocator_node sends them."""
        if self._setpoints is None:         # the plant's subscription and the capture's
            self._setpoints = self.publisher(Float64MultiArray, topics.THRUSTER_SETPOINTS,
                                             qos.COMMAND, subscribers=2)
        self._setpoints.publish(Float64MultiArray(data=[float(v) for v in values]))

    def stamps(self) -> list[int]:
        """The stamp of every odometry message so far."""
        return [stamp_to_ns(m.header.stamp) for m in self.odometry.messages]

    def clocks(self) -> list[int]:
        """Every /clock time so far."""
        return [stamp_to_ns(m.clock) for m in self.clock.messages]

    def sample(self, t_ns: int) -> Odometry:
        """The first odometry sample stamped ``t_ns`` (waited for)."""
        self.spin_until(lambda: t_ns in self.stamps(), WAIT_S, f'odometry stamped {t_ns}',
                        lambda: f'stamps so far: {self.stamps()[-5:]}')
        return self.odometry.messages[self.stamps().index(t_ns)]

    def wait_rejected(self, n: int) -> None:
        """Until the node has refused ``n`` commands or setpoints in all."""
        self.spin_until(lambda: self.node.rejected_commands >= n, WAIT_S,
                        f'{n} refused commands', lambda: f'{self.node.rejected_commands}')


@pytest.fixture
def make_plant(ros_context: Any) -> Iterator[Callable[..., PlantUnderTest]]:
    """Makes PlantUnderTest nodes on the test's context; closes each after the test."""
    made: list[PlantUnderTest] = []

    def make(**parameters: Any) -> PlantUnderTest:
        made.append(PlantUnderTest(ros_context, **parameters))
        return made[-1]
    yield make
    for p in made:
        p.close()
