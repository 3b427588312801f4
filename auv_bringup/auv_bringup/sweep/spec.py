"""A sweep's spec (SPEC.yaml) and its runs: each with its id, its options and the auv-sim
arguments that reproduce it.

    base:     {option: value}          the same for every run
    grid:     {option: [values]}       every combination
    samples:  {n: 10, seed: 7,         n draws per grid point, seeded
               vary: {option: {uniform: [lo, hi]} | {normal: [mean, std]} | {choice: [...]}}}

Options are auv-sim's, by their long names without the dashes (``noise-pose``); a list
value is a comma-separated one (``current: [0.1, 0, 0]`` is ``--current 0.1,0,0``);
``param`` takes ``NODE.NAME=VALUE`` strings or a ``{NODE.NAME: value}`` mapping. Run ``i``
(grid point ``i // n``, sample ``i % n``) draws option X from numpy's generator seeded with
``(seed, i, crc32(X))``, and gets ``--seed`` from ``(seed, i)`` unless the spec sets
``seed``: a run is the same every time, whatever the other runs and options are.
"""
from __future__ import annotations

import argparse
import json
import math
import zlib
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterator

import numpy as np
import yaml

SECTIONS = ('base', 'grid', 'samples')
SAMPLE_KEYS = ('n', 'seed', 'vary')
DISTRIBUTIONS = ('uniform', 'normal', 'choice')
_DDS_ONLY = 'applies to DDS runs only (every run of a sweep is offline)'
# auv-sim options a spec cannot set: the sweep decides them, or they are for DDS runs
NOT_IN_A_SWEEP = {
    'summary': 'the sweep keeps every summary in DIR/runs.jsonl',
    'quiet': 'the runs of a sweep print nothing',
    'help': 'not an option of a run',
    **dict.fromkeys(('clock', 'loop-reliability', 'cpu-affinity', 'rt-priority', 'bag',
                     'no-bag', 'domain-id', 'discovery-range', 'timeout'), _DDS_ONLY),
}
# options a spec may name with this value only
ONLY_VALUE = {'transport': 'offline'}
SEED_OPTION = 'seed'


class SpecError(ValueError):
    """A spec that the sweep refuses, with the reason (before any run)."""


@dataclass(frozen=True)
class Option:
    """One auv-sim option as a spec sets it: ``kind`` is 'value' (one argument), 'flag'
    (none: true sets it) or 'repeat' (given once per item)."""

    name: str
    kind: str
    integer: bool = False


def auv_sim_options(parser: argparse.ArgumentParser) -> dict[str, Option]:
    """Every long option of auv-sim's parser, by name without the dashes."""
    out = {}
    # argparse has no public list of a parser's options: its actions are read
    for action in parser._actions:
        kind = ('flag' if action.nargs == 0 else
                'repeat' if isinstance(action, argparse._AppendAction) else 'value')
        for flag in action.option_strings:
            if flag.startswith('--'):
                integer = action.type is int or getattr(action.type, 'integer', False) is True
                out[flag[2:]] = Option(flag[2:], kind, integer)
    return out


@dataclass(frozen=True)
class Draw:
    """How one option is drawn per run: uniform or normal (numbers, or lists of numbers
    drawn entry by entry), or a choice among values."""

    option: str
    distribution: str
    args: tuple

    def sample(self, rng: np.random.Generator) -> Any:
        if self.distribution == 'choice':
            return self.args[int(rng.integers(len(self.args)))]
        a, b = (np.asarray(v, dtype=float) for v in self.args)
        value = rng.uniform(a, b) if self.distribution == 'uniform' else rng.normal(a, b)
        return np.asarray(value).tolist()       # a float, or a list of floats


@dataclass(frozen=True)
class Run:
    """Run ``id`` of a sweep: its options (option -> value) and auv-sim's argv for them."""

    id: int
    options: dict[str, Any]
    argv: tuple[str, ...]


