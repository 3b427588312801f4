"""The bulk decoders of the bag analysis against the per-message decoders, on messages
serialised by rclpy and by cdr.py, with other frame ids, string lengths, covariances,
garbage and truncations. No DDS."""
from __future__ import annotations

import numpy as np
import pytest
from geometry_msgs.msg import Transform, Twist, WrenchStamped
from nav_msgs.msg import Odometry
from rclpy.serialization import serialize_message
from trajectory_msgs.msg import MultiDOFJointTrajectory, MultiDOFJointTrajectoryPoint

from auv_bag import bulk
from auv_bag.analysis import pair_estimates
from auv_common.core.reference import ReferenceSample
from auv_common.ros import messages

RNG = np.random.default_rng(7)
FRAMES = [('odom_ned', 'base_link_frd'), ('odom', 'base_link'), ('map', 'auv/base_link'),
          ('world_ned', 'vehicle_frd')]


def _odometry(t_ns: int, frames: tuple[str, str], covariance: bool) -> bytes:
    msg = Odometry()
    msg.header.frame_id, msg.child_frame_id = frames
    eta, nu = RNG.normal(size=4), RNG.normal(size=4)
    messages.fill_odometry(msg, t_ns, eta, nu)
    if covariance:
        msg.pose.covariance = RNG.normal(size=36).tolist()
        msg.twist.covariance = RNG.normal(size=36).tolist()
    return serialize_message(msg)


def test_odometry_in_bulk_equals_each_message_decoded_alone() -> None:
    data = [_odometry(1_700_000_000_000_000_000 + 10_000_000 * i, FRAMES[i % 4], i % 3 == 0)
            for i in range(200)]
    data += [messages.odometry_bytes(5 + i, RNG.normal(size=4), RNG.normal(size=4),
                                     *FRAMES[i % 2]) for i in range(50)]
    data.append(data[2] + bytes(8))     # trailing bytes: rclpy reads it, so does the bulk
    garbage = [b'', b'\x00\x01\x00\x00', data[0][:-9], b'\x01\x00' + data[1][2:]]
    decoded = bulk.odometry_states(data + garbage)
    assert decoded.malformed == list(range(len(data), len(data) + len(garbage)))
    np.testing.assert_array_equal(decoded.index, np.arange(len(data)))
    for i, raw in enumerate(data):
        t_ns, eta, eta_dot = messages.odometry_state(raw if i < len(data) - 1 else data[2])
        assert decoded.stamp_ns[i] == t_ns
        np.testing.assert_allclose(decoded.values[i], np.concatenate([eta, eta_dot]),
                                   rtol=0, atol=1e-12)


def test_wrench_in_bulk_equals_each_message_decoded_alone() -> None:
    data = []
    for i in range(120):
        msg = WrenchStamped()
        msg.header.frame_id = ['base_link_frd', 'base_link', 'auv/base'][i % 3]
        messages.fill_wrench(msg, 1000 * i, RNG.normal(size=4))
        msg.wrench.torque.x = float(RNG.normal())         # a foreign 6-DOF command
        data.append(serialize_message(msg))
    decoded = bulk.wrench_commands(data + [data[0][:20]])
    assert decoded.malformed == [120]
    for i, raw in enumerate(data):
        t_ns, tau = messages.wrench_vector(raw)
        assert decoded.stamp_ns[i] == t_ns
        np.testing.assert_array_equal(decoded.values[i], tau)


def test_estimates_of_another_length_are_malformed() -> None:
    names = ['a', 'b', 'c']
    data = [messages.alpha_hat_bytes(','.join(names), RNG.normal(size=3)) for _ in range(10)]
    data.insert(4, messages.alpha_hat_bytes('a,b', RNG.normal(size=2)))
    last = RNG.normal(size=3)
    data.append(serialize_message(messages.alpha_hat_message(names, last)))   # by rclpy
    decoded = bulk.estimates(data + [b'\x00\x01\x00\x00\xff\xff'])
    assert decoded.labels == ('a,b,c',)
    assert decoded.malformed == [4, 12]
    assert decoded.values.shape == (11, 3)
    np.testing.assert_array_equal(decoded.values[-1], last)


def _samples(n: int) -> list[ReferenceSample]:
    return [ReferenceSample(RNG.normal(size=4), RNG.normal(size=4), RNG.normal(size=4))
            for _ in range(n)]


def _two_transform_window(t0: int) -> bytes:
    """A window whose points carry two transforms (the irregular, walked path)."""
    msg = MultiDOFJointTrajectory()
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(t0, 1_000_000_000)
    for i in range(5):
        p = MultiDOFJointTrajectoryPoint()
        tr = Transform()
        tr.translation.x = float(i)
        tr.rotation.w = 1.0
        p.transforms, p.velocities, p.accelerations = [tr, tr], [Twist()], [Twist()]
        p.time_from_start.nanosec = 10_000_000 * i
        msg.points.append(p)
    return serialize_message(msg)


def test_reference_windows_in_bulk_sample_as_reference_window_does() -> None:
    dt = 10_000_000
    data = [messages.reference_bytes(25 * dt * k, dt, _samples(50), 'odom_ned')
            for k in range(40)]
    data.insert(7, messages.reference_bytes(3 * dt, dt, _samples(12), 'map'))
    data.insert(9, _two_transform_window(101 * dt))
    bad = messages.reference_bytes(0, dt, _samples(3), 'odom_ned')
    bad = bad[:-200] if len(bad) > 200 else bad[:10]
    windows = bulk.reference_windows(data + [bad, b'garbage!'])
    assert windows.malformed == [len(data), len(data) + 1]
    objects = sorted((messages.reference_window(raw) for raw in data),
                     key=lambda w: w.start_ns)
    stamps = np.unique(np.concatenate([RNG.integers(0, 40 * 25 * dt, 3000),
                                       np.arange(0, 40 * 25 * dt, dt)]))
    cover = windows.covering(stamps)
    ok = cover >= 0
    eta, eta_dot, eta_ddot = windows.sample(stamps[ok], cover[ok])
    for k, t in enumerate(stamps[ok].tolist()):
        chosen = [w for w in objects if w.covers(t)][-1]        # the last-starting one
        s = chosen.sample_at(t)
        np.testing.assert_array_equal(eta[k], s.eta)
        np.testing.assert_array_equal(eta_dot[k], s.eta_dot)
        np.testing.assert_array_equal(eta_ddot[k], s.eta_ddot)
    assert all(not any(w.covers(int(t)) for w in objects) for t in stamps[~ok])


@pytest.mark.parametrize('with_publish_times', [True, False])
def test_estimates_pair_with_the_command_they_follow(with_publish_times: bool) -> None:
    # commands 0..5, a repeat of 2, the estimate of 3 lost: 0, 1, 2, (2), 3, 4, 5
    cmd_t = np.array([0, 1, 2, 2, 3, 4, 5])
    cmd_p = np.array([10, 20, 30, 35, 40, 50, 60]) if with_publish_times else np.zeros(7, int)
    est_p = np.array([11, 21, 31, 51, 61]) if with_publish_times else np.zeros(5, int)
    paired = pair_estimates(cmd_t, cmd_p, est_p)
    if with_publish_times:
        assert paired.tolist() == [0, 1, 2, 4, 5]
    else:                               # by order: what is lost shifts the rest
        assert paired.tolist() == [0, 1, 2, 3, 4]
