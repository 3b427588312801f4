"""Parameters of controller_node and the validated config they build (pure)."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping

from .adaptation import MODES as ADAPTATION_MODES
from .adaptation import AdaptationParams, projection_bounds
from .law import GAMMA_PRESETS, PAPER_K_D, PAPER_LAMBDA, PaperLawParams
from .parameters import NodeParameters, ParamSpec
from .slotine_li import SLOTINE_LI_GAMMA_RECOMMENDED, PDParams, SlotineLiParams
from .timebase import to_ns
from .topics import LOOP_RELIABILITY
from .validation import choice, finite_scalar, finite_vector

# Table 1: the vehicle the controller is told about (scaled by alpha0_fraction at start)
NOMINAL_MASS = (100.0, 109.0, 125.0, 28.8)
NOMINAL_DAMPING_LINEAR = (10.0, 0.0, 10.0, 1.8)
NOMINAL_DAMPING_QUADRATIC = (222.15, 400.18, 225.76, 11.78)

LAWS = ('paper', 'slotine-li', 'pd', 'computed-torque')
WATCHDOG_ACTIONS = ('zero', 'hold')
LAW_CLASSES = {'paper': PaperLawParams, 'slotine-li': SlotineLiParams, 'pd': PDParams,
               'computed-torque': SlotineLiParams}
GAMMA_CHOICES = ('default', 'paper', 'recommended', 'custom')
# (law, preset) -> Gamma; 'default' is the paper's printed Gamma for the paper law
GAMMAS = {('paper', 'paper'): GAMMA_PRESETS['paper'],
          ('paper', 'recommended'): GAMMA_PRESETS['recommended'],
          ('paper', 'default'): GAMMA_PRESETS['paper'],
          ('slotine-li', 'recommended'): SLOTINE_LI_GAMMA_RECOMMENDED,
          ('slotine-li', 'default'): SLOTINE_LI_GAMMA_RECOMMENDED}


@dataclass(frozen=True)
class ControllerNodeConfig:
    law_name: str
    law: Any                         # PaperLawParams | SlotineLiParams | PDParams
    adaptation: AdaptationParams
    saturation: tuple[float, ...]    # body-frame |X|, |Y|, |Z|, |N| limits; 0 = none
    stale_timeout_ns: int
    inertial_to_body: bool
    watchdog_timeout: float = 0.5
    watchdog_action: str = 'zero'
    max_speed: float = 10.0
    odom_frame_ids: tuple[str, ...] = ('odom_ned', 'odom')
    loop_reliability: str = 'reliable'


def nominal_theta(law_name: str, v: Mapping[str, Any]) -> list[float]:
    """The law's parameter vector of the nominal vehicle."""
    mass = finite_vector('nominal_mass', v['nominal_mass'], 4, positive=True)
    lin = finite_vector('nominal_damping_linear', v['nominal_damping_linear'], 4,
                        nonnegative=True)
    quad = finite_vector('nominal_damping_quadratic', v['nominal_damping_quadratic'], 4,
                         nonnegative=True)
    return LAW_CLASSES[law_name].theta_of(mass, lin, quad)


def _gamma(law_name: str, v: Mapping[str, Any]) -> tuple[float, ...]:
    preset = choice('gamma_preset', v['gamma_preset'], GAMMA_CHOICES)
    if law_name in ('pd',):
        return ()
    if law_name == 'computed-torque':
        return (0.0,) * 12
    if preset == 'custom':
        return tuple(v['gamma'])
    if (law_name, preset) not in GAMMAS:
        raise ValueError(f'gamma_preset {preset!r} does not exist for law {law_name!r}; use '
                         + ', '.join(p for (law, p) in GAMMAS if law == law_name) + ' or custom')
    return GAMMAS[(law_name, preset)]


def _build(v: Mapping[str, Any]) -> ControllerNodeConfig:
    law_name = choice('law', v['law'], LAWS)
    fraction = finite_scalar('alpha0_fraction', v['alpha0_fraction'], low=0.0)
    nominal = nominal_theta(law_name, v)
    theta0 = tuple(fraction * a for a in nominal)
    k_d, lam = tuple(v['k_d']), tuple(v['lambda'])
    if law_name == 'paper':
        law = PaperLawParams(k_d=k_d, lam=lam, gamma=_gamma(law_name, v), alpha0=theta0)
    elif law_name == 'pd':
        law = PDParams(k_d=k_d, lam=lam)
    else:
        law = SlotineLiParams(k_d=k_d, lam=lam, gamma=_gamma(law_name, v), theta0=theta0)
    low, high = projection_bounds(nominal, v['projection_bounds'])
    adaptation = AdaptationParams(mode=choice('adaptation', v['adaptation'], ADAPTATION_MODES),
                                  low=low, high=high, sigma=v['leakage_sigma'],
                                  deadzone=v['deadzone'])
    saturation = finite_vector('saturation', v['saturation'], 4, nonnegative=True)
    timeout = finite_scalar('stale_timeout', v['stale_timeout'], low=0.0, low_open=True)
    frame_ids = tuple(str(f) for f in v['odom_frame_ids'])
    if not frame_ids or not all(frame_ids):
        raise ValueError(f'odom_frame_ids must list non-empty frame ids, got {list(frame_ids)}')
    return ControllerNodeConfig(
        law_name=law_name, law=law, adaptation=adaptation, saturation=saturation,
        stale_timeout_ns=to_ns(timeout), inertial_to_body=bool(v['inertial_to_body']),
        watchdog_timeout=finite_scalar('watchdog_timeout', v['watchdog_timeout'], low=0.0,
                                       low_open=True),
        watchdog_action=choice('watchdog_action', v['watchdog_action'], WATCHDOG_ACTIONS),
        max_speed=finite_scalar('max_speed', v['max_speed'], low=0.0),
        odom_frame_ids=frame_ids,
        loop_reliability=choice('loop_reliability', v['loop_reliability'],
                                LOOP_RELIABILITY))


