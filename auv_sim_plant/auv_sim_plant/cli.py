"""auv-sim: run a scenario offline or over DDS, record it, print and save its summary."""
from __future__ import annotations

import argparse
import datetime as _dt
import json
import os
import sys
from pathlib import Path
from typing import Any, Sequence

from auv_adaptive_control.controller_config import LAWS
from auv_adaptive_control.metrics import summarize
from auv_trajectory.trajectories import SCENARIOS

from .config import CLOCK_MODES
from .dynamics import PLANT_MODELS
from .scenario import NODES, STARTS, SimConfig

DEFAULT_DURATION = {'paper-circle': 700.0, 'paper-spiral': 1500.0}


def _param(text: str) -> tuple[str, str, Any]:
    """'node.name=value' with value parsed as JSON (numbers, lists, true/false) or text."""
    try:
        key, raw = text.split('=', 1)
        node, name = key.split('.', 1)
    except ValueError:
        raise argparse.ArgumentTypeError(f'expected NODE.NAME=VALUE, got {text!r}') from None
    if node not in NODES:
        raise argparse.ArgumentTypeError(f'node must be one of {", ".join(NODES)}: {text!r}')
    try:
        value = json.loads(raw)
    except json.JSONDecodeError:
        value = raw
    return node, name, value


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog='auv-sim', description=__doc__)
    p.add_argument('--scenario', choices=SCENARIOS, default='paper-circle')
    p.add_argument('--plant', choices=PLANT_MODELS, default='paper')
    p.add_argument('--law', choices=LAWS, default='paper')
    p.add_argument('--gamma', choices=('default', 'paper', 'recommended'), default='default',
                   help='Gamma preset (default: paper law as printed, slotine-li recommended; '
                   'paper: as printed; recommended: positive definite)')
    p.add_argument('--alpha0', type=float, default=0.5, metavar='FRACTION',
                   help='initial estimate as a fraction of the true parameters')
    p.add_argument('--start', choices=STARTS, default='origin',
                   help='origin: at rest at eta = 0; reference: at rest at eta_d(0)')
    p.add_argument('--duration', type=float, metavar='SECONDS',
                   help='simulated time (default: the paper\'s, 700 s circle, 1500 s spiral)')
    p.add_argument('--dt', type=float, default=0.01, help='plant step and sample time, s')
    p.add_argument('--blend-time', type=float, default=0.0, metavar='SECONDS',
                   help='quintic blend-in of the reference from the start pose (0: off)')
    p.add_argument('--transport', choices=('offline', 'dds'), default='offline')
    p.add_argument('--clock', choices=CLOCK_MODES, default='lockstep')
    p.add_argument('--bag', type=Path, metavar='DIR',
                   help='bag directory (dds; default bags/<scenario>-<UTC time>)')
    p.add_argument('--no-bag', action='store_true', help='dds: keep no bag')
    p.add_argument('--summary', type=Path, metavar='FILE.json', help='write the summary here')
    p.add_argument('--param', type=_param, action='append', default=[], metavar='NODE.NAME=V',
                   help='extra node parameter, e.g. plant.current=[0.1,0,0] (repeatable)')
    p.add_argument('--domain-id', type=int, default=None,
                   help='ROS_DOMAIN_ID of the DDS run (default: $ROS_DOMAIN_ID or 0)')
    p.add_argument('--discovery-range', default='LOCALHOST',
                   choices=('LOCALHOST', 'SUBNET', 'SYSTEM_DEFAULT', 'OFF'),
                   help='ROS_AUTOMATIC_DISCOVERY_RANGE of the node processes')
    p.add_argument('--timeout', type=float, help='dds: wall-clock limit of the run, s')
    p.add_argument('--quiet', action='store_true', help='do not print the summary')
    return p


def config_from_args(args: argparse.Namespace) -> SimConfig:
    overrides: dict[str, dict[str, Any]] = {}
    for node, name, value in args.param:
        overrides.setdefault(node, {})[name] = value
    duration = args.duration if args.duration is not None else DEFAULT_DURATION[args.scenario]
    return SimConfig(scenario=args.scenario, plant=args.plant, law=args.law, gamma=args.gamma,
                     alpha0=args.alpha0, start=args.start, duration=duration, dt=args.dt,
                     clock=args.clock, blend_time=args.blend_time, overrides=overrides)


def default_bag_dir(scenario: str) -> Path:
    stamp = _dt.datetime.now(_dt.timezone.utc).strftime('%Y%m%dT%H%M%SZ')
    return Path('bags') / f'{scenario}-{stamp}'


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        config = config_from_args(args)
    except ValueError as exc:
        parser.error(str(exc))
    if args.transport == 'offline':
        from .offline import run_offline
        summary = summarize(run_offline(config))
        status = 0
    else:
        from .dds_run import run_dds
        bag = None if args.no_bag else (args.bag or default_bag_dir(config.scenario))
        if bag is not None and bag.exists() and any(bag.iterdir()):
            parser.error(f'bag directory {bag} exists and is not empty')
        domain = args.domain_id if args.domain_id is not None else int(
            os.environ.get('ROS_DOMAIN_ID', '0'))
        result = run_dds(config, bag, domain_id=domain, discovery_range=args.discovery_range,
                         timeout=args.timeout)
        if not result.ok or result.log is None:
            print(f'auv-sim: DDS run {result.status}; exit codes {result.exit_codes}',
                  file=sys.stderr)
            for name, tail in result.logs.items():
                if tail.strip():
                    print(f'--- {name} (last lines) ---\n{tail}', file=sys.stderr)
            return 1
        summary = summarize(result.log)
        summary['run'] = {'wall_time_s': result.wall_time_s,
                          'steps_per_s': summary['samples'] / result.wall_time_s,
                          'bag': str(result.bag_dir) if result.bag_dir else None}
        status = 0
    summary['config'] = {**config.as_dict(), 'transport': args.transport}
    text = json.dumps(summary, indent=2)
    if args.summary:
        args.summary.parent.mkdir(parents=True, exist_ok=True)
        args.summary.write_text(text + '\n')
    if not args.quiet:
        print(text)
    return status


if __name__ == '__main__':
    sys.exit(main())
