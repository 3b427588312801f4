"""A dive read from a bag: the odometry (any frame convention the controller accepts,
as bulk.py decodes it), the wrench the vehicle received (the commands, or the
allocator's achievable wrench where it was recorded) and the spans of time the
controller was ACTIVE (its supervisor states on /diagnostics, auv_bag.states). What
could not be used is counted; a bag without what identification needs is a BagError
with a one-line reason."""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Mapping

import numpy as np

from auv_bag import bulk
from auv_bag.reader import BagError, BagReader, TopicInfo
from auv_bag.states import ACTIVE, DIAGNOSTICS_TYPE, Segment, recorded_segments
from auv_common.core.frames import ARRAY_MATH, rotate_to_body
from auv_common.ros import topics

from .estimation import Dive

WRENCH_SOURCES = ('auto', 'commanded', 'achievable')
# the metadata record in which a recorder names the topic of each role (odometry,
# command, ...): a driver's remapped topics are found by it
ROLES_RECORD = 'auv_topic_roles'
WRENCH_TYPE = topics.TYPES[topics.CMD_WRENCH]
ODOMETRY_TYPE = topics.TYPES[topics.ODOM]


@dataclass
class RecordedDive:
    """A dive and where it came from: times are seconds after ``origin_ns`` (the first
    odometry stamp); ``segments`` the supervisor's (empty when none were recorded)."""

    dive: Dive
    origin_ns: int
    topics: dict[str, str]
    wrench: str                                  # 'commanded' or 'achievable'
    segments: list[Segment]
    skipped: dict[str, int] = field(default_factory=dict)
    metadata: dict[str, dict[str, str]] = field(default_factory=dict)

    @property
    def states_recorded(self) -> bool:
        return bool(self.segments)

    def segment_rows(self) -> list[dict[str, object]]:
        """The supervisor segments as the summary lists them (s after the origin)."""
        return [s.as_dict(self.origin_ns) for s in self.segments]


def _candidates(info: Mapping[str, TopicInfo], leaf: str, type_name: str,
                namespace: str | None) -> list[str]:
    if namespace is not None:
        wanted = topics.resolve(leaf, namespace)
        return [t for t, i in info.items() if t == wanted and i.type == type_name]
    return [t for t, i in info.items() if (t == leaf or t.endswith('/' + leaf))
            and i.type == type_name]


def find_topic(info: Mapping[str, TopicInfo], leaf: str, type_name: str,
               namespace: str | None, exclude: tuple[str, ...] | None = ()) -> str | None:
    """The recorded topic of ``leaf`` (its name, under ``namespace`` if given), or else
    the one topic of its type but the ``exclude`` leaves (a remapped driver topic; None:
    no such fallback); BagError when several are candidates."""
    found = _candidates(info, leaf, type_name, namespace)
    if not found and namespace is None and exclude is not None:
        found = [t for t, i in info.items() if i.type == type_name and t not in exclude
                 and not any(t.endswith('/' + e) for e in exclude)]
    if len(found) > 1:
        raise BagError(f'several {leaf} topics ({", ".join(found)}): choose one with '
                       '--namespace')
    return found[0] if found else None


def _distinct(stamps: np.ndarray, values: np.ndarray) -> tuple[np.ndarray, np.ndarray, int]:
    """Rows with finite values, the first per stamp, in stamp order; and how many left."""
    finite = np.all(np.isfinite(values), axis=1)
    stamps, values = stamps[finite], values[finite]
    kept, first = np.unique(stamps, return_index=True)
    return kept, values[first], int(len(finite) - len(kept))


