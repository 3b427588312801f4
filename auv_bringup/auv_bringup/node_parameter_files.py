"""Reading a ROS 2 parameters file as the nodes will (pure): which of its sections apply to a
node, and what values they give it, so a vehicle plan is checked before it starts.

A section is keyed by a node name, absolute or from the root, possibly nested one
namespace per level; ``*`` stands for one name token and ``**`` for any number of them
(``/**/controller`` is a node named controller in any namespace). Every section that
matches applies, later ones over earlier ones; nested parameter keys make dotted names.
"""
from __future__ import annotations

from pathlib import Path
from typing import Any, Mapping

PARAMETERS_KEY = 'ros__parameters'


def read_parameter_file(path: str | Path) -> dict[str, dict[str, Any]]:
    """The file's sections, node name -> flat parameters, in file order; ValueError with
    the reason when it is not a ROS parameters file."""
    import yaml
    try:
        doc = yaml.safe_load(Path(path).read_text())
    except OSError as exc:
        raise ValueError(f'params_file {path}: {exc.strerror or exc}') from None
    except yaml.YAMLError as exc:
        raise ValueError(f'params_file {path}: not YAML ({exc})'.replace('\n', ' ')) from None
    sections: dict[str, dict[str, Any]] = {}
    if not isinstance(doc, dict) or not doc:
        raise ValueError(f'params_file {path}: expected node names with ros__parameters '
                         '(/**/controller: {ros__parameters: {...}})')
    _sections(doc, '', sections, str(path))
    return sections


def _sections(doc: Mapping[str, Any], prefix: str, out: dict, path: str) -> None:
    for key, value in doc.items():
        name = f'{prefix}/{str(key).strip("/")}'
        if not isinstance(value, dict):
            raise ValueError(f'params_file {path}: {name} is not a mapping (expected '
                             f'{name}: {{ros__parameters: {{...}}}})')
        if PARAMETERS_KEY in value:
            params = value[PARAMETERS_KEY]
            if not isinstance(params, dict):
                raise ValueError(f'params_file {path}: {name}/ros__parameters is not a '
                                 'mapping of parameter names to values')
            out.setdefault(name, {}).update(_flat(params))
            rest = {k: v for k, v in value.items() if k != PARAMETERS_KEY}
        else:
            rest = value
        if rest:
            _sections(rest, name, out, path)


def _flat(params: Mapping[str, Any], prefix: str = '') -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, value in params.items():
        name = f'{prefix}{key}'
        if isinstance(value, dict):
            out.update(_flat(value, f'{name}.'))
        else:
            out[name] = value
    return out


def name_matches(pattern: str, node: str) -> bool:
    """True if the section key ``pattern`` applies to the fully qualified ``node``."""
    return _match(pattern.strip('/').split('/'), node.strip('/').split('/'))


def _match(pattern: list[str], tokens: list[str]) -> bool:
    if not pattern:
        return not tokens
    head, rest = pattern[0], pattern[1:]
    if head == '**':
        return any(_match(rest, tokens[i:]) for i in range(len(tokens) + 1))
    return bool(tokens) and head in ('*', tokens[0]) and _match(rest, tokens[1:])


def file_parameters(sections: Mapping[str, Mapping[str, Any]], node: str) -> dict[str, Any]:
    """The parameters the sections give the fully qualified ``node`` (later over
    earlier)."""
    out: dict[str, Any] = {}
    for pattern, params in sections.items():
        if name_matches(pattern, node):
            out.update(params)
    return out
