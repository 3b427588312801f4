"""plant_node in-process, fed hostile input through its topics and parameter services
(plant_harness): invalid run-time parameters refused with the reason and the old kept,
malformed commands refused with zero wrench applied instead, bytes that are no wrench
ignored with the last good command kept, the real-time clock started by the first
command, and the QoS of its endpoints as the ROS graph shows them."""
import numpy as np
import pytest
from geometry_msgs.msg import WrenchStamped
from plant_harness import DT_NS, PlantUnderTest
from rclpy.qos import ReliabilityPolicy
from rclpy.serialization import serialize_message

from auv_common.ros import topics
from auv_common.ros.messages import wrench_vector
from auv_common.testing import WAIT_S
from auv_sim_plant.dynamics import initial_state, pose_and_body_twist_values, rk4_values

pytestmark = pytest.mark.dds        # an rclpy context
H = DT_NS / 1e9


def state_after(p: PlantUnderTest, taus) -> tuple[list[float], list[float]]:
    """The paper plant's pose and twist after a step with each of ``taus`` (its RK4, as
    the node takes it, without current)."""
    cfg = p.node.config
    x = initial_state(cfg.plant, cfg.initial_pose, cfg.initial_twist).tolist()
    for tau in taus:
        x = rk4_values(x, list(tau), cfg.plant, H, current=[0.0, 0.0, 0.0])
    return pose_and_body_twist_values(x, cfg.plant)


def published_state(msg) -> tuple[list[float], list[float]]:
    p, q = msg.pose.pose.position, msg.pose.pose.orientation
    lin, ang = msg.twist.twist.linear, msg.twist.twist.angular
    return ([p.x, p.y, p.z, 2.0 * np.arctan2(q.z, q.w)], [lin.x, lin.y, lin.z, ang.z])


def test_plant_refuses_invalid_parameters_at_run_time_and_goes_on(make_plant):
    p = make_plant()
    old = p.node.config
    for name, value, words in (('mass', [-1.0, 1.0, 1.0, 1.0], 'mass'),
                               ('max_wrench', -1.0, 'max_wrench'),
                               ('mismatch', [1.0] * 11, 'mismatch'),
                               ('dt', 0.02, 'read-only')):
        result = p.set_parameters(**{name: value})
        assert not result.successful, name
        assert words in result.reason, result.reason
        assert p.node.config == old
    p.connect()
    p.sample(0)
    p.command(0)
    p.sample(DT_NS)                                       # still steps
    assert p.set_parameters(max_wrench=500.0).successful
    assert p.get_parameters('max_wrench') == {'max_wrench': 500.0}
    assert p.node.config.max_wrench == 500.0


def wrench(force, frame) -> WrenchStamped:
    msg = WrenchStamped()
    msg.header.frame_id = frame
    msg.wrench.force.x, msg.wrench.force.y, msg.wrench.force.z = force
    return msg


@pytest.mark.parametrize('force, frame, refused', [
    ((float('nan'), 0.0, 0.0), 'base_link_frd', True),
    ((2e5, 0.0, 0.0), 'base_link_frd', True),            # > max_wrench 1e5
    ((0.0, 0.0, -1e300), 'base_link', True),
    ((10.0, 0.0, 0.0), '', True),                         # no frame: FRD or FLU unknown
    ((10.0, 5.0, 0.0), 'base_link', False),               # FLU: converted
    ((10.0, 5.0, 0.0), 'some_vehicle_frd', False),
])
@pytest.mark.parametrize('as_bytes', [True, False], ids=['raw', 'message'])
def test_plant_refuses_malformed_commands_with_zero_wrench(make_plant, force, frame,
                                                           refused, as_bytes):
    """Lockstep: the command of the first state refused (zero wrench applied instead, so
    the run steps) or applied, read back in FRD whatever its frame's convention."""
    p = make_plant()
    p.connect()
    p.sample(0)
    msg = wrench(force, frame)
    p.send_command(serialize_message(msg) if as_bytes else msg)
    got = published_state(p.sample(DT_NS))
    assert p.node.rejected_commands == int(refused)
    applied = np.zeros(4) if refused else wrench_vector(msg)[1]
    eta, nu = state_after(p, [applied])
    assert got == (pytest.approx(eta, abs=1e-12), pytest.approx(nu, abs=1e-12))
    assert np.any(np.abs(nu) > 1e-6) != refused           # what was applied shows


def test_plant_refuses_bytes_that_are_no_wrench_and_keeps_its_command(make_plant):
    """Real time: the last good command stays applied at every step whatever bytes come
    after it."""
    p = make_plant(clock_mode='realtime')
    p.connect()
    p.sample(0)
    good = wrench((7.0, 0.0, 0.0), 'base_link_frd')
    p.send_command(serialize_message(good))               # starts the clock
    data = serialize_message(good)
    for bad in (data[:-9], b'\x00\x00' + data[2:], data + bytes(8)):
        p.send_command(bad)
    p.wait_rejected(3)
    assert p.node.rejected_commands == 3
    k = max(p.stamps()) // DT_NS + 3                      # steps after the bad bytes
    got = published_state(p.sample(k * DT_NS))
    eta, nu = state_after(p, [[7.0, 0.0, 0.0, 0.0]] * k)
    assert got == (pytest.approx(eta, abs=1e-9), pytest.approx(nu, abs=1e-9))


def test_realtime_plant_starts_its_clock_with_the_first_command(make_plant):
    """In real time the plant sends t = 0, again after resend_period, and starts stepping
    on its wall timer once a first command has come, whatever its stamp (another
    controller may stamp its commands with its own clock)."""
    p = make_plant(clock_mode='realtime', dt=0.01, resend_period=0.1)
    p.connect()
    p.spin_until(lambda: len(p.stamps()) >= 2, WAIT_S, 't = 0 sent again')
    p.take_ready()
    assert set(p.stamps()) == {0} and set(p.clocks()) == {0}      # no step without one
    p.command(123_456_789)
    p.sample(3 * DT_NS)                                   # the wall timer steps


def endpoint(p: PlantUnderTest, kind: str, topic: str):
    info = getattr(p.probe, f'get_{kind}_info_by_topic')

    def own() -> list:
        return [e for e in info(topics.resolve(topic, '/')) if e.node_name == 'plant']
    p.spin_until(own, WAIT_S, f'the plant\'s {kind} on {topic} in the graph')
    (found,) = own()
    return found


def test_the_command_subscription_follows_loop_reliability(make_plant):
    p = make_plant(loop_reliability='best_effort')
    assert endpoint(p, 'subscriptions', topics.CMD_WRENCH).qos_profile.reliability == \
        ReliabilityPolicy.BEST_EFFORT
    assert endpoint(p, 'publishers', topics.ODOM).qos_profile.reliability == \
        ReliabilityPolicy.RELIABLE
