"""controller_node: the control law between ``odom`` + ``reference`` and ``cmd_wrench``,
under one safety supervisor (supervisor.py) that decides what goes out.

A lifecycle node (the standard services and ``~/transition_event``, served on public
rclpy API by auv_common.ros.lifecycle, so every request is answered): it starts
unconfigured and commands only once activated (``autostart`` does both at start, for
simulation); activation is refused while the e-stop is latched, deactivation sends a
zero wrench at once. A latched e-stop deactivates it, so after ``~/release_estop`` only a
new activation commands again. In every state but ACTIVE a zero wrench goes out at
SAFE_OUTPUT_HZ, stamped with the node clock's now, so a driver that keeps its last
command never keeps a stale one (``watchdog_action`` hold: in STALE the last command as
it was, with its own stamp, for ``hold_timeout``, then zero).

The first command after a start waits for what must be known before driving: the
latched e-stop publishers (estop.StartupHold), a recorder if ``require_recorder``, and
the measured odometry rate if the gains follow it (gain_preset auto without an expected
rate: the gains are derived again whenever the measurement moves, while not
commanding). While active, a parameter change that raises the saturation or a gain above
its value at activation is refused (envelope.py).

The rule for a command (the same in lockstep and realtime): each odometry sample is
answered at most once, with a wrench stamped with that sample's time, if and only if
admission.py accepts it (its checks are listed there: frame ids, bounds, clock, order,
attitude, agreement with its own velocities; a resent sample gets its command again),
a reference window it accepted covers its stamp (a sample that arrives before its
reference waits), and the supervisor's state is ACTIVE, WAITING or STALE (the command
makes it ACTIVE). Odometry that jumps, creeps or chatters, or reports roll or pitch
beyond the bound, is held as NAVIGATION (zero wrench) until it agrees with itself again,
``~/accept_navigation`` is called or the node is activated again. Every wrench is
finite and within the saturation limits; an update that overflows is reverted and the
state is FAULT.

With ``control_rate`` > 0 the samples that pass these checks update the estimate (each
once, at its stamp, with the reference at its stamp: what the estimator sees is the
same as without a control rate) and become the newest state; a timer at that rate on
the node clock computes each command from the newest state, predicted from its stamp
to the command's time through the nominal model under the wrench commanded meanwhile
(prediction.py; at most ``max_prediction`` s; ``odom_delay_compensation`` false: not
predicted), with the reference and the estimate at that time, and stamps it with that
time. It commands only while the newest state is no older than ``stale_timeout`` and
a reference window received within it covers the time: when odometry stops, the
commands stop and the supervisor goes STALE as without a control rate.

Timeouts and the safe output run on the steady clock, or on sim time when the node was
started with use_sim_time (a lockstep simulation stays deterministic: while sim time
stands still nothing fires; before /clock starts nothing is published). The supervisor
is also checked on a steady timer, and /diagnostics goes out at 1 Hz (steady) and on
every state change; it reports the measured odometry rate and delay (medians of the
last samples) and WARNs, with the reason in ``rate_warning``, when the gain rule says
they are too slow for K_D and Lambda (diagnostics.py). Services ``~/reset_estimates``
(Trigger), ``~/freeze_adaptation`` (SetBool), ``~/release_estop`` (Trigger),
``~/accept_navigation`` (Trigger). Frames: odometry and references in NED/FRD or REP-103
ENU/FLU, converted at the boundary (frames.py); the wrench goes out in the body frame
convention of the odometry's child frame.
"""
from __future__ import annotations

import math
import time
from typing import Any

import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import Odometry
from rclpy.event_handler import PublisherEventCallbacks, SubscriptionEventCallbacks
from rclpy.node import Node
from std_msgs.msg import Bool, Float64MultiArray
from std_srvs.srv import SetBool, Trigger
from trajectory_msgs.msg import MultiDOFJointTrajectory

from auv_common.core import frames, lifecycle
from auv_common.ros import qos, topics
from auv_common.ros.lifecycle import LifecycleInterface
from auv_common.ros.messages import (
    alpha_hat_bytes,
    odometry_fields,
    reference_window,
    wrench_bytes,
    wrench_fields,
)
from auv_common.ros.node_main import run_node, wait_for_acks
from auv_common.ros.ros_parameters import declare

