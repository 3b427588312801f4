"""Parameters of controller_node and the validated config they build (pure)."""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any, Iterable, Mapping

from auv_common.core.input_checks import InputLimits
from auv_common.core.parameters import NodeParameters, ParamSpec
from auv_common.core.timebase import to_ns
from auv_common.core.validation import choice, finite_scalar, finite_vector
from auv_common.core.vehicle_parameters import DAMPING_LINEAR, DAMPING_QUADRATIC, MASS

from .adaptation import MODES as ADAPTATION_MODES
from .adaptation import AdaptationParams, projection_bounds
from .gain_rule import MAX_PERIOD, gains_for_rate, rule_period_and_delay
from .laws import Law, LawGains, LawParams, all_laws, get_law, law_names
from .laws.base import PAPER_K_D, PAPER_LAMBDA, law_parameter_name
from .laws.paper import GAMMA_PRESETS

# Table 1: the vehicle the controller is told about (scaled by alpha0_fraction at start)
NOMINAL_MASS = MASS
NOMINAL_DAMPING_LINEAR = DAMPING_LINEAR
NOMINAL_DAMPING_QUADRATIC = DAMPING_QUADRATIC

WATCHDOG_ACTIONS = ('zero', 'hold')
# body-frame |X|, |Y|, |Z| (N), |N| (N m). vehicle: a few hundred newtons, what thrusters
# of a Table-1-size vehicle (about 100 kg) give. paper: more than twice the largest force
# of Cases 1 and 2 from the origin (2000 N sway, 10 kN heave, 210 N m yaw), so the
# paper's figures are reproduced without clipping.
SATURATION_PRESETS = {'vehicle': (250.0, 250.0, 250.0, 50.0),
                      'paper': (5000.0, 5000.0, 25000.0, 500.0)}
SATURATION_CHOICES = (*SATURATION_PRESETS, 'custom')
MAX_SATURATION = 1e6
MAX_K_D, MAX_LAMBDA, MAX_GAMMA = 1e5, 1e3, 1e6
# every law's Gamma presets, 'default' first, and custom (the gamma parameter)
GAMMA_CHOICES = ('default', *dict.fromkeys(p for law in all_laws() for p in law.gamma_presets
                                           if p != 'default'), 'custom')


@dataclass(frozen=True)
class ControllerNodeConfig:
    law_name: str
    law: LawParams                   # built by the law of law_name (laws/)
    adaptation: AdaptationParams
    saturation: tuple[float, ...]    # body-frame |X|, |Y|, |Z|, |N| limits, each > 0
    stale_timeout_ns: int
    inertial_to_body: bool
    watchdog_timeout: float = 0.5
    watchdog_action: str = 'zero'
    limits: InputLimits = InputLimits()
    odom_frame_ids: tuple[str, ...] = ('odom_ned', 'odom')
    reference_frame_ids: tuple[str, ...] = ('odom_ned', 'odom')
    output_timeout: float = 0.3
    max_future_ns: int = 500_000_000
    max_stamp_regression_ns: int = 100_000_000
    autostart: bool = False
    estop_listen: float = -1.0       # s; -1: from the DDS discovery settings in force
    hold_timeout: float = 0.5        # s: watchdog_action hold repeats a command this long
    activation_hold_ns: int = 5_000_000_000   # node clock: the hold of an activation
    require_recorder: bool = False
    # what the gains in force are: given, or the gain rule's for which rate (diagnostics);
    # gain_preset auto without expected_odom_rate follows the measured odometry
    gains_source: str = 'given'
    gains_follow_odometry: bool = False
    gains_await_rate: bool = False   # following the odometry, not measured yet: no command
    # what the gain rule needs to check the odometry rate against the gains: the
    # vehicle the controller is told about (nominal mass, linear damping)
    nominal_mass: tuple[float, ...] = (1.0,) * 4
    nominal_damping_linear: tuple[float, ...] = (0.0,) * 4
    nominal_damping_quadratic: tuple[float, ...] = (0.0,) * 4
    # 0: each odometry sample is answered when it arrives; > 0: commands at this rate
    # (Hz) from the newest state, predicted to the command's time if compensating
    control_rate: float = 0.0
    odom_delay_compensation: bool = True
    max_prediction: float = 0.5

    @property
    def control_period(self) -> float | None:
        return 1.0 / self.control_rate if self.control_rate > 0.0 else None


