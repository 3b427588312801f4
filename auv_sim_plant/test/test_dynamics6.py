"""The 6-DOF body plant: energy without input or damping (conserved to RK4's order),
the righting moment (the small-angle period the metacentric height gives), damping."""
import dataclasses
import math

import numpy as np
import pytest

from auv_sim_plant.dynamics6 import (
    BLUEROV2_HEAVY,
    VEHICLES,
    Body6Params,
    coriolis,
    derivative,
    energy,
    initial_state,
    rk4_step,
)

UNDAMPED = {name: dataclasses.replace(p, damping_linear=(0.0,) * 6,
                                      damping_quadratic=(0.0,) * 6)
            for name, p in VEHICLES.items()}


def energy_drift(params, dt, seconds=20.0):
    x = initial_state([0, 0, 1, 0.3, -0.2, 0.5], [0.3, -0.2, 0.1, 0.4, -0.3, 0.2])
    e0, worst = energy(x, params), 0.0
    for _ in range(round(seconds / dt)):
        x = rk4_step(x, np.zeros(6), params, dt)
        worst = max(worst, abs(energy(x, params) - e0))
    return worst


@pytest.mark.parametrize('name', sorted(VEHICLES))
def test_energy_is_conserved_to_the_integrators_order(name):
    # a tumbling, sinking (BlueROV2: W > B) vehicle: kinetic + potential of W and B
    coarse, fine = (energy_drift(UNDAMPED[name], dt) for dt in (0.04, 0.02))
    assert fine < 1e-4
    assert coarse / fine > 2 ** 3.5        # RK4: the error shrinks at least ~ dt^4


def test_coriolis_does_no_work():
    rng = np.random.default_rng(0)
    for params in VEHICLES.values():
        nu = rng.normal(size=6)
        assert abs(nu @ np.array(coriolis(params.m, nu))) < 1e-12 * np.abs(nu).sum() ** 3


def roll_history(params, phi0, seconds, dt=0.005, axis=3):
    x = initial_state([0, 0, 0, 0, 0, 0])
    x[axis] = phi0
    out = [x[axis]]
    for _ in range(round(seconds / dt)):
        x = rk4_step(x, np.zeros(6), params, dt)
        out.append(x[axis])
    return np.array(out), dt


def period(history, dt):
    up = np.nonzero((history[:-1] < 0) & (history[1:] >= 0))[0]
    crossings = up + history[up] / (history[up] - history[up + 1])   # interpolated
    return float(np.mean(np.diff(crossings))) * dt


@pytest.mark.parametrize('axis,inertia_index', [(3, 0), (4, 1)])
def test_heeled_vehicle_rights_itself_with_its_metacentric_period(axis, inertia_index):
    # neutral buoyancy so that only the righting moment acts: W = B, BG_z = 1 cm
    neutral = dataclasses.replace(UNDAMPED['bluerov2-heavy'],
                                  weight=BLUEROV2_HEAVY.buoyancy)
    total = neutral.inertia[inertia_index] + neutral.added_mass[3 + inertia_index]
    expected = 2 * math.pi * math.sqrt(total / (neutral.weight * neutral.bg_z))
    history, dt = roll_history(neutral, 0.02, 6 * expected, axis=axis)
    assert period(history, dt) == pytest.approx(expected, rel=2e-3)
    assert np.max(np.abs(history[-200:])) > 0.019        # undamped: no decay
    # with the published damping it settles (roll damping is quadratic only: the
    # amplitude falls like 1/t, not exponentially)
    damped = dataclasses.replace(BLUEROV2_HEAVY, weight=BLUEROV2_HEAVY.buoyancy)
    history, _ = roll_history(damped, 0.2, 60.0, axis=axis)
    assert np.max(np.abs(history[-1000:])) < 0.1 * 0.2


def test_at_rest_level_and_neutral_nothing_moves():
    neutral = dataclasses.replace(BLUEROV2_HEAVY, weight=BLUEROV2_HEAVY.buoyancy)
    assert np.all(derivative(initial_state([1, 2, 3, 0, 0, 0.7]), np.zeros(6), neutral) == 0)
    # the real vehicle is 1 N heavier than it is buoyant: it sinks (NED: z grows)
    x = initial_state([0, 0, 0, 0, 0, 0])
    assert derivative(x, np.zeros(6), BLUEROV2_HEAVY)[8] > 0


def test_bad_parameters_are_refused():
    with pytest.raises(ValueError, match='inertia'):
        dataclasses.replace(BLUEROV2_HEAVY, inertia=(0.26, 0.0, 0.37))
    with pytest.raises(ValueError, match='added_mass'):
        Body6Params(name='x', mass=1.0, inertia=(1, 1, 1), added_mass=(0,) * 5,
                    damping_linear=(0,) * 6, damping_quadratic=(0,) * 6, weight=1,
                    buoyancy=1)
    with pytest.raises(ValueError, match='attitude_hold'):
        dataclasses.replace(BLUEROV2_HEAVY, attitude_hold=(-1.0, 0.0))


def test_the_attitude_hold_is_the_vehicles_own_roll_and_pitch_loop():
    from auv_sim_plant.vehicle import Body6Run
    tau = (10.0, -2.0, 3.0, 0.5)
    for name in VEHICLES:
        run = Body6Run(name, [0.0] * 4, [0.0] * 4)
        run.x[3], run.x[4], run.x[9], run.x[10] = 0.1, -0.05, 0.2, 0.3
        k, c = VEHICLES[name].attitude_hold
        np.testing.assert_array_equal(run.demand6(tau), [10.0, -2.0, 3.0, -k * 0.1 - c * 0.2,
                                                         k * 0.05 - c * 0.3, 0.5])
        assert run.holds == (name == 'bluerov2-heavy')
    # sampled once per step: a tenth of its faster natural period at most
    heavy = VEHICLES['bluerov2-heavy']
    omega = math.sqrt(heavy.attitude_hold[0] / min(heavy.m[3, 3], heavy.m[4, 4]))
    assert heavy.hold_max_dt == pytest.approx(0.2 * math.pi / omega)
    assert VEHICLES['paper'].hold_max_dt == math.inf
