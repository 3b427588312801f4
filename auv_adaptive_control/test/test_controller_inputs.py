"""controller_node's inputs in-process, driven through its topics and services
(NodeUnderTest): which odometry and reference it answers, which it refuses and how it
says so, the frames it converts, and how it holds navigation it cannot follow."""
import math

import numpy as np
import pytest
from controller_under_test import WAIT_S, Loop
from diagnostic_msgs.msg import DiagnosticStatus
from nav_msgs.msg import Odometry
from rclpy.parameter import Parameter

from auv_adaptive_control.laws.base import AdaptiveController
from auv_adaptive_control.laws.paper import PAPER_PARAM_NAMES
from auv_common.core import frames
from auv_common.core.reference import ReferenceSample
from auv_common.ros.messages import (
    alpha_hat_names,
    fill_odometry,
    reference_message,
    reference_window,
    wrench_vector,
)

pytestmark = pytest.mark.dds            # a node on its own context, in-process

DT = 10_000_000
LAG = 1_000_000     # the node clock runs this far behind a sample's stamp: a safe-output
#                     zero (stamped with the clock) never carries a sample's stamp
HOME = (0.0, 9.0, 9.0, 1.0)
# the command rule with the paper's law as printed and its (unreached) limits, so that
# the numbers can be compared with the bare law
PAPER = [Parameter('saturation_preset', value='paper'), Parameter('adaptation', value='none')]


def samples(n, psi=math.pi / 3, x0=0.0):
    return [ReferenceSample(np.array([x0 + 0.001 * i, 10.0, 10.0, psi]),
                            np.array([0.1, 0, 0, 0]), np.zeros(4)) for i in range(n)]


def odom(t_ns, eta=HOME, nu=(0.0, 0.0, 0.0, 0.0), frame=frames.WORLD_FRAME,
         child=frames.BODY_FRAME):
    msg = Odometry()
    msg.header.frame_id, msg.child_frame_id = frame, child
    return fill_odometry(msg, t_ns, np.array(eta, float), np.array(nu, float))


@pytest.fixture
def loop(ros_context):
    made = Loop(ros_context, PAPER)
    yield made
    made.close()


def values(status: DiagnosticStatus) -> dict[str, str]:
    return {kv.key: kv.value for kv in status.values}


def test_command_needs_a_covering_reference_and_matches_the_core(loop):
    loop.at(LAG)
    loop.odom(odom(0))                                   # no reference yet: it waits
    loop.ref(reference_message(0, DT, samples(10), frames.WORLD_FRAME))
    tau_body = loop.answer(0)
    assert loop.answers(0)[0].header.frame_id == frames.BODY_FRAME
    # the same numbers as the core, rotated into the body frame
    core = AdaptiveController(loop.node.config.law)
    ref = reference_window(reference_message(0, DT, samples(10), 'odom_ned')).sample_at(0)
    eta, eta_dot = frames.state_from_odometry(*frames.odometry_fields(
        np.array(HOME), np.zeros(4)))
    out = core.update(0, eta, eta_dot, ref)
    np.testing.assert_array_equal(tau_body, frames.world_to_body(eta[3], out.tau))
    loop.nut.spin_until(lambda: loop.estimates.messages, WAIT_S, 'the estimate')
    est = loop.estimates.messages[0]
    assert alpha_hat_names(est) == list(PAPER_PARAM_NAMES)
    np.testing.assert_array_equal(est.data, core.theta_hat)


def test_repeat_gets_the_same_command_and_old_stamps_are_dropped(loop):
    loop.at(DT + LAG)
    loop.ref(reference_message(0, DT, samples(10), frames.WORLD_FRAME), raw=True)
    loop.odom(odom(DT), raw=True)
    loop.odom(odom(DT))                                   # resent by a lockstep plant
    loop.nut.spin_until(lambda: len(loop.answers(DT)) == 2, WAIT_S, 'the command again')
    assert loop.answers(DT)[0] == loop.answers(DT)[1]
    loop.odom(odom(0))
    assert loop.node.rejected['odom_out_of_order'] == 1
    loop.at(2 * DT + LAG)
    loop.odom(odom(2 * DT))
    loop.answer(2 * DT)                                   # every earlier command is in
    assert not loop.answers(0)
    loop.nut.spin_until(lambda: len(loop.estimates.messages) == 2, WAIT_S, 'two estimates')
    loop.nut.spin_for(0.1)
    assert len(loop.estimates.messages) == 2              # it moved once per new sample


