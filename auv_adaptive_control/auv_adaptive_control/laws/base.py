"""What a control law is to the rest of the software (pure): the ``Law`` protocol a law
module's descriptor satisfies, the ``LawParams`` protocol of its validated gains (what
:class:`~auv_adaptive_control.law.AdaptiveController` drives), and the registry.

A law module in this package builds its descriptor and calls :func:`register_law` at
import; :mod:`auv_adaptive_control.laws` imports every module of the package before it
answers, so the node's ``law`` choices, its Gamma presets, the gain rule, ``auv-sim
--law`` and the batch all see the same laws (docs/control.md, "Adding a law").
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Mapping, Protocol, Sequence

from auv_common.core.registry import Registry
from auv_common.core.validation import finite_vector

if TYPE_CHECKING:
    import numpy as np

    from ..law import LawOutput
    from auv_common.core.reference import ReferenceSample

FRAMES = ('world', 'body')


class LawParams(Protocol):
    """A law's validated gains and initial estimate, and its evaluation at one state."""

    names: tuple[str, ...]          # the estimated parameters, in theta's order
    frame: str                      # of the law's force: 'world' or 'body'
    k_d: tuple[float, ...]
    lam: tuple[float, ...]

    @property
    def gamma(self) -> tuple[float, ...]: ...

    @property
    def theta0(self) -> tuple[float, ...]: ...

    def evaluate(self, eta: np.ndarray, eta_dot: np.ndarray, ref: ReferenceSample,
                 theta: np.ndarray) -> LawOutput: ...


class FloatLawParams(LawParams, Protocol):
    """A law with a float path (``Law.float_path``): the same numbers as ``evaluate``
    on Python floats, for the controller node's per-sample update."""

    parameter_rows: tuple[int, ...]     # the regressor row (world axis) of each parameter

    def values(self, eta: Sequence[float], eta_dot: Sequence[float],
               eta_d: Sequence[float], eta_d_dot: Sequence[float],
               eta_d_ddot: Sequence[float], theta: Sequence[float]
               ) -> tuple[list[float], list[float]]:
        """(tau in the law's frame, theta') as lists."""
        ...


@dataclass(frozen=True)
class LawGains:
    """What the controller's parameters give every law: validated K_D, Lambda, Gamma
    (the law's own length, from :meth:`Law.gamma`) and the initial estimate theta0."""

    k_d: tuple[float, ...]
    lam: tuple[float, ...]
    gamma: tuple[float, ...]
    theta0: tuple[float, ...]


class Law(Protocol):
    """A control law as the node, the simulator and the tools know it."""

    name: str                        # the ``law`` parameter's value
    summary: str                     # a few words for the ``law`` parameter's description
    param_names: tuple[str, ...]     # the estimated parameters (may be empty)
    frame: str                       # of its force: 'world' (rotated to body) or 'body'
    # the gain rule (gain_rule.py): whether the loop's rate feedback has the M Lambda
    # term of a body-frame reference-velocity law (kv = K_D + M Lambda) or not (kv = K_D)
    momentum_feedback: bool
    # Gamma presets by name ('default' among them); empty: Gamma is fixed by the law
    gamma_presets: Mapping[str, tuple[float, ...]]
    float_path: bool                 # its LawParams is a FloatLawParams
    vectorised: bool                 # auv_sim_plant.batch simulates it

    def theta_of(self, mass: Sequence[float], damping_linear: Sequence[float],
                 damping_quadratic: Sequence[float]) -> list[float]:
        """The parameter vector of a vehicle with these 4-DOF parameters."""
        ...

    def gamma(self, preset: str, custom: tuple[float, ...]) -> tuple[float, ...]:
        """Gamma for ``gamma_preset`` (``custom``: the validated ``gamma`` parameter)."""
        ...

    def build(self, gains: LawGains) -> LawParams:
        """The validated law (ValueError naming the field)."""
        ...


def preset_gamma(law: Law, preset: str, custom: tuple[float, ...]) -> tuple[float, ...]:
    """Gamma of an adaptive law: ``custom`` for 'custom', else the law's preset."""
    if preset == 'custom':
        return custom
    if preset not in law.gamma_presets:
        raise ValueError(f'gamma_preset {preset!r} does not exist for law {law.name!r}; use '
                         + ', '.join(law.gamma_presets) + ' or custom')
    return law.gamma_presets[preset]


def gains_4(k_d, lam) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """K_D and Lambda validated: 4 positive entries each."""
    return (finite_vector('k_d', k_d, 4, positive=True),
            finite_vector('lambda', lam, 4, positive=True))


# the built-in law modules, in the order of the ``law`` parameter's choices
BUILTIN = ('paper', 'slotine_li', 'pd', 'computed_torque')
LAWS: Registry[Law] = Registry('law', 'auv_adaptive_control.laws', BUILTIN)


def register_law(law: Law) -> Law:
    """Make ``law`` known by its name; a second law of the same name is refused."""
    if law.frame not in FRAMES:
        raise ValueError(f'law {law.name!r}: frame must be one of {", ".join(FRAMES)}, '
                         f'got {law.frame!r}')
    return LAWS.register(law)


def registered() -> dict[str, Law]:
    """The laws registered so far, in registration order (no discovery)."""
    return LAWS.registered()
