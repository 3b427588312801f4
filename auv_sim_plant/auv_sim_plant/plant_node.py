"""plant_node: the simulated vehicle. Integrates the 4-DOF dynamics with RK4, takes the
body-frame wrench on ``cmd_wrench``, publishes ``odom`` and, as the simulation's time
source, ``/clock``.

lockstep: t = 0 is published once the controller (and recorder) are subscribed; each
step is taken only when the command stamped with the current time has arrived, so the
run is deterministic and as fast as DDS allows. If the command does not come within
``resend_period`` the current clock and odometry are sent again (a message lost to late
discovery cannot stall the run; the controller answers a repeat with the same command).
realtime: t = 0 is published the same way (and resent) until a first command arrives,
whatever its stamp (a controller of another make need not stamp its commands with the
state they answer), so the run's clock starts with the loop up rather than open loop
while discovery completes (the controller can answer only once the reference has
reached it: in one benchmark suite 2.4-2.8 s after the plant was ready); from then a
wall timer steps every dt with the latest command (zero if older than
``command_timeout``), as a vehicle would.

A command is refused (counted in ``rejected_commands``, a throttled error logged, zero
wrench applied in its place, so a lockstep run still steps) if it has a non-finite value,
a component beyond ``max_wrench`` in magnitude, or an empty frame_id (its convention,
FRD or FLU, would be a guess). Any other frame id is fine: *_frd is FRD, the rest FLU.
Bytes that do not parse as a WrenchStamped (the subscription is raw) are refused too and
otherwise ignored: without a stamp they answer no state.

Disturbances (``disturbances``): the true plant is the nominal one scaled by
``mismatch``; the current over each step comes from the (seeded) current process; the
measurement noise is drawn once per state and applied to the published odometry only, so
a lockstep resend repeats the very same measurement. The offline run makes the same calls
in the same order, hence the same numbers.
"""
from __future__ import annotations

import math
import time

from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import Odometry
from rclpy.node import Node
from rclpy.task import Future
from rosgraph_msgs.msg import Clock

from auv_adaptive_control import frames, qos, topics
from auv_adaptive_control.messages import odometry_bytes, wrench_fields
from auv_adaptive_control.node_main import run_node, wait_for_acks
from auv_adaptive_control.ros_parameters import declare
from auv_adaptive_control.timebase import ns_to_stamp, seconds

from .config import PLANT_PARAMETERS, PlantNodeConfig, make_disturbances, true_plant
from .dynamics import initial_state, pose_and_body_twist_values, rk4_values


