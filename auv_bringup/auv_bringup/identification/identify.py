"""A dive's model identified (pure numpy): the ACTIVE time split into a part to fit and a
held-out part to validate on, the filtered equations solved (estimation.py) with the
command delay that explains them best, each parameter's excitation said
(excitation.py), and the identified model simulated under the recorded wrench over the
held-out part, compared with the measured body velocities."""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from auv_common.core.validation import choice, finite_scalar

from .estimation import (
    Dive,
    ScaledSystem,
    Solution,
    axis_weights,
    best_delay,
    equation_times,
    filtered_wrench,
    parameter_names,
    regressor,
)
from .excitation import AxisMotion, ParameterExcitation, assess
from .filtering import derivative_noise_gain
from .model import VELOCITIES, BodyModel, simulate_twist, velocity_fit_percent

MIN_EQUATIONS_PER_PARAMETER = 8
CORIOLIS = ('auto', 'body', 'none')
# auto: the uncoupled model is taken when it leaves less than this share of the body
# model's residual (a real vehicle has the Coriolis terms: the data must say otherwise)
UNCOUPLED_RESIDUAL_RATIO = 0.5
MIN_HOLDOUT_SPAN_S = 2.0        # a held-out piece shorter than this is not simulated
FIT_TARGET_PERCENT = 90.0       # what the report asks of every axis before trusting it
TOP_SPEED_QUANTILE = 0.95       # a dive's typical top speed: this quantile of |nu|
NOISE_FLOOR = 1e-9              # m/s, rad/s: noise-free data count as this noisy


@dataclass(frozen=True)
class Settings:
    """How a dive is identified: kernel half-width (s), spacing of the equations (s,
    default a quarter of the half-width), a bias per axis or not, the share of ACTIVE
    time held out for validation, the command delay (s; None: estimated within
    [0, max_delay] on a grid of delay_step), and the Coriolis terms (body: the body
    model's; none: axes that do not couple; auto: the body model's unless the data
    clearly say the axes do not couple)."""

    half_width: float = 1.0
    stride: float | None = None
    bias: bool = False
    holdout: float = 0.25
    delay: float | None = None
    max_delay: float = 0.5
    delay_step: float = 0.002
    coriolis: str = 'auto'

    def __post_init__(self) -> None:
        choice('coriolis', self.coriolis, CORIOLIS)
        finite_scalar('smoothing', self.half_width, low=0.05, high=60.0)
        if self.stride is not None:
            finite_scalar('stride', self.stride, low=1e-3, high=self.half_width * 2.0)
        finite_scalar('holdout', self.holdout, low=0.0, high=0.9)
        if self.delay is not None:
            finite_scalar('delay', self.delay, low=0.0, high=5.0)
        finite_scalar('max_delay', self.max_delay, low=0.0, high=5.0)
        finite_scalar('delay_step', self.delay_step, low=1e-4, low_open=False, high=1.0)

    @property
    def spacing(self) -> float:
        return self.stride if self.stride is not None else self.half_width / 4.0

    @property
    def lags(self) -> int:
        """Equations apart whose errors share samples: the kernel's whole width."""
        return int(math.ceil(2.0 * self.half_width / self.spacing))


@dataclass
class Validation:
    """The identified model simulated over the held-out spans: times, measured and
    simulated body twist, and the fit per velocity (None: not moving, or nothing held
    out)."""

    t: np.ndarray
    measured: np.ndarray
    simulated: np.ndarray
    fit_percent: dict[str, float | None]
    spans: list[tuple[float, float]]


@dataclass
class Identification:
    names: tuple[str, ...]
    solution: Solution
    excitation: dict[str, ParameterExcitation]
    validation: Validation
    delay_s: float
    delay_estimated: bool
    settings: Settings
    training_spans: list[tuple[float, float]]
    motion: list[AxisMotion]
    equation_times: np.ndarray
    equations: int
    regressor: np.ndarray = field(repr=False)
    wrench: np.ndarray = field(repr=False)
    coriolis: str = 'body'                       # 'body' or 'none': the model fitted
    # auto: the uncoupled model's residual over the body model's (None: not compared)
    uncoupled_residual_ratio: float | None = None

    @property
    def values(self) -> dict[str, float]:
        return dict(zip(self.names, self.solution.values.tolist()))

    @property
    def std(self) -> dict[str, float | None]:
        return {n: (float(s) if np.isfinite(s) else None)
                for n, s in zip(self.names, self.solution.std)}

    @property
    def trusted(self) -> bool:
        """Every parameter good and every moving axis fitted to FIT_TARGET_PERCENT."""
        fits = [v for v in self.validation.fit_percent.values() if v is not None]
        return (all(e.status == 'good' for e in self.excitation.values()) and bool(fits)
                and all(v >= FIT_TARGET_PERCENT for v in fits))

    def model(self, fallback: BodyModel | None = None
              ) -> tuple[BodyModel, list[str], list[str]]:
        """The identified model, the parameters taken from ``fallback`` instead (one the
        data do not determine, or a mass that is not positive) and those clipped at zero
        (a damping estimated below zero)."""
        values, kept, clipped = self.values, [], []
        for name, value in list(values.items()):
            undetermined = (self.excitation[name].status == 'not_excited'
                            or not np.isfinite(value))
            if undetermined or (name.startswith(('mass', 'inertia')) and value <= 0.0):
                values[name] = _fallback_value(name, fallback)
                kept.append(name)
            elif name.startswith(('linear', 'quadratic')) and value < 0.0:
                values[name] = 0.0
                clipped.append(name)
        return BodyModel.from_values(values), kept, clipped


