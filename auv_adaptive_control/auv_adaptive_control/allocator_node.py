"""allocator_node: ``cmd_wrench`` -> per-thruster setpoints (allocation.py).

Publishes, stamped like the command: ``thrusters/setpoints`` (Float64MultiArray, N per
thruster, the thruster names in the layout's one dimension label, comma-separated),
``thrusters/normalized`` (the same in [-1, 1], for drivers that take those) and
``cmd_wrench/achievable`` (WrenchStamped, in the command's frame: what the thrusters
actually give, so the controller can tell which axes are saturated), and with
``thruster_topic_pattern`` each thruster's force alone (std_msgs/Float64, N, no stamp:
one topic per thruster, as Gazebo's thruster plugin and BlueROV2 descriptions take it).

A thruster whose own topic has no subscriber gives nothing: the achievable wrench leaves
it out (so the controller does not adapt on the axes it serves while the driver is not
listening), with a throttled warning naming the topics.

Zero thrust, with a throttled warning, for a command that is absurd (non-finite, beyond
``max_wrench``, no frame_id), stamped more than ``command_timeout`` before the node's
clock, and while no command has arrived for ``command_timeout`` (checked at 10 Hz on a
steady timer, so a stopped publisher cannot leave thrusters running).
"""
from __future__ import annotations

import numpy as np
import rclpy
from geometry_msgs.msg import WrenchStamped
from rclpy.node import Node
from std_msgs.msg import Float64, Float64MultiArray

from auv_common.core import frames
from auv_common.core.timebase import ns_to_stamp, stamp_to_ns
from auv_common.ros import qos, topics
from auv_common.ros.messages import alpha_hat_message as labelled
from auv_common.ros.messages import fill_wrench6, wrench6_of
from auv_common.ros.node_main import run_node
from auv_common.ros.ros_parameters import declare

from .allocator_config import ALLOCATOR_PARAMETERS, AllocatorNodeConfig

SETPOINTS = topics.THRUSTER_SETPOINTS
NORMALIZED = topics.THRUSTER_NORMALIZED
ACHIEVABLE = topics.CMD_WRENCH_ACHIEVABLE
REJECTIONS = ('absurd', 'stale')


class AllocatorNode(Node):
    def __init__(self, **kwargs) -> None:
        super().__init__('allocator', **kwargs)
        self._params = declare(self, ALLOCATOR_PARAMETERS)
        self.rejected = dict.fromkeys(REJECTIONS, 0)
        self._names = self.config.allocator.layout.names
        self._last_wall: float | None = None     # steady s of the last command taken
        self._frame_id = frames.BODY_FRAME
        self._setpoint_pub = self.create_publisher(Float64MultiArray, SETPOINTS, qos.COMMAND)
        self._normalized_pub = self.create_publisher(Float64MultiArray, NORMALIZED,
                                                     qos.COMMAND)
        self._achievable_pub = self.create_publisher(WrenchStamped, ACHIEVABLE, qos.COMMAND)
        self._thruster_pubs = [self.create_publisher(Float64, topic, qos.COMMAND)
                               for topic in self.config.thruster_topics]
        self._thrust = Float64()
        self.create_subscription(WrenchStamped, topics.CMD_WRENCH, self._on_cmd,
                                 qos.subscription(qos.COMMAND, 'reliable'))
        self._wall = rclpy.clock.Clock(clock_type=rclpy.clock.ClockType.STEADY_TIME)
        self._zeroed = True
        self.create_timer(0.1, self._on_tick, clock=self._wall)

    @property
    def config(self) -> AllocatorNodeConfig:
        return self._params.core

    def _reject(self, what: str, detail: str) -> None:
        self.rejected[what] += 1
        self.get_logger().warning(f'{detail}: zero thrust ({self.rejected[what]} so far)',
                                  throttle_duration_sec=1.0)

    def _problem(self, msg: WrenchStamped, wrench6: np.ndarray) -> tuple[str, str] | None:
        if not np.all(np.isfinite(wrench6)):
            return 'absurd', f'a non-finite command {wrench6.tolist()}'
        if np.max(np.abs(wrench6)) > self.config.max_wrench:
            return 'absurd', (f'a command {wrench6.tolist()} beyond max_wrench '
                              f'{self.config.max_wrench:g}')
        if not msg.header.frame_id:
            return 'absurd', 'a command with an empty frame_id'
        age = (self.get_clock().now().nanoseconds - stamp_to_ns(msg.header.stamp)) / 1e9
        if age > self.config.command_timeout:
            return 'stale', f'a command {age:.3f} s old'
        return None

    def _on_cmd(self, msg: WrenchStamped) -> None:
        wrench6 = wrench6_of(msg)
        problem = self._problem(msg, wrench6)
        if problem:
            self._reject(*problem)
            wrench6 = np.zeros(6)
        else:
            self._last_wall = self._wall.now().nanoseconds / 1e9
            self._frame_id = msg.header.frame_id
        self._publish(stamp_to_ns(msg.header.stamp), wrench6)

    def _on_tick(self) -> None:
        now = self._wall.now().nanoseconds / 1e9
        silent = self._last_wall is None or now - self._last_wall > self.config.command_timeout
        if silent and self._last_wall is not None:
            if not self._zeroed:
                self.get_logger().warning(f'no command for {self.config.command_timeout} s: '
                                          'zero thrust', throttle_duration_sec=1.0)
            self._publish(self.get_clock().now().nanoseconds, np.zeros(6))

    def _publish(self, t_ns: int, wrench6: np.ndarray) -> None:
        result = self.config.allocator.allocate(wrench6)
        self._zeroed = not np.any(result.forces)
        self._setpoint_pub.publish(labelled(self._names, result.forces))
        self._normalized_pub.publish(labelled(self._names, result.normalized))
        for pub, force in zip(self._thruster_pubs, result.forces):
            self._thrust.data = float(force)
            pub.publish(self._thrust)
        out = WrenchStamped()
        out.header.frame_id = self._frame_id
        ns_to_stamp(t_ns, out.header.stamp)
        self._achievable_pub.publish(fill_wrench6(out, self._delivered(result)))

    def _delivered(self, result) -> np.ndarray:
        """The wrench of the forces that reach a subscriber: with thruster topics, a
        thruster whose topic nobody takes gives nothing."""
        if not self._thruster_pubs:
            return result.achieved
        unheard = [i for i, pub in enumerate(self._thruster_pubs)
                   if pub.get_subscription_count() == 0]
        if not unheard:
            return result.achieved
        self.get_logger().warning(
            f'{len(unheard)} of {len(self._thruster_pubs)} thruster topics have no '
            f'subscriber (first: {self._thruster_pubs[unheard[0]].topic_name}): their '
            'forces reach nothing; the achievable wrench leaves them out',
            throttle_duration_sec=5.0)
        forces = np.array(result.forces, dtype=float)
        forces[unheard] = 0.0
        return self.config.allocator.b_full @ forces


def main(args=None) -> None:
    run_node(AllocatorNode, args)


if __name__ == '__main__':
    main()
