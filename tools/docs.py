"""Writes the parts of docs/ that the code defines, between their markers: the QoS of
every topic (docs/architecture.md, from auv_common/ros/qos.py) and the flags of auv-sim
(docs/simulation.md, from its parser). ``make docs``; ``--check``: exit status 1 and the
pages named when one differs from what this writes."""
from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Callable, Sequence

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from auv_bringup.arguments import shown_default
from auv_bringup.cli import build_parser
from auv_common.ros import qos, topics

REPO = Path(__file__).resolve().parents[1]

_RELIABILITY = {ReliabilityPolicy.RELIABLE: 'reliable',
                ReliabilityPolicy.BEST_EFFORT: 'best effort'}
_DURABILITY = {DurabilityPolicy.VOLATILE: 'volatile',
               DurabilityPolicy.TRANSIENT_LOCAL: 'transient local'}
# what controller_node passes for /diagnostics: a depth, with rclpy's default policies
DIAGNOSTICS_QOS = QoSProfile(depth=10)
FLOAT_ARRAY, WRENCH = 'std_msgs/msg/Float64MultiArray', 'geometry_msgs/msg/WrenchStamped'


def describe(profile: QoSProfile) -> str:
    """'reliable, keep last 2000, transient local'."""
    history = ('keep all' if profile.history == HistoryPolicy.KEEP_ALL
               else f'keep last {profile.depth}')
    return (f'{_RELIABILITY.get(profile.reliability, profile.reliability.name.lower())}, '
            f'{history}, '
            f'{_DURABILITY.get(profile.durability, profile.durability.name.lower())}')


def _cell(text: str) -> str:
    return text.replace('|', '\\|')


def _prose(text: str) -> str:
    """Help text as a Markdown cell's text: '<' would open an HTML tag."""
    return ' '.join(text.split()).replace('<', '&lt;')


def _table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> list[str]:
    return ['| ' + ' | '.join(header) + ' |', '|' + '---|' * len(header),
            *('| ' + ' | '.join(_cell(c) for c in row) + ' |' for row in rows)]


def qos_tables() -> str:
    """The topics with the QoS their publishers offer, and the QoS the project's
    subscriptions request."""
    loop = qos.TOPIC_QOS
    published = [
        (topics.ODOM, topics.TYPES[topics.ODOM], 'plant (a driver on a vehicle)',
         loop[topics.ODOM], 'controller, recorder'),
        (topics.REFERENCE, topics.TYPES[topics.REFERENCE], 'trajectory', loop[topics.REFERENCE],
         'controller, recorder'),
        (topics.REFERENCE_POSE, topics.TYPES[topics.REFERENCE_POSE], 'trajectory',
         loop[topics.REFERENCE_POSE], 'recorder, viewers'),
        (topics.REFERENCE_PATH, topics.VIEW_TYPES[topics.REFERENCE_PATH], 'trajectory',
         qos.LATCHED, 'viewers'),
        (topics.CMD_WRENCH, topics.TYPES[topics.CMD_WRENCH], 'controller',
         loop[topics.CMD_WRENCH], 'plant (a driver on a vehicle), allocator, recorder'),
        (topics.ALPHA_HAT, topics.TYPES[topics.ALPHA_HAT], 'controller', loop[topics.ALPHA_HAT],
         'recorder'),
        (topics.THRUSTER_SETPOINTS, FLOAT_ARRAY, 'allocator (the plant in lockstep)',
         qos.COMMAND, 'plant in real time, a thruster driver, recorder'),
        (topics.THRUSTER_NORMALIZED, FLOAT_ARRAY, 'allocator (the plant in lockstep)',
         qos.COMMAND, 'a thruster driver, recorder'),
        (topics.CMD_WRENCH_ACHIEVABLE, WRENCH, 'allocator (the plant in lockstep)',
         qos.COMMAND, 'controller, recorder'),
        (topics.CLOCK, topics.TYPES[topics.CLOCK], 'plant', loop[topics.CLOCK],
         'every sim-time node, recorder'),
        (topics.ODOM_TRAIL, topics.VIEW_TYPES[topics.ODOM_TRAIL], 'plant (trail_length > 0)',
         qos.STATE, 'viewers'),
        (topics.DIAGNOSTICS, 'diagnostic_msgs/msg/DiagnosticArray', 'controller',
         DIAGNOSTICS_QOS, 'monitors, recorder'),
        (topics.RECORDER_PROGRESS, 'std_msgs/msg/UInt64', 'recorder', qos.PROGRESS,
         'plant in lockstep (recorder_lag_limit > 0)'),
    ]
    rows = [(f'`{name}`', f'`{kind}`', who, describe(profile), readers)
            for name, kind, who, profile, readers in published]
    rows.append((f'`{topics.ESTOP}`', '`std_msgs/msg/Bool`', 'an operator',
                 'any: the controller matches every publisher (below)', 'controller, recorder'))
    subscriptions = [
        ('controller: `odom`', 'INPUT_NEWEST', qos.INPUT_NEWEST),
        ('controller: `reference`, `cmd_wrench/achievable`', 'INPUT', qos.INPUT),
        ('controller: `estop`, any publisher', 'ESTOP_ANY', qos.ESTOP_ANY),
        ('controller: `estop`, a latched publisher', 'ESTOP_LATCHED', qos.ESTOP_LATCHED),
        ('plant, allocator: `cmd_wrench`; plant in real time: `thrusters/setpoints`',
         "subscription(COMMAND, 'reliable')", qos.subscription(qos.COMMAND, 'reliable')),
        ('plant with `loop_reliability` best_effort: the same',
         "subscription(COMMAND, 'best_effort')", qos.subscription(qos.COMMAND, 'best_effort')),
        ('trajectory: `/clock`', "subscription(CLOCK, 'reliable')",
         qos.subscription(qos.CLOCK, 'reliable')),
    ]
    return '\n'.join([
        *_table(('topic', 'type', 'publisher', 'QoS offered', 'subscribers'), rows), '',
        'What the project\'s subscriptions request (profiles of `auv_common/ros/qos.py`); the '
        'recorder requests, topic by topic, what every publisher it sees offers '
        '(`auv_bag/recorder_core.py`):', '',
        *_table(('subscription', 'profile', 'QoS requested'),
                [(who, f'`{name}`', describe(profile)) for who, name, profile in subscriptions])])


