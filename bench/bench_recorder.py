"""Recorder throughput: messages per second written without loss, and CPU per 1000 messages.

A benchmark, not a test (no assertion on speed). For each loop rate of the simulation
(100, 200, 500, 1000 Hz) the recorder process records a publisher in this process that
sends what one loop step sends (odom, cmd_wrench, alpha_hat and /clock) at that rate for
a few seconds, with the project's QoS. Then the recorder is stopped with SIGINT and its
bag counted: lost = sent - recorded. The recorder's CPU time comes from
/proc/<pid>/stat (user + system) over the publishing window plus its drain; CPU % is of
one core, per second of publishing. The publisher's own CPU (this process) is shown too:
at high rates the Python publisher, not the recorder, is what limits the step rate.

    python bench/bench_recorder.py [--rates 100 200 500 1000] [--seconds 5]

ROS_DOMAIN_ID 109, localhost discovery; the recorder is ended by its pid. Writes
bench/results/recorder.json.
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import signal
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
os.environ.setdefault('AMENT_PREFIX_PATH', sys.prefix)

import rclpy
from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import Odometry
from rclpy.duration import Duration
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Float64MultiArray

from auv_bag import BagReader
from auv_bringup.processes import parameters_yaml, ros_environment, start_node
from auv_common.core.timebase import ns_to_stamp
from auv_common.ros import qos, topics
from auv_common.ros.messages import alpha_hat_message

DOMAIN = 109                   # benchmarks use 100-109 (bench/common.py)
NAMESPACE = 'auv'
RESULTS = Path(__file__).resolve().parent / 'results' / 'recorder.json'
TOPICS = (topics.ODOM, topics.CMD_WRENCH, topics.ALPHA_HAT, topics.CLOCK)
CLK_TCK = os.sysconf('SC_CLK_TCK')


def cpu_seconds(pid: int) -> float:
    """User + system CPU time of a process, from /proc (psutil is not needed)."""
    with open(f'/proc/{pid}/stat') as f:
        fields = f.read().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / CLK_TCK      # utime, stime (fields 14, 15)


class LoopPublisher:
    """What one simulation step puts on the wire, with messages reused (as the nodes do)."""

    def __init__(self, node: Any) -> None:
        self.odom, self.wrench, self.clock = Odometry(), WrenchStamped(), Clock()
        self.alpha = alpha_hat_message([f'p{i}' for i in range(8)], [0.0] * 8)
        self.pubs = {
            topics.ODOM: node.create_publisher(Odometry, topics.ODOM, qos.STATE),
            topics.CMD_WRENCH: node.create_publisher(WrenchStamped, topics.CMD_WRENCH,
                                                     qos.COMMAND),
            topics.ALPHA_HAT: node.create_publisher(Float64MultiArray, topics.ALPHA_HAT,
                                                    qos.ESTIMATE),
            topics.CLOCK: node.create_publisher(Clock, topics.CLOCK, qos.CLOCK),
        }

    def subscribed(self) -> bool:
        return all(p.get_subscription_count() >= 1 for p in self.pubs.values())

    def step(self, k: int, dt_ns: int) -> None:
        t = k * dt_ns
        ns_to_stamp(t, self.clock.clock)
        self.pubs[topics.CLOCK].publish(self.clock)
        ns_to_stamp(t, self.odom.header.stamp)
        self.odom.pose.pose.position.x = 0.001 * k
        self.pubs[topics.ODOM].publish(self.odom)
        ns_to_stamp(t, self.wrench.header.stamp)
        self.wrench.wrench.force.x = float(k)
        self.pubs[topics.CMD_WRENCH].publish(self.wrench)
        self.alpha.data[0] = float(k)
        self.pubs[topics.ALPHA_HAT].publish(self.alpha)

    def wait_acked(self, timeout_s: float = 10.0) -> bool:
        return all(p.wait_for_all_acked(Duration(seconds=timeout_s))
                   for p in self.pubs.values())


def run_rate(rate: float, seconds: float, work: Path, node: Any) -> dict[str, Any]:
    """One recorder process, one rate: sent, recorded, lost, CPU."""
    bag = work / f'bag_{int(rate)}hz'
    params = work / f'params_{int(rate)}.yaml'
    params.write_text(parameters_yaml({'recorder': {'bag_dir': str(bag),
                                                    'topics': list(TOPICS)}}))
    recorder = start_node('recorder', params, ros_environment(DOMAIN), work / 'logs',
                          NAMESPACE)
    pub = LoopPublisher(node)
    try:
        deadline = time.monotonic() + 60
        while not pub.subscribed():
            if recorder.poll() is not None or time.monotonic() > deadline:
                raise RuntimeError(f'recorder not ready:\n{recorder.log_tail()}')
            time.sleep(0.05)
        time.sleep(0.5)                        # discovery settled on both sides
        steps = int(round(rate * seconds))
        dt_ns = int(round(1e9 / rate))
        cpu0, rusage0 = cpu_seconds(recorder.pid), resource.getrusage(resource.RUSAGE_SELF)
        late = 0
        t0 = time.perf_counter()
        for k in range(steps):
            due = t0 + k / rate
            now = time.perf_counter()
            if due > now:
                time.sleep(due - now)
            elif now - due > 1.0 / rate:
                late += 1                      # more than a period behind: Python-side lag
            pub.step(k, dt_ns)
        publish_s = time.perf_counter() - t0
        acked = pub.wait_acked()
        time.sleep(0.3)                        # the recorder takes what was delivered
        cpu_s = cpu_seconds(recorder.pid) - cpu0
        rusage1 = resource.getrusage(resource.RUSAGE_SELF)
        os.kill(recorder.pid, signal.SIGINT)
        code = recorder.popen.wait(timeout=60)
    finally:
        recorder.stop(grace=10.0)
        for p in pub.pubs.values():
            node.destroy_publisher(p)
    with BagReader(bag) as r:
        recorded = {t: i.count for t, i in r.topics().items()}
        # what the recorder itself says it lost (auv_recording): must equal sent - recorded
        counted = sum(json.loads(v)['lost'] for v in r.metadata()['auv_recording'].values())
    sent = steps * len(TOPICS)
    got = sum(recorded.values())
    pub_cpu = (rusage1.ru_utime + rusage1.ru_stime) - (rusage0.ru_utime + rusage0.ru_stime)
    return {
        'rate_hz': rate, 'seconds': seconds, 'steps': steps,
        'achieved_step_rate_hz': steps / publish_s, 'late_steps': late,
        'sent': sent, 'recorded': got, 'lost': sent - got, 'lost_counted': counted,
        'recorded_per_topic': recorded,
        'all_acked': acked, 'recorder_exit': code,
        'written_msgs_per_s': got / publish_s,
        'recorder_cpu_s': cpu_s,
        'recorder_cpu_percent': 100.0 * cpu_s / publish_s,      # of one core, while fed
        'recorder_cpu_ms_per_1000_msgs': 1e6 * cpu_s / got if got else None,
        'publisher_cpu_percent': 100.0 * pub_cpu / publish_s,
        'bag_bytes': sum(f.stat().st_size for f in bag.iterdir()),
    }


def table(rows: list[dict[str, Any]]) -> str:
    head = (f'{"rate Hz":>8} {"steps/s":>8} {"sent":>7} {"recorded":>8} {"lost":>5} '
            f'{"written msg/s":>13} {"rec CPU %":>9} {"CPU ms/1000 msg":>15} {"pub CPU %":>9}')
    lines = [head, '-' * len(head)]
    for r in rows:
        per_k = r['recorder_cpu_ms_per_1000_msgs']
        lines.append(f'{r["rate_hz"]:>8.0f} {r["achieved_step_rate_hz"]:>8.1f} {r["sent"]:>7} '
                     f'{r["recorded"]:>8} {r["lost"]:>5} {r["written_msgs_per_s"]:>13.0f} '
                     f'{r["recorder_cpu_percent"]:>9.1f} '
                     f'{(f"{per_k:.1f}" if per_k is not None else "-"):>15} '
                     f'{r["publisher_cpu_percent"]:>9.1f}')
    return '\n'.join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--rates', type=float, nargs='+', default=[100, 200, 500, 1000])
    parser.add_argument('--seconds', type=float, default=5.0,
                        help='publishing time per rate (default 5)')
    parser.add_argument('--out', type=Path, default=RESULTS)
    args = parser.parse_args(argv)
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=DOMAIN)
    node = rclpy.create_node('bench_publisher', namespace=NAMESPACE, context=context)
    rows = []
    try:
        with tempfile.TemporaryDirectory(prefix='bench-recorder-') as tmp:
            for rate in args.rates:
                row = run_rate(rate, args.seconds, Path(tmp), node)
                rows.append(row)
                print(f'{rate:.0f} Hz: {row["recorded"]}/{row["sent"]} recorded, '
                      f'{row["recorder_cpu_percent"]:.1f}% recorder CPU', file=sys.stderr)
    finally:
        node.destroy_node()
        rclpy.try_shutdown(context=context)
    print(f'Recorder throughput: {len(TOPICS)} messages per step '
          f'({", ".join(TOPICS)}), {args.seconds:g} s per rate, '
          f'{os.cpu_count()} CPUs, Python {platform.python_version()}')
    print(table(rows))
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps({'machine': {'cpus': os.cpu_count(),
                                                'python': platform.python_version(),
                                                'platform': platform.platform()},
                                    'topics': list(TOPICS), 'results': rows}, indent=2) + '\n')
    print(f'written {args.out}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
