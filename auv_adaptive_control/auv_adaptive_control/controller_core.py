"""The controller exactly as controller_node runs it, without ROS: law, discrete-time
estimate, output frame and saturation. The node, the offline run and
``auv-bag rerun-controller`` all call this, so a command computed anywhere is the same
number."""
from __future__ import annotations

import numpy as np

from .controller_config import ControllerNodeConfig
from .frames import rotate_to_body, world_to_body
from .law import AdaptiveController, LawOutput, PaperLawParams
from .reference import ReferenceSample


class ControllerCore:
    def __init__(self, config: ControllerNodeConfig) -> None:
        self.config = config
        self._ctrl = AdaptiveController(config.law, config.adaptation)
        self.saturated = np.zeros(4, dtype=bool)
        self._psi = 0.0
        self._scalar = _has_scalar_form(config)

    @property
    def names(self) -> tuple[str, ...]:
        return self._ctrl.names

    @property
    def theta_hat(self) -> np.ndarray:
        return self._ctrl.theta_hat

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

    @property
    def frozen(self) -> bool:
        return self._ctrl.frozen

    @frozen.setter
    def frozen(self, value: bool) -> None:
        self._ctrl.frozen = bool(value)

    def reset_estimates(self) -> None:
        """theta_hat back to its initial value; the next sample starts a new history."""
        self._ctrl.reset()

    def restart_time(self) -> None:
        """Forget the last sample time (its source restarted): the estimate is kept."""
        self._ctrl.forget_time()

    def estimates_in_bounds(self) -> bool:
        a = self.config.adaptation
        if not a.low:
            return True
        return bool(np.all(self.theta_hat >= np.array(a.low)) and
                    np.all(self.theta_hat <= np.array(a.high)))

    def _body(self, tau: np.ndarray) -> np.ndarray:
        return world_to_body(self._psi, tau) if self.rotates else tau

    def _adapt_rows(self, out: LawOutput) -> np.ndarray:
        """Which regressor rows may adapt: not those whose axis is saturated. The paper
        law's rows are world axes, which the body x-y limits mix: x and y stop together."""
        limits = np.asarray(self.config.saturation)
        sat = (limits > 0) & (np.abs(self._body(out.tau)) > limits)
        self.saturated = sat
        rows = ~sat
        if self.config.law.frame == 'world' and (sat[0] or sat[1]):
            rows[0] = rows[1] = False
        return rows.astype(float)

    def step(self, t_ns: int, eta: np.ndarray, eta_dot: np.ndarray,
             ref: ReferenceSample) -> np.ndarray:
        """The body-frame wrench [X, Y, Z, N] answering the state at ``t_ns``."""
        self._psi = float(eta[3])
        limited = any(self.config.saturation)
        out = self._ctrl.update(t_ns, eta, eta_dot, ref,
                                self._adapt_rows if limited else None)
        tau = self._body(out.tau)
        if limited:
            limits = np.asarray(self.config.saturation)
            tau = np.where(limits > 0, np.clip(tau, -limits, limits), tau)
        return tau

    def step_values(self, t_ns: int, eta, eta_dot, ref) -> list[float]:
        """:meth:`step` for a state and reference (eta_d, eta_d', eta_d'') given as
        float sequences (the controller node's path), the wrench as a list: on floats
        throughout for the paper law with unmodified adaptation and no saturation
        (bit-equal to step(): test_controller_core.py), through step() otherwise."""
        if not self._scalar:
            sample = ReferenceSample(*(np.array(v, dtype=float) for v in ref))
            return self.step(t_ns, np.array(eta, dtype=float), np.array(eta_dot, dtype=float),
                             sample).tolist()
        self._psi = eta[3]
        tau = self._ctrl.update_values(t_ns, eta, eta_dot, *ref)
        return list(rotate_to_body(eta[3], tau)) if self.rotates else tau


def _has_scalar_form(config: ControllerNodeConfig) -> bool:
    """Whether :meth:`ControllerCore.step_values` evaluates ``config`` on floats."""
    return (isinstance(config.law, PaperLawParams) and not config.adaptation.active
            and not any(config.saturation))