def test_stale_odometry_and_stale_reference_give_no_command(loop):
    loop.at(0)
    loop.ref(reference_message(0, DT, samples(200), frames.WORLD_FRAME))
    loop.at(10**9)                                        # 1 s later, timeout 0.5 s
    loop.odom(odom(DT))
    assert loop.node.rejected['odom_stale'] == 1
    loop.odom(odom(990_000_000))                          # fresh, but the reference is old
    loop.at(10**9 + LAG)
    loop.ref(reference_message(10**9, DT, samples(10), frames.WORLD_FRAME))
    loop.odom(odom(10**9))
    loop.answer(10**9)
    assert not loop.answers(DT) and not loop.answers(990_000_000)


def test_invalid_and_absurd_inputs_are_rejected_and_counted(loop):
    loop.at(LAG)
    bad = samples(10)
    bad[3] = ReferenceSample(np.array([np.nan, 0, 0, 0]), np.zeros(4), np.zeros(4))
    loop.ref(reference_message(0, DT, bad, frames.WORLD_FRAME))
    loop.ref(reference_message(0, DT, [ReferenceSample(np.array([0.0, 10.0, 10.0, 0.0]),
                                                       np.array([1e4, 0, 0, 0]),
                                                       np.zeros(4))] * 10,
                               frames.WORLD_FRAME))
    loop.ref(reference_message(0, DT, samples(50), 'map'))
    assert [loop.node.rejected[k] for k in ('reference_invalid', 'reference_bounds',
                                            'reference_frame')] == [1, 1, 1]
    loop.ref(reference_message(0, DT, samples(50), frames.WORLD_FRAME))
    wrong = odom(0, frame='map_of_somewhere_else')
    bad_q, zero_q = odom(0), odom(0)
    bad_q.pose.pose.orientation.w = 2.0
    zero_q.pose.pose.orientation.z = zero_q.pose.pose.orientation.w = 0.0
    for msg in (wrong, bad_q, zero_q, odom(0, eta=(math.nan, 0, 0, 0)),
                odom(0, nu=(0, math.inf, 0, 0)),
                odom(0, nu=(1e3, 0, 0, 0)), odom(0, nu=(0, 0, 0, 50.0)),
                odom(0, eta=(1e6, 9.0, 9.0, 1.0))):
        loop.odom(msg)
    rejected = loop.node.rejected
    assert (rejected['odom_frame'], rejected['odom_invalid'], rejected['odom_bounds']) == \
        (1, 4, 3)
    loop.odom(odom(0))
    loop.answer(0)
    assert len(loop.answers(0)) == 1
    loop.at(DT + LAG)
    loop.odom(odom(DT, nu=(5.0, 0, 0, 0)))                # 5 m/s in 10 ms: 500 m/s^2
    assert loop.node.rejected['odom_bounds'] == 4
    status = loop.status(lambda s: values(s).get('rejected_odom_bounds') == '4',
                         'the rejections on /diagnostics')
    assert values(status)['rejected_reference_frame'] == '1'


