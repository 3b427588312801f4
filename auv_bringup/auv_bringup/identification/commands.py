"""The ``auv-bag`` subcommands ``identify`` and ``whatif`` (registered through auv_bag's
entry points by this package's setup.py). A user error (a bag without what they need,
too little data, a bad option or profile) prints one line and exits 2."""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from auv_bag.cli import EXIT_OK, EXIT_USAGE, Progress, write_json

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
                            delay=args.delay, coriolis=args.coriolis)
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
        print(f'profile: {args.profile}' + ('' if result.trusted else
                                            ' (from numbers not trusted yet: see above)'))
    if args.summary:
        write_json(args.summary, report.summary(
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
    else:
        print('next: add --profile FILE.yaml to write a vehicle profile with this model')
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
    from .identify import CORIOLIS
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
    p.add_argument('--coriolis', choices=CORIOLIS, default='auto',
                   help="body: the body model's Coriolis terms; none: axes that do not "
                        'couple (a simulator without them); auto (default): body unless the '
                        'data clearly say none')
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


def _fmt(v: Any, scale: float = 1.0, digits: int = 4) -> str:
    return '-' if v is None else f'{v * scale:.{digits}g}'


def whatif_table(result) -> str:
    """Recorded against predicted tracking, per axis, with units."""
    from auv_common.core.metrics import AXES
    rows = [('RMS error after 50 s', 'rms_error_after_50s', 'mm, mrad', 1e3),
            ('max |error| after 50 s', 'max_abs_error_after_50s', 'mm, mrad', 1e3),
            ('final |error|', 'final_abs_error', 'mm, mrad', 1e3),
            ('settle 0.1 m / 0.01 rad', 'settle_time_s', 's', 1.0),
            ('peak |tau|', 'peak_abs_tau', 'N, N m', 1.0)]
    width = 34
    lines = [f'what-if: law {result.parameters.get("law")}, '
             + ('changed: ' + ', '.join(f'{k}={json.dumps(v)}'
                                        for k, v in result.overrides.items())
                if result.overrides else 'parameters as recorded')
             + f'; {result.end_s - result.start_s:.1f} s from t = {result.start_s:.1f} s, '
             f'odometry {1.0 / result.sensor.period_s:.3g} Hz, delay '
             f'{result.sensor.delay_s * 1e3:.0f} ms ({result.sensor.delay_source}), noise '
             f'{result.noise[0][0] * 1e3:.2g} mm, {result.noise[1][0] * 1e3:.2g} mm/s (x, u)',
             f'{"":<{width}} {"":<10}' + ''.join(f'{a:>10}' for a in AXES)]
    if result.predicted is None:
        lines.append(f'predicted: the closed loop diverges: {result.diverged}')
    for label, key, unit, scale in rows:
        for which, summary in (('recorded', result.recorded), ('predicted', result.predicted)):
            if summary is None:
                continue
            values = summary[key]['0.1'] if key == 'settle_time_s' else summary[key]
            lines.append(f'{label + f" ({unit})":<{width}} {which:<10}' + ''.join(
                f'{_fmt(values[a], scale):>10}' for a in AXES))
    return '\n'.join(lines)


def _whatif(args: argparse.Namespace) -> int:
    from ..profiles import load_profile
    from .whatif import controller_override, what_if
    overrides: dict[str, Any] = {}
    try:
        for text in args.param:
            name, value = controller_override(text)
            overrides[name] = value
        profile = load_profile(args.profile)
    except ValueError as exc:
        return _error('whatif', str(exc))
    if args.law is not None:
        overrides['law'] = args.law
    progress = Progress('auv-bag whatif', args.quiet)
    try:
        result = what_if(Path(args.bag), profile, overrides, namespace=args.namespace,
                         progress=progress.update)
    except ValueError as exc:
        return _error('whatif', str(exc))
    finally:
        progress.close()
    print(whatif_table(result))
    if args.summary:
        write_json(args.summary, result.summary(str(args.bag), str(args.profile)))
        print(f'summary: {args.summary}')
    if args.plots:
        from auv_bag.plots import MissingMatplotlib

        from .figures import whatif_figure
        try:
            print(f'figures: {whatif_figure(result, args.plots, f"auv-bag whatif {args.bag}")}')
        except MissingMatplotlib as exc:
            print(f'auv-bag whatif: no figures written: {exc}', file=sys.stderr)
    return EXIT_OK


def add_whatif(sub: argparse._SubParsersAction) -> None:
    from auv_adaptive_control.laws import law_names
    p = sub.add_parser(
        'whatif', help='predict the tracking of the recorded or a changed controller on a '
                       'vehicle profile\'s model',
        description='Simulate, in closed loop on the profile\'s model (and its thrusters), '
                    'the controller as recorded in the bag (its law and parameters) or as '
                    'changed by --law and --param, following the recorded reference from '
                    'the recorded initial state with the recorded odometry rate and delay; '
                    'print its tracking beside the recorded one.')
    p.add_argument('bag', help='bag directory (or a lone .mcap file)')
    p.add_argument('--profile', required=True, metavar='FILE.yaml',
                   help='the vehicle profile whose model is simulated (a file, e.g. from '
                        'auv-bag identify --profile, or an installed name)')
    p.add_argument('--law', choices=law_names(), help='adaptive law (default: as recorded)')
    p.add_argument('--param', action='append', default=[], metavar='controller.NAME=VALUE',
                   help='controller parameter, value as JSON, e.g. '
                        "controller.k_d='[5.0, 5.0, 5.0, 2.0]' (repeatable)")
    p.add_argument('--summary', type=Path, metavar='FILE.json',
                   help='write the recorded and the predicted summaries as JSON')
    p.add_argument('--plots', type=Path, metavar='DIR',
                   help="write tracking_errors.png here (needs matplotlib: pip install "
                        "'auv_bag[plots]')")
    p.add_argument('--namespace', default=None,
                   help='namespace of the topics if the bag has several (e.g. auv)')
    p.add_argument('--quiet', action='store_true', help='no progress on stderr')
    p.set_defaults(func=_whatif)
