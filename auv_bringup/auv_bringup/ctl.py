"""auv-ctl: operate the controller and the trajectory from a shell, with rclpy alone (no
ros2 command line needed), through their standard interfaces: the controller's lifecycle
services (lifecycle_msgs), its release_estop service, the estop topic and /diagnostics,
the trajectory's start and hold services (std_srvs/Trigger).

    auv-ctl status          lifecycle state, supervisor state and reason, e-stop, input rates
    auv-ctl activate        configure if needed, then activate: it holds the vehicle's pose
    auv-ctl start           the trajectory's path, placed at the vehicle, from rest
    auv-ctl hold            the path comes to rest along itself and stays there
    auv-ctl estop           latch the e-stop (zero wrench until released and activated)
    auv-ctl release         release auv-ctl's e-stop, then the latch (refused while another
                            e-stop publisher says true); activate to command again
    auv-ctl deactivate      zero wrench at once

Exit status 0 when done, 1 with a one-line reason when refused or when nothing answers
within ``--timeout`` seconds, 2 for a wrong command line. Like the project's nodes it
discovers on this host only unless ROS_AUTOMATIC_DISCOVERY_RANGE says otherwise, and
uses ROS_DOMAIN_ID as given.
"""
from __future__ import annotations

import argparse
import os
import sys
import time
from typing import Any, Callable, Sequence

DEFAULT_NAMESPACE = '/auv'
DEFAULT_TIMEOUT_S = 5.0
DIAGNOSTICS_NAME = ': adaptive control'        # the controller's status: '<node>: ...'
RELEASE_RETRY_S = 0.5
COMMANDS = ('status', 'activate', 'deactivate', 'estop', 'release', 'start', 'hold')


class Refused(Exception):
    """What went wrong, in one line (exit status 1)."""


class Operator:
    """A node of this process that talks to the controller and trajectory of
    ``namespace``; every wait is bounded by ``timeout`` s."""

    def __init__(self, namespace: str, timeout: float) -> None:
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.qos import QoSProfile, ReliabilityPolicy

        from auv_bringup.processes import local_environment
        os.environ.update(local_environment(os.environ))
        self.namespace = '/' + namespace.strip('/')
        self.controller = f'{self.namespace}/controller'
        self.trajectory = f'{self.namespace}/trajectory'
        self.timeout = timeout
        self.ctx = rclpy.Context()
        rclpy.init(args=[], context=self.ctx)
        self.node = rclpy.create_node(f'auv_ctl_{os.getpid()}', context=self.ctx,
                                      start_parameter_services=False)
        self.executor = SingleThreadedExecutor(context=self.ctx)
        self.executor.add_node(self.node)
        self.status: Any = None               # the controller's newest DiagnosticStatus
        self.node.create_subscription(DiagnosticArray, '/diagnostics', self._on_diagnostics,
                                      QoSProfile(depth=10,
                                                 reliability=ReliabilityPolicy.RELIABLE))

    def close(self) -> None:
        import rclpy
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.ctx)

    def _on_diagnostics(self, msg: Any) -> None:
        for status in msg.status:
            if status.name == self.controller + DIAGNOSTICS_NAME:
                self.status = status

    def values(self) -> dict[str, str]:
        return {} if self.status is None else {kv.key: kv.value for kv in self.status.values}

    def spin_until(self, done: Callable[[], bool], timeout: float | None = None) -> bool:
        deadline = time.monotonic() + (self.timeout if timeout is None else timeout)
        while not done():
            if time.monotonic() > deadline:
                return False
            self.executor.spin_once(timeout_sec=0.02)
        return True

    def domain(self) -> str:
        return os.environ.get('ROS_DOMAIN_ID') or '0'

    def call(self, srv_type: Any, service: str, request: Any, who: str) -> Any:
        """The answer of ``service``; Refused when it is not there or does not answer."""
        client = self.node.create_client(srv_type, service)
        try:
            if not self.spin_until(client.service_is_ready):
                raise Refused(f'no {who} answers at {service} within {self.timeout:g} s: is '
                              f'it running, in namespace {self.namespace}, on ROS_DOMAIN_ID '
                              f'{self.domain()}?')
            future = client.call_async(request)
            if not self.spin_until(future.done) or future.result() is None:
                raise Refused(f'{service} did not answer within {self.timeout:g} s')
            return future.result()
        finally:
            self.node.destroy_client(client)

    # --- the controller's lifecycle -----------------------------------------------------
    def lifecycle_state(self) -> tuple[int, str]:
        from lifecycle_msgs.srv import GetState
        state = self.call(GetState, f'{self.controller}/get_state', GetState.Request(),
                          'controller').current_state
        return state.id, state.label

    def transition(self, transition_id: int, label: str) -> None:
        from lifecycle_msgs.srv import ChangeState
        request = ChangeState.Request()
        request.transition.id, request.transition.label = transition_id, label
        answer = self.call(ChangeState, f'{self.controller}/change_state', request,
                           'controller')
        if not answer.success:
            self.spin_until(lambda: self.status is not None, timeout=1.5)
            why = self.values().get('reason') or 'no reason on /diagnostics'
            raise Refused(f'{label} refused by {self.controller}: {why}')

    def wait_status(self, done: Callable[[dict[str, str]], bool] = lambda v: True,
                    timeout: float | None = None) -> bool:
        return self.spin_until(lambda: self.status is not None and done(self.values()),
                               timeout)


