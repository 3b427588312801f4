"""The subcommands of ``auv-bag`` that need the controller, the plant or the trajectories
(this package is above them all), registered through auv_bag's entry points
(auv_bag/plugins.py): ``rerun-controller``; and the description of a recorded
controller that the analysis asks for."""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any, Mapping

from auv_adaptive_control.laws import law_names
from auv_bag.cli import EXIT_OK, EXIT_USAGE, Progress, write_json
from auv_bag.plugins import ControllerDescription


def describe_controller(parameters: Mapping[str, Any]) -> ControllerDescription:
    """The estimated parameters and the law's frame of a controller recorded with
    ``parameters``; ValueError if they are invalid."""
    from auv_adaptive_control.controller_core import ControllerCore

    from .rerun import build_config
    core = ControllerCore(build_config(parameters, {})[0])
    return ControllerDescription(names=tuple(core.names), law_frame=core.law_frame)


def _rerun_controller(args: argparse.Namespace) -> int:
    from .rerun import format_result, parse_param, rerun_controller
    overrides: dict[str, Any] = {}
    try:
        for text in args.param:
            name, value = parse_param(text)
            overrides[name] = value
    except ValueError as exc:
        print(f'auv-bag rerun-controller: error: {exc}', file=sys.stderr)
        return EXIT_USAGE
    if args.law is not None:
        overrides['law'] = args.law
    progress = Progress('auv-bag rerun-controller', args.quiet)
    try:
        result = rerun_controller(args.bag, overrides, namespace=args.namespace,
                                  every_sample=args.every_sample, progress=progress.update)
    except ValueError as exc:           # the core refused the parameters: say why
        print(f'auv-bag rerun-controller: error: invalid controller parameters: {exc}',
              file=sys.stderr)
        return EXIT_USAGE
    finally:
        progress.close()
    if len(result.t_ns) == 0:
        print('auv-bag rerun-controller: error: no recorded command matches a rerun sample '
              '(no cmd_wrench stamped with an odometry stamp)', file=sys.stderr)
        return EXIT_USAGE
    print(format_result(result))
    if args.summary:
        write_json(args.summary, result.summary(str(args.bag)))
    if args.plot:
        from auv_bag.plots import MissingMatplotlib, rerun_figure
        title = 'recorded against rerun commands (body frame)' + (
            ': ' + ', '.join(f'{k}={json.dumps(v)}' for k, v in result.overrides.items())
            if result.overrides else ', recorded parameters')
        try:
            figure = rerun_figure(result.t_ns, result.recorded, result.rerun, args.plot, title)
            print(f'figure: {figure}')
        except MissingMatplotlib as exc:
            print(f'auv-bag rerun-controller: no figure written: {exc}', file=sys.stderr)
    return EXIT_OK


def add_rerun_controller(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser('rerun-controller',
                       help='run the controller offline on recorded odometry and reference',
                       description='Feed the recorded odometry and reference through the '
                                   'controller core with the recorded parameters, changed '
                                   'by --law/--param, and compare its commands with the '
                                   'recorded cmd_wrench (max and RMS difference per axis).')
    p.add_argument('bag', help='bag directory (or a lone .mcap file)')
    p.add_argument('--law', choices=law_names(), help='adaptive law (default: as recorded)')
    p.add_argument('--param', action='append', default=[], metavar='NAME=VALUE',
                   help='controller parameter, value as JSON, e.g. '
                        "k_d='[20.0, 20.0, 50.0, 10.0]' or gamma_preset=recommended "
                        '(repeatable)')
    p.add_argument('--namespace', default=None,
                   help='namespace of the topics if the bag has several (e.g. auv)')
    p.add_argument('--every-sample', action='store_true',
                   help='step on every odometry sample with a reference, also those the '
                        'recorded controller did not answer (default: only those it did)')
    p.add_argument('--summary', type=Path, metavar='FILE.json',
                   help='write the comparison as JSON')
    p.add_argument('--plot', type=Path, metavar='FILE.png',
                   help='figure of recorded against rerun commands (needs matplotlib)')
    p.add_argument('--quiet', action='store_true', help='no progress on stderr')
    p.set_defaults(func=_rerun_controller)
