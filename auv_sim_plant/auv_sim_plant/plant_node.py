"""plant_node: the simulated vehicle. Integrates the 4-DOF dynamics with RK4, takes the
body-frame wrench on ``cmd_wrench``, publishes ``odom`` and, as the simulation's time
source, ``/clock``.

lockstep: t = 0 is published once the controller (and recorder) are subscribed; each
step is taken only when the command stamped with the current time has arrived, so the
run is deterministic and as fast as DDS allows. If the command does not come within
``resend_period`` the current clock and odometry are sent again (a message lost to late
discovery cannot stall the run; the controller answers a repeat with the same command).
With ``recorder_lag_limit`` a step also waits while the recorder is more than that many
odometry samples behind (by its ``recorder/progress`` reports), so a loop faster than its
recording slows down instead of losing samples from the bag; after ``recorder_timeout``
without a report the plant steps on without it and says so.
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

Odometry at a sensor's rate and delay (``odom_rate``, ``odom_delay``): the measurement
passes through the same OdometryLine the offline run uses; a sample is stamped with the
time of the state it measures and published ``odom_delay`` later. In lockstep a step after
which no sample comes out is taken at once with the command held (there is nothing for the
controller to answer); a step that publishes one waits for the command stamped with that
sample's time, as before; until the first command /clock stays at 0, so the controller's
zero output while it waits for its inputs never carries the stamp of a sample still to
come. Realtime runs whose first sample is delayed start the clock at once (nothing could
answer a state not yet published).

``thrusters``: the wrench reaches the vehicle through allocation and the thruster model
(dead band, limits, lag ``thruster_time_constant``; ``failed_thrusters`` give nothing).
realtime: the plant takes ``thrusters/setpoints`` (allocator_node) instead of applying
cmd_wrench, which then only starts the clock; setpoints older than ``command_timeout``
give zero thrust. lockstep (setpoints carry no stamp a step could wait for): the plant
allocates each stamped command itself with the allocator node's core and publishes, as
that node does, the setpoints, the normalised setpoints and ``cmd_wrench/achievable``
stamped like the command, before the next odometry sample: the controller's anti-windup
gets the achievable wrench of a command before it answers the next state, as in the
offline run.

``model: body6`` integrates the 6-DOF vehicle ``vehicle`` (dynamics6.py) under the
command's X, Y, Z, N (K = M = 0: roll and pitch are left to its righting moment); its
odometry is 6-DOF (roll and pitch in the quaternion, p and q in the angular rate), with
the noise on the four controlled DOF. A vehicle with an attitude hold (dynamics6.py)
adds its roll and pitch moments to the demand, from the state at the step's start; in
real time with thrusters they are allocated on their own and added to the allocator
node's setpoints. ``trail_length`` > 0 publishes the vehicle's trail
(``odom/trail``, nav_msgs/Path in the odometry's world frame, the last trail_length
samples) once a second, for 3-D views without TF.

Disturbances (``disturbances``): the true plant is the nominal one scaled by
``mismatch``; the current over each step comes from the (seeded) current process; the
measurement noise is drawn once per state and applied to the published odometry only, so
a lockstep resend repeats the very same measurement. The offline run makes the same calls
in the same order, hence the same numbers.
"""
from __future__ import annotations

import math
import time
from collections import deque

from geometry_msgs.msg import PoseStamped, WrenchStamped
from nav_msgs.msg import Odometry, Path
from numpy import ndarray
from rclpy.node import Node
from rclpy.task import Future
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Float64MultiArray, UInt64

from auv_common.core import frames
from auv_common.core.allocation import controller_wrench6
from auv_common.core.timebase import ns_to_stamp, seconds
from auv_common.ros import qos, topics
from auv_common.ros.messages import alpha_hat_message as labelled
from auv_common.ros.messages import fill_wrench6, odometry_bytes, wrench_fields
from auv_common.ros.node_main import run_node, wait_for_acks
from auv_common.ros.ros_parameters import declare

