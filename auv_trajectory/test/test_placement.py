"""A path placed at the vehicle and started from rest: it starts on the vehicle's pose and
heading, keeps the path's shape, is continuous in pose, rate and acceleration, stays
within the motion limits, and a path beyond them is refused with the reason."""
from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from auv_trajectory.placement import (
    SMOOTHSTEP_PEAK_SLOPE,
    Hold,
    MotionLimits,
    PathClock,
    Placed,
    path_extremes,
    ramp_time,
    started,
    stopped,
)
from auv_trajectory.trajectories import make_trajectory

VEHICLE = (3.0, -2.0, 1.5, 0.7)
LIMITS = MotionLimits()                 # the installed profiles' limits


def circle():
    return make_trajectory('paper-circle')


def samples(sampler, t0: float, t1: float, dt: float = 0.01):
    times = np.arange(t0, t1, dt)
    rows = [sampler(t) for t in times]
    return (times, np.array([r.eta for r in rows]), np.array([r.eta_dot for r in rows]),
            np.array([r.eta_ddot for r in rows]))


def assert_derivatives_consistent(times, eta, eta_dot, eta_ddot, tol: float) -> None:
    """The rates are the poses' derivative and the accelerations the rates' (central
    differences), so the reference is what a vehicle can follow."""
    dt = times[1] - times[0]
    np.testing.assert_allclose((eta[2:] - eta[:-2]) / (2 * dt), eta_dot[1:-1], atol=tol)
    np.testing.assert_allclose((eta_dot[2:] - eta_dot[:-2]) / (2 * dt), eta_ddot[1:-1],
                               atol=tol)


def test_a_placed_path_starts_on_the_vehicle_with_its_heading_and_keeps_its_shape() -> None:
    path = circle().path.sample
    placed = Placed(path, VEHICLE)
    np.testing.assert_allclose(placed(0.0).eta, VEHICLE, atol=1e-12)
    # the same distances between any two of its points as the path's own
    times = np.linspace(0.0, 300.0, 13)
    own = np.array([path(t).eta[:3] for t in times])
    moved = np.array([placed(t).eta[:3] for t in times])
    np.testing.assert_allclose(np.linalg.norm(own[:, None] - own[None], axis=2),
                               np.linalg.norm(moved[:, None] - moved[None], axis=2), atol=1e-9)
    # the start velocity turned by the heading difference: along the vehicle's heading
    # as the path's was along its own
    v0, v = path(0.0).eta_dot, placed(0.0).eta_dot
    turn = VEHICLE[3] - path(0.0).eta[3]
    assert math.atan2(v[1], v[0]) == pytest.approx(math.atan2(v0[1], v0[0]) + turn)
    assert_derivatives_consistent(*samples(placed, 0.0, 20.0), tol=1e-6)


def test_the_path_clock_ramps_its_rate_smoothly() -> None:
    clock = PathClock(t0=2.0, s0=5.0, r0=0.0, r1=1.0, ramp=4.0)
    assert clock.at(1.0) == (5.0, 0.0, 0.0)
    s, rate, accel = clock.at(6.0)
    assert (rate, accel) == (1.0, 0.0) and s == pytest.approx(5.0 + 2.0)   # half the ramp
    times = np.arange(0.0, 10.0, 0.001)
    s, rate, accel = np.array([clock.at(t) for t in times]).T
    np.testing.assert_allclose(np.gradient(s, times)[1:-1], rate[1:-1], atol=1e-5)
    np.testing.assert_allclose(np.gradient(rate, times)[1:-1], accel[1:-1], atol=1e-3)
    assert accel.max() == pytest.approx(SMOOTHSTEP_PEAK_SLOPE / 4.0, rel=1e-4)


def test_a_started_path_starts_at_rest_on_the_vehicle_and_joins_the_placed_path() -> None:
    traj = circle()
    ramp = ramp_time(path_extremes(traj.path.sample), LIMITS)
    ref = started(traj.path.sample, VEHICLE, t0=10.0, ramp=ramp)
    for t in (0.0, 9.99, 10.0):                 # before the start too: at rest there
        r = ref(t)
        np.testing.assert_allclose(r.eta, VEHICLE, atol=1e-12)
        assert not r.eta_dot.any() and not r.eta_ddot.any()
    assert_derivatives_consistent(*samples(ref, 9.0, 10.0 + ramp + 5.0, 0.001), tol=1e-6)
    # after the ramp: the placed path, half a ramp of path time behind
    placed = Placed(traj.path.sample, VEHICLE)
    t = 10.0 + ramp + 30.0
    np.testing.assert_allclose(ref(t).eta, placed(t - 10.0 - ramp / 2).eta, atol=1e-9)