def test_a_second_source_with_old_stamps_is_a_conflict_and_counted(loop):
    loop.at(10 * 10**9 + LAG)
    loop.ref(reference_message(10 * 10**9, DT, samples(100), frames.WORLD_FRAME))
    loop.odom(odom(10 * 10**9))
    loop.odom(odom(10 * 10**9 + DT))
    loop.answer(10 * 10**9 + DT)
    loop.odom(odom(9 * 10**9 + 900_000_000))              # 110 ms back: another vehicle
    node = loop.node
    assert node.state == 'CONFLICT' and 'odometry stamps went back' in node.reason
    assert node.supervisor.source_conflicts == 1 and node.rejected['odom_out_of_order'] == 1
    loop.odom(odom(10 * 10**9 + 2 * DT))                  # the first source: not answered
    loop.ref(reference_message(9 * 10**9, DT, samples(100), frames.WORLD_FRAME))
    assert node.rejected['reference_out_of_order'] == 1
    status = loop.status(lambda s: values(s).get('state') == 'CONFLICT', 'CONFLICT')
    assert status.level == DiagnosticStatus.ERROR
    assert not loop.answers(10 * 10**9 + 2 * DT)


def test_enu_flu_odometry_gives_the_same_physical_command(ros_context):
    """The same vehicle state in NED/FRD and in REP-103 ENU/FLU: the controller computes
    the same physical wrench, published in each vehicle's own body convention."""
    eta_ned, nu_frd = np.array([1.0, 9.0, 9.5, 0.7]), np.array([0.2, 0.1, -0.1, 0.05])
    wrenches = []
    for world, body in ((frames.WORLD_FRAME, frames.BODY_FRAME), ('odom', 'base_link')):
        loop = Loop(ros_context, PAPER)
        try:
            loop.at(LAG)
            loop.ref(reference_message(0, DT, samples(10), frames.WORLD_FRAME))
            loop.odom(odom(0, eta_ned, nu_frd, world, body))    # fill_odometry converts
            loop.answer(0)
            out = loop.answers(0)[0]
            assert out.header.frame_id == body
            wrenches.append(wrench_vector(out)[1])              # read back as FRD
        finally:
            loop.close()
    np.testing.assert_allclose(wrenches[0], wrenches[1], atol=1e-9)


def test_an_enu_reference_is_followed_as_the_same_ned_one(ros_context):
    """A vehicle at rest exactly on a resting reference sent in REP-103 ENU (frame
    ``odom``): no wrench (it saturated every axis when the reference was read as NED),
    and the same as for that reference sent in NED, for an offset vehicle too."""
    on = [ReferenceSample(np.array([3.0, 9.0, 9.0, 1.0]), np.zeros(4), np.zeros(4))] * 10
    results = {}
    for frame in ('odom_ned', 'odom'):
        loop = Loop(ros_context, PAPER)
        try:
            loop.at(DT + LAG)
            loop.ref(reference_message(0, DT, on, frame), raw=True)
            loop.odom(odom(0, eta=(3.0, 9.0, 9.0, 1.0)), raw=True)
            loop.odom(odom(DT, eta=(3.2, 8.9, 9.1, 1.1)), raw=True)
            results[frame] = loop.answer(0), loop.answer(DT)
        finally:
            loop.close()
    assert np.max(np.abs(results['odom'][0])) <= 1e-9, results['odom'][0]
    assert np.max(np.abs(results['odom'][1])) > 1.0
    np.testing.assert_allclose(results['odom'][1], results['odom_ned'][1], atol=1e-9)


def test_a_navigation_jump_is_held_at_zero_with_the_reason_and_released(loop):
    loop.at(LAG)
    loop.ref(reference_message(0, DT, samples(500), frames.WORLD_FRAME))
    for k in range(3):
        loop.odom(odom(k * DT))
    loop.answer(2 * DT)
    n = len(loop.commands.messages)
    loop.at(3 * DT + LAG)
    loop.odom(odom(3 * DT, eta=(20.0, 9.0, 9.0, 1.0)))    # 20 m off: zero at once
    assert loop.node.state == 'NAVIGATION' and 'position stepped 20 m' in loop.node.reason
    loop.zero_since(n)
    for k in range(4, 60):                                # 0.6 s of it: never followed
        loop.at(k * DT + LAG)
        if k % 20 == 0:
            loop.ref(reference_message(k * DT, DT, samples(100), frames.WORLD_FRAME))
        loop.odom(odom(k * DT, eta=(20.0, 9.0, 9.0, 1.0)))
    status = loop.status(lambda s: values(s).get('state') == 'NAVIGATION', 'NAVIGATION')
    assert status.level == DiagnosticStatus.ERROR and 'accept_navigation' in status.message
    loop.at(60 * DT + LAG)
    loop.odom(odom(60 * DT))                              # back where the vehicle is
    assert np.any(loop.answer(60 * DT)) and loop.node.state == 'ACTIVE'
    assert not any(np.any(wrench_vector(m)[1]) for m in loop.commands.messages[n:]
                   if 3 * DT <= wrench_vector(m)[0] < 60 * DT)
    assert loop.node.rejected['odom_jump'] == 57


