"""The ROS domain id a tool uses: the one asked for, else the user's ROS_DOMAIN_ID, else
a fallback; checked in one place for every tool that starts DDS participants.

Fast DDS maps domain d to UDP ports 7400 + 250 d (+ offsets up to 11 + 2 per
participant): 0-232 keep them below 65535. Domains 102-214 put them in Linux's default
ephemeral port range (32768-60999), where another program's outgoing connection can
hold a port discovery needs: a warning, not an error.
"""
from __future__ import annotations

import os
from typing import Mapping

DOMAIN_ID_MAX = 232
EPHEMERAL_DOMAINS = range(102, 215)
# reserved for the benchmarks (bench/common.py): the tests never use them
BENCHMARK_DOMAINS = (*range(100, 110), *range(120, 130))


def domain_id_warning(domain_id: int) -> str | None:
    """Why ``domain_id`` may not work everywhere, or None."""
    if domain_id in EPHEMERAL_DOMAINS:
        return (f'ROS domain id {domain_id} maps to UDP ports in the Linux ephemeral '
                'range (domains 102-214); discovery may collide with other programs\' '
                'connections: 0-101 avoids that')
    return None


def check_domain_id(value: object, source: str) -> int:
    """``value`` as a domain id, or ValueError naming ``source`` and the reason."""
    try:
        domain = int(str(value).strip())
    except ValueError:
        raise ValueError(f'{source} must be an integer 0-{DOMAIN_ID_MAX}, '
                         f'got {value!r}') from None
    if not 0 <= domain <= DOMAIN_ID_MAX:
        raise ValueError(f'{source} must be 0-{DOMAIN_ID_MAX} (Fast DDS maps domain d to '
                         f'UDP port 7400 + 250 d, which must stay below 65536), '
                         f'got {domain}')
    return domain


def resolve_domain_id(requested: int | None, environ: Mapping[str, str] | None = None,
                      fallback: int = 0) -> int:
    """The domain to use: ``requested`` (a --domain-id option) if given, else
    $ROS_DOMAIN_ID if set and not empty, else ``fallback``; ValueError if invalid."""
    env = os.environ if environ is None else environ
    if requested is not None:
        return check_domain_id(requested, '--domain-id')
    text = env.get('ROS_DOMAIN_ID', '').strip()
    if text:
        return check_domain_id(text, 'ROS_DOMAIN_ID')
    return fallback