def nominal_theta(law_name: str, v: Mapping[str, Any]) -> list[float]:
    """The law's parameter vector of the nominal vehicle."""
    mass = finite_vector('nominal_mass', v['nominal_mass'], 4, positive=True)
    lin = finite_vector('nominal_damping_linear', v['nominal_damping_linear'], 4,
                        nonnegative=True)
    quad = finite_vector('nominal_damping_quadratic', v['nominal_damping_quadratic'], 4,
                         nonnegative=True)
    return get_law(law_name).theta_of(mass, lin, quad)


def _gamma(law_name: str, v: Mapping[str, Any]) -> tuple[float, ...]:
    preset = choice('gamma_preset', v['gamma_preset'], GAMMA_CHOICES)
    custom = _bounded_vector('gamma', v['gamma'], MAX_GAMMA)   # checked even when unused
    return get_law(law_name).gamma(preset, custom)


def _bounded_vector(name: str, value, high: float, size: int | None = None,
                    positive: bool = False) -> tuple[float, ...]:
    vec = finite_vector(name, value, len(value) if size is None else size,
                        positive=positive, nonnegative=not positive)
    for i, x in enumerate(vec):
        if x > high:
            raise ValueError(f'{name}[{i}] must be <= {high:g}, got {x}')
    return vec


def _frame_ids(name: str, value) -> tuple[str, ...]:
    ids = tuple(str(f) for f in value)
    if not ids or not all(ids):
        raise ValueError(f'{name} must list non-empty frame ids, got {list(ids)}')
    return ids


def _saturation(v: Mapping[str, Any]) -> tuple[float, ...]:
    preset = choice('saturation_preset', v['saturation_preset'], SATURATION_CHOICES)
    # checked whatever the preset: a bad value is refused, not kept for later
    custom = _bounded_vector('saturation', v['saturation'], MAX_SATURATION, 4, positive=True)
    return custom if preset == 'custom' else SATURATION_PRESETS[preset]


def _scalar(v: Mapping[str, Any], name: str, low: float, high: float,
            low_open: bool = False) -> float:
    return finite_scalar(name, v[name], low=low, high=high, low_open=low_open)


def build_for_measured_rate(v: Mapping[str, Any], period: float,
                            delay: float) -> ControllerNodeConfig:
    """The config of ``v`` with gain_preset auto's gains for odometry measured every
    ``period`` s, ``delay`` s late (what the node does while it follows the odometry);
    ValueError if no gains converge there."""
    return _build(v, (period, delay))