def _fallback_value(name: str, fallback: BodyModel | None) -> float:
    if fallback is not None:
        return fallback.value(name)
    if name.startswith(('mass', 'inertia')):
        raise ValueError(f'{name} is not determined by the data and no nominal model was '
                         'given to take it from')
    return 0.0


def noise_level(nu: np.ndarray) -> np.ndarray:
    """Per axis the measurement noise of the twist samples ``nu`` (n, 4), from their
    second differences (robust: the median absolute deviation), which white noise of
    standard deviation s gives a standard deviation of sqrt(6) s."""
    if len(nu) < 3:
        return np.full(4, np.inf)
    d2 = nu[2:] - 2.0 * nu[1:-1] + nu[:-2]
    mad = np.median(np.abs(d2 - np.median(d2, axis=0)), axis=0)
    return 1.4826 * mad / np.sqrt(6.0)


def axis_motion(dive: Dive, spans: list[tuple[float, float]], accel: np.ndarray,
                half_width: float) -> list[AxisMotion]:
    """How each axis moved over the samples in ``spans``; ``accel`` (m, 4) the filtered
    accelerations of the equations."""
    inside = np.zeros(len(dive.t), dtype=bool)
    for a, b in spans:
        inside |= (dive.t >= a) & (dive.t <= b)
    nu = dive.nu[inside]
    if len(nu) < 3:
        return [AxisMotion(0.0, 0.0, 0.0, 0.0)] * 4
    speed = np.abs(nu)
    top = np.quantile(speed, TOP_SPEED_QUANTILE, axis=0)
    noise = np.maximum(noise_level(nu), NOISE_FLOOR)
    spacing = float(np.median(np.diff(dive.t[inside])))
    accel_noise = noise * derivative_noise_gain(half_width, spacing)
    accel_rms = np.sqrt(np.mean(accel ** 2, axis=0)) if len(accel) else np.zeros(4)
    return [AxisMotion(top_speed=float(top[a]),
                       speed_spread=float(np.std(speed[:, a]) / top[a]) if top[a] > 0.0
                       else 0.0,
                       velocity_snr=float(np.std(nu[:, a]) / noise[a]),
                       acceleration_snr=float(accel_rms[a] / accel_noise[a]))
            for a in range(4)]


def split_time(spans: tuple[tuple[float, float], ...], holdout: float) -> float:
    """The time after which ``holdout`` of the ACTIVE time lies."""
    total = sum(b - a for a, b in spans)
    left = holdout * total
    for a, b in reversed(spans):
        if b - a >= left:
            return b - left
        left -= b - a
    return spans[0][0] if spans else 0.0


def _clip(spans, after: float = -np.inf, until: float = np.inf) -> list[tuple[float, float]]:
    out = []
    for a, b in spans:
        a, b = max(a, after), min(b, until)
        if b > a:
            out.append((float(a), float(b)))
    return out