@pytest.mark.parametrize('scenario,values', [
    ('paper-circle', {}),
    ('helix', {'radius': 2.0, 'angular_rate': 0.1, 'descent_rate': 0.1}),
    ('lawnmower', {'lawnmower_speed': 0.4, 'lawnmower_spacing': 3.0,
                   'lawnmower_leg_length': 10.0}),
    ('waypoints', {}),
])
def test_a_started_and_stopped_path_stays_within_the_limits(scenario, values) -> None:
    traj = make_trajectory(scenario, **values)
    ext = path_extremes(traj.path.sample, traj.end_time)
    ramp = ramp_time(ext, LIMITS)
    ref = started(traj.path.sample, VEHICLE, 0.0, ramp, traj.end_time)
    stop_at = ramp * 0.6                        # in the middle of the ramp up
    halt = stopped(ref, stop_at)
    for sampler, (t0, t1) in ((ref, (0.0, ramp + 60.0)), (halt, (stop_at, stop_at + ramp + 5))):
        _, _, eta_dot, eta_ddot = samples(sampler, t0, t1)
        assert np.linalg.norm(eta_dot[:, :3], axis=1).max() <= LIMITS.max_speed + 1e-9
        assert np.linalg.norm(eta_ddot[:, :3], axis=1).max() <= LIMITS.max_acceleration + 1e-9
        assert np.abs(eta_dot[:, 3]).max() <= LIMITS.max_yaw_rate + 1e-9
        assert np.abs(eta_ddot[:, 3]).max() <= LIMITS.max_yaw_acceleration + 1e-9
    # the stop joins the running reference and comes to rest for good
    np.testing.assert_allclose(halt(stop_at).eta, ref(stop_at).eta, atol=1e-12)
    np.testing.assert_allclose(halt(stop_at).eta_dot, ref(stop_at).eta_dot, atol=1e-12)
    assert halt.at_rest(stop_at + halt.clock.ramp) and not halt.at_rest(stop_at)
    end = halt(stop_at + halt.clock.ramp + 100.0)
    assert not end.eta_dot.any() and not end.eta_ddot.any()


@settings(max_examples=30, deadline=None)
@given(x=st.floats(-50, 50), y=st.floats(-50, 50), z=st.floats(0, 100),
       psi=st.floats(-math.pi, math.pi), speed=st.floats(0.15, 2.0),
       accel=st.floats(0.05, 1.0))
def test_the_ramp_keeps_any_placement_within_any_limits_the_path_fits(x, y, z, psi, speed,
                                                                      accel) -> None:
    traj = circle()                             # 0.1 m/s, 1e-3 m/s^2, no yaw motion
    limits = MotionLimits(max_speed=speed, max_acceleration=accel)
    ramp = ramp_time(path_extremes(traj.path.sample), limits)
    _, eta, eta_dot, eta_ddot = samples(started(traj.path.sample, (x, y, z, psi), 0.0, ramp),
                                        0.0, ramp + 1.0, 0.02)
    np.testing.assert_allclose(eta[0], (x, y, z, psi), atol=1e-9)
    assert np.linalg.norm(eta_dot[:, :3], axis=1).max() <= speed + 1e-9
    assert np.linalg.norm(eta_ddot[:, :3], axis=1).max() <= accel + 1e-9


@pytest.mark.parametrize('limits,message', [
    (MotionLimits(max_speed=0.05), 'moves at up to 0.1 m/s, above max_speed 0.05 m/s'),
    (MotionLimits(max_acceleration=0.0005), 'not below max_acceleration 0.0005'),
])
def test_a_path_beyond_the_limits_is_refused_with_the_limit(limits, message) -> None:
    with pytest.raises(ValueError, match=message):
        ramp_time(path_extremes(circle().path.sample), limits)


def test_a_path_with_yaw_motion_beyond_the_yaw_limits_is_refused() -> None:
    helix = make_trajectory('helix', radius=1.0, angular_rate=1.0, descent_rate=0.1)
    with pytest.raises(ValueError, match='max_yaw_rate'):
        ramp_time(path_extremes(helix.path.sample), MotionLimits(max_speed=5.0,
                                                                 max_acceleration=5.0))


@pytest.mark.parametrize('key', ['max_speed', 'max_acceleration', 'max_yaw_rate',
                                 'max_yaw_acceleration'])
@pytest.mark.parametrize('value', [0.0, -1.0, math.inf, math.nan])
def test_a_limit_must_be_positive_and_finite(key, value) -> None:
    with pytest.raises(ValueError, match=key):
        MotionLimits(**{key: value})


def test_a_hold_is_at_rest_on_its_pose_and_refuses_a_non_finite_one() -> None:
    r = Hold(VEHICLE)(123.0)
    np.testing.assert_array_equal(r.eta, VEHICLE)
    assert not r.eta_dot.any() and not r.eta_ddot.any()
    with pytest.raises(ValueError, match='hold pose'):
        Hold((0.0, math.nan, 0.0, 0.0))


@pytest.mark.parametrize('scenario', ['paper-circle', 'paper-spiral'])
def test_the_extremes_of_a_float_path_at_once_are_those_sample_by_sample(scenario) -> None:
    path = make_trajectory(scenario).path
    one_by_one = path_extremes(path.sample, horizon=60.0)
    at_once = path_extremes(path.sample, horizon=60.0, values=path.values)
    np.testing.assert_allclose(list(vars(at_once).values()), list(vars(one_by_one).values()),
                               rtol=1e-12, atol=1e-15)
