"""Benchmark 6: what one lockstep step costs inside the nodes, in one process, no DDS.

The lockstep loop of an auv-sim run (the default SimConfig: its plant, controller and
trajectory parameters, sim time for the controller and the trajectory node) is run in
this process with the nodes' callbacks called directly: the controller's odometry
callback (parse, checks, law, command and estimate serialised) with the bytes the plant
published, the plant's command callback (parse the command, RK4, measure, serialise the
odometry) with the bytes the controller published. Between two callbacks, untimed, the
plant's last /clock goes to the controller's clock and to the trajectory node, whose
windows go to the controller's reference callback (timed on their own), as the
executors would deliver them. Each callback is timed on its own; microseconds per call,
median of ``--repeats`` blocks of ``--calls`` steps. The script fails unless every step
was real: the plant stepped once per command, every sample was answered with a command
of its stamp, nothing was rejected and the controller ended ACTIVE. For comparison, the
same messages through rclpy's own (de)serialisation. Warm caches: inside a running
loop, where other processes run between two calls, the same code takes longer
(bench/lockstep.py measures that).

    python bench/node_costs.py [--calls 3000] [--repeats 5] [--json FILE]
"""
from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

from common import DOMAIN, RESULTS, check_domain, setup_paths, write_json

setup_paths()


class _Sink:
    def publish(self, _msg) -> None:
        pass


class _Last:
    """A publisher replaced by the last message published (the plant reuses its /clock
    message: the stamp is read at once)."""

    def __init__(self, keep=lambda msg: msg) -> None:
        self.keep, self.last, self.count = keep, None, 0

    def publish(self, msg) -> None:
        self.last = self.keep(msg)
        self.count += 1


class _Forward:
    """A publisher replaced by the subscriber's callback, timed."""

    def __init__(self, callback) -> None:
        self.callback, self.seconds, self.count = callback, 0.0, 0

    def publish(self, msg) -> None:
        t = time.perf_counter()
        self.callback(msg)
        self.seconds += time.perf_counter() - t
        self.count += 1


def _per_call_us(fn, calls: int, repeats: int) -> float:
    """Median over ``repeats`` blocks of ``calls`` calls fn(i), in us per call."""
    blocks = []
    for r in range(repeats):
        t = time.perf_counter()
        for i in range(calls):
            fn(r * calls + i)
        blocks.append((time.perf_counter() - t) / calls * 1e6)
    return statistics.median(blocks)


def _overrides(values: dict):
    from rclpy.parameter import Parameter
    return [Parameter(name, value=value) for name, value in values.items()]


def lockstep_loop(calls: int, repeats: int) -> tuple[dict[str, float], dict, list, list]:
    """The in-process lockstep loop: (us per call, checks, the command bytes, the
    odometry bytes); raises unless every step was real."""
    import rclpy
    from rclpy.parameter import Parameter
    from rosgraph_msgs.msg import Clock

    from auv_adaptive_control.controller_node import ControllerNode
    from auv_adaptive_control.supervisor import ACTIVE
    from auv_bringup.scenario import SimConfig
    from auv_common.core.timebase import ns_to_stamp, stamp_to_ns
    from auv_common.ros.messages import odometry_fields, wrench_fields
    from auv_sim_plant.plant_node import PlantNode
    from auv_trajectory.trajectory_node import TrajectoryNode

    n = calls * repeats
    params = SimConfig().node_parameters()          # what auv-sim passes the nodes
    sim_time = [Parameter('use_sim_time', value=True)]
    plant = PlantNode(parameter_overrides=_overrides(params['plant']))
    ctrl = ControllerNode(parameter_overrides=_overrides(params['controller']) + sim_time)
    traj = TrajectoryNode(parameter_overrides=_overrides(params['trajectory']) + sim_time)
    try:
        if plant.config.steps is not None and plant.config.steps < n:
            raise ValueError(f'{n} steps asked, the run has {plant.config.steps}')
        odom, clock = _Last(), _Last(lambda msg: stamp_to_ns(msg.clock))
        command = _Last()
        plant._odom_pub, plant._clock_pub = odom, clock
        ctrl._cmd_pub, ctrl._alpha_pub, ctrl._diag_pub = command, _Sink(), _Sink()
        reference = _Forward(ctrl._on_reference)
        traj._ref_pub, traj._pose_pub = reference, _Sink()
        time_msg, delivered = Clock(), None

        def deliver_clock() -> None:
            """The plant's newest /clock to the controller and the trajectory node."""
            nonlocal delivered
            if clock.last == delivered:
                return
            delivered = clock.last
            ctrl.get_clock().set_ros_time_override(rclpy.time.Time(nanoseconds=delivered))
            ns_to_stamp(delivered, time_msg.clock)
            traj._on_clock(time_msg)

        # the controller's start-up hold for a latched e-stop (steady clock) runs out
        time.sleep(max(0.0, ctrl._estop.startup.until - time.monotonic()))
        plant._started = True                       # as _try_start once all are matched
        plant._publish_clock()
        plant._advance()
        commands, odoms = [], []
        ctrl_s, plant_s = [], []
        for _ in range(repeats):
            c_s = p_s = 0.0
            for _ in range(calls):
                deliver_clock()
                sample = odom.last
                t = time.perf_counter()
                ctrl._on_odom(sample)
                t1 = time.perf_counter()
                answer = command.last
                plant._on_cmd(answer)
                t2 = time.perf_counter()
                c_s, p_s = c_s + t1 - t, p_s + t2 - t1
                stamp = odometry_fields(sample).stamp_ns
                if command.count != len(commands) + 1 or wrench_fields(answer)[0] != stamp:
                    raise RuntimeError(f'the odometry of t = {stamp} ns was not answered '
                                       f'(state {ctrl.state}: {ctrl.reason})')
                odoms.append(sample)
                commands.append(answer)
            ctrl_s.append(c_s / calls * 1e6)
            plant_s.append(p_s / calls * 1e6)
        checks = {'plant_steps': plant._k, 'commands_answered': len(commands),
                  'plant_rejected_commands': plant.rejected_commands,
                  'controller_rejected': sum(ctrl.rejected.values()),
                  'controller_state': ctrl.state, 'reference_windows': reference.count}
        if plant._k != n or plant.rejected_commands:
            raise RuntimeError(f'the plant stepped {plant._k} times for {n} commands, '
                               f'refused {plant.rejected_commands}')
        if any(ctrl.rejected.values()) or ctrl.state != ACTIVE:
            raise RuntimeError(f'the controller ended {ctrl.state} ({ctrl.reason}), '
                               f'rejected {ctrl.rejected}')
        if not reference.count:
            raise RuntimeError('no reference window reached the controller')
        out = {'controller_answer_from_odometry_bytes_us': statistics.median(ctrl_s),
               'plant_step_from_command_bytes_us': statistics.median(plant_s),
               'controller_reference_window_from_bytes_us':
                   reference.seconds / reference.count * 1e6}
        return out, checks, commands, odoms
    finally:
        for node in (plant, ctrl, traj):
            node.destroy_node()


