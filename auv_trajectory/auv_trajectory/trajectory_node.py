"""trajectory_node: publishes the desired pose, twist and acceleration in timed windows.

Each message on ``reference`` (trajectory_msgs/MultiDOFJointTrajectory) is a window of
``horizon_steps`` samples spaced ``dt`` from its header stamp, so the controller always
holds the sample for the odometry it is answering, and one stamp ties pose, twist and
acceleration together. ``reference/pose`` repeats the window's first pose for viewers;
``reference/path`` (nav_msgs/Path, latched) is the planned path itself, ``path_duration``
seconds of it from the start, published once (and again from the switch time when the
trajectory changes), so Foxglove and RViz draw it without TF.

Timing: with ``use_sim_time`` the node follows ``/clock`` (reliable subscription, so no
tick is missed in lockstep) and publishes a new window whenever the clock enters the
second half of the current one; trajectory time is ROS time. A /clock that repeats the
last stamp is a lockstep plant resending a state nobody answered: the window is sent
again, so one lost to a subscription not yet matched (volatile QoS) cannot stall the run
(seen when the plant started before the controller had matched this node). Without sim
time it publishes on a wall timer at half-window intervals, and trajectory time starts
when the node starts.

Switching at run time: the scenario and path parameters may be set while the node runs
(``ros2 param set``, i.e. the parameter services). A valid change that alters the
trajectory takes over smoothly: from the switch time t_s (the node's trajectory time when
the change is accepted) the published reference is (1 - b) old(t) + b new(t), b the
quintic smoothstep of (t - t_s) / ``switch_time``, both evaluated at the same trajectory
time t (ROS time is kept). Its rate and acceleration include the derivatives of b, so the
reference is continuous in pose, rate and acceleration (C2 if both are), starting on the
old reference's state at t_s and ending exactly on the new path. The yaw gap is taken the
shortest way at t_s; afterwards the new path's yaw is reported minus that whole number of
turns, so psi stays continuous. An invalid value is refused with its reason and the old
trajectory goes on.

On a vehicle (``start_mode`` on_request, as vehicle_launch.py sets it) nothing moves by
itself: the node subscribes to ``odom`` (NED or REP-103 ENU, converted like the
controller's) and to the controller's lifecycle (``<controller>/transition_event``, and
``<controller>/get_state`` once a second in case an event was missed). The reference
holds the vehicle's pose, following it while the controller is not active and frozen
where the vehicle was when it became active. ``~/start`` (std_srvs/Trigger) places the
scenario's path at the vehicle's pose and heading and starts it from rest within the
``max_*`` limits; ``~/hold`` brings it to rest along itself (start_on_request.py). A
change of the path parameters while tracking applies at the next start.
"""
from __future__ import annotations

import math
import threading
from dataclasses import dataclass
from typing import Callable

from geometry_msgs.msg import PoseStamped
from lifecycle_msgs.msg import State, TransitionEvent
from lifecycle_msgs.srv import GetState
from nav_msgs.msg import Odometry, Path
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from std_srvs.srv import Trigger
from trajectory_msgs.msg import MultiDOFJointTrajectory

from auv_common.core.frames import wrap_angle
from auv_common.core.input_checks import odometry_problem
from auv_common.core.reference import ReferenceSample
from auv_common.core.timebase import seconds, stamp_to_ns
from auv_common.ros import qos, topics
from auv_common.ros.messages import fill_pose, odometry_fields, odometry_state, reference_bytes
from auv_common.ros.node_main import run_node
from auv_common.ros.ros_parameters import declare

from .config import TRAJECTORY_PARAMETERS, TrajectoryNodeConfig
from .profiles import smoothstep5
from .start_on_request import StartOnRequest
from .trajectories import Trajectory, sample

Sampler = Callable[[float], ReferenceSample]
# the controller's lifecycle events, as rcl_lifecycle publishes them (reliable, volatile)
LIFECYCLE_EVENTS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                              reliability=ReliabilityPolicy.RELIABLE,
                              durability=DurabilityPolicy.VOLATILE)
