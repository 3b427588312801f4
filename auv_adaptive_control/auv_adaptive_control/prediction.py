"""The newest odometry state predicted forward to the time of a command (pure): the
delay compensation of a controller that runs at its own rate (``control_rate``).

The state is the controller's: eta = [x, y, z, psi] (world NED) and its world-frame
rate. Over the prediction horizon the body twist nu = [u, v, w, r] is advanced with the
wrench the controller itself commanded over that time through the nominal 4-DOF body
model (the vehicle the controller is told about: nominal mass with added mass, linear
and quadratic damping, the rigid-body Coriolis terms of the diagonal mass)

    M nu' = tau - C(nu) nu - (D_l + D_q |nu|) nu,
    C(nu) nu = [-m22 v r, m11 u r, 0, (m22 - m11) u v],

and the pose integrated with it; yaw turns the body velocity in the world frame. Each
substep holds the twist constant (its mean over the substep), for which the pose has
the closed form of :func:`advance_pose`: exact for a constant twist, whatever the yaw
rate. The damping is taken implicitly, so the twist cannot diverge over any horizon.
"""
from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass
from typing import Sequence

from auv_common.core.frames import rotate_to_body, rotate_to_world, wrap_angle

MAX_SUBSTEP_S = 0.005        # the twist's integration step over the horizon
HISTORY = 256                # commands kept (the horizon is short: a few tens of them)


@dataclass(frozen=True)
class NominalModel:
    """The decoupled body model the prediction advances the twist with."""

    mass: tuple[float, ...]                  # m11, m22, m33, m44 (> 0)
    damping_linear: tuple[float, ...]        # Xu, Yv, Zw, Nr (>= 0)
    damping_quadratic: tuple[float, ...]     # Xuu, Yvv, Zww, Nrr (>= 0)

    def step(self, nu: Sequence[float], tau: Sequence[float], h: float) -> list[float]:
        """nu after ``h`` seconds under the body wrench ``tau``: Coriolis explicit,
        damping implicit (semi-implicit Euler)."""
        m, dl, dq = self.mass, self.damping_linear, self.damping_quadratic
        u, v, _, r = nu
        coriolis = (-m[1] * v * r, m[0] * u * r, 0.0, (m[1] - m[0]) * u * v)
        return [(m[i] * nu[i] + h * (tau[i] - coriolis[i]))
                / (m[i] + h * (dl[i] + dq[i] * abs(nu[i]))) for i in range(4)]


def advance_pose(eta: Sequence[float], nu: Sequence[float], h: float) -> list[float]:
    """The pose after ``h`` seconds at the constant body twist ``nu``, exactly: the
    body velocity turns with psi(t) = psi + r t, and its world-frame integral is the
    velocity at the mid-yaw scaled by sin(r h / 2) / (r h / 2)."""
    u, v, w, r = nu
    half = 0.5 * r * h
    scale = h * (math.sin(half) / half if abs(half) > 1e-9 else 1.0 - half * half / 6.0)
    mid = eta[3] + half
    c, s = math.cos(mid), math.sin(mid)
    return [eta[0] + scale * (c * u - s * v), eta[1] + scale * (s * u + c * v),
            eta[2] + w * h, wrap_angle(eta[3] + r * h)]


class StatePredictor:
    """The newest accepted state and the commands sent since, predicted on request to
    the time of the next command, at most ``max_prediction`` seconds past its stamp."""

    def __init__(self, model: NominalModel, max_prediction: float) -> None:
        self.model = model
        self.max_prediction = max_prediction
        self.sample: tuple[int, tuple[float, ...], tuple[float, ...]] | None = None
        self._commands: deque[tuple[int, tuple[float, ...]]] = deque(maxlen=HISTORY)

    def set_sample(self, t_ns: int, eta: Sequence[float], eta_dot: Sequence[float]) -> None:
        """The newest accepted state (stamp ns, eta, world-frame rate)."""
        self.sample = (t_ns, tuple(eta), tuple(eta_dot))
        self._forget_before(t_ns)

    def forget(self) -> None:
        """No state to predict from (a new start): commands are computed only again
        after the next sample."""
        self.sample = None

    def record_command(self, t_ns: int, tau: Sequence[float]) -> None:
        """The body wrench [X, Y, Z, N] that went out at ``t_ns`` (held until the next)."""
        if self._commands and t_ns < self._commands[-1][0]:
            self._commands.clear()          # the clock went back: a new history
        self._commands.append((t_ns, tuple(tau)))

    def _forget_before(self, t_ns: int) -> None:
        """Keep the command in force at ``t_ns`` and those after it."""
        while len(self._commands) > 1 and self._commands[1][0] <= t_ns:
            self._commands.popleft()

    def horizon_s(self, t_ns: int) -> float:
        """How far the state would be predicted for a command at ``t_ns`` (s)."""
        if self.sample is None:
            return 0.0
        return min(max((t_ns - self.sample[0]) / 1e9, 0.0), self.max_prediction)

    def predict(self, t_ns: int) -> tuple[list[float], list[float]] | None:
        """(eta, world-frame rate) predicted to ``t_ns`` (or to the horizon's end), or
        None without a sample."""
        if self.sample is None:
            return None
        t0, eta, eta_dot = self.sample
        eta, nu = list(eta), list(rotate_to_body(eta[3], eta_dot))
        end = t0 + round(self.horizon_s(t_ns) * 1e9)
        for start, stop, tau in self._segments(t0, end):
            n = max(1, math.ceil((stop - start) / 1e9 / MAX_SUBSTEP_S))
            h = (stop - start) / 1e9 / n
            for _ in range(n):
                nxt = self.model.step(nu, tau, h)
                eta = advance_pose(eta, [(a + b) / 2.0 for a, b in zip(nu, nxt)], h)
                nu = nxt
        return eta, list(rotate_to_world(eta[3], nu))

    def _segments(self, t0: int, end: int):
        """(start, stop, wrench) pieces of [t0, end] under the commands sent (zero
        before the first one known)."""
        commands = list(self._commands)
        tau: tuple[float, ...] = (0.0,) * 4
        start = t0
        for t_c, tau_c in commands:
            if t_c <= t0:
                tau = tau_c
                continue
            if t_c >= end:
                break
            yield start, t_c, tau
            start, tau = t_c, tau_c
        if end > start:
            yield start, end, tau
