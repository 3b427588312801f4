"""trajectory_node: publishes the desired pose, twist and acceleration in timed windows.

Each message on ``reference`` (trajectory_msgs/MultiDOFJointTrajectory) is a window of
``horizon_steps`` samples spaced ``dt`` from its header stamp, so the controller always
holds the sample for the odometry it is answering, and one stamp ties pose, twist and
acceleration together. ``reference/pose`` repeats the window's first pose for viewers.

Timing: with ``use_sim_time`` the node follows ``/clock`` (reliable subscription, so no
tick is missed in lockstep) and publishes a new window whenever the clock enters the
second half of the current one; trajectory time is ROS time. Without sim time it
publishes on a wall timer at half-window intervals, and trajectory time starts when the
node starts.
"""
from __future__ import annotations

from geometry_msgs.msg import PoseStamped
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from trajectory_msgs.msg import MultiDOFJointTrajectory

from auv_adaptive_control import qos, topics
from auv_adaptive_control.node_main import run_node
from auv_adaptive_control.messages import fill_pose, reference_message
from auv_adaptive_control.ros_parameters import declare
from auv_adaptive_control.timebase import seconds, stamp_to_ns

from .config import TRAJECTORY_PARAMETERS, TrajectoryNodeConfig
from .trajectories import sample


class TrajectoryNode(Node):
    def __init__(self, **kwargs) -> None:
        super().__init__('trajectory', **kwargs)
        self._params = declare(self, TRAJECTORY_PARAMETERS, self._on_config)
        self._ref_pub = self.create_publisher(MultiDOFJointTrajectory, topics.REFERENCE,
                                              qos.REFERENCE)
        self._pose_pub = self.create_publisher(PoseStamped, topics.REFERENCE_POSE,
                                               qos.REFERENCE)
        self._pose_msg = PoseStamped()
        self._window_end_ns: int | None = None
        self._t_start_ns = 0
        if self.get_parameter('use_sim_time').value:
            self._clock_sub = self.create_subscription(Clock, topics.CLOCK, self._on_clock,
                                                       qos.CLOCK)
        else:
            self._t_start_ns = self.get_clock().now().nanoseconds
            self._timer = self.create_timer(self._republish_period(), self._on_timer)

    @property
    def config(self) -> TrajectoryNodeConfig:
        return self._params.core

    def _republish_period(self) -> float:
        return seconds(self.config.dt_ns * (self.config.horizon_steps // 2))

    def _on_config(self, _config: TrajectoryNodeConfig) -> None:
        self._window_end_ns = None      # the next tick publishes a window of the new config

    def _on_clock(self, msg: Clock) -> None:
        self.publish_window(stamp_to_ns(msg.clock))

    def _on_timer(self) -> None:
        self.publish_window(self.get_clock().now().nanoseconds, force=True)

    def publish_window(self, now_ns: int, force: bool = False) -> None:
        """Publish the window starting at ``now_ns`` (rounded down to the dt grid) if the
        current one ends within half a horizon, or ``force``."""
        cfg = self.config
        half = cfg.dt_ns * (cfg.horizon_steps // 2)
        if not force and self._window_end_ns is not None and now_ns + half <= self._window_end_ns:
            return
        rel0 = (now_ns - self._t_start_ns) // cfg.dt_ns * cfg.dt_ns
        t0 = self._t_start_ns + rel0
        samples = [sample(cfg.trajectory, seconds(rel0 + i * cfg.dt_ns))
                   for i in range(cfg.horizon_steps)]
        self._ref_pub.publish(reference_message(t0, cfg.dt_ns, samples, cfg.frame_id))
        self._pose_msg.header.frame_id = cfg.frame_id
        self._pose_pub.publish(fill_pose(self._pose_msg, t0, samples[0].eta))
        self._window_end_ns = t0 + (cfg.horizon_steps - 1) * cfg.dt_ns


def main(args=None) -> None:
    run_node(TrajectoryNode, args)


if __name__ == '__main__':
    main()
