"""The reference window, the odometry, the wrench command and the estimate read from (and
written to) their CDR bytes equal rclpy's (de)serialisation, and any byte string that is
not one is refused with ValueError."""
import math

import numpy as np
import pytest
from geometry_msgs.msg import Transform, Twist, WrenchStamped
from hypothesis import given, settings
from hypothesis import strategies as st
from nav_msgs.msg import Odometry
from rclpy.serialization import deserialize_message, serialize_message
from std_msgs.msg import Float64MultiArray
from trajectory_msgs.msg import MultiDOFJointTrajectory, MultiDOFJointTrajectoryPoint

from auv_common.core.reference import ReferenceSample
from auv_common.ros import cdr
from auv_common.ros.cdr import reference_arrays
from auv_common.ros.messages import (
    alpha_hat_bytes,
    alpha_hat_message,
    fill_odometry,
    fill_wrench,
    odometry_bytes,
    odometry_fields,
    reference_bytes,
    reference_message,
    reference_window,
    wrench_bytes,
    wrench_fields,
)

finite = st.floats(-1e6, 1e6)
specials = st.sampled_from([math.nan, math.inf, -math.inf, 0.0])
texts = st.text(max_size=12)


def _point(draw, t_rel_ns: int, counts=(1, 1, 1), valid=True) -> MultiDOFJointTrajectoryPoint:
    values = finite if valid else st.one_of(finite, specials)

    def transform() -> Transform:
        tr = Transform()
        tr.translation.x, tr.translation.y, tr.translation.z = (draw(values) for _ in range(3))
        if valid or draw(st.booleans()):             # unit quaternions
            half = draw(st.floats(-4.0, 4.0)) / 2
            tr.rotation.z, tr.rotation.w = math.sin(half), math.cos(half)
        else:
            tr.rotation.x, tr.rotation.y, tr.rotation.z, tr.rotation.w = (
                draw(values) for _ in range(4))
        return tr

    def twist() -> Twist:
        tw = Twist()
        for v in (tw.linear, tw.angular):
            v.x, v.y, v.z = (draw(values) for _ in range(3))
        return tw

    p = MultiDOFJointTrajectoryPoint(transforms=[transform() for _ in range(counts[0])],
                                     velocities=[twist() for _ in range(counts[1])],
                                     accelerations=[twist() for _ in range(counts[2])])
    p.time_from_start.sec, p.time_from_start.nanosec = divmod(t_rel_ns, 1_000_000_000)
    return p


@st.composite
def windows(draw, irregular: bool = False) -> MultiDOFJointTrajectory:
    msg = MultiDOFJointTrajectory()
    msg.header.stamp.sec = draw(st.integers(0, 2**31 - 1))
    msg.header.stamp.nanosec = draw(st.integers(0, 999_999_999))
    msg.header.frame_id = draw(texts)
    msg.joint_names = draw(st.lists(texts, max_size=3))
    valid = draw(st.booleans())         # half the windows valid, half with bad numbers
    n = draw(st.integers(0, 60))
    steps = draw(st.lists(st.integers(-10 if not valid else 1, 10**9), min_size=n, max_size=n))
    t, points = 0, []
    for step in steps:
        t = max(0, t + step)
        counts = (tuple(draw(st.integers(0, 2)) for _ in range(3)) if irregular
                  and draw(st.integers(0, 9)) == 0 else (1, 1, 1))
        points.append(_point(draw, t, counts, valid))
    msg.points = points
    return msg


def _outcome(thing):
    try:
        w = reference_window(thing)
    except ValueError as exc:
        return 'ValueError', str(exc)
    return w.t_ns, [(s.eta.tolist(), s.eta_dot.tolist(), s.eta_ddot.tolist()) for s in w.samples]


@settings(max_examples=300)
@given(windows(irregular=True))
def test_bytes_and_message_give_the_same_window_or_the_same_refusal(msg):
    # NaN != NaN: compare the reprs (a window with NaN is refused anyway)
    assert repr(_outcome(serialize_message(msg))) == repr(_outcome(msg))


