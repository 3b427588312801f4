"""Benchmark 5: the floor. A minimal rclpy ping-pong between two processes with the loop's
messages, QoS and executor: ping publishes nav_msgs/Odometry on a wall timer, pong answers
each with a geometry_msgs/WrenchStamped carrying the same header stamp.

Two numbers per executor:
  rtt     ping's publish() call -> ping's callback for the answer (application round trip)
  answer  pong's clock just before publish() of the answer - ping's just before publish()
          of the ping: the loop's odometry -> command latency without the law (receive,
          decode, publish). With the SingleThreadedExecutor also from the DDS source
          timestamps (answer_source_ts_ms), the loop's exact definition; rclpy 7.1.6's
          EventsExecutor cannot hand a callback the MessageInfo.

    python bench/pingpong.py [--executors single,events] [--count 3000] [--rate 500]

Roles: without --role it drives one ping process per executor (each with a hard
timeout); a ping process starts its pong peer and stops it by pid.
"""
from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time
from pathlib import Path

from common import (
    DOMAIN,
    RESULTS,
    dds_env,
    end_ping,
    percentiles,
    proc_cpu_s,
    run_json_script,
    setup_paths,
    spin_until,
    write_json,
)

setup_paths()

PING_TOPIC, PONG_TOPIC = 'bench_ping', 'bench_pong'
MATCH_TIMEOUT_S = 30.0


def _executor(kind: str):
    if kind == 'events':
        from rclpy.experimental import EventsExecutor
        return EventsExecutor()
    from rclpy.executors import SingleThreadedExecutor
    return SingleThreadedExecutor()