def measure(calls: int, repeats: int, domain_id: int) -> tuple[dict[str, float], dict]:
    import numpy as np
    import rclpy
    from geometry_msgs.msg import WrenchStamped
    from nav_msgs.msg import Odometry
    from rclpy.serialization import deserialize_message, serialize_message

    from auv_common.core import frames
    from auv_common.ros.messages import fill_odometry, fill_wrench, odometry_bytes, wrench_bytes

    rclpy.init(domain_id=check_domain(domain_id))
    try:
        out, checks, commands, odoms = lockstep_loop(calls, repeats)
        msg = WrenchStamped()
        msg.header.frame_id = frames.BODY_FRAME
        odom = Odometry()
        odom.header.frame_id, odom.child_frame_id = frames.WORLD_FRAME, frames.BODY_FRAME
        eta, nu = np.array([1.0, 2.0, 3.0, 0.1]), np.array([0.5, 0.0, 0.1, 0.01])
        out.update({
            'wrench_bytes_cdr_py_us':
                _per_call_us(lambda i: wrench_bytes(i, np.ones(4), frames.BODY_FRAME),
                             calls, repeats),
            'rclpy_wrench_fill_and_serialize_us':
                _per_call_us(lambda i: serialize_message(fill_wrench(msg, i, np.ones(4))),
                             calls, repeats),
            'rclpy_wrench_deserialize_us':
                _per_call_us(lambda i: deserialize_message(commands[i], WrenchStamped),
                             calls, repeats),
            'odometry_bytes_cdr_py_us':
                _per_call_us(lambda i: odometry_bytes(i, eta, nu, frames.WORLD_FRAME,
                                                      frames.BODY_FRAME), calls, repeats),
            'rclpy_odometry_fill_and_serialize_us':
                _per_call_us(lambda i: serialize_message(fill_odometry(odom, i, eta, nu)),
                             calls, repeats),
            'rclpy_odometry_deserialize_us':
                _per_call_us(lambda i: deserialize_message(odoms[i], Odometry), calls, repeats),
        })
        return out, checks
    finally:
        rclpy.try_shutdown()


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--calls', type=int, default=3000)
    ap.add_argument('--repeats', type=int, default=5)
    ap.add_argument('--domain-id', type=int, default=DOMAIN['node_costs'])
    ap.add_argument('--json', type=Path, default=RESULTS / 'node_costs.json')
    args = ap.parse_args(argv)
    doc: dict = {'calls': args.calls, 'repeats': args.repeats}
    try:
        doc['us_per_call'], doc['checks'] = measure(args.calls, args.repeats, args.domain_id)
    except Exception as exc:
        doc['error'] = f'{type(exc).__name__}: {exc}'
    write_json(args.json, doc)
    for name, value in (doc.get('us_per_call') or {}).items():
        print(f'{name:45s} {value:8.1f} us')
    if 'checks' in doc:
        print('checks: ' + ', '.join(f'{k} {v}' for k, v in doc['checks'].items()))
    if 'error' in doc:
        print(f'ERROR {doc["error"]}')
    return 0 if 'error' not in doc else 1


if __name__ == '__main__':
    sys.exit(main())
