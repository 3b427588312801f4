"""controller_node fuzzed (Hypothesis): whatever odometry, references, clocks and e-stops
come in, every wrench that leaves is finite and within the saturation limits, and no
callback raises. In-process, a private Context on domain 33."""
import math

import numpy as np
import pytest
import rclpy
from capture_publisher import CapturePublisher, capture_controller_outputs
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from nav_msgs.msg import Odometry
from rclpy.parameter import Parameter
from rclpy.serialization import serialize_message
from std_msgs.msg import Bool

from auv_adaptive_control.controller_node import ControllerNode
from auv_common.core import frames
from auv_common.core.reference import ReferenceSample
from auv_common.core.timebase import ns_to_stamp
from auv_common.ros.messages import fill_odometry, reference_message, wrench_vector

# the law overflows on 1e300-sized inputs: expected, the node must cope
pytestmark = [pytest.mark.filterwarnings('ignore::RuntimeWarning'), pytest.mark.dds]
DOMAIN = 33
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


def check_output(node):
    for msg in node._cmd_pub.messages:
        m = msg.wrench.torque
        assert m.x == 0.0 and m.y == 0.0
        _, tau = wrench_vector(msg)
        assert np.all(np.isfinite(tau)), tau
        assert np.all(np.abs(tau) <= np.array(SATURATION)), tau
    for msg in node._alpha_pub.messages:
        assert np.all(np.isfinite(msg.data))


@pytest.fixture
def make_node():
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=DOMAIN)
    nodes = []

    def make(**params):
        overrides = [Parameter('use_sim_time', value=True), Parameter('autostart', value=True),
                     Parameter('estop_listen', value=0.0),     # fed at once
                     Parameter('saturation_preset', value='custom'),
                     Parameter('saturation', value=SATURATION)]
        overrides += [Parameter(k, value=v) for k, v in params.items()]
        n = ControllerNode(context=ctx, parameter_overrides=overrides)
        capture_controller_outputs(n)
        n._diag_pub = CapturePublisher()
        nodes.append(n)
        return n
    yield make
    for n in nodes:
        n.destroy_node()
    rclpy.try_shutdown(context=ctx)


def set_clock(node, t_ns):
    node.get_clock().set_ros_time_override(rclpy.time.Time(nanoseconds=t_ns))


FUZZ = settings(max_examples=100, deadline=None,
                suppress_health_check=[HealthCheck.function_scoped_fixture,
                                       HealthCheck.too_slow, HealthCheck.data_too_large])


@FUZZ
@given(data=st.data(), law=st.sampled_from(['paper', 'slotine-li', 'pd']),
       adaptation=st.sampled_from(['none', 'projection', 'leakage', 'deadzone']))
def test_fuzzed_inputs_never_give_a_nan_or_out_of_limit_command(make_node, data, law,
                                                                adaptation):
    node = make_node(law=law, adaptation=adaptation)
    t_ns = 0
    set_clock(node, t_ns)
    for _ in range(data.draw(st.integers(1, 25))):
        action = data.draw(st.sampled_from(['odom', 'odom', 'sane', 'sane', 'ref', 'ref',
                                            'clock', 'tick', 'estop', 'diag']))
        raw = data.draw(st.booleans())     # CDR bytes, as the raw subscription gives them
        if action == 'odom':
            msg = data.draw(odometry(t_ns))
            node._on_odom(serialize_message(msg) if raw else msg)
        elif action == 'sane':
            msg = data.draw(sane_odometry(t_ns))
            node._on_odom(serialize_message(msg) if raw else msg)
        elif action == 'ref':
            ref = data.draw(reference(t_ns))
            node._on_reference(serialize_message(ref) if raw else ref)
        elif action == 'clock':
            t_ns = max(0, t_ns + data.draw(st.sampled_from([DT, DT, 10**9, -10**9])))
            set_clock(node, t_ns)
        elif action == 'tick':
            node._on_supervise_tick()
            node._on_safe_output_tick()
        elif action == 'estop':
            node._on_estop(Bool(data=data.draw(st.booleans())))
        else:
            node._publish_diagnostics()
        check_output(node)


@FUZZ
@given(data=st.data(), law=st.sampled_from(['paper', 'slotine-li', 'pd']))
def test_huge_tracking_errors_are_clipped_to_the_limits(make_node, data, law):
    """Valid messages, far (up to 1e300 m) from the reference: the law's output is huge,
    inf or NaN; what leaves is clipped, or nothing."""
    node = make_node(law=law, max_speed=1000.0)
    set_clock(node, 0)
    big = st.sampled_from([1e3, 1e6, 1e12, 1e100, 1e300, -1e300]) | st.floats(-1e300, 1e300)
    vec = st.lists(big, min_size=4, max_size=4).map(np.array)
    node._on_reference(reference_message(0, DT, [ReferenceSample(data.draw(vec),
                                                                 data.draw(vec),
                                                                 data.draw(vec))
                                                 for _ in range(20)], 'odom_ned'))
    for k in range(5):
        msg = Odometry()
        msg.header.frame_id, msg.child_frame_id = 'odom_ned', 'base_link_frd'
        eta = np.array([*data.draw(vec)[:3], data.draw(st.floats(-3, 3))])
        node._on_odom(fill_odometry(msg, k * DT, eta, np.array(data.draw(vec))))
        check_output(node)


