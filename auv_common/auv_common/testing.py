"""What the tests of every package share: ROS domains that never meet the benchmarks',
a private rclpy context, a node spun on a thread with captures of what it hears, and
waits on conditions (never on sleeps).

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
from typing import Any, Callable, Iterator

import pytest

from auv_common.ros.ros_domain import BENCHMARK_DOMAINS

# the ROS domains the tests take: in-process node tests one fixed domain (each test has a
# private context, nothing leaves the process), system tests a new one per test; never
# one of the benchmarks'
IN_PROCESS_DOMAIN = 31
SYSTEM_DOMAINS = range(40, 100)
POLL_S = 0.02


def checked_domain(domain: int) -> int:
    """``domain``, or ValueError if a benchmark may be using it."""
    if domain in BENCHMARK_DOMAINS:
        raise ValueError(f'ROS domain {domain} is a benchmark domain (100-109, 120-129): a '
                         'test there would meet a benchmark running beside it')
    return domain


_system_domains = itertools.cycle(SYSTEM_DOMAINS)


def next_domain() -> int:
    """A system test's own domain: the next of SYSTEM_DOMAINS (after 60, again from 40)."""
    return checked_domain(next(_system_domains))


@pytest.fixture
def domain_id() -> int:
    """The ROS domain of one system test (its processes and observers)."""
    return next_domain()


@pytest.fixture
def ros_context() -> Iterator[Any]:
    """A private rclpy context on IN_PROCESS_DOMAIN, shut down after the test."""
    import rclpy
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=checked_domain(IN_PROCESS_DOMAIN))
    yield ctx
    rclpy.try_shutdown(context=ctx)


def ros_test_environment() -> None:
    """The environment every test process runs in: LOCALHOST discovery, the venv's ament
    index (``ros2 run``-style lookups and message definitions)."""
    import sys
    os.environ.setdefault('AMENT_PREFIX_PATH', sys.prefix)
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'


def wait_until(predicate: Callable[[], bool], timeout: float, what: str,
               detail: Callable[[], str] | None = None,
               spin: Callable[[], None] | None = None) -> None:
    """Until ``predicate()`` holds; AssertionError naming ``what`` (and ``detail()``) if
    ``timeout`` s pass first. ``spin()`` is called between polls (an executor's
    ``spin_once``), else the wait polls every POLL_S."""
    deadline = time.monotonic() + timeout
    while not predicate():
        if time.monotonic() > deadline:
            extra = detail() if detail is not None else ''
            raise AssertionError(f'timed out after {timeout:g} s waiting for {what}'
                                 + (f'\n{extra}' if extra else ''))
        if spin is not None:
            spin()
        else:
            time.sleep(POLL_S)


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

    def capture(self, msg_type: Any, topic: str, qos: Any) -> Capture:
        """Every message on ``topic`` from now on (create before :meth:`start`)."""
        capture = Capture()
        self.node.create_subscription(msg_type, topic, capture.add, qos)
        return capture

    def close(self) -> None:
        import rclpy
        rclpy.try_shutdown(context=self.ctx)
        self._thread.join(timeout=5)
        self.node.destroy_node()

    def __enter__(self) -> SpunNode:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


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


class NodeUnderTest:
    """A node of the process under test on a private context, stepped by its own
    executor: ``spin_until`` drives it while waiting, so a test waits on what the node
    publishes instead of calling its callbacks."""

    def __init__(self, node: Any, context: Any) -> None:
        from rclpy.executors import SingleThreadedExecutor
        self.node = node
        self.context = context
        self.executor = SingleThreadedExecutor(context=context)
        self.executor.add_node(node)
        self._probe = None

    @property
    def probe(self) -> Any:
        """A second node on the same context, for the test's publishers, captures and
        clients (what another process would use)."""
        if self._probe is None:
            import rclpy
            self._probe = rclpy.create_node('test_probe', namespace=self.node.get_namespace(),
                                            context=self.context)
            self.executor.add_node(self._probe)
        return self._probe

    def capture(self, msg_type: Any, topic: str, qos: Any) -> Capture:
        capture = Capture()
        self.probe.create_subscription(msg_type, topic, capture.add, qos)
        return capture

    def spin_for(self, seconds: float) -> None:
        """Spin the executor for ``seconds`` of wall time (for a rule that must hold over
        a time, not for synchronisation)."""
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=min(0.01, max(0.0, end - time.monotonic())))

    def spin_until(self, predicate: Callable[[], bool], timeout: float, what: str,
                   detail: Callable[[], str] | None = None) -> None:
        wait_until(predicate, timeout, what, detail,
                   spin=lambda: self.executor.spin_once(timeout_sec=0.01))

    def call(self, client: Any, request: Any, timeout: float = 10.0) -> Any:
        """A service call answered while this executor spins."""
        wait_until(client.service_is_ready, timeout, f'service {client.srv_name}',
                   spin=lambda: self.executor.spin_once(timeout_sec=0.01))
        future = client.call_async(request)
        wait_until(future.done, timeout, f'the answer of {client.srv_name}',
                   spin=lambda: self.executor.spin_once(timeout_sec=0.01))
        return future.result()

    def close(self) -> None:
        self.executor.shutdown()
        if self._probe is not None:
            self._probe.destroy_node()
        self.node.destroy_node()
