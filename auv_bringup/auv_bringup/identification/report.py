"""What ``auv-bag identify`` hands back: the summary JSON, the short table on stdout, and
the vehicle profile with the identified nominal model (the other entries of the profile
from a base: a profile the user names, else the recorded controller's own settings)."""
from __future__ import annotations

import json
from dataclasses import replace
from typing import Any, Mapping

import numpy as np

from auv_trajectory.placement import LIMIT_KEYS, MotionLimits

from ..profiles import VehicleModel, VehicleProfile, load_profile
from .bag_data import RecordedDive
from .identify import FIT_TARGET_PERCENT, Identification, summary_parameters
from .model import VELOCITIES, BodyModel, unit_of

PROFILE_DIGITS = 6          # significant digits of the model written into a profile


def summary(result: Identification, record: RecordedDive, bag: str,
            profile: str | None = None) -> dict[str, Any]:
    """The summary JSON (keys: bag, model, parameters, fit, excitation, segments, ...)."""
    validation = result.validation
    held_out = sum(b - a for a, b in validation.spans)
    return {
        'bag': bag, 'model': 'body',
        'parameters': summary_parameters(result),
        'fit': {'velocity_nrmse_percent': dict(validation.fit_percent),
                'holdout_s': held_out, 'holdout_samples': int(len(validation.t)),
                'target_percent': FIT_TARGET_PERCENT},
        'excitation': {n: e.as_dict() for n, e in result.excitation.items()},
        'motion': {v: m.as_dict() for v, m in zip(VELOCITIES, result.motion)},
        'trusted': result.trusted,
        'condition_number': (result.solution.condition
                             if np.isfinite(result.solution.condition) else None),
        'segments': {
            'source': 'diagnostics' if record.states_recorded else 'commands',
            'supervisor': record.segment_rows(),
            'training': [list(s) for s in result.training_spans],
            'holdout': [list(s) for s in validation.spans]},
        'time_origin_ns': record.origin_ns,
        'coriolis': result.coriolis,
        'uncoupled_residual_ratio': result.uncoupled_residual_ratio,
        'command_delay_s': result.delay_s,
        'command_delay_estimated': result.delay_estimated,
        'wrench': record.wrench, 'topics': dict(record.topics),
        'equations': result.equations,
        'settings': {'smoothing_s': result.settings.half_width,
                     'coriolis': result.settings.coriolis,
                     'equation_spacing_s': result.settings.spacing,
                     'bias': result.settings.bias, 'holdout': result.settings.holdout},
        'skipped': dict(record.skipped),
        'profile': profile,
    }


def _num(v: float | None, digits: int, width: int = 11) -> str:
    if v is None or not np.isfinite(v):
        return f'{"-":>{width}}'
    return f'{v:>{width}.{digits}g}'


def table(result: Identification, record: RecordedDive) -> str:
    """The human summary: what was used, each parameter with its standard error and
    excitation, the held-out fit, and whether the numbers can be trusted."""
    training = sum(b - a for a, b in result.training_spans)
    held = sum(b - a for a, b in result.validation.spans)
    where = ('ACTIVE time (supervisor states)' if record.states_recorded
             else 'the commanded time (no supervisor states recorded)')
    delay = ('estimated' if result.delay_estimated else 'given')
    lines = [f'identified from {training:.1f} s of {where}, {held:.1f} s held out; '
             f'{result.equations} equations; {record.wrench} wrench; command delay '
             f'{result.delay_s * 1e3:.1f} ms ({delay})', coriolis_line(result),
             f'{"parameter":<22} {"value":>11} {"std":>11}  {"unit":<10} excitation']
    std = result.std
    for name, value in result.values.items():
        e = result.excitation[name]
        note = e.status if e.status == 'good' else f'{e.status}: {e.reason()}'
        lines.append(f'{name:<22} {_num(value, 6)} {_num(std[name], 2)}  {unit_of(name):<10} '
                     f'{note}')
    fits = result.validation.fit_percent
    lines.append('held-out fit (100 (1 - |v - v_sim| / |v - mean v|), %): ' + '  '.join(
        f'{axis} {"-" if fits[axis] is None else f"{fits[axis]:.1f}"}' for axis in VELOCITIES))
    lines.append(verdict(result))
    return '\n'.join(lines)


def _times(v: float) -> str:
    return f'{v:,.0f}' if v >= 100.0 else f'{v:.2g}'


def coriolis_line(result: Identification) -> str:
    ratio = result.uncoupled_residual_ratio
    if result.coriolis == 'none':
        return ('model: uncoupled axes, no Coriolis terms: the data say this vehicle\'s axes '
                'do not couple' + (f' (the body model leaves {_times(1.0 / ratio)} times the '
                                   'residual)' if ratio else ''))
    return ('model: the body model with its Coriolis terms' + (
        f' (uncoupled axes would leave {_times(ratio)} times the residual)' if ratio else ''))


