"""Hypothesis strategies of hostile controller inputs, shared by the fuzz tests: odometry
and reference windows with any number anywhere (NaN, inf, 1e300, denormals), broken
quaternions, odd frame ids and stamps, and sane odometry near the reference."""
import math
from typing import Any

import numpy as np
from hypothesis import strategies as st
from nav_msgs.msg import Odometry

from auv_common.core import frames
from auv_common.core.reference import ReferenceSample
from auv_common.core.timebase import ns_to_stamp
from auv_common.ros.messages import fill_odometry, reference_message, wrench_vector

DT = 10_000_000
SATURATION = [200.0, 150.0, 300.0, 50.0]
NASTY = [math.nan, math.inf, -math.inf, 1e300, -1e300, 1e-300, 0.0, -0.0, 5e-324]

nasty = st.sampled_from(NASTY)
plain = st.floats(-30.0, 30.0, allow_nan=False)
number = st.one_of(plain, plain, plain, nasty, st.floats(allow_nan=True, allow_infinity=True))
quaternion = st.one_of(
    st.floats(-math.pi, math.pi).map(frames.yaw_to_quaternion),           # valid, yaw only
    st.tuples(number, number, number, number),                           # anything
    st.just((0.0, 0.0, 0.0, 0.0)),                                        # zero norm
    st.tuples(st.floats(-2, 2), st.floats(-2, 2), st.floats(-2, 2), st.floats(-2, 2)))
frame = st.sampled_from(['odom_ned', 'odom', '', 'map', 'odom_ned\x00', 'ODOM_NED', 'x' * 300])
child = st.sampled_from(['base_link_frd', 'base_link', '', 'weird', 'a_frd'])


@st.composite
def odometry(draw, t_ns):
    msg = Odometry()
    msg.header.frame_id = draw(st.sampled_from(['odom_ned', 'odom_ned', 'odom'])
                               | frame)
    msg.child_frame_id = draw(child)
    stamp = max(0, t_ns + draw(st.sampled_from([0, DT, -DT, 2 * DT, -10**9, 10**12]) |
                               st.integers(-10**10, 10**10)))
    ns_to_stamp(min(stamp, 2**62), msg.header.stamp)
    p, tw = msg.pose.pose, msg.twist.twist
    p.position.x, p.position.y, p.position.z = (draw(number) for _ in range(3))
    p.orientation.x, p.orientation.y, p.orientation.z, p.orientation.w = draw(quaternion)
    tw.linear.x, tw.linear.y, tw.linear.z = (draw(number) for _ in range(3))
    tw.angular.x, tw.angular.y, tw.angular.z = (draw(number) for _ in range(3))
    return msg


@st.composite
def reference(draw, t_ns):
    n = draw(st.integers(1, 12))
    vec = st.lists(plain, min_size=4, max_size=4).map(np.array)
    samples = [ReferenceSample(draw(vec), draw(vec), draw(vec)) for _ in range(n)]
    t0 = max(0, t_ns + draw(st.sampled_from([0, -DT, -5 * DT, DT]) | st.integers(-10**9, 10**9)))
    dt = draw(st.sampled_from([DT, 1, 10**9]))
    msg = reference_message(t0, dt, samples, draw(frame))
    for point in msg.points:            # then any number anywhere
        if draw(st.integers(0, 3)) == 0:
            tr, v, a = point.transforms[0], point.velocities[0], point.accelerations[0]
            for vec3 in (tr.translation, v.linear, v.angular, a.linear, a.angular):
                vec3.x, vec3.y, vec3.z = draw(number), draw(number), draw(number)
    if draw(st.booleans()) and msg.points:        # corrupt a rotation, drop a field
        point = msg.points[draw(st.integers(0, len(msg.points) - 1))]
        r = point.transforms[0].rotation
        r.x, r.y, r.z, r.w = draw(quaternion)
        if draw(st.booleans()):
            point.velocities = []
    return msg


def sane_odometry(t_ns):
    """Valid messages near the reference, so that commands really are computed."""
    @st.composite
    def make(draw):
        eta = np.array([draw(st.floats(-50, 50)), draw(st.floats(-50, 50)),
                        draw(st.floats(-50, 50)), draw(st.floats(-math.pi, math.pi))])
        nu = np.array([draw(st.floats(-5, 5)) for _ in range(4)])
        msg = Odometry()
        msg.header.frame_id, msg.child_frame_id = frames.WORLD_FRAME, draw(child)
        return fill_odometry(msg, t_ns, eta, nu)
    return make()


def check_output(c: Any) -> None:
    """Every command and estimate the controller under test sent so far: no roll or
    pitch moment, finite, within SATURATION."""
    for msg in c.commands.messages:
        m = msg.wrench.torque
        assert m.x == 0.0 and m.y == 0.0
        _, tau = wrench_vector(msg)
        assert np.all(np.isfinite(tau)), tau
        assert np.all(np.abs(tau) <= np.array(SATURATION)), tau
    for msg in c.estimates.messages:
        assert np.all(np.isfinite(msg.data))
