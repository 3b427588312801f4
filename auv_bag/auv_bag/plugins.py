"""What other installed packages add to the bag tools, found through their entry points so
that this package imports none of them (as ros2cli finds its verbs):

- group ``auv_bag.commands``: ``name = module:add_parser``, a function that adds the
  subcommand ``name`` to ``auv-bag``'s subparsers (``add_parser(subparsers)``) and sets
  its ``func``;
- group ``auv_bag.controllers``: ``name = module:describe``, a function that takes the
  recorded parameters of a controller node (a dict) and returns its
  :class:`ControllerDescription`, or raises ValueError when they are unusable.

Without them the tools still read, analyze, play and repair a bag: the analysis then
reports forces in the body frame the commands were published in.
"""
from __future__ import annotations

import argparse
from importlib.metadata import EntryPoint, entry_points
from typing import Any, Callable, Mapping, NamedTuple

COMMANDS_GROUP = 'auv_bag.commands'
CONTROLLERS_GROUP = 'auv_bag.controllers'


class ControllerDescription(NamedTuple):
    """What the analysis needs to know of a recorded controller."""

    names: tuple[str, ...]      # the estimated parameters, in alpha_hat's order
    law_frame: str              # 'world' or 'body': the frame of the law's own force


def _entry_points(group: str) -> list[EntryPoint]:
    return sorted(entry_points(group=group), key=lambda e: e.name)


def add_commands(subparsers: argparse._SubParsersAction, taken: set[str]) -> None:
    """Add every installed plugin subcommand whose name is not ``taken``."""
    for entry in _entry_points(COMMANDS_GROUP):
        if entry.name not in taken:
            entry.load()(subparsers)


def controller_describer() -> Callable[[Mapping[str, Any]], ControllerDescription] | None:
    """The first installed controller description, or None."""
    found = _entry_points(CONTROLLERS_GROUP)
    return found[0].load() if found else None