@dataclass(frozen=True)
class SweepSpec:
    base: dict[str, Any]
    grid: dict[str, list]
    n: int
    seed: int
    vary: dict[str, Draw]
    options: dict[str, Option]

    @property
    def factors(self) -> list[str]:
        """The options that differ from run to run (grid, then drawn)."""
        return [*self.grid, *self.vary]

    @property
    def option_names(self) -> list[str]:
        """Every option a run sets, in argv order (the seed last when derived)."""
        names = [*self.base, *self.grid, *self.vary]
        return names if SEED_OPTION in names else [*names, SEED_OPTION]

    @property
    def grid_points(self) -> int:
        return math.prod(len(v) for v in self.grid.values())

    def __len__(self) -> int:
        return self.grid_points * self.n

    def runs(self) -> Iterator[Run]:
        """Every run, in id order (grid point by grid point, n samples each)."""
        return map(self.run_at, range(len(self)))

    def run_at(self, run_id: int) -> Run:
        """Run ``run_id``: grid point ``run_id // n`` (the grid's first option varying
        slowest, as itertools.product), sample ``run_id % n``."""
        if not 0 <= run_id < len(self):
            raise IndexError(f'run {run_id}: the sweep has runs 0-{len(self) - 1}')
        index, point = run_id // self.n, {}
        for name in reversed(self.grid):
            index, i = divmod(index, len(self.grid[name]))
            point[name] = self.grid[name][i]
        values = {**self.base, **{name: point[name] for name in self.grid}}
        for name, draw in self.vary.items():
            rng = np.random.default_rng([self.seed, run_id, zlib.crc32(name.encode())])
            values[name] = draw.sample(rng)
        if SEED_OPTION not in values:
            state = np.random.SeedSequence([self.seed, run_id]).generate_state(1)[0]
            values[SEED_OPTION] = int(state) % 2**31
        argv: list[str] = []
        for name, value in values.items():
            argv += option_argv(self.options[name], value)
        return Run(run_id, values, tuple(argv))


def option_argv(option: Option, value: Any) -> list[str]:
    """The auv-sim arguments of one option's value (none for null or false)."""
    flag = f'--{option.name}'
    if value is None or value is False:
        return []
    if option.kind == 'flag':
        return [flag]
    if option.kind == 'repeat':
        return [a for item in value for a in (flag, item)]
    text = ','.join(map(_text, value)) if isinstance(value, list) else _text(value)
    # --current=-0.1,0,0: a value that starts with a minus is not taken for an option
    return [f'{flag}={text}'] if text.startswith('-') else [flag, text]


def _text(value: Any) -> str:
    if isinstance(value, float):
        return repr(value)              # the shortest text that reads back the same float
    return str(value)


# --- reading a spec ------------------------------------------------------------------------
def load_spec(path: Path, parser: argparse.ArgumentParser) -> SweepSpec:
    """The spec in the YAML file ``path``; SpecError with the reason."""
    try:
        doc = yaml.safe_load(path.read_text())
    except OSError as exc:
        raise SpecError(f'cannot read {path}: {exc.strerror or exc}') from None
    except yaml.YAMLError as exc:
        raise SpecError(f'{path} is not YAML: {" ".join(str(exc).split())}') from None
    return parse_spec(doc, auv_sim_options(parser))