def status(op: Operator) -> str:
    _, label = op.lifecycle_state()
    print(f'controller {op.controller}: lifecycle {label}', flush=True)
    if not op.wait_status():
        raise Refused(f'no /diagnostics from {op.controller} within {op.timeout:g} s')
    v = op.values()
    lines = []
    lines.append(f'supervisor: {v.get("state", "?")}: {v.get("reason", "")}')
    lines.append(f'e-stop: {v.get("estop", "?")}')
    rate, delay = v.get('odom_rate_hz', ''), v.get('odom_delay_s', '')
    lines.append(f'odometry: {rate} Hz, {delay} s late' if rate else
                 'odometry: not measured yet')
    lines.append(f'publishers: odometry {v.get("odom_publishers", "?")}, reference '
                 f'{v.get("reference_publishers", "?")}')
    for key, what in (('gains', 'gains'), ('rate_warning', 'warning')):
        if v.get(key):
            lines.append(f'{what}: {v[key]}')
    return '\n'.join(lines)


def activate(op: Operator) -> str:
    from lifecycle_msgs.msg import State, Transition
    state, label = op.lifecycle_state()
    if state == State.PRIMARY_STATE_ACTIVE:
        return f'{op.controller} is already active'
    if state == State.PRIMARY_STATE_UNCONFIGURED:
        op.transition(Transition.TRANSITION_CONFIGURE, 'configure')
    elif state != State.PRIMARY_STATE_INACTIVE:
        raise Refused(f'{op.controller} is {label}: it cannot be activated from there')
    op.transition(Transition.TRANSITION_ACTIVATE, 'activate')
    return (f'{op.controller} active: it holds the pose the vehicle has now; auv-ctl start '
            'starts the path')


def deactivate(op: Operator) -> str:
    from lifecycle_msgs.msg import State, Transition
    state, label = op.lifecycle_state()
    if state != State.PRIMARY_STATE_ACTIVE:
        return f'{op.controller} is {label}: not commanding'
    op.transition(Transition.TRANSITION_DEACTIVATE, 'deactivate')
    return f'{op.controller} inactive: zero wrench'


