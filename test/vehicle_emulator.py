"""A simple vehicle for system tests, written like a third-party driver: it imports nothing
of the project, runs on the wall clock and speaks only standard messages.

It integrates a decoupled 4-DOF body model (mass and linear + quadratic damping per axis,
yaw kinematics) under the newest ``cmd_wrench`` (zero once that is older than
``command_timeout``), publishes ``nav_msgs/Odometry`` on ``odom`` at ``rate_hz`` (NED/FRD
by default: ``odom_ned`` / ``base_link_frd``; ``frames='enu'`` gives ``odom`` /
``base_link`` in REP-103), and keeps every command it received with its arrival time.
A slow, late sensor: ``physics_hz`` (the model's step and the rate at which it reads
the newest command; default ``rate_hz``) and ``delay_s`` (each message is stamped when
its state is measured and sent that much later).

Faults for tests: ``tamper`` (a function that edits each outgoing Odometry before it is
sent; given to the constructor, it edits the very first one too), ``stamp_offset_s`` (a
clock that is off), ``paused`` (a stalled driver: nothing sent), ``publish_odometry``
(send one message of the test's own). In-process use::

    with VehicleEmulator(domain_id=12, rate_hz=50.0) as vehicle:
        ...  # vehicle.commands(), vehicle.state

As a process (ends on SIGINT or SIGTERM)::

    python test/vehicle_emulator.py --domain-id 12 --rate 50 --reliability reliable --depth 10
"""
from __future__ import annotations

import argparse
import math
import signal
import threading
import time
from collections import deque
from dataclasses import dataclass, field
from typing import Callable

import rclpy
from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import Odometry
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

MASS = (100.0, 109.0, 125.0, 28.8)          # kg, kg, kg, kg m^2
LINEAR_DAMPING = (10.0, 0.0, 10.0, 1.8)
QUADRATIC_DAMPING = (222.15, 400.18, 225.76, 11.78)
RELIABILITY = {'reliable': ReliabilityPolicy.RELIABLE,
               'best_effort': ReliabilityPolicy.BEST_EFFORT}


@dataclass
class ReceivedCommand:
    wall_s: float                 # time.monotonic() at arrival
    stamp_ns: int
    frame_id: str
    wrench: tuple[float, float, float, float]     # X, Y, Z, N as received


@dataclass
class VehicleState:
    eta: list[float] = field(default_factory=lambda: [0.0, 10.0, 10.0, math.pi / 3])
    nu: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0, 0.0])


def odometry_qos(reliability: str, depth: int) -> QoSProfile:
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                      reliability=RELIABILITY[reliability],
                      durability=DurabilityPolicy.VOLATILE)


