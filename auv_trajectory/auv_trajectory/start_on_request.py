"""What the trajectory node references on a vehicle, where the path starts on request (pure).

Modes, in the order a dive goes through them:

- ``waiting``: no pose from the vehicle yet; no reference at all (the controller cannot
  command without one).
- ``following``: the controller is not active; the reference is a hold on the vehicle's
  latest pose, so whenever the controller becomes active it holds where the vehicle is.
- ``holding``: the controller became active (the hold froze on the vehicle's pose of
  that moment), or a stop came to rest. Nothing moves until ``start``.
- ``tracking``: ``start`` placed the scenario's path at the vehicle's pose and heading
  and started it from rest (placement.py), within the motion limits.
- ``stopping``: ``hold`` while tracking: the path comes to rest along itself, then
  ``holding``.

The controller leaving the active state, in any mode, goes back to ``following``: a path
that ran on while nothing commanded is never resumed where it has got to.

Times are the node's trajectory time (s); poses are [x, y, z, psi] in the world frame
NED.
"""
from __future__ import annotations

import math

from .placement import (
    Extremes,
    Hold,
    MotionLimits,
    Sampler,
    Timed,
    path_extremes,
    ramp_time,
    started,
    stopped,
)
from .scenarios import FloatPath
from .trajectories import Trajectory

MODES = ('waiting', 'following', 'holding', 'tracking', 'stopping')


def describe_pose(eta) -> str:
    x, y, z, psi = (float(v) for v in eta)
    return f'({x:.2f}, {y:.2f}, {z:.2f}) m NED, heading {math.degrees(psi):.1f} deg'


class StartOnRequest:
    """The reference of a trajectory that starts when asked (see the module docstring).
    ``start`` and ``hold`` answer (accepted, message) as a Trigger service does."""

    def __init__(self, limits: MotionLimits, pose_timeout: float) -> None:
        self.limits = limits
        self.pose_timeout = pose_timeout
        self.mode = 'waiting'
        self.sampler: Sampler | None = None
        self.controller_active: bool | None = None      # None: not known yet
        self.scenario = ''
        self._pose: tuple[float, ...] | None = None
        self._pose_t = -math.inf
        self._checked: tuple[Trajectory, Extremes] | None = None   # the last path checked

    # --- inputs --------------------------------------------------------------------------
    def on_pose(self, eta, t: float) -> bool:
        """The vehicle's pose at trajectory time ``t``; True for the first one (there is a
        reference from now on: send it at once)."""
        self._pose, self._pose_t = tuple(float(v) for v in eta), t
        if self.mode == 'waiting':
            self._hold_here('holding' if self.controller_active else 'following')
            return True
        if self.mode == 'following':
            self.sampler = Hold(self._pose)
        return False

    def on_controller(self, active: bool, t: float) -> str | None:
        """The controller's lifecycle is (``active``) or is not active; what changed,
        for the log, or None."""
        if active == self.controller_active:
            return None
        self.controller_active = active
        if self._pose is None:
            return None
        if active:
            if self.mode == 'following':
                self.mode = 'holding'
                return f'controller active: holding at {describe_pose(self._pose)}'
            return None
        if self.mode != 'following':
            was = self.mode
            self._hold_here('following')
            return (f'controller not active: {was} ended, the hold follows the vehicle until '
                    'the next activation')
        return None

    def update(self, t: float) -> None:
        """A stop that has come to rest is a hold."""
        if self.mode == 'stopping' and isinstance(self.sampler, Timed) and \
                self.sampler.at_rest(t):
            self.sampler = Hold(tuple(self.sampler(t).eta))
            self.mode = 'holding'

    # --- requests ------------------------------------------------------------------------
    def start(self, trajectory: Trajectory, t: float) -> tuple[bool, str]:
        """Place ``trajectory``'s path at the vehicle and start it from rest at ``t``."""
        self.update(t)
        refusal = self._start_refusal(t)
        if refusal:
            return False, refusal
        path = trajectory.path.sample
        try:
            ramp = ramp_time(self.prepare(trajectory), self.limits)
        except ValueError as exc:
            return False, f'start refused: {trajectory.scenario}: {exc}'
        self.sampler = started(path, self._pose, t, ramp,    # type: ignore[arg-type]
                               trajectory.end_time)
        self.mode, self.scenario = 'tracking', trajectory.scenario
        return True, (f'tracking {trajectory.scenario} from {describe_pose(self._pose)}, '
                      f'up to speed in {ramp:.1f} s')

    def prepare(self, trajectory: Trajectory) -> Extremes:
        """The extremes of ``trajectory``'s path, found once (the node asks when the path
        is set, so that a start answers at once)."""
        if self._checked is None or self._checked[0] is not trajectory:
            path = trajectory.path
            values = path.values if isinstance(path, FloatPath) else None
            self._checked = (trajectory, path_extremes(path.sample, trajectory.end_time,
                                                       values=values))
        return self._checked[1]

    def _start_refusal(self, t: float) -> str | None:
        if not self.controller_active:
            state = 'unknown' if self.controller_active is None else 'not active'
            return (f'start refused: the controller is {state}; activate it first, then '
                    'start')
        if self.mode == 'tracking' and not self._at_rest(t):
            return f'start refused: already tracking {self.scenario}; hold first'
        if self.mode == 'stopping':
            return 'start refused: still coming to rest after hold; try again in a moment'
        if self._pose is None or t - self._pose_t > self.pose_timeout:
            return (f'start refused: no odometry from the vehicle for more than '
                    f'{self.pose_timeout:g} s, so its pose is unknown')
        return None

    def hold(self, t: float) -> tuple[bool, str]:
        """Bring a running path to rest along itself; a hold stays where it is."""
        self.update(t)
        if self.mode == 'tracking':
            running = self.sampler
            assert isinstance(running, Timed)
            if running.at_rest(t):
                self.sampler, self.mode = Hold(tuple(running(t).eta)), 'holding'
                return True, f'holding at {describe_pose(self.sampler.eta)}'
            self.sampler, self.mode = stopped(running, t), 'stopping'
            rest = self.sampler.clock.t0 + self.sampler.clock.ramp - t
            return True, (f'stopping {self.scenario} along its path: at rest at '
                          f'{describe_pose(self.sampler(t + rest).eta)} in {rest:.1f} s')
        if self.mode in ('holding', 'stopping'):
            return True, f'already {self.mode}'
        if self.mode == 'following':
            return True, ('holding: the hold follows the vehicle until the controller is '
                          'active, then stays where the vehicle is')
        return False, 'hold refused: no odometry from the vehicle yet'

    # --- helpers -------------------------------------------------------------------------
    def _hold_here(self, mode: str) -> None:
        self.sampler, self.mode = Hold(self._pose), mode     # type: ignore[arg-type]

    def _at_rest(self, t: float) -> bool:
        return isinstance(self.sampler, Timed) and self.sampler.at_rest(t)

