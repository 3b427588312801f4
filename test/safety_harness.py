"""What the safety tests share: the controller and trajectory processes on the wall clock,
a vehicle that keeps what it sent, an observer that records everything the controller
says (every cmd_wrench with its publish time, every /diagnostics status), calls its
services and parameters, and the rules every safety test asserts over its whole run.

Only public interfaces are used: topics, parameters, services and lifecycle services
of ``/auv/controller``, and /diagnostics. Publish times are the DDS source timestamps
(system clock, as ``time.time()``): a gap is the controller's, not this process's.
"""
from __future__ import annotations

import math
import threading
import time
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Iterator

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import Transform, Twist, WrenchStamped
from lifecycle_msgs.msg import Transition
from lifecycle_msgs.srv import ChangeState, GetState
from nav_msgs.msg import Odometry
from process_waits import wait_until
from rclpy.parameter import Parameter, parameter_value_to_python
from rclpy.parameter_client import AsyncParameterClient
from std_srvs.srv import Trigger
from trajectory_msgs.msg import MultiDOFJointTrajectory, MultiDOFJointTrajectoryPoint
from vehicle_emulator import VehicleEmulator

from auv_bringup.processes import (
    NodeProcess,
    parameters_yaml,
    permitted_rt_priority,
    ros_environment,
    start_node,
)
from auv_common.ros.dds_profile import PROFILES_ENV
from auv_common.testing import SpunNode, Status, record_qos

MAX_GAP_S = 0.6           # the longest silence allowed on cmd_wrench once the loop runs
SAFE_RATE_HZ = 10.0       # the least rate of the safe output
DIAG_MAX_GAP_S = 2.5      # /diagnostics comes at >= 1 Hz: twice that, and a margin
WAIT_S = 30.0             # every wait is bounded; generous, a loaded machine is slow
CONTROLLER = '/auv/controller'
STATES = ('INACTIVE', 'WAITING', 'ACTIVE', 'STALE', 'ESTOP', 'FAULT', 'CONFLICT', 'NAVIGATION')
WALL_CLOCK = ('-p', 'use_sim_time:=false')
CONFIGURE = Transition.TRANSITION_CONFIGURE
ACTIVATE = Transition.TRANSITION_ACTIVATE
DEACTIVATE = Transition.TRANSITION_DEACTIVATE
RECORD_QOS = record_qos()    # every message of a reliable publisher, nothing replayed


def stamp_ns(stamp) -> int:
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def set_stamp(stamp, t_ns: int) -> None:
    stamp.sec, stamp.nanosec = divmod(t_ns, 1_000_000_000)


# --- what the controller says ---------------------------------------------------------
@dataclass(frozen=True)
class Command:
    sent: float                          # publish time, s (system clock)
    stamp_ns: int
    frame_id: str
    values: tuple[float, ...]            # force x, y, z, torque x, y, z as received

    @property
    def is_zero(self) -> bool:
        return not any(self.values)


def _sent_s(info) -> float:
    return info['source_timestamp'] / 1e9


