"""What the tests of every package share: ROS domains that never meet the benchmarks',
a private rclpy context, a node under test driven through its topics, services and
parameters, observers spun on a thread with captures of what they hear, and waits on
conditions (never on sleeps).

Each package's ``test/conftest.py`` imports the fixtures it uses from here (``from
auv_common.testing import domain_id, ros_context``), so its tests run the same under
``make test`` and under ``colcon test`` of that package alone. Nothing here is imported
by the packages' own modules.
"""
from __future__ import annotations

import itertools
import os
import threading
import time
from dataclasses import dataclass
from typing import Any, Callable, Iterator

import pytest

from auv_common.ros.ros_domain import BENCHMARK_DOMAINS

# the ROS domains the tests take: in-process node tests one domain (each test has a
# private context), system tests a new one per test; never one of the benchmarks'. Each
# pytest process claims one block (a lock file held while it runs), so test runs side by
# side on one machine (two checkouts, CI beside a developer) never meet on a domain.
IN_PROCESS_DOMAINS = range(31, 34)              # one per block
SYSTEM_DOMAINS = range(40, 100)                 # split into as many blocks
POLL_S = 0.02
WAIT_S = 10.0           # the default bound of an in-process wait
RESEND_S = 3.0          # how long a query waits for its answer before it is asked again


def checked_domain(domain: int) -> int:
    """``domain``, or ValueError if a benchmark may be using it."""
    if domain in BENCHMARK_DOMAINS:
        raise ValueError(f'ROS domain {domain} is a benchmark domain (100-109, 120-129): a '
                         'test there would meet a benchmark running beside it')
    return domain


class _DomainBlock:
    """The block of domains this pytest process holds: claimed on first use, released
    when the process ends (the lock goes with it)."""

    def __init__(self) -> None:
        self.index: int | None = None
        self._lock: Any = None
        self._system: Iterator[int] | None = None

    def claim(self) -> int:
        if self.index is None:
            import fcntl
            import tempfile
            for index in range(len(IN_PROCESS_DOMAINS)):
                # in /tmp (not $TMPDIR, which may be a user's own), writable by every
                # user: DDS domains are the machine's, whoever runs the tests
                shared = '/tmp' if os.path.isdir('/tmp') else tempfile.gettempdir()
                path = os.path.join(shared, f'auv-test-domains-{index}.lock')
                try:
                    fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o666)
                except OSError:             # another user's, not writable: skip it
                    continue
                try:
                    os.fchmod(fd, 0o666)    # past the umask, when it is ours
                except OSError:
                    pass
                try:
                    fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                except OSError:
                    os.close(fd)
                    continue
                self.index, self._lock = index, fd
                break
            else:
                raise RuntimeError(f'{len(IN_PROCESS_DOMAINS)} pytest processes already run on '
                                   'this machine (each holds a block of ROS domains): '
                                   'wait for one to end')
        return self.index

    def in_process(self) -> int:
        return IN_PROCESS_DOMAINS[self.claim()]

    def next_system(self) -> int:
        if self._system is None:
            size = len(SYSTEM_DOMAINS) // len(IN_PROCESS_DOMAINS)
            first = SYSTEM_DOMAINS[0] + self.claim() * size
            self._system = itertools.cycle(range(first, first + size))
        return next(self._system)


_domains = _DomainBlock()


def in_process_domain() -> int:
    """The domain of this process's in-process node tests."""
    return checked_domain(_domains.in_process())


def next_domain() -> int:
    """A system test's own domain: the next of this process's block of SYSTEM_DOMAINS
    (after the last, again from the first). Module-scoped fixtures take theirs from
    here."""
    return checked_domain(_domains.next_system())


@pytest.fixture
def domain_id() -> int:
    """The ROS domain of one system test (its processes and observers)."""
    return next_domain()


@pytest.fixture
def ros_context() -> Iterator[Any]:
    """A private rclpy context on this process's in-process domain, shut down after the
    test."""
    import rclpy
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=in_process_domain())
    yield ctx
    rclpy.try_shutdown(context=ctx)


def ros_test_environment() -> None:
    """The environment every test process runs in: LOCALHOST discovery, the venv's ament
    index (``ros2 run``-style lookups and message definitions)."""
    import sys
    os.environ.setdefault('AMENT_PREFIX_PATH', sys.prefix)
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'


