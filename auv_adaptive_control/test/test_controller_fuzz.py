"""controller_node fuzzed (Hypothesis) through its topics: whatever odometry, references
and clocks come in (any number anywhere, broken quaternions, odd frames and stamps, as
messages and as raw bytes), every wrench that leaves is finite and within the saturation
limits, every estimate finite, and no callback raises (an exception in one would end
the executor's spin here). Silence: test_controller_silence_fuzz.py."""
import numpy as np
import pytest
import rclpy
from controller_under_test import Loop
from fuzz_inputs import DT, SATURATION, odometry, reference, sane_odometry
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from nav_msgs.msg import Odometry
from rclpy.parameter import Parameter

from auv_common.core.reference import ReferenceSample
from auv_common.ros.messages import fill_odometry, reference_message, wrench_vector

# the law overflows on 1e300-sized inputs: expected, the node must cope
pytestmark = [pytest.mark.filterwarnings('ignore::RuntimeWarning'), pytest.mark.dds]
DOMAIN = 33
LIMITS = [Parameter('saturation_preset', value='custom'),
          Parameter('saturation', value=SATURATION)]
LAG = 1_000_000     # the node clock behind the samples: no safe-output zero has their stamp
SETTLE_S = 0.05     # after the last input: what the controller sent reaches the capture


@pytest.fixture
def context():
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=DOMAIN)
    yield ctx
    rclpy.try_shutdown(context=ctx)


class Run:
    """One controller for one example, closed when the example ends."""

    def __init__(self, context, **params) -> None:
        self.context, self.params = context, params

    def __enter__(self) -> Loop:
        self.loop = Loop(self.context, LIMITS + [Parameter(k, value=v)
                                                 for k, v in self.params.items()])
        return self.loop

    def __exit__(self, *exc) -> None:
        self.loop.close()


def check_output(loop: Loop) -> None:
    loop.nut.spin_for(SETTLE_S)
    for msg in loop.commands.messages:
        m = msg.wrench.torque
        assert m.x == 0.0 and m.y == 0.0
        _, tau = wrench_vector(msg)
        assert np.all(np.isfinite(tau)), tau
        assert np.all(np.abs(tau) <= np.array(SATURATION)), tau
    for msg in loop.estimates.messages:
        assert np.all(np.isfinite(msg.data))


FUZZ = settings(max_examples=100, deadline=None,
                suppress_health_check=[HealthCheck.function_scoped_fixture,
                                       HealthCheck.too_slow, HealthCheck.data_too_large])


@FUZZ
@given(data=st.data(), law=st.sampled_from(['paper', 'slotine-li', 'pd']),
       adaptation=st.sampled_from(['none', 'projection', 'leakage', 'deadzone']))
def test_fuzzed_inputs_never_give_a_nan_or_out_of_limit_command(context, data, law,
                                                                adaptation):
    with Run(context, law=law, adaptation=adaptation) as loop:
        t_ns = 0
        loop.at(t_ns)
        for _ in range(data.draw(st.integers(1, 25))):
            action = data.draw(st.sampled_from(['odom', 'odom', 'sane', 'sane', 'ref', 'ref',
                                                'clock', 'timers']))
            raw = data.draw(st.booleans())     # CDR bytes, as a raw publisher sends them
            if action == 'odom':
                loop.odom(data.draw(odometry(t_ns)), raw)
            elif action == 'sane':
                loop.odom(data.draw(sane_odometry(t_ns)), raw)
            elif action == 'ref':
                loop.ref(data.draw(reference(t_ns)), raw)
            elif action == 'clock':
                t_ns = max(0, t_ns + data.draw(st.sampled_from([DT, DT, 10**9, -10**9])))
                loop.at(t_ns)
            else:                               # the node's timers, due ones run
                loop.nut.spin_for(0.01)
        check_output(loop)