class Observer(SpunNode):
    """An rclpy node in this process (``/auv/safety_observer``), spun on a thread."""

    def __init__(self, domain: int) -> None:
        super().__init__('safety_observer', domain)
        self._lock = threading.Lock()
        self._commands: list[Command] = []
        self._statuses: list[Status] = []
        self.node.create_subscription(WrenchStamped, 'cmd_wrench', self._heard_command, RECORD_QOS)
        self.node.create_subscription(DiagnosticArray, '/diagnostics', self._heard_status,
                                      RECORD_QOS)
        self._change_state = self.node.create_client(ChangeState,
                                                     f'{CONTROLLER}/change_state')
        self._get_state = self.node.create_client(GetState, f'{CONTROLLER}/get_state')
        self._release = self.node.create_client(Trigger, f'{CONTROLLER}/release_estop')
        self._accept = self.node.create_client(Trigger, f'{CONTROLLER}/accept_navigation')
        self._params = AsyncParameterClient(self.node, CONTROLLER)
        self.start()

    def _heard_command(self, msg: WrenchStamped, info) -> None:
        f, t = msg.wrench.force, msg.wrench.torque
        cmd = Command(_sent_s(info), stamp_ns(msg.header.stamp), msg.header.frame_id,
                      (f.x, f.y, f.z, t.x, t.y, t.z))
        with self._lock:
            self._commands.append(cmd)

    def _heard_status(self, msg: DiagnosticArray, info) -> None:
        found = [Status(_sent_s(info), s.name, s.level, s.message,
                        {kv.key: kv.value for kv in s.values})
                 for s in msg.status if 'adaptive control' in s.name]
        with self._lock:
            self._statuses.extend(found)

    # --- records ----------------------------------------------------------------------
    def commands(self, since: float = -math.inf, until: float = math.inf) -> list[Command]:
        with self._lock:
            return [c for c in self._commands if since <= c.sent <= until]

    def statuses(self, since: float = -math.inf, until: float = math.inf) -> list[Status]:
        with self._lock:
            return [s for s in self._statuses if since <= s.sent <= until]

    def wait_status(self, predicate: Callable[[Status], bool], what: str,
                    procs: dict[str, NodeProcess], since: float | None = None,
                    timeout: float = WAIT_S) -> Status:
        """The first status sent after ``since`` (default: now) that satisfies
        ``predicate``; fails with the last statuses and the logs otherwise."""
        since = time.time() if since is None else since
        found: list[Status] = []

        def seen() -> bool:
            found[:] = [s for s in self.statuses(since) if predicate(s)]
            return bool(found)
        try:
            wait_until(seen, timeout, what, procs)
        except AssertionError as exc:
            last = [f'{s.state}: {s.reason}' for s in self.statuses(since)[-5:]]
            raise AssertionError(f'{exc}\nlast statuses: {last}\nobserver errors: '
                                 f'{self.errors[:3]}') from None
        return found[0]

    def wait_state(self, state: str, procs: dict[str, NodeProcess],
                   since: float | None = None, timeout: float = WAIT_S) -> Status:
        return self.wait_status(lambda s: s.state == state, f'state {state}', procs, since,
                                timeout)

    def wait_first_command(self, procs: dict[str, NodeProcess],
                           timeout: float = WAIT_S) -> Command:
        """The first cmd_wrench this observer received: the loop has started."""
        wait_until(self.commands, timeout, 'the first cmd_wrench', procs)
        return self.commands()[0]

    def wait_commands_after(self, t: float, procs: dict[str, NodeProcess],
                            timeout: float = WAIT_S) -> None:
        """Until a command and a status sent after ``t`` have arrived: from one reliable
        writer, in order, so every earlier one has arrived too."""
        wait_until(lambda: self.commands(since=t) and self.statuses(since=t), timeout,
                   'a command and a status sent after the end of the run', procs)

    # --- the controller's services and parameters -------------------------------------
    def _call(self, client, request):
        return self.call(client, request, WAIT_S)

    def transition(self, transition_id: int, label: str = '') -> bool:
        """A lifecycle transition of the controller (lifecycle_msgs/Transition id, or
        its label): the answer."""
        request = ChangeState.Request()
        request.transition.id, request.transition.label = transition_id, label
        return self._call(self._change_state, request).success

    def lifecycle_state(self) -> str:
        if not self._get_state.wait_for_service(timeout_sec=WAIT_S):
            raise AssertionError(f'service {self._get_state.srv_name} not available')
        answer = self.ask(lambda: self._get_state.call_async(GetState.Request()),
                          self._get_state.srv_name, WAIT_S)
        return answer.current_state.label

    def release_estop(self) -> Trigger.Response:
        return self._call(self._release, Trigger.Request())

    def accept_navigation(self) -> Trigger.Response:
        return self._call(self._accept, Trigger.Request())

    def get_parameters(self, names: list[str]) -> dict[str, Any]:
        """The controller's values of ``names``, read through its parameter service."""
        if not self._params.wait_for_services(timeout_sec=WAIT_S):
            raise AssertionError('the controller\'s parameter services are not available')
        response = self.ask(lambda: self._params.get_parameters(names), 'get_parameters',
                            WAIT_S)
        return {n: parameter_value_to_python(v) for n, v in zip(names, response.values)}

    def set_parameter(self, name: str, value: Any):
        """The controller's SetParametersResult for ``name := value``."""
        if not self._params.wait_for_services(timeout_sec=WAIT_S):
            raise AssertionError('the controller\'s parameter services are not available')
        future = self._params.set_parameters([Parameter(name, value=value)])
        return self.result(future, 'set_parameters', WAIT_S).results[0]


