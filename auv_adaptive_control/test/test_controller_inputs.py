"""controller_node's inputs in-process, driven through its topics and services
(controller_harness): which odometry and reference it answers, which it refuses and how
it says so, the frames it converts, and how it holds navigation it cannot follow. The
node clock runs LAG behind the samples, so every wrench stamped like a sample answers it."""
import math

import numpy as np
import pytest
from controller_harness import (
    DT,
    HOME,
    LAG,
    PAPER,
    WAIT_S,
    ControllerUnderTest,
    odometry,
    samples,
)
from diagnostic_msgs.msg import DiagnosticStatus

from auv_adaptive_control.laws.base import AdaptiveController
from auv_adaptive_control.laws.paper import PAPER_PARAM_NAMES
from auv_adaptive_control.supervisor import WARN_WINDOW_S
from auv_common.core import frames
from auv_common.core.reference import ReferenceSample
from auv_common.ros.messages import (
    alpha_hat_names,
    reference_message,
    reference_window,
    wrench_vector,
)

pytestmark = pytest.mark.dds            # a node on its own context, in-process


@pytest.fixture
def c(ros_context):
    made = ControllerUnderTest(ros_context, PAPER)
    yield made
    made.close()


def window(t_ns, points, frame=frames.WORLD_FRAME):
    return reference_message(t_ns, DT, points, frame)


def frames_of_answers(c, t_ns):
    return [m.header.frame_id for m in c.commands.messages if wrench_vector(m)[0] == t_ns]


def core_command(c, points, eta=HOME, t_ns=0):
    """What the bare law gives at the window's start for a vehicle at rest at ``eta``,
    in the body frame, and the law after that update."""
    core = AdaptiveController(c.node.config.law)
    ref = reference_window(window(0, points, 'odom_ned')).sample_at(t_ns)
    eta, eta_dot = frames.state_from_odometry(*frames.odometry_fields(np.array(eta),
                                                                      np.zeros(4)))
    out = core.update(t_ns, eta, eta_dot, ref)
    return frames.world_to_body(eta[3], out.tau), core


def test_command_needs_a_covering_reference_and_matches_the_core(c):
    c.set_clock(LAG)
    c.odom(0)                                            # no reference yet: it waits
    assert c.answers(0) == []
    c.reference(0, window=samples(10))
    tau_body = c.wait_answer(0)
    assert frames_of_answers(c, 0) == [frames.BODY_FRAME]
    # the same numbers as the core, rotated into the body frame
    want, core = core_command(c, samples(10))
    np.testing.assert_array_equal(tau_body, want)
    c.spin_until(lambda: c.estimates.messages, WAIT_S, 'the estimate')
    est = c.estimates.messages[0]
    assert alpha_hat_names(est) == list(PAPER_PARAM_NAMES)
    np.testing.assert_array_equal(est.data, core.theta_hat)


def test_repeat_gets_the_same_command_and_old_stamps_are_dropped(c):
    c.set_clock(DT + LAG)
    c.send_reference(window(0, samples(10)), raw=True)
    c.send_odometry(odometry(DT), raw=True)
    c.odom(DT)                                           # resent by a lockstep plant
    c.spin_until(lambda: len(c.answers(DT)) == 2, WAIT_S, 'the command again')
    np.testing.assert_array_equal(c.answers(DT)[0], c.answers(DT)[1])
    c.odom(0)
    assert c.node.rejected['odom_out_of_order'] == 1
    c.set_clock(2 * DT + LAG)
    c.odom(2 * DT)
    c.wait_answer(2 * DT)                                # every earlier command is in
    assert not c.answers(0)
    assert [len(c.answers(t)) for t in (DT, 2 * DT)] == [2, 1]
    c.spin_until(lambda: len(c.estimates) >= 2, WAIT_S, 'two estimates')
    c.take_ready()                  # one estimate per new sample, none for the resend
    assert len(c.estimates) == 2


def test_stale_odometry_and_stale_reference_give_no_command(c):
    c.set_clock(0)
    c.reference(0, window=samples(200))
    c.set_clock(10**9)                                   # 1 s later, timeout 0.5 s
    c.odom(DT)
    assert c.node.rejected['odom_stale'] == 1
    c.odom(990_000_000)                                  # fresh, but the reference is old
    c.set_clock(10**9 + LAG)
    c.reference(10**9, window=samples(10))
    c.odom(10**9)
    c.wait_answer(10**9)
    assert not c.answers(DT) and not c.answers(990_000_000)