def _build(v: Mapping[str, Any], measured: tuple[float, float] | None = None
           ) -> ControllerNodeConfig:
    law_name = choice('law', v['law'], law_names())
    fraction = finite_scalar('alpha0_fraction', v['alpha0_fraction'], low=0.0)
    nominal = nominal_theta(law_name, v)
    theta0 = tuple(fraction * a for a in nominal)
    k_d = _bounded_vector('k_d', v['k_d'], MAX_K_D, 4, positive=True)
    lam = _bounded_vector('lambda', v['lambda'], MAX_LAMBDA, 4, positive=True)
    mass = finite_vector('nominal_mass', v['nominal_mass'], 4, positive=True)
    damping = finite_vector('nominal_damping_linear', v['nominal_damping_linear'], 4)
    quadratic = finite_vector('nominal_damping_quadratic', v['nominal_damping_quadratic'], 4,
                              nonnegative=True)
    output_timeout = _scalar(v, 'output_timeout', 0.05, 5.0)
    control_rate = _control_rate(v, output_timeout)
    max_prediction = _scalar(v, 'max_prediction', 0.0, MAX_PREDICTION, low_open=True)
    gains = _gains(law_name, v, k_d, lam, mass, damping, control_rate, max_prediction,
                   measured)
    k_d, lam = gains.k_d, gains.lam
    law = get_law(law_name).build(LawGains(k_d=k_d, lam=lam, gamma=_gamma(law_name, v),
                                           theta0=theta0,
                                           parameters=law_parameter_values(law_name, v)))
    low, high = projection_bounds(nominal, v['projection_bounds'])
    adaptation = AdaptationParams(mode=choice('adaptation', v['adaptation'], ADAPTATION_MODES),
                                  low=low, high=high, sigma=v['leakage_sigma'],
                                  deadzone=v['deadzone'])
    timeout = finite_scalar('stale_timeout', v['stale_timeout'], low=0.0, low_open=True)
    limits = InputLimits(**{name: _scalar(v, name, 0.0, high, low_open=True)
                            for name, high in {**INPUT_LIMIT_MAXIMA,
                                               **ADMISSION_LIMIT_MAXIMA}.items()})
    return ControllerNodeConfig(
        law_name=law_name, law=law, adaptation=adaptation, saturation=_saturation(v),
        stale_timeout_ns=to_ns(timeout), inertial_to_body=bool(v['inertial_to_body']),
        watchdog_timeout=_scalar(v, 'watchdog_timeout', 0.0, 60.0, low_open=True),
        watchdog_action=choice('watchdog_action', v['watchdog_action'], WATCHDOG_ACTIONS),
        limits=limits,
        odom_frame_ids=_frame_ids('odom_frame_ids', v['odom_frame_ids']),
        reference_frame_ids=_frame_ids('reference_frame_ids', v['reference_frame_ids']),
        output_timeout=output_timeout,
        max_future_ns=to_ns(_scalar(v, 'max_future', 0.0, 60.0)),
        max_stamp_regression_ns=to_ns(_scalar(v, 'max_stamp_regression', 0.0, 60.0,
                                              low_open=True)),
        autostart=bool(v['autostart']),
        estop_listen=_estop_listen(v),
        hold_timeout=_scalar(v, 'hold_timeout', 0.0, MAX_HOLD_TIMEOUT, low_open=True),
        activation_hold_ns=to_ns(_scalar(v, 'activation_hold', 0.0, MAX_ACTIVATION_HOLD)),
        require_recorder=bool(v['require_recorder']),
        gains_source=gains.source, gains_follow_odometry=gains.follow_odometry,
        gains_await_rate=gains.await_rate,
        nominal_mass=mass, nominal_damping_linear=damping,
        nominal_damping_quadratic=quadratic, control_rate=control_rate,
        odom_delay_compensation=bool(v['odom_delay_compensation']),
        max_prediction=max_prediction)


def _control_rate(v: Mapping[str, Any], output_timeout: float) -> float:
    rate = _scalar(v, 'control_rate', 0.0, MAX_CONTROL_RATE)
    if 0.0 < rate and 1.0 / rate >= output_timeout:
        raise ValueError(f'control_rate {rate:g} Hz commands every {1.0 / rate:.3g} s, not '
                         f'faster than output_timeout {output_timeout:g} s: the supervisor '
                         'would go STALE between commands; raise the rate or output_timeout')
    return rate


def _estop_listen(v: Mapping[str, Any]) -> float:
    value = finite_scalar('estop_listen', v['estop_listen'], low=-1.0, high=10.0)
    if value < 0.0 and value != -1.0:
        raise ValueError(f'estop_listen must be -1 (from the DDS discovery settings) or '
                         f'between 0 and 10 s, got {value}')
    return value


@dataclass(frozen=True)
class _Gains:
    k_d: tuple[float, ...]
    lam: tuple[float, ...]
    source: str = 'given'
    follow_odometry: bool = False
    await_rate: bool = False