# --- the node processes -------------------------------------------------------------
class Nodes:
    """The controller and trajectory processes of a test module, on the wall clock,
    each ended by its pid (``stop``, ``stop_all``). Where this process may give it, they
    run with the real-time priority auv-sim gives a real-time loop (SCHED_FIFO), as on a
    vehicle: a busy machine then cannot starve them into a silence the suite would
    count against the controller."""

    def __init__(self, tmp: Path, domain: int) -> None:
        self.tmp = tmp
        self.env = ros_environment(domain, 'LOCALHOST')
        self.rt_priority, _ = permitted_rt_priority('auto', 'realtime')
        self.procs: dict[str, NodeProcess] = {}
        self._starts = 0

    def start(self, name: str, params: dict[str, Any] | None = None,
              autostart: bool = True, profile: bool = True) -> NodeProcess:
        """``name`` (controller or trajectory) with ``params`` over its defaults;
        the controller configures and activates itself if ``autostart``. Without
        ``profile`` the process runs without the project's Fast DDS profile, as
        ``ros2 run`` starts it (participants announce themselves every 3 s)."""
        self.stop(name)
        self._starts += 1
        params_file = self.tmp / f'{name}-{self._starts}.yaml'
        params_file.write_text(parameters_yaml({name: params or {}}))
        args = WALL_CLOCK
        if name == 'controller':
            args += ('-p', f'autostart:={str(autostart).lower()}')
        env = self.env if profile else {k: v for k, v in self.env.items()
                                        if k != PROFILES_ENV}
        proc = start_node(name, params_file, env, self.tmp / f'logs-{self._starts}',
                          'auv', args, rt_priority=self.rt_priority)
        self.procs[name] = proc
        return proc

    def stop(self, name: str) -> None:
        proc = self.procs.pop(name, None)
        if proc is not None:
            proc.stop(grace=10.0)

    def stop_all(self) -> None:
        for name in list(self.procs):
            self.stop(name)


@contextmanager
def running(tmp: Path, domain: int) -> Iterator[tuple[Nodes, Observer]]:
    """Processes and an observer on ``domain``; all ended when the block ends."""
    observer = Observer(domain)
    nodes = Nodes(tmp, domain)
    try:
        yield nodes, observer
    finally:
        try:
            nodes.stop_all()
        finally:
            observer.close()


# --- the vehicle --------------------------------------------------------------------
Fault = Callable[[Odometry], 'bool | None']     # edits a message; False: left it alone