from . import admission, diagnostics
from .admission import AdmissionState, Answer, Verdict, admit_odometry, admit_reference
from .controller_config import (
    CONTROLLER_PARAMETERS,
    ControllerNodeConfig,
    build_for_measured_rate,
)
from .controller_core import ControllerCore
from .envelope import Envelope, raise_problem
from .estop_watch import EstopWatch
from .prediction import NominalModel, StatePredictor
from .rate_monitor import MIN_SAMPLES, OdometryRate, moved, rate_warning
from .supervisor import ACTIVE, MAY_COMMAND, STALE, WAITING, Supervisor

SAFE_OUTPUT_HZ = 20.0
SUPERVISE_HZ = 10.0
DIAGNOSTICS_MIN_INTERVAL_S = 0.1    # state changes faster than this are batched
STATE_LOG_MIN_INTERVAL_S = 1.0      # s: each state's entry is logged at most this often
REJECTIONS = (*admission.REJECTIONS, 'command_nonfinite')
ZERO = (0.0, 0.0, 0.0, 0.0)
RECORDERS = ('recorder', 'rosbag2_recorder')     # node names require_recorder waits for
LEVELS = {diagnostics.OK: DiagnosticStatus.OK, diagnostics.WARN: DiagnosticStatus.WARN,
          diagnostics.ERROR: DiagnosticStatus.ERROR}


