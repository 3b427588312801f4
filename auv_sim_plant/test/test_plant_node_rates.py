"""plant_node in-process: odometry at a sensor's rate and delay in lockstep (the steps
in between taken at once with the command held, /clock at 0 until the first command),
the 6-DOF vehicle's odometry, the trail."""
import copy
import os
import sys

import numpy as np
import pytest
import rclpy
from nav_msgs.msg import Odometry
from rclpy.parameter import Parameter
from rclpy.serialization import deserialize_message

from auv_common.core.timebase import stamp_to_ns
from auv_common.ros.messages import odometry_roll_pitch, wrench_bytes
from auv_common.testing import IN_PROCESS_DOMAIN

os.environ.setdefault('AMENT_PREFIX_PATH', sys.prefix)
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
pytestmark = pytest.mark.dds        # an rclpy context
DT_NS = 10_000_000


class Capture:
    def __init__(self):
        self.messages = []

    def publish(self, msg):
        self.messages.append(copy.deepcopy(msg))


@pytest.fixture
def ctx():
    c = rclpy.Context()
    rclpy.init(context=c, domain_id=IN_PROCESS_DOMAIN)     # in-process: nothing is discovered
    yield c
    rclpy.try_shutdown(context=c)


def plant(ctx, **overrides):
    from auv_sim_plant.plant_node import PlantNode
    node = PlantNode(context=ctx, parameter_overrides=[
        Parameter(k, value=v) for k, v in overrides.items()])
    node._odom_pub, node._clock_pub, node._trail_pub = Capture(), Capture(), Capture()
    return node


def stamps(node):
    return [stamp_to_ns(deserialize_message(m, Odometry).header.stamp)
            for m in node._odom_pub.messages]


def start(node):
    node._started = True
    node._publish_clock()
    node._advance()


def command(node, t_ns, tau=(20.0, 0.0, 0.0, 0.0)):
    node._on_cmd(wrench_bytes(t_ns, np.array(tau), 'base_link_frd'))


def test_lockstep_publishes_each_sample_late_and_waits_for_its_command_only(ctx):
    node = plant(ctx, odom_rate=20.0, odom_delay=0.03, clock_every=1, duration=0.2)
    try:
        start(node)
        # sample 0 goes out 3 steps late; the clock stays at 0 until it is answered
        assert node._k == 3 and stamps(node) == [0] and node._awaited_ns == 0
        assert {stamp_to_ns(m.clock) for m in node._clock_pub.messages} == {0}
        command(node, DT_NS)            # not the one awaited: ignored
        assert node._k == 3
        command(node, 0)                # steps 3 -> 8 (sample 5 is out at 8)
        assert node._k == 8 and stamps(node) == [0, 5 * DT_NS]
        assert stamp_to_ns(node._clock_pub.messages[-1].clock) == 8 * DT_NS
        command(node, 5 * DT_NS)
        command(node, 10 * DT_NS)
        command(node, 15 * DT_NS)       # sample 20 is not out before the end (t = 0.2 s)
        assert node.done.done() and node._k == 20
        assert stamps(node) == [0, 5 * DT_NS, 10 * DT_NS, 15 * DT_NS]
    finally:
        node.destroy_node()


def test_body6_odometry_carries_roll_and_pitch_and_the_trail_its_poses(ctx):
    node = plant(ctx, model='body6', vehicle='bluerov2-heavy', trail_length=3)
    try:
        start(node)
        for k in range(20):
            command(node, k * DT_NS, (30.0, 10.0, 5.0, 2.0))   # heels it (docs/vehicles.md)
        msgs = [deserialize_message(m, Odometry) for m in node._odom_pub.messages]
        assert len(msgs) == 21
        phi, theta = odometry_roll_pitch(node._odom_pub.messages[-1])
        assert (phi, theta) == pytest.approx(node._body6.attitude, abs=1e-12)
        assert abs(phi) + abs(theta) > 1e-9
        p, q = node._body6.roll_pitch[2:]
        ang = msgs[-1].twist.twist.angular
        assert (ang.x, ang.y) == pytest.approx((p, q), abs=1e-12)
        node._publish_trail()
        (trail,) = node._trail_pub.messages
        assert [stamp_to_ns(pose.header.stamp) for pose in trail.poses] == [
            18 * DT_NS, 19 * DT_NS, 20 * DT_NS]           # the last trail_length samples
        assert trail.header.frame_id == 'odom_ned'
        assert trail.poses[-1].pose.position.x == msgs[-1].pose.pose.position.x
    finally:
        node.destroy_node()


@pytest.mark.parametrize('overrides, words', [
    (dict(odom_rate=30.0), 'whole number'),
    (dict(odom_delay=0.005), 'odom_delay'),
    (dict(model='body6', mismatch=[1.1] * 12), 'without current and mismatch'),
])
def test_bad_rates_and_6dof_options_are_refused(overrides, words):
    from auv_sim_plant.config import PLANT_PARAMETERS
    with pytest.raises(ValueError, match=words):
        PLANT_PARAMETERS.build_from(overrides)