def _gains(law_name: str, v: Mapping[str, Any], k_d, lam, mass, damping,
           control_rate: float, max_prediction: float,
           measured: tuple[float, float] | None) -> _Gains:
    """K_D and Lambda in force. gain_preset auto: the gain rule's, from the default gains,
    for the controller's rate (its control rate and the odometry's: the expected one, or
    else the one ``measured``, MEASURED_SLACK longer) and the delay left after
    prediction; none until it is measured. k_d or lambda given other than the defaults
    win over it."""
    if choice('gain_preset', v['gain_preset'], GAIN_PRESETS) != 'auto':
        return _Gains(k_d, lam)
    if (k_d, lam) != (tuple(PAPER_K_D), tuple(PAPER_LAMBDA)):
        return _Gains(k_d, lam, 'given (k_d and lambda given win over gain_preset auto)')
    rate = _scalar(v, 'expected_odom_rate', 0.0, MAX_EXPECTED_RATE)
    delay = _scalar(v, 'expected_odom_delay', 0.0, MAX_PERIOD)
    compensation = bool(v['odom_delay_compensation'])
    follow = rate == 0.0
    if follow and measured is None:
        return _Gains(k_d, lam, 'gain rule: waiting for the odometry rate to be measured',
                      follow_odometry=True, await_rate=True)
    if follow:
        # for a sensor a little slower and later than measured: its jitter keeps the
        # margins (the gains are not changed while commanding)
        period, delay = (x * (1.0 + MEASURED_SLACK) for x in measured)
        what = (f'measured odometry at {1.0 / measured[0]:.3g} Hz, {measured[1]:.3g} s late '
                f'(+{MEASURED_SLACK:.0%})')
    else:
        period = 1.0 / rate
        what = f'expected odometry at {rate:g} Hz, {delay:g} s late'
    control_period = 1.0 / control_rate if control_rate else None
    rule_period, left = rule_period_and_delay(period, delay, control_period, compensation,
                                              max_prediction)
    k_d, lam = gains_for_rate(law_name, rule_period, left, mass, k_d, lam, damping)
    return _Gains(k_d, lam, f'gain rule for {what}', follow_odometry=follow)


GAIN_PRESETS = ('default', 'auto')
MAX_EXPECTED_RATE = 1e4         # Hz
MAX_CONTROL_RATE = 1e3          # Hz: a Python timer is not steadier than about 1 ms
MAX_PREDICTION = 2.0            # s: beyond this a model of a vehicle predicts nothing useful
MAX_HOLD_TIMEOUT = 0.9          # s: a held command ends within a second of the last one
MAX_ACTIVATION_HOLD = 60.0      # s
MEASURED_SLACK = 0.2            # auto gains are for a period and delay this much longer


# upper bounds of the input plausibility parameters (each must be > 0)
INPUT_LIMIT_MAXIMA = {'max_speed': 1000.0, 'max_yaw_rate': 100.0, 'max_acceleration': 1e4,
                      'max_position_jump': 1e4, 'max_distance': 1e7}
# the navigation and reference checks of admission.py, each > 0 and at most this (a
# roll or pitch bound beyond 1.2 rad would let a ZYX heading near its singularity through)
ADMISSION_LIMIT_MAXIMA = {'max_roll_pitch': 1.2, 'max_yaw_acceleration': 1e4,
                          'max_heading_jump': 3.2, 'max_velocity_mismatch': 100.0,
                          'max_position_step': 1e4, 'max_heading_step': 3.2,
                          'max_reference_step': 1e4}