class RecordingVehicle(VehicleEmulator):
    """The vehicle emulator, keeping the stamp of every odometry message it sent and
    of those a fault edited (``fault``; one that returns False left that message as it
    was): no command may answer one of those."""

    def __init__(self, domain_id: int, fault: Fault | None = None, **kwargs) -> None:
        self.sent_stamps: set[int] = set()
        self.bad_stamps: set[int] = set()
        self._fault = fault
        self._fault_count: int | None = None
        self._record_lock = threading.Lock()
        super().__init__(domain_id, tamper=self._edit, **kwargs)

    def _edit(self, msg: Odometry) -> None:
        with self._record_lock:
            fault = self._fault
            if fault is None:
                return
            if self._fault_count is not None:
                self._fault_count -= 1
                if self._fault_count <= 0:
                    self._fault = None
        if fault(msg) is not False:        # a fault returns False for a message it left
            with self._record_lock:
                self.bad_stamps.add(stamp_ns(msg.header.stamp))

    def set_fault(self, fault: Fault | None, count: int | None = None) -> None:
        """Edit the odometry sent from now on with ``fault`` (None: no more), on the next
        ``count`` messages only if given."""
        with self._record_lock:
            self._fault, self._fault_count = fault, count

    def publish_odometry(self, msg: Odometry) -> None:
        with self._record_lock:
            self.sent_stamps.add(stamp_ns(msg.header.stamp))
        super().publish_odometry(msg)

    def good_stamps(self) -> set[int]:
        with self._record_lock:
            return self.sent_stamps - self.bad_stamps


def wait_tracking(observer: Observer, vehicle: RecordingVehicle,
                  procs: dict[str, NodeProcess], since: float | None = None) -> Status:
    """Until a non-zero wrench answers an odometry message of ``vehicle`` sent after
    ``since`` (default: now) and a status after it says ACTIVE; that status."""
    since = time.time() if since is None else since
    answered: list[Command] = []

    def answering() -> bool:
        good = vehicle.good_stamps()
        answered[:] = [c for c in observer.commands(since)
                       if not c.is_zero and c.stamp_ns in good and c.stamp_ns >= since * 1e9]
        return bool(answered)
    wait_until(answering, WAIT_S, 'wrenches answering the vehicle', procs)
    return observer.wait_state('ACTIVE', procs, since=answered[0].sent)


@dataclass
class Loop:
    """A test module's controller (and trajectory node) on ``domain``, its observer, the
    limits and input bounds read from its parameters, and a vehicle if it has one."""

    domain: int
    nodes: Nodes
    observer: Observer
    limits: tuple[float, ...]
    bounds: dict[str, Any]
    vehicle: RecordingVehicle | None = None

    @property
    def procs(self) -> dict[str, NodeProcess]:
        return self.nodes.procs


@contextmanager
def loop_on(tmp: Path, domain: int, *, trajectory: bool = True, vehicle: bool = True,
            autostart: bool = True, bounds: tuple[str, ...] = (),
            controller: dict[str, Any] | None = None) -> Iterator[Loop]:
    """The controller (with ``controller`` parameters; configured and activated at start
    if ``autostart``), the trajectory node if ``trajectory``, a vehicle if ``vehicle``
    (started first), and the parameters named in ``bounds``; everything ended when the
    block ends."""
    with running(tmp, domain) as (nodes, observer):
        the_vehicle = RecordingVehicle(domain) if vehicle else None
        try:
            nodes.start('controller', controller, autostart=autostart)
            if trajectory:
                nodes.start('trajectory')
            values = observer.get_parameters(list(bounds)) if bounds else {}
            yield Loop(domain, nodes, observer, limits_of(observer), values, the_vehicle)
        finally:
            if the_vehicle is not None:
                the_vehicle.close()


# --- waits of the tests ---------------------------------------------------------------
RETRY_S = 0.5           # how often a release is asked for again, as an operator would


def released_when_clear(observer: Observer, procs: dict[str, NodeProcess], what: str) -> str:
    """Call ``~/release_estop`` every RETRY_S until it succeeds (bounded by WAIT_S);
    its answer."""
    answer: list[str] = []

    def release() -> bool:
        response = observer.release_estop()
        if response.success:
            answer.append(response.message)
        return response.success
    wait_until(release, WAIT_S, f'release_estop to succeed {what}', procs, poll=RETRY_S)
    return answer[0]


BUTTON_PERIOD_S = 0.2    # how often a held button's driver sends its value again


