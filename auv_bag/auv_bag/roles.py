"""Which recorded topic plays which part in the loop, whatever its name.

A driver's odometry may be ``/mavros/local_position/odom`` and the command go to
``/bluerov/wrench``: the recorder asks the graph which topics the controller node
subscribes to and publishes, and writes the roles it finds as the ``auv_topic_roles``
metadata record (role -> topic, plus the controller's name). The bag tools read that
record; a bag without it (written before the roles were recorded, or without a
controller in the graph) falls back to the project's default topic names.

Pure: no rclpy.
"""
from __future__ import annotations

from typing import Iterable, Mapping, NamedTuple

from auv_common.ros import topics

ROLES_RECORD = 'auv_topic_roles'
CONTROLLER_KEY = 'controller'


class Role(NamedTuple):
    """A part of the loop: which way the controller uses it, its type, its default name."""

    direction: str          # 'subscribes' or 'publishes', seen from the controller
    type_name: str
    default: str            # the project's topic name, relative (auv_common.ros.topics)


ROLES: dict[str, Role] = {
    'odometry': Role('subscribes', topics.TYPES[topics.ODOM], topics.ODOM),
    'reference': Role('subscribes', topics.TYPES[topics.REFERENCE], topics.REFERENCE),
    'command': Role('publishes', topics.TYPES[topics.CMD_WRENCH], topics.CMD_WRENCH),
    'estimate': Role('publishes', topics.TYPES[topics.ALPHA_HAT], topics.ALPHA_HAT),
}
ROLE_OF_DEFAULT = {role.default: name for name, role in ROLES.items()}

Endpoints = Iterable[tuple[str, Iterable[str]]]     # (topic, its types), as rclpy lists them


def roles_of(subscribed: Endpoints, published: Endpoints
             ) -> tuple[dict[str, str], list[str]]:
    """Role -> topic from the controller's subscriptions and publications, and a note per
    role that several topics could play (the one with the default name is taken, else
    the first by name)."""
    seen = {'subscribes': [(t, list(ty)) for t, ty in subscribed],
            'publishes': [(t, list(ty)) for t, ty in published]}
    found: dict[str, str] = {}
    notes: list[str] = []
    for name, role in ROLES.items():
        candidates = sorted(t for t, types in seen[role.direction] if role.type_name in types)
        if not candidates:
            continue
        named = [t for t in candidates if t.rstrip('/').endswith('/' + role.default)]
        found[name] = (named or candidates)[0]
        if len(candidates) > 1:
            notes.append(f'{name}: {len(candidates)} topics of {role.type_name} '
                         f'({", ".join(candidates)}); recorded {found[name]} as the {name}')
    return found, notes


def recorded_roles(metadata: Mapping[str, Mapping[str, str]]) -> dict[str, str]:
    """Role -> topic as the recorder wrote it (empty: no roles in the bag)."""
    record = metadata.get(ROLES_RECORD, {})
    return {name: topic for name, topic in record.items() if name in ROLES and topic}


__all__ = ['CONTROLLER_KEY', 'ROLES', 'ROLES_RECORD', 'ROLE_OF_DEFAULT', 'Role',
           'recorded_roles', 'roles_of']
