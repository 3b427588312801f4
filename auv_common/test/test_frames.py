import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from auv_common.core import frames

angles = st.floats(min_value=-50.0, max_value=50.0, allow_nan=False)
vec4 = st.lists(st.floats(min_value=-1e3, max_value=1e3), min_size=4, max_size=4)


@given(angles)
def test_wrap_angle_range_and_equivalence(a):
    w = frames.wrap_angle(a)
    assert -math.pi <= w < math.pi
    assert math.isclose(math.cos(w), math.cos(a), abs_tol=1e-9)
    assert math.isclose(math.sin(w), math.sin(a), abs_tol=1e-9)


@given(angles)
def test_yaw_quaternion_round_trip(psi):
    q = frames.yaw_to_quaternion(psi)
    assert math.isclose(sum(c * c for c in q), 1.0, rel_tol=1e-12)
    assert abs(frames.wrap_angle(frames.quaternion_to_yaw(*q) - psi)) < 1e-12


@given(angles, vec4)
def test_world_body_rotations_are_inverse_and_match_j(psi, v):
    v = np.array(v)
    j = frames.rotation_j(psi)
    np.testing.assert_allclose(j @ j.T, np.eye(4), atol=1e-15)
    np.testing.assert_allclose(frames.body_to_world(psi, v), j @ v, atol=1e-9)
    np.testing.assert_allclose(frames.world_to_body(psi, v), j.T @ v, atol=1e-9)
    np.testing.assert_allclose(frames.world_to_body(psi, frames.body_to_world(psi, v)), v,
                               atol=1e-9)


def test_body_x_axis_points_along_heading():
    # NED/FRD: heading pi/2 is east, so forward motion is +y in the world
    np.testing.assert_allclose(frames.body_to_world(math.pi / 2, np.array([1.0, 0, 0, 0])),
                               [0.0, 1.0, 0.0, 0.0], atol=1e-15)


@given(angles, vec4, vec4)
def test_odometry_round_trip_gives_world_rate(psi, pos, nu):
    eta = np.array([*pos[:3], frames.wrap_angle(psi)])
    nu = np.array(nu)
    eta_m, eta_dot = frames.state_from_odometry(*frames.odometry_fields(eta, nu))
    np.testing.assert_allclose(eta_m[:3], eta[:3])
    assert abs(frames.wrap_angle(eta_m[3] - eta[3])) < 1e-12
    np.testing.assert_allclose(eta_dot, frames.rotation_j(eta[3]) @ nu, atol=1e-9)


@given(st.lists(st.floats(-1e4, 1e4), min_size=11, max_size=11),
       st.floats(-50.0, 50.0))
def test_reference_lists_received_are_the_message_round_trip(v, psi):
    eta_d, eta_d_dot, eta_d_ddot = [*v[:3], psi], v[3:7], v[7:]
    assert frames.reference_lists_received(eta_d, eta_d_dot, eta_d_ddot) == \
        frames.reference_lists_from_fields(*frames.reference_fields(eta_d, eta_d_dot,
                                                                    eta_d_ddot))


def test_reference_arrays_received_are_each_rows_round_trip():
    rng = np.random.default_rng(3)
    eta_d, eta_d_dot, eta_d_ddot = (rng.normal(0.0, 20.0, (200, 4)) for _ in range(3))
    arrays = frames.reference_arrays_received(eta_d, eta_d_dot, eta_d_ddot)
    assert all(a.shape == (200, 4) for a in arrays)
    for row, a, b, c in zip(zip(*arrays), eta_d, eta_d_dot, eta_d_ddot):
        expect = frames.reference_lists_received(a.tolist(), b.tolist(), c.tolist())
        np.testing.assert_allclose(np.array(row), np.array(expect), rtol=1e-15, atol=1e-15)


euler = st.tuples(st.floats(-3.1, 3.1), st.floats(-1.5, 1.5), st.floats(-3.1, 3.1))


@given(euler, st.lists(st.floats(-1e3, 1e3), min_size=3, max_size=3))
def test_enu_ned_pose_is_its_own_inverse_and_keeps_any_attitude(angles, position):
    q = frames.euler_to_quaternion(*angles)
    p_ned, q_ned = frames.enu_to_ned_pose(position, q)
    p_back, q_back = frames.ned_to_enu_pose(p_ned, q_ned)
    np.testing.assert_allclose(p_back, position)
    assert abs(abs(np.dot(q_back, q)) - 1.0) < 1e-12           # the same rotation
    assert p_ned == (position[1], position[0], -position[2])


@given(st.floats(-3.1, 3.1))
def test_a_yaw_in_enu_is_pi_half_minus_the_yaw_in_ned(psi_enu):
    _, q_ned = frames.enu_to_ned_pose((0.0, 0.0, 0.0), frames.yaw_to_quaternion(psi_enu))
    assert abs(frames.wrap_angle(frames.quaternion_to_yaw(*q_ned) - (math.pi / 2 - psi_enu))) \
        < 1e-12
    assert max(map(abs, frames.quaternion_to_roll_pitch(*q_ned))) < 1e-12     # still level


def test_an_enu_flu_attitude_keeps_its_roll_and_pitch_in_ned_frd():
    # pitched nose up 0.3 rad heading north in NED: in ENU/FLU the same body pitches up
    # too (FLU pitch is about the left axis: nose up is negative)
    q_ned = frames.euler_to_quaternion(0.0, 0.3, 0.0)
    _, q_enu = frames.ned_to_enu_pose((0.0, 0.0, 0.0), q_ned)
    roll, pitch = frames.quaternion_to_roll_pitch(*q_enu)
    assert abs(roll) < 1e-12 and abs(pitch + 0.3) < 1e-12
    assert abs(frames.quaternion_to_yaw(*q_enu) - math.pi / 2) < 1e-12     # north = +y_enu


def test_the_reference_conversion_maps_world_vectors_and_is_its_own_inverse():
    fields = frames.reference_fields(np.array([1.0, 2.0, 3.0, 0.4]),
                                     np.array([0.1, 0.2, 0.3, 0.5]),
                                     np.array([0.01, 0.02, 0.03, 0.05]))
    enu = frames.reference_to_ned('odom', *fields)
    assert enu[0] == (2.0, 1.0, -3.0) and enu[2] == (0.2, 0.1, -0.3)
    assert enu[3][2] == -0.5 and enu[5][2] == -0.05            # a yaw rate turns the other way
    back = frames.reference_to_ned('odom', *enu)
    np.testing.assert_allclose(np.concatenate(back), np.concatenate(fields), atol=1e-15)
    assert frames.reference_to_ned('odom_ned', *fields) == fields


def test_roll_pitch_of_arrays_equal_those_of_floats():
    qs = [frames.euler_to_quaternion(a, b, c) for a, b, c in
          ((0.1, 0.2, 0.3), (3.0, -1.0, 2.0), (0.0, 1.5707963267948966, 0.0))]
    cols = np.array(qs).T
    roll, pitch = frames.quaternion_to_roll_pitch(*cols, frames.ARRAY_MATH)
    for q, r, p in zip(qs, roll, pitch):
        assert (r, p) == pytest.approx(frames.quaternion_to_roll_pitch(*q), abs=1e-15)
