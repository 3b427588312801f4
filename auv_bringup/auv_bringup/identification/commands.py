"""The ``auv-bag`` subcommands ``identify`` and ``whatif`` (registered through auv_bag's
entry points by this package's setup.py). A user error (a bag without what they need,
too little data, a bad option or profile) prints one line and exits 2."""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from auv_bag.cli import EXIT_OK, EXIT_USAGE, Progress

from ..profiles import write_profile


def _error(command: str, message: str) -> int:
    print(f'auv-bag {command}: error: {message}', file=sys.stderr)
    return EXIT_USAGE


def _identify(args: argparse.Namespace) -> int:
    from . import report
    from .bag_data import read_dive
    from .identify import Settings, identify
    try:
        settings = Settings(half_width=args.smoothing, bias=args.bias, holdout=args.holdout,
                            delay=args.delay)
    except ValueError as exc:
        return _error('identify', str(exc))
    progress = Progress('auv-bag identify', args.quiet)
    try:
        record = read_dive(Path(args.bag), args.namespace, args.wrench, progress.update)
    finally:
        progress.close()
    try:
        result = identify(record.dive, settings)
        profile = None
        if args.profile is not None:
            name = args.profile.stem
            base = report.base_profile(record, args.base, name)
            profile, notes = report.identified_profile(result, base, name, str(args.bag))
            header = report.profile_header(notes, args.base or
                                           'the recorded controller settings')
    except ValueError as exc:
        return _error('identify', str(exc))
    print(report.table(result, record))
    if profile is not None:
        write_profile(profile, args.profile, header)
        print(f'profile: {args.profile}')
    if args.summary:
        report.write_summary(args.summary, report.summary(
            result, record, str(args.bag), str(args.profile) if args.profile else None))
        print(f'summary: {args.summary}')
    if args.plots:
        from auv_bag.plots import MissingMatplotlib

        from .figures import identification_figures
        try:
            files = identification_figures(result, args.plots, f'auv-bag identify {args.bag}')
            print(f'figures: {", ".join(str(f) for f in files)}')
        except MissingMatplotlib as exc:
            print(f'auv-bag identify: no figures written: {exc}', file=sys.stderr)
    if args.profile is not None:
        print(f'next: auv-bag whatif {args.bag} --profile {args.profile}')
    return EXIT_OK


def _seconds_or_auto(text: str) -> float | None:
    if text == 'auto':
        return None
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f'expected seconds or auto, got {text!r}') from None


def add_identify(sub: argparse._SubParsersAction) -> None:
    from .bag_data import WRENCH_SOURCES
    p = sub.add_parser(
        'identify', help='identify the vehicle\'s body-frame model from a recorded dive',
        description='Estimate the body-frame 4-DOF model (masses with added mass, linear '
                    'and quadratic damping per axis, with the Coriolis terms; a bias per '
                    'axis with --bias) from the recorded odometry and the wrench the '
                    'vehicle received, over ACTIVE time only; say per parameter whether the '
                    'data determine it, and check the model on held-out data. Best from a '
                    'dive of the excite scenario (docs/identification.md).')
    p.add_argument('bag', help='bag directory (or a lone .mcap file)')
    p.add_argument('--model', choices=('body',), default='body',
                   help='the model to identify (body: the body-frame 4-DOF model)')
    p.add_argument('--summary', type=Path, metavar='FILE.json',
                   help='write parameters, standard errors, fit and excitation as JSON')
    p.add_argument('--profile', type=Path, metavar='FILE.yaml',
                   help='write a vehicle profile (vehicle:=FILE) with the identified model')
    p.add_argument('--base', metavar='PROFILE',
                   help='the profile whose other entries (thrusters, saturation, law, '
                        'limits) --profile keeps: an installed name or a file (default: '
                        'the recorded controller settings)')
    p.add_argument('--plots', type=Path, metavar='DIR',
                   help="write velocities.png and residuals.png here (needs matplotlib: "
                        "pip install 'auv_bag[plots]')")
    p.add_argument('--bias', action='store_true',
                   help='also estimate a constant force per axis (buoyancy, trim)')
    p.add_argument('--holdout', type=float, default=0.25, metavar='FRACTION',
                   help='share of the ACTIVE time, at its end, held out for validation '
                        '(default 0.25)')
    p.add_argument('--smoothing', type=float, default=1.0, metavar='SECONDS',
                   help='half-width of the zero-phase smoothing kernel (default 1.0 s)')
    p.add_argument('--delay', type=_seconds_or_auto, default=None, metavar='SECONDS|auto',
                   help='how long after its stamp a command acts (default auto: estimated '
                        'within 0-0.5 s)')
    p.add_argument('--wrench', choices=WRENCH_SOURCES, default='auto',
                   help='the wrench the vehicle received: commanded (cmd_wrench), '
                        'achievable (cmd_wrench/achievable, what the thrusters give), auto '
                        '(achievable where recorded; default)')
    p.add_argument('--namespace', default=None,
                   help='namespace of the topics if the bag has several (e.g. auv)')
    p.add_argument('--quiet', action='store_true', help='no progress on stderr')
    p.set_defaults(func=_identify)
