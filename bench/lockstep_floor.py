"""Benchmark 5b: the floor of lockstep. Two processes answer each other back to back: ping
sends a nav_msgs/Odometry as soon as the previous geometry_msgs/WrenchStamped answer is
in, pong answers each at once. Round trips per second is what a lockstep simulation
would reach if the plant and the controller did no work at all (one step = one round
trip), with the loop's QoS and EventsExecutor, messages as CDR bytes (raw publish and
subscription, as the nodes now send them) or as rclpy messages, and the two processes
either placed by the scheduler or pinned to one CPU (auv-sim --cpu-affinity auto).

    python bench/lockstep_floor.py [--count 5000] [--json FILE]

Roles: without --role it runs every variant, each as a ping process with a hard
timeout; a ping process starts its pong peer and stops it by pid.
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
    proc_cpu_s,
    run_json_script,
    setup_paths,
    spin_until,
    write_json,
)

setup_paths()

PING_TOPIC, PONG_TOPIC = 'floor_ping', 'floor_pong'
MATCH_TIMEOUT_S = 30.0
VARIANTS = (('raw', False), ('raw', True), ('messages', False))   # (payload, pinned)


def _node(name: str):
    import rclpy
    from rclpy.experimental import EventsExecutor
    from rclpy.node import Node
    rclpy.init()
    node = Node(name)
    ex = EventsExecutor()
    ex.add_node(node)
    return node, ex


def _payloads(raw: bool):
    from geometry_msgs.msg import WrenchStamped
    from nav_msgs.msg import Odometry
    from rclpy.serialization import serialize_message
    ping, pong = Odometry(), WrenchStamped()
    ping.header.frame_id, ping.child_frame_id = 'odom_ned', 'base_link_frd'
    pong.header.frame_id = 'base_link_frd'
    if raw:
        return serialize_message(ping), serialize_message(pong)
    return ping, pong


def pong_main(args) -> int:
    import rclpy
    from geometry_msgs.msg import WrenchStamped
    from nav_msgs.msg import Odometry
    from rclpy.executors import ExternalShutdownException

    from auv_common.ros import qos
    node, ex = _node('floor_pong')
    _, answer = _payloads(args.payload == 'raw')
    pub = node.create_publisher(WrenchStamped, PONG_TOPIC, qos.LOOP)
    node.create_subscription(Odometry, PING_TOPIC, lambda _msg: pub.publish(answer), qos.LOOP,
                             raw=args.payload == 'raw')
    try:
        spin_until(ex, lambda: False, time.monotonic() + args.timeout)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


def ping_main(args) -> int:
    if args.pinned:     # before the peer starts and before rclpy's threads: all inherit
        os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})
    peer = subprocess.Popen([sys.executable, __file__, '--role', 'pong', '--payload',
                             args.payload, '--timeout', str(args.timeout + 10)],
                            env=dds_env(args.domain_id), stdin=subprocess.DEVNULL)
    from geometry_msgs.msg import WrenchStamped
    from nav_msgs.msg import Odometry

    from auv_common.ros import qos
    result: dict = {'payload': args.payload, 'pinned': args.pinned, 'count': args.count}
    deadline = time.monotonic() + args.timeout
    node, ex = _node('floor_ping')
    try:
        ping, _ = _payloads(args.payload == 'raw')
        pub = node.create_publisher(Odometry, PING_TOPIC, qos.LOOP)
        state = {'k': 0}

        def on_answer(_msg) -> None:
            state['k'] += 1
            if state['k'] < args.count:
                pub.publish(ping)

        sub = node.create_subscription(WrenchStamped, PONG_TOPIC, on_answer, qos.LOOP,
                                       raw=args.payload == 'raw')

        def matched() -> bool:
            return pub.get_subscription_count() >= 1 and sub.get_publisher_count() >= 1

        spin_until(ex, lambda: peer.poll() is not None or matched(),
                   min(deadline, time.monotonic() + MATCH_TIMEOUT_S))
        if not matched():
            result['error'] = 'pong not matched'
            return 1
        settle = time.monotonic() + 0.5
        spin_until(ex, lambda: time.monotonic() > settle, deadline)
        cpu0 = (proc_cpu_s(os.getpid()), proc_cpu_s(peer.pid))
        t0 = time.monotonic()
        pub.publish(ping)
        spin_until(ex, lambda: state['k'] >= args.count or peer.poll() is not None, deadline)
        wall = time.monotonic() - t0
        cpu1 = (proc_cpu_s(os.getpid()), proc_cpu_s(peer.pid))
        result.update(round_trips=state['k'], wall_s=wall,
                      round_trips_per_s=state['k'] / wall,
                      cpu_cores=sum(b - a for a, b in zip(cpu0, cpu1)
                                    if a is not None and b is not None) / wall)
        if state['k'] < args.count:
            result['error'] = f'{state["k"]} of {args.count} round trips before the deadline'
        return 0 if 'error' not in result else 1
    except Exception as exc:
        result['error'] = f'{type(exc).__name__}: {exc}'
        return 1
    finally:
        end_ping(node, peer, result, args.json)


def driver_main(args) -> int:
    out: dict = {'count': args.count, 'variants': []}
    ok = True
    can_pin = hasattr(os, 'sched_setaffinity') and len(os.sched_getaffinity(0)) >= 2
    for payload, pinned in VARIANTS:
        if pinned and not can_pin:
            continue
        part = args.json.with_name(f'{args.json.stem}-{payload}{"-pinned" if pinned else ""}.json')
        cmd = [__file__, '--role', 'ping', '--payload', payload, '--count', str(args.count),
               '--domain-id', str(args.domain_id), '--timeout', '60', '--json', str(part)]
        doc = run_json_script(cmd + (['--pinned'] if pinned else []), part, 120,
                              log=part.with_suffix('.log'), env=dds_env(args.domain_id))
        out['variants'].append(doc)
        ok = ok and 'error' not in doc
        print(f'lockstep floor ({payload}, {"pinned to one CPU" if pinned else "unpinned"}): '
              f'{doc.get("round_trips_per_s") or 0:.0f} round trips/s, '
              f'{doc.get("cpu_cores") or 0:.2f} cores'
              f'{"  ERROR " + doc["error"] if "error" in doc else ""}', flush=True)
    write_json(args.json, out)
    return 0 if ok else 1


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--role', choices=('driver', 'ping', 'pong'), default='driver')
    ap.add_argument('--payload', choices=('raw', 'messages'), default='raw')
    ap.add_argument('--pinned', action='store_true')
    ap.add_argument('--count', type=int, default=5000)
    ap.add_argument('--domain-id', type=int, default=DOMAIN['lockstep_floor'])
    ap.add_argument('--timeout', type=float, default=60.0)
    ap.add_argument('--json', type=Path, default=RESULTS / 'lockstep_floor.json')
    args = ap.parse_args(argv)
    if args.role == 'pong':
        return pong_main(args)
    if args.role == 'ping':
        return ping_main(args)
    return driver_main(args)


if __name__ == '__main__':
    sys.exit(main())
