"""Parameters of controller_node and the validated config they build (pure)."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping

from .law import GAMMA_PRESETS, PAPER_ALPHA_TRUE, PAPER_K_D, PAPER_LAMBDA, PaperLawParams
from .parameters import NodeParameters, ParamSpec
from .timebase import to_ns
from .validation import choice, finite_scalar, finite_vector

LAWS = ('paper',)
GAMMA_CHOICES = (*GAMMA_PRESETS, 'custom')


@dataclass(frozen=True)
class ControllerNodeConfig:
    law_name: str
    law: PaperLawParams
    stale_timeout_ns: int
    inertial_to_body: bool


def _build(v: Mapping[str, Any]) -> ControllerNodeConfig:
    law_name = choice('law', v['law'], LAWS)
    preset = choice('gamma_preset', v['gamma_preset'], GAMMA_CHOICES)
    gamma = tuple(v['gamma']) if preset == 'custom' else GAMMA_PRESETS[preset]
    fraction = finite_scalar('alpha0_fraction', v['alpha0_fraction'], low=0.0)
    nominal = finite_vector('alpha_nominal', v['alpha_nominal'], 8, positive=True)
    law = PaperLawParams(k_d=tuple(v['k_d']), lam=tuple(v['lambda']), gamma=gamma,
                         alpha0=tuple(fraction * a for a in nominal))
    timeout = finite_scalar('stale_timeout', v['stale_timeout'], low=0.0, low_open=True)
    return ControllerNodeConfig(law_name=law_name, law=law, stale_timeout_ns=to_ns(timeout),
                                inertial_to_body=bool(v['inertial_to_body']))


CONTROLLER_PARAMETERS: NodeParameters[ControllerNodeConfig] = NodeParameters(
    node_name='controller',
    specs=(
        ParamSpec('law', 'paper', 'adaptive law: paper (Sahu & Subudhi eqs. 9-11, 37)',
                  read_only=True, choices=LAWS),
        ParamSpec('gamma_preset', 'paper', 'adaptation gain Gamma: paper (as printed, only '
                  'semi-definite), recommended (positive definite) or custom (the gamma '
                  'parameter)', choices=GAMMA_CHOICES),
        ParamSpec('gamma', list(GAMMA_PRESETS['recommended']),
                  'diagonal of Gamma for gamma_preset custom, one per estimated parameter'),
        ParamSpec('k_d', list(PAPER_K_D), 'diagonal of K_D (x, y, z, psi), > 0'),
        ParamSpec('lambda', list(PAPER_LAMBDA), 'diagonal of Lambda (x, y, z, psi), > 0'),
        ParamSpec('alpha_nominal', list(PAPER_ALPHA_TRUE), 'nominal parameter vector '
                  '[m11, d11, m22, d22, m33, d33, m44, d44] that alpha0_fraction scales',
                  read_only=True),
        ParamSpec('alpha0_fraction', 0.5, 'initial estimate alpha_hat(0) as a fraction of '
                  'alpha_nominal', read_only=True, low=0.0, high=100.0),
        ParamSpec('stale_timeout', 0.5, 'odometry or reference older than this (s, node '
                  'clock) is not used: no command is published from it', low=1e-4,
                  high=60.0),
        ParamSpec('inertial_to_body', True, 'rotate the law\'s world-frame force into the '
                  'body frame before publishing (false: publish it as if it were body-frame, '
                  'the paper taken literally)'),
    ),
    build=_build,
)