CONTROLLER_PARAMETERS: NodeParameters[ControllerNodeConfig] = NodeParameters(
    node_name='controller',
    specs=(
        ParamSpec('law', 'paper', 'control law: paper (Sahu & Subudhi eqs. 9-11, 37), '
                  'slotine-li (body-frame adaptive, 12 parameters), pd (K_D s only), '
                  'computed-torque (slotine-li with fixed nominal parameters)',
                  read_only=True, choices=LAWS),
        ParamSpec('gamma_preset', 'default', 'adaptation gain Gamma: default (paper law: as '
                  'printed; slotine-li: recommended), paper (printed, only semi-definite), '
                  'recommended (positive definite) or custom (the gamma parameter)',
                  choices=GAMMA_CHOICES),
        ParamSpec('gamma', list(GAMMA_PRESETS['recommended']),
                  'diagonal of Gamma for gamma_preset custom, one per estimated parameter'),
        ParamSpec('k_d', list(PAPER_K_D), 'diagonal of K_D (x, y, z, psi), > 0'),
        ParamSpec('lambda', list(PAPER_LAMBDA), 'diagonal of Lambda (x, y, z, psi), > 0'),
        ParamSpec('nominal_mass', list(NOMINAL_MASS), 'nominal m11, m22, m33, m44 (kg, '
                  'kg m^2) that alpha0_fraction scales', read_only=True),
        ParamSpec('nominal_damping_linear', list(NOMINAL_DAMPING_LINEAR),
                  'nominal linear damping Xu, Yv, Zw, Nr', read_only=True),
        ParamSpec('nominal_damping_quadratic', list(NOMINAL_DAMPING_QUADRATIC),
                  'nominal quadratic damping Xuu, Yvv, Zww, Nrr', read_only=True),
        ParamSpec('alpha0_fraction', 0.5, 'initial estimate as a fraction of the nominal '
                  'parameters', read_only=True, low=0.0, high=100.0),
        ParamSpec('adaptation', 'none', 'robust modification: none, projection (estimates '
                  'kept in projection_bounds x nominal), leakage (sigma-modification towards '
                  'the initial estimate), deadzone (no adaptation while |s| < deadzone)',
                  choices=ADAPTATION_MODES),
        ParamSpec('projection_bounds', [0.25, 2.0], 'projection: [low, high] factors of the '
                  'nominal parameters (a zero nominal is only kept >= 0)'),
        ParamSpec('leakage_sigma', 0.05, 'leakage: sigma, 1/s', low=0.0, high=100.0),
        ParamSpec('deadzone', 0.01, 'deadzone: |s| below which adaptation stops',
                  low=0.0, high=100.0),
        ParamSpec('saturation', [0.0, 0.0, 0.0, 0.0], 'body-frame wrench limits |X|, |Y|, '
                  '|Z| (N), |N| (N m); 0 = no limit. Adaptation stops on a saturated axis'),
        ParamSpec('stale_timeout', 0.5, 'odometry or reference older than this (s, node '
                  'clock) is not used: no command is published from it', low=1e-4,
                  high=60.0),
        ParamSpec('watchdog_timeout', 0.5, 'seconds (node clock: sim time in simulation) '
                  'without odometry or reference after which the watchdog trips: adaptation '
                  'frozen, watchdog_action commanded',
                  low=1e-3, high=60.0),
        ParamSpec('watchdog_action', 'zero', 'while tripped or e-stopped: zero (publish a '
                  'zero wrench) or hold (publish nothing: the driver keeps its last command)',
                  choices=WATCHDOG_ACTIONS),
        ParamSpec('loop_reliability', 'reliable', 'reliability this node\'s loop '
                  'subscriptions request: reliable, or best_effort (less CPU at high rates, '
                  'no retransmission; publishers stay reliable)', read_only=True,
                  choices=LOOP_RELIABILITY),
        ParamSpec('max_speed', 10.0, 'odometry whose position moves faster than this (m/s) '
                  'plus 1 m between samples is rejected as a jump; 0 disables the check',
                  low=0.0, high=1000.0),
        ParamSpec('odom_frame_ids', ('odom_ned', 'odom'), 'accepted world frame ids of '
                  'odometry; *_ned is NED, any other ENU (REP-103), converted on input; the '
                  'child frame *_frd is FRD, any other FLU, and the wrench is published in '
                  'the child frame\'s convention'),
        ParamSpec('inertial_to_body', True, 'rotate a world-frame law\'s force (paper, pd) '
                  'into the body frame before publishing (false: publish it as if it were '
                  'body-frame, the paper taken literally)'),
    ),
    build=_build,
)
