"""The start on request (pure): nothing to reference before the vehicle's pose, a hold that
follows the vehicle until the controller is active and then stays, a start that needs an
active controller and a fresh pose, a hold that brings the path to rest, and the
controller's deactivation ending whatever ran."""
from __future__ import annotations

import numpy as np
import pytest

from auv_trajectory.placement import MotionLimits
from auv_trajectory.start_on_request import StartOnRequest
from auv_trajectory.trajectories import make_trajectory

POSE = (3.0, -2.0, 1.5, 0.7)
MOVED = (3.5, -2.2, 1.4, 0.8)


def here(s: StartOnRequest, t: float) -> np.ndarray:
    return s.sampler(t).eta


@pytest.fixture
def s() -> StartOnRequest:
    return StartOnRequest(MotionLimits(), pose_timeout=1.0)


def test_no_reference_until_the_vehicle_has_a_pose(s) -> None:
    assert s.sampler is None and s.mode == 'waiting'
    s.on_controller(True, 0.0)
    assert s.sampler is None
    ok, message = s.hold(0.0)
    assert not ok and 'no odometry' in message


def test_the_hold_follows_the_vehicle_until_activation_then_stays(s) -> None:
    assert s.on_pose(POSE, 0.0)
    assert s.mode == 'following'
    np.testing.assert_array_equal(here(s, 0.0), POSE)
    assert not s.on_pose(MOVED, 0.1)           # the next window has it
    np.testing.assert_array_equal(here(s, 0.1), MOVED)
    assert 'holding at (3.50, -2.20, 1.40) m' in s.on_controller(True, 0.2)
    assert s.mode == 'holding'
    assert not s.on_pose(POSE, 0.3)                    # frozen where it was at activation
    np.testing.assert_array_equal(here(s, 5.0), MOVED)
    r = s.sampler(5.0)
    assert not r.eta_dot.any() and not r.eta_ddot.any()


def test_a_pose_after_the_activation_is_held_at_once(s) -> None:
    s.on_controller(True, 0.0)
    s.on_pose(POSE, 0.1)
    assert s.mode == 'holding'
    np.testing.assert_array_equal(here(s, 0.1), POSE)


@pytest.mark.parametrize('active', [None, False])
def test_start_needs_an_active_controller(s, active) -> None:
    s.on_pose(POSE, 0.0)
    if active is not None:
        s.on_controller(active, 0.0)
    ok, message = s.start(make_trajectory(), 0.5)
    assert not ok and 'activate it first' in message
    assert s.mode == 'following'


def test_start_needs_a_fresh_pose(s) -> None:
    s.on_pose(POSE, 0.0)
    s.on_controller(True, 0.0)
    ok, message = s.start(make_trajectory(), 1.5)
    assert not ok and 'no odometry from the vehicle for more than 1 s' in message
    assert s.mode == 'holding'


def test_start_places_the_path_at_the_vehicle_a_second_start_is_refused(s) -> None:
    s.on_pose(POSE, 0.0)
    s.on_controller(True, 0.0)
    s.on_pose(MOVED, 0.5)                   # the vehicle drifted while held
    ok, message = s.start(make_trajectory(), 0.6)
    assert ok and message.startswith('tracking paper-circle from (3.50, -2.20, 1.40) m')
    assert s.mode == 'tracking'
    np.testing.assert_allclose(here(s, 0.6), MOVED, atol=1e-12)
    assert np.linalg.norm(s.sampler(30.0).eta_dot[:3]) == pytest.approx(0.1)
    ok, message = s.start(make_trajectory(), 1.0)
    assert not ok and 'already tracking paper-circle; hold first' in message


def test_hold_brings_the_path_to_rest_then_it_may_start_again(s) -> None:
    s.on_pose(POSE, 0.0)
    s.on_controller(True, 0.0)
    s.start(make_trajectory(), 0.0)
    ok, message = s.hold(20.0)
    assert ok and 'stopping paper-circle along its path' in message
    assert s.mode == 'stopping'
    ok, message = s.start(make_trajectory(), 20.1)
    assert not ok and 'still coming to rest' in message
    s.update(30.0)
    assert s.mode == 'holding'
    rest = here(s, 30.0)
    assert not s.sampler(40.0).eta_dot.any()
    np.testing.assert_array_equal(here(s, 40.0), rest)
    assert s.hold(31.0) == (True, 'already holding')
    s.on_pose(MOVED, 31.0)
    assert s.start(make_trajectory(), 31.0)[0]
    np.testing.assert_allclose(here(s, 31.0), MOVED, atol=1e-12)


def test_a_path_that_ended_may_start_again(s) -> None:
    s.on_pose(POSE, 0.0)
    s.on_controller(True, 0.0)
    waypoints = make_trajectory('waypoints')
    assert s.start(waypoints, 0.0)[0]
    end = waypoints.end_time + 10.0
    s.on_pose(MOVED, end)
    assert s.start(waypoints, end)[0]


def test_the_controller_leaving_active_ends_the_path_and_the_hold_follows_again(s) -> None:
    s.on_pose(POSE, 0.0)
    s.on_controller(True, 0.0)
    s.start(make_trajectory(), 0.0)
    s.on_pose(MOVED, 50.0)
    assert 'tracking ended' in s.on_controller(False, 50.0)
    assert s.mode == 'following'
    np.testing.assert_array_equal(here(s, 50.0), MOVED)
    s.on_pose(POSE, 51.0)
    s.on_controller(True, 52.0)                     # holds where the vehicle is now
    np.testing.assert_array_equal(here(s, 60.0), POSE)


def test_a_path_beyond_the_limits_is_refused_and_the_hold_stays(s) -> None:
    s.limits = MotionLimits(max_speed=0.05)
    s.on_pose(POSE, 0.0)
    s.on_controller(True, 0.0)
    ok, message = s.start(make_trajectory(), 0.0)
    assert not ok and 'start refused: paper-circle: the path moves at up to 0.1 m/s' in message
    assert s.mode == 'holding'
    np.testing.assert_array_equal(here(s, 10.0), POSE)