def wait_until(predicate: Callable[[], Any], timeout: float, what: str,
               detail: Callable[[], str] | None = None,
               spin: Callable[[], None] | None = None, poll: float = POLL_S) -> None:
    """Until ``predicate()`` holds; AssertionError naming ``what`` (and ``detail()``) if
    ``timeout`` s pass first. ``spin()`` is called between polls (an executor's
    ``spin_once``), else the wait polls every ``poll`` s (longer for a predicate that
    asks something of a node, as a person would ask again)."""
    deadline = time.monotonic() + timeout
    while not predicate():
        if time.monotonic() > deadline:
            extra = detail() if detail is not None else ''
            raise AssertionError(f'timed out after {timeout:g} s waiting for {what}'
                                 + (f'\n{extra}' if extra else ''))
        if spin is not None:
            spin()
        else:
            time.sleep(poll)


def record_qos() -> Any:
    """What an observer asks for: every message of a reliable publisher (up to 1000
    queued), nothing replayed from before it matched."""
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.VOLATILE)


class Capture:
    """Messages received by a subscription, with their DDS publish and receive times (s,
    system clock), safe to read from another thread."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._items: list[tuple[Any, float, float]] = []

    def add(self, msg: Any, info: Any = None) -> None:
        sent = received = time.time()
        if isinstance(info, dict):
            sent = info.get('source_timestamp', 0) / 1e9
            received = info.get('received_timestamp', 0) / 1e9
        with self._lock:
            self._items.append((msg, sent, received))

    @property
    def messages(self) -> list[Any]:
        with self._lock:
            return [m for m, _, _ in self._items]

    @property
    def timed(self) -> list[tuple[Any, float, float]]:
        """(message, publish time, receive time) of every message so far."""
        with self._lock:
            return list(self._items)

    def __len__(self) -> int:
        with self._lock:
            return len(self._items)

    def clear(self) -> None:
        with self._lock:
            self._items.clear()


@dataclass(frozen=True)
class Status:
    """One diagnostic_msgs/DiagnosticStatus as a test reads it, with its publish time
    (s, system clock)."""

    sent: float
    name: str
    level: bytes
    message: str
    values: dict[str, str]

    @property
    def state(self) -> str:
        return self.values.get('state', '').upper()

    @property
    def reason(self) -> str:
        return self.values.get('reason', '')

    def count(self, key: str) -> int:
        return int(self.values.get(key, '0'))

    def rejected(self, prefix: str = '') -> dict[str, int]:
        """The rejection counters (keys ``rejected_*``) whose reason starts with
        ``prefix``."""
        return {k[len('rejected_'):]: int(v) for k, v in self.values.items()
                if k.startswith('rejected_' + prefix)}


def statuses_of(capture: Capture, name_part: str = '') -> list[Status]:
    """Every status of the DiagnosticArrays in ``capture`` whose name contains
    ``name_part``, in the order received."""
    return [Status(sent, s.name, s.level, s.message, {kv.key: kv.value for kv in s.values})
            for msg, sent, _ in capture.timed for s in msg.status if name_part in s.name]


class SpunNode:
    """An rclpy node of the test process on its own context and domain, spun on a
    thread: the base of the tests' observers. Create subscriptions (:meth:`capture`) and
    clients on ``self.node``, then :meth:`start`; :meth:`close` at the end."""

    def __init__(self, name: str, domain: int, namespace: str = '/auv') -> None:
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        self.ctx = rclpy.Context()
        rclpy.init(context=self.ctx, domain_id=checked_domain(domain))
        self.node = rclpy.create_node(name, namespace=namespace, context=self.ctx)
        self.errors: list[str] = []     # raised while spinning (the observer's own faults)
        self.executor = SingleThreadedExecutor(context=self.ctx)
        self._thread = threading.Thread(target=self._spin, daemon=True)

    def start(self) -> None:
        self.executor.add_node(self.node)
        self._thread.start()

    def _spin(self) -> None:
        while self.ctx.ok():
            try:
                self.executor.spin_once(timeout_sec=0.05)
            except Exception as exc:   # noqa: BLE001 - kept: a test may fail on it
                if not self.ctx.ok():  # shutting down
                    return
                self.errors.append(repr(exc))

    def capture(self, msg_type: Any, topic: str, qos: Any, raw: bool = False) -> Capture:
        """Every message on ``topic`` from now on (as CDR bytes if ``raw``; create before
        :meth:`start`)."""
        capture = Capture()
        self.node.create_subscription(msg_type, topic, capture.add, qos, raw=raw)
        return capture

    def result(self, future: Any, what: str, timeout: float = WAIT_S) -> Any:
        """The result of ``future`` (a call this node's spinning thread answers)."""
        wait_until(future.done, timeout, f'the answer of {what}')
        return future.result()

    def destroy_timer(self, timer: Any) -> None:
        """Destroy a timer of ``self.node`` in the spinning thread (a task it runs before
        its next wait): destroyed from another thread while the executor waits on it,
        the executor's next look at it raises InvalidHandle."""
        done = self.executor.create_task(lambda: self.node.destroy_timer(timer))
        wait_until(done.done, WAIT_S, 'the spinning thread to destroy a timer')

    def ask(self, send: Callable[[], Any], what: str, timeout: float = WAIT_S) -> Any:
        """The first answer to a query (``send()`` -> a future) that changes nothing where
        it is asked, sent again every RESEND_S until one comes: an answer sent before the
        server has matched this client's reply reader is lost, and a busy machine can
        make discovery take that long."""
        deadline = time.monotonic() + timeout
        futures: list[Any] = []
        while time.monotonic() < deadline:
            futures.append(send())
            resend_at = min(deadline, time.monotonic() + RESEND_S)
            while time.monotonic() < resend_at:
                answered = [f for f in futures if f.done()]
                if answered:
                    return answered[0].result()
                time.sleep(POLL_S)
        raise AssertionError(f'timed out after {timeout:g} s waiting for the answer of '
                             f'{what} (asked {len(futures)} times)')

    def call(self, client: Any, request: Any, timeout: float = WAIT_S) -> Any:
        """A service call on a client of ``self.node``, answered while the thread spins."""
        if not client.wait_for_service(timeout_sec=timeout):
            raise AssertionError(f'service {client.srv_name} not available')
        return self.result(client.call_async(request), client.srv_name, timeout)

    def close(self) -> None:
        import rclpy
        rclpy.try_shutdown(context=self.ctx)
        self._thread.join(timeout=5)
        self.node.destroy_node()

    def __enter__(self) -> SpunNode:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class NodeUnderTest:
    """A node of the process under test on a private context, stepped by its own
    executor, and a probe node beside it for the test's publishers, captures and clients
    (what another process would use): ``spin_until`` drives both while waiting, so a
    test waits on what the node publishes and answers instead of calling its callbacks.
    The node's services and parameters are reached through their ROS interfaces."""

    def __init__(self, node: Any, context: Any) -> None:
        from rclpy.executors import SingleThreadedExecutor
        self.node = node
        self.context = context
        self.fqn = node.get_fully_qualified_name()
        self.executor = SingleThreadedExecutor(context=context)
        self.executor.add_node(node)
        self._probe = None
        self._clients: dict[tuple[Any, str], Any] = {}
        self._parameters = None
        self._clock = None
        self._diagnostics: Capture | None = None
        self._captures: list[Capture] = []

    @property
    def probe(self) -> Any:
        """A second node on the same context, in the node's namespace."""
        if self._probe is None:
            import rclpy
            self._probe = rclpy.create_node('test_probe', namespace=self.node.get_namespace(),
                                            context=self.context)
            self.executor.add_node(self._probe)
        return self._probe

    def capture(self, msg_type: Any, topic: str, qos: Any) -> Capture:
        """Every message on ``topic`` from now on, as a subscriber with ``qos`` gets it."""
        capture = Capture()
        self.probe.create_subscription(msg_type, topic, capture.add, qos)
        self._captures.append(capture)
        return capture

    def publisher(self, msg_type: Any, topic: str, qos: Any, subscribers: int = 1) -> Any:
        """A publisher of the probe's, once ``subscribers`` subscriptions match it."""
        pub = self.probe.create_publisher(msg_type, topic, qos)
        self.spin_until(lambda: pub.get_subscription_count() >= subscribers, WAIT_S,
                        f'{subscribers} subscription(s) of {topic} to match')
        return pub

    # --- waits ------------------------------------------------------------------------
    def spin_once(self) -> None:
        self.executor.spin_once(timeout_sec=0.01)

    def spin_for(self, seconds: float) -> None:
        """Spin the executor for ``seconds`` of wall time: only where a rule must hold
        over a time (the caller says which), never for synchronisation."""
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=min(0.01, max(0.0, end - time.monotonic())))

    def take_ready(self, idle: int = 20) -> None:
        """Run the callbacks ready now, waiting for none, until ``idle`` in a row add
        nothing to the captures: what a node of this context published is ready for the
        probe's subscriptions as soon as it is sent, so after this a message not
        captured was not sent."""
        quiet, count = 0, self._captured()
        for _ in range(10_000):             # bounded: a node may publish on and on
            self.executor.spin_once(timeout_sec=0.0)
            now = self._captured()
            quiet, count = (quiet + 1 if now == count else 0), now
            if quiet >= idle:
                return

    def _captured(self) -> int:
        return sum(len(c) for c in self._captures)

    def spin_until(self, predicate: Callable[[], Any], timeout: float, what: str,
                   detail: Callable[[], str] | None = None) -> None:
        wait_until(predicate, timeout, what, detail, spin=self.spin_once)

    # --- services, parameters, lifecycle ----------------------------------------------
    def call(self, client: Any, request: Any, timeout: float = WAIT_S) -> Any:
        """A service call answered while this executor spins."""
        self.spin_until(client.service_is_ready, timeout, f'service {client.srv_name}')
        future = client.call_async(request)
        self.spin_until(future.done, timeout, f'the answer of {client.srv_name}')
        return future.result()

    def service(self, srv_type: Any, name: str, request: Any) -> Any:
        """The answer of the node's service ``name`` (relative: under the node's name)."""
        full = name if name.startswith('/') else f'{self.fqn}/{name}'
        key = (srv_type, full)
        if key not in self._clients:
            self._clients[key] = self.probe.create_client(srv_type, full)
        return self.call(self._clients[key], request)

    def _parameter_client(self) -> Any:
        if self._parameters is None:
            from rclpy.parameter_client import AsyncParameterClient
            self._parameters = AsyncParameterClient(self.probe, self.fqn)
        self.spin_until(self._parameters.services_are_ready, WAIT_S,
                        'the parameter services')
        return self._parameters

    def set_parameters(self, **values: Any) -> Any:
        """The SetParametersResult of setting ``values`` at once (as ``ros2 param
        load`` does), through the node's parameter service."""
        from rclpy.parameter import Parameter
        future = self._parameter_client().set_parameters_atomically(
            [Parameter(k, value=v) for k, v in values.items()])
        self.spin_until(future.done, WAIT_S, 'set_parameters_atomically')
        return future.result().result

    def get_parameters(self, *names: str) -> dict[str, Any]:
        """The node's values of ``names``, through its parameter service."""
        from rclpy.parameter import parameter_value_to_python
        future = self._parameter_client().get_parameters(list(names))
        self.spin_until(future.done, WAIT_S, 'get_parameters')
        return {n: parameter_value_to_python(v)
                for n, v in zip(names, future.result().values)}

    def transition(self, transition_id: int = 0, label: str = '') -> bool:
        """A lifecycle transition requested on ``~/change_state`` (by id or label): its
        answer."""
        from lifecycle_msgs.srv import ChangeState
        request = ChangeState.Request()
        request.transition.id, request.transition.label = transition_id, label
        return self.service(ChangeState, 'change_state', request).success

    def lifecycle(self) -> str:
        """The label of the lifecycle state ``~/get_state`` gives."""
        from lifecycle_msgs.srv import GetState
        return self.service(GetState, 'get_state', GetState.Request()).current_state.label

    # --- sim time and /diagnostics ----------------------------------------------------
    def set_clock(self, t_ns: int) -> None:
        """Sim time ``t_ns`` on /clock, once the node's clock reads it."""
        from rosgraph_msgs.msg import Clock
        if self._clock is None:
            self._clock = self.publisher(Clock, '/clock', 10)
        msg = Clock()
        msg.clock.sec, msg.clock.nanosec = divmod(t_ns, 1_000_000_000)
        self._clock.publish(msg)
        self.spin_until(lambda: self.node.get_clock().now().nanoseconds == t_ns, WAIT_S,
                        f'the node clock at {t_ns} ns')

    def watch_diagnostics(self, name_part: str = '') -> None:
        """Capture /diagnostics from now on (the statuses whose name has ``name_part``)."""
        from diagnostic_msgs.msg import DiagnosticArray
        self._diagnostics = self.capture(DiagnosticArray, '/diagnostics', record_qos())
        self._diagnostics_name = name_part

    def statuses(self) -> list[Status]:
        """Every status heard on /diagnostics so far (see :meth:`watch_diagnostics`)."""
        assert self._diagnostics is not None, 'watch_diagnostics() first'
        return statuses_of(self._diagnostics, self._diagnostics_name)

    def wait_status(self, predicate: Callable[[Status], bool], what: str,
                    since: int = 0) -> Status:
        """The first status after the ``since``-th that satisfies ``predicate``."""
        found: list[Status] = []

        def seen() -> bool:
            found[:] = [s for s in self.statuses()[since:] if predicate(s)]
            return bool(found)
        self.spin_until(seen, WAIT_S, what,
                        lambda: str([s.message for s in self.statuses()[-3:]]))
        return found[0]

    def wait_state(self, state: str, since: int = 0) -> Status:
        return self.wait_status(lambda s: s.state == state, f'state {state}', since)

    def close(self) -> None:
        self.executor.shutdown()
        if self._probe is not None:
            self._probe.destroy_node()
        self.node.destroy_node()