class PlantNode(Node):
    def __init__(self, **kwargs) -> None:
        super().__init__('plant', **kwargs)
        self._params = declare(self, PLANT_PARAMETERS, self._on_config)
        cfg = self.config
        self.done = Future()
        self._true_plant = true_plant(cfg)
        self._disturbances = make_disturbances(cfg)
        # floats, not arrays: per step, numpy's call overhead outweighs 8 numbers' math
        self._x = initial_state(self._true_plant, cfg.initial_pose, cfg.initial_twist).tolist()
        self._k = 0
        self._measure()
        self._tau = [0.0] * 4
        self._tau_wall = -math.inf
        self.rejected_commands = 0
        self._odom_frames = (
            (frames.WORLD_FRAME, frames.BODY_FRAME) if cfg.frame_convention == 'ned'
            else ('odom', 'base_link'))       # REP-103 ENU / FLU, as many drivers publish
        self._clock_msg = Clock()
        self._odom_pub = self.create_publisher(Odometry, topics.ODOM, qos.STATE)
        self._clock_pub = self.create_publisher(Clock, topics.CLOCK, qos.CLOCK)
        # raw: the command is parsed by cdr.py, cheaper than rclpy's deserialisation
        self._cmd_sub = self.create_subscription(WrenchStamped, topics.CMD_WRENCH,
                                                 self._on_cmd,
                                                 qos.subscription(qos.COMMAND,
                                                                  cfg.loop_reliability),
                                                 raw=True)
        self._started = False
        self._last_sent_wall = 0.0
        self._start_timer = self.create_timer(0.05, self._try_start)
        self._step_timer = None

    @property
    def config(self) -> PlantNodeConfig:
        return self._params.core

    @property
    def t_ns(self) -> int:
        return self._k * self.config.dt_ns

    def _on_config(self, cfg: PlantNodeConfig) -> None:
        self._true_plant = true_plant(cfg)          # mass, damping, mismatch may change
        self._disturbances.set_mean_current(cfg.plant.current)

    # --- start ---------------------------------------------------------------------
    def _try_start(self) -> None:
        cfg = self.config
        if self._started:
            waiting = cfg.clock_mode == 'lockstep' or self._step_timer is None
            if waiting and time.monotonic() - self._last_sent_wall > cfg.resend_period:
                self.get_logger().warning(f'no command for t = {seconds(self.t_ns):.3f} s '
                                          f'after {cfg.resend_period} s; sending again')
                self._publish_state(resend=True)
            return
        if (self._odom_pub.get_subscription_count() < cfg.min_odom_subscribers
                or self._cmd_sub_publisher_count() < 1):
            return
        self._started = True
        self.get_logger().info(f'starting: {cfg.plant.model} plant, {cfg.clock_mode}, '
                               f'dt = {seconds(cfg.dt_ns)} s')
        self._publish_state()       # realtime: the timer starts with the first command

    def _cmd_sub_publisher_count(self) -> int:
        return self.count_publishers(self._cmd_sub.topic_name)

    # --- commands and steps ------------------------------------------------------------
    def _command_problem(self, frame_id: str, tau: list[float]) -> str | None:
        if not all(map(math.isfinite, tau)):
            return f'a non-finite command {tau}'
        if max(map(abs, tau)) > self.config.max_wrench:
            return f'a command {tau} beyond max_wrench {self.config.max_wrench:g}'
        if not frame_id:
            return 'a command with an empty frame_id'
        return None

    def _on_cmd(self, msg: WrenchStamped | bytes) -> None:
        """A command: CDR bytes from the raw subscription (or a message)."""
        try:
            stamp_ns, frame_id, tau = wrench_fields(msg)
        except ValueError as exc:
            self.rejected_commands += 1
            self.get_logger().error(f'refused a command that is no WrenchStamped ({exc}); '
                                    f'{self.rejected_commands} so far',
                                    throttle_duration_sec=1.0)
            return
        problem = self._command_problem(frame_id, tau)
        if problem:
            self.rejected_commands += 1
            self.get_logger().error(f'refused {problem} ({self.rejected_commands} so far); '
                                    'zero wrench instead', throttle_duration_sec=1.0)
            tau = [0.0] * 4
        if self.config.clock_mode == 'realtime':
            self._tau, self._tau_wall = tau, time.monotonic()
            if self._step_timer is None and self._started:
                self.get_logger().info('first command in: the clock starts')
                self._step_timer = self.create_timer(seconds(self.config.dt_ns),
                                                     self._on_realtime_tick)
            return
        if not self._started or stamp_ns != self.t_ns:
            return      # a repeat of an old command, or one for a state not yet sent
        self._finish_or_step(tau)

    def _on_realtime_tick(self) -> None:
        fresh = time.monotonic() - self._tau_wall <= self.config.command_timeout
        self._finish_or_step(self._tau if fresh else [0.0] * 4)

    def _finish_or_step(self, tau: list[float]) -> None:
        steps = self.config.steps
        if steps is not None and self._k >= steps:
            if not self.done.done():
                self.get_logger().info(f'run complete at t = {seconds(self.t_ns):.3f} s')
                self.done.set_result(True)
            return
        self._x = rk4_values(self._x, tau, self._true_plant, seconds(self.config.dt_ns),
                             current=self._disturbances.current(self._k))
        self._k += 1
        self._measure()
        self._publish_state()

    def _measure(self) -> None:
        """The measurement of the current state, drawn once (resends repeat it)."""
        self._measured = self._disturbances.measure_values(
            *pose_and_body_twist_values(self._x, self._true_plant))

    def _publish_state(self, resend: bool = False) -> None:
        eta, nu = self._measured
        if resend or self._k % self.config.clock_every == 0:
            ns_to_stamp(self.t_ns, self._clock_msg.clock)
            self._clock_pub.publish(self._clock_msg)
        # serialised by cdr.py (zero covariances): cheaper than filling a message
        self._odom_pub.publish(odometry_bytes(self.t_ns, eta, nu, *self._odom_frames))
        self._last_sent_wall = time.monotonic()

    def close(self) -> None:
        wait_for_acks(self._odom_pub, self._clock_pub)


def main(args=None) -> None:
    run_node(PlantNode, args)


if __name__ == '__main__':
    main()
