"""A simple vehicle for system tests, written like a third-party driver: it imports nothing
of the project, runs on the wall clock and speaks only standard messages.

It integrates a decoupled 4-DOF body model (mass and linear + quadratic damping per axis,
yaw kinematics; ``model``: the paper's vehicle or a BlueROV2 Heavy, MODELS) under the
newest command (zero once that is older than ``command_timeout``), publishes
``nav_msgs/Odometry`` on ``odom_topic`` at ``rate_hz`` (NED/FRD by default: ``odom_ned`` /
``base_link_frd``; ``frames='enu'`` gives ``world_frame`` / ``base_link`` in REP-103, as
MAVROS does with ``map``), and keeps every command it received with its arrival time. The
command is the wrench on ``cmd_topic``, or, with ``thrust_topics``, one std_msgs/Float64
force per thruster (N, as Gazebo's thruster plugin takes them) through the driver's own
``thrust_matrix`` (rows X, Y, Z, N in FRD per newton of each thruster). ``disturbance``
is a constant body force on top (a current the controller has to hold against).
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
    python test/vehicle_emulator.py --domain-id 12 --namespace / --frames enu \
        --world-frame map --odom-topic /mavros/local_position/odom \
        --cmd-topic /bluerov2/cmd_wrench --rate 5 --physics-rate 100 --model bluerov2 \
        --start=3,-2,-1.5,0.7 --reliability best_effort --depth 5
"""
from __future__ import annotations

import argparse
import json
import math
import signal
import threading
import time
from collections import deque
from dataclasses import dataclass, field
from typing import Callable, Sequence

import rclpy
from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import Odometry
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import Float64

MASS = (100.0, 109.0, 125.0, 28.8)          # kg, kg, kg, kg m^2
LINEAR_DAMPING = (10.0, 0.0, 10.0, 1.8)
QUADRATIC_DAMPING = (222.15, 400.18, 225.76, 11.78)
# the driver's own models: (mass with added mass, linear damping, quadratic damping) per
# axis x, y, z, yaw. bluerov2: a BlueROV2 Heavy (von Benzon et al. 2022, its 4-DOF part)
MODELS = {
    'paper': (MASS, LINEAR_DAMPING, QUADRATIC_DAMPING),
    'bluerov2': ((19.86, 20.62, 32.18, 0.592), (13.7, 0.0, 33.0, 0.0),
                 (141.0, 217.0, 190.0, 1.5)),
}
# printed once a force has come on every thrust topic: the thrusters are wired
THRUSTERS_HEARD = 'driver: a force heard on every thrust topic'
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
                 physics_hz: float | None = None, delay_s: float = 0.0,
                 odom_topic: str = 'odom', cmd_topic: str = 'cmd_wrench',
                 world_frame: str = 'odom', model: str = 'paper',
                 thrust_topics: Sequence[str] = (),
                 thrust_matrix: Sequence[Sequence[float]] = (),
                 disturbance: Sequence[float] = (0.0, 0.0, 0.0, 0.0)) -> None:
        self.rate_hz = rate_hz
        self.delay_s = delay_s
        self.command_timeout = command_timeout
        self.state = initial or VehicleState()
        self.world_frame, self.body_frame = (('odom_ned', 'base_link_frd') if frames == 'ned'
                                             else (world_frame, 'base_link'))
        self.enu = frames != 'ned'
        self.mass, self.linear_damping, self.quadratic_damping = MODELS[model]
        self.disturbance = tuple(map(float, disturbance))    # body X, Y, Z, N (FRD), always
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
        self._odom_pub = self.node.create_publisher(Odometry, odom_topic,
                                                    odometry_qos(reliability, depth))
        self.node.create_subscription(WrenchStamped, cmd_topic, self._on_cmd, 10)
        self._thrust_matrix = [list(map(float, row)) for row in thrust_matrix]
        if thrust_topics and (len(self._thrust_matrix) != 4 or any(
                len(row) != len(thrust_topics) for row in self._thrust_matrix)):
            raise ValueError('thrust_matrix needs 4 rows (X, Y, Z, N) of one entry per '
                             'thrust topic')
        self._thrust = [(0.0, -math.inf)] * len(thrust_topics)     # (N, arrival)
        self._heard: set[int] = set()       # the thrust topics a force has come on
        for i, topic in enumerate(thrust_topics):
            self.node.create_subscription(Float64, topic,
                                          lambda msg, i=i: self._on_thrust(i, msg), 10)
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

    def _on_thrust(self, i: int, msg: Float64) -> None:
        with self._lock:
            if math.isfinite(msg.data):
                self._thrust[i] = (msg.data, time.monotonic())
            if len(self._heard) < len(self._thrust):
                self._heard.add(i)
                if len(self._heard) == len(self._thrust):     # as a driver says it is wired
                    print(THRUSTERS_HEARD, flush=True)

    def _thrust_wrench(self, now: float) -> tuple[float, ...]:
        """X, Y, Z, N (FRD) of the thrusters' newest forces; a stale one gives nothing."""
        forces = [f if now - t <= self.command_timeout else 0.0 for f, t in self._thrust]
        return tuple(sum(b * f for b, f in zip(row, forces)) for row in self._thrust_matrix)

    def commands(self) -> list[ReceivedCommand]:
        with self._lock:
            return list(self._received)

    def _tick(self) -> None:
        now = time.monotonic()
        dt, self._last_step = min(now - self._last_step, 0.1), now
        with self._lock:
            if self._thrust:
                tau = self._thrust_wrench(now)
            else:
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
                drag = (self.linear_damping[i] + self.quadratic_damping[i] * abs(nu[i])) * nu[i]
                nu[i] += h * (tau[i] + self.disturbance[i] - drag) / self.mass[i]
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


