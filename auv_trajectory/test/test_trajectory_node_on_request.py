"""trajectory_node with start_mode on_request, in-process, driven through its topics and
services only: a stand-in controller (its get_state service and transition_event topic)
and a driver's ENU odometry on the probe node. The hold follows the vehicle, freezes on
activation, start places the path at the vehicle from rest, hold stops it, and
immediate mode refuses both."""
from __future__ import annotations

import math

import numpy as np
import pytest
from lifecycle_msgs.msg import State, TransitionEvent
from lifecycle_msgs.srv import GetState
from nav_msgs.msg import Odometry
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy
from std_srvs.srv import Trigger
from trajectory_msgs.msg import MultiDOFJointTrajectory

from auv_common.ros.messages import reference_window
from auv_common.testing import NodeUnderTest
from auv_trajectory.trajectory_node import LIFECYCLE_EVENTS, TrajectoryNode

pytestmark = pytest.mark.dds

# the vehicle as an ENU driver reports it (REP-103: x east, y north, z up, yaw from east)
ENU = (-2.0, 3.0, -1.5, math.pi / 2 - 0.7)
NED = (3.0, -2.0, 1.5, 0.7)
RELIABLE = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)


class Vehicle:
    """The probe's side: the controller's lifecycle and the driver's odometry."""

    def __init__(self, under: NodeUnderTest) -> None:
        self.under = under
        probe = under.probe
        self.state = State.PRIMARY_STATE_UNCONFIGURED
        probe.create_service(GetState, 'controller/get_state', self._on_get_state)
        self._events = probe.create_publisher(TransitionEvent, 'controller/transition_event',
                                              LIFECYCLE_EVENTS)
        self._odom = probe.create_publisher(Odometry, 'odom', 10)
        self.windows = under.capture(MultiDOFJointTrajectory, 'reference', RELIABLE)
        self._start = probe.create_client(Trigger, 'trajectory/start')
        self._hold = probe.create_client(Trigger, 'trajectory/hold')

    def _on_get_state(self, _request, response):
        response.current_state.id = self.state
        return response

    def activate(self, active: bool = True) -> None:
        self.state = State.PRIMARY_STATE_ACTIVE if active else State.PRIMARY_STATE_INACTIVE
        event = TransitionEvent()
        event.goal_state.id = self.state
        self._events.publish(event)

    def odometry(self, x: float, y: float, z: float, yaw: float) -> None:
        msg = Odometry()
        msg.header.stamp = self.under.probe.get_clock().now().to_msg()
        msg.header.frame_id, msg.child_frame_id = 'odom', 'base_link'
        p = msg.pose.pose
        p.position.x, p.position.y, p.position.z = x, y, z
        p.orientation.z, p.orientation.w = math.sin(yaw / 2), math.cos(yaw / 2)
        self._odom.publish(msg)

    def start(self) -> Trigger.Response:
        return self.under.call(self._start, Trigger.Request())

    def hold(self) -> Trigger.Response:
        return self.under.call(self._hold, Trigger.Request())

    def newest_window(self):
        return reference_window(self.windows.messages[-1])

    def wait_window(self, predicate, what: str):
        """Until a window published from now on satisfies ``predicate``."""
        seen = len(self.windows)
        self.under.spin_until(lambda: any(predicate(reference_window(m))
                                          for m in self.windows.messages[seen:]), 10, what)
        return next(reference_window(m) for m in reversed(self.windows.messages)
                    if predicate(reference_window(m)))


def on_pose(pose):
    return lambda w: np.allclose(w.samples[0].eta, pose, atol=1e-9)


@pytest.fixture
def vehicle(ros_context):
    node = TrajectoryNode(context=ros_context, namespace='/auv', parameter_overrides=[
        Parameter('use_sim_time', value=False), Parameter('start_mode', value='on_request')])
    under = NodeUnderTest(node, ros_context)
    yield Vehicle(under)
    under.close()


def test_the_hold_follows_the_vehicle_then_freezes_on_activation(vehicle) -> None:
    vehicle.under.spin_for(0.6)
    assert len(vehicle.windows) == 0                   # no pose yet: no reference
    vehicle.odometry(*ENU)
    vehicle.wait_window(on_pose(NED), 'a hold on the vehicle, converted from ENU')
    vehicle.odometry(-1.0, 3.0, -1.5, math.pi / 2 - 0.7)           # it drifts 1 m north
    moved = (3.0, -1.0, 1.5, 0.7)
    vehicle.wait_window(on_pose(moved), 'the hold following it')
    vehicle.activate()
    vehicle.under.spin_for(0.3)
    vehicle.odometry(*ENU)                              # it drifts back: the hold stays
    vehicle.under.spin_for(0.8)
    w = vehicle.newest_window()
    np.testing.assert_allclose(w.samples[-1].eta, moved, atol=1e-9)
    assert not any(s.eta_dot.any() or s.eta_ddot.any() for s in w.samples)


def test_start_places_the_path_at_the_vehicle_and_hold_stops_it(vehicle) -> None:
    vehicle.odometry(*ENU)
    vehicle.wait_window(on_pose(NED), 'the hold')
    refused = vehicle.start()
    assert not refused.success and 'activate it first' in refused.message
    vehicle.activate()
    vehicle.under.spin_until(lambda: vehicle.start().success, 10, 'start accepted')
    w = vehicle.wait_window(lambda w: w.samples[-1].eta_dot.any(), 'the path moving')
    np.testing.assert_allclose(w.samples[0].eta, NED, atol=1e-3)     # from the vehicle
    vehicle.odometry(*ENU)
    vehicle.under.spin_for(1.5)
    answer = vehicle.hold()
    assert answer.success and 'stopping paper-circle' in answer.message
    vehicle.under.spin_for(1.5)
    w = vehicle.newest_window()
    assert not any(s.eta_dot.any() for s in w.samples)                 # at rest again
    assert 0.0 < np.linalg.norm(w.samples[0].eta[:2] - NED[:2]) < 0.5   # along the path


def test_the_controller_deactivating_ends_the_path(vehicle) -> None:
    vehicle.odometry(*ENU)
    vehicle.activate()
    vehicle.under.spin_until(lambda: vehicle.start().success, 10, 'start accepted')
    vehicle.activate(False)
    vehicle.odometry(-1.0, 3.0, -1.5, math.pi / 2 - 0.7)
    vehicle.wait_window(on_pose((3.0, -1.0, 1.5, 0.7)), 'the hold following the vehicle')


def test_immediate_mode_refuses_start_and_hold(ros_context) -> None:
    node = TrajectoryNode(context=ros_context, namespace='/auv',
                          parameter_overrides=[Parameter('use_sim_time', value=False)])
    under = NodeUnderTest(node, ros_context)
    try:
        for name in ('start', 'hold'):
            client = under.probe.create_client(Trigger, f'trajectory/{name}')
            answer = under.call(client, Trigger.Request())
            assert not answer.success and 'start_mode is immediate' in answer.message
    finally:
        under.close()


@pytest.mark.parametrize('name,value,message', [
    ('start_mode', 'later', 'start_mode must be one of immediate, on_request'),
    ('controller', 'my controller', 'controller must be a node name'),
    ('max_speed', 0.0, 'max_speed'),
])
def test_bad_start_values_are_refused_with_the_reason(ros_context, name, value, message):
    with pytest.raises(Exception, match=message):
        TrajectoryNode(context=ros_context, parameter_overrides=[Parameter(name, value=value)])
