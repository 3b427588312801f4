"""What the controller reports on /diagnostics (pure): the level, the message and the
key-value pairs of one status, from a snapshot of the node's state.

Level: OK only in ACTIVE without rejections in the last second and without a warning
about the odometry rate; WARN in ACTIVE with either; ERROR in every other state. The
message is ``STATE: reason`` (and the warning).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Mapping, Sequence

OK, WARN, ERROR = 0, 1, 2
AXES = 'XYZN'


@dataclass(frozen=True)
class ControllerStatus:
    state: str
    reason: str
    lifecycle: str
    estop_latched: bool
    law: str
    output_age_s: float | None = None
    saturated: Sequence[bool] = (False,) * 4
    actuator_limited: Sequence[bool] = (False,) * 4
    estimates_in_bounds: bool = True
    adaptation_frozen: bool = False
    publishers: Mapping[str, int] = field(default_factory=dict)
    source_conflicts: int = 0
    qos_incompatible: int = 0
    messages_lost: int = 0
    rejected: Mapping[str, int] = field(default_factory=dict)
    odometry: tuple[float, float] | None = None   # measured (period, delay), s
    rate_warning: str | None = None
    recent_rejections: bool = False
    gains_source: str = 'given'
    k_d: Sequence[float] = ()
    lam: Sequence[float] = ()


def level(status: ControllerStatus) -> int:
    if status.state != 'ACTIVE':
        return ERROR
    return WARN if status.recent_rejections or status.rate_warning else OK


def message(status: ControllerStatus) -> str:
    warning = f'; {status.rate_warning}' if status.rate_warning else ''
    return f'{status.state}: {status.reason}{warning}'


def _axes(flags: Sequence[bool]) -> str:
    return ','.join(a for a, f in zip(AXES, flags) if f)


def _vector(values: Sequence[float]) -> str:
    return '[' + ', '.join(f'{v:.6g}' for v in values) + ']'


def values(status: ControllerStatus) -> dict[str, str]:
    """The status's key-value pairs, each a string (docs/safety.md lists them)."""
    s = status
    odometry = ({'odom_rate_hz': '', 'odom_delay_s': ''} if s.odometry is None else
                {'odom_rate_hz': f'{1.0 / s.odometry[0]:.3g}',
                 'odom_delay_s': f'{s.odometry[1]:.3g}'})
    return {
        'state': s.state, 'reason': s.reason, 'lifecycle': s.lifecycle,
        'estop': 'latched' if s.estop_latched else 'released',
        'law': s.law,
        'output_age_s': '' if s.output_age_s is None else f'{s.output_age_s:.3f}',
        'saturated_axes': _axes(s.saturated),
        'actuator_limited_axes': _axes(s.actuator_limited),
        'estimates_in_bounds': str(s.estimates_in_bounds).lower(),
        'adaptation_frozen': str(s.adaptation_frozen).lower(),
        'odom_publishers': str(s.publishers.get('odometry', 0)),
        'reference_publishers': str(s.publishers.get('reference', 0)),
        'source_conflicts': str(s.source_conflicts),
        'qos_incompatible': str(s.qos_incompatible),
        'messages_lost': str(s.messages_lost),
        **{f'rejected_{k}': str(v) for k, v in s.rejected.items()},
        **odometry,
        'rate_warning': s.rate_warning or '',
        'gains': s.gains_source, 'k_d': _vector(s.k_d), 'lambda': _vector(s.lam),
    }
