import math

import numpy as np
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
