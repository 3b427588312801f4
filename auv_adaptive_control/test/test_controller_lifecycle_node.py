"""controller_node in-process through its lifecycle services, its e-stop and its
~/transition_event: every request answered, the node alive after each; the e-stop
latching, deactivating, released only when every publisher is clear, and a release that
leaves it inactive until a new activation; the first command held until latched e-stops
and a required recorder are there."""
import numpy as np
import pytest
from controller_harness import DT, ControllerUnderTest
from geometry_msgs.msg import WrenchStamped
from rcl_interfaces.msg import Log
from rclpy.node import Node
from std_msgs.msg import Bool

from auv_common.core import lifecycle as lc
from auv_common.ros import qos
from auv_common.testing import record_qos

pytestmark = pytest.mark.dds
# release_estop is refused until no publisher has said true for this long (the node's
# rule): the tests that release wait it out, the e-stop holding over it
QUIET_S = 2.0


@pytest.fixture
def ctrl(ros_context):
    c = ControllerUnderTest(ros_context)
    yield c
    c.close()


def tracking(c: ControllerUnderTest, t_ns: int) -> np.ndarray:
    """A reference and a sample at ``t_ns``; the command that answers it."""
    c.set_clock(t_ns)
    c.reference(t_ns)
    c.odom(t_ns)
    return c.wait_command(t_ns)


# (request: id, label), expected answer, state after: from active, each in turn
ABUSE = [((lc.ACTIVATE, ''), False, 'active'),            # activate while active
         ((lc.CONFIGURE, ''), False, 'active'),           # configure while active
         ((lc.CLEANUP, ''), False, 'active'),             # cleanup while active
         ((0, 'configure'), False, 'active'),
         ((99, ''), False, 'active'), ((0, ''), False, 'active'),   # unknown, create
         ((10, ''), False, 'active'), ((0, 'transition_success'), False, 'active'),
         ((0, 'deactivate'), True, 'inactive'),
         ((lc.DEACTIVATE, ''), False, 'inactive'),        # deactivate while inactive
         ((lc.CONFIGURE, ''), False, 'inactive'),
         ((lc.CLEANUP, ''), True, 'unconfigured'),
         ((lc.CLEANUP, ''), False, 'unconfigured'),       # cleanup while unconfigured
         ((lc.ACTIVATE, ''), False, 'unconfigured'),
         ((lc.DEACTIVATE, ''), False, 'unconfigured'),
         ((lc.CONFIGURE, 'activate'), False, 'unconfigured'),   # the label decides
         ((0, 'configure'), True, 'inactive'),
         ((lc.ACTIVATE, ''), True, 'active')]


def test_every_lifecycle_request_is_answered_and_the_node_lives_on(ctrl):
    tracking(ctrl, 0)
    # the start's four steps first: the capture has matched the node's events publisher
    # before the requests (its transient-local history keeps 10 of the 12 events)
    ctrl.spin_until(lambda: len(ctrl.events) >= 4, 30.0, 'the start\'s transition events')
    for k, ((transition_id, label), ok, state) in enumerate(ABUSE):
        assert ctrl.transition(transition_id, label) is ok, (transition_id, label)
        assert ctrl.lifecycle() == state, (transition_id, label)
    # the standard steps on ~/transition_event, for the accepted requests only
    ctrl.spin_until(lambda: len(ctrl.events) >= 12, 30.0, 'the transition events')
    steps = [(e.start_state.label, e.goal_state.label) for e in ctrl.events.messages]
    assert steps[:4] == [('unconfigured', 'configuring'), ('configuring', 'inactive'),
                         ('inactive', 'activating'), ('activating', 'active')]
    assert steps[4:] == [('active', 'deactivating'), ('deactivating', 'inactive'),
                         ('inactive', 'cleaningup'), ('cleaningup', 'unconfigured'),
                         ('unconfigured', 'configuring'), ('configuring', 'inactive'),
                         ('inactive', 'activating'), ('activating', 'active')]
    # alive and commanding again after all of it
    assert np.any(tracking(ctrl, 3 * DT))


