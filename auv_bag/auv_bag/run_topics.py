"""Which recorded topics are a run's odometry, reference, command and estimate, and the
report of what the analysis of a bag used, left out and could not know.

The topics come from the roles the recorder wrote (roles.py: whatever their names,
remapped or not); a bag without roles falls back to the project's default names in
one namespace (the one with most of the run's topics, then most messages).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Mapping

from auv_common.ros import topics

from .reader import DamagedChunk, TopicInfo
from .roles import ROLE_OF_DEFAULT, ROLES, recorded_roles
from .states import Segment

RUN_TOPICS = (topics.ODOM, topics.REFERENCE, topics.CMD_WRENCH, topics.ALPHA_HAT)


@dataclass
class BagReport:
    """What the analysis of a bag used, left out and could not know."""

    topics: dict[str, str] = field(default_factory=dict)        # leaf -> topic used
    roles_recorded: bool = False     # topics from the bag's roles, not guessed by name
    decoded: dict[str, int] = field(default_factory=dict)       # topic used -> messages
    malformed: dict[str, int] = field(default_factory=dict)     # topic -> undecodable
    foreign_type: dict[str, str] = field(default_factory=dict)  # topic -> its other type
    other_topics: dict[str, int] = field(default_factory=dict)  # not used -> messages
    unmatched: dict[str, int] = field(default_factory=dict)
    unknown: list[str] = field(default_factory=list)
    time_origin_ns: int = 0          # subtracted from the stamps (wall-clock stamps)
    segments: list[Segment] = field(default_factory=list)       # the supervisor's states
    not_active: int = 0              # samples left out: not in ACTIVE time
    damaged: list[DamagedChunk] = field(default_factory=list)   # chunks skipped

    def segment_dicts(self) -> list[dict[str, Any]]:
        """The segments with times in s from the time origin (sim time: from 0)."""
        return [s.as_dict(self.time_origin_ns) for s in self.segments]

    def as_dict(self) -> dict[str, Any]:
        return {'topics': dict(self.topics), 'roles_recorded': self.roles_recorded,
                'decoded': dict(self.decoded),
                'skipped': {'malformed': dict(self.malformed),
                            'foreign_type': dict(self.foreign_type),
                            'other_topics': dict(self.other_topics),
                            'not_active': self.not_active,
                            'damaged_chunks': [
                                {'offset': d.offset, 'reason': d.reason, 'lost': d.lost,
                                 'start_s': (d.start_ns - self.time_origin_ns) / 1e9,
                                 'end_s': (d.end_ns - self.time_origin_ns) / 1e9}
                                for d in self.damaged]},
                'unmatched': dict(self.unmatched), 'unknown': list(self.unknown),
                'states_recorded': bool(self.segments),
                'time_origin_ns': self.time_origin_ns}

    def lines(self) -> list[str]:
        """What a user should know about the bag beside the numbers (empty: nothing)."""
        out = []
        if self.damaged:
            out.append(f'skipped {len(self.damaged)} damaged chunks (run `auv-bag repair`):')
            out += [f'  {d.describe(self.time_origin_ns)}' for d in self.damaged]
        if self.not_active:
            out.append(f'left out {self.not_active} samples outside ACTIVE time')
        if not self.segments and self.topics:
            out.append('no controller status on /diagnostics: every sample is counted as '
                       'ACTIVE time')
        if self.malformed:
            out.append('skipped malformed messages: ' + ', '.join(
                f'{n} on {t}' for t, n in self.malformed.items()))
        if self.foreign_type:
            out.append('skipped topics of another type: ' + ', '.join(
                f'{t} ({ty})' for t, ty in self.foreign_type.items()))
        unmatched = {k: v for k, v in self.unmatched.items() if v}
        if unmatched:
            out.append('left out: ' + ', '.join(f'{v} {k.replace("_", " ")}'
                                                 for k, v in unmatched.items()))
        if self.time_origin_ns:
            out.append(f'times from the first sample (wall-clock stamps, '
                       f'{self.time_origin_ns} ns)')
        if not self.roles_recorded and self.topics:
            out.append('topics taken by their default names (the bag names no roles): '
                       + ', '.join(self.topics.values()))
        out += [f'unknown: {u}' for u in self.unknown]
        return out


def select_run_topics(info: Mapping[str, TopicInfo], report: BagReport,
                      metadata: Mapping[str, Mapping[str, str]] | None = None
                      ) -> dict[str, str]:
    """Leaf (the project's name of the part: odom, reference, cmd_wrench, alpha_hat) ->
    recorded topic of the run; every other topic is listed as an other topic."""
    roles = recorded_roles(metadata or {})
    chosen = _by_roles(info, roles, report) if roles else _by_names(info, report)
    report.topics = dict(chosen)
    used = set(chosen.values())
    report.other_topics.update({t: i.count for t, i in info.items()
                                if t not in used and t not in report.foreign_type})
    return chosen


def _by_roles(info: Mapping[str, TopicInfo], roles: Mapping[str, str], report: BagReport
              ) -> dict[str, str]:
    report.roles_recorded = True
    chosen = {}
    for role, topic in roles.items():
        ti = info.get(topic)
        if ti is None:
            continue
        if ti.type != ROLES[role].type_name:
            report.foreign_type[topic] = ti.type
            continue
        chosen[ROLES[role].default] = topic
    return chosen


def _by_names(info: Mapping[str, TopicInfo], report: BagReport) -> dict[str, str]:
    """A run topic's name with another type is foreign; with several namespaces, the one
    with most of the run's topics (then most messages) is used."""
    by_ns: dict[str, dict[str, str]] = {}
    for name, ti in info.items():
        leaf = topics.leaf(name)
        if leaf not in ROLE_OF_DEFAULT:
            continue
        if ti.type != topics.TYPES[leaf]:
            report.foreign_type[name] = ti.type
        else:
            by_ns.setdefault(name[:len(name) - len(leaf)], {})[leaf] = name
    if not by_ns:
        return {}
    best = max(by_ns, key=lambda ns: (len(by_ns[ns]), sum(info[t].count
                                                          for t in by_ns[ns].values())))
    return by_ns[best]


__all__ = ['RUN_TOPICS', 'BagReport', 'select_run_topics']
