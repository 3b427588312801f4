"""Slotine-Li law: regressor identity, baselines, robust adaptation (its Lyapunov function
along a simulated run: auv_sim_plant/test/test_slotine_li_closed_loop.py)."""
import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from auv_adaptive_control.adaptation import AdaptationParams, projection_bounds
from auv_adaptive_control.laws.base import AdaptiveController
from auv_adaptive_control.laws.slotine_li import (
    SlotineLiParams,
    reference_velocities,
    slotine_li_regressor,
)
from auv_common.core.reference import ReferenceSample
from auv_common.core.vehicle_parameters import DAMPING_LINEAR, DAMPING_QUADRATIC, MASS

THETA = np.array(SlotineLiParams.theta_of(MASS, DAMPING_LINEAR, DAMPING_QUADRATIC))
M = np.array(MASS)


def plant_side(nu, nu_r, nu_r_dot):
    """M nu_r' + C(nu) nu_r + D(nu) nu_r written out from docs/control.md section 3."""
    u, v, w, r = nu
    c = np.array([[0, 0, 0, -M[1] * v], [0, 0, 0, M[0] * u], [0, 0, 0, 0],
                  [M[1] * v, -M[0] * u, 0, 0]])
    d = np.diag(np.array(DAMPING_LINEAR) + np.array(DAMPING_QUADRATIC) * np.abs(nu))
    return M * nu_r_dot + c @ nu_r + d @ nu_r


vec = st.lists(st.floats(-2, 2), min_size=4, max_size=4).map(np.array)


@given(vec, vec, vec)
def test_regressor_times_theta_is_the_model(nu, nu_r, nu_r_dot):
    y = slotine_li_regressor(nu, nu_r, nu_r_dot)
    np.testing.assert_allclose(y @ THETA, plant_side(nu, nu_r, nu_r_dot), atol=1e-9)


@given(vec)
def test_coriolis_does_no_work(nu):
    # nu^T C(nu) nu = 0: with nu_r = nu, no acceleration and no damping, Y theta = C nu
    masses_only = np.r_[THETA[:4], np.zeros(8)]
    assert abs(nu @ (slotine_li_regressor(nu, nu, np.zeros(4)) @ masses_only)) < 1e-9


def test_reference_velocity_derivative_is_exact():
    # nu_r(t) along a motion; compare its finite difference with the analytic nu_r'
    ref = lambda t: ReferenceSample(np.array([math.sin(t), math.cos(2 * t), 0.3 * t, 0.5 * t]),
                                    np.array([math.cos(t), -2 * math.sin(2 * t), 0.3, 0.5]),
                                    np.array([-math.sin(t), -4 * math.cos(2 * t), 0.0, 0.0]))
    lam = np.array([1.0, 2.0, 3.0, 4.0])
    eta = lambda t: np.array([0.1 * t, 0.2 * t * t, 0.0, 0.8 * t])
    eta_dot = lambda t: np.array([0.1, 0.4 * t, 0.0, 0.8])
    t, h = 0.7, 1e-6
    _, _, a, _ = reference_velocities(eta(t - h), eta_dot(t - h), ref(t - h), lam)
    _, _, b, _ = reference_velocities(eta(t + h), eta_dot(t + h), ref(t + h), lam)
    _, _, _, nr_dot = reference_velocities(eta(t), eta_dot(t), ref(t), lam)
    np.testing.assert_allclose((b - a) / (2 * h), nr_dot, atol=1e-5)


def test_computed_torque_and_pd_do_not_adapt():
    ct = AdaptiveController(SlotineLiParams(gamma=(0.0,) * 12))
    r = ReferenceSample(np.array([1.0, 0, 0, 0]), np.array([0.5, 0, 0, 0]), np.zeros(4))
    theta0 = ct.theta_hat.copy()
    for k in range(10):
        ct.update(k * 10_000_000, np.zeros(4), np.zeros(4), r)
    np.testing.assert_array_equal(ct.theta_hat, theta0)


def test_projection_keeps_estimates_in_bounds_and_masses_positive():
    low, high = projection_bounds(THETA, (0.25, 2.0))
    assert all(lo > 0 for lo in low[:4])
    assert low[5] == 0.0 and 0.0 < high[5] < math.inf   # Yv nominal 0: bounded all the same
    a = AdaptationParams(mode='projection', low=low, high=high)
    wild = THETA * np.linspace(-5, 5, 12)
    p = a.project(wild)
    assert np.all(p >= np.array(low)) and np.all(p <= np.array(high))


def test_leakage_pulls_towards_prior_and_deadzone_stops_adaptation():
    params = SlotineLiParams(gamma=(10.0,) * 12)
    r = ReferenceSample(np.zeros(4), np.zeros(4), np.zeros(4))
    leak = AdaptiveController(params, AdaptationParams(mode='leakage', sigma=1.0))
    leak.theta_hat = leak.theta_prior + 1.0            # displaced, with zero error
    leak.update(0, np.zeros(4), np.zeros(4), r)
    leak.update(10_000_000, np.zeros(4), np.zeros(4), r)
    assert np.all(leak.theta_hat < leak.theta_prior + 1.0)
    dz = AdaptiveController(params, AdaptationParams(mode='deadzone', deadzone=1.0))
    eta = np.array([0.001, 0, 0, 0])                   # |s| = 0.05 < 1
    dz.update(0, eta, np.zeros(4), r)
    dz.update(10_000_000, eta, np.zeros(4), r)
    np.testing.assert_array_equal(dz.theta_hat, dz.theta_prior)


@pytest.mark.parametrize('kwargs,match', [
    (dict(gamma=(1.0,) * 11), 'gamma must have 12'),
    (dict(theta0=(1.0,) * 12 + (2.0,)), 'theta0 must have 12'),
    (dict(k_d=(1.0, 1.0, 1.0, -1.0)), r'k_d\[3\] must be > 0'),
])
def test_invalid_slotine_li_parameters_are_refused(kwargs, match):
    with pytest.raises(ValueError, match=match):
        SlotineLiParams(**kwargs)