@settings(max_examples=100)
@given(windows())
def test_the_fast_regular_layout_reads_every_field(msg):
    t0, fields = reference_arrays(serialize_message(msg))
    assert t0 == msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
    expect = [[*(getattr(p.transforms[0].translation, a) for a in 'xyz'),
               *(getattr(p.transforms[0].rotation, a) for a in 'xyzw'),
               *(getattr(p.velocities[0].linear, a) for a in 'xyz'),
               *(getattr(p.velocities[0].angular, a) for a in 'xyz'),
               *(getattr(p.accelerations[0].linear, a) for a in 'xyz'),
               *(getattr(p.accelerations[0].angular, a) for a in 'xyz')] for p in msg.points]
    got = np.hstack([fields[k] for k in ('translation', 'rotation', 'linear_velocity',
                                         'angular_velocity', 'linear_acceleration',
                                         'angular_acceleration')])
    np.testing.assert_array_equal(got, np.array(expect).reshape(-1, 19))
    assert fields['time_from_start'].tolist() == [
        p.time_from_start.sec * 1_000_000_000 + p.time_from_start.nanosec for p in msg.points]


def test_every_truncation_of_a_window_is_refused():
    msg = MultiDOFJointTrajectory()
    msg.header.frame_id = 'odom_ned'
    msg.joint_names = ['base_link']
    points = []
    for i in range(3):
        p = MultiDOFJointTrajectoryPoint(transforms=[Transform()], velocities=[Twist()],
                                         accelerations=[Twist()])
        p.transforms[0].rotation.w = 1.0
        p.time_from_start.nanosec = 10_000_000 * i
        points.append(p)
    msg.points = points
    data = serialize_message(msg)
    assert len(reference_window(data).samples) == 3
    for cut in range(len(data)):
        with pytest.raises(ValueError):
            reference_window(data[:cut])
    assert len(reference_window(data + b'\xaa' * 3).samples) == 3   # end padding is fine
    with pytest.raises(ValueError, match='longer than'):
        reference_window(data + b'\0' * 8)
    with pytest.raises(ValueError, match='little-endian CDR'):
        reference_window(b'\x00\x00' + data[2:])     # big-endian encapsulation


@settings(max_examples=300)
@given(st.binary(max_size=400))
def test_garbage_bytes_are_refused_with_value_error_only(data):
    try:
        reference_window(b'\x00\x01\x00\x00' + data)
    except ValueError:
        pass


vectors = st.lists(st.floats(-1e6, 1e6), min_size=4, max_size=4).map(np.array)


@settings(max_examples=100)
@given(t0=st.integers(0, 2**31 * 10**9 - 1), dt=st.integers(1, 10**7), frame=texts,
       samples=st.lists(st.tuples(vectors, vectors, vectors), max_size=60))
def test_written_window_bytes_equal_the_ros_serialisation(t0, dt, frame, samples):
    samples = [ReferenceSample(*s) for s in samples]
    ours = reference_bytes(t0, dt, samples, frame)
    theirs = serialize_message(reference_message(t0, dt, samples, frame))
    # equal but for the padding, which rclpy leaves uninitialised (ours: zeros)
    assert len(ours) == len(theirs)
    assert deserialize_message(ours, MultiDOFJointTrajectory) == \
        deserialize_message(theirs, MultiDOFJointTrajectory)


@st.composite
def odometries(draw) -> Odometry:
    msg = Odometry()
    msg.header.stamp.sec = draw(st.integers(-2**31, 2**31 - 1))
    msg.header.stamp.nanosec = draw(st.integers(0, 999_999_999))
    msg.header.frame_id, msg.child_frame_id = draw(texts), draw(texts)
    any_value = st.one_of(finite, specials)
    p, q = msg.pose.pose.position, msg.pose.pose.orientation
    p.x, p.y, p.z, q.x, q.y, q.z, q.w = (draw(any_value) for _ in range(7))
    for v in (msg.twist.twist.linear, msg.twist.twist.angular):
        v.x, v.y, v.z = (draw(any_value) for _ in range(3))
    msg.pose.covariance = [draw(finite) for _ in range(36)]
    msg.twist.covariance = [draw(finite) for _ in range(36)]
    return msg


