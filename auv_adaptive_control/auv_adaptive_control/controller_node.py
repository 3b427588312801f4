"""controller_node: the control law between ``odom`` + ``reference`` and ``cmd_wrench``.

The rule for a command (the same in lockstep and realtime): each odometry sample is
answered at most once, with a wrench stamped with that sample's time, if and only if
  - it passes the input checks (finite, unit quaternion, accepted frame id, no jump),
  - its stamp is newer than the last answered one (a repeat of the last one gets the
    same command again; a slightly older one is dropped; one more than 2 x
    ``stale_timeout`` older, or any after a watchdog trip, means the source restarted:
    a new time history begins, the estimate is kept),
  - it is no older than ``stale_timeout`` on the node's clock,
  - a reference window received within ``stale_timeout`` covers its stamp, and
  - the e-stop is released.
A sample that arrives before its reference waits (only the newest waits) and is answered
when the window arrives, if still fresh. Nothing derived from stale, missing or invalid
data reaches the actuators, and never NaN or inf; a law output beyond the saturation
limits is clipped.

Safety: a watchdog trips when odometry or reference stop arriving for
``watchdog_timeout`` on the node's clock (ROS time: the wall clock on a vehicle, sim
time in simulation, so a stalled lockstep simulation is not mistaken for lost data and
stays deterministic; it is checked at 10 Hz on a steady timer); while tripped, or while
``estop`` (std_msgs/Bool, latched) is true, adaptation is frozen and ``watchdog_action``
applies (zero wrench at 10 Hz, or nothing). Services ``~/reset_estimates`` (Trigger) and
``~/freeze_adaptation`` (SetBool). Status on ``/diagnostics`` at 1 Hz. Frames: odometry
in NED/FRD or REP-103 ENU/FLU, converted at the boundary (frames.py); the wrench goes
out in the body frame convention of the odometry's child frame.
"""
from __future__ import annotations

import math

import rclpy

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import Odometry
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import Bool, Float64MultiArray
from std_srvs.srv import SetBool, Trigger
from trajectory_msgs.msg import MultiDOFJointTrajectory

from . import frames, qos, topics
from .controller_config import CONTROLLER_PARAMETERS, ControllerNodeConfig
from .controller_core import ControllerCore
from .messages import (alpha_hat_bytes, odometry_fields, odometry_fields_ned,
                       reference_window, wrench_bytes)
from .node_main import run_node, wait_for_acks
from .reference import ReferenceWindow
from .ros_parameters import declare
from .safety import Watchdog, jump_problem, odometry_problem

# e-stop is latched: a late-joining controller still sees the last state
ESTOP_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                       durability=DurabilityPolicy.TRANSIENT_LOCAL)
REJECTIONS = ('odom_invalid', 'odom_frame', 'odom_jump', 'odom_out_of_order', 'odom_stale',
              'reference_invalid', 'command_nonfinite')


