"""auv-vehicle: the vehicle's nodes without ROS's launch tools (a pip install), with the
arguments of ``vehicle_launch.py``.

    auv-vehicle vehicle:=bluerov2-heavy odom_topic:=/mavros/local_position/odom \
        cmd_wrench_topic:=/bluerov2/cmd_wrench record:=true
    auv-vehicle --show-args

The nodes and their parameters come from vehicle_plan.py, as in the launch file. Each
runs as its own process (processes.py: the user's ROS_DOMAIN_ID, discovery on this host
unless ROS_AUTOMATIC_DISCOVERY_RANGE says otherwise, the project's Fast DDS profile), its
output shown with its name; Ctrl-C (or SIGTERM) ends every one by its pid, the recorder
last. A node that exits by itself ends the others (exit status 1).
"""
from __future__ import annotations

import datetime
import os
import signal
import sys
import time
from pathlib import Path
from typing import Sequence

from .processes import DISCOVERY_ENV, NodeProcess, parameters_yaml, ros_environment, start_node
from .vehicle_plan import VEHICLE_ARGUMENTS, VehiclePlan, vehicle_plan

PROG = 'auv-vehicle'
USAGE = f'usage: {PROG} vehicle:=NAME_OR_PATH [name:=value ...] | --show-args | --help'
POLL_S = 0.2
STOP_GRACE_S = 15.0


def show_args() -> str:
    """The arguments as ``ros2 launch --show-args`` lists them."""
    lines = ["Arguments (pass arguments as '<name>:=<value>'):", '']
    for a in VEHICLE_ARGUMENTS:
        default = '(required)' if a.default is None else f"(default: '{a.default}')"
        lines += [f"    '{a.name}':", f'        {a.description}', f'        {default}', '']
    return '\n'.join(lines)


def parse(argv: Sequence[str]) -> dict[str, str]:
    """``name:=value`` arguments; ValueError naming a malformed or repeated one."""
    values: dict[str, str] = {}
    for token in argv:
        name, sep, value = token.partition(':=')
        if not sep or not name:
            raise ValueError(f'expected name:=value, got {token!r}')
        if name in values:
            raise ValueError(f'{name} given twice')
        values[name] = value
    return values


def log_directory() -> Path:
    base = Path(os.environ.get('ROS_LOG_DIR') or Path.home() / '.ros' / 'log')
    stamp = datetime.datetime.now().strftime('%Y%m%d-%H%M%S')
    return base / f'{PROG}-{stamp}-{os.getpid()}'


class Output:
    """Shows what each node writes to its log, line by line, with its name in front."""

    def __init__(self) -> None:
        self._offsets: dict[str, int] = {}

    def show(self, processes: Sequence[NodeProcess]) -> None:
        for p in processes:
            try:
                with open(p.log_path, 'rb') as f:
                    f.seek(self._offsets.get(p.name, 0))
                    data = f.read()
            except OSError:
                continue
            complete = data.rfind(b'\n') + 1        # whole lines only
            self._offsets[p.name] = self._offsets.get(p.name, 0) + complete
            for line in data[:complete].decode(errors='replace').splitlines():
                print(f'[{p.name}] {line}', flush=True)


def summary(plan: VehiclePlan) -> list[str]:
    p = plan.profile
    lines = [f'{PROG}: vehicle {p.name}, law {p.law}, saturation '
             f'{", ".join(f"{v:g}" for v in p.saturation)} (N, N, N, N m)',
             f'  odometry from {plan.topic("odom")}, wrench to {plan.topic("cmd_wrench")}']
    if any(n.name == 'allocator' for n in plan.nodes):
        allocator = plan.node('allocator').parameters
        lines.append(f'  thrusters {allocator["layout"]}'
                     + (f', forces on {allocator["thruster_topic_pattern"]}'
                        if allocator['thruster_topic_pattern'] else ''))
    if plan.bag_dir:
        lines.append(f'  recording to {plan.bag_dir}')
    if plan.params_file:
        lines.append(f'  parameters from {plan.params_file} over the profile')
    return lines


def run(plan: VehiclePlan, log_dir: Path) -> int:
    domain = os.environ.get('ROS_DOMAIN_ID', '0') or '0'
    if not domain.isdigit():
        print(f'{PROG}: error: ROS_DOMAIN_ID must be a number, got {domain!r}',
              file=sys.stderr)
        return 2
    env = ros_environment(int(domain), os.environ.get(DISCOVERY_ENV) or 'LOCALHOST')
    log_dir.mkdir(parents=True, exist_ok=True)
    params = log_dir / 'parameters.yaml'
    params.write_text(parameters_yaml({n.name: n.parameters for n in plan.nodes}))
    user = ('--params-file', plan.params_file) if plan.params_file else ()
    stop: list[int] = []
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda signum, _frame: stop.append(signum))
    processes: list[NodeProcess] = []
    output = Output()
    status = 0
    try:
        for line in summary(plan):
            print(line, flush=True)
        for node in plan.nodes:
            remaps = [arg for a, b in node.remappings for arg in ('-r', f'{a}:={b}')]
            processes.append(start_node(node.name, params, env, log_dir, plan.namespace,
                                        (*remaps, *user)))
        print(f'{PROG}: started {", ".join(f"{p.name} ({p.pid})" for p in processes)} in '
              f'{plan.namespace}; logs in {log_dir}', flush=True)
        print(f'{PROG}: the controller is inactive: auv-ctl activate holds the pose the '
              'vehicle has then, auv-ctl start starts the path; Ctrl-C ends every node',
              flush=True)
        while not stop:
            output.show(processes)
            ended = next((p for p in processes if p.poll() is not None), None)
            if ended is not None:
                output.show(processes)
                print(f'{PROG}: {ended.name} exited with code {ended.poll()}; stopping the '
                      'others', file=sys.stderr, flush=True)
                status = 1
                break
            time.sleep(POLL_S)
    finally:
        # the recorder last, so it has the controller's last zero wrench
        for p in sorted(processes, key=lambda p: p.name == 'recorder'):
            p.stop(grace=STOP_GRACE_S)
        output.show(processes)
    return status


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv and argv[0] in ('-h', '--help'):
        print(USAGE + '\n\n' + (__doc__ or '').split('\n\n')[0] + '\n\n' + show_args())
        return 0
    if argv and argv[0] == '--show-args':
        print(show_args())
        return 0
    try:
        plan = vehicle_plan(parse(argv))
    except ValueError as exc:
        print(f'{USAGE}\n{PROG}: error: {exc}', file=sys.stderr)
        return 2
    return run(plan, log_directory())


if __name__ == '__main__':
    sys.exit(main())