def test_deactivate_sends_zero_at_once_and_nothing_is_computed_while_inactive(ctrl):
    assert np.any(tracking(ctrl, 0))
    n = len(ctrl.commands)
    assert ctrl.transition(lc.DEACTIVATE)
    zeros = ctrl.wrenches()[n:]
    assert zeros and not np.any(zeros[0][1])          # before the answer: zero at once
    ctrl.odom(DT)
    ctrl.take_ready()
    assert ctrl.answers(DT) == []
    status = ctrl.wait_status(lambda s: s.values['lifecycle'] == 'inactive', 'inactive')
    assert status.state == 'INACTIVE' and status.reason == 'lifecycle inactive'


def test_the_estop_zeroes_deactivates_and_a_release_needs_a_new_activation(ctrl):
    tracking(ctrl, 0)
    ctrl.spin_until(lambda: ctrl.estimates.messages, 10.0, 'an estimate')
    theta = list(ctrl.estimates.messages[-1].data)
    n = len(ctrl.commands)
    ctrl.estop(True)
    latched = ctrl.wait_state('ESTOP')
    assert latched.values['estop'] == 'latched' and latched.values['lifecycle'] == 'inactive'
    assert ctrl.lifecycle() == 'inactive'
    assert not np.any(ctrl.wrenches()[n][1])
    ctrl.odom(DT)
    ctrl.estop(False)                                   # a false never releases
    ctrl.take_ready()
    assert ctrl.answers(DT) == [], ctrl.wrenches()
    assert list(ctrl.estimates.messages[-1].data) == theta
    assert not ctrl.transition(lc.ACTIVATE)              # refused while latched ...
    assert not ctrl.transition(lc.DEACTIVATE)            # ... and so is this, answered
    refused = ctrl.release_estop()                       # a true less than 2 s ago
    assert not refused.success and 'said true' in refused.message
    ctrl.spin_for(QUIET_S)                               # the release rule's span
    assert not any(np.any(tau) for _, tau in ctrl.wrenches()[n:])    # latched: zero only
    n_status = len(ctrl.statuses())
    released = ctrl.release_estop()
    assert released.success and 'lifecycle activation' in released.message, released.message
    after = ctrl.wait_status(lambda s: s.values['estop'] == 'released', 'the release',
                             since=n_status)
    assert after.state == 'INACTIVE' and 'e-stop released' in after.reason
    ctrl.odom(2 * DT)
    ctrl.take_ready()
    assert ctrl.answers(2 * DT) == []                    # released: still not commanding
    assert ctrl.transition(lc.ACTIVATE)
    assert np.any(tracking(ctrl, 3 * DT))


def test_a_latched_true_refuses_the_release_whatever_another_publisher_says(ros_context):
    """Two transient-local publishers: one latched true, the other saying false last."""
    ctrl = ControllerUnderTest(ros_context)
    other = Node('other_button', context=ros_context)
    try:
        ctrl.estop(True, latched=True)
        ctrl.wait_state('ESTOP')
        pub = other.create_publisher(Bool, 'estop', qos.ESTOP_LATCHED)
        ctrl.executor.add_node(other)
        ctrl.spin_until(lambda: pub.get_subscription_count() >= 1, 10.0, 'matched')
        pub.publish(Bool(data=False))
        ctrl.spin_for(QUIET_S)                           # no true for 2 s on any path
        refused = ctrl.release_estop()
        assert not refused.success and 'still says true (1 of 2' in refused.message
        ctrl.estop(False, latched=True)                  # the first one clears too
        released = ctrl.release_estop()
        assert released.success, released.message
    finally:
        ctrl.executor.remove_node(other)
        other.destroy_node()
        ctrl.close()


def test_no_command_while_listening_for_a_latched_estop_after_the_start(ros_context):
    ctrl = ControllerUnderTest(ros_context, {'estop_listen': 10.0})
    try:
        ctrl.set_clock(0)
        ctrl.reference(0)
        for k in range(3):
            ctrl.odom(k * DT)
        waiting = ctrl.wait_status(lambda s: 'latched e-stop' in s.reason, 'the reason')
        assert waiting.state == 'WAITING'
        ctrl.estop(True, latched=True)                   # heard within the window
        ctrl.wait_state('ESTOP')
        ctrl.take_ready()
        assert all(not np.any(tau) for _, tau in ctrl.wrenches())
    finally:
        ctrl.close()