class ControllerNode(Node):
    def __init__(self, **kwargs) -> None:
        super().__init__('controller', **kwargs)
        self._params = declare(self, CONTROLLER_PARAMETERS, self._on_config)
        self._ctrl = ControllerCore(self.config)
        self._alpha_label = ','.join(self._ctrl.names)     # alpha_hat's layout label
        self._windows: list[tuple[int, ReferenceWindow]] = []   # (receive ns, window), newest first
        self._pending: tuple[int, list[float], tuple[float, ...]] | None = None
        self._last_t_ns: int | None = None
        self._last_position: tuple[float, ...] | None = None
        # commands and estimates go out as CDR bytes (cdr.py): the loop's critical path
        self._wrench_frame = frames.BODY_FRAME
        self._last_command: bytes | None = None
        self.rejected = dict.fromkeys(REJECTIONS, 0)
        self.estop = False
        self.freeze_requested = False
        self._watchdog = Watchdog(self.config.watchdog_timeout)
        self._watchdog_reason = 'waiting for the first command'
        self._cmd_pub = self.create_publisher(WrenchStamped, topics.CMD_WRENCH, qos.COMMAND)
        self._alpha_pub = self.create_publisher(Float64MultiArray, topics.ALPHA_HAT,
                                                qos.ESTIMATE)
        self._diag_pub = self.create_publisher(DiagnosticArray, '/diagnostics', 10)
        # raw: the window's bytes are parsed by cdr.py, ~20x faster than rclpy's
        # deserialisation of its ~500 objects (a 500 Hz cycle lost at every window)
        self._ref_sub = self.create_subscription(MultiDOFJointTrajectory, topics.REFERENCE,
                                                 self._on_reference, qos.REFERENCE, raw=True)
        odom_qos = qos.subscription(qos.STATE_NEWEST, self.config.loop_reliability)
        self._odom_sub = self.create_subscription(Odometry, topics.ODOM, self._on_odom,
                                                  odom_qos, raw=True)
        self._estop_sub = self.create_subscription(Bool, 'estop', self._on_estop, ESTOP_QOS)
        self.create_service(Trigger, '~/reset_estimates', self._on_reset)
        self.create_service(SetBool, '~/freeze_adaptation', self._on_freeze)
        # steady timers: they must fire even when sim time stands still
        self._wall = rclpy.clock.Clock(clock_type=rclpy.clock.ClockType.STEADY_TIME)
        self.create_timer(0.1, self._on_watchdog_tick, clock=self._wall)
        self.create_timer(1.0, self._publish_diagnostics, clock=self._wall)

    @property
    def config(self) -> ControllerNodeConfig:
        return self._params.core

    @property
    def theta_hat(self) -> np.ndarray:
        return self._ctrl.theta_hat

    @property
    def mode(self) -> str:
        if self.estop:
            return 'estop'
        if self._watchdog.tripped:
            return 'watchdog'
        return 'running' if self._last_t_ns is not None else 'waiting'

    # --- configuration and services ---------------------------------------------------
    def _on_config(self, config: ControllerNodeConfig) -> None:
        self._ctrl.reconfigure(config)      # new gains from the next sample; estimate kept
        self._alpha_label = ','.join(self._ctrl.names)
        self._watchdog.timeout_s = config.watchdog_timeout

    def _update_freeze(self) -> None:
        self._ctrl.frozen = self.estop or self._watchdog.tripped or self.freeze_requested

    def _on_reset(self, _request, response):
        self._ctrl.reset_estimates()
        response.success, response.message = True, 'estimates reset to their initial values'
        self.get_logger().info(response.message)
        return response

    def _on_freeze(self, request, response):
        self.freeze_requested = bool(request.data)
        self._update_freeze()
        response.success = True
        response.message = 'adaptation ' + ('frozen' if request.data else 'unfrozen')
        self.get_logger().info(response.message)
        return response

    def _on_estop(self, msg: Bool) -> None:
        if bool(msg.data) != self.estop:
            self.estop = bool(msg.data)
            self.get_logger().warning(f'e-stop {"ENGAGED" if self.estop else "released"}')
            self._update_freeze()
            if self.estop:
                self._safe_output()

    # --- inputs -------------------------------------------------------------------------
    def _now_ns(self) -> int:
        return self.get_clock().now().nanoseconds

    def _reject(self, what: str, detail: str) -> None:
        self.rejected[what] += 1
        self.get_logger().warning(f'{what}: {detail} ({self.rejected[what]} so far)',
                                  throttle_duration_sec=1.0)

    def _on_reference(self, msg: MultiDOFJointTrajectory | bytes) -> None:
        """A reference window: CDR bytes from the raw subscription (or a message)."""
        try:
            window = reference_window(msg)
        except ValueError as exc:
            self._reject('reference_invalid', str(exc))
            return
        self._watchdog.feed_reference(self._now_ns() / 1e9)
        self._windows = [(self._now_ns(), window)] + self._windows[:1]
        if self._pending is not None and window.covers(self._pending[0]):
            pending, self._pending = self._pending, None
            self._answer(*pending)

    def _on_odom(self, msg: Odometry | bytes) -> None:
        """Odometry: CDR bytes from the raw subscription (or a message)."""
        try:
            odom = odometry_fields(msg)
        except ValueError as exc:
            self._reject('odom_invalid', str(exc))
            return
        if odom.frame_id not in self.config.odom_frame_ids:
            self._reject('odom_frame', f'frame_id {odom.frame_id!r} not in '
                         f'{list(self.config.odom_frame_ids)}')
            return
        problem = odometry_problem(odom.position, odom.orientation, odom.linear, odom.angular)
        if problem:                     # checked as sent, before any frame conversion
            self._reject('odom_invalid', problem)
            return
        position, orientation, linear, angular = odometry_fields_ned(odom)
        t_ns = odom.stamp_ns
        if self._last_t_ns is not None and t_ns <= self._last_t_ns:
            # a source restarted (time far back: a new plant or a replayed log) or the
            # watchdog had tripped: start a new time history, keep the estimate
            restarted = self._last_t_ns - t_ns > 2 * self.config.stale_timeout_ns
            if self._watchdog.tripped or restarted:
                self.get_logger().warning('odometry time went back after an outage: '
                                          'starting a new time history')
                self._last_t_ns = self._last_position = None
                self._ctrl.restart_time()
            elif t_ns == self._last_t_ns:
                if not (self.estop or self._watchdog.tripped) and self._last_command:
                    self._cmd_pub.publish(self._last_command)   # a resent sample: same answer
                return
            else:
                self._reject('odom_out_of_order', f'stamp {t_ns} ns after {self._last_t_ns} ns')
                return
        dt = 0.0 if self._last_t_ns is None else (t_ns - self._last_t_ns) / 1e9
        jump = jump_problem(self._last_position, position, dt, self.config.max_speed)
        if jump:
            self._reject('odom_jump', jump)
            return
        now = self._now_ns()
        self._watchdog.feed_odom(now / 1e9)
        self._wrench_frame = odom.child_frame_id or frames.BODY_FRAME
        eta, eta_dot = frames.state_values_from_odometry(position, orientation, linear, angular)
        self._pending = None
        self._answer(t_ns, eta, eta_dot, position, now)

    def _answer(self, t_ns: int, eta: list[float], eta_dot: tuple[float, ...],
                position: tuple[float, ...] | None = None, now: int | None = None) -> None:
        now = self._now_ns() if now is None else now
        timeout = self.config.stale_timeout_ns
        if now - t_ns > timeout:
            self._reject('odom_stale', f'stamp {t_ns} ns is {(now - t_ns) / 1e9:.3f} s old')
            return
        window = next((w for rx, w in self._windows
                       if now - rx <= timeout and w.covers(t_ns)), None)
        if window is None:
            self._pending = (t_ns, eta, eta_dot)      # answered when its reference comes
            return
        if self.estop:
            return
        tau = self._ctrl.step_values(t_ns, eta, eta_dot, window.values_at(t_ns))
        self._last_t_ns = t_ns
        self._last_position = tuple(eta[:3]) if position is None else position
        if not all(map(math.isfinite, tau)):
            self._reject('command_nonfinite', f'law gave {tau} at {t_ns} ns')
            return
        self._last_command = wrench_bytes(t_ns, tau, self._wrench_frame)
        self._cmd_pub.publish(self._last_command)
        self._watchdog.armed = True
        self._alpha_pub.publish(alpha_hat_bytes(self._alpha_label,
                                                self._ctrl.theta_hat.tolist()))

    # --- watchdog, safe output, diagnostics -------------------------------------------
    def _safe_output(self) -> None:
        """Zero wrench (watchdog_action zero), stamped with the last answered state: it
        is no answer to a new state, so a lockstep plant waiting for one ignores it,
        while a vehicle driver applies the newest command it receives."""
        if self.config.watchdog_action == 'zero' and self._last_t_ns is not None:
            self._cmd_pub.publish(wrench_bytes(self._last_t_ns, np.zeros(4),
                                               self._wrench_frame))

    def _on_watchdog_tick(self) -> None:
        was = self._watchdog.tripped
        tripped, reason = self._watchdog.check(self._now_ns() / 1e9)
        self._watchdog_reason = reason
        if tripped != was:
            if tripped:     # rclpy wants one severity per call site
                self.get_logger().error(f'watchdog TRIPPED: {reason}')
            else:
                self.get_logger().info(f'watchdog cleared: {reason}')
            self._update_freeze()
        if tripped or self.estop:
            self._safe_output()

    def _publish_diagnostics(self) -> None:
        status = DiagnosticStatus(name=f'{self.get_fully_qualified_name()}: adaptive control',
                                  hardware_id='auv')
        mode = self.mode
        status.level = (DiagnosticStatus.ERROR if mode in ('estop', 'watchdog') else
                        DiagnosticStatus.WARN if mode == 'waiting' or any(self.rejected.values())
                        else DiagnosticStatus.OK)
        status.message = f'{mode}: {self._watchdog_reason}'
        values = {'mode': mode, 'law': self.config.law_name,
                  'watchdog': 'tripped' if self._watchdog.tripped else 'ok',
                  'adaptation_frozen': str(self._ctrl.frozen).lower(),
                  'saturated_axes': ','.join(a for a, s in zip('XYZN', self._ctrl.saturated) if s),
                  'estimates_in_bounds': str(self._ctrl.estimates_in_bounds()).lower(),
                  **{f'rejected_{k}': str(v) for k, v in self.rejected.items()}}
        status.values = [KeyValue(key=k, value=v) for k, v in values.items()]
        diag = DiagnosticArray(status=[status])
        diag.header.stamp = self.get_clock().now().to_msg()
        self._diag_pub.publish(diag)


    def close(self) -> None:
        wait_for_acks(self._cmd_pub, self._alpha_pub)

def main(args=None) -> None:
    run_node(ControllerNode, args)


if __name__ == '__main__':
    main()