def _flag(action: argparse.Action) -> str:
    name = max(action.option_strings, key=len)
    if action.nargs == 0:
        return f'`{name}`'
    value = '|'.join(action.choices) if action.choices else action.metavar or action.dest.upper()
    return f'`{name} {value}`'


def flags_tables(parser: argparse.ArgumentParser) -> str:
    """One table per group of the parser's flags: the flag and its values, its
    default, its help."""
    lines: list[str] = []
    for group in parser._action_groups:     # argparse keeps its groups only there
        actions = [a for a in group._group_actions if not isinstance(a, argparse._HelpAction)]
        if not actions:
            continue
        if lines:
            lines.append('')
        lines += [f'**{group.title}**', '',
                  *_table(('flag', 'default', 'what it does'),
                          [(_flag(a), f'`{shown_default(a)}`' if shown_default(a) else '',
                            _prose(a.help or '')) for a in actions])]
    return '\n'.join(lines)


# (page, marker) -> the text between ``<!-- marker:begin -->`` and ``<!-- marker:end -->``
BLOCKS: dict[tuple[str, str], Callable[[], str]] = {
    ('docs/architecture.md', 'qos-table'): qos_tables,
    ('docs/simulation.md', 'auv-sim-flags'): lambda: flags_tables(build_parser()),
}


def between_markers(page: str, marker: str, text: str) -> str:
    """``page`` with ``text`` between its ``marker`` block's lines (ValueError without
    them)."""
    begin, end = f'<!-- {marker}:begin -->', f'<!-- {marker}:end -->'
    head, found, rest = page.partition(begin)
    if not found or end not in rest:
        raise ValueError(f'no {begin} ... {end} block')
    return f'{head}{begin}\n{text}\n{end}{rest.split(end, 1)[1]}'


def generated(root: Path = REPO) -> dict[Path, tuple[str, str]]:
    """Each page with generated blocks: (its text now, its text as this writes it)."""
    out: dict[Path, tuple[str, str]] = {}
    for (page, marker), make in BLOCKS.items():
        path = root / page
        now, new = out.get(path, (path.read_text(), path.read_text()))
        out[path] = (now, between_markers(new, marker, make()))
    return out


def main(argv: Sequence[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument('--check', action='store_true',
                   help='write nothing; exit status 1 if a page differs')
    args = p.parse_args(argv)
    pages = generated()
    stale = [path for path, (now, new) in pages.items() if now != new]
    if args.check:
        if stale:
            print('docs: generated parts differ from the code in '
                  + ', '.join(str(p.relative_to(REPO)) for p in stale) + ': run make docs',
                  file=sys.stderr)
        return 1 if stale else 0
    for path in stale:
        path.write_text(pages[path][1])
    print('docs: ' + (', '.join(str(p.relative_to(REPO)) for p in stale) + ' written'
                      if stale else 'up to date'))
    return 0


if __name__ == '__main__':
    sys.exit(main())
