"""What a control law is to the rest of the software, and how it is driven (pure): the
``Law`` protocol a law module's descriptor satisfies, the ``LawParams`` protocol of its
validated gains, the ``LawOutput`` of one evaluation, the generic discrete-time
:class:`AdaptiveController` that drives any law, and the registry.

A law module in this package holds its maths and its descriptor, and calls
:func:`register_law` at import; :mod:`auv_adaptive_control.laws` imports every module of
the package before it answers, so the node's ``law`` choices, its Gamma presets, the gain
rule, ``auv-sim --law`` and the batch all see the same laws (docs/control.md, "Adding a
law").
"""
from __future__ import annotations

from dataclasses import dataclass, field
from types import MappingProxyType
from typing import TYPE_CHECKING, Any, Callable, Mapping, Protocol, Sequence

import numpy as np

from auv_common.core.frames import wrap_angle
from auv_common.core.parameters import ParamSpec
from auv_common.core.registry import Registry
from auv_common.core.validation import finite_vector

from ..adaptation import AdaptationParams

if TYPE_CHECKING:
    from auv_common.core.reference import ReferenceSample

# the paper's K_D and Lambda: every law's default gains
PAPER_K_D: tuple[float, ...] = (10.0, 20.0, 50.0, 10.0)
PAPER_LAMBDA: tuple[float, ...] = (50.0, 10.0, 20.0, 20.0)
FRAMES = ('world', 'body')


@dataclass(frozen=True)
class LawOutput:
    """One evaluation of a law.

    ``tau`` is in the law's frame; the gradient adaptation is
    theta' = -Gamma Y^T e_rows (``theta_rate``), where ``e_rows`` is the sliding
    variable in the frame of the regressor's rows (world for the paper law, body for
    Slotine-Li); ``s`` is the world-frame sliding variable.
    """

    tau: np.ndarray
    theta_rate: np.ndarray
    s: np.ndarray
    regressor: np.ndarray | None = None       # Y (4 x P)
    e_rows: np.ndarray | None = None


def tracking_errors(eta: np.ndarray, eta_dot: np.ndarray,
                    ref: ReferenceSample) -> tuple[np.ndarray, np.ndarray]:
    """(e_p, e_v) with the yaw error wrapped to [-pi, pi)."""
    e_p = eta - ref.eta
    e_p[3] = wrap_angle(e_p[3])
    return e_p, eta_dot - ref.eta_dot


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
    """What the controller's parameters give a law: validated K_D, Lambda, Gamma (the
    law's own length, from :meth:`Law.gamma`), the initial estimate theta0, and the
    values of the law's own parameters (``Law.parameters``) by their names, for its
    ``build`` to validate."""

    k_d: tuple[float, ...]
    lam: tuple[float, ...]
    gamma: tuple[float, ...]
    theta0: tuple[float, ...]
    parameters: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        object.__setattr__(self, 'parameters', MappingProxyType(dict(self.parameters)))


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
    vectorised: bool                 # auv_bringup.batch simulates it
    # parameters of its own (may be empty): the controller declares each as
    # law_parameter_name(name, spec.name) and hands their values to build
    parameters: tuple[ParamSpec, ...]

    def theta_of(self, mass: Sequence[float], damping_linear: Sequence[float],
                 damping_quadratic: Sequence[float]) -> list[float]:
        """The parameter vector of a vehicle with these 4-DOF parameters."""
        ...

    def gamma(self, preset: str, custom: tuple[float, ...]) -> tuple[float, ...]:
        """Gamma for ``gamma_preset`` (``custom``: the validated ``gamma`` parameter)."""
        ...

    def build(self, gains: LawGains) -> LawParams:
        """The validated law, its own parameters' values in ``gains.parameters``
        (ValueError naming the field)."""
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