def test_require_recorder_holds_the_first_command_until_a_recorder_matches(ros_context):
    ctrl = ControllerUnderTest(ros_context, {'require_recorder': True})
    recorder = Node('recorder', context=ros_context)
    try:
        ctrl.set_clock(0)
        ctrl.reference(0)
        ctrl.odom(0)
        held = ctrl.wait_status(lambda s: 'recorder' in s.reason, 'the reason')
        assert held.state == 'WAITING' and 'require_recorder' in held.reason
        assert ctrl.law_commands(0) == []
        got = []
        recorder.create_subscription(WrenchStamped, 'cmd_wrench', got.append, record_qos())
        ctrl.executor.add_node(recorder)
        ctrl.set_clock(DT)
        ctrl.odom(DT)
        assert np.any(ctrl.wait_command(DT))
        ctrl.spin_until(lambda: got, 10.0, 'the recorder to get it')
    finally:
        ctrl.executor.remove_node(recorder)
        recorder.destroy_node()
        ctrl.close()


def _world_force(tau, psi: float) -> np.ndarray:
    """The body-frame X, Y of ``tau`` in the world frame (NED) at heading ``psi``."""
    c, s = np.cos(psi), np.sin(psi)
    return np.array([c * tau[0] - s * tau[1], s * tau[0] + c * tau[1]])


def test_an_activation_before_any_reference_holds_the_pose_until_one_comes(ros_context):
    """Odometry flowing, no reference yet (a trajectory node that has not heard the
    vehicle): the activation commands a hold on the first sample's pose, the reason says
    so, and the first window takes over."""
    c = ControllerUnderTest(ros_context, {'autostart': False})
    try:
        c.set_clock(0)
        c.odom(0)
        assert c.transition(lc.CONFIGURE) and c.transition(lc.ACTIVATE)
        home = (0.0, 9.0, 9.0, 1.0)
        c.set_clock(DT)
        c.odom(DT, eta=home)                            # the pose held
        c.set_clock(2 * DT)
        c.odom(2 * DT, eta=(0.05, 9.0, 9.0, 1.0))       # pushed 5 cm north since
        pull = _world_force(c.wait_command(2 * DT), home[3])
        assert pull[0] < 0 and abs(pull[1]) < 1e-6 * abs(pull[0]), pull   # back south
        status = c.wait_status(lambda s: 'holding the pose at activation' in s.message,
                               'the hold in the reason')
        assert status.state == 'ACTIVE'
        assert '(0.00, 9.00, 9.00) m NED, heading 57.3 deg' in status.message
        n = len(c.statuses())
        c.reference(2 * DT)                             # the trajectory's first window
        c.set_clock(3 * DT)
        c.odom(3 * DT)
        c.wait_command(3 * DT)
        after = c.wait_status(lambda s: s.message.endswith('commanding'), 'commanding',
                              since=n)
        assert after.state == 'ACTIVE'
    finally:
        c.close()


def test_the_activation_hold_ends_after_activation_hold_without_a_reference(ros_context):
    """The hold over, nothing is commanded: STALE, said on /diagnostics and in the log
    (each state entered is logged, though WAITING was logged a moment before)."""
    c = ControllerUnderTest(ros_context, {'autostart': False, 'activation_hold': 0.05})
    log = c.capture(Log, '/rosout', record_qos())
    try:
        c.set_clock(0)
        c.odom(0)
        assert c.transition(lc.CONFIGURE) and c.transition(lc.ACTIVATE)
        c.set_clock(DT)
        c.odom(DT)
        c.wait_answer(DT)
        n = len(c.commands)
        for k in range(2, 12):                          # 20 .. 110 ms: past the hold
            c.set_clock(k * DT)
            c.odom(k * DT)
        c.take_ready()
        assert not any(c.answers(k * DT) for k in range(7, 12)), c.wrenches()[n:]
        c.set_clock(60 * DT)                           # output_timeout 0.3 s later: STALE
        stale = c.wait_state('STALE')
        assert 'no reference' in stale.message, stale.message
        assert not any(np.any(tau) for t, tau in c.wrenches()[n:] if t > 6 * DT)
        c.spin_until(lambda: _logged(log, 'STALE: '), 10.0, 'STALE in the log')
        assert _logged(log, 'WAITING: ') and _logged(log, 'activation hold over')
    finally:
        c.close()


def _logged(log, text: str) -> bool:
    return any(text in m.msg for m in log.messages if m.name.endswith('controller'))
