"""What the offline loop drives besides today's 4-DOF wrench plants (pure): the 6-DOF
body plant (dynamics6.py) and thrusters in the loop (allocation, then the thruster
model), both fed by the controller's body wrench [X, Y, Z, N]."""
from __future__ import annotations

import numpy as np

from auv_common.core.allocation import Allocator, controller_wrench6
from auv_common.core.thrusters import DOFS, layout

from .dynamics6 import VEHICLES, Body6Params, initial_state, rk4_step
from .thruster_model import ThrusterPlant

THRUSTER_CHOICES = ('none', 'bluerov2-heavy', 'vectored4')
# the rows of a 6-DOF wrench that a 4-DOF plant takes: X, Y, Z, N
FOUR_DOF_ROWS = [DOFS.index(d) for d in ('x', 'y', 'z', 'yaw')]


class Thrusters:
    """The commanded wrench allocated to a layout's thrusters and produced by them."""

    def __init__(self, layout_name: str) -> None:
        lay = layout(layout_name)
        self.allocator, self.plant = Allocator(lay), ThrusterPlant(lay)
        self._last: tuple[tuple[float, ...], np.ndarray] | None = None

    def wrench6(self, tau4, dt: float) -> np.ndarray:
        """The 6-DOF body wrench the thrusters give over a step of ``dt`` under the
        command ``tau4`` (allocated once per new command)."""
        key = tuple(float(v) for v in tau4)
        if self._last is None or self._last[0] != key:
            self._last = (key, self.allocator.allocate(controller_wrench6(key)).forces)
        return self.plant.step(self._last[1], dt)


def four_dof_view(vehicle: Body6Params) -> dict[str, list[float]]:
    """The vehicle as the 4-DOF parameters (mass with added mass, damping) of x, y, z,
    yaw: what the controller is told about it."""
    rows = FOUR_DOF_ROWS
    return {'mass': [float(vehicle.m[i, i]) for i in rows],
            'damping_linear': [vehicle.damping_linear[i] for i in rows],
            'damping_quadratic': [vehicle.damping_quadratic[i] for i in rows]}


class Body6Run:
    """The 6-DOF plant's state over a run: started level at a 4-DOF pose and twist."""

    def __init__(self, vehicle_name: str, pose4, twist4) -> None:
        self.vehicle = VEHICLES[vehicle_name]
        x, y, z, psi = pose4
        u, v, w, r = twist4
        self.x = initial_state([x, y, z, 0.0, 0.0, psi], [u, v, w, 0.0, 0.0, r])

    def pose_and_body_twist(self) -> tuple[np.ndarray, np.ndarray]:
        """The 4-DOF odometry of the controlled DOF: [x, y, z, psi], [u, v, w, r]."""
        return self.x[[0, 1, 2, 5]], self.x[[6, 7, 8, 11]]

    @property
    def attitude(self) -> tuple[float, float]:
        return float(self.x[3]), float(self.x[4])

    @property
    def roll_pitch(self) -> tuple[float, float, float, float]:
        """Roll, pitch (rad) and their body rates p, q (rad/s): what 6-DOF odometry adds."""
        return float(self.x[3]), float(self.x[4]), float(self.x[9]), float(self.x[10])

    def step(self, wrench6: np.ndarray, dt: float) -> None:
        self.x = rk4_step(self.x, wrench6, self.vehicle, dt)