def identify(dive: Dive, settings: Settings = Settings()) -> Identification:
    """Identify the body model from ``dive``; ValueError (one line) when the data are too
    few."""
    if len(dive.t) < 2 or len(dive.t_cmd) < 2:
        raise ValueError('too few samples: the dive needs odometry and commands in ACTIVE '
                         'time')
    names = parameter_names(settings.bias)
    spans = tuple(_clip(dive.spans, dive.t[0], dive.t[-1]))
    split = split_time(spans, settings.holdout) if settings.holdout > 0.0 else np.inf
    max_delay = settings.max_delay if settings.delay is None else settings.delay
    at, span = equation_times(Dive(dive.t, dive.eta, dive.nu, dive.t_cmd, dive.tau, spans),
                              settings.half_width, settings.spacing, max_delay, until=split)
    needed = MIN_EQUATIONS_PER_PARAMETER * len(names)
    if len(at) < needed:
        active = sum(b - a for a, b in spans)
        raise ValueError(f'too little data: {active:.1f} s of ACTIVE time with odometry and '
                         f'commands give {len(at)} equations to fit, {needed} are needed '
                         f'(record a longer dive: docs/identification.md)')

    def wrench_at(delay: float) -> np.ndarray:
        return filtered_wrench(dive, at, settings.half_width, delay)

    fits = {c: _fit(dive, at, span, settings, c == 'body', wrench_at)
            for c in (('body', 'none') if settings.coriolis == 'auto'
                      else (settings.coriolis,))}
    # the body model's Coriolis terms unless the data say clearly that the axes do not
    # couple (an uncoupled model explains them with a fraction of the residual)
    ratio = (fits['none'].cost / fits['body'].cost if len(fits) == 2 and fits['body'].cost > 0
             else None)
    coriolis = ('none' if ratio is not None and ratio < UNCOUPLED_RESIDUAL_RATIO
                else next(iter(fits)))
    chosen = fits[coriolis]
    x, y, solution, delay = chosen.x, chosen.y, chosen.solution, chosen.delay
    training = _clip(spans, until=split)
    motion = axis_motion(dive, training, np.stack([x[:, a, a] for a in range(4)], axis=1),
                         settings.half_width)
    return Identification(
        names=names, solution=solution, excitation=assess(solution, names, y, motion),
        validation=validate(dive, dict(zip(names, solution.values.tolist())), delay,
                            coriolis == 'body', _clip(spans, after=split)),
        delay_s=float(delay), delay_estimated=settings.delay is None, settings=settings,
        training_spans=training, motion=motion, equation_times=at, equations=len(at),
        regressor=x, wrench=y, coriolis=coriolis, uncoupled_residual_ratio=ratio)


@dataclass
class _Fit:
    x: np.ndarray
    y: np.ndarray
    solution: Solution
    delay: float
    cost: float         # relative_residual of the solution


def _fit(dive: Dive, at: np.ndarray, span: np.ndarray, settings: Settings, coriolis: bool,
         wrench_at) -> _Fit:
    """The least-squares fit of one model (with or without the Coriolis terms): the
    command delay (given, or the one that explains the data best) and the solution."""
    x = regressor(dive, at, settings.half_width, settings.bias, coriolis)
    delay = settings.delay
    if delay is None:
        weights = axis_weights(x, wrench_at(0.0), span, settings.lags)
        delay = best_delay(ScaledSystem(x, weights), wrench_at, settings.max_delay,
                           settings.delay_step)
        delay = min(max(delay, 0.0), settings.max_delay)
    y = wrench_at(delay)
    weights = axis_weights(x, y, span, settings.lags)
    solution = ScaledSystem(x, weights).solve(y, span, settings.lags)
    return _Fit(x, y, solution, float(delay), relative_residual(solution.residual, y))


def relative_residual(residual: np.ndarray, y: np.ndarray) -> float:
    """sum over the axes of (|residual| / |filtered wrench|)^2: what a model leaves
    unexplained, comparable between models (each axis against its own force)."""
    norms = np.linalg.norm(y, axis=0)
    share = np.linalg.norm(residual, axis=0) / np.where(norms > 0.0, norms, 1.0)
    return float(np.sum(share ** 2))


def validate(dive: Dive, identified: dict[str, float], delay: float, coriolis: bool,
             spans: list[tuple[float, float]]) -> Validation:
    """The ``identified`` model (a parameter the data do not determine at zero, damping
    clipped at zero) simulated from the measured state at the start of each held-out
    span under the recorded wrench acting ``delay`` s after its stamps."""
    values = {n: (v if np.isfinite(v) else 0.0) for n, v in identified.items()}
    if any(values[n] <= 0.0 for n in values if n.startswith(('mass', 'inertia'))):
        return _no_validation()
    model = BodyModel.from_values(values)
    t_out, measured, simulated, used = [], [], [], []
    for a, b in spans:
        rows = np.nonzero((dive.t >= a) & (dive.t <= b))[0]
        if len(rows) < 2 or dive.t[rows[-1]] - dive.t[rows[0]] < MIN_HOLDOUT_SPAN_S:
            continue
        t = dive.t[rows]
        nu_sim = simulate_twist(model, t, dive.eta[rows[0]], dive.nu[rows[0]],
                                dive.t_cmd + delay, dive.tau, coriolis=coriolis)
        t_out.append(t)
        measured.append(dive.nu[rows])
        simulated.append(nu_sim)
        used.append((float(t[0]), float(t[-1])))
    if not t_out:
        return _no_validation()
    m, s = np.concatenate(measured), np.concatenate(simulated)
    return Validation(np.concatenate(t_out), m, s,
                      dict(zip(VELOCITIES, velocity_fit_percent(m, s))), used)


def _no_validation() -> Validation:
    return Validation(np.zeros(0), np.zeros((0, 4)), np.zeros((0, 4)),
                      dict.fromkeys(VELOCITIES), [])


def summary_parameters(result: Identification) -> dict[str, Any]:
    """``parameters`` of the summary JSON: name -> {"value", "std"} (null: unknown)."""
    std = result.std
    return {n: {'value': float(v) if np.isfinite(v) else None, 'std': std[n]}
            for n, v in result.values.items()}
