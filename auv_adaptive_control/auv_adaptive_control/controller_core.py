"""The controller exactly as controller_node runs it, without ROS: law, discrete-time
estimate and output frame. The node, the offline run and ``auv-bag rerun-controller``
all call this, so a command computed anywhere is the same number."""
from __future__ import annotations

import numpy as np

from .controller_config import ControllerNodeConfig
from .frames import world_to_body
from .law import AdaptiveController, LawOutput
from .reference import ReferenceSample


class ControllerCore:
    def __init__(self, config: ControllerNodeConfig) -> None:
        self.config = config
        self._ctrl = AdaptiveController(config.law)
        self.last_output: LawOutput | None = None

    @property
    def names(self) -> tuple[str, ...]:
        return self._ctrl.names

    @property
    def theta_hat(self) -> np.ndarray:
        return self._ctrl.theta_hat

    @property
    def law_frame(self) -> str:
        """Frame of the law's own force: 'world' when it is rotated into the body frame."""
        return 'world' if self.config.inertial_to_body else 'body'

    def reconfigure(self, config: ControllerNodeConfig) -> None:
        """New gains from the next sample on; the estimate is kept."""
        self.config = config
        self._ctrl.params = config.law

    def step(self, t_ns: int, eta: np.ndarray, eta_dot: np.ndarray,
             ref: ReferenceSample) -> np.ndarray:
        """The body-frame wrench [X, Y, Z, N] answering the state at ``t_ns``."""
        out = self._ctrl.update(t_ns, eta, eta_dot, ref)
        self.last_output = out
        return world_to_body(eta[3], out.tau) if self.config.inertial_to_body else out.tau
