"""Benchmark 6: what one lockstep step costs inside the nodes, in one process, no DDS.

The plant's command callback (parse the command, RK4, measure, serialise the odometry)
and the controller's odometry callback (parse, checks, law, command and estimate
serialised) are called directly with the bytes the other side would send, their
publishers replaced by sinks; and, for comparison, the same messages through rclpy's
own (de)serialisation. Microseconds per call, median of ``--repeats`` blocks. Warm
caches: inside a running loop, where other processes run between two calls, the same
code takes longer (bench/lockstep.py measures that).

    python bench/node_costs.py [--calls 3000] [--repeats 5] [--json FILE]
"""
from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

from common import RESULTS, setup_paths, write_json

setup_paths()


class _Sink:
    def publish(self, _msg) -> None:
        pass


def _per_call_us(fn, calls: int, repeats: int) -> float:
    """Median over ``repeats`` blocks of ``calls`` calls fn(i), in us per call."""
    blocks = []
    for r in range(repeats):
        t = time.perf_counter()
        for i in range(calls):
            fn(r * calls + i)
        blocks.append((time.perf_counter() - t) / calls * 1e6)
    return statistics.median(blocks)


def measure(calls: int, repeats: int) -> dict[str, float]:
    import numpy as np
    import rclpy
    from geometry_msgs.msg import WrenchStamped
    from nav_msgs.msg import Odometry
    from rclpy.parameter import Parameter
    from rclpy.serialization import deserialize_message, serialize_message

    from auv_common.core import frames
    from auv_adaptive_control.controller_node import ControllerNode
    from auv_common.ros.messages import (fill_odometry, fill_wrench, odometry_bytes,
                                         reference_bytes, wrench_bytes)
    from auv_common.core.reference import ReferenceSample
    from auv_sim_plant.plant_node import PlantNode

    n = calls * repeats
    rclpy.init()
    try:
        plant = PlantNode(parameter_overrides=[Parameter('clock_mode', value='lockstep')])
        plant._odom_pub = plant._clock_pub = _Sink()
        plant._started = True
        dt = plant.config.dt_ns
        commands = [wrench_bytes(k * dt, np.ones(4), frames.BODY_FRAME) for k in range(n)]

        ctrl = ControllerNode(parameter_overrides=[Parameter('use_sim_time', value=True)])
        ctrl._cmd_pub = ctrl._alpha_pub = ctrl._diag_pub = _Sink()
        ctrl.get_clock().set_ros_time_override(rclpy.time.Time(nanoseconds=0))
        samples = [ReferenceSample(np.array([0.01 * i, 10.0, 10.0, 0.3]),
                                   np.array([0.1, 0.0, 0.0, 0.0]), np.zeros(4))
                   for i in range(n + 1)]
        ctrl._on_reference(reference_bytes(0, dt, samples, frames.WORLD_FRAME))
        odoms = [odometry_bytes(k * dt, np.array([0.01 * k, 9.0, 9.0, 1.0]), np.zeros(4),
                                frames.WORLD_FRAME, frames.BODY_FRAME) for k in range(n)]
        out = {
            'plant_step_from_command_bytes_us':
                _per_call_us(lambda i: plant._on_cmd(commands[i]), calls, repeats),
            'controller_answer_from_odometry_bytes_us':
                _per_call_us(lambda i: ctrl._on_odom(odoms[i]), calls, repeats),
        }
        if plant._k != n:
            raise RuntimeError(f'the plant stepped {plant._k} times for {n} commands')
        if ctrl.rejected and any(ctrl.rejected.values()):
            raise RuntimeError(f'the controller rejected samples: {ctrl.rejected}')
        msg = WrenchStamped()
        msg.header.frame_id = frames.BODY_FRAME
        odom = Odometry()
        odom.header.frame_id, odom.child_frame_id = frames.WORLD_FRAME, frames.BODY_FRAME
        eta, nu = np.array([1.0, 2.0, 3.0, 0.1]), np.array([0.5, 0.0, 0.1, 0.01])
        out.update({
            'wrench_bytes_cdr_py_us':
                _per_call_us(lambda i: wrench_bytes(i, np.ones(4), frames.BODY_FRAME),
                             calls, repeats),
            'wrench_fill_and_serialize_rclpy_us':
                _per_call_us(lambda i: serialize_message(fill_wrench(msg, i, np.ones(4))),
                             calls, repeats),
            'wrench_deserialize_rclpy_us':
                _per_call_us(lambda i: deserialize_message(commands[i], WrenchStamped),
                             calls, repeats),
            'odometry_bytes_cdr_py_us':
                _per_call_us(lambda i: odometry_bytes(i, eta, nu, frames.WORLD_FRAME,
                                                      frames.BODY_FRAME), calls, repeats),
            'odometry_fill_and_serialize_rclpy_us':
                _per_call_us(lambda i: serialize_message(fill_odometry(odom, i, eta, nu)),
                             calls, repeats),
            'odometry_deserialize_rclpy_us':
                _per_call_us(lambda i: deserialize_message(odoms[i], Odometry), calls, repeats),
        })
        plant.destroy_node()
        ctrl.destroy_node()
        return out
    finally:
        rclpy.try_shutdown()


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--calls', type=int, default=3000)
    ap.add_argument('--repeats', type=int, default=5)
    ap.add_argument('--json', type=Path, default=RESULTS / 'node_costs.json')
    args = ap.parse_args(argv)
    doc: dict = {'calls': args.calls, 'repeats': args.repeats}
    try:
        doc['us_per_call'] = measure(args.calls, args.repeats)
    except Exception as exc:
        doc['error'] = f'{type(exc).__name__}: {exc}'
    write_json(args.json, doc)
    for name, value in (doc.get('us_per_call') or {}).items():
        print(f'{name:45s} {value:8.1f} us')
    if 'error' in doc:
        print(f'ERROR {doc["error"]}')
    return 0 if 'error' not in doc else 1


if __name__ == '__main__':
    sys.exit(main())