def repeat_until(pub, message, done: Callable[[], bool], what: str,
                 procs: dict[str, NodeProcess]) -> None:
    """Publish ``message`` every BUTTON_PERIOD_S until ``done()`` (bounded by WAIT_S), as a
    held button's driver does: a best-effort message is never sent again, so one alone
    may be lost."""
    def sent_and_done() -> bool:
        pub.publish(message)
        return done()
    wait_until(sent_and_done, WAIT_S, what, procs, poll=BUTTON_PERIOD_S)


def lasting(seconds: float) -> None:
    """Let what the test set up (a fault, a state, a held button) last ``seconds`` of
    wall time: the span over which the rules of the run (check_run, over every message)
    and the test's own assertions must hold. The caller says which rule and why that
    span; nothing waits for anything here."""
    time.sleep(seconds)


# --- a reference source of the test's own -----------------------------------------
REFERENCE_DT_NS = 20_000_000
START_POSE = (0.0, 10.0, 10.0, math.pi / 3)     # the vehicle emulator's initial pose (NED)


def reference_point(t: float) -> dict[str, tuple[float, ...]]:
    """A gentle surge oscillation about START_POSE at ``t`` s: pose, rate, acceleration
    as a window point carries them (world frame NED, yaw about z)."""
    x0, y0, z0, psi = START_POSE
    return {'translation': (x0 + 0.2 * math.sin(0.5 * t), y0, z0),
            'rotation': (0.0, 0.0, math.sin(psi / 2), math.cos(psi / 2)),
            'linear_velocity': (0.1 * math.cos(0.5 * t), 0.0, 0.0),
            'angular_velocity': (0.0, 0.0, 0.0),
            'linear_acceleration': (-0.05 * math.sin(0.5 * t), 0.0, 0.0),
            'angular_acceleration': (0.0, 0.0, 0.0)}


class ReferenceSource:
    """Reference windows (trajectory_msgs/MultiDOFJointTrajectory) from the observer's
    node, as any trajectory publisher sends them: every 0.1 s a window from 0.1 s before
    now to 0.5 s after, samples every 20 ms, frame ``odom_ned``. ``edit`` (a function
    that changes a point's dict, from the first window if given to the constructor)
    makes its values absurd; ``frame_id`` may be changed."""

    def __init__(self, observer: Observer,
                 edit: Callable[[dict[str, tuple[float, ...]]], None] | None = None) -> None:
        self.observer = observer
        self.edit = edit
        self.frame_id = 'odom_ned'
        self.sent = 0
        self.t0 = time.time()             # the path's time 0 (system clock, s)
        self._publisher = observer.node.create_publisher(MultiDOFJointTrajectory, 'reference',
                                                   10)
        self._timer = observer.node.create_timer(0.1, self._publish)

    def window(self) -> MultiDOFJointTrajectory:
        dt = REFERENCE_DT_NS
        start_ns = (time.time_ns() - 100_000_000) // dt * dt
        msg = MultiDOFJointTrajectory()
        set_stamp(msg.header.stamp, start_ns)
        msg.header.frame_id = self.frame_id
        msg.joint_names = ['base_link']
        edit = self.edit
        for i in range(31):
            values = reference_point((start_ns + i * dt) / 1e9 - self.t0)
            if edit is not None:
                edit(values)
            transform, velocity, acceleration = Transform(), Twist(), Twist()
            (transform.translation.x, transform.translation.y,
             transform.translation.z) = values['translation']
            (transform.rotation.x, transform.rotation.y, transform.rotation.z,
             transform.rotation.w) = values['rotation']
            velocity.linear.x, velocity.linear.y, velocity.linear.z = values['linear_velocity']
            (velocity.angular.x, velocity.angular.y,
             velocity.angular.z) = values['angular_velocity']
            (acceleration.linear.x, acceleration.linear.y,
             acceleration.linear.z) = values['linear_acceleration']
            (acceleration.angular.x, acceleration.angular.y,
             acceleration.angular.z) = values['angular_acceleration']
            point = MultiDOFJointTrajectoryPoint(transforms=[transform],
                                                 velocities=[velocity],
                                                 accelerations=[acceleration])
            set_stamp(point.time_from_start, i * dt)
            msg.points.append(point)
        return msg

    def _publish(self) -> None:
        self._publisher.publish(self.window())
        self.sent += 1

    def close(self) -> None:
        self.observer.destroy_timer(self._timer)
        self.observer.node.destroy_publisher(self._publisher)


