"""controller_node fuzzed (Hypothesis) through its topics: whatever odometry, references
and clocks come in (any number anywhere, broken quaternions, odd frames and stamps, as
messages and as raw bytes), every wrench that leaves is finite and within the saturation
limits, every estimate finite, and no callback raises (an exception in one would end
the executor's spin here). Silence: test_controller_silence_fuzz.py."""
import numpy as np
import pytest
from controller_harness import LAG, ControllerUnderTest
from fuzz_inputs import DT, SATURATION, check_output, odometry, reference, sane_odometry
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from nav_msgs.msg import Odometry

from auv_common.core.reference import ReferenceSample
from auv_common.ros.messages import fill_odometry, reference_message, wrench_vector

# the law overflows on 1e300-sized inputs: expected, the node must cope
pytestmark = [pytest.mark.filterwarnings('ignore::RuntimeWarning'), pytest.mark.dds]
LIMITS = {'saturation_preset': 'custom', 'saturation': SATURATION}


class Run:
    """One controller for one example, closed when the example ends."""

    def __init__(self, context, **params) -> None:
        self.context, self.params = context, params

    def __enter__(self) -> ControllerUnderTest:
        self.c = ControllerUnderTest(self.context, {**LIMITS, **self.params})
        return self.c

    def __exit__(self, *exc) -> None:
        self.c.close()


FUZZ = settings(max_examples=100, deadline=None,
                suppress_health_check=[HealthCheck.function_scoped_fixture,
                                       HealthCheck.too_slow, HealthCheck.data_too_large])


@FUZZ
@given(data=st.data(), law=st.sampled_from(['paper', 'slotine-li', 'pd']),
       adaptation=st.sampled_from(['none', 'projection', 'leakage', 'deadzone']))
def test_fuzzed_inputs_never_give_a_nan_or_out_of_limit_command(ros_context, data, law,
                                                                adaptation):
    with Run(ros_context, law=law, adaptation=adaptation) as c:
        t_ns = 0
        c.set_clock(t_ns)
        for _ in range(data.draw(st.integers(1, 25))):
            action = data.draw(st.sampled_from(['odom', 'odom', 'sane', 'sane', 'ref', 'ref',
                                                'clock', 'timers']))
            raw = data.draw(st.booleans())     # CDR bytes, as a raw publisher sends them
            if action == 'odom':
                c.send_odometry(data.draw(odometry(t_ns)), raw)
            elif action == 'sane':
                c.send_odometry(data.draw(sane_odometry(t_ns)), raw)
            elif action == 'ref':
                c.send_reference(data.draw(reference(t_ns)), raw)
            elif action == 'clock':
                t_ns = max(0, t_ns + data.draw(st.sampled_from([DT, DT, 10**9, -10**9])))
                c.set_clock(t_ns)
            else:                               # the node's timers, due ones run
                c.take_ready()
        c.take_ready()                      # what the controller sent, captured
        check_output(c)


@FUZZ
@given(data=st.data(), law=st.sampled_from(['paper', 'slotine-li', 'pd']))
def test_huge_tracking_errors_are_clipped_to_the_limits(ros_context, data, law):
    """Valid messages, far (up to 1e300 m) from the reference: the law's output is huge,
    inf or NaN; what leaves is clipped, or nothing, and then the node says why (the
    inputs refused, or a FAULT)."""
    with Run(ros_context, law=law, max_speed=1000.0) as c:
        c.set_clock(LAG)
        big = st.sampled_from([1e3, 1e6, 1e12, 1e100, 1e300, -1e300]) | st.floats(-1e300, 1e300)
        vec = st.lists(big, min_size=4, max_size=4).map(np.array)
        window = [ReferenceSample(data.draw(vec), data.draw(vec), data.draw(vec))
                  for _ in range(20)]
        c.send_reference(reference_message(0, DT, window, 'odom_ned'))
        for k in range(5):
            msg = Odometry()
            msg.header.frame_id, msg.child_frame_id = 'odom_ned', 'base_link_frd'
            eta = np.array([*data.draw(vec)[:3], data.draw(st.floats(-3, 3))])
            c.send_odometry(fill_odometry(msg, k * DT, eta, np.array(data.draw(vec))))
        c.take_ready()                      # what the controller sent, captured
        check_output(c)
        answered = [t for t, _ in c.wrenches() if t in {k * DT for k in range(5)}]
        assert answered or sum(c.node.rejected.values()) or c.node.state == 'FAULT', \
            f'silent without a reason: {c.node.state}: {c.node.reason}'