def verdict(result: Identification) -> str:
    """One line: trusted, or what is missing before the numbers can be trusted."""
    if result.trusted:
        return (f'trusted: every parameter is determined by the data and every velocity '
                f'fits >= {FIT_TARGET_PERCENT:g} % on the held-out data')
    problems = [n for n, e in result.excitation.items() if e.status != 'good']
    fits = result.validation.fit_percent
    low = [a for a, v in fits.items() if v is not None and v < FIT_TARGET_PERCENT]
    parts = []
    if problems:
        parts.append(f'{len(problems)} parameters not determined ({", ".join(problems)})')
    if low:
        parts.append(f'fit below {FIT_TARGET_PERCENT:g} % on {", ".join(low)}')
    if not any(v is not None for v in fits.values()):
        parts.append('no held-out validation')
    return ('not trusted yet: ' + '; '.join(parts) + ' (a longer or richer dive: the '
            'excite scenario, docs/identification.md)')


# --- the profile -------------------------------------------------------------------
def _recorded(metadata: Mapping[str, Mapping[str, str]], node: str) -> dict[str, Any]:
    try:
        values = json.loads(metadata.get('auv_node_parameters', {}).get(node, '{}'))
    except json.JSONDecodeError:
        return {}
    return values if isinstance(values, dict) else {}


def recorded_profile(metadata: Mapping[str, Mapping[str, str]], name: str) -> VehicleProfile:
    """A profile of the recorded controller's settings (law, gains, adaptation, bounds,
    saturation, nominal model), thrusters and trajectory limits, each one that is
    missing or that a profile refuses left at the profile's default."""
    from ..rerun import build_config
    controller = _recorded(metadata, 'controller')
    try:
        config, values, _ = build_config(controller, {})
    except ValueError:
        config, values, _ = build_config({}, {})
    model = VehicleModel(values['nominal_mass'], values['nominal_damping_linear'],
                         values['nominal_damping_quadratic'])
    profile = VehicleProfile(name=name, model=model, saturation=config.saturation)
    layout = _recorded(metadata, 'allocator').get('layout')
    limits = _recorded(metadata, 'trajectory')
    trajectory = {k: limits[k] for k in LIMIT_KEYS if k in limits}
    for key, value in (('law', values.get('law')), ('gains', values.get('gain_preset')),
                       ('adaptation', values.get('adaptation')),
                       ('projection_bounds', values.get('projection_bounds')),
                       ('thrusters', layout or None)):
        try:
            profile = replace(profile, **{key: value if key != 'projection_bounds'
                                          else tuple(value)})
        except (TypeError, ValueError):
            continue
    try:
        profile = replace(profile, trajectory=MotionLimits(**trajectory))
    except (TypeError, ValueError):
        pass
    return profile


def base_profile(record: RecordedDive, base: str | None, name: str) -> VehicleProfile:
    """The profile whose other entries the identified one keeps (ValueError if ``base``
    is not a profile)."""
    if base is not None:
        return load_profile(base)
    return recorded_profile(record.metadata, name)


def nominal_model(profile: VehicleProfile) -> BodyModel:
    m = profile.model
    return BodyModel(m.mass, m.linear_damping, m.quadratic_damping)


def _rounded(values) -> tuple[float, ...]:
    return tuple(float(f'{v:.{PROFILE_DIGITS}g}') for v in values)


def identified_profile(result: Identification, base: VehicleProfile, name: str,
                       bag: str) -> tuple[VehicleProfile, str]:
    """The base profile with the identified model, and the comment lines that say what
    it holds (what was kept from the base's model or clipped)."""
    model, kept, clipped = result.model(nominal_model(base))
    fits = result.validation.fit_percent
    description = (f'identified by auv-bag identify from {bag}: held-out fit ' + ', '.join(
        f'{a} {"-" if v is None else f"{v:.1f}"} %' for a, v in fits.items()))
    profile = base.with_model(VehicleModel(_rounded(model.mass),
                                           _rounded(model.linear_damping),
                                           _rounded(model.quadratic_damping)),
                              name=name, description=description)
    lines = [verdict(result)]
    if kept:
        lines.append('Kept from the base model (not determined by the data): '
                     + ', '.join(kept))
    if clipped:
        lines.append('Estimated below zero, written as 0: ' + ', '.join(
            f'{n} ({result.values[n]:.3g} +- {result.std[n] or float("nan"):.2g})'
            for n in clipped))
    biases = {n: v for n, v in result.values.items() if n.startswith('bias')}
    if biases:
        lines.append('Not in the profile (it has no entry for them): ' + ', '.join(
            f'{n} {v:.4g} {unit_of(n)}' for n, v in biases.items()))
    return profile, '\n'.join(lines)


def profile_header(notes: str, base: str) -> str:
    return ('Written by auv-bag identify: the nominal model is the identified one; the '
            f'other entries come from {base}.\n{notes}')