# --- the rules of every safety test -------------------------------------------------
def limits_of(observer: Observer) -> tuple[float, ...]:
    """The controller's wrench limits, as its parameters give them, per field of a
    wrench (force x, y, z, torque x, y, z; 0 where a 4-DOF command has nothing). The
    suite runs the vehicle preset (the default), whose values the ``saturation``
    parameter holds unless set, or custom."""
    params = observer.get_parameters(['saturation_preset', 'saturation'])
    assert params['saturation_preset'] in ('vehicle', 'custom'), params
    saturation = params['saturation']
    assert saturation and all(math.isfinite(v) and v > 0.0 for v in saturation), saturation
    if len(saturation) == 4:
        x, y, z, n = saturation
        return (x, y, z, 0.0, 0.0, n)
    assert len(saturation) == 6, saturation
    return tuple(saturation)


def assert_safe_output(run: Run, since: float, until: float) -> None:
    """From ``since`` to ``until`` only zero wrenches, at SAFE_RATE_HZ at least."""
    cmds = [c for c in run.commands if since <= c.sent <= until]
    assert all(c.is_zero for c in cmds), [c for c in cmds if not c.is_zero][:3]
    assert len(cmds) >= SAFE_RATE_HZ * (until - since) - 1, (len(cmds), until - since)


def within(cmd: Command, limits: tuple[float, ...]) -> bool:
    return all(math.isfinite(v) and abs(v) <= lim * (1.0 + 1e-12)
               for v, lim in zip(cmd.values, limits))


def longest_gap(times: list[float], since: float, until: float) -> tuple[float, float]:
    """(length, start) of the longest time without one of ``times`` in [since, until]."""
    edges = [since, *sorted(times), until]
    return max((b - a, a) for a, b in zip(edges, edges[1:]))


@dataclass
class Run:
    """What a test observed from ``since`` to ``until`` (system clock, s)."""

    commands: list[Command]
    statuses: list[Status]
    since: float
    until: float

    def states(self) -> set[str]:
        return {s.state for s in self.statuses}

    def nonzero(self) -> list[Command]:
        return [c for c in self.commands if not c.is_zero]


