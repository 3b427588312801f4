"""auv-sim's argument types and refusals: numbers within their range, lists of finite
numbers, output paths that can be written; every refusal is one line naming the flag."""
from __future__ import annotations

import argparse
import json
import math
import re
from typing import Any, Callable, Mapping, NoReturn, Sequence

from auv_common.core.parameters import NodeParameters

from .scenario import NODES


class UsageError(ValueError):
    """An argument auv-sim cannot run with; the message is the one line it prints."""


class OneLineParser(argparse.ArgumentParser):
    """An ArgumentParser whose refusal is one line on stderr (not the usage text) and
    exit status 2, or, with ``raise_errors``, a :class:`UsageError` for callers that
    check arguments without running them."""

    def __init__(self, *args: Any, raise_errors: bool = False, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.raise_errors = raise_errors

    def error(self, message: str) -> NoReturn:
        if self.raise_errors:
            raise UsageError(message)
        self.exit(2, f'{self.prog}: error: {message} (see {self.prog} --help)\n')


def shown_default(action: argparse.Action) -> str | None:
    """A flag's default as --help and the docs show it, or None: off, or a default its
    help explains (one that depends on other flags)."""
    default = action.default
    if default is None or default is False or default == [] or default is argparse.SUPPRESS:
        return None
    return str(default)


class DefaultsHelpFormatter(argparse.HelpFormatter):
    """--help with each flag's default (:func:`shown_default`) after its help."""

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ''
        default = shown_default(action)
        return text if default is None else f'{text} (default: {default})'


def spec_range(spec: NodeParameters, name: str) -> tuple[float | None, float | None]:
    """(low, high) of a node parameter's declared range: a flag that sets the parameter
    takes the same range."""
    for s in spec.specs:
        if s.name == name:
            return s.low, s.high
    raise KeyError(f'{spec.node_name} has no parameter {name!r}')


def _bounds_text(low: float | None, high: float | None, low_open: bool,
                 integer: bool = False) -> str:
    def text(v: float) -> str:
        return f'{int(v)}' if integer else f'{v:g}'
    if low is not None and high is not None:
        return f'in {"(" if low_open else "["}{text(low)}, {text(high)}]'
    if low is not None:
        return f'{">" if low_open else ">="} {text(low)}'
    return f'<= {text(high)}' if high is not None else 'finite'


def _check(value: float, low: float | None, high: float | None, low_open: bool) -> bool:
    return (math.isfinite(value) and (low is None or (value > low if low_open else value >= low))
            and (high is None or value <= high))


def number(low: float | None = None, high: float | None = None, *, low_open: bool = False,
           integer: bool = False, unit: str = '') -> Callable[[str], float | int]:
    """argparse type: one finite number within [low, high] ((low, high] with
    ``low_open``), an integer with ``integer``."""
    kind = 'an integer' if integer else 'a number'
    wanted = f'{kind} {_bounds_text(low, high, low_open, integer)}{" " + unit if unit else ""}'

    def parse(text: str) -> float | int:
        try:
            value: float | int = int(text) if integer else float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f'expected {wanted}, got {text!r}') from None
        if not _check(float(value), low, high, low_open):
            raise argparse.ArgumentTypeError(f'expected {wanted}, got {text}')
        return value
    parse.integer = integer             # what a tool that writes such values must give
    return parse


def numbers(*sizes: int, low: float | None = None, high: float | None = None,
            low_open: bool = False) -> Callable[[str], list[float]]:
    """argparse type: comma-separated finite numbers, as many as one of ``sizes``, each
    within [low, high] ((low, high] with ``low_open``)."""
    count = ' or '.join(map(str, sizes))
    each = '' if low is None and high is None else f', each {_bounds_text(low, high, low_open)}'

    def parse(text: str) -> list[float]:
        try:
            values = [float(v) for v in text.split(',')]
        except ValueError:
            values = []
        if len(values) not in sizes or not all(_check(v, low, high, low_open) for v in values):
            raise argparse.ArgumentTypeError(
                f'expected {count} comma-separated finite numbers{each}, got {text!r}')
        return values
    return parse


def node_parameter(text: str) -> tuple[str, str, Any]:
    """--param: 'node.name=value' with value parsed as JSON (numbers, lists, true/false)
    or text."""
    try:
        key, raw = text.split('=', 1)
        node, name = key.split('.', 1)
    except ValueError:
        raise argparse.ArgumentTypeError(f'expected NODE.NAME=VALUE, got {text!r}') from None
    if node not in NODES:
        raise argparse.ArgumentTypeError(f'node must be one of {", ".join(NODES)}: {text!r}')
    try:
        value = json.loads(raw)
    except json.JSONDecodeError:
        value = raw
    return node, name, value


def attach_negative_values(argv: Sequence[str], list_flags: Sequence[str]) -> list[str]:
    """``--current -0.1,0,0`` as ``--current=-0.1,0,0``: argparse would take a value that
    starts with a minus and is not a plain number for an option."""
    out: list[str] = []
    i = 0
    while i < len(argv):
        if argv[i] in list_flags and i + 1 < len(argv) and re.match(r'-\.?\d', argv[i + 1]):
            out.append(f'{argv[i]}={argv[i + 1]}')
            i += 2
        else:
            out.append(argv[i])
            i += 1
    return out


# the first name of a node parameter or configuration field in a refusal -> the flag
# that sets it (a --param of that name is named as such)
FLAG_OF_NAME: Mapping[str, str] = {
    'scenario': '--scenario', 'model': '--plant', 'plant': '--plant', 'law': '--law',
    'gamma_preset': '--gamma', 'gamma': '--gamma', 'alpha0': '--alpha0',
    'alpha0_fraction': '--alpha0', 'start': '--start', 'duration': '--duration', 'dt': '--dt',
    'blend_time': '--blend-time', 'current': '--current',
    'current_gm_time_constant': '--current-gm', 'current_gm_sigma': '--current-gm',
    'noise_pose_std': '--noise or --noise-pose', 'noise_twist_std': '--noise or --noise-twist',
    'mismatch': '--mismatch', 'seed': '--seed', 'saturation': '--saturation',
    'saturation_preset': '--saturation', 'adaptation': '--adaptation', 'vehicle': '--vehicle',
    'thrusters': '--thrusters', 'odom_rate': '--odom-rate',
    'the odometry period 1/odom_rate': '--odom-rate', 'odom_delay': '--odom-delay',
    'control_rate': '--control-rate', 'the control period 1/control_rate': '--control-rate',
    'gain_preset': '--gains', 'gains': '--gains', 'expected_odom_rate': '--gains',
    'clock': '--clock', 'clock_mode': '--clock',
}


def with_flag(message: str, params: Sequence[tuple[str, str, Any]] = ()) -> str:
    """A configuration's refusal prefixed with the flag that set the value it names
    first: ``--param NODE.NAME`` for a value a --param gave, else the flag of
    FLAG_OF_NAME; as it is if it names none."""
    def first(names: Sequence[str]) -> str | None:
        found = [(m.start(), -len(name), name) for name in names
                 for m in [re.search(rf'(?<![\w.]){re.escape(name)}(?!\w)', message)] if m]
        return min(found)[2] if found else None
    given = {name: f'--param {node}.{name}' for node, name, _value in params}
    name = first(list(given))
    flag = given[name] if name else FLAG_OF_NAME.get(first(list(FLAG_OF_NAME)) or '')
    if flag is None or message.startswith(flag):
        return message
    return f'{flag}: {message}'