def read_dive(bag: Path, namespace: str | None = None, wrench: str = 'auto',
              progress: Callable[[int, int], None] | None = None) -> RecordedDive:
    """The dive recorded in ``bag`` (BagError when it lacks odometry or commands)."""
    if wrench not in WRENCH_SOURCES:
        raise ValueError(f'wrench must be one of {", ".join(WRENCH_SOURCES)}, got {wrench!r}')
    with BagReader(bag) as reader:
        info = reader.topics()
        metadata = reader.metadata()
        roles = metadata.get(ROLES_RECORD, {}) if namespace is None else {}

        def role(name: str, type_name: str) -> str | None:
            topic = roles.get(name)
            return topic if topic in info and info[topic].type == type_name else None
        odom = role('odometry', ODOMETRY_TYPE) or find_topic(info, topics.ODOM, ODOMETRY_TYPE,
                                                             namespace)
        cmd = role('command', WRENCH_TYPE) or find_topic(
            info, topics.CMD_WRENCH, WRENCH_TYPE, namespace,
            exclude=(topics.CMD_WRENCH_ACHIEVABLE,))
        achievable = find_topic(info, topics.CMD_WRENCH_ACHIEVABLE, WRENCH_TYPE, namespace,
                                exclude=None)
        have = ', '.join(f'{t} ({i.type})' for t, i in info.items()) or 'no topics'
        if odom is None:
            raise BagError(f'{bag}: no odometry (nav_msgs/msg/Odometry) topic to identify '
                           f'from (it has {have})')
        source = {'auto': 'achievable' if achievable and info[achievable].count else
                  'commanded', 'commanded': 'commanded', 'achievable': 'achievable'}[wrench]
        wrench_topic = achievable if source == 'achievable' else cmd
        if wrench_topic is None:
            what = ('achievable wrench (cmd_wrench/achievable)' if source == 'achievable'
                    else 'command (geometry_msgs/msg/WrenchStamped)')
            raise BagError(f'{bag}: no {what} topic to identify from (it has {have})')
        diagnostics = [t for t, i in info.items() if t == topics.DIAGNOSTICS
                       and i.type == DIAGNOSTICS_TYPE]
        messages = reader.messages_by_topic([odom, wrench_topic, *diagnostics], progress)
    states = bulk.odometry_states(messages[odom].data)
    forces = bulk.wrench_commands(messages[wrench_topic].data)
    t_odom, rows, odom_dropped = _distinct(states.stamp_ns, states.values)
    t_cmd, tau, cmd_dropped = _distinct(forces.stamp_ns, forces.values)
    if len(t_odom) < 2:
        raise BagError(f'{bag}: {len(t_odom)} usable odometry messages on {odom} '
                       f'({len(states.malformed)} malformed): nothing to identify from')
    if len(t_cmd) < 2:
        raise BagError(f'{bag}: {len(t_cmd)} usable wrench messages on {wrench_topic} '
                       f'({len(forces.malformed)} malformed): nothing to identify from')
    segments = recorded_segments(messages[diagnostics[0]]) if diagnostics else []
    origin = int(t_odom[0])
    if segments:
        spans = tuple(((s.start_ns - origin) / 1e9, (s.end_ns - origin) / 1e9)
                      for s in segments if s.state == ACTIVE)
        if not spans:
            raise BagError(f'{bag}: the controller was never ACTIVE (supervisor states on '
                           f'{topics.DIAGNOSTICS}: '
                           f'{", ".join(sorted({s.state for s in segments}))})')
    else:                   # no supervisor states recorded: the whole commanded time
        spans = (((t_cmd[0] - origin) / 1e9, (t_cmd[-1] - origin) / 1e9),)
    eta, eta_dot = rows[:, :4], rows[:, 4:]
    nu = np.stack(rotate_to_body(eta[:, 3], eta_dot.T, ARRAY_MATH), axis=1)
    dive = Dive(t=(t_odom - origin) / 1e9, eta=eta, nu=nu, t_cmd=(t_cmd - origin) / 1e9,
                tau=tau, spans=spans)
    skipped = {'malformed_odometry': len(states.malformed),
               'malformed_wrench': len(forces.malformed),
               'repeated_or_non_finite_odometry': odom_dropped,
               'repeated_or_non_finite_wrench': cmd_dropped}
    return RecordedDive(dive=dive, origin_ns=origin,
                        topics={'odometry': odom, 'wrench': wrench_topic,
                                **({'diagnostics': diagnostics[0]} if diagnostics else {})},
                        wrench=source, segments=segments, skipped=skipped,
                        metadata={k: dict(v) for k, v in metadata.items()})
