"""Vehicle profiles (pure): one YAML file that says, for every node, what belongs to a
vehicle: its nominal 4-DOF model, thrusters, wrench limits, law, gain rule, projection
bounds and trajectory limits. ``vehicle_launch.py vehicle:=NAME_OR_PATH`` and the bag
tools read them; ``auv-bag identify --profile`` writes one.

A profile is refused at load, with the reason, when a value is out of range or a
saturation asks for more than the thrusters can give along that axis. The installed
profiles live in ``profiles/`` beside this module (and in ``share/auv_bringup/profiles``);
any other is a path. The format, key by key, is in docs/vehicle.md.
"""
from __future__ import annotations

from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from auv_adaptive_control.adaptation import MODES as ADAPTATION
from auv_adaptive_control.controller_config import GAIN_PRESETS
from auv_adaptive_control.laws import law_names
from auv_common.core.allocation import controller_wrench6, largest_feasible_multiple
from auv_common.core.thrusters import DOFS, ThrusterLayout, layout
from auv_common.core.validation import choice, finite_vector
from auv_trajectory.placement import LIMIT_KEYS, MotionLimits

FORMAT = 1
AXES = ('x', 'y', 'z', 'yaw')
# the nodes a profile may set raw parameters of (section ``parameters``)
NODES = ('controller', 'trajectory', 'allocator')
# a saturation within this fraction above what the thrusters give is rounding
THRUST_TOLERANCE = 1e-6
KEYS = ('profile', 'name', 'description', 'model', 'thrusters', 'saturation', 'law', 'gains',
        'adaptation', 'projection_bounds', 'trajectory', 'parameters')
REQUIRED = ('profile', 'name', 'model', 'saturation')


def profile_directory() -> Path:
    """The installed profiles: found beside this module, without the ament index."""
    return Path(__file__).resolve().parent / 'profiles'


def profile_names() -> tuple[str, ...]:
    """The installed profiles' names (the files' stems), sorted."""
    return tuple(sorted(p.stem for p in profile_directory().glob('*.yaml')))


@dataclass(frozen=True)
class VehicleModel:
    """The nominal body-frame 4-DOF model per axis x, y, z, yaw: mass with added mass
    (kg; kg m^2 for yaw) and damping X = (Xu + Xuu |u|) u, ..."""

    mass: tuple[float, ...]
    linear_damping: tuple[float, ...]
    quadratic_damping: tuple[float, ...]

    def __post_init__(self) -> None:
        object.__setattr__(self, 'mass', finite_vector('model.mass', self.mass, 4,
                                                       positive=True))
        for key in ('linear_damping', 'quadratic_damping'):
            object.__setattr__(self, key, finite_vector(f'model.{key}', getattr(self, key),
                                                        4, nonnegative=True))


