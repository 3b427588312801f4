"""controller_node: the control law between ``odom`` + ``reference`` and ``cmd_wrench``,
under one safety supervisor (supervisor.py) that decides what goes out.

A lifecycle node: it starts unconfigured and commands only once activated
(``autostart`` does both at start, for simulation); activation is refused while the
e-stop is latched, deactivation sends a zero wrench at once. In every state but ACTIVE
a zero wrench goes out at SAFE_OUTPUT_HZ, stamped with the node clock's now, so a driver
that keeps its last command never keeps a stale one.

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
they are too slow for K_D and Lambda. Services ``~/reset_estimates`` (Trigger),
``~/freeze_adaptation`` (SetBool), ``~/release_estop`` (Trigger), ``~/accept_navigation``
(Trigger). Frames: odometry and references in NED/FRD or REP-103 ENU/FLU, converted at
the boundary (frames.py); the wrench goes out in the body frame convention of the
odometry's child frame.
"""
from __future__ import annotations

import math
import time
from typing import Any, Callable

import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import Odometry
from rclpy.event_handler import PublisherEventCallbacks, SubscriptionEventCallbacks
from rclpy.lifecycle import LifecycleNode, LifecycleState, TransitionCallbackReturn
from std_msgs.msg import Bool, Float64MultiArray
from std_srvs.srv import SetBool, Trigger
from trajectory_msgs.msg import MultiDOFJointTrajectory

from auv_common.core import frames
from auv_common.ros import qos, topics
from auv_common.ros.messages import (
    alpha_hat_bytes,
    odometry_fields,
    reference_window,
    wrench_bytes,
    wrench_fields,
)
from auv_common.ros.node_main import run_node, wait_for_acks
from auv_common.ros.ros_parameters import declare

from . import admission
from .admission import AdmissionState, Answer, Verdict, admit_odometry, admit_reference
from .controller_config import CONTROLLER_PARAMETERS, ControllerNodeConfig
from .controller_core import ControllerCore
from .prediction import NominalModel, StatePredictor
from .rate_monitor import OdometryRate, timeout_problem
from .supervisor import ACTIVE, MAY_COMMAND, STALE, WAITING, Supervisor

SAFE_OUTPUT_HZ = 20.0
SUPERVISE_HZ = 10.0
DIAGNOSTICS_MIN_INTERVAL_S = 0.1    # state changes faster than this are batched
REJECTIONS = (*admission.REJECTIONS, 'command_nonfinite')
ZERO = (0.0, 0.0, 0.0, 0.0)
ESTOP_SOURCES = {'estop (best effort)': (qos.ESTOP_ANY, False),
                 'estop (transient local)': (qos.ESTOP_LATCHED, True)}