CONTROLLER_POLL_S = 1.0


def path_sampler(traj: Trajectory, psi_offset: float = 0.0) -> Sampler:
    """``sample(traj, t)``, its yaw minus ``psi_offset`` (whole turns)."""
    if psi_offset == 0.0:
        return lambda t: sample(traj, t)

    def shifted(t: float) -> ReferenceSample:
        s = sample(traj, t)
        eta = s.eta.copy()
        eta[3] -= psi_offset
        return ReferenceSample(eta=eta, eta_dot=s.eta_dot, eta_ddot=s.eta_ddot)
    return shifted


@dataclass(frozen=True)
class Switch:
    """The blend (1 - b) old + b new from trajectory time ``t0`` over ``duration`` s
    (pure): b = smoothstep5((t - t0) / T), eta' and eta'' by the product rule."""

    old: Sampler
    new: Sampler                 # already yaw-shifted onto old's branch at t0
    t0: float
    duration: float

    @property
    def t_end(self) -> float:
        return self.t0 + self.duration

    def __call__(self, t: float) -> ReferenceSample:
        if t >= self.t_end:
            return self.new(t)
        if t <= self.t0:
            return self.old(t)
        big_t = self.duration
        b, db, ddb = smoothstep5((t - self.t0) / big_t)
        a, n = self.old(t), self.new(t)
        gap, gap_dot = n.eta - a.eta, n.eta_dot - a.eta_dot
        return ReferenceSample(
            eta=a.eta + b * gap,
            eta_dot=a.eta_dot + b * gap_dot + (db / big_t) * gap,
            eta_ddot=(a.eta_ddot + b * (n.eta_ddot - a.eta_ddot)
                      + 2.0 * (db / big_t) * gap_dot + (ddb / big_t ** 2) * gap))


def switch_to(current: Sampler, new: Trajectory, t0: float,
              duration: float) -> Sampler:
    """The sampler that blends from ``current`` onto ``new`` from ``t0`` over ``duration``
    (0: at once, a jump). A finished earlier blend is dropped, so chains stay short."""
    if isinstance(current, Switch) and t0 >= current.t_end:
        current = current.new
    d = sample(new, t0).eta[3] - current(t0).eta[3]
    offset = d - wrap_angle(d)          # whole turns: blend the shortest way round
    offset = 2.0 * math.pi * round(offset / (2.0 * math.pi))
    target = path_sampler(new, offset)
    if duration <= 0.0:
        return target
    return Switch(old=current, new=target, t0=t0, duration=duration)


