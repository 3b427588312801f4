"""controller_node: the adaptive law between ``odom`` + ``reference`` and ``cmd_wrench``.

The rule for a command (the same in lockstep and realtime): each odometry sample is
answered at most once, with a wrench stamped with that sample's time, if and only if
  - every number in it is finite,
  - its stamp is newer than the last answered one (a repeat of the last one gets the
    same command again; an older one is dropped),
  - it is no older than ``stale_timeout`` on the node's clock, and
  - a reference window received within ``stale_timeout`` covers its stamp.
A sample that arrives before its reference waits (only the newest waits) and is answered
when the window arrives, if still fresh. Otherwise nothing is published: the actuators
never see a command computed from stale, missing or invalid data, and never NaN or inf.
The estimate is published on ``alpha_hat`` after each command, its names in the layout.
"""
from __future__ import annotations

import numpy as np
from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import Odometry
from rclpy.node import Node
from std_msgs.msg import Float64MultiArray
from trajectory_msgs.msg import MultiDOFJointTrajectory

from . import frames, qos, topics
from .controller_config import CONTROLLER_PARAMETERS, ControllerNodeConfig
from .controller_core import ControllerCore
from .messages import (alpha_hat_message, fill_wrench, odometry_state, reference_window)
from .node_main import run_node
from .reference import ReferenceWindow
from .ros_parameters import declare


class ControllerNode(Node):
    def __init__(self, **kwargs) -> None:
        super().__init__('controller', **kwargs)
        self._params = declare(self, CONTROLLER_PARAMETERS, self._on_config)
        self._ctrl = ControllerCore(self.config)
        self._windows: list[tuple[int, ReferenceWindow]] = []   # (receive ns, window), newest first
        self._pending: tuple[int, np.ndarray, np.ndarray] | None = None
        self._last_t_ns: int | None = None
        self._wrench = WrenchStamped()
        self._wrench.header.frame_id = frames.BODY_FRAME
        self.rejected = {'odom_nonfinite': 0, 'odom_out_of_order': 0, 'odom_stale': 0,
                         'reference_invalid': 0, 'command_nonfinite': 0}
        self._cmd_pub = self.create_publisher(WrenchStamped, topics.CMD_WRENCH, qos.COMMAND)
        self._alpha_pub = self.create_publisher(Float64MultiArray, topics.ALPHA_HAT,
                                                qos.ESTIMATE)
        self._ref_sub = self.create_subscription(MultiDOFJointTrajectory, topics.REFERENCE,
                                                 self._on_reference, qos.REFERENCE)
        self._odom_sub = self.create_subscription(Odometry, topics.ODOM, self._on_odom,
                                                  qos.STATE)

    @property
    def config(self) -> ControllerNodeConfig:
        return self._params.core

    @property
    def theta_hat(self) -> np.ndarray:
        return self._ctrl.theta_hat

    def _on_config(self, config: ControllerNodeConfig) -> None:
        self._ctrl.reconfigure(config)      # new gains from the next sample; estimate kept

    def _now_ns(self) -> int:
        return self.get_clock().now().nanoseconds

    def _reject(self, what: str, detail: str) -> None:
        self.rejected[what] += 1
        self.get_logger().warning(f'{what}: {detail} ({self.rejected[what]} so far)',
                                  throttle_duration_sec=1.0)

    def _on_reference(self, msg: MultiDOFJointTrajectory) -> None:
        try:
            window = reference_window(msg)
            if not all(np.all(np.isfinite(s.eta)) and np.all(np.isfinite(s.eta_dot))
                       and np.all(np.isfinite(s.eta_ddot)) for s in window.samples):
                raise ValueError('non-finite value')
        except ValueError as exc:
            self._reject('reference_invalid', str(exc))
            return
        self._windows = [(self._now_ns(), window)] + self._windows[:1]
        if self._pending is not None and window.covers(self._pending[0]):
            pending, self._pending = self._pending, None
            self._answer(*pending)

    def _on_odom(self, msg: Odometry) -> None:
        t_ns, eta, eta_dot = odometry_state(msg)
        if not (np.all(np.isfinite(eta)) and np.all(np.isfinite(eta_dot))):
            self._reject('odom_nonfinite', f'stamp {t_ns} ns')
            return
        if self._last_t_ns is not None and t_ns <= self._last_t_ns:
            if t_ns == self._last_t_ns:
                self._cmd_pub.publish(self._wrench)       # a resent sample: same answer
            else:
                self._reject('odom_out_of_order', f'stamp {t_ns} ns after {self._last_t_ns} ns')
            return
        self._pending = None
        self._answer(t_ns, eta, eta_dot)

    def _answer(self, t_ns: int, eta: np.ndarray, eta_dot: np.ndarray) -> None:
        now = self._now_ns()
        timeout = self.config.stale_timeout_ns
        if now - t_ns > timeout:
            self._reject('odom_stale', f'stamp {t_ns} ns is {(now - t_ns) / 1e9:.3f} s old')
            return
        window = next((w for rx, w in self._windows
                       if now - rx <= timeout and w.covers(t_ns)), None)
        if window is None:
            self._pending = (t_ns, eta, eta_dot)      # answered when its reference comes
            return
        tau = self._ctrl.step(t_ns, eta, eta_dot, window.sample_at(t_ns))
        self._last_t_ns = t_ns
        if not np.all(np.isfinite(tau)):
            self._reject('command_nonfinite', f'law gave {tau.tolist()} at {t_ns} ns')
            return
        self._cmd_pub.publish(fill_wrench(self._wrench, t_ns, tau))
        self._alpha_pub.publish(alpha_hat_message(self._ctrl.names, self._ctrl.theta_hat))


def main(args=None) -> None:
    run_node(ControllerNode, args)


if __name__ == '__main__':
    main()
