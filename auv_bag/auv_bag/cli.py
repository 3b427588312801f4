"""``auv-bag``: look at, fix, analyze, replay and re-evaluate the project's bags.

Each subcommand is one ``_add_<name>(subparsers)`` function that sets ``func``. A user
error (missing, truncated or foreign bag, an invalid parameter) prints one line and exits
2, never a traceback. Long bags show their progress on stderr (``--quiet`` hides it).
The tools that need ROS messages (analyze, play, rerun-controller) import them only when
they run, so ``info`` and ``repair`` stay light.
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any, Callable, Sequence, TextIO

from auv_common.core.outputs import missing_parent
from auv_common.ros.ros_domain import domain_id_warning, resolve_domain_id

from . import plugins
from .reader import BagError, BagReader
from .repair import repair

EXIT_OK = 0
EXIT_USAGE = 2
PROGRESS_MIN_MESSAGES = 20_000      # smaller bags are read in a moment: no progress shown
PROGRESS_MIN_CHUNKS = 2_000


def _info(args: argparse.Namespace) -> int:
    from .info import describe
    progress = Progress('auv-bag info', args.quiet, unit='chunks', min_total=PROGRESS_MIN_CHUNKS)
    with BagReader(args.bag) as bag:
        try:
            lines = describe(bag, progress.update)
        finally:
            progress.close()
    print('\n'.join(lines))
    return EXIT_OK


def _repair(args: argparse.Namespace) -> int:
    print(repair(args.bag).summary())
    return EXIT_OK


def _add_info(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser('info', help='duration, topics and rates, losses, damage, parameters',
                       description='Print what a bag contains, in its own time (sim time '
                                   'for a simulated run). Every chunk is read once: a '
                                   'damaged one is named and its messages are not counted.')
    p.add_argument('bag', help='bag directory (or a lone .mcap file)')
    p.add_argument('--quiet', action='store_true', help='no progress on stderr')
    p.set_defaults(func=_info)


def _add_repair(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser('repair', help='recover a bag whose recorder was killed',
                       description='Rewrite a truncated MCAP file from its complete chunks '
                                   '(the original is kept as <name>.mcap.corrupt) and '
                                   'rebuild metadata.yaml.')
    p.add_argument('bag', help='bag directory')
    p.set_defaults(func=_repair)


class Progress:
    """Progress of a long read on stderr: a live line on a terminal, else every 10 %."""

    def __init__(self, what: str, quiet: bool = False, stream: TextIO | None = None,
                 min_total: int = PROGRESS_MIN_MESSAGES, unit: str = 'messages') -> None:
        self._what, self._quiet, self._min, self._unit = what, quiet, min_total, unit
        self._stream = stream if stream is not None else sys.stderr
        self._tty = bool(getattr(self._stream, 'isatty', lambda: False)())
        self._next = 0.0
        self._last_pct = -1
        self._open = False

    def update(self, done: int, total: int) -> None:
        if self._quiet or total < self._min:
            return
        pct = min(100, 100 * done // max(total, 1))
        if self._tty:
            now = time.monotonic()
            if now < self._next and done < total:
                return
            self._next = now + 0.2
            self._stream.write(f'\r{self._what}: {pct:3d}% ({done}/{total} {self._unit})')
            self._open = done < total
            if not self._open:
                self._stream.write('\n')
        elif pct // 10 > self._last_pct // 10 or (done == total and pct != self._last_pct):
            self._last_pct = pct
            self._stream.write(f'{self._what}: {pct}% ({done}/{total} {self._unit})\n')
        self._stream.flush()

    def close(self) -> None:
        if self._open:
            self._stream.write('\n')
            self._open = False


def write_json(path: Path, doc: dict[str, Any]) -> None:
    path.write_text(json.dumps(doc, indent=2) + '\n')


def check_outputs(args: argparse.Namespace) -> None:
    """BagError before any work if an output (--summary, --plots, --plot) would go in a
    directory that does not exist: it is not created."""
    for flag in ('summary', 'plots', 'plot'):
        problem = missing_parent(getattr(args, flag, None))
        if problem:
            raise BagError(f'--{flag}: {problem}')


def _analyze(args: argparse.Namespace) -> int:
    from auv_common.core.metrics import summarize

    from .analysis import config_of, run_data_from_bag
    from .table import summary_table
    progress = Progress('auv-bag analyze', args.quiet)
    try:
        data = run_data_from_bag(Path(args.bag), progress.update)
    finally:
        progress.close()
    summary = summarize(data.log)
    config = config_of(data.metadata)
    if config:                          # as auv-sim writes it; the bag knows its transport
        summary['config'] = {**config, 'transport': 'dds'}
    summary['run'] = {'bag': str(args.bag)}
    summary['segments'] = data.report.segment_dicts()
    summary['bag'] = data.report.as_dict()
    if args.summary:
        write_json(args.summary, summary)
    if args.json:
        print(json.dumps(summary, indent=2))
    else:
        print(summary_table(summary))
        for line in data.report.lines():
            print(line)
    if args.plots:
        from .plots import MissingMatplotlib, run_figures
        try:
            files = run_figures(data, args.plots)
        except MissingMatplotlib as exc:
            print(f'auv-bag analyze: no figures written: {exc}', file=sys.stderr)
            return EXIT_OK
        print(f'figures: {len(files)} PNG files in {args.plots} '
              f'({", ".join(f.name for f in files)})')
    elif not args.json:
        print('figures: add --plots DIR (needs matplotlib: '
              "pip install 'auv_bag[plots]')")
    return EXIT_OK


def _play(args: argparse.Namespace) -> int:
    from .play import PlayOptions, describe, play
    try:
        domain = resolve_domain_id(args.domain_id)
        options = PlayOptions(rate=args.rate, topics=tuple(args.topics or ()), loop=args.loop,
                              clock=args.clock, wait_for_subscribers=args.wait_for_subscribers,
                              wait_timeout=args.wait_timeout, domain_id=domain)
    except ValueError as exc:
        print(f'auv-bag play: error: {exc}', file=sys.stderr)
        return EXIT_USAGE
    warning = domain_id_warning(domain)
    if warning and not args.quiet:
        print(f'auv-bag play: warning: {warning}', file=sys.stderr)
    progress = Progress('auv-bag play', args.quiet, min_total=0 if args.progress else
                        PROGRESS_MIN_MESSAGES)
    log = (lambda s: None) if args.quiet else (lambda s: print(f'auv-bag play: {s}',
                                                               file=sys.stderr))
    try:
        report = play(args.bag, options, progress.update, log)
    finally:
        progress.close()
    if not args.quiet:
        print(describe(report))
    return EXIT_OK


def _add_analyze(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser('analyze', help='summary of a recorded run, and its figures',
                       description='Compute the run summary of auv-sim --summary from the '
                                   'recorded topics alone, and (with --plots) PNG figures '
                                   "laid out as the paper's Figs. 3-14.")
    p.add_argument('bag', help='bag directory (or a lone .mcap file)')
    p.add_argument('--plots', type=Path, metavar='DIR',
                   help="write the figures here (needs matplotlib: pip install "
                        "'auv_bag[plots]')")
    p.add_argument('--summary', type=Path, metavar='FILE.json', help='write the summary JSON')
    p.add_argument('--json', action='store_true', help='print the summary as JSON')
    p.add_argument('--quiet', action='store_true', help='no progress on stderr')
    p.set_defaults(func=_analyze)


def _add_play(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser('play', help='republish a bag over DDS with its recorded timing',
                       description='Publish the recorded messages over DDS at their recorded '
                                   'spacing (divided by --rate), like ros2 bag play. Uses '
                                   '$ROS_DOMAIN_ID and $ROS_AUTOMATIC_DISCOVERY_RANGE.')
    p.add_argument('bag', help='bag directory (or a lone .mcap file)')
    p.add_argument('--rate', type=float, default=1.0, help='speed factor (default 1.0)')
    p.add_argument('--topics', nargs='+', metavar='TOPIC',
                   help='play only these recorded topics (absolute names, e.g. /auv/odom)')
    p.add_argument('--loop', action='store_true', help='start again at the end, until stopped')
    p.add_argument('--clock', choices=('recorded', 'none', 'log-time'), default='recorded',
                   help='recorded: publish /clock as recorded (default); none: leave it '
                        'out; log-time: publish /clock from the recorded log times (a '
                        'vehicle log without /clock, to nodes with use_sim_time)')
    p.add_argument('--wait-for-subscribers', type=int, default=0, metavar='N',
                   help='before the first message, wait until every played topic has N '
                        'subscribers (default 0: start at once)')
    p.add_argument('--wait-timeout', type=float, default=30.0, metavar='SECONDS',
                   help='give up waiting for subscribers after this long (default 30)')
    p.add_argument('--domain-id', type=int, default=None,
                   help='ROS domain id, 0-232 (default: $ROS_DOMAIN_ID or 0; 102-214 may '
                        'collide with Linux ephemeral ports)')
    p.add_argument('--progress', action='store_true',
                   help='show progress even for a short bag')
    p.add_argument('--quiet', action='store_true', help='print nothing but errors')
    p.set_defaults(func=_play)


SUBCOMMANDS: dict[str, Callable[[argparse._SubParsersAction], None]] = {
    'info': _add_info, 'repair': _add_repair, 'analyze': _add_analyze, 'play': _add_play}


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog='auv-bag',
                                     description='Tools for the AUV project\'s MCAP bags.')
    sub = parser.add_subparsers(dest='command', metavar='COMMAND', required=True)
    for add in SUBCOMMANDS.values():
        add(sub)
    plugins.add_commands(sub, taken=set(SUBCOMMANDS))
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``auv-bag``; returns the exit status (0, or 2 on a user error)."""
    args = build_parser().parse_args(argv)
    try:
        check_outputs(args)
        return int(args.func(args))
    except BagError as exc:
        print(f'auv-bag {args.command}: error: {exc}', file=sys.stderr)
        return EXIT_USAGE
    except (BrokenPipeError, KeyboardInterrupt):    # before OSError: `| head` is no error
        return 1
    except OSError as exc:              # e.g. permission denied while repairing
        print(f'auv-bag {args.command}: error: {exc}', file=sys.stderr)
        return EXIT_USAGE
    except Exception as exc:            # noqa: BLE001 - input no check foresaw: one line
        bag = getattr(args, 'bag', '')
        print(f'auv-bag {args.command}: error: cannot read {bag}: {type(exc).__name__}: '
              f'{exc} (if `auv-bag repair {bag}` does not help, please report it)',
              file=sys.stderr)
        return EXIT_USAGE


if __name__ == '__main__':
    sys.exit(main())