def parse_spec(doc: Any, options: dict[str, Option]) -> SweepSpec:
    if doc is None:
        raise SpecError('the spec is empty: give base, grid or samples')
    _mapping('the spec', doc, SECTIONS)
    base = doc.get('base') or {}
    grid = doc.get('grid') or {}
    samples = doc.get('samples') or {}
    _mapping('base', base)
    _mapping('grid', grid)
    _mapping('samples', samples, SAMPLE_KEYS)
    vary = samples.get('vary') or {}
    _mapping('samples.vary', vary)
    seen: dict[str, str] = {}
    for section, names in (('base', base), ('grid', grid), ('samples.vary', vary)):
        for name in names:
            _check_name(f'{section}.{name}', name, options)
            if name in seen:
                raise SpecError(f'{name} is in both {seen[name]} and {section}: give it once')
            seen[name] = section
    n = samples.get('n', 1)
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise SpecError(f'samples.n: expected a whole number >= 1, got {n!r}')
    seed = samples.get('seed', 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise SpecError(f'samples.seed: expected a whole number >= 0, got {seed!r}')
    if vary and 'n' not in samples:
        raise SpecError('samples.vary needs samples.n (draws per grid point)')
    base_values = {k: _value(f'base.{k}', options[k], v) for k, v in base.items()}
    grid_values = {}
    for name, values in grid.items():
        if not isinstance(values, list) or not values:
            raise SpecError(f'grid.{name}: expected a non-empty list of values, got '
                            f'{values!r}')
        grid_values[name] = [_value(f'grid.{name}[{i}]', options[name], v)
                             for i, v in enumerate(values)]
    draws = {name: _draw(f'samples.vary.{name}', options[name], d) for name, d in vary.items()}
    return SweepSpec(base_values, grid_values, n, seed, draws, options)


def _mapping(where: str, value: Any, keys: tuple[str, ...] | None = None) -> None:
    if not isinstance(value, dict):
        raise SpecError(f'{where}: expected a mapping, got {value!r}')
    unknown = [str(k) for k in value if keys is not None and k not in keys]
    if unknown:
        raise SpecError(f'{where}: unknown key {", ".join(unknown)} (expected '
                        f'{", ".join(keys or ())})')


def _check_name(where: str, name: Any, options: dict[str, Option]) -> None:
    if not isinstance(name, str) or name not in options:
        close = [o for o in options if isinstance(name, str)
                 and o.replace('-', '') == name.replace('_', '').replace('-', '').lower()]
        hint = f' (did you mean {close[0]}?)' if close else ' (see auv-sim --help)'
        raise SpecError(f'{where}: auv-sim has no option --{name}{hint}')
    if name in NOT_IN_A_SWEEP:
        raise SpecError(f'{where}: --{name} {NOT_IN_A_SWEEP[name]}')


def _number(where: str, value: Any) -> float | int:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise SpecError(f'{where}: expected a number, got {value!r}')
    if not math.isfinite(value):
        raise SpecError(f'{where}: expected a finite number, got {value!r}')
    return value


def _value(where: str, option: Option, value: Any) -> Any:
    """One value of ``option`` as a run takes it (SpecError if it cannot be one)."""
    if value is None:
        return None
    if option.name in ONLY_VALUE and value != ONLY_VALUE[option.name]:
        raise SpecError(f'{where}: every run of a sweep is {option.name} '
                        f'{ONLY_VALUE[option.name]}, got {value!r}')
    if option.kind == 'flag':
        if not isinstance(value, bool):
            raise SpecError(f'{where}: --{option.name} is a switch: true or false, got '
                            f'{value!r}')
        return value
    if option.kind == 'repeat':
        items = value if isinstance(value, list) else [value]
        out = []
        for item in items:
            if isinstance(item, dict):
                out += [f'{k}={json.dumps(v, separators=(",", ":"))}' for k, v in item.items()]
            elif isinstance(item, str):
                out.append(item)
            else:
                raise SpecError(f'{where}: expected NODE.NAME=VALUE strings or a mapping, '
                                f'got {item!r}')
        return out
    if isinstance(value, list):
        if not value:
            raise SpecError(f'{where}: an empty list is no value')
        return [_number(f'{where}[{i}]', v) for i, v in enumerate(value)]
    if isinstance(value, str):
        return value
    return _number(where, value)


def _draw(where: str, option: Option, spec: Any) -> Draw:
    if not isinstance(spec, dict) or len(spec) != 1 or next(iter(spec)) not in DISTRIBUTIONS:
        raise SpecError(f'{where}: expected one of {{uniform: [lo, hi]}}, {{normal: [mean, '
                        f'std]}}, {{choice: [values]}}; got {spec!r}')
    (kind, args), = spec.items()
    if kind == 'choice':
        if not isinstance(args, list) or not args:
            raise SpecError(f'{where}.choice: expected a non-empty list of values')
        return Draw(option.name, kind, tuple(_value(f'{where}.choice[{i}]', option, v)
                                             for i, v in enumerate(args)))
    if option.kind != 'value' or option.integer:
        what = 'whole numbers' if option.integer else 'no numbers'
        raise SpecError(f'{where}: --{option.name} takes {what}: vary it with choice')
    if not isinstance(args, list) or len(args) != 2:
        pair = 'lo, hi' if kind == 'uniform' else 'mean, std'
        raise SpecError(f'{where}.{kind}: expected [{pair}], got {args!r}')
    a, b = (_value(f'{where}.{kind}[{i}]', option, v) for i, v in enumerate(args))
    if isinstance(a, str) or isinstance(b, str) or np.shape(a) != np.shape(b):
        raise SpecError(f'{where}.{kind}: expected two numbers or two lists of one length, '
                        f'got {args!r}')
    if kind == 'uniform' and np.any(np.asarray(a) > np.asarray(b)):
        raise SpecError(f'{where}.uniform: lo must be <= hi, got {args!r}')
    if kind == 'normal' and np.any(np.asarray(b) < 0):
        raise SpecError(f'{where}.normal: std must be >= 0, got {args!r}')
    return Draw(option.name, kind, (a, b))