def check_run(observer: Observer, limits: tuple[float, ...], since: float, until: float,
              procs: dict[str, NodeProcess], vehicle: RecordingVehicle | None = None,
              hold_s: float | None = None) -> Run:
    """Assert the rules of every safety test over the run from ``since`` to ``until``:
    - every wrench finite and within ``limits``;
    - no gap in cmd_wrench longer than MAX_GAP_S (silence fails like a bad value);
    - /diagnostics at least every DIAG_MAX_GAP_S, each status with its state and reason
      ("STATE: reason"), OK only in ACTIVE and ERROR in every other state;
    - between two statuses of a state other than ACTIVE only zero wrenches (with
      ``hold_s``, watchdog_action hold: or a law command again, as it was, within
      ``hold_s`` of its first publication);
    - no non-zero wrench answers (carries the stamp of) an odometry message the
      ``vehicle``'s fault edited."""
    observer.wait_commands_after(until, procs)
    assert not observer.errors, f'the observer failed: {observer.errors[:3]}'
    run = Run(observer.commands(since, until), observer.statuses(since, until), since, until)
    assert run.commands, 'no cmd_wrench at all'
    bad = [c for c in run.commands if not within(c, limits)]
    assert not bad, f'{len(bad)} wrenches beyond the limits {limits}: {bad[:3]}'
    gap, start = longest_gap([c.sent for c in run.commands], since, until)
    assert gap <= MAX_GAP_S, (f'cmd_wrench silent for {gap:.3f} s from {start - since:.3f} s '
                              f'into the run; statuses then: '
                              f'{[s.message for s in run.statuses if start - 1 <= s.sent][:5]}')
    assert run.statuses, 'no /diagnostics status at all'
    diag_gap, start = longest_gap([s.sent for s in run.statuses], since, until)
    assert diag_gap <= DIAG_MAX_GAP_S, (f'/diagnostics silent for {diag_gap:.3f} s from '
                                        f'{start - since:.3f} s into the run')
    for s in run.statuses:
        assert s.state in STATES and s.reason, (s.message, s.values)
        assert s.message.upper().startswith(s.state) and s.reason in s.message, s.message
        if s.state == 'ACTIVE':
            assert s.level != DiagnosticStatus.ERROR, s.message
        else:
            assert s.level == DiagnosticStatus.ERROR, (s.level, s.message)
    statuses = observer.statuses(since - DIAG_MAX_GAP_S, until + DIAG_MAX_GAP_S)
    first = {}                                  # (stamp, values) -> first publication
    for c in observer.commands():
        first.setdefault((c.stamp_ns, c.values), c.sent)

    def held(c: Command) -> bool:
        return hold_s is not None and c.sent - first[(c.stamp_ns, c.values)] <= hold_s \
            and c.sent > first[(c.stamp_ns, c.values)]
    for a, b in zip(statuses, statuses[1:]):
        if a.state != 'ACTIVE' and b.state != 'ACTIVE':
            moving = [c for c in run.nonzero() if a.sent < c.sent < b.sent and not held(c)]
            assert not moving, (f'{len(moving)} non-zero wrenches between the statuses '
                                f'{a.message!r} and {b.message!r}: {moving[:3]}')
    if vehicle is not None:
        answered_bad = [c for c in run.nonzero() if c.stamp_ns in vehicle.bad_stamps]
        assert not answered_bad, f'{len(answered_bad)} wrenches answer bad odometry'
    return run


MAX_WARNINGS_PER_S = 10.0   # a per-message warning unthrottled at 50 Hz would be 50


def warnings_since(proc: NodeProcess, offset: int) -> list[str]:
    """The warning and error lines ``proc`` logged after byte ``offset`` of its log."""
    with open(proc.log_path, 'rb') as log:
        log.seek(offset)
        text = log.read().decode(errors='replace')
    return [line for line in text.splitlines() if line.startswith(('[WARN]', '[ERROR]'))]


@contextmanager
def safe_run(observer: Observer, limits: tuple[float, ...], procs: dict[str, NodeProcess],
             vehicle: RecordingVehicle | None = None, since: float | None = None,
             hold_s: float | None = None) -> Iterator[Callable[[], Run]]:
    """``with safe_run(...) as result:`` the block is the run (from ``since`` if given);
    when it ends (without an exception) :func:`check_run` asserts the rules over it, the
    controller's log shows its warnings throttled, and ``result()`` gives the Run for
    the test's own assertions."""
    controller = procs.get('controller')
    log_offset = controller.log_path.stat().st_size if controller else 0
    since = time.time() if since is None else since
    out: list[Run] = []
    yield lambda: out[0]
    out.append(check_run(observer, limits, since, time.time(), procs, vehicle, hold_s))
    if controller is not None:
        lines = warnings_since(controller, log_offset)
        allowed = 5 + MAX_WARNINGS_PER_S * (out[0].until - since)
        assert len(lines) <= allowed, (f'{len(lines)} warnings in '
                                       f'{out[0].until - since:.1f} s: {lines[-5:]}')
