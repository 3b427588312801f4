"""Thruster geometry (pure): where each thruster sits, which way it pushes, how hard.

A layout is read from YAML (the presets are installed in
``share/auv_common/config/thrusters``). Positions and directions are in the
body frame (FRD, origin at the centre of gravity); a thruster's force f (N, positive
along ``direction``) gives the body wrench [d f, (r x d) f]. The configuration matrix
B (one row per controlled DOF, one column per thruster) maps thruster forces to the
wrench on the DOF the layout controls.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from auv_common.core.validation import finite_scalar, finite_vector

# DOF of a 6-DOF body wrench [X, Y, Z, K, M, N], in that order
DOFS = ('x', 'y', 'z', 'roll', 'pitch', 'yaw')
# the controller's 4-DOF wrench [X, Y, Z, N] on the 6-DOF list
CONTROLLER_DOFS = ('x', 'y', 'z', 'yaw')
PRESETS = {'bluerov2-heavy': 'bluerov2_heavy.yaml', 'vectored4': 'vectored4.yaml'}
UNIT_TOLERANCE = 1e-6      # |direction| may differ from 1 by this (rounded YAML values)
MAX_THRUST = 1e5           # N: a limit beyond this is a typo, not a thruster
RANK_TOLERANCE = 1e-9      # relative: a smaller singular value of B counts as zero


@dataclass(frozen=True)
class Thruster:
    name: str
    position: tuple[float, float, float]      # m, body frame
    direction: tuple[float, float, float]     # unit vector of positive thrust
    max_forward: float                        # N, largest force along direction
    max_reverse: float                        # N, largest force against it (> 0)
    dead_band: float = 0.0                    # N: a smaller force is not produced

    def __post_init__(self) -> None:
        where = f'thruster {self.name!r}'
        if not isinstance(self.name, str) or not self.name:
            raise ValueError(f'every thruster needs a non-empty name, got {self.name!r}')
        object.__setattr__(self, 'position',
                           finite_vector(f'{where} position', self.position, 3))
        d = finite_vector(f'{where} direction', self.direction, 3)
        norm = math.sqrt(sum(v * v for v in d))
        if abs(norm - 1.0) > UNIT_TOLERANCE:
            raise ValueError(f'{where} direction must be a unit vector, got {list(d)} '
                             f'(length {norm:.6g})')
        object.__setattr__(self, 'direction', tuple(v / norm for v in d))
        for key in ('max_forward', 'max_reverse'):
            object.__setattr__(self, key, finite_scalar(f'{where} {key}', getattr(self, key),
                                                        low=0.0, high=MAX_THRUST,
                                                        low_open=True))
        db = finite_scalar(f'{where} dead_band', self.dead_band, low=0.0)
        if db >= min(self.max_forward, self.max_reverse):
            raise ValueError(f'{where} dead_band ({db} N) must be below both thrust limits '
                             f'({self.max_forward}, {self.max_reverse} N)')
        object.__setattr__(self, 'dead_band', db)

    @property
    def wrench_column(self) -> np.ndarray:
        """The 6-DOF body wrench of a unit force: [d, r x d]."""
        d = np.array(self.direction)
        return np.concatenate((d, np.cross(np.array(self.position), d)))


@dataclass(frozen=True)
class ThrusterLayout:
    """Thrusters and the DOF they are allocated over (a subset of :data:`DOFS`)."""

    name: str
    thrusters: tuple[Thruster, ...]
    dofs: tuple[str, ...] = DOFS

    def __post_init__(self) -> None:
        if not self.thrusters:
            raise ValueError(f'layout {self.name!r} has no thrusters')
        names = [t.name for t in self.thrusters]
        if len(set(names)) != len(names):
            raise ValueError(f'layout {self.name!r}: thruster names must be unique, got {names}')
        dofs = tuple(self.dofs)
        unknown = [d for d in dofs if d not in DOFS]
        if unknown or len(set(dofs)) != len(dofs) or not dofs:
            raise ValueError(f'layout {self.name!r}: dofs must be distinct names from '
                             f'{", ".join(DOFS)}; got {list(dofs)}')
        missing = [d for d in CONTROLLER_DOFS if d not in dofs]
        if missing:
            raise ValueError(f'layout {self.name!r}: dofs must include the controlled '
                             f'{", ".join(CONTROLLER_DOFS)}; missing {missing}')
        object.__setattr__(self, 'dofs', tuple(d for d in DOFS if d in dofs))
        b = self.matrix
        sv = np.linalg.svd(b, compute_uv=False)
        rank = int(np.sum(sv > RANK_TOLERANCE * sv[0])) if sv[0] > 0 else 0
        if rank < len(self.dofs):
            raise ValueError(f'layout {self.name!r}: the thrusters reach only {rank} of the '
                             f'{len(self.dofs)} DOF {list(self.dofs)} (the configuration '
                             'matrix is rank deficient)')

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(t.name for t in self.thrusters)

    @property
    def full_matrix(self) -> np.ndarray:
        """6 x n: thruster forces -> body wrench [X, Y, Z, K, M, N]."""
        return np.column_stack([t.wrench_column for t in self.thrusters])

    @property
    def matrix(self) -> np.ndarray:
        """len(dofs) x n: thruster forces -> the wrench on the allocated DOF."""
        return self.full_matrix[[DOFS.index(d) for d in self.dofs]]

    @property
    def max_forward(self) -> np.ndarray:
        return np.array([t.max_forward for t in self.thrusters])

    @property
    def max_reverse(self) -> np.ndarray:
        return np.array([t.max_reverse for t in self.thrusters])

    @property
    def dead_band(self) -> np.ndarray:
        return np.array([t.dead_band for t in self.thrusters])


def layout_from_mapping(doc: Mapping[str, Any], source: str = 'layout') -> ThrusterLayout:
    """A layout from a parsed YAML document; ValueError naming what is wrong."""
    if not isinstance(doc, Mapping) or not isinstance(doc.get('thrusters'), list):
        raise ValueError(f'{source}: expected a mapping with a list "thrusters"')
    keys = ('name', 'position', 'direction', 'max_forward', 'max_reverse', 'dead_band')
    thrusters = []
    for i, entry in enumerate(doc['thrusters']):
        if not isinstance(entry, Mapping):
            raise ValueError(f'{source}: thrusters[{i}] must be a mapping, got {entry!r}')
        unknown = sorted(set(entry) - set(keys))
        absent = [k for k in keys[:5] if k not in entry]
        if unknown or absent:
            raise ValueError(f'{source}: thrusters[{i}]: unknown keys {unknown}, missing '
                             f'{absent} (keys: {", ".join(keys)})')
        thrusters.append(Thruster(**{k: entry[k] for k in keys if k in entry}))
    return ThrusterLayout(name=str(doc.get('name', source)), thrusters=tuple(thrusters),
                          dofs=tuple(doc.get('dofs', DOFS)))


def load_layout(path: str | Path) -> ThrusterLayout:
    import yaml
    path = Path(path)
    try:
        doc = yaml.safe_load(path.read_text())
    except (OSError, yaml.YAMLError) as exc:
        raise ValueError(f'thruster layout {path}: {exc}') from None
    return layout_from_mapping(doc, str(path))


def preset_directory() -> Path:
    """The presets shipped inside the package (also installed, for reading and copying,
    in ``share/auv_common/config/thrusters``): found without the ament index, so the
    core needs no ROS."""
    return Path(__file__).resolve().parents[1] / 'config' / 'thrusters'


def layout(name_or_path: str) -> ThrusterLayout:
    """A preset by name (:data:`PRESETS`) or a layout file by path."""
    if name_or_path in PRESETS:
        return load_layout(preset_directory() / PRESETS[name_or_path])
    if name_or_path.endswith(('.yaml', '.yml')):
        return load_layout(name_or_path)
    raise ValueError(f'thruster layout must be one of {", ".join(PRESETS)} or a .yaml file, '
                     f'got {name_or_path!r}')