def ned_odometry(t_ns, eta, frames_ids=('odom_ned', 'base_link_frd')):
    msg = Odometry()
    msg.header.frame_id, msg.child_frame_id = frames_ids
    return fill_odometry(msg, t_ns, np.array(eta, float), np.zeros(4))


def test_saturation_really_bites(ros_context):
    with Run(ros_context) as c:
        c.set_clock(1_000_000)
        c.send_reference(reference_message(0, DT, [ReferenceSample(
            np.array([5e3, -5e3, 5e3, 3.0]), np.zeros(4), np.zeros(4))] * 10, 'odom_ned'))
        c.send_odometry(ned_odometry(0, np.zeros(4)))
        tau = c.wait_answer(0)
        assert np.all(np.isclose(np.abs(tau), SATURATION)), tau


@pytest.mark.parametrize('q', [(0.0, 0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 2.0)])
def test_bad_quaternion_in_an_enu_frame_is_rejected(ros_context, q):
    with Run(ros_context) as c:
        c.set_clock(0)
        c.send_reference(reference_message(0, DT, [ReferenceSample(
            np.array([0.0, 10.0, 10.0, 1.0]), np.zeros(4), np.zeros(4))] * 10, 'odom_ned'))
        msg = Odometry()
        msg.header.frame_id, msg.child_frame_id = 'odom', 'base_link'     # REP-103 ENU/FLU
        msg.pose.pose.orientation.x, msg.pose.pose.orientation.y = q[0], q[1]
        msg.pose.pose.orientation.z, msg.pose.pose.orientation.w = q[2], q[3]
        c.send_odometry(msg)
        assert c.node.rejected['odom_invalid'] == 1
        assert sum(c.node.rejected.values()) == 1


def test_plant_restart_under_sim_time_starts_a_new_time_history(ros_context):
    """The in-process reproducer of test_fault_injection's plant restart: 3 s of a run,
    the plant dies (/clock stands still while the wall clock goes on), a fresh plant
    starts again at t = 0: its samples are answered."""
    here = (0.0, 10.0, 10.0, 1.0)

    def ref(t_ns):
        return reference_message(t_ns, DT, [ReferenceSample(
            np.array(here), np.zeros(4), np.zeros(4))] * 50, 'odom_ned')
    with Run(ros_context) as c:
        for k in range(300):                     # 3 s of sim time, then the plant dies
            c.set_clock(k * DT + LAG)
            if k % 25 == 0:
                c.send_reference(ref(k * DT), raw=True)
            c.send_odometry(ned_odometry(k * DT, here), raw=True)
        c.wait_answer(299 * DT)
        # the plant is dead for 0.3 s of wall time: the steady timers run, sim time stands
        c.spin_for(0.3)
        before = len(c.commands.messages)
        for k in range(1, 101):                  # a fresh plant: time restarts at 0
            c.set_clock(k * DT + LAG)
            if k % 25 == 1:
                c.send_reference(ref(k * DT), raw=True)
            c.send_odometry(ned_odometry(k * DT, here), raw=True)
        c.spin_until(lambda: len(c.answers(100 * DT)) == 2, 10.0,
                            'the answer to the new run\'s last sample')
        # (the vehicle sits on the reference: the law's answers are zero wrenches, told
        # from the safe output's by their stamps)
        stamps = {wrench_vector(m)[0] for m in c.commands.messages[before:]}
        answered = [k for k in range(1, 101) if k * DT in stamps]
        assert len(answered) >= 90, (len(answered), c.node.rejected)