@dataclass(frozen=True)
class VehicleProfile:
    name: str
    model: VehicleModel
    saturation: tuple[float, ...]            # N, N, N, N m: |wrench| per axis
    description: str = ''
    thrusters: str | None = None             # a layout name or path (allocator_node)
    law: str = 'slotine-li'
    gains: str = 'auto'
    adaptation: str = 'projection'
    projection_bounds: tuple[float, float] = (0.4, 2.5)
    trajectory: MotionLimits = field(default_factory=MotionLimits)
    # raw node parameters, applied after the profile's own (node -> name -> value)
    parameters: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name.strip():
            raise ValueError(f'name must be a non-empty string, got {self.name!r}')
        object.__setattr__(self, 'saturation', finite_vector('saturation', self.saturation, 4,
                                                             positive=True))
        choice('law', self.law, law_names())
        choice('gains', self.gains, GAIN_PRESETS)
        choice('adaptation', self.adaptation, ADAPTATION)
        low, high = finite_vector('projection_bounds', self.projection_bounds, 2, positive=True)
        if not low <= 0.5 or not high >= 1.5:
            raise ValueError(f'projection_bounds must contain a vehicle 50 % off its nominal '
                             f'model (low <= 0.5, high >= 1.5), got [{low}, {high}]')
        object.__setattr__(self, 'projection_bounds', (low, high))
        unknown = sorted(set(self.parameters) - set(NODES))
        if unknown:
            raise ValueError(f'parameters: unknown node {unknown[0]!r} (nodes: '
                             f'{", ".join(NODES)})')
        if self.thrusters is not None:
            problem = saturation_problem(self.saturation, layout(self.thrusters))
            if problem:
                raise ValueError(problem)

    def node_parameters(self) -> dict[str, dict[str, Any]]:
        """The parameters of each node this profile sets (node -> name -> value), the
        raw ``parameters`` section last."""
        m = self.model
        nodes: dict[str, dict[str, Any]] = {
            'controller': {
                'law': self.law, 'gain_preset': self.gains, 'adaptation': self.adaptation,
                'projection_bounds': list(self.projection_bounds),
                'nominal_mass': list(m.mass),
                'nominal_damping_linear': list(m.linear_damping),
                'nominal_damping_quadratic': list(m.quadratic_damping),
                'saturation_preset': 'custom', 'saturation': list(self.saturation)},
            'trajectory': {k: float(getattr(self.trajectory, k)) for k in LIMIT_KEYS},
        }
        if self.thrusters is not None:
            nodes['allocator'] = {'layout': self.thrusters}
        for node, values in self.parameters.items():
            nodes.setdefault(node, {}).update(values)
        return nodes

    def document(self) -> dict[str, Any]:
        """The profile as its YAML file holds it (write_profile)."""
        m, t = self.model, self.trajectory
        doc: dict[str, Any] = {
            'profile': FORMAT, 'name': self.name, 'description': self.description,
            'model': {'mass': list(m.mass), 'linear_damping': list(m.linear_damping),
                      'quadratic_damping': list(m.quadratic_damping)},
            'thrusters': self.thrusters or 'none', 'saturation': list(self.saturation),
            'law': self.law, 'gains': self.gains, 'adaptation': self.adaptation,
            'projection_bounds': list(self.projection_bounds),
            'trajectory': {k: getattr(t, k) for k in LIMIT_KEYS}}
        if self.parameters:
            doc['parameters'] = {k: dict(v) for k, v in self.parameters.items()}
        return doc

    def with_model(self, model: VehicleModel, name: str | None = None,
                   description: str | None = None) -> VehicleProfile:
        """This profile with another nominal model (an identified one)."""
        return replace(self, model=model, name=name or self.name,
                       description=self.description if description is None else description)


def thruster_wrench_limits(thrusters: ThrusterLayout) -> tuple[np.ndarray, np.ndarray]:
    """The largest |X|, |Y|, |Z|, |N| the thrusters give along each axis alone, with no
    roll or pitch moment: (in the positive direction, in the negative direction)."""
    b = thrusters.matrix
    lower, upper = -thrusters.max_reverse, thrusters.max_forward
    probe = 1e6                     # beyond any thruster set: the answer is s * probe
    limits = np.zeros((2, 4))
    for axis in range(4):
        for k, sign in enumerate((1.0, -1.0)):
            tau = np.zeros(4)
            tau[axis] = sign * probe
            s, _ = largest_feasible_multiple(b, controller_wrench6(tau)[_rows(thrusters)],
                                             lower, upper)
            limits[k, axis] = s * probe
    return limits[0], limits[1]


def _rows(thrusters: ThrusterLayout) -> list[int]:
    """The rows of a 6-DOF wrench that the layout's matrix has (its ``dofs``)."""
    return [DOFS.index(d) for d in thrusters.dofs]


def saturation_problem(saturation, thrusters: ThrusterLayout) -> str | None:
    """Why ``saturation`` asks for more than ``thrusters`` give along an axis, or None."""
    positive, negative = thruster_wrench_limits(thrusters)
    for i, axis in enumerate(AXES):
        can = min(positive[i], negative[i])
        if saturation[i] > can * (1.0 + THRUST_TOLERANCE):
            unit = 'N m' if axis == 'yaw' else 'N'
            return (f'saturation {axis} = {saturation[i]:g} {unit} is more than the '
                    f'thrusters {thrusters.name} give along that axis ({can:.4g} {unit}: '
                    f'{positive[i]:.4g} one way, {negative[i]:.4g} the other); lower it')
    return None