def _button(op: Operator, value: bool) -> Any:
    """auv-ctl's own e-stop button on ``<namespace>/estop``: says ``value``, reliable and
    transient local (so it matches both of the controller's e-stop subscriptions and a
    release can read it), delivered and acknowledged before this process ends."""
    from rclpy.duration import Duration
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from std_msgs.msg import Bool
    topic = f'{op.namespace}/estop'
    pub = op.node.create_publisher(Bool, topic, QoSProfile(
        depth=1, reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL))
    if not op.spin_until(lambda: pub.get_subscription_count() > 0):
        raise Refused(f'no subscriber of {topic} within {op.timeout:g} s: no controller is '
                      f'running in {op.namespace} on ROS_DOMAIN_ID {op.domain()}')
    pub.publish(Bool(data=value))
    return pub.wait_for_all_acked(Duration(seconds=op.timeout))


def estop(op: Operator) -> str:
    acked = _button(op, True)
    if not op.wait_status(lambda v: v.get('estop') == 'latched'):
        heard = 'acknowledged' if acked else 'not acknowledged'
        raise Refused(f'e-stop sent on {op.namespace}/estop ({heard}), but {op.controller} '
                      f'has not reported it latched within {op.timeout:g} s')
    return (f'e-stop latched on {op.controller}: zero wrench; auv-ctl release, then auv-ctl '
            'activate, to command again')


def release(op: Operator) -> str:
    """auv-ctl's button says false (released), then the controller is asked to release
    the latch, again until --timeout while it refuses: it refuses while any other e-stop
    publisher says true, or said true a moment ago."""
    from std_srvs.srv import Trigger
    _button(op, False)
    deadline = time.monotonic() + op.timeout
    while True:
        answer = op.call(Trigger, f'{op.controller}/release_estop', Trigger.Request(),
                         'controller')
        if answer.success:
            return answer.message or 'e-stop released'
        if time.monotonic() + RELEASE_RETRY_S > deadline:
            raise Refused(f'release refused: {answer.message}')
        op.spin_until(lambda: False, timeout=RELEASE_RETRY_S)


def _trajectory(name: str) -> Callable[[Operator], str]:
    def command(op: Operator) -> str:
        from std_srvs.srv import Trigger
        answer = op.call(Trigger, f'{op.trajectory}/{name}', Trigger.Request(),
                         'trajectory')
        if not answer.success:
            raise Refused(answer.message)
        return answer.message
    return command


ACTIONS: dict[str, Callable[[Operator], str]] = {
    'status': status, 'activate': activate, 'deactivate': deactivate, 'estop': estop,
    'release': release, 'start': _trajectory('start'), 'hold': _trajectory('hold')}


def build_parser() -> argparse.ArgumentParser:
    doc = __doc__ or ''
    parser = argparse.ArgumentParser(
        prog='auv-ctl', description=doc.split('\n\n')[0],
        epilog=doc.split('\n\n')[1], formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('command', choices=COMMANDS)
    parser.add_argument('--namespace', default=DEFAULT_NAMESPACE,
                        help='namespace of the controller and trajectory nodes '
                             f'(default {DEFAULT_NAMESPACE})')
    parser.add_argument('--timeout', type=_timeout, default=DEFAULT_TIMEOUT_S,
                        help='seconds to wait for an answer (default %(default)g)')
    return parser


def _timeout(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f'not a number: {text!r}') from None
    if not 0.1 <= value <= 600.0:
        raise argparse.ArgumentTypeError(f'must be 0.1-600 s, got {text}')
    return value


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    namespace = args.namespace.strip('/')
    if not namespace or not all(p.isidentifier() for p in namespace.split('/')):
        build_parser().error(f'--namespace must be a ROS namespace such as /auv, got '
                             f'{args.namespace!r}')
    op = Operator(args.namespace, args.timeout)
    try:
        print(ACTIONS[args.command](op), flush=True)
        return 0
    except Refused as exc:
        print(f'auv-ctl {args.command}: {exc}', file=sys.stderr, flush=True)
        return 1
    except KeyboardInterrupt:
        return 130
    finally:
        op.close()


if __name__ == '__main__':
    sys.exit(main())