class TrajectoryNode(Node):
    def __init__(self, **kwargs) -> None:
        super().__init__('trajectory', **kwargs)
        self._params = declare(self, TRAJECTORY_PARAMETERS, self._on_config)
        self._ref_pub = self.create_publisher(MultiDOFJointTrajectory, topics.REFERENCE,
                                              qos.REFERENCE)
        self._pose_pub = self.create_publisher(PoseStamped, topics.REFERENCE_POSE,
                                               qos.REFERENCE)
        self._pose_msg = PoseStamped()
        self._path_pub = self.create_publisher(Path, topics.REFERENCE_PATH, qos.LATCHED)
        self._window_end_ns: int | None = None
        self._last_clock_ns: int | None = None
        self._t_start_ns = 0
        self._trajectory = self.config.trajectory      # the one being switched to
        self._sampler: Sampler = path_sampler(self._trajectory)
        self.switches = 0
        self._on_request: StartOnRequest | None = None
        if self.config.start_mode == 'on_request':
            self._watch_vehicle_and_controller()
        self.create_service(Trigger, '~/start', self._on_start)
        self.create_service(Trigger, '~/hold', self._on_hold)
        if self.get_parameter('use_sim_time').value:
            # volatile: a trajectory that joins late answers the present, not a replay
            self._clock_sub = self.create_subscription(
                Clock, topics.CLOCK, self._on_clock, qos.subscription(qos.CLOCK, 'reliable'))
        else:
            self._t_start_ns = self.get_clock().now().nanoseconds
            self._timer = self.create_timer(self._republish_period(), self._on_timer)
        self.publish_path(0.0)

    @property
    def config(self) -> TrajectoryNodeConfig:
        return self._params.core

    # --- on a vehicle: the start on request -------------------------------------------
    def _watch_vehicle_and_controller(self) -> None:
        cfg = self.config
        self._on_request = StartOnRequest(cfg.limits, cfg.odom_timeout)
        self._on_request.prepare(self._trajectory)
        # best effort + volatile: matches any odometry publisher (a driver's sensor QoS)
        self.create_subscription(Odometry, topics.ODOM, self._on_odom, qos.INPUT_NEWEST)
        controller = cfg.controller.rstrip('/')
        self.create_subscription(TransitionEvent, f'{controller}/transition_event',
                                 self._on_transition, LIFECYCLE_EVENTS)
        self._get_state = self.create_client(GetState, f'{controller}/get_state')
        self._state_query = None
        self.create_timer(CONTROLLER_POLL_S, self._poll_controller)

    def _on_odom(self, msg: Odometry) -> None:
        f = odometry_fields(msg)
        problem = odometry_problem(f.position, f.orientation, f.linear, f.angular)
        if problem:
            self.get_logger().warning(f'odometry ignored: {problem}', throttle_duration_sec=1.0)
            return
        _, eta, _ = odometry_state(msg)
        if self._on_request.on_pose(eta.tolist(), self._trajectory_time()):
            self._publish_now()

    def _on_transition(self, msg: TransitionEvent) -> None:
        self._controller_is(msg.goal_state.id == State.PRIMARY_STATE_ACTIVE)

    def _poll_controller(self) -> None:
        if self._state_query is not None and not self._state_query.done():
            return
        if self._get_state.service_is_ready():
            self._state_query = self._get_state.call_async(GetState.Request())
            self._state_query.add_done_callback(self._on_state_answer)

    def _on_state_answer(self, future) -> None:
        answer = future.result()
        if answer is not None:
            self._controller_is(answer.current_state.id == State.PRIMARY_STATE_ACTIVE)

    def _controller_is(self, active: bool) -> None:
        change = self._on_request.on_controller(active, self._trajectory_time())
        if change:
            self.get_logger().info(change)
            self._publish_now()

    def _on_start(self, _request, response):
        if self._on_request is None:
            return self._immediate(response)
        response.success, response.message = self._on_request.start(
            self._trajectory, self._trajectory_time_now())
        self._log_answer(response)
        if response.success:
            self.publish_path(self._trajectory_time_now())
            self._publish_now()
        return response

    def _on_hold(self, _request, response):
        if self._on_request is None:
            return self._immediate(response)
        response.success, response.message = self._on_request.hold(self._trajectory_time())
        self._log_answer(response)
        self._publish_now()
        return response

    def _immediate(self, response):
        response.success = False
        response.message = ('start_mode is immediate: the path runs as its numbers say from '
                            'the node\'s start; start and hold need start_mode on_request '
                            '(vehicle_launch.py sets it)')
        return response

    def _log_answer(self, response) -> None:
        # (two call sites: rclpy keeps one severity per logging call site)
        if response.success:
            self.get_logger().info(response.message)
        else:
            self.get_logger().warning(response.message)

    def _publish_now(self) -> None:
        self.publish_window(self.get_clock().now().nanoseconds, force=True)

    def _trajectory_time(self) -> float:
        """Trajectory time now (s), not rounded."""
        return seconds(max(0, self.get_clock().now().nanoseconds - self._t_start_ns))

    def _reference(self) -> Sampler | None:
        """What the node publishes: the scenario's path (immediate), or what the start on
        request says (None: no pose of the vehicle yet)."""
        if self._on_request is None:
            return self._sampler
        self._on_request.update(self._trajectory_time())
        return self._on_request.sampler

    def _republish_period(self) -> float:
        return seconds(self.config.dt_ns * (self.config.horizon_steps // 2))

    def _on_config(self, config: TrajectoryNodeConfig) -> None:
        if self._on_request is not None:
            if config.trajectory != self._trajectory:
                self._trajectory = config.trajectory
                # off the executor: a path without a float form takes a moment to check,
                # and the windows must go on meanwhile (a start before it is done waits)
                threading.Thread(target=self._on_request.prepare, args=(config.trajectory,),
                                 daemon=True).start()
                self.get_logger().info(f'{config.trajectory.scenario}: applies at the next '
                                       'start')
            self._on_request.limits = config.limits
            self._on_request.pose_timeout = config.odom_timeout
            return
        if config.trajectory != self._trajectory:
            t_s = self._trajectory_time_now()
            self._sampler = switch_to(self._sampler, config.trajectory, t_s,
                                      config.switch_time)
            self._trajectory = config.trajectory
            self.switches += 1
            self.get_logger().info(
                f'switching to {config.trajectory.scenario} at t = {t_s:.3f} s over '
                f'{config.switch_time} s')
            self.publish_path(t_s)
        self._window_end_ns = None      # the next tick publishes a window of the new config

    def _trajectory_time_now(self) -> float:
        """Trajectory time (s) of the switch: now on the node clock, on the dt grid."""
        dt = self.config.dt_ns
        rel = max(0, self.get_clock().now().nanoseconds - self._t_start_ns)
        return seconds(rel // dt * dt)

    def sample_at(self, t: float) -> ReferenceSample:
        """The published reference at trajectory time ``t`` (s)."""
        return self._reference()(t)

    def publish_path(self, t_from: float) -> None:
        """The planned path from trajectory time ``t_from`` on ``reference/path``."""
        cfg = self.config
        reference = self._reference()
        if not cfg.path_times or reference is None:
            return
        path = Path()
        path.header.frame_id = cfg.frame_id
        for dt in cfg.path_times:
            t = t_from + dt
            pose = fill_pose(PoseStamped(), self._t_start_ns + round(t * 1e9),
                             reference(t).eta)
            pose.header.frame_id = cfg.frame_id
            path.poses.append(pose)
        path.header.stamp = path.poses[0].header.stamp
        self._path_pub.publish(path)

    def _on_clock(self, msg: Clock) -> None:
        now_ns = stamp_to_ns(msg.clock)
        self.publish_window(now_ns, force=now_ns == self._last_clock_ns)   # a resend
        self._last_clock_ns = now_ns

    def _on_timer(self) -> None:
        self.publish_window(self.get_clock().now().nanoseconds, force=True)

    def publish_window(self, now_ns: int, force: bool = False) -> None:
        """Publish the window starting at ``now_ns`` (rounded down to the dt grid) if the
        current one ends within half a horizon, if time went back past its start (the
        clock's source restarted), or ``force``."""
        cfg = self.config
        reference = self._reference()
        if reference is None:
            return
        half = cfg.dt_ns * (cfg.horizon_steps // 2)
        window_start = (None if self._window_end_ns is None
                        else self._window_end_ns - (cfg.horizon_steps - 1) * cfg.dt_ns)
        if (not force and self._window_end_ns is not None and now_ns >= window_start
                and now_ns + half <= self._window_end_ns):
            return
        rel0 = (now_ns - self._t_start_ns) // cfg.dt_ns * cfg.dt_ns
        t0 = self._t_start_ns + rel0
        samples = [reference(seconds(rel0 + i * cfg.dt_ns)) for i in range(cfg.horizon_steps)]
        # serialised by cdr.py: rclpy's message objects took 1.2 ms per 50-point window
        self._ref_pub.publish(reference_bytes(t0, cfg.dt_ns, samples, cfg.frame_id))
        self._pose_msg.header.frame_id = cfg.frame_id
        self._pose_pub.publish(fill_pose(self._pose_msg, t0, samples[0].eta))
        self._window_end_ns = t0 + (cfg.horizon_steps - 1) * cfg.dt_ns


def main(args=None) -> None:
    run_node(TrajectoryNode, args)


if __name__ == '__main__':
    main()
