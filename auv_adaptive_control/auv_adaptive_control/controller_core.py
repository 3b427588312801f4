"""The controller exactly as controller_node runs it, without ROS: law, discrete-time
estimate, output frame and saturation. The node, the offline run and
``auv-bag rerun-controller`` all call this, so a command computed anywhere is the same
number."""
from __future__ import annotations

import math

import numpy as np

from auv_common.core.frames import cs_to_body, rotate_to_body, world_to_body
from auv_common.core.reference import ReferenceSample

from .controller_config import ControllerNodeConfig
from .laws import get_law
from .laws.base import AdaptiveController, LawOutput

# beyond these the law or the estimate has overflowed (no physical vehicle is near them):
# the update is reverted and adaptation frozen (ControllerCore.step_values)
WRENCH_OVERFLOW = 1e9           # N, N m: the law's force before saturation
ESTIMATE_OVERFLOW = 1e9         # any estimated parameter, SI units
_USUAL_BOUND = 0.5 * min(WRENCH_OVERFLOW, ESTIMATE_OVERFLOW)
# relative difference of achievable and commanded wrench that counts as actuator-limited
# (the allocator reproduces a feasible wrench to rounding)
ACHIEVABLE_TOLERANCE = 1e-6


class ControllerCore:
    def __init__(self, config: ControllerNodeConfig) -> None:
        self.config = config
        self._ctrl = AdaptiveController(config.law, config.adaptation)
        self.saturated: list[bool] = [False] * 4     # per body axis, the last update
        # body axes the actuators cannot give (allocator's achievable wrench short of
        # the command): they stop adapting as the law's own saturated axes do
        self.actuator_limited: list[bool] = [False] * 4
        self._psi = 0.0
        self._cos_sin: tuple | None = None   # of _psi, when the caller gave them
        self._scalar = _has_scalar_form(config)
        self._rotates = self.rotates
        self._tau_values: list[float] = []   # the float path's body wrench, before clipping
        self.fault: str | None = None        # why the last update was reverted

    @property
    def names(self) -> tuple[str, ...]:
        return self._ctrl.names

    @property
    def theta_hat(self) -> np.ndarray:
        return self._ctrl.theta_hat

    @property
    def theta_values(self) -> list[float]:
        """:attr:`theta_hat` as a list of floats, replaced by each update (never changed
        in place)."""
        return self._ctrl.theta_values

    @property
    def rotates(self) -> bool:
        return self.config.law.frame == 'world' and self.config.inertial_to_body

    @property
    def law_frame(self) -> str:
        """Frame of the law's own force: 'world' when it is rotated into the body frame."""
        return 'world' if self.rotates else 'body'

    def reconfigure(self, config: ControllerNodeConfig) -> None:
        """New gains and limits from the next sample on; the estimate is kept."""
        self.config = config
        self._ctrl.params = config.law
        self._ctrl.adaptation = config.adaptation
        self._scalar = _has_scalar_form(config)
        self._rotates = self.rotates

    @property
    def frozen(self) -> bool:
        return self._ctrl.frozen

    @frozen.setter
    def frozen(self, value: bool) -> None:
        self._ctrl.frozen = bool(value)

    def reset_estimates(self) -> None:
        """theta_hat back to its initial value; the next sample starts a new history;
        a fault is cleared (adaptation is unfrozen by the caller)."""
        self._ctrl.reset()
        self.fault = None

    def restart_time(self) -> None:
        """Forget the last sample time (its source restarted): the estimate is kept."""
        self._ctrl.forget_time()

    def estimates_in_bounds(self) -> bool:
        a = self.config.adaptation
        if not a.low:
            return bool(np.all(np.isfinite(self.theta_hat)))
        return bool(np.all(self.theta_hat >= np.array(a.low)) and
                    np.all(self.theta_hat <= np.array(a.high)))

    def _body(self, tau: np.ndarray) -> np.ndarray:
        return world_to_body(self._psi, tau) if self.rotates else tau

    def _adapt_rows(self, out: LawOutput) -> np.ndarray:
        """Which regressor rows may adapt: not those whose axis is saturated. The paper
        law's rows are world axes, which the body x-y limits mix: x and y stop together."""
        limits = np.asarray(self.config.saturation)
        sat = (np.abs(self._body(out.tau)) > limits) | np.array(self.actuator_limited)
        self.saturated = sat.tolist()
        rows = ~sat
        if self.config.law.frame == 'world' and (sat[0] or sat[1]):
            rows[0] = rows[1] = False
        return rows.astype(float)

    def _adapt_rows_values(self, tau_law: list[float]) -> list[bool] | None:
        """:meth:`_adapt_rows` on floats, for the paper law's float path (None: all)."""
        if self._rotates:
            cs = self._cos_sin
            tau = list(rotate_to_body(self._psi, tau_law) if cs is None
                       else cs_to_body(*cs, tau_law))
        else:
            tau = tau_law
        self._tau_values = tau                  # the body wrench, for step_values
        t0, t1, t2, t3 = tau                    # written out: 4 axes, at every sample
        l0, l1, l2, l3 = self.config.saturation
        a0, a1, a2, a3 = self.actuator_limited
        self.saturated = [abs(t0) > l0 or a0, abs(t1) > l1 or a1, abs(t2) > l2 or a2,
                          abs(t3) > l3 or a3]
        return paper_law_rows(self.saturated)

    def set_achievable(self, commanded, achievable, tolerance: float = ACHIEVABLE_TOLERANCE
                       ) -> None:
        """The wrench the actuators can give for the command ``commanded`` (both body
        [X, Y, Z, N]): axes where it falls short stop adapting from the next update."""
        self.actuator_limited = [abs(a - c) > tolerance * max(1.0, abs(c))
                                 for c, a in zip(commanded, achievable)]

    def step(self, t_ns: int, eta: np.ndarray, eta_dot: np.ndarray,
             ref: ReferenceSample) -> np.ndarray:
        """The body-frame wrench [X, Y, Z, N] answering the state at ``t_ns``, clipped
        to the saturation limits."""
        limits = np.asarray(self.config.saturation)
        return np.clip(self._unclipped(t_ns, eta, eta_dot, ref), -limits, limits)

    def _unclipped(self, t_ns: int, eta: np.ndarray, eta_dot: np.ndarray,
                   ref: ReferenceSample) -> np.ndarray:
        self._psi = float(eta[3])
        out = self._ctrl.update(t_ns, eta, eta_dot, ref, self._adapt_rows)
        return self._body(out.tau)

    def step_values(self, t_ns: int, eta, eta_dot, ref, cos_sin: tuple | None = None
                    ) -> list[float] | None:
        """:meth:`step` for a state and reference (eta_d, eta_d', eta_d'') given as
        float sequences (the controller node's path), the wrench as a list: on floats
        throughout for the paper law with unmodified or projected adaptation (bit-equal
        to step(): test_controller_core.py), through step() otherwise. ``cos_sin``:
        math.cos and math.sin of eta[3], if the caller has them.

        An update that gives a non-finite or overflowing wrench or estimate is reverted
        (the previous estimate kept), adaptation frozen and None returned; ``fault``
        says why, until :meth:`reset_estimates`."""
        snapshot = self._ctrl.snapshot()
        if self._scalar:
            self._psi, self._cos_sin = eta[3], cos_sin
            self._ctrl.update_values(t_ns, eta, eta_dot, *ref, self._adapt_rows_values)
            tau = self._tau_values
        else:
            sample = ReferenceSample(*(np.array(v, dtype=float) for v in ref))
            with np.errstate(all='ignore'):       # an overflow is reported below
                tau = self._unclipped(t_ns, np.array(eta, dtype=float),
                                      np.array(eta_dot, dtype=float), sample).tolist()
        problem = self._overflow(tau)
        if problem:
            self._ctrl.restore(snapshot)
            self._ctrl.frozen = True
            self.fault = f'{problem} at t = {t_ns} ns: update reverted, adaptation frozen'
            return None
        return clip_values(tau, self.config.saturation)

    def command_values(self, t_ns: int, eta, eta_dot, ref) -> list[float] | None:
        """The clipped body wrench of the law at a (predicted) state with the present
        estimate, which this does not change: a controller at its own rate commands
        between samples with it, the estimate adapts on the samples only
        (:meth:`step_values`). None, with ``fault`` set and adaptation frozen, if the
        law gives a non-finite or overflowing wrench."""
        sample = ReferenceSample(*(np.array(v, dtype=float) for v in ref))
        self._psi = float(eta[3])
        with np.errstate(all='ignore'):           # an overflow is reported below
            out = self._ctrl.params.evaluate(np.array(eta, dtype=float),
                                             np.array(eta_dot, dtype=float), sample,
                                             self._ctrl.theta_hat)
            tau = self._body(out.tau).tolist()
        if not all(abs(t) <= WRENCH_OVERFLOW for t in tau):
            self._ctrl.frozen = True
            self.fault = f'the law gave {tau} at t = {t_ns} ns: adaptation frozen'
            return None
        return clip_values(tau, self.config.saturation)

    def _overflow(self, tau: list[float]) -> str | None:
        """Why the last update is unusable (non-finite or beyond the overflow limits:
        NaN fails every comparison), or None."""
        theta, rate = self._ctrl.theta_values, self._ctrl.last_rate or []
        # the usual case in one C call: the Euclidean norm bounds every magnitude, and a
        # NaN or infinity makes it fail; half the limit leaves room for its rounding
        if math.hypot(*tau, *theta, *rate) <= _USUAL_BOUND:
            return None
        if not _within(tau, WRENCH_OVERFLOW):
            return f'the law gave {list(tau)}'
        if not (_within(theta, ESTIMATE_OVERFLOW) and _within(rate, ESTIMATE_OVERFLOW)):
            return 'the estimate overflowed'
        return None