def law_parameter_name(law_name: str, name: str) -> str:
    """The controller's name of law ``law_name``'s own parameter ``name``:
    'my-law', 'phi' -> 'my_law.phi'. No controller parameter has a dot, and no two
    laws share a prefix (register_law), so the names cannot collide."""
    return f'{law_name.replace("-", "_")}.{name}'


def register_law(law: Law) -> Law:
    """Make ``law`` known by its name; a second law of the same name is refused, and so
    is a law whose parameters are not ParamSpecs with plain names or whose parameter
    prefix another law has."""
    known = LAWS.registered().get(law.name)
    if known is not None and known is not law:
        return LAWS.register(law)               # refused, naming the law
    if law.frame not in FRAMES:
        raise ValueError(f'law {law.name!r}: frame must be one of {", ".join(FRAMES)}, '
                         f'got {law.frame!r}')
    specs = getattr(law, 'parameters', None)
    if not isinstance(specs, tuple) or not all(isinstance(s, ParamSpec) for s in specs):
        raise ValueError(f'law {law.name!r}: parameters must be a tuple of ParamSpecs '
                         '(() for none)')
    names = [s.name for s in specs]
    if len(set(names)) != len(names) or not all(n and '.' not in n for n in names):
        raise ValueError(f'law {law.name!r}: parameter names must be unique, non-empty and '
                         f'without dots, got {names}')
    prefix = law_parameter_name(law.name, '')
    for other in LAWS.registered().values():
        if other.name != law.name and law_parameter_name(other.name, '') == prefix:
            raise ValueError(f'law {law.name!r}: its parameters would be named {prefix}* as '
                             f'those of law {other.name!r}')
    return LAWS.register(law)


def registered() -> dict[str, Law]:
    """The laws registered so far, in registration order (no discovery)."""
    return LAWS.registered()