def test_thrusters_drive_the_plant_through_the_thruster_model(ctx):
    from std_msgs.msg import Float64MultiArray

    from auv_common.core.thrusters import layout
    from auv_sim_plant.dynamics import initial_state, rk4_values
    from auv_sim_plant.thruster_model import ThrusterPlant, ThrusterPlantParams
    from auv_sim_plant.vehicle import FOUR_DOF_ROWS
    node = plant(ctx, model='body', clock_mode='realtime', thrusters='vectored4',
                 failed_thrusters='t1', thruster_time_constant=0.05)
    try:
        setpoints = [30.0, 20.0, -10.0, 5.0, 40.0, 0.1]      # t6 inside its dead band
        for bad in ([1.0] * 5, [float('nan')] * 6):
            node._on_setpoints(Float64MultiArray(data=bad))
        assert node.rejected_commands == 2
        node._on_setpoints(Float64MultiArray(data=setpoints))
        node._tau = [500.0, 0.0, 0.0, 0.0]       # a wrench on cmd_wrench is not applied
        for _ in range(3):
            node._step()
        model = ThrusterPlant(layout('vectored4'), ThrusterPlantParams(time_constant=0.05,
                                                                       failed=(0,)))
        cfg = node.config
        x = initial_state(cfg.plant, cfg.initial_pose, cfg.initial_twist).tolist()
        for _ in range(3):
            x = rk4_values(x, model.step(setpoints, 0.01)[FOUR_DOF_ROWS].tolist(), cfg.plant,
                           0.01, current=[0.0, 0.0, 0.0])
        assert node._x == pytest.approx(x, abs=1e-12)
        assert node._thrusters.plant.thrust[0] == 0.0
        assert node._thrusters.plant.thrust[5] == 0.0
    finally:
        node.destroy_node()


def test_unknown_failed_thrusters_and_a_step_too_long_for_the_attitude_hold_are_refused():
    from auv_sim_plant.config import PLANT_PARAMETERS
    with pytest.raises(ValueError, match='attitude hold'):
        PLANT_PARAMETERS.build_from({'model': 'body6', 'vehicle': 'bluerov2-heavy',
                                     'dt': 0.1})
    PLANT_PARAMETERS.build_from({'model': 'body6', 'vehicle': 'paper', 'dt': 0.1})
    with pytest.raises(ValueError, match='t9'):
        PLANT_PARAMETERS.build_from({'thrusters': 'vectored4', 'clock_mode': 'realtime',
                                     'failed_thrusters': 't2, t9'})


class Journal:
    """Publishers that note, in one list, what each published in which order."""

    def __init__(self):
        self.entries = []

    def publisher(self, name):
        journal = self

        class _Pub:
            def publish(self, msg):
                journal.entries.append((name, copy.deepcopy(msg)))
        return _Pub()


def test_lockstep_thrusters_allocate_each_command_and_answer_it_before_the_next_state(ctx):
    """In lockstep the plant allocates the stamped command itself (the allocator's core,
    with the BlueROV2's attitude hold in the demand) and publishes what allocator_node
    would, stamped and framed like the command, before the next odometry sample."""
    from auv_common.core.allocation import Allocator
    from auv_common.core.thrusters import layout
    from auv_common.ros.messages import wrench6_of
    from auv_sim_plant.vehicle import Body6Run
    node = plant(ctx, model='body6', vehicle='bluerov2-heavy', thrusters='bluerov2-heavy')
    journal = Journal()
    node._odom_pub = journal.publisher('odom')
    node._allocation_pubs = tuple(journal.publisher(n) for n in
                                  ('setpoints', 'normalized', 'achievable'))
    try:
        start(node)
        twin = Body6Run('bluerov2-heavy', [0.0] * 4, [0.0] * 4)
        allocator = Allocator(layout('bluerov2-heavy'))
        for k, tau in enumerate([(30.0, 10.0, 5.0, 2.0), (400.0, 0.0, 0.0, 0.0)]):
            del journal.entries[:]
            node._on_cmd(wrench_bytes(k * DT_NS, np.array(tau), 'base_link'))   # FLU
            assert [name for name, _ in journal.entries] == [
                'setpoints', 'normalized', 'achievable', 'odom']
            expected = allocator.allocate(twin.demand6(tau))
            twin.x = node._body6.x.copy()
            (_, setpoints), _, (_, achievable), _ = journal.entries
            assert setpoints.data.tolist() == expected.forces.tolist()
            assert stamp_to_ns(achievable.header.stamp) == k * DT_NS
            assert achievable.header.frame_id == 'base_link'
            np.testing.assert_allclose(wrench6_of(achievable), expected.achieved, atol=1e-12)
        assert expected.saturated           # 400 N of surge is beyond the thrusters
    finally:
        node.destroy_node()


def test_realtime_thrusters_add_the_attitude_hold_to_the_allocators_setpoints(ctx):
    """In real time the allocator node's setpoints carry no roll or pitch moment: the
    BlueROV2's attitude hold is allocated on its own and added to them."""
    from std_msgs.msg import Float64MultiArray
    node = plant(ctx, model='body6', vehicle='bluerov2-heavy', clock_mode='realtime',
                 thrusters='bluerov2-heavy')
    try:
        node._body6.x[3], node._body6.x[10] = 0.1, -0.2       # heeled, pitching
        node._on_setpoints(Float64MultiArray(data=[1.0] * 8))
        k, c = node._body6.vehicle.attitude_hold
        wrench = node._thrust(0.01)
        forces = node._thrusters.plant.matrix @ np.ones(8)
        assert wrench[3] == pytest.approx(forces[3] - k * 0.1, abs=1e-9)
        assert wrench[4] == pytest.approx(forces[4] + c * 0.2, abs=1e-9)
    finally:
        node.destroy_node()