def _within(values: list[float], limit: float) -> bool:
    """Every |v| <= limit (False for a NaN)."""
    return all(abs(v) <= limit for v in values)


def clip_values(tau: list[float], limits) -> list[float]:
    """The 4 entries of ``tau`` clipped to [-limit, limit] (finite entries; np.clip's
    numbers), written out with comparisons: at every sample."""
    t0, t1, t2, t3 = tau
    l0, l1, l2, l3 = limits
    return [l0 if t0 > l0 else (-l0 if t0 < -l0 else t0),
            l1 if t1 > l1 else (-l1 if t1 < -l1 else t1),
            l2 if t2 > l2 else (-l2 if t2 < -l2 else t2),
            l3 if t3 > l3 else (-l3 if t3 < -l3 else t3)]


def paper_law_rows(saturated: list[bool]) -> list[bool] | None:
    """Which rows of the paper law's regressor may adapt when the body axes
    ``saturated`` are clipped (None: all): its rows are world axes, which the body x-y
    limits mix, so x and y stop together."""
    if True not in saturated:
        return None
    rows = [not s for s in saturated]
    if saturated[0] or saturated[1]:
        rows[0] = rows[1] = False
    return rows


def _has_scalar_form(config: ControllerNodeConfig) -> bool:
    """Whether :meth:`ControllerCore.step_values` evaluates ``config`` on floats."""
    return (get_law(config.law_name).float_path
            and config.adaptation.mode in ('none', 'projection'))