class VehicleEmulator:
    """The vehicle, its node and a spin thread, in a private rclpy context."""

    def __init__(self, domain_id: int, *, rate_hz: float = 50.0, namespace: str = '/auv',
                 reliability: str = 'reliable', depth: int = 10, frames: str = 'ned',
                 command_timeout: float = 0.5, initial: VehicleState | None = None,
                 node_name: str = 'vehicle',
                 tamper: Callable[[Odometry], None] | None = None,
                 physics_hz: float | None = None, delay_s: float = 0.0) -> None:
        self.rate_hz = rate_hz
        self.delay_s = delay_s
        self.command_timeout = command_timeout
        self.state = initial or VehicleState()
        self.world_frame, self.body_frame = (('odom_ned', 'base_link_frd') if frames == 'ned'
                                             else ('odom', 'base_link'))
        self.enu = frames != 'ned'
        self.tamper = tamper        # set here too, so that even the first message is edited
        self.stamp_offset_s = 0.0
        self.paused = False
        self.sent = 0
        self._received: list[ReceivedCommand] = []
        self._tau = (0.0, 0.0, 0.0, 0.0)
        self._tau_wall = -math.inf
        self._lock = threading.Lock()
        self.ctx = rclpy.Context()
        rclpy.init(context=self.ctx, domain_id=domain_id)
        self.node = rclpy.create_node(node_name, namespace=namespace, context=self.ctx)
        self._odom_pub = self.node.create_publisher(Odometry, 'odom',
                                                    odometry_qos(reliability, depth))
        self.node.create_subscription(WrenchStamped, 'cmd_wrench', self._on_cmd, 10)
        physics_hz = physics_hz or rate_hz
        self._period = 1.0 / physics_hz
        self._every = max(1, round(physics_hz / rate_hz))    # steps per odometry message
        self._ticks = 0
        self._line: deque[tuple[float, Odometry]] = deque()   # (when to send, message)
        self._last_step = time.monotonic()
        self.node.create_timer(self._period, self._tick)
        self._executor = SingleThreadedExecutor(context=self.ctx)
        self._executor.add_node(self.node)
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()

    # --- in and out ---------------------------------------------------------------------
    def _spin(self) -> None:
        while self.ctx.ok():
            try:
                self._executor.spin_once(timeout_sec=0.05)
            except Exception:         # noqa: BLE001 - the context is shutting down
                return

    def _on_cmd(self, msg: WrenchStamped) -> None:
        f, t = msg.wrench.force, msg.wrench.torque
        wrench = (f.x, f.y, f.z, t.z)
        stamp_ns = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        now = time.monotonic()
        with self._lock:
            self._received.append(ReceivedCommand(now, stamp_ns, msg.header.frame_id, wrench))
            if all(map(math.isfinite, wrench)):
                frd = msg.header.frame_id.endswith('_frd')
                self._tau = wrench if frd else (f.x, -f.y, -f.z, -t.z)
                self._tau_wall = now

    def commands(self) -> list[ReceivedCommand]:
        with self._lock:
            return list(self._received)

    def _tick(self) -> None:
        now = time.monotonic()
        dt, self._last_step = min(now - self._last_step, 0.1), now
        with self._lock:
            tau = self._tau if now - self._tau_wall <= self.command_timeout else (0.0,) * 4
        self._step(tau, dt)
        measure = self._ticks % self._every == 0
        self._ticks += 1
        if measure and not self.paused:
            if self.delay_s > 0.0:
                self._line.append((now + self.delay_s, self.odometry()))
            else:
                self.publish_odometry(self.odometry())
        while self._line and self._line[0][0] <= now + 1e-4:
            self.publish_odometry(self._line.popleft()[1])

    def _step(self, tau, dt: float) -> None:
        """Semi-implicit Euler in small substeps: body-frame dynamics, NED kinematics."""
        n = max(1, math.ceil(dt / 0.002))
        h = dt / n
        eta, nu = self.state.eta, self.state.nu
        for _ in range(n):
            for i in range(4):
                drag = (LINEAR_DAMPING[i] + QUADRATIC_DAMPING[i] * abs(nu[i])) * nu[i]
                nu[i] += h * (tau[i] - drag) / MASS[i]
            c, s = math.cos(eta[3]), math.sin(eta[3])
            eta[0] += h * (c * nu[0] - s * nu[1])
            eta[1] += h * (s * nu[0] + c * nu[1])
            eta[2] += h * nu[2]
            eta[3] += h * nu[3]

    def odometry(self) -> Odometry:
        """The current state as the driver would send it (stamp on its own clock)."""
        msg = Odometry()
        t = time.time() + self.stamp_offset_s
        msg.header.stamp.sec, msg.header.stamp.nanosec = int(t), int((t % 1.0) * 1e9)
        msg.header.frame_id, msg.child_frame_id = self.world_frame, self.body_frame
        x, y, z, psi = self.state.eta
        u, v, w, r = self.state.nu
        if self.enu:       # NED -> ENU, FRD -> FLU
            x, y, z, psi, v, w, r = y, x, -z, math.pi / 2 - psi, -v, -w, -r
        p = msg.pose.pose
        p.position.x, p.position.y, p.position.z = x, y, z
        p.orientation.z, p.orientation.w = math.sin(psi / 2), math.cos(psi / 2)
        tw = msg.twist.twist
        tw.linear.x, tw.linear.y, tw.linear.z, tw.angular.z = u, v, w, r
        if self.tamper is not None:
            self.tamper(msg)
        return msg

    def publish_odometry(self, msg: Odometry) -> None:
        self._odom_pub.publish(msg)
        self.sent += 1

    # --- lifetime -----------------------------------------------------------------------
    def close(self) -> None:
        rclpy.try_shutdown(context=self.ctx)
        self._thread.join(timeout=5)
        self.node.destroy_node()

    def __enter__(self) -> VehicleEmulator:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--domain-id', type=int, required=True)
    ap.add_argument('--namespace', default='/auv')
    ap.add_argument('--rate', type=float, default=50.0, help='odometry rate, Hz')
    ap.add_argument('--reliability', choices=tuple(RELIABILITY), default='reliable')
    ap.add_argument('--depth', type=int, default=10)
    ap.add_argument('--frames', choices=('ned', 'enu'), default='ned')
    args = ap.parse_args()
    vehicle = VehicleEmulator(args.domain_id, rate_hz=args.rate, namespace=args.namespace,
                              reliability=args.reliability, depth=args.depth,
                              frames=args.frames)
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):     # after rclpy.init, which installs its own
        signal.signal(sig, lambda *_: stop.set())
    try:
        stop.wait()
    finally:
        vehicle.close()


if __name__ == '__main__':
    main()