class ControllerNode(LifecycleNode):
    def __init__(self, **kwargs) -> None:
        super().__init__('controller', **kwargs)
        self._params = declare(self, CONTROLLER_PARAMETERS, self._on_config)
        cfg = self.config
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
        # steady, whatever the clock: what it waits for is DDS discovery and delivery
        self._listen_until = time.monotonic() + cfg.estop_listen
        self.supervisor = Supervisor(cfg.output_timeout, cfg.watchdog_timeout)
        self.state, self.reason = self.supervisor.decide(self._timeout_now())
        self.qos_incompatible = 0
        self.odometry_rate = OdometryRate()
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
        self._estop_subs = [
            self.create_subscription(Bool, 'estop', self._estop_callback(name, transient),
                                     profile, event_callbacks=self._sub_events(
                                         name, None, count_incompatible=not transient))
            for name, (profile, transient) in ESTOP_SOURCES.items()]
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
            self.trigger_configure()
            self.trigger_activate()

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
            log = self.get_logger()
            if state == ACTIVE:
                log.info(f'{state}: {reason}', throttle_duration_sec=1.0)
            else:
                log.warning(f'{state}: {reason}', throttle_duration_sec=1.0)
            self._diagnostics_due = True
            self._publish_diagnostics_if_due()

    def _update_freeze(self) -> None:
        self._ctrl.frozen = (self.freeze_requested or self._ctrl.fault is not None
                             or self.state not in (ACTIVE, WAITING))

    def _on_supervise_tick(self) -> None:
        for what, sub in (('odometry', self._odom_sub), ('reference', self._ref_sub)):
            self._count_sources(what, self.count_publishers(sub.topic_name))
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
        """Zero wrench (or, with watchdog_action hold and STALE, the last command),
        stamped with the node clock's now."""
        hold = self.state == STALE and self.config.watchdog_action == 'hold'
        now, tau = self._now_ns(), self._last_tau if hold else ZERO
        self._cmd_pub.publish(wrench_bytes(now, tau, self._wrench_frame))
        if self._predictor is not None:     # what the vehicle is given meanwhile
            self._predictor.record_command(now, tau)

    def _reject(self, what: str, detail: str) -> None:
        n = self.supervisor.reject(what, self._timeout_now())
        self.get_logger().warning(f'{what}: {detail} ({n} so far)', throttle_duration_sec=1.0)

    # --- lifecycle ----------------------------------------------------------------------
    def _transition(self, lifecycle: str) -> TransitionCallbackReturn:
        self.supervisor.lifecycle = lifecycle
        self._refresh()
        return TransitionCallbackReturn.SUCCESS

    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        return self._transition('inactive')

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        if self.supervisor.estop.latched:
            self.get_logger().error('activation refused: the e-stop is latched; call '
                                    '~/release_estop first')
            return TransitionCallbackReturn.FAILURE
        self.supervisor.restart()           # a FAULT is left too: the estimate kept is
        self._ctrl.fault = None             # the last good one
        admission.restart(self.admission)   # the navigation taken as it is now
        self.supervisor.navigation = None
        if self._predictor is not None:
            self._predictor.forget()
        return self._transition('active')

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        result = self._transition('inactive')
        self._safe_output()                 # zero at once
        return result

    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        return self._transition('unconfigured')

    def on_shutdown(self, state: LifecycleState) -> TransitionCallbackReturn:
        result = self._transition('finalized')
        self._safe_output()
        return result

    def on_error(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._transition('unconfigured')
        return TransitionCallbackReturn.SUCCESS

    # --- configuration and services ---------------------------------------------------
    def _on_config(self, config: ControllerNodeConfig) -> None:
        self._ctrl.reconfigure(config)      # new gains from the next sample; estimate kept
        self._alpha_label = ','.join(self._ctrl.names)
        self.supervisor.output_timeout = config.output_timeout
        self.supervisor.input_timeout = config.watchdog_timeout
        if self._predictor is not None:
            self._predictor.model = _model(config)
            self._predictor.max_prediction = config.max_prediction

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

    def _estop_callback(self, source: str, transient: bool) -> Callable[[Bool], None]:
        return lambda msg: self._on_estop(msg, source, transient)

    def _on_estop(self, msg: Bool, source: str = 'estop', transient: bool = False) -> None:
        if self.supervisor.estop.message(source, bool(msg.data), self._timeout_now(),
                                         transient):
            self.get_logger().error(f'e-stop LATCHED ({source})')
            self._refresh()
            self._safe_output()

    def _on_release_estop(self, _request, response):
        ok, message = self.supervisor.estop.release(self._timeout_now())
        response.success, response.message = ok, message
        if ok:
            self.get_logger().info(message)
        else:
            self.get_logger().warning(f'e-stop release refused: {message}')
        self._refresh()
        return response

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

    def _listening_for_estop(self) -> bool:
        """True during ``estop_listen`` after the start: a latched e-stop published before
        this node started reaches it only after discovery, and must win over the first
        command (a restarted controller with autostart would otherwise drive briefly)."""
        hold = time.monotonic() < self._listen_until
        reason = (f'listening {self.config.estop_listen:g} s after the start for a latched '
                  'e-stop before the first command') if hold else None
        if reason != self.supervisor.startup_hold:
            self.supervisor.startup_hold = reason
            self._refresh()
        return hold

    def _answer(self, answer: Answer, now: int) -> None:
        if self.state not in MAY_COMMAND:
            return                                     # nothing computed
        if self._listening_for_estop():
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
        if reference is None or self._listening_for_estop():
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
    def diagnostics_values(self) -> dict[str, str]:
        sup, now = self.supervisor, self._timeout_now()
        age = '' if sup.last_command is None else f'{now - sup.last_command:.3f}'
        return {
            'state': self.state, 'reason': self.reason, 'lifecycle': sup.lifecycle,
            'estop': 'latched' if sup.estop.latched else 'released',
            'law': self.config.law_name, 'output_age_s': age,
            'saturated_axes': ','.join(a for a, s in zip('XYZN', self._ctrl.saturated) if s),
            'actuator_limited_axes': ','.join(
                a for a, s in zip('XYZN', self._ctrl.actuator_limited) if s),
            'estimates_in_bounds': str(self._ctrl.estimates_in_bounds()).lower(),
            'adaptation_frozen': str(self._ctrl.frozen).lower(),
            'odom_publishers': str(sup.publishers['odometry']),
            'reference_publishers': str(sup.publishers['reference']),
            'source_conflicts': str(sup.source_conflicts),
            'qos_incompatible': str(self.qos_incompatible),
            'messages_lost': str(self.messages_lost),
            **{f'rejected_{k}': str(v) for k, v in self.rejected.items()},
            **self._rate_values()}

    def rate_warning(self) -> str | None:
        """Why the measured odometry rate and delay are too slow for the gains or the
        supervisor's timeouts, or None."""
        cfg, measured = self.config, self.odometry_rate.period_and_delay
        if measured is None:
            return None
        problems = [timeout_problem(measured[0], cfg.output_timeout, cfg.watchdog_timeout,
                                    cfg.control_period, measured[1],
                                    cfg.stale_timeout_ns / 1e9),
                    self.odometry_rate.problem(cfg.law_name, cfg.nominal_mass, cfg.law.k_d,
                                               cfg.law.lam, cfg.nominal_damping_linear,
                                               cfg.control_period,
                                               cfg.odom_delay_compensation,
                                               cfg.max_prediction)]
        return '; '.join(p for p in problems if p) or None

    def _rate_values(self) -> dict[str, str]:
        measured = self.odometry_rate.period_and_delay
        if measured is None:
            return {'odom_rate_hz': '', 'odom_delay_s': '', 'rate_warning': ''}
        return {'odom_rate_hz': f'{1.0 / measured[0]:.3g}', 'odom_delay_s': f'{measured[1]:.3g}',
                'rate_warning': self.rate_warning() or ''}

    def _publish_diagnostics_if_due(self) -> None:
        if self._diagnostics_due and \
                time.monotonic() - self._last_diagnostics >= DIAGNOSTICS_MIN_INTERVAL_S:
            self._publish_diagnostics()

    def _publish_diagnostics(self) -> None:
        self._diagnostics_due = False
        self._last_diagnostics = time.monotonic()
        status = DiagnosticStatus(name=f'{self.get_fully_qualified_name()}: adaptive control',
                                  hardware_id='auv')
        if self.state != ACTIVE:
            status.level = DiagnosticStatus.ERROR
        elif (self.supervisor.recent_rejections(self._timeout_now())
              or self.rate_warning()):
            status.level = DiagnosticStatus.WARN
        else:
            status.level = DiagnosticStatus.OK
        warning = self.rate_warning()
        status.message = f'{self.state}: {self.reason}' + (f'; {warning}' if warning else '')
        status.values = [KeyValue(key=k, value=v) for k, v in self.diagnostics_values().items()]
        diag = DiagnosticArray(status=[status])
        diag.header.stamp = self.get_clock().now().to_msg()
        self._diag_pub.publish(diag)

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