@settings(max_examples=200)
@given(odometries())
def test_odometry_bytes_read_as_the_message(msg):
    data = serialize_message(msg)
    # what a subscriber receives (a frame id with a NUL in it ends there)
    assert repr(odometry_fields(data)) == repr(odometry_fields(deserialize_message(data,
                                                                                 Odometry)))


@settings(max_examples=100)
@given(t_ns=st.integers(0, 2**31 * 10**9 - 1), eta=vectors, nu=vectors,
       convention=st.sampled_from([('odom_ned', 'base_link_frd'), ('odom', 'base_link')]))
def test_written_odometry_is_what_fill_odometry_serialises(t_ns, eta, nu, convention):
    ours = odometry_bytes(t_ns, eta, nu, *convention)
    msg = Odometry()
    msg.header.frame_id, msg.child_frame_id = convention
    theirs = serialize_message(fill_odometry(msg, t_ns, eta, nu))
    assert len(ours) == len(theirs)
    assert deserialize_message(ours, Odometry) == deserialize_message(theirs, Odometry)


def test_every_truncation_of_an_odometry_is_refused():
    data = odometry_bytes(5, np.zeros(4), np.zeros(4), 'odom_ned', 'base_link_frd')
    assert odometry_fields(data).frame_id == 'odom_ned'
    for cut in range(len(data)):
        with pytest.raises(ValueError):
            odometry_fields(data[:cut])
    with pytest.raises(ValueError, match='longer than'):
        odometry_fields(data + b'\0' * 8)


@settings(max_examples=300)
@given(st.binary(max_size=700))
def test_garbage_odometry_bytes_are_refused_with_value_error_only(data):
    try:
        odometry_fields(b'\x00\x01\x00\x00' + data)
    except ValueError:
        pass


@st.composite
def wrenches(draw) -> WrenchStamped:
    msg = WrenchStamped()
    msg.header.stamp.sec = draw(st.integers(-2**31, 2**31 - 1))
    msg.header.stamp.nanosec = draw(st.integers(0, 999_999_999))
    msg.header.frame_id = draw(st.one_of(texts, st.sampled_from(['base_link_frd',
                                                                  'base_link'])))
    any_value = st.one_of(finite, specials)
    for v in (msg.wrench.force, msg.wrench.torque):
        v.x, v.y, v.z = (draw(any_value) for _ in range(3))
    return msg


@settings(max_examples=200)
@given(wrenches())
def test_wrench_bytes_read_as_the_message(msg):
    data = serialize_message(msg)
    ours, theirs = wrench_fields(data), wrench_fields(deserialize_message(data, WrenchStamped))
    assert ours[:2] == theirs[:2]
    np.testing.assert_array_equal(ours[2], theirs[2])      # NaN where NaN


@settings(max_examples=100)
@given(t_ns=st.integers(0, 2**31 * 10**9 - 1), tau=vectors,
       frame=st.sampled_from(['base_link_frd', 'base_link', 'thruster_frame']))
def test_written_wrench_is_what_fill_wrench_serialises(t_ns, tau, frame):
    ours = wrench_bytes(t_ns, tau, frame)
    msg = WrenchStamped()
    msg.header.frame_id = frame
    theirs = serialize_message(fill_wrench(msg, t_ns, tau))
    assert len(ours) == len(theirs)
    assert deserialize_message(ours, WrenchStamped) == deserialize_message(theirs, WrenchStamped)


def test_every_truncation_of_a_wrench_is_refused():
    data = wrench_bytes(5, np.ones(4), 'base_link_frd')
    assert wrench_fields(data)[1] == 'base_link_frd'
    for cut in range(len(data)):
        with pytest.raises(ValueError):
            wrench_fields(data[:cut])
    with pytest.raises(ValueError, match='longer than'):
        wrench_fields(data + b'\0' * 8)


def _outcome_of(read, data):
    try:
        return repr(read(data))
    except ValueError as exc:
        return f'ValueError: {exc}'