def test_saturation_really_bites(make_node):
    node = make_node()
    set_clock(node, 0)
    node._on_reference(reference_message(0, DT, [ReferenceSample(
        np.array([5e3, -5e3, 5e3, 3.0]), np.zeros(4), np.zeros(4))] * 10, 'odom_ned'))
    msg = Odometry()
    msg.header.frame_id, msg.child_frame_id = 'odom_ned', 'base_link_frd'
    node._on_odom(fill_odometry(msg, 0, np.zeros(4), np.zeros(4)))
    _, tau = wrench_vector(node._cmd_pub.messages[-1])
    assert np.all(np.isclose(np.abs(tau), SATURATION)), tau


@pytest.mark.parametrize('q', [(0.0, 0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 2.0)])
def test_bad_quaternion_in_an_enu_frame_is_rejected(make_node, q):
    node = make_node()
    set_clock(node, 0)
    node._on_reference(reference_message(0, DT, [ReferenceSample(
        np.array([0.0, 10.0, 10.0, 1.0]), np.zeros(4), np.zeros(4))] * 10, 'odom_ned'))
    msg = Odometry()
    msg.header.frame_id, msg.child_frame_id = 'odom', 'base_link'     # REP-103 ENU/FLU
    msg.pose.pose.orientation.x, msg.pose.pose.orientation.y = q[0], q[1]
    msg.pose.pose.orientation.z, msg.pose.pose.orientation.w = q[2], q[3]
    node._on_odom(msg)
    assert node._cmd_pub.messages == [] and node.rejected['odom_invalid'] == 1


def test_plant_restart_under_sim_time_starts_a_new_time_history(make_node):
    """The in-process reproducer of test_fault_injection's plant restart."""
    from auv_common.ros.messages import fill_odometry as fill

    def odom(t_ns):
        msg = Odometry()
        msg.header.frame_id, msg.child_frame_id = 'odom_ned', 'base_link_frd'
        return fill(msg, t_ns, np.array([0.0, 10.0, 10.0, 1.0]), np.zeros(4))

    def ref(t_ns):
        return reference_message(t_ns, DT, [ReferenceSample(
            np.array([0.0, 10.0, 10.0, 1.0]), np.zeros(4), np.zeros(4))] * 50, 'odom_ned')
    node = make_node()
    for k in range(300):                     # 3 s of sim time, then the plant dies
        set_clock(node, k * DT)
        if k % 25 == 0:
            node._on_reference(ref(k * DT))
        node._on_odom(odom(k * DT))
    for _ in range(30):                      # 3 s of wall time: /clock stands still
        node._on_supervise_tick()
    n = len(node._cmd_pub.messages)
    for k in range(100):                     # a fresh plant: time restarts at 0
        set_clock(node, k * DT)
        if k % 25 == 0:
            node._on_reference(ref(k * DT))
        node._on_odom(odom(k * DT))
        node._on_supervise_tick()
    assert len(node._cmd_pub.messages) - n >= 90, node.rejected


# --- never silent -----------------------------------------------------------------------
SILENCE_S = 0.6      # the longest node-clock time without a wrench once the node runs


def spin_due_timers(executor) -> None:
    """Run the node's timers that are due on its (sim) clock, without waiting."""
    for _ in range(5):
        executor.spin_once(timeout_sec=0.0)


@settings(FUZZ, max_examples=40)      # each example is a sequence of up to 40 steps
@given(data=st.data(), law=st.sampled_from(['paper', 'slotine-li', 'pd']),
       adaptation=st.sampled_from(['none', 'projection']))
def test_fuzzed_inputs_never_leave_cmd_wrench_silent(make_node, data, law, adaptation):
    """A random sequence of odometry, reference windows and e-stops (absurd ones
    included) and clock steps, forward and back, with the node's own timers run on its
    sim clock after every step: after every step a wrench went out within the last
    SILENCE_S of the node clock (the law's command or the safe output), and every
    wrench is finite and within the limits. Silence fails like an absurd value."""
    from rclpy.executors import SingleThreadedExecutor
    node = make_node(law=law, adaptation=adaptation, autostart=True)
    executor = SingleThreadedExecutor(context=node.context)
    executor.add_node(node)
    t_ns = 2 * 10**9
    set_clock(node, t_ns)
    last_out, published = t_ns, 0
    try:
        for step in range(data.draw(st.integers(5, 40))):
            action = data.draw(st.sampled_from(['odom', 'sane', 'sane', 'ref', 'ref', 'step',
                                                'step', 'step', 'estop', 'back']))
            raw = data.draw(st.booleans())
            if action in ('odom', 'sane'):
                msg = data.draw(odometry(t_ns) if action == 'odom' else sane_odometry(t_ns))
                node._on_odom(serialize_message(msg) if raw else msg)
            elif action == 'ref':
                ref = data.draw(reference(t_ns))
                node._on_reference(serialize_message(ref) if raw else ref)
            elif action == 'estop':
                node._on_estop(Bool(data=data.draw(st.booleans())))
            elif action == 'step':
                t_ns += data.draw(st.sampled_from([DT, 5 * DT, 10 * DT, 25 * DT]))
                set_clock(node, t_ns)
            else:                           # a simulation restarted: its time goes back
                t_ns = max(DT, t_ns - data.draw(st.sampled_from([DT, 10**9])))
                set_clock(node, t_ns)
                last_out = min(last_out, t_ns)
            spin_due_timers(executor)
            check_output(node)
            if len(node._cmd_pub.messages) > published:
                published, last_out = len(node._cmd_pub.messages), t_ns
            assert t_ns - last_out <= SILENCE_S * 1e9, (
                f'step {step} ({action}): no wrench for {(t_ns - last_out) / 1e9:.2f} s of '
                f'node time; rejected {node.rejected}')
    finally:
        executor.shutdown()