@FUZZ
@given(data=st.data(), law=st.sampled_from(['paper', 'slotine-li', 'pd']))
def test_huge_tracking_errors_are_clipped_to_the_limits(context, data, law):
    """Valid messages, far (up to 1e300 m) from the reference: the law's output is huge,
    inf or NaN; what leaves is clipped, or nothing."""
    with Run(context, law=law, max_speed=1000.0) as loop:
        loop.at(0)
        big = st.sampled_from([1e3, 1e6, 1e12, 1e100, 1e300, -1e300]) | st.floats(-1e300, 1e300)
        vec = st.lists(big, min_size=4, max_size=4).map(np.array)
        loop.ref(reference_message(0, DT, [ReferenceSample(data.draw(vec), data.draw(vec),
                                                           data.draw(vec))
                                           for _ in range(20)], 'odom_ned'))
        for k in range(5):
            msg = Odometry()
            msg.header.frame_id, msg.child_frame_id = 'odom_ned', 'base_link_frd'
            eta = np.array([*data.draw(vec)[:3], data.draw(st.floats(-3, 3))])
            loop.odom(fill_odometry(msg, k * DT, eta, np.array(data.draw(vec))))
        check_output(loop)


def ned_odometry(t_ns, eta, frames_ids=('odom_ned', 'base_link_frd')):
    msg = Odometry()
    msg.header.frame_id, msg.child_frame_id = frames_ids
    return fill_odometry(msg, t_ns, np.array(eta, float), np.zeros(4))


def test_saturation_really_bites(context):
    with Run(context) as loop:
        loop.at(1_000_000)
        loop.ref(reference_message(0, DT, [ReferenceSample(
            np.array([5e3, -5e3, 5e3, 3.0]), np.zeros(4), np.zeros(4))] * 10, 'odom_ned'))
        loop.odom(ned_odometry(0, np.zeros(4)))
        tau = loop.answer(0)
        assert np.all(np.isclose(np.abs(tau), SATURATION)), tau


@pytest.mark.parametrize('q', [(0.0, 0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 2.0)])
def test_bad_quaternion_in_an_enu_frame_is_rejected(context, q):
    with Run(context) as loop:
        loop.at(0)
        loop.ref(reference_message(0, DT, [ReferenceSample(
            np.array([0.0, 10.0, 10.0, 1.0]), np.zeros(4), np.zeros(4))] * 10, 'odom_ned'))
        msg = Odometry()
        msg.header.frame_id, msg.child_frame_id = 'odom', 'base_link'     # REP-103 ENU/FLU
        msg.pose.pose.orientation.x, msg.pose.pose.orientation.y = q[0], q[1]
        msg.pose.pose.orientation.z, msg.pose.pose.orientation.w = q[2], q[3]
        loop.odom(msg)
        assert loop.node.rejected['odom_invalid'] == 1
        assert sum(loop.node.rejected.values()) == 1


def test_plant_restart_under_sim_time_starts_a_new_time_history(context):
    """The in-process reproducer of test_fault_injection's plant restart: 3 s of a run,
    the plant dies (/clock stands still while the wall clock goes on), a fresh plant
    starts again at t = 0: its samples are answered."""
    here = (0.0, 10.0, 10.0, 1.0)

    def ref(t_ns):
        return reference_message(t_ns, DT, [ReferenceSample(
            np.array(here), np.zeros(4), np.zeros(4))] * 50, 'odom_ned')
    with Run(context) as loop:
        for k in range(300):                     # 3 s of sim time, then the plant dies
            loop.at(k * DT + LAG)
            if k % 25 == 0:
                loop.ref(ref(k * DT), raw=True)
            loop.odom(ned_odometry(k * DT, here), raw=True)
        loop.answer(299 * DT)
        loop.nut.spin_for(0.3)                   # the steady timers, sim time standing
        before = len(loop.commands.messages)
        for k in range(1, 101):                  # a fresh plant: time restarts at 0
            loop.at(k * DT + LAG)
            if k % 25 == 1:
                loop.ref(ref(k * DT), raw=True)
            loop.odom(ned_odometry(k * DT, here), raw=True)
        loop.nut.spin_until(lambda: len(loop.answers(100 * DT)) == 2, 10.0,
                            'the answer to the new run\'s last sample')
        # (the vehicle sits on the reference: the law's answers are zero wrenches, told
        # from the safe output's by their stamps)
        stamps = {wrench_vector(m)[0] for m in loop.commands.messages[before:]}
        answered = [k for k in range(1, 101) if k * DT in stamps]
        assert len(answered) >= 90, (len(answered), loop.node.rejected)