ADMISSION_PARAMETERS = (
    ParamSpec('max_roll_pitch', 0.5, 'odometry (and a reference) with roll or pitch beyond '
              'this (rad) is not followed: the 4-DOF laws take the vehicle as level; zero '
              'wrench (NAVIGATION) until it is within it again', low=1e-3,
              high=ADMISSION_LIMIT_MAXIMA['max_roll_pitch']),
    ParamSpec('max_heading_jump', 0.3, 'odometry whose heading is further than this (rad) '
              'from where its own yaw rates put it is a jump, and so is a reference heading '
              'that far from its rate or from the window before: not followed',
              low=1e-3, high=ADMISSION_LIMIT_MAXIMA['max_heading_jump']),
    ParamSpec('max_velocity_mismatch', 1.0, 'odometry position drifting from its own '
              'velocity faster than this (m/s) reaches max_position_jump from its track and '
              'is a jump (the track follows the odometry with time constant '
              'max_position_jump / this)', low=1e-3,
              high=ADMISSION_LIMIT_MAXIMA['max_velocity_mismatch']),
    ParamSpec('max_position_step', 0.25, 'odometry that moved further than this (m) '
              'from the sample before, beyond what their velocities say, is a jump (each '
              'step of a solution that chatters or creeps): not followed', low=1e-3,
              high=ADMISSION_LIMIT_MAXIMA['max_position_step']),
    ParamSpec('max_heading_step', 0.1, 'as max_position_step, for the heading (rad, beyond '
              'what the yaw rates say)', low=1e-3,
              high=ADMISSION_LIMIT_MAXIMA['max_heading_step']),
    ParamSpec('max_yaw_acceleration', 10.0, 'a reference yaw acceleration beyond this '
              '(rad/s^2) is rejected', low=1e-3,
              high=ADMISSION_LIMIT_MAXIMA['max_yaw_acceleration']),
    ParamSpec('max_reference_step', 0.25, 'a reference window whose points move further '
              'than their velocities say by more than this (m), or that is further than '
              'this from the window in use at the same time, is rejected', low=1e-3,
              high=ADMISSION_LIMIT_MAXIMA['max_reference_step']),
)
CONTROLLER_PARAMETERS: NodeParameters[ControllerNodeConfig] = NodeParameters(
    node_name='controller',
    specs=(
        ParamSpec('law', 'paper', 'control law: ' + ', '.join(
                  f'{law.name} ({law.summary})' for law in all_laws()),
                  read_only=True, choices=law_names()),
        ParamSpec('gamma_preset', 'default', 'adaptation gain Gamma: default (paper law: as '
                  'printed; slotine-li: recommended), paper (printed, only semi-definite), '
                  'recommended (positive definite) or custom (the gamma parameter)',
                  choices=GAMMA_CHOICES),
        ParamSpec('gamma', list(GAMMA_PRESETS['recommended']),
                  'diagonal of Gamma in force, one per estimated parameter, >= 0, <= '
                  f'{MAX_GAMMA:g}; given alone it makes gamma_preset custom'),
        ParamSpec('k_d', list(PAPER_K_D),
                  f'diagonal of K_D in force (x, y, z, psi), > 0, <= {MAX_K_D:g}; given alone '
                  'it makes gain_preset default'),
        ParamSpec('lambda', list(PAPER_LAMBDA),
                  f'diagonal of Lambda in force (x, y, z, psi), > 0, <= {MAX_LAMBDA:g}; given '
                  'alone it makes gain_preset default'),
        ParamSpec('gain_preset', 'default', 'default: k_d and lambda as given; auto: the gain '
                  'rule\'s (docs/sensor-rates.md) from the default gains, for the control rate, '
                  'expected_odom_rate, or else the odometry rate and delay measured while it '
                  'arrives (changed only while not commanding); k_d or lambda given win. '
                  'k_d and lambda show the gains in force', choices=GAIN_PRESETS),
        ParamSpec('expected_odom_rate', 0.0, 'odometry rate (Hz) gain_preset auto chooses the '
                  'gains for; 0: the measured rate', low=0.0, high=MAX_EXPECTED_RATE),
        ParamSpec('expected_odom_delay', 0.0, 'odometry delay (s) gain_preset auto chooses '
                  'the gains for with expected_odom_rate', low=0.0, high=MAX_PERIOD),
        ParamSpec('control_rate', 0.0, 'commands per second (Hz, node clock) computed from '
                  'the newest odometry state, stamped with their own time; 0: each odometry '
                  'sample is answered when it arrives, stamped with its time. gain_preset '
                  'auto then chooses the gains for this rate. Must be faster than '
                  '1 / output_timeout', read_only=True, low=0.0, high=MAX_CONTROL_RATE),
        ParamSpec('odom_delay_compensation', True, 'with control_rate: predict the newest '
                  'state from its stamp to the time of each command through the nominal '
                  'model under the wrench commanded meanwhile (false: use it as it is)'),
        ParamSpec('max_prediction', 0.5, 'longest prediction (s) of odom_delay_compensation; '
                  'a state older than this is predicted this far only', low=0.0,
                  high=MAX_PREDICTION),
        ParamSpec('nominal_mass', list(NOMINAL_MASS), 'nominal m11, m22, m33, m44 (kg, '
                  'kg m^2) that alpha0_fraction scales', read_only=True),
        ParamSpec('nominal_damping_linear', list(NOMINAL_DAMPING_LINEAR),
                  'nominal linear damping Xu, Yv, Zw, Nr', read_only=True),
        ParamSpec('nominal_damping_quadratic', list(NOMINAL_DAMPING_QUADRATIC),
                  'nominal quadratic damping Xuu, Yvv, Zww, Nrr', read_only=True),
        ParamSpec('alpha0_fraction', 0.5, 'initial estimate as a fraction of the nominal '
                  'parameters', read_only=True, low=0.0, high=100.0),
        ParamSpec('adaptation', 'projection', 'robust modification: projection (default: '
                  'estimates kept in projection_bounds x nominal, masses > 0, damping >= 0), '
                  'none (the paper\'s law as printed, for its reproduction), leakage '
                  '(sigma-modification towards the initial estimate), deadzone (no '
                  'adaptation while |s| < deadzone)', choices=ADAPTATION_MODES),
        ParamSpec('projection_bounds', [0.25, 2.0], 'projection: [low, high] factors of the '
                  'nominal parameters (a zero nominal is only kept >= 0)'),
        ParamSpec('leakage_sigma', 0.05, 'leakage: sigma, 1/s', low=0.0, high=100.0),
        ParamSpec('deadzone', 0.01, 'deadzone: |s| below which adaptation stops',
                  low=0.0, high=100.0),
        ParamSpec('saturation_preset', 'vehicle', 'wrench limits always applied: vehicle '
                  f'({list(SATURATION_PRESETS["vehicle"])}), paper (large enough to reproduce '
                  f'the paper\'s figures unclipped: {list(SATURATION_PRESETS["paper"])}) or '
                  'custom (the saturation parameter)', choices=SATURATION_CHOICES),
        ParamSpec('saturation', list(SATURATION_PRESETS['vehicle']), 'body-frame wrench '
                  'limits in force |X|, |Y|, |Z| (N), |N| (N m), each > 0 and <= '
                  f'{MAX_SATURATION:g}; given alone it makes saturation_preset custom. '
                  'Adaptation stops on a saturated axis. Raising it (or a gain) while the '
                  'lifecycle is active is refused'),
        ParamSpec('stale_timeout', 0.5, 'odometry or reference older than this (s, node '
                  'clock) is not used: no command is published from it', low=1e-4,
                  high=60.0),
        ParamSpec('watchdog_timeout', 0.5, 'seconds (timeout clock: steady, or sim time '
                  'in simulation) without accepted odometry or reference after which the '
                  'state is STALE: adaptation frozen, the safe output published',
                  low=1e-3, high=60.0),
        ParamSpec('watchdog_action', 'zero', 'safe output while STALE: zero (a zero wrench) '
                  'or hold (the last command again, with its own stamp, for hold_timeout, '
                  'then zero); every other state that is not ACTIVE, ESTOP included, '
                  'publishes zero', choices=WATCHDOG_ACTIONS),
        ParamSpec('hold_timeout', 0.5, 'watchdog_action hold: how long (s, timeout clock) '
                  'after the last command it is repeated', low=0.01, high=MAX_HOLD_TIMEOUT),
        ParamSpec('activation_hold', 5.0, 'an activation while odometry flows holds the '
                  'pose of the first sample after it, at rest, until a reference window is '
                  'accepted, for this long at most (s, node clock); then, with no reference, '
                  'nothing is commanded (STALE). 0: no command before a reference',
                  low=0.0, high=MAX_ACTIVATION_HOLD),
        ParamSpec('max_speed', 10.0, 'odometry or reference faster than this (m/s, '
                  '|linear velocity|) is rejected',
                  low=1e-3, high=INPUT_LIMIT_MAXIMA['max_speed']),
        ParamSpec('max_yaw_rate', 5.0, 'odometry or reference turning faster than this '
                  '(rad/s, |angular velocity|) is rejected', low=1e-3,
                  high=INPUT_LIMIT_MAXIMA['max_yaw_rate']),
        ParamSpec('max_acceleration', 100.0, 'reference acceleration, or odometry velocity '
                  'change between samples / dt, beyond this (m/s^2) is rejected',
                  low=1e-3, high=INPUT_LIMIT_MAXIMA['max_acceleration']),
        ParamSpec('max_position_jump', 1.0, 'odometry whose position is further than this '
                  '(m) from where its own velocity puts it is a jump: not followed (zero '
                  'wrench, NAVIGATION) until it agrees again or ~/accept_navigation',
                  low=1e-3, high=INPUT_LIMIT_MAXIMA['max_position_jump']),
        ParamSpec('max_distance', 10_000.0, 'odometry or reference position farther than '
                  'this (m) from the origin is rejected', low=1e-3,
                  high=INPUT_LIMIT_MAXIMA['max_distance']),
        ParamSpec('max_future', 0.5, 'odometry or a reference window stamped further '
                  'ahead of the node clock than this (s) is rejected (clock skew); must '
                  'cover a lockstep plant\'s clock lag of clock_every x dt', low=0.0,
                  high=60.0),
        ParamSpec('max_stamp_regression', 0.1, 'odometry stamps going back by more than '
                  'this (s) while the source is live mean a second source: CONFLICT; less '
                  'is dropped as out of order', low=1e-6, high=60.0),
        ParamSpec('output_timeout', 0.3, 'while active, no command out for this long (s, '
                  'timeout clock) makes the state STALE with the reason, and the safe '
                  'output starts', low=0.05, high=5.0),
        ParamSpec('autostart', False, 'configure and activate the lifecycle node at start '
                  '(simulation); on a vehicle leave false and activate with ros2 lifecycle',
                  read_only=True),
        ParamSpec('estop_listen', -1.0, 'no law command during this long (s, steady clock) '
                  'after the node starts, then not before the e-stop subscription has matched '
                  'every latched publisher listed and heard it, so that an e-stop latched '
                  'before it started (transient local) wins over the first command; -1: the '
                  'DDS participants\' announcement period plus a margin (1 s with the '
                  'project\'s Fast DDS profile, 3.5 s without)', read_only=True, low=-1.0,
                  high=10.0),
        ParamSpec('require_recorder', False, 'no law command before a recorder (a node named '
                  'recorder or rosbag2_recorder) has matched cmd_wrench: set when recording, '
                  'so the bag holds every command (commands are volatile)'),
        ParamSpec('odom_frame_ids', ('odom_ned', 'odom'), 'accepted world frame ids of '
                  'odometry; *_ned is NED, any other ENU (REP-103), converted on input; the '
                  'child frame *_frd is FRD, any other FLU, and the wrench is published in '
                  'the child frame\'s convention'),
        ParamSpec('reference_frame_ids', ('odom_ned', 'odom'), 'accepted frame ids of the '
                  'reference window (the world frame it is expressed in): *_ned is NED, any '
                  'other ENU (REP-103), converted on input'),
        ParamSpec('inertial_to_body', True, 'rotate a world-frame law\'s force (paper, pd) '
                  'into the body frame before publishing (false: publish it as if it were '
                  'body-frame, the paper taken literally)'),
        *ADMISSION_PARAMETERS,
    ),
    build=_build,
    shown=lambda config: shown_values(config),
    implied=lambda given, shown, changes: implied_values(given, shown, changes),
)