class ControllerNode(Node):
    def __init__(self, **kwargs) -> None:
        super().__init__('controller', **kwargs)
        self._lifecycle = LifecycleInterface(self, lifecycle.LifecycleMachine({
            'configure': self._on_configure, 'activate': self._on_activate,
            'deactivate': self._on_deactivate, 'cleanup': self._on_cleanup,
            'shutdown': self._on_shutdown, 'error': self._on_error}), self._on_lifecycle_step)
        self._gains_for: tuple[float, float] | None = None   # measurement the gains follow
        self._params = declare(self, CONTROLLER_PARAMETERS, self._on_config,
                               check=self._envelope_problem, build=self._build_config)
        cfg = self.config
        self._envelope = Envelope.of(cfg)                  # in force at the last activation
        self._ctrl = ControllerCore(cfg)
        self._alpha_label = ','.join(self._ctrl.names)     # alpha_hat's layout label
        self.admission = AdmissionState()               # what the inputs' checks remember
        self._last_t_ns: int | None = None              # stamp of the last answered sample
        self._last_command_ns: int | None = None        # stamp of the last law command
        # control_rate: the newest state and the commands since, predicted per command
        self._predictor = (StatePredictor(_model(cfg), cfg.max_prediction)
                           if cfg.control_rate > 0.0 else None)
        self._wrench_frame = frames.BODY_FRAME
        self._last_command: bytes | None = None         # CDR bytes (cdr.py)
        self._last_tau: list[float] = list(ZERO)
        self.freeze_requested = False
        self._sim_time = bool(self.get_parameter('use_sim_time').value)
        self._recorder_matched = False
        self.supervisor = Supervisor(cfg.output_timeout, cfg.watchdog_timeout)
        self.state, self.reason = self.supervisor.decide(self._timeout_now())
        self._state_logged: dict[str, float] = {}    # state -> steady s of its last log
        self.qos_incompatible = 0
        self.odometry_rate = OdometryRate()
        self._gains_problem: str | None = None
        self.messages_lost = 0
        self._last_diagnostics = -1.0
        self._diagnostics_due = False
        self._cmd_pub = self.create_publisher(WrenchStamped, topics.CMD_WRENCH, qos.COMMAND,
                                              event_callbacks=self._pub_events('cmd_wrench'))
        self._alpha_pub = self.create_publisher(Float64MultiArray, topics.ALPHA_HAT,
                                                qos.ESTIMATE,
                                                event_callbacks=self._pub_events('alpha_hat'))
        self._diag_pub = self.create_publisher(DiagnosticArray, '/diagnostics', 10,
                                               event_callbacks=self._pub_events('diagnostics'))
        # raw: the window's bytes are parsed by cdr.py, ~20x faster than rclpy's
        # deserialisation of its ~500 objects (a 500 Hz cycle lost at every window)
        self._ref_sub = self.create_subscription(
            MultiDOFJointTrajectory, topics.REFERENCE, self._on_reference,
            qos.INPUT, raw=True,
            event_callbacks=self._sub_events('reference', 'reference'))
        # the allocator's achievable wrench (if one runs): anti-windup on what the
        # thrusters cannot give
        self.create_subscription(WrenchStamped, topics.CMD_WRENCH_ACHIEVABLE,
                                 self._on_achievable, qos.INPUT)
        self._odom_sub = self.create_subscription(
            Odometry, topics.ODOM, self._on_odom,
            qos.INPUT_NEWEST, raw=True,
            event_callbacks=self._sub_events('odom', 'odometry'))
        # steady clock, whatever the node's: what it waits for is DDS discovery and delivery
        self._estop = EstopWatch(self, cfg.estop_listen, self._on_estop, lambda name, latched:
                                 self._sub_events(name, None, count_incompatible=not latched))
        self._estop_subs = self._estop.subscriptions
        self.create_service(Trigger, '~/reset_estimates', self._on_reset)
        self.create_service(SetBool, '~/freeze_adaptation', self._on_freeze)
        self.create_service(Trigger, '~/release_estop', self._on_release_estop)
        self.create_service(Trigger, '~/accept_navigation', self._on_accept_navigation)
        steady = rclpy.clock.Clock(clock_type=rclpy.clock.ClockType.STEADY_TIME)
        # the safe output runs on the timeout clock: sim time stands still -> nothing
        self.create_timer(1.0 / SAFE_OUTPUT_HZ, self._on_safe_output_tick,
                          clock=self.get_clock() if self._sim_time else steady)
        self.create_timer(1.0 / SUPERVISE_HZ, self._on_supervise_tick, clock=steady)
        self.create_timer(1.0, self._publish_diagnostics, clock=steady)
        if self._predictor is not None:     # the node clock: sim time when started with it
            self.create_timer(1.0 / cfg.control_rate, self._on_control_tick)
        if cfg.autostart:
            self._lifecycle.request(lifecycle.CONFIGURE)
            self._lifecycle.request(lifecycle.ACTIVATE)

    @property
    def config(self) -> ControllerNodeConfig:
        return self._params.core

    @property
    def theta_hat(self):
        return self._ctrl.theta_hat

    @property
    def rejected(self) -> dict[str, int]:
        return {k: self.supervisor.rejected[k] for k in REJECTIONS}

    # --- time ---------------------------------------------------------------------------
    def _now_ns(self) -> int:
        """The node clock (ROS time): what stamps are compared with."""
        return self.get_clock().now().nanoseconds

    def _timeout_now(self) -> float:
        """Seconds on the timeout clock: steady, or sim time when started with it."""
        if self._sim_time:
            return self.get_clock().now().nanoseconds / 1e9
        return time.monotonic()

    def _timeout_at(self, now_ns: int) -> float:
        """:meth:`_timeout_now` at the node clock's ``now_ns`` read in this callback: on
        sim time the same instant (the clock moves only between callbacks), so a sample
        reads the node clock once (each read locks the clock, calls into rcl and builds a
        Time)."""
        return now_ns / 1e9 if self._sim_time else time.monotonic()

    # --- supervisor -------------------------------------------------------------------
    def _refresh(self) -> None:
        """Re-decide the state; act on a change (log, freeze, diagnostics)."""
        state, reason = self.supervisor.decide(self._timeout_now())
        changed = state != self.state
        self.state, self.reason = state, reason
        self._update_freeze()
        if changed:
            # throttled per state, not per call site: a state entered is logged even
            # when another was logged just before it (a flapping one at most every 1 s)
            now = time.monotonic()
            if now - self._state_logged.get(state, -math.inf) >= STATE_LOG_MIN_INTERVAL_S:
                self._state_logged[state] = now
                log = self.get_logger()
                if state == ACTIVE:
                    log.info(f'{state}: {reason}')
                else:
                    log.warning(f'{state}: {reason}')
            self._diagnostics_due = True
            self._publish_diagnostics_if_due()

    def _update_freeze(self) -> None:
        self._ctrl.frozen = (self.freeze_requested or self._ctrl.fault is not None
                             or self.state not in (ACTIVE, WAITING))

    def _on_supervise_tick(self) -> None:
        for what, sub in (('odometry', self._odom_sub), ('reference', self._ref_sub)):
            self._count_sources(what, self.count_publishers(sub.topic_name))
        self._follow_odometry_rate()
        if self.supervisor.holding is not None:
            self._follow_activation_hold()
        self._refresh()
        self._publish_diagnostics_if_due()

    def _count_sources(self, what: str, count: int) -> bool:
        """Record the publishers of an input; True (and the state re-decided) when a
        second source appeared."""
        if what == 'odometry' and count < self.supervisor.publishers[what] and \
                admission.source_left(self.admission):
            self.get_logger().info('an odometry publisher left: the next sample starts a '
                                   'new track')
            self._navigation_changed()
        if not self.supervisor.set_publishers(what, count):
            return False
        self.get_logger().error(f'{count} {what} publishers: CONFLICT',
                                throttle_duration_sec=1.0)
        self._refresh()
        return True

    def _sample_sources(self, what: str, sub: Any) -> None:
        """Before a sample is used: the subscription's matched publishers (about 1 us),
        so the sample of a source that has just joined is never answered before the
        timer or the matched event has told the supervisor."""
        count = sub.get_publisher_count()
        if count != self.supervisor.publishers[what]:
            self._count_sources(what, count)

    def _on_safe_output_tick(self) -> None:
        self._refresh()
        if self.state != ACTIVE:
            self._safe_output()

    def _safe_output(self) -> None:
        """Zero wrench stamped with the node clock's now; with watchdog_action hold, in
        STALE and for hold_timeout after the last command, that command as it was (its
        own stamp: a driver's stale check still sees its age)."""
        cfg = self.config
        if (self.state == STALE and cfg.watchdog_action == 'hold' and self._last_command
                and self.supervisor.holds(self._timeout_now(), cfg.hold_timeout)):
            self._cmd_pub.publish(self._last_command)
            if self._predictor is not None:     # what the vehicle is given meanwhile
                self._predictor.record_command(self._now_ns(), self._last_tau)
            return
        self._publish_zero()

    def _publish_zero(self) -> None:
        now = self._now_ns()
        self._cmd_pub.publish(wrench_bytes(now, ZERO, self._wrench_frame))
        if self._predictor is not None:
            self._predictor.record_command(now, ZERO)

    def _reject(self, what: str, detail: str) -> None:
        n = self.supervisor.reject(what, self._timeout_now())
        self.get_logger().warning(f'{what}: {detail} ({n} so far)', throttle_duration_sec=1.0)

    # --- lifecycle (each callback returns lifecycle.SUCCESS / FAILURE) -------------------
    def _on_lifecycle_step(self, step: lifecycle.Transition) -> None:
        if step.goal in (lifecycle.UNCONFIGURED, lifecycle.INACTIVE, lifecycle.ACTIVE,
                         lifecycle.FINALIZED):
            self.supervisor.lifecycle = step.goal_label
            self._refresh()

    def _on_configure(self, _start: str) -> str:
        return lifecycle.SUCCESS

    def _on_activate(self, _start: str) -> str:
        if self.supervisor.estop.latched:
            self.get_logger().error('activation refused: the e-stop is latched; call '
                                    '~/release_estop first')
            return lifecycle.FAILURE
        self.supervisor.restart()           # a FAULT is left too: the estimate kept is
        self._ctrl.fault = None             # the last good one
        self.supervisor.lifecycle_note = ''
        self._envelope = Envelope.of(self.config)
        # the navigation taken as it is now; the activation hold armed
        admission.restart(self.admission, self._now_ns(), self.config)
        self.supervisor.holding = None
        self.supervisor.navigation = None
        if self._predictor is not None:
            self._predictor.forget()
        return lifecycle.SUCCESS

    def _on_deactivate(self, _start: str) -> str:
        self._publish_zero()                # zero at once
        return lifecycle.SUCCESS

    def _on_cleanup(self, _start: str) -> str:
        return lifecycle.SUCCESS

    def _on_shutdown(self, _start: str) -> str:
        self._publish_zero()
        return lifecycle.SUCCESS

    def _on_error(self, _start: str) -> str:
        self._publish_zero()
        return lifecycle.SUCCESS

    # --- configuration and services ---------------------------------------------------
    def _build_config(self, values: dict[str, Any]) -> ControllerNodeConfig:
        """The config of ``values``, with the gains for the measured odometry rate when
        gain_preset auto follows it (and one has been measured)."""
        if self._gains_for is None:
            return CONTROLLER_PARAMETERS.build(values)
        return build_for_measured_rate(values, *self._gains_for)

    def _envelope_problem(self, config: ControllerNodeConfig) -> str | None:
        if self._lifecycle.machine.state != lifecycle.ACTIVE:
            return None
        return raise_problem(self._envelope, Envelope.of(config))

    def _on_config(self, config: ControllerNodeConfig) -> None:
        self._ctrl.reconfigure(config)      # new gains from the next sample; estimate kept
        self._alpha_label = ','.join(self._ctrl.names)
        self.supervisor.output_timeout = config.output_timeout
        self.supervisor.input_timeout = config.watchdog_timeout
        if self._predictor is not None:
            self._predictor.model = _model(config)
            self._predictor.max_prediction = config.max_prediction

    def _follow_odometry_rate(self) -> None:
        """gain_preset auto without an expected rate: the gains for the measured odometry
        rate and delay, derived again when the measurement moves, while not commanding
        (inactive, or active before its first command: the envelope is then theirs)."""
        measured = self.odometry_rate.period_and_delay
        commanding = (self._lifecycle.machine.state == lifecycle.ACTIVE
                      and self.supervisor.last_command is not None)
        if (not self.config.gains_follow_odometry or measured is None or commanding
                or not moved(self._gains_for, measured)):
            return
        before, self._gains_for = self._gains_for, measured
        try:
            config = self._params.rebuild()
        except ValueError as exc:
            self._gains_for = before
            self._gains_problem = f'gain_preset auto: {exc}'
            self.get_logger().error(self._gains_problem, throttle_duration_sec=5.0)
            return
        self._gains_problem = None
        self._on_config(config)
        self._envelope = Envelope.of(config)
        self.get_logger().info(f'{config.gains_source}: k_d {list(config.law.k_d)}, '
                               f'lambda {[round(x, 4) for x in config.law.lam]}')

    def _on_reset(self, _request, response):
        self._ctrl.reset_estimates()
        if self.supervisor.fault is not None:
            self.supervisor.restart()       # FAULT left: a new start
        self._refresh()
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

    def _on_estop(self, msg: Bool, source: str = 'estop', transient: bool = False) -> None:
        if not self.supervisor.estop.message(source, bool(msg.data), time.monotonic()):
            return
        self.get_logger().error(f'e-stop LATCHED ({source})')
        self._publish_zero()
        if self._lifecycle.machine.state == lifecycle.ACTIVE:
            # a release must not restart the vehicle: a new activation has to
            self.supervisor.lifecycle_note = ('deactivated by the e-stop; release it '
                                              '(~/release_estop), then activate')
            self._lifecycle.request(lifecycle.DEACTIVATE)
        self._refresh()

    def _on_release_estop(self, _request, response):
        was_latched = self.supervisor.estop.latched
        values, unread = (self._estop.read_latched(self._publish_zero, 1.0 / SAFE_OUTPUT_HZ)
                          if was_latched else ([], None))     # latched: zero meanwhile
        ok, message = self.supervisor.estop.release(time.monotonic(), values, unread)
        if ok and was_latched:
            state = self._lifecycle.machine.label
            self.supervisor.lifecycle_note = ('e-stop released: a lifecycle activation '
                                              'starts commanding again')
            message += (f'; the controller is {state} and commands again only after a '
                        'lifecycle activation (ros2 lifecycle set '
                        f'{self.get_fully_qualified_name()} activate)')
        response.success, response.message = ok, message
        if ok:
            self.get_logger().info(message)
        else:
            self.get_logger().warning(f'e-stop release refused: {message}')
        self._refresh()
        return response

    def _follow_activation_hold(self) -> None:
        """Say when the activation hold starts and ends (the ACTIVE reason while it
        lasts)."""
        hold = self.admission.activation_hold
        if hold is not None and hold.eta is not None:
            if self.supervisor.holding is None:
                x, y, z, psi = hold.eta
                self.supervisor.holding = (
                    f'no reference yet: holding the pose at activation ({x:.2f}, {y:.2f}, '
                    f'{z:.2f}) m NED, heading {math.degrees(psi):.1f} deg, until one comes '
                    f'(at most {self.config.activation_hold_ns / 1e9:g} s)')
                if self.state == ACTIVE:    # (else the change of state says it)
                    self.get_logger().info(f'{ACTIVE}: {self.supervisor.holding}')
                self._refresh()
        elif self.supervisor.holding is not None:
            self.supervisor.holding = None
            if hold is None:                # removed by an accepted window
                self.get_logger().info('reference accepted: it replaces the activation hold')
            else:
                self.get_logger().warning('activation hold over: no reference for '
                                          f'{self.config.activation_hold_ns / 1e9:g} s')
            self._refresh()

    # --- what the first command waits for -----------------------------------------------
    def _first_command_held(self) -> bool:
        """True while the first command must wait (the reason on WAITING)."""
        reason = self._first_command_hold()
        if reason != self.supervisor.startup_hold:
            self.supervisor.startup_hold = reason
            self._refresh()
        return reason is not None

    def _first_command_hold(self) -> str | None:
        reason = self._estop.startup_hold()
        if reason:
            return reason
        cfg = self.config
        if cfg.require_recorder and not self._recorder_matched:
            subs = self.get_subscriptions_info_by_topic(self._cmd_pub.topic_name)
            self._recorder_matched = (any(s.node_name in RECORDERS for s in subs)
                                      and self._cmd_pub.get_subscription_count() >= len(subs))
            if not self._recorder_matched:
                return 'waiting for a recorder to match cmd_wrench (require_recorder)'
        if cfg.gains_await_rate:
            return self._gains_problem or (
                f'gain_preset auto: measuring the odometry rate ({self.odometry_rate.samples} '
                f'of {MIN_SAMPLES} samples)')
        return None

    # --- QoS events ---------------------------------------------------------------------
    def _sub_events(self, topic: str, source: str | None,
                    count_incompatible: bool = True) -> SubscriptionEventCallbacks:
        def incompatible(info: Any) -> None:
            if count_incompatible:
                self.qos_incompatible += 1
                self.get_logger().error(
                    f'{topic}: a publisher with incompatible QoS cannot reach this '
                    f'subscription (policy {info.last_policy_kind}); '
                    f'{self.qos_incompatible} so far', throttle_duration_sec=1.0)

        def lost(info: Any) -> None:
            self.messages_lost += info.total_count_change
            self.get_logger().warning(f'{topic}: {info.total_count_change} messages lost',
                                      throttle_duration_sec=1.0)

        def matched(info: Any) -> None:
            if source is not None:
                self._count_sources(source, info.current_count)

        return SubscriptionEventCallbacks(incompatible_qos=incompatible, message_lost=lost,
                                          matched=matched)

    def _pub_events(self, topic: str) -> PublisherEventCallbacks:
        def incompatible(info: Any) -> None:
            self.qos_incompatible += 1
            self.get_logger().error(f'{topic}: a subscriber with incompatible QoS cannot '
                                    f'be reached (policy {info.last_policy_kind})',
                                    throttle_duration_sec=1.0)
        return PublisherEventCallbacks(incompatible_qos=incompatible)

    # --- inputs -------------------------------------------------------------------------
    def _on_reference(self, msg: MultiDOFJointTrajectory | bytes) -> None:
        """A reference window: CDR bytes from the raw subscription (or a message)."""
        now = self._now_ns()
        try:
            window = reference_window(msg)
        except ValueError as exc:
            window = exc
        else:
            self._sample_sources('reference', self._ref_sub)
        self._act('reference', admit_reference(self.admission, window, self.config, now,
                                               self._timeout_at(now)), now)

    def _on_achievable(self, msg: WrenchStamped) -> None:
        """The wrench the thrusters give for a command: compared with the command of
        that stamp (the last one; an older one's answer is out of date)."""
        t_ns, _, achievable = wrench_fields(msg)
        if t_ns != self._last_command_ns or not all(map(math.isfinite, achievable)):
            return
        self._ctrl.set_achievable(self._last_tau, achievable)

    def _on_odom(self, msg: Odometry | bytes) -> None:
        """Odometry: CDR bytes from the raw subscription (or a message)."""
        now = self._now_ns()
        try:
            odom = odometry_fields(msg)
        except ValueError as exc:
            odom = exc
        else:
            self._sample_sources('odometry', self._odom_sub)
        self._act('odometry', admit_odometry(self.admission, odom, self.config, now,
                                             self._timeout_at(now)), now)

    def _act(self, what: str, verdict: Verdict, now: int) -> None:
        """What admission said of a message of ``what`` (odometry, reference)."""
        arrival = self._timeout_at(now)
        if verdict.restarted:
            self.get_logger().warning(f'{what} time went back after an outage: starting a '
                                      'new time history', throttle_duration_sec=1.0)
            self._last_t_ns = None
            self._ctrl.restart_time()
        if verdict.conflict is not None:
            self.supervisor.stamp_regression(what, verdict.conflict, arrival)
        if verdict.rejected is not None:
            self._reject(verdict.rejected, verdict.detail)
        if verdict.conflict is not None:
            self._refresh()
        if verdict.navigation_changed:
            self._navigation_changed()
        if verdict.accepted:
            self.supervisor.accepted(what, arrival)
            if verdict.wrench_frame is not None:
                self._wrench_frame = verdict.wrench_frame
            if verdict.interval is not None:
                self.odometry_rate.add(*verdict.interval)
        answer = verdict.answer
        if verdict.repeat and answer is not None and answer.t_ns == self._last_t_ns:
            if self.state == ACTIVE and self._last_command and self._predictor is None:
                self._cmd_pub.publish(self._last_command)       # a resent sample
        elif answer is not None:
            self._answer(answer, now)

    def _navigation_changed(self) -> None:
        reason = self.admission.navigation
        self.supervisor.navigation = reason
        if reason is not None:
            self.get_logger().error(f'NAVIGATION: {reason}', throttle_duration_sec=1.0)
        self._refresh()
        if reason is not None and self.state != ACTIVE:
            self._safe_output()             # zero at once

    def _on_accept_navigation(self, _request, response):
        response.success, response.message = True, admission.accept_navigation(self.admission)
        self.get_logger().info(f'navigation {response.message}')
        self._navigation_changed()
        return response

    def _answer(self, answer: Answer, now: int) -> None:
        if self.state not in MAY_COMMAND:
            return                                     # nothing computed
        if self._first_command_held():
            return
        t_ns = answer.t_ns
        tau = self._ctrl.step_values(t_ns, answer.eta, answer.eta_dot, answer.reference)
        self._last_t_ns = t_ns
        if tau is None:
            self._fault()
        elif self._predictor is not None:
            self._predictor.set_sample(t_ns, answer.eta, answer.eta_dot)   # commanded by the timer
        else:
            self._publish_command(t_ns, tau, now)

    def _fault(self) -> None:
        self.supervisor.set_fault(self._ctrl.fault)
        self._reject('command_nonfinite', self._ctrl.fault)
        self._refresh()
        self._safe_output()

    def _publish_command(self, t_ns: int, tau: list[float], now_ns: int) -> None:
        self._last_tau = tau
        self._last_command_ns = t_ns
        self._last_command = wrench_bytes(t_ns, tau, self._wrench_frame)
        self._cmd_pub.publish(self._last_command)
        if self._predictor is not None:
            self._predictor.record_command(t_ns, tau)
        self.supervisor.commanded(self._timeout_at(now_ns))
        if admission.holding(self.admission) != (self.supervisor.holding is not None):
            self._follow_activation_hold()
        if self.state != ACTIVE:
            self._refresh()
        self._alpha_pub.publish(alpha_hat_bytes(self._alpha_label,
                                                self._ctrl.theta_hat.tolist()))

    def _on_control_tick(self) -> None:
        """control_rate: a command from the newest state, predicted to now, with the
        reference at now; none from a state older than stale_timeout."""
        cfg, predictor = self.config, self._predictor
        if predictor.sample is None or self.state not in MAY_COMMAND:
            return
        now = self._now_ns()
        timeout = cfg.stale_timeout_ns
        if now - predictor.sample[0] > timeout:
            return                  # no command: the supervisor goes STALE by itself
        reference = admission.reference_at(self.admission, now, now, cfg)
        if reference is None or self._first_command_held():
            return
        if cfg.odom_delay_compensation:
            eta, eta_dot = predictor.predict(now)
        else:
            _, eta, eta_dot = predictor.sample
        tau = self._ctrl.command_values(now, eta, eta_dot, reference)
        if tau is None:
            self._fault()
        else:
            self._publish_command(now, tau, now)

    # --- diagnostics --------------------------------------------------------------------
    def status(self) -> diagnostics.ControllerStatus:
        """What /diagnostics reports now."""
        sup, now, ctrl, cfg = self.supervisor, self._timeout_now(), self._ctrl, self.config
        return diagnostics.ControllerStatus(
            state=self.state, reason=self.reason, lifecycle=sup.lifecycle,
            estop_latched=sup.estop.latched, law=cfg.law_name,
            output_age_s=None if sup.last_command is None else now - sup.last_command,
            saturated=ctrl.saturated, actuator_limited=ctrl.actuator_limited,
            estimates_in_bounds=ctrl.estimates_in_bounds(), adaptation_frozen=ctrl.frozen,
            publishers=sup.publishers, source_conflicts=sup.source_conflicts,
            qos_incompatible=self.qos_incompatible, messages_lost=self.messages_lost,
            rejected=self.rejected, odometry=self.odometry_rate.period_and_delay,
            rate_warning=rate_warning(cfg, self.odometry_rate),
            recent_rejections=sup.recent_rejections(now), gains_source=cfg.gains_source,
            k_d=cfg.law.k_d, lam=cfg.law.lam)

    def _publish_diagnostics_if_due(self) -> None:
        if self._diagnostics_due and \
                time.monotonic() - self._last_diagnostics >= DIAGNOSTICS_MIN_INTERVAL_S:
            self._publish_diagnostics()

    def _publish_diagnostics(self) -> None:
        self._diagnostics_due = False
        self._last_diagnostics = time.monotonic()
        status = self.status()
        msg = DiagnosticStatus(name=f'{self.get_fully_qualified_name()}: adaptive control',
                               hardware_id='auv', level=LEVELS[diagnostics.level(status)],
                               message=diagnostics.message(status))
        msg.values = [KeyValue(key=k, value=v) for k, v in diagnostics.values(status).items()]
        diag = DiagnosticArray(status=[msg])
        diag.header.stamp = self.get_clock().now().to_msg()
        self._diag_pub.publish(diag)

    def destroy_node(self) -> None:
        self._estop.close()
        super().destroy_node()

    def close(self) -> None:
        """Before the node goes: a last zero wrench, then wait for acknowledgements."""
        try:
            self._cmd_pub.publish(wrench_bytes(self._now_ns(), ZERO, self._wrench_frame))
        except Exception:       # noqa: BLE001 - the context may already be shut down
            return
        wait_for_acks(self._cmd_pub, self._alpha_pub)


def _model(config: ControllerNodeConfig) -> NominalModel:
    return NominalModel(config.nominal_mass, config.nominal_damping_linear,
                        config.nominal_damping_quadratic)


def main(args=None) -> None:
    run_node(ControllerNode, args)


if __name__ == '__main__':
    main()
