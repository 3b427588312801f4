"""``auv-bag``: look at and fix the project's bags from the command line.

Each subcommand is one ``_add_<name>(subparsers)`` function that sets ``func``; more
(analyze, play, rerun-controller) are added the same way. A user error (missing,
truncated or foreign bag) prints one line and exits 2, never a traceback.
"""
from __future__ import annotations

import argparse
import datetime as _dt
import sys
from typing import Callable, Sequence

from .reader import BagError, BagReader
from .repair import repair

EXIT_OK = 0
EXIT_USAGE = 2


def _fmt_time(ns: int) -> str:
    stamp = _dt.datetime.fromtimestamp(ns / 1e9, tz=_dt.timezone.utc)
    return f'{stamp.isoformat(timespec="milliseconds")} ({ns} ns)'


def _info(args: argparse.Namespace) -> int:
    with BagReader(args.bag) as bag:
        topics = bag.topics()
        run_meta = bag.metadata()
        duration_s = bag.duration_ns / 1e9
        print(f'Bag:        {bag.bag_dir or bag.mcap_path}')
        print(f'File:       {bag.mcap_path.name} ({bag.mcap_path.stat().st_size} bytes)')
        print(f'Messages:   {bag.message_count}')
        print(f'Duration:   {duration_s:.3f} s')
        if bag.message_count:
            print(f'Start:      {_fmt_time(bag.start_time_ns)}')
            print(f'End:        {_fmt_time(bag.end_time_ns)}')
        print(f'Topics:     {len(topics)}')
        width = max((len(t) for t in topics), default=0)
        tw = max((len(i.type) for i in topics.values()), default=0)
        for name, info in topics.items():
            rate = f'{(info.count - 1) / duration_s:9.1f} Hz' if duration_s > 0 and \
                info.count > 1 else ''
            print(f'  {name:<{width}}  {info.type:<{tw}}  {info.count:>9}  {rate}')
        print(f'Run metadata records: {len(run_meta)}')
        for name, record in run_meta.items():
            print(f'  {name}:')
            kw = max((len(k) for k in record), default=0)
            for key, value in record.items():
                lines = value.splitlines() or ['']
                print(f'    {key:<{kw}} : {lines[0]}')
                for more in lines[1:]:
                    print(f'    {"":<{kw}}   {more}')
    return EXIT_OK


def _repair(args: argparse.Namespace) -> int:
    print(repair(args.bag).summary())
    return EXIT_OK


def _add_info(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser('info', help='topics, types, counts, duration and run metadata',
                       description='Print what a bag contains.')
    p.add_argument('bag', help='bag directory (or a lone .mcap file)')
    p.set_defaults(func=_info)


def _add_repair(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser('repair', help='recover a bag whose recorder was killed',
                       description='Rewrite a truncated MCAP file from its complete chunks '
                                   '(the original is kept as <name>.mcap.corrupt) and '
                                   'rebuild metadata.yaml.')
    p.add_argument('bag', help='bag directory')
    p.set_defaults(func=_repair)


SUBCOMMANDS: list[Callable[[argparse._SubParsersAction], None]] = [_add_info, _add_repair]


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog='auv-bag',
                                     description='Tools for the AUV project\'s MCAP bags.')
    sub = parser.add_subparsers(dest='command', metavar='COMMAND', required=True)
    for add in SUBCOMMANDS:
        add(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``auv-bag``; returns the exit status (0, or 2 on a user error)."""
    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args))
    except BagError as exc:
        print(f'auv-bag {args.command}: error: {exc}', file=sys.stderr)
        return EXIT_USAGE
    except OSError as exc:              # e.g. permission denied while repairing
        print(f'auv-bag {args.command}: error: {exc}', file=sys.stderr)
        return EXIT_USAGE
    except (BrokenPipeError, KeyboardInterrupt):
        return 1


if __name__ == '__main__':
    sys.exit(main())