def _split(ns: int) -> tuple[float, float]:
    """Integer ns as (sec, nsec) floats: exact in float64."""
    return float(ns // 10**9), float(ns % 10**9)


def _join(sec: float, nsec: float) -> int:
    return int(sec) * 10**9 + int(nsec)


# --- pong ------------------------------------------------------------------------------------
def pong_main(args) -> int:
    import rclpy
    from geometry_msgs.msg import WrenchStamped
    from nav_msgs.msg import Odometry
    from rclpy.executors import ExternalShutdownException
    from rclpy.node import Node

    from auv_common.ros import qos

    rclpy.init()
    node = Node('bench_pong')
    answer = WrenchStamped()
    answer.header.frame_id = 'base_link_frd'
    pub = node.create_publisher(WrenchStamped, PONG_TOPIC, qos.LOOP)

    def on_ping(msg: Odometry, info=None) -> None:
        answer.header.stamp = msg.header.stamp
        if info is not None:        # the ping's DDS source timestamp rides back
            src = info['source_timestamp']
            answer.wrench.force.x, answer.wrench.force.y = _split(src)
        answer.wrench.torque.x, answer.wrench.torque.y = _split(time.time_ns())
        pub.publish(answer)

    # rclpy 7.1.6's EventsExecutor fails ("SystemError: null argument to internal
    # routine") on callbacks that take the MessageInfo: only the single one gets it
    callback = ((lambda msg, info: on_ping(msg, info)) if args.executor == 'single'
                else (lambda msg: on_ping(msg)))
    node.create_subscription(Odometry, PING_TOPIC, callback, qos.LOOP)
    ex = _executor(args.executor)
    ex.add_node(node)
    try:
        spin_until(ex, lambda: False, time.monotonic() + args.timeout)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


# --- ping ------------------------------------------------------------------------------------
def ping_main(args) -> int:
    import numpy as np
    import rclpy
    from geometry_msgs.msg import WrenchStamped
    from nav_msgs.msg import Odometry
    from rclpy.node import Node

    from auv_common.core.timebase import stamp_to_ns
    from auv_common.ros import qos
    from auv_common.ros.messages import fill_odometry

    t_start = time.monotonic()
    deadline = t_start + args.timeout
    env = dds_env(args.domain_id)
    peer = subprocess.Popen([sys.executable, __file__, '--role', 'pong', '--executor',
                             args.executor, '--timeout', str(args.timeout + 10)],
                            env=env, stdin=subprocess.DEVNULL)
    result: dict = {'executor': args.executor, 'count': args.count, 'rate_hz': args.rate,
                    'warmup': args.warmup, 'domain_id': args.domain_id}
    rclpy.init()
    node = Node('bench_ping')
    try:
        msg = Odometry()
        msg.header.frame_id, msg.child_frame_id = 'odom_ned', 'base_link_frd'
        eta, nu = np.array([1.0, 2.0, 3.0, 0.1]), np.array([0.5, 0.0, 0.1, 0.01])
        pub = node.create_publisher(Odometry, PING_TOPIC, qos.LOOP)
        state = {'k': 0, 'out': None, 'sent_perf': 0, 'skipped': 0, 'late': 0}
        rtt, answer, answer_src, publish_us = [], [], [], []
        total = args.count + args.warmup
        dt_ns = round(1e9 / args.rate)

        def send() -> None:
            k = state['k']
            fill_odometry(msg, k * dt_ns, eta, nu)
            state['out'] = k * dt_ns
            state['sent_wall'] = time.time_ns()
            state['sent_perf'] = t = time.perf_counter_ns()
            pub.publish(msg)
            if k >= args.warmup:
                publish_us.append((time.perf_counter_ns() - t) / 1e3)

        def on_pong(reply: WrenchStamped, info=None) -> None:
            now = time.perf_counter_ns()
            if stamp_to_ns(reply.header.stamp) != state['out']:
                return
            state['out'] = None
            if state['k'] >= args.warmup:
                w = reply.wrench
                rtt.append((now - state['sent_perf']) / 1e6)
                answer.append((_join(w.torque.x, w.torque.y) - state['sent_wall']) / 1e6)
                if info is not None:
                    answer_src.append((info['source_timestamp'] - _join(w.force.x, w.force.y))
                                      / 1e6)
            state['k'] += 1

        def on_tick() -> None:
            if state['out'] is not None:        # the previous answer is not back yet
                state['skipped'] += 1
                if (time.perf_counter_ns() - state['sent_perf']) < 1e9:
                    return
                state['late'] += 1              # lost for a second: send the next one
                state['k'] += 1
            if state['k'] < total:
                send()

        callback = ((lambda reply, info: on_pong(reply, info)) if args.executor == 'single'
                    else (lambda reply: on_pong(reply)))
        sub = node.create_subscription(WrenchStamped, PONG_TOPIC, callback, qos.LOOP)
        ex = _executor(args.executor)
        ex.add_node(node)
        match_deadline = min(deadline, time.monotonic() + MATCH_TIMEOUT_S)
        spin_until(ex, lambda: peer.poll() is not None or (
            pub.get_subscription_count() >= 1 and sub.get_publisher_count() >= 1), match_deadline)
        if not (pub.get_subscription_count() >= 1 and sub.get_publisher_count() >= 1):
            result['error'] = 'pong not matched'
            return 1
        settle = time.monotonic() + 0.5
        spin_until(ex, lambda: time.monotonic() > settle, deadline)
        cpu0 = (proc_cpu_s(os.getpid()), proc_cpu_s(peer.pid))
        w0 = time.monotonic()
        node.create_timer(1.0 / args.rate, on_tick)
        spin_until(ex, lambda: state['k'] >= total or peer.poll() is not None, deadline)
        wall = time.monotonic() - w0
        cpu1 = (proc_cpu_s(os.getpid()), proc_cpu_s(peer.pid))
        result.update(
            round_trips=len(rtt), skipped_ticks=state['skipped'], lost=state['late'],
            wall_s=wall, rtt_ms=percentiles(rtt), answer_ms=percentiles(answer),
            answer_source_ts_ms=percentiles(answer_src) if answer_src else None,
            publish_call_us=percentiles(publish_us),
            cpu_cores={role: (b - a) / wall if a is not None and b is not None else None
                       for role, a, b in zip(('ping', 'pong'), cpu0, cpu1)})
        if peer.poll() is not None:
            result['error'] = f'pong exited with status {peer.returncode}'
        elif state['k'] < total:
            result['error'] = f'timeout after {state["k"]} of {total} round trips'
        return 0 if 'error' not in result else 1
    except Exception as exc:
        result['error'] = f'{type(exc).__name__}: {exc}'
        return 1
    finally:
        end_ping(node, peer, result, args.json)


# --- driver ----------------------------------------------------------------------------------
def driver_main(args) -> int:
    out: dict = {'count': args.count, 'rate_hz': args.rate, 'executors': {}}
    ok = True
    for kind in (k for k in args.executors.split(',') if k):
        domain = DOMAIN['pingpong' if kind == 'single' else 'pingpong_events']
        part = args.json.with_name(f'{args.json.stem}-{kind}.json')
        timeout = 60.0 + 3.0 * (args.count + args.warmup) / args.rate
        doc = run_json_script(
            [__file__, '--role', 'ping', '--executor', kind, '--count', str(args.count),
             '--rate', str(args.rate), '--warmup', str(args.warmup), '--domain-id',
             str(domain), '--timeout', str(timeout - 20), '--json', str(part)],
            part, timeout, log=part.with_suffix('.log'), env=dds_env(domain))
        out['executors'][kind] = doc
        ok = ok and 'error' not in doc
        rtt, ans = doc.get('rtt_ms') or {}, doc.get('answer_ms') or {}
        print(f'pingpong {kind:6s}: rtt p50 {rtt.get("p50") or float("nan"):.3f} ms '
              f'p99 {rtt.get("p99") or float("nan"):.3f} ms; answer p50 '
              f'{ans.get("p50") or float("nan"):.3f} ms p99 {ans.get("p99") or float("nan"):.3f} ms'
              f'{"  ERROR " + doc["error"] if "error" in doc else ""}', flush=True)
    write_json(args.json, out)
    return 0 if ok else 1


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--role', choices=('driver', 'ping', 'pong'), default='driver')
    ap.add_argument('--executors', default='single,events')
    ap.add_argument('--executor', choices=('single', 'events'), default='single')
    ap.add_argument('--count', type=int, default=3000)
    ap.add_argument('--warmup', type=int, default=200)
    ap.add_argument('--rate', type=float, default=500.0, help='pings per second (wall timer)')
    ap.add_argument('--domain-id', type=int, default=DOMAIN['pingpong'])
    ap.add_argument('--timeout', type=float, default=120.0)
    ap.add_argument('--json', type=Path, default=RESULTS / 'pingpong.json')
    args = ap.parse_args(argv)
    if args.role == 'pong':
        return pong_main(args)
    if args.role == 'ping':
        return ping_main(args)
    return driver_main(args)


if __name__ == '__main__':
    sys.exit(main())