def test_accept_navigation_adopts_a_solution_that_stays_jumped(loop):
    loop.at(LAG)
    loop.ref(reference_message(0, DT, samples(500), frames.WORLD_FRAME))
    loop.odom(odom(0))
    loop.at(DT + LAG)
    loop.odom(odom(DT, eta=(0.0, 9.0, 9.0, 1.0 + math.pi)))   # heading turned by pi
    assert loop.node.state == 'NAVIGATION' and 'heading' in loop.node.reason
    response = loop.accept_navigation()
    assert response.success and 'heading' in response.message
    assert loop.node.state != 'NAVIGATION'
    loop.at(2 * DT + LAG)
    loop.odom(odom(2 * DT, eta=(0.0, 9.0, 9.0, 1.0 + math.pi)))
    assert np.any(loop.answer(2 * DT))


def test_an_inverted_vehicle_is_held_at_zero_until_level(loop):
    loop.at(LAG)
    loop.ref(reference_message(0, DT, samples(500), frames.WORLD_FRAME))
    loop.odom(odom(0))
    loop.answer(0)
    n = len(loop.commands.messages)
    inverted = odom(DT)
    q = frames.euler_to_quaternion(math.pi, 0.0, 1.0)
    o = inverted.pose.pose.orientation
    o.x, o.y, o.z, o.w = q
    loop.at(DT + LAG)
    loop.odom(inverted)
    assert loop.node.state == 'NAVIGATION' and '(inverted)' in loop.node.reason
    assert loop.node.rejected['odom_attitude'] == 1
    loop.zero_since(n)
    loop.at(2 * DT + LAG)
    loop.odom(odom(2 * DT))
    assert np.any(loop.answer(2 * DT)) and not loop.answers(DT)


def test_references_that_jump_turn_too_fast_or_tilt_are_rejected(loop):
    loop.at(LAG)
    loop.ref(reference_message(0, DT, samples(100), frames.WORLD_FRAME))
    spin = [ReferenceSample(s.eta, s.eta_dot, np.array([0.0, 0.0, 0.0, 1e4]))
            for s in samples(100)]
    loop.ref(reference_message(0, DT, spin, frames.WORLD_FRAME))
    loop.ref(reference_message(0, DT, samples(100, x0=2.0), frames.WORLD_FRAME))
    tilted = reference_message(0, DT, samples(100), frames.WORLD_FRAME)
    for point in tilted.points:
        r = point.transforms[0].rotation
        r.x, r.y, r.z, r.w = frames.euler_to_quaternion(0.0, 0.8, math.pi / 3)
    loop.ref(tilted)
    rejected = loop.node.rejected
    assert (rejected['reference_bounds'], rejected['reference_jump'],
            rejected['reference_attitude']) == (1, 1, 1)
    loop.odom(odom(0))
    tau = loop.answer(0)                                   # from the first window
    core = AdaptiveController(loop.node.config.law)
    ref = reference_window(reference_message(0, DT, samples(100), 'odom_ned')).sample_at(0)
    eta, eta_dot = frames.state_from_odometry(*frames.odometry_fields(np.array(HOME),
                                                                      np.zeros(4)))
    np.testing.assert_array_equal(tau, frames.world_to_body(eta[3],
                                                            core.update(0, eta, eta_dot,
                                                                        ref).tau))