# --- values in force, and what a change implies ------------------------------------------
# each value parameter a preset decides: (its preset, the preset's choice "as given")
PRESET_OF = {'gamma': ('gamma_preset', 'custom'),
             'saturation': ('saturation_preset', 'custom'),
             'k_d': ('gain_preset', 'default'), 'lambda': ('gain_preset', 'default')}


def shown_values(config: ControllerNodeConfig) -> dict[str, list[float]]:
    """The value parameters as ``config`` has them in force (after its presets)."""
    return {'gamma': list(config.law.gamma), 'saturation': list(config.saturation),
            'k_d': list(config.law.k_d), 'lambda': list(config.law.lam)}


def implied_values(given: Mapping[str, Any], shown: Mapping[str, Any],
                   changes: Mapping[str, Any]) -> dict[str, Any]:
    """What a change of the controller's parameters implies: a value given alone, other
    than the one in force, makes its preset "as given" (explicit values win); a preset
    made "as given" keeps the values in force that the change does not give; gain_preset
    auto given alone starts from the default gains."""
    out: dict[str, Any] = {}
    for name, (preset, as_given) in PRESET_OF.items():
        if (name in changes and preset not in changes and given[preset] != as_given
                and changes[name] != shown.get(name)):
            out[preset] = as_given
    merged = {**changes, **out}
    for name, (preset, as_given) in PRESET_OF.items():
        if merged.get(preset) == as_given and given[preset] != as_given and name not in changes:
            out[name] = shown[name]
    if changes.get('gain_preset') == 'auto' and given['gain_preset'] != 'auto':
        for name, default in (('k_d', PAPER_K_D), ('lambda', PAPER_LAMBDA)):
            if name not in changes:
                out[name] = list(default)
    return out