def profile_from_mapping(doc: Any, source: str) -> VehicleProfile:
    """A profile from its YAML document; ValueError naming ``source`` and the reason."""
    try:
        return _profile(doc)
    except (TypeError, ValueError) as exc:
        raise ValueError(f'vehicle profile {source}: {exc}') from None


def _profile(doc: Any) -> VehicleProfile:
    if not isinstance(doc, dict):
        raise ValueError('not a mapping of keys to values')
    unknown = sorted(set(doc) - set(KEYS))
    if unknown:
        raise ValueError(f'unknown key {unknown[0]!r} (keys: {", ".join(KEYS)})')
    missing = [k for k in REQUIRED if k not in doc]
    if missing:
        raise ValueError(f'missing key {missing[0]!r}')
    if doc['profile'] != FORMAT:
        raise ValueError(f'profile format {doc["profile"]!r} is not {FORMAT}')
    model = doc['model']
    if not isinstance(model, dict) or set(model) != {'mass', 'linear_damping',
                                                      'quadratic_damping'}:
        raise ValueError('model must have exactly mass, linear_damping, quadratic_damping')
    thrusters = doc.get('thrusters', 'none')
    if not isinstance(thrusters, str):
        raise ValueError(f'thrusters must be a layout name, a .yaml path or none, got '
                         f'{thrusters!r}')
    trajectory = doc.get('trajectory') or {}
    if not isinstance(trajectory, dict):
        raise ValueError('trajectory must be a mapping')
    parameters = doc.get('parameters') or {}
    if not isinstance(parameters, dict) or not all(isinstance(v, dict)
                                                   for v in parameters.values()):
        raise ValueError('parameters must map a node to its parameters')
    kwargs = {k: doc[k] for k in ('law', 'gains', 'adaptation', 'projection_bounds')
              if k in doc}
    return VehicleProfile(
        name=str(doc['name']), description=str(doc.get('description', '')),
        model=VehicleModel(**model), saturation=doc['saturation'],
        thrusters=None if thrusters == 'none' else thrusters,
        trajectory=_limits(trajectory), parameters=parameters, **kwargs)


def _limits(values: dict) -> MotionLimits:
    unknown = sorted(set(values) - set(LIMIT_KEYS))
    if unknown:
        raise ValueError(f'trajectory: unknown key {unknown[0]!r} (keys: '
                         f'{", ".join(LIMIT_KEYS)})')
    try:
        return MotionLimits(**values)
    except ValueError as exc:          # the key, as the profile's reader sees it
        raise ValueError(f'trajectory.{exc}') from None


def load_profile(name_or_path: str | Path) -> VehicleProfile:
    """An installed profile by name, or a profile file by path (ValueError with the
    reason, the installed names among it when neither)."""
    import yaml
    text = str(name_or_path)
    path = profile_directory() / f'{text}.yaml' if text in profile_names() else Path(text)
    if not path.is_file():
        raise ValueError(f'vehicle profile {text!r}: neither an installed profile '
                         f'({", ".join(profile_names())}) nor a file')
    try:
        doc = yaml.safe_load(path.read_text())
    except (OSError, yaml.YAMLError) as exc:
        raise ValueError(f'vehicle profile {path}: {exc}') from None
    return profile_from_mapping(doc, str(path))


def write_profile(profile: VehicleProfile, path: str | Path, header: str = '') -> Path:
    """Write ``profile`` as YAML (``header``: comment lines above it)."""
    import yaml
    path = Path(path)
    comments = ''.join(f'# {line}\n' if line else '#\n' for line in header.splitlines())
    body = yaml.safe_dump(profile.document(), sort_keys=False, default_flow_style=None,
                          width=100)
    path.write_text(comments + body)
    return path

