import math
from types import SimpleNamespace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from auv_common.core.frames import ARRAY_MATH, body_to_world
from auv_common.core.vehicle_parameters import DAMPING_LINEAR, DAMPING_QUADRATIC, MASS
from auv_sim_plant.dynamics import (
    PlantParams,
    derivative,
    initial_state,
    pose_and_body_twist,
    rk4,
    rk4_step,
    stacked_rk4,
)

PAPER, BODY = PlantParams(model='paper'), PlantParams(model='body')


def test_paper_plant_is_decoupled_table_1_dynamics():
    x = np.array([0, 0, 0, 0.3, 0.5, -0.4, 0.2, 0.1])
    tau_world = np.array([30.0, -20.0, 10.0, 2.0])
    tau_body = np.array([math.cos(0.3) * 30 + math.sin(0.3) * -20,
                         -math.sin(0.3) * 30 + math.cos(0.3) * -20, 10.0, 2.0])
    xd = derivative(x, tau_body, PAPER)
    vel = x[4:]
    expected = (tau_world - (np.array(DAMPING_LINEAR)
                             + np.array(DAMPING_QUADRATIC) * np.abs(vel)) * vel) / np.array(MASS)
    np.testing.assert_allclose(xd[:4], vel)
    np.testing.assert_allclose(xd[4:], expected, rtol=1e-12)


def test_body_plant_kinematics_and_coriolis():
    psi = 0.7
    x = np.array([1, 2, 3, psi, 0.5, 0.2, 0.1, 0.3])
    xd = derivative(x, np.zeros(4), BODY)
    np.testing.assert_allclose(xd[:4], body_to_world(psi, x[4:]))
    m = np.array(BODY.mass)
    u, v, w, r = x[4:]
    coriolis = np.array([-m[1] * v * r, m[0] * u * r, 0, (m[1] - m[0]) * u * v])
    damping = (np.array(BODY.damping_linear) + np.array(BODY.damping_quadratic)
               * np.abs(x[4:])) * x[4:]
    np.testing.assert_allclose(xd[4:], (-coriolis - damping) / m)


def test_current_acts_through_relative_velocity():
    plant = PlantParams(model='body', current=(0.2, 0.0, 0.0))
    # at rest facing north in a 0.2 m/s northward current the water pushes the vehicle forward
    xd = derivative(np.zeros(8), np.zeros(4), plant)
    assert xd[4] > 0 and xd[5] == 0
    # drifting with the current: no hydrodynamic force
    x = initial_state(plant, (0, 0, 0, 0), (0.2, 0, 0, 0))
    np.testing.assert_allclose(derivative(x, np.zeros(4), plant)[4:], 0.0, atol=1e-15)


def test_rk4_is_fourth_order():
    x0 = initial_state(BODY, (0, 0, 0, 0.2), (1.0, 0.3, -0.2, 0.2))
    tau = np.array([50.0, -10.0, 5.0, 3.0])

    def run(dt, t_end=2.0):
        x = x0.copy()
        for _ in range(int(round(t_end / dt))):
            x = rk4_step(x, tau, BODY, dt)
        return x
    ref = run(0.001)
    e1, e2 = np.linalg.norm(run(0.04) - ref), np.linalg.norm(run(0.02) - ref)
    assert 12.0 < e1 / e2 < 20.0       # ~16 for a 4th-order method


@settings(max_examples=50, deadline=None)
@given(st.lists(st.floats(-2.0, 2.0), min_size=4, max_size=4), st.floats(-3.0, 3.0))
def test_unforced_body_plant_loses_kinetic_energy(nu0, psi):
    # C is skew (nu^T C nu = 0): without current or wrench, 1/2 nu^T M nu only decreases
    m = np.array(BODY.mass)
    x = initial_state(BODY, (0, 0, 0, psi), nu0)
    energy = 0.5 * np.sum(m * x[4:] ** 2)
    for _ in range(20):
        x = rk4_step(x, np.zeros(4), BODY, 0.01)
        e = 0.5 * np.sum(m * x[4:] ** 2)
        assert e <= energy + 1e-12
        energy = e


def test_odometry_twist_is_body_frame_for_both_models():
    for plant in (PAPER, BODY):
        x = initial_state(plant, (0, 0, 0, 1.0), (1.0, 0.0, 0.0, 0.0))
        eta, nu = pose_and_body_twist(x, plant)
        np.testing.assert_allclose(nu, [1.0, 0.0, 0.0, 0.0], atol=1e-15)


@pytest.mark.parametrize('kwargs,match', [
    ({'model': 'boat'}, 'model must be one of'),
    ({'mass': (100, 0, 1, 1)}, r'mass\[1\] must be > 0'),
    ({'damping_quadratic': (1, 1, -1, 1)}, r'damping_quadratic\[2\] must be >= 0'),
    ({'current': (0.1, 0, 0)}, 'current must be'),
])
def test_invalid_plant_parameters_are_refused(kwargs, match):
    with pytest.raises(ValueError, match=match):
        PlantParams(**kwargs)


@pytest.mark.parametrize('model', ['paper', 'body'])
def test_stacked_rk4_is_rk4_of_each_run_bit_for_bit(model):
    # the batch's form (every axis of every run per numpy call) against the float form
    # the plant node runs, for runs that differ in state, wrench, parameters and current
    rng = np.random.default_rng(7)
    n = 5
    x = rng.normal(0.0, 1.0, (8, n))
    tau = rng.normal(0.0, 50.0, (4, n))
    runs = [PlantParams(model=model, mass=tuple(rng.uniform(20, 150, 4)),
                        damping_linear=tuple(rng.uniform(0, 10, 4)),
                        damping_quadratic=tuple(rng.uniform(10, 400, 4)))
            for _ in range(n)]
    current = rng.normal(0.0, 0.2, (3, n)) if model == 'body' else np.zeros((3, n))
    stacked = SimpleNamespace(model=model, **{
        f: np.array([getattr(p, f) for p in runs]).T
        for f in ('mass', 'damping_linear', 'damping_quadratic')})
    got = stacked_rk4(x, tau, stacked, current, 0.01, ARRAY_MATH)
    for i, p in enumerate(runs):
        want = rk4(x[:, i].tolist(), tau[:, i].tolist(), p, current[:, i].tolist(), 0.01)
        assert got[:, i].tolist() == want, i