@pytest.mark.parametrize('kind', ['odometry', 'wrench'])
def test_known_strings_shortcut_reads_and_refuses_what_the_walk_does(kind):
    """The fixed-layout shortcut (cdr._KnownStrings: strings already parsed, doubles at
    their known offsets) gives exactly what walking the bytes gives, for the message it
    learnt from and for every near miss: other frame ids of the same length, nonzero
    padding, another encapsulation, truncations, trailing bytes, another stamp."""
    if kind == 'odometry':
        base = odometry_bytes(5, np.arange(4.0), np.ones(4), 'odom_ned', 'base_link_frd')
        read, known = cdr.odometry_values, cdr._ODOMETRY_STRINGS
    else:
        base = wrench_bytes(5, np.arange(4.0), 'base_link_frd')
        read, known = cdr.wrench_values, cdr._WRENCH_STRINGS
    first_nul = base.index(b'\0', 16)
    variants = [base, base.replace(b'base_link_frd', b'base_link_frx'),
                base[:first_nul + 1] + b'\x07' + base[first_nul + 2:],    # padding byte
                b'\x01\x00' + base[2:], base[:-8], base + b'\0' * 8,
                base[:4] + b'\x09\0\0\0' + base[8:]]
    for data in variants:
        known._seen.clear()
        walked = _outcome_of(read, data)
        read(base)                                  # learn base's strings
        assert known._seen, 'the layout was not learnt'
        assert _outcome_of(read, data) == walked


@settings(max_examples=100)
@given(names=st.lists(st.text(alphabet='abcdefghij_0123456789', min_size=1, max_size=8),
                      max_size=12),
       data=st.data())
def test_written_estimate_equals_the_ros_serialisation(names, data):
    values = np.array(data.draw(st.lists(st.one_of(finite, specials), min_size=len(names),
                                         max_size=len(names))), dtype=float)
    ours = alpha_hat_bytes(','.join(names), values)
    theirs = serialize_message(alpha_hat_message(names, values))
    assert len(ours) == len(theirs)
    got, want = (deserialize_message(b, Float64MultiArray) for b in (ours, theirs))
    assert got.layout == want.layout
    np.testing.assert_array_equal(np.array(got.data), np.array(want.data))


@pytest.mark.parametrize('label', ['', 'a', 'ab', 'abc', 'abcd', 'abcde'])
@pytest.mark.parametrize('n', [0, 1, 2])
def test_estimate_bytes_for_every_padding_case(label, n):
    names = ['x'] * n
    ours = alpha_hat_bytes(label, np.arange(n, dtype=float))
    msg = alpha_hat_message(names, np.arange(n, dtype=float))
    msg.layout.dim[0].label = label
    theirs = serialize_message(msg)
    assert len(ours) == len(theirs)
    assert deserialize_message(ours, Float64MultiArray) == deserialize_message(theirs,
                                                                               Float64MultiArray)


def test_a_reference_in_an_enu_frame_reads_as_the_same_ned_reference():
    """What a REP-103 trajectory publisher sends (frame ``odom``): written from NED
    samples in ENU, and read back as the NED samples, from bytes and from messages."""
    samples = [ReferenceSample(np.array([0.1 * i, 10.0, 5.0, 0.3 + 0.01 * i]),
                               np.array([0.2, -0.1, 0.05, 0.5]),
                               np.array([0.01, 0.02, -0.03, 0.1])) for i in range(5)]
    msg = reference_message(0, 10_000_000, samples, 'odom')
    tr = msg.points[0].transforms[0].translation
    assert (tr.x, tr.y, tr.z) == (10.0, 0.0, -5.0)                 # ENU on the wire
    assert msg.points[0].velocities[0].angular.z == -0.5
    for thing in (msg, reference_bytes(0, 10_000_000, samples, 'odom')):
        w = reference_window(thing)
        assert w.frame_id == 'odom'
        for s, got in zip(samples, w.samples):
            np.testing.assert_allclose(got.eta, s.eta, atol=1e-12)
            np.testing.assert_allclose(got.eta_dot, s.eta_dot, atol=1e-15)
            np.testing.assert_allclose(got.eta_ddot, s.eta_ddot, atol=1e-15)
        np.testing.assert_allclose(w.arrays()['translation'][0], [0.0, 10.0, 5.0])