# ---------------------------------------------------------------------------------------
# The laws' own parameters (laws/base.py, Law.parameters): the controller declares each
# law's as <law>.<name> (law_parameter_name), checks every one against the range its law
# declares, whichever law runs, and hands the running law's values to its build
# (LawGains.parameters), which validates them as a whole.

def law_parameter_specs(laws: Iterable[Law]) -> tuple[ParamSpec, ...]:
    """The controller's specs of the laws' own parameters, under their controller
    names."""
    return tuple(dataclasses.replace(spec, name=law_parameter_name(law.name, spec.name),
                                     description=f'{law.name} law: {spec.description}')
                 for law in laws for spec in law.parameters)


def law_parameter_values(law_name: str, v: Mapping[str, Any]) -> dict[str, Any]:
    """The values of law ``law_name``'s own parameters by their names in the law, after
    every law's declared in ``v`` is checked against its declared range (a law
    registered after the controller's specs were made gets its defaults)."""
    for spec in law_parameter_specs(all_laws()):
        numeric = isinstance(spec.default, (int, float)) and not isinstance(spec.default, bool)
        if spec.name in v and numeric:
            finite_scalar(spec.name, v[spec.name], low=spec.low, high=spec.high)
    return {spec.name: v.get(law_parameter_name(law_name, spec.name), spec.default)
            for spec in get_law(law_name).parameters}


CONTROLLER_PARAMETERS = dataclasses.replace(
    CONTROLLER_PARAMETERS,
    specs=(*CONTROLLER_PARAMETERS.specs, *law_parameter_specs(all_laws())))