def test_invalid_and_absurd_inputs_are_rejected_and_counted(c):
    c.set_clock(LAG)
    bad = samples(10)
    bad[3] = ReferenceSample(np.array([np.nan, 0, 0, 0]), np.zeros(4), np.zeros(4))
    c.send_reference(window(0, bad))
    c.send_reference(window(0, [ReferenceSample(np.array([0.0, 10.0, 10.0, 0.0]),
                                                np.array([1e4, 0, 0, 0]),
                                                np.zeros(4))] * 10))
    c.send_reference(window(0, samples(50), 'map'))
    assert [c.node.rejected[k] for k in ('reference_invalid', 'reference_bounds',
                                         'reference_frame')] == [1, 1, 1]
    c.send_reference(window(0, samples(50)))
    wrong = odometry(0, frame='map_of_somewhere_else')
    bad_q, zero_q = odometry(0), odometry(0)
    bad_q.pose.pose.orientation.w = 2.0
    zero_q.pose.pose.orientation.z = zero_q.pose.pose.orientation.w = 0.0
    for msg in (wrong, bad_q, zero_q, odometry(0, eta=(math.nan, 0, 0, 0)),
                odometry(0, nu=(0, math.inf, 0, 0)),
                odometry(0, nu=(1e3, 0, 0, 0)), odometry(0, nu=(0, 0, 0, 50.0)),
                odometry(0, eta=(1e6, 9.0, 9.0, 1.0))):
        c.send_odometry(msg)
    rejected = c.node.rejected
    assert (rejected['odom_frame'], rejected['odom_invalid'], rejected['odom_bounds']) == \
        (1, 4, 3)
    assert c.answers(0) == []
    c.odom(0)
    c.wait_answer(0)
    assert len(c.answers(0)) == 1
    c.set_clock(DT + LAG)
    c.odom(DT, nu=(5.0, 0, 0, 0))                        # 5 m/s in 10 ms: 500 m/s^2
    assert c.node.rejected['odom_bounds'] == 4
    status = c.wait_status(lambda s: s.values.get('rejected_odom_bounds') == '4',
                           'the rejections on /diagnostics')
    assert status.values['rejected_reference_frame'] == '1'


def test_a_second_source_with_old_stamps_is_a_conflict_and_counted(c):
    c.set_clock(10 * 10**9 + LAG)
    c.reference(10 * 10**9)
    c.odom(10 * 10**9)
    c.odom(10 * 10**9 + DT)
    c.wait_answer(10 * 10**9 + DT)
    c.odom(9 * 10**9 + 900_000_000)                      # 110 ms back: another vehicle
    node = c.node
    assert node.state == 'CONFLICT' and 'odometry stamps went back' in node.reason
    assert node.supervisor.source_conflicts == 1 and node.rejected['odom_out_of_order'] == 1
    c.odom(10 * 10**9 + 2 * DT)                          # the first source: not answered
    c.send_reference(window(9 * 10**9, samples(100)))
    assert node.rejected['reference_out_of_order'] == 1
    status = c.wait_status(lambda s: s.state == 'CONFLICT', 'CONFLICT')
    assert status.level == DiagnosticStatus.ERROR
    assert not c.answers(10 * 10**9 + 2 * DT)


def test_enu_flu_odometry_gives_the_same_physical_command(ros_context):
    """The same vehicle state in NED/FRD and in REP-103 ENU/FLU: the controller computes
    the same physical wrench, published in each vehicle's own body convention."""
    eta_ned, nu_frd = np.array([1.0, 9.0, 9.5, 0.7]), np.array([0.2, 0.1, -0.1, 0.05])
    wrenches = []
    for world, body in ((frames.WORLD_FRAME, frames.BODY_FRAME), ('odom', 'base_link')):
        c = ControllerUnderTest(ros_context, PAPER)
        try:
            c.set_clock(LAG)
            c.reference(0, window=samples(10))
            c.odom(0, eta=eta_ned, nu=nu_frd, frame=world, child=body)
            wrenches.append(c.wait_answer(0))                  # read back as FRD
            assert frames_of_answers(c, 0) == [body]
        finally:
            c.close()
    np.testing.assert_allclose(wrenches[0], wrenches[1], atol=1e-9)
    assert np.max(np.abs(wrenches[0])) > 1.0


def test_an_enu_reference_is_followed_as_the_same_ned_one(ros_context):
    """A vehicle at rest exactly on a resting reference sent in REP-103 ENU (frame
    ``odom``): no wrench (it saturated every axis when the reference was read as NED),
    and the same as for that reference sent in NED, for an offset vehicle too."""
    on = [ReferenceSample(np.array([3.0, 9.0, 9.0, 1.0]), np.zeros(4), np.zeros(4))] * 10
    results = {}
    for frame in ('odom_ned', 'odom'):
        c = ControllerUnderTest(ros_context, PAPER)
        try:
            c.set_clock(DT + LAG)
            c.send_reference(window(0, on, frame), raw=True)
            c.send_odometry(odometry(0, eta=(3.0, 9.0, 9.0, 1.0)), raw=True)
            c.send_odometry(odometry(DT, eta=(3.2, 8.9, 9.1, 1.1)), raw=True)
            results[frame] = c.wait_answer(0), c.wait_answer(DT)
        finally:
            c.close()
    assert np.max(np.abs(results['odom'][0])) <= 1e-9, results['odom'][0]
    assert np.max(np.abs(results['odom'][1])) > 1.0
    np.testing.assert_allclose(results['odom'][1], results['odom_ned'][1], atol=1e-9)


