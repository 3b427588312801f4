"""The simulated thrusters: dead band, curve, limits, lag, failure, geometry."""
import math

import numpy as np
import pytest

from auv_common.core.allocation import Allocator
from auv_common.core.thrusters import layout
from auv_sim_plant.thruster_model import ThrusterPlant, ThrusterPlantParams

HEAVY = layout('bluerov2-heavy')


def test_ideal_thrusters_give_the_allocated_wrench():
    alloc, plant = Allocator(HEAVY), ThrusterPlant(HEAVY)
    demand = np.array([30.0, -10.0, 20.0, 0.5, -0.5, 3.0])
    result = alloc.allocate(demand)
    np.testing.assert_allclose(plant.step(result.forces, 0.01), demand, atol=1e-9)


def test_dead_band_curve_and_limits():
    plant = ThrusterPlant(HEAVY, ThrusterPlantParams(gain_forward=0.8, gain_reverse=1.2))
    s = np.array([0.1, -0.1, 10.0, -10.0, 100.0, -100.0, 0.0, 40.0])
    np.testing.assert_allclose(plant.steady_thrust(s),
                               [0.0, 0.0, 8.0, -12.0, 51.5, -40.2, 0.0, 32.0])
    with pytest.raises(ValueError, match='8 finite'):
        plant.steady_thrust([1.0] * 7)


def test_first_order_lag_is_exact_and_its_mean_is_the_impulse():
    tc, dt = 0.2, 0.05
    plant = ThrusterPlant(HEAVY, ThrusterPlantParams(time_constant=tc))
    s = np.full(8, 10.0)
    impulse, t = np.zeros(6), 0.0
    for _ in range(20):
        impulse += plant.step(s, dt) * dt
        t += dt
    np.testing.assert_allclose(plant.thrust, 10.0 * (1 - math.exp(-t / tc)), rtol=1e-12)
    # the integral of 10 (1 - e^(-t/tc)) through the geometry
    expected = plant.matrix @ s * (t - tc * (1 - math.exp(-t / tc)))
    np.testing.assert_allclose(impulse, expected, rtol=1e-12, atol=1e-12)


def test_a_failed_thruster_gives_nothing():
    plant = ThrusterPlant(HEAVY, ThrusterPlantParams(failed=(4,)))
    thrust = plant.steady_thrust(np.full(8, 10.0))
    assert thrust[4] == 0.0 and np.all(np.delete(thrust, 4) == 10.0)
    with pytest.raises(ValueError, match=r'indices \[8\]'):
        ThrusterPlant(HEAVY, ThrusterPlantParams(failed=(8,)))
    with pytest.raises(ValueError, match='time_constant'):
        ThrusterPlantParams(time_constant=-1.0)