@dataclass
class AdaptiveController:
    """Discrete-time driver of a law (laws/base.py ``LawParams``): one call per state
    sample.

    The estimate is integrated by explicit Euler between samples: at a sample at time
    t_k it first advances theta_hat by (t_k - t_{k-1}) times the rate found at t_{k-1},
    then evaluates the law. A gap longer than ``max_gap_ns`` (lost data) is not
    integrated: the estimate is frozen across it rather than jumping. ``adaptation``
    modifies the gradient rate (projection, leakage, dead zone; see adaptation.py), and
    ``mask`` (per row of the regressor, 0 or 1) stops adaptation on saturated axes.
    """

    params: LawParams
    adaptation: AdaptationParams | None = None
    max_gap_ns: int = 500_000_000
    frozen: bool = False                 # e-stop, watchdog or by request: theta held
    # the estimate and its last rate are float lists (for a few entries, Python floats
    # are several times faster than numpy calls), replaced by each update and never
    # changed in place; theta_hat is the estimate as an array, made when asked for
    _theta: list[float] = field(init=False, repr=False)
    _theta_array: np.ndarray | None = field(init=False, default=None, repr=False)
    _last_t_ns: int | None = field(init=False, default=None)
    _last_rate: list[float] | None = field(init=False, default=None)

    def __post_init__(self) -> None:
        self.reset()

    @property
    def theta_hat(self) -> np.ndarray:
        if self._theta_array is None:
            self._theta_array = np.array(self._theta, dtype=float)
        return self._theta_array

    @theta_hat.setter
    def theta_hat(self, value) -> None:
        self._set_theta(np.asarray(value, dtype=float).tolist())

    @property
    def theta_values(self) -> list[float]:
        """The estimate as a list of floats (not to be changed in place)."""
        return self._theta

    def _set_theta(self, theta: list[float]) -> None:
        self._theta, self._theta_array = theta, None

    def reset(self) -> None:
        """Back to the initial estimate, with no time history."""
        self._set_theta([float(v) for v in self.params.theta0])
        self.theta_prior = np.array(self._theta, dtype=float)
        self.forget_time()

    def forget_time(self) -> None:
        """The next sample starts a new time history (its source restarted)."""
        self._last_t_ns = None
        self._last_rate = None

    @property
    def names(self) -> tuple[str, ...]:
        return self.params.names

    def update(self, t_ns: int, eta: np.ndarray, eta_dot: np.ndarray, ref: ReferenceSample,
               mask: Callable[[LawOutput], np.ndarray] | None = None) -> LawOutput:
        """Advance the estimate to ``t_ns`` and evaluate the law there.

        ``mask(out)`` may say which regressor rows may adapt at this sample (computed
        from the law's output, e.g. the axes not in saturation).
        """
        self._advance(t_ns)
        out = self.params.evaluate(eta, eta_dot, ref, self.theta_hat)
        rate = out.theta_rate
        if mask is not None or (self.adaptation is not None and self.adaptation.active):
            rows = None if mask is None else mask(out)
            rate = adapted_rate(out, np.asarray(self.params.gamma), self.theta_hat,
                                self.theta_prior, self.adaptation, rows)
        self._last_t_ns = t_ns
        self._last_rate = np.asarray(rate, dtype=float).tolist()
        return out

    def update_values(self, t_ns: int, eta, eta_dot, eta_d, eta_d_dot, eta_d_ddot,
                      mask: Callable[[list], list] | None = None) -> list[float]:
        """:meth:`update` of a law with a float path (``Law.float_path``) and unmodified
        or projected adaptation, for a state and reference given as float sequences:
        the law's force as a list. The same operations as update(), without its arrays
        (the controller node's path: a few microseconds per sample instead of about
        ten). ``mask(tau)`` may return which rows may adapt (a list of 4 bools), or None
        for all."""
        self._advance(t_ns)
        p: FloatLawParams = self.params      # type: ignore[assignment]
        tau, rate = p.values(eta, eta_dot, eta_d, eta_d_dot, eta_d_ddot, self._theta)
        rows = None if mask is None else mask(tau)
        if rows is not None:
            rate = [r if rows[row] else 0.0 for row, r in zip(p.parameter_rows, rate)]
        self._last_t_ns = t_ns
        self._last_rate = rate
        return tau

    @property
    def last_rate(self) -> list[float] | None:
        """The rate found at the last sample (None before the first), as floats."""
        return self._last_rate

    def snapshot(self) -> tuple:
        """What an update changes, for :meth:`restore` (the lists are replaced, never
        modified in place, so no copy is needed)."""
        return self._theta, self._last_t_ns, self._last_rate

    def restore(self, snapshot: tuple) -> None:
        theta, self._last_t_ns, self._last_rate = snapshot
        self._set_theta(theta)

    def _advance(self, t_ns: int) -> None:
        """theta_hat from the last sample to ``t_ns``: one Euler step with the last rate,
        unless frozen or across a gap longer than ``max_gap_ns``."""
        if self._last_t_ns is None or self._last_rate is None:
            return
        gap = t_ns - self._last_t_ns
        if gap <= 0:
            raise ValueError(f'sample time {t_ns} ns not after the last one '
                             f'{self._last_t_ns} ns')
        if gap <= self.max_gap_ns and not self.frozen:
            h = gap / 1e9
            if self.adaptation is not None:
                self._set_theta(self.adaptation.euler_values(self._theta, h, self._last_rate))
            else:
                self._set_theta([t + h * r for t, r in zip(self._theta, self._last_rate)])


def adapted_rate(out: LawOutput, gamma: np.ndarray, theta: np.ndarray, prior: np.ndarray,
                 adaptation, rows: np.ndarray | None) -> np.ndarray:
    """theta' = -Gamma (Y^T (rows * e_rows)) with the adaptation's modifications."""
    if out.regressor is None or out.regressor.shape[1] == 0:
        return out.theta_rate
    e = out.e_rows if rows is None else out.e_rows * rows
    rate = -gamma * (out.regressor.T @ e)
    if adaptation is not None:
        rate = adaptation.modify(rate, out, gamma, theta, prior)
    return rate