def _pose(text: str) -> tuple[float, ...]:
    """Four comma-separated numbers (x,y,z,yaw or X,Y,Z,N)."""
    values = tuple(float(v) for v in text.split(','))
    if len(values) != 4:
        raise argparse.ArgumentTypeError(f'expected four numbers a,b,c,d, got {text!r}')
    return values


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--domain-id', type=int, required=True)
    ap.add_argument('--namespace', default='/auv')
    ap.add_argument('--rate', type=float, default=50.0, help='odometry rate, Hz')
    ap.add_argument('--reliability', choices=tuple(RELIABILITY), default='reliable')
    ap.add_argument('--depth', type=int, default=10)
    ap.add_argument('--frames', choices=('ned', 'enu'), default='ned')
    ap.add_argument('--world-frame', default='odom', help='world frame id with --frames enu')
    ap.add_argument('--odom-topic', default='odom')
    ap.add_argument('--cmd-topic', default='cmd_wrench')
    ap.add_argument('--model', choices=tuple(MODELS), default='paper')
    ap.add_argument('--start', type=_pose, default=None,
                    help='x,y,z,yaw of the start (m, rad) in the odometry\'s convention')
    ap.add_argument('--physics-rate', type=float, default=None, help='model steps, Hz')
    ap.add_argument('--delay', type=float, default=0.0, help='odometry latency, s')
    ap.add_argument('--thrust-topics', default='',
                    help='comma-separated Float64 force topics, one per thruster')
    ap.add_argument('--thrust-matrix', type=json.loads, default=(),
                    help='JSON rows X, Y, Z, N (FRD) of the force of each thruster')
    ap.add_argument('--disturbance', type=_pose, default=(0.0, 0.0, 0.0, 0.0),
                    help='X,Y,Z,N: a constant body force (N, N m, FRD), a current')
    args = ap.parse_args()
    initial = None
    if args.start is not None:
        x, y, z, yaw = args.start
        eta = [y, x, -z, math.pi / 2 - yaw] if args.frames == 'enu' else [x, y, z, yaw]
        initial = VehicleState(eta=eta)
    vehicle = VehicleEmulator(args.domain_id, rate_hz=args.rate, namespace=args.namespace,
                              reliability=args.reliability, depth=args.depth,
                              frames=args.frames, world_frame=args.world_frame,
                              odom_topic=args.odom_topic, cmd_topic=args.cmd_topic,
                              model=args.model, initial=initial,
                              physics_hz=args.physics_rate, delay_s=args.delay,
                              thrust_topics=[t for t in args.thrust_topics.split(',') if t],
                              thrust_matrix=args.thrust_matrix,
                              disturbance=args.disturbance)
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):     # after rclpy.init, which installs its own
        signal.signal(sig, lambda *_: stop.set())
    try:
        stop.wait()
    finally:
        vehicle.close()


if __name__ == '__main__':
    main()