from .config import PLANT_PARAMETERS, PlantNodeConfig, make_disturbances, true_plant
from .dynamics import initial_state, pose_and_body_twist_values, rk4_values
from .sampling import OdometryLine
from .vehicle import FOUR_DOF_ROWS, Body6Run, Thrusters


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
        self._body6 = (Body6Run(cfg.vehicle, cfg.initial_pose, cfg.initial_twist)
                       if cfg.vehicle else None)
        self._line = OdometryLine(cfg.odom_every, cfg.odom_delay_steps)
        self._k = 0
        self._sent: tuple[int, bytes] | None = None     # the last odometry published
        self._awaited_ns: int | None = None             # lockstep: the command awaited
        self._commanded = False                         # lockstep: a command taken
        # lockstep with recorder_lag_limit: odometry published (as the recorder's sequence
        # numbers count it), the newest sample the recorder reports taken, and whether the
        # next step waits for it
        self._odom_count = 0
        self._recorded = 0
        self._held_for_recorder = False
        self._recorder_waived = False
        self._wait_since = 0.0
        self._trail: deque[PoseStamped] = deque(maxlen=max(cfg.trail_length, 1))
        self._tau = [0.0] * 4
        self._tau_wall = -math.inf
        self.rejected_commands = 0
        self._odom_frames = (
            (frames.WORLD_FRAME, frames.BODY_FRAME) if cfg.frame_convention == 'ned'
            else ('odom', 'base_link'))       # REP-103 ENU / FLU, as many drivers publish
        self._clock_msg = Clock()
        self._odom_pub = self.create_publisher(Odometry, topics.ODOM, qos.STATE)
        self._clock_pub = self.create_publisher(Clock, topics.CLOCK, qos.CLOCK)
        self._thrusters = Thrusters(*cfg.thrusters) if cfg.thrusters else None
        self._allocated: tuple[int, str] | None = None   # lockstep: a command to answer
        if self._thrusters is not None and cfg.clock_mode == 'lockstep':
            self._allocation_pubs = tuple(
                self.create_publisher(kind, topic, qos.COMMAND) for kind, topic in (
                    (Float64MultiArray, topics.THRUSTER_SETPOINTS),
                    (Float64MultiArray, topics.THRUSTER_NORMALIZED),
                    (WrenchStamped, topics.CMD_WRENCH_ACHIEVABLE)))
        elif self._thrusters is not None:
            self._setpoints = [0.0] * len(self._thrusters.plant.upper)
            self._setpoints_wall = -math.inf
            self.create_subscription(Float64MultiArray, topics.THRUSTER_SETPOINTS,
                                     self._on_setpoints,
                                     qos.subscription(qos.COMMAND, cfg.loop_reliability))
        if cfg.trail_length:
            self._trail_pub = self.create_publisher(Path, topics.ODOM_TRAIL, qos.STATE)
            self._trail_timer = self.create_timer(1.0, self._publish_trail)
        # raw: the command is parsed by cdr.py, cheaper than rclpy's deserialisation
        self._cmd_sub = self.create_subscription(WrenchStamped, topics.CMD_WRENCH,
                                                 self._on_cmd,
                                                 qos.subscription(qos.COMMAND,
                                                                  cfg.loop_reliability),
                                                 raw=True)
        if cfg.recorder_lag_limit and cfg.clock_mode == 'lockstep':
            self.create_subscription(UInt64, topics.RECORDER_PROGRESS, self._on_progress,
                                     qos.PROGRESS)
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
        if self._held_for_recorder:
            self._check_recorder_wait()
            return
        if self._started:
            waiting = cfg.clock_mode == 'lockstep' or self._step_timer is None
            if waiting and time.monotonic() - self._last_sent_wall > cfg.resend_period:
                self.get_logger().warning(f'no command for t = {seconds(self.t_ns):.3f} s '
                                          f'after {cfg.resend_period} s; sending again')
                self._resend()
            return
        if (self._odom_pub.get_subscription_count() < cfg.min_odom_subscribers
                or self._cmd_sub_publisher_count() < 1):
            return
        self._started = True
        self.get_logger().info(f'starting: {cfg.plant.model} plant, {cfg.clock_mode}, '
                               f'dt = {seconds(cfg.dt_ns)} s')
        self._publish_clock()
        self._advance()             # the sample of t = 0 (or the steps until one is out)
        if cfg.clock_mode == 'realtime' and self._sent is None:
            self._start_clock()     # a delayed first sample: nothing to answer yet

    def _resend(self) -> None:
        """The clock and the last odometry sample again (the very same measurement)."""
        if self._clock_held():
            self._clock_pub.publish(self._clock_msg)   # t = 0, again
        else:
            self._publish_clock()
        if self._sent is not None:
            self._odom_pub.publish(self._sent[1])
            self._odom_count += 1
        self._last_sent_wall = time.monotonic()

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

    def _refuse(self, what: str, then: str = '') -> None:
        self.rejected_commands += 1
        self.get_logger().error(f'refused {what} ({self.rejected_commands} so far){then}',
                                throttle_duration_sec=1.0)

    def _on_cmd(self, msg: WrenchStamped | bytes) -> None:
        """A command: CDR bytes from the raw subscription (or a message)."""
        try:
            stamp_ns, frame_id, tau = wrench_fields(msg)
        except ValueError as exc:
            self._refuse(f'a command that is no WrenchStamped ({exc})')
            return
        problem = self._command_problem(frame_id, tau)
        if problem:
            self._refuse(problem, '; zero wrench instead')
            tau = [0.0] * 4
        if self.config.clock_mode == 'realtime':
            self._tau, self._tau_wall = tau, time.monotonic()
            if self._step_timer is None and self._started:
                self.get_logger().info('first command in: the clock starts')
                self._start_clock()
            return
        if not self._started or stamp_ns != self._awaited_ns:
            return      # a repeat of an old command, or one for a state not yet sent
        self._tau, self._commanded = tau, True
        self._awaited_ns = None
        if self._thrusters is not None:
            self._allocated = (stamp_ns, frame_id or frames.BODY_FRAME)
        if not self._step():
            return
        if self._recorder_behind():
            self._held_for_recorder, self._wait_since = True, time.monotonic()
        else:
            self._advance()

    # --- waiting for the recorder (lockstep, recorder_lag_limit) -------------------------
    def _recorder_behind(self) -> bool:
        limit = self.config.recorder_lag_limit
        return (bool(limit) and not self._recorder_waived
                and self._odom_count - self._recorded > limit)

    def _on_progress(self, msg: UInt64) -> None:
        self._recorded = max(self._recorded, int(msg.data))
        self._wait_since = time.monotonic()
        if self._held_for_recorder and not self._recorder_behind():
            self._held_for_recorder = False
            self._advance()

    def _check_recorder_wait(self) -> None:
        """While held: after recorder_timeout without a report, step on without it."""
        cfg = self.config
        if time.monotonic() - self._wait_since <= cfg.recorder_timeout:
            return
        self._recorder_waived, self._held_for_recorder = True, False
        self.get_logger().error(
            f'the recorder reported no progress for {cfg.recorder_timeout:g} s (behind by '
            f'{self._odom_count - self._recorded} odometry samples, recorder_lag_limit '
            f'{cfg.recorder_lag_limit}): stepping on without waiting for it; its bag will '
            'lack what it cannot take')
        self._advance()

    def _start_clock(self) -> None:
        self._step_timer = self.create_timer(seconds(self.config.dt_ns), self._on_realtime_tick)

    def _on_setpoints(self, msg: Float64MultiArray) -> None:
        try:
            self._thrusters.plant.steady_thrust(msg.data)  # refuses a wrong count, NaN
        except ValueError as exc:
            self._refuse(f'thruster setpoints: {exc}', '; the last ones kept')
            return
        self._setpoints, self._setpoints_wall = list(msg.data), time.monotonic()

    def _on_realtime_tick(self) -> None:
        fresh = time.monotonic() - self._tau_wall <= self.config.command_timeout
        if not fresh:
            self._tau = [0.0] * 4
        if self._step():
            self._measure_and_send()

    def _finished(self) -> bool:
        steps = self.config.steps
        if steps is not None and self._k >= steps:
            if not self.done.done():
                self.get_logger().info(f'run complete at t = {seconds(self.t_ns):.3f} s')
                self.done.set_result(True)
            return True
        return False

    def _step(self) -> bool:
        """One step with the held command; False (and done) at the end of the run."""
        if self._finished():
            return False
        h = seconds(self.config.dt_ns)
        wrench6 = self._thrust(h) if self._thrusters is not None else None
        if self._body6 is not None:
            self._body6.step(self._body6.demand6(self._tau) if wrench6 is None else wrench6, h)
        else:
            tau = self._tau if wrench6 is None else wrench6[FOUR_DOF_ROWS].tolist()
            self._x = rk4_values(self._x, tau, self._true_plant, h,
                                 current=self._disturbances.current(self._k))
        self._k += 1
        if self._k % self.config.clock_every == 0 and not self._clock_held():
            self._publish_clock()
        return True

    def _demand6(self, tau4) -> ndarray:
        return (self._body6.demand6(tau4) if self._body6 is not None
                else controller_wrench6(tau4))

    def _thrust(self, h: float):
        """The 6-DOF wrench the thrusters give over a step. lockstep: of the held
        command's allocation (its first one published for the controller); realtime:
        of the newest setpoints, zero once they are older than command_timeout (a
        stopped allocator), plus the attitude hold's own allocation."""
        thrusters = self._thrusters
        if self.config.clock_mode == 'lockstep':
            wrench6 = thrusters.wrench6(self._demand6(self._tau), h)
            if self._allocated is not None:
                self._publish_allocation(*self._allocated)
                self._allocated = None
            return wrench6
        fresh = time.monotonic() - self._setpoints_wall <= self.config.command_timeout
        setpoints = self._setpoints if fresh else [0.0] * len(self._setpoints)
        if self._body6 is not None and self._body6.holds:
            hold = thrusters.allocator.allocate(self._body6.demand6([0.0] * 4)).forces
            setpoints = [s + f for s, f in zip(setpoints, hold.tolist())]
        return thrusters.plant.step(setpoints, h)

    def _publish_allocation(self, stamp_ns: int, frame_id: str) -> None:
        """What allocator_node publishes for the command of ``stamp_ns``."""
        result = self._thrusters.allocation
        names = self._thrusters.allocator.layout.names
        setpoints, normalized, achievable = self._allocation_pubs
        setpoints.publish(labelled(names, result.forces))
        normalized.publish(labelled(names, result.normalized))
        out = WrenchStamped()
        out.header.frame_id = frame_id
        ns_to_stamp(stamp_ns, out.header.stamp)
        achievable.publish(fill_wrench6(out, result.achieved))

    def _advance(self) -> None:
        """Lockstep: measure the current state; step on with the held command until a
        sample is published (then its command is awaited) or the run ends."""
        while not self._measure_and_send() and self.config.clock_mode == 'lockstep':
            if not self._step():
                return
        if self.config.clock_mode == 'lockstep':
            self._awaited_ns = self._sent[0]

    def _measure_and_send(self) -> bool:
        """Measure the current state (one draw) and publish the sample the odometry line
        lets out at this step; True if one went out."""
        if self._body6 is not None:
            eta, nu = self._disturbances.measure_values(*self._body6.pose_and_body_twist())
            roll_pitch = self._body6.roll_pitch
        else:
            eta, nu = self._disturbances.measure_values(
                *pose_and_body_twist_values(self._x, self._true_plant))
            roll_pitch = None
        arrived = self._line.push(self._k, (eta, nu, roll_pitch))
        if arrived is None:
            return False
        k_taken, (eta, nu, roll_pitch) = arrived
        t_ns = k_taken * self.config.dt_ns
        # serialised by cdr.py (zero covariances): cheaper than filling a message
        data = odometry_bytes(t_ns, eta, nu, *self._odom_frames, roll_pitch)
        self._odom_pub.publish(data)
        self._odom_count += 1
        self._sent = (t_ns, data)
        self._last_sent_wall = time.monotonic()
        if self.config.trail_length:
            self._trail.append(self._trail_pose(t_ns, eta))
        return True

    def _clock_held(self) -> bool:
        """Lockstep, until the first command (over the steps a delayed first sample
        takes): /clock stays at 0, so the controller's zero output while it waits for its
        inputs is stamped 0, never with the stamp of a sample still to come."""
        return self.config.clock_mode == 'lockstep' and not self._commanded

    def _publish_clock(self) -> None:
        ns_to_stamp(self.t_ns, self._clock_msg.clock)
        self._clock_pub.publish(self._clock_msg)

    def _trail_pose(self, t_ns: int, eta) -> PoseStamped:
        pose = PoseStamped()
        pose.header.frame_id = self._odom_frames[0]
        ns_to_stamp(t_ns, pose.header.stamp)
        pos, quat = (eta[0], eta[1], eta[2]), frames.yaw_to_quaternion(eta[3])
        if not frames.is_ned(self._odom_frames[0]):
            pos, quat = frames.ned_to_enu_pose(pos, quat)
        p, q = pose.pose.position, pose.pose.orientation
        p.x, p.y, p.z = map(float, pos)
        q.x, q.y, q.z, q.w = quat
        return pose

    def _publish_trail(self) -> None:
        if not self._trail:
            return
        path = Path()
        path.header = self._trail[-1].header
        path.poses = list(self._trail)
        self._trail_pub.publish(path)

    def close(self) -> None:
        wait_for_acks(self._odom_pub, self._clock_pub, *getattr(self, '_allocation_pubs', ()))


def main(args=None) -> None:
    run_node(PlantNode, args)


if __name__ == '__main__':
    main()