def test_a_navigation_jump_is_held_at_zero_with_the_reason_and_released(c):
    c.set_clock(LAG)
    c.reference(0, n=500)
    for k in range(3):
        c.odom(k * DT)
    c.wait_answer(2 * DT)
    n = len(c.commands)
    c.set_clock(3 * DT + LAG)
    c.odom(3 * DT, eta=(20.0, 9.0, 9.0, 1.0))            # 20 m off: zero at once
    assert c.node.state == 'NAVIGATION' and 'position stepped 20 m' in c.node.reason
    c.wait_zero_after(n)
    for k in range(4, 60):                               # 0.6 s of it: never followed
        c.set_clock(k * DT + LAG)
        if k % 20 == 0:
            c.reference(k * DT)
        c.odom(k * DT, eta=(20.0, 9.0, 9.0, 1.0))
    status = c.wait_status(lambda s: s.state == 'NAVIGATION', 'NAVIGATION')
    assert status.level == DiagnosticStatus.ERROR and 'accept_navigation' in status.message
    c.set_clock(60 * DT + LAG)
    c.odom(60 * DT)                                      # back where the vehicle is
    assert np.any(c.wait_answer(60 * DT)) and c.node.state == 'ACTIVE'
    held = [tau for t, tau in c.wrenches()[n:] if 3 * DT <= t < 60 * DT]
    assert held and not any(np.any(tau) for tau in held)
    assert c.node.rejected['odom_jump'] == 57


def test_accept_navigation_adopts_a_solution_that_stays_jumped(c):
    c.set_clock(LAG)
    c.reference(0, n=500)
    c.odom(0)
    c.set_clock(DT + LAG)
    c.odom(DT, eta=(0.0, 9.0, 9.0, 1.0 + math.pi))      # heading turned by pi
    assert c.node.state == 'NAVIGATION' and 'heading' in c.node.reason
    response = c.accept_navigation()
    assert response.success and 'heading' in response.message
    assert c.node.state != 'NAVIGATION'
    c.set_clock(2 * DT + LAG)
    c.odom(2 * DT, eta=(0.0, 9.0, 9.0, 1.0 + math.pi))
    assert np.any(c.wait_answer(2 * DT))


def test_an_inverted_vehicle_is_held_at_zero_until_level(c):
    c.set_clock(LAG)
    c.reference(0, n=500)
    c.odom(0)
    c.wait_answer(0)
    n = len(c.commands)
    inverted = odometry(DT)
    o = inverted.pose.pose.orientation
    o.x, o.y, o.z, o.w = frames.euler_to_quaternion(math.pi, 0.0, 1.0)
    c.set_clock(DT + LAG)
    c.send_odometry(inverted)
    assert c.node.state == 'NAVIGATION' and '(inverted)' in c.node.reason
    assert c.node.rejected['odom_attitude'] == 1
    c.wait_zero_after(n)
    c.set_clock(2 * DT + LAG)
    c.odom(2 * DT)
    assert np.any(c.wait_answer(2 * DT)) and not c.answers(DT)


def test_references_that_jump_turn_too_fast_or_tilt_are_rejected(c):
    c.set_clock(LAG)
    c.reference(0)
    spin = [ReferenceSample(s.eta, s.eta_dot, np.array([0.0, 0.0, 0.0, 1e4]))
            for s in samples(100)]
    c.send_reference(window(0, spin))
    c.reference(0, window=samples(100, x0=2.0))
    tilted = window(0, samples(100))
    for point in tilted.points:
        r = point.transforms[0].rotation
        r.x, r.y, r.z, r.w = frames.euler_to_quaternion(0.0, 0.8, math.pi / 3)
    c.send_reference(tilted)
    rejected = c.node.rejected
    assert (rejected['reference_bounds'], rejected['reference_jump'],
            rejected['reference_attitude']) == (1, 1, 1)
    c.odom(0)
    tau = c.wait_answer(0)                               # from the first window
    np.testing.assert_array_equal(tau, core_command(c, samples(100))[0])


def test_a_recent_rejection_makes_an_active_status_warn_until_it_is_old(c):
    """An ACTIVE status says WARN while a rejection is younger than WARN_WINDOW_S of the
    node's (sim) time, OK once it is older."""
    c.set_clock(LAG)
    c.reference(0, n=300)
    c.odom(0)
    c.wait_answer(0)
    c.set_clock(DT + LAG)
    c.odom(DT, nu=(1e3, 0.0, 0.0, 0.0))                # refused: beyond max_speed
    c.odom(DT)
    c.wait_answer(DT)
    warned = c.wait_status(lambda s: s.state == 'ACTIVE', 'an ACTIVE status',
                           since=len(c.statuses()))
    assert warned.level == DiagnosticStatus.WARN, warned.message
    assert warned.values['rejected_odom_bounds'] == '1'
    end = int(WARN_WINDOW_S * 1e9) + 20 * DT
    for t in range(2 * DT, end + DT, DT):              # tracking on past the window
        c.set_clock(t + LAG)
        if t % (20 * DT) == 0:
            c.reference(t)
        c.odom(t)
    c.wait_answer(end)
    calm = c.wait_status(lambda s: s.state == 'ACTIVE', 'an ACTIVE status',
                         since=len(c.statuses()))
    assert calm.level == DiagnosticStatus.OK, calm.message
