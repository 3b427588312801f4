"""trajectory_node in-process: windows, the run-time switch (smooth, onto the new path),
and refusal of invalid values at start and at run time."""
import math
import os
import sys

import numpy as np
import pytest
import rclpy
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock

from auv_common import testing
from auv_common.core.timebase import ns_to_stamp
from auv_common.ros.messages import reference_window
from auv_trajectory.trajectories import make_trajectory, sample
from auv_trajectory.trajectory_node import Switch, TrajectoryNode, path_sampler, switch_to

os.environ.setdefault('AMENT_PREFIX_PATH', sys.prefix)
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
DT = 10_000_000


class Capture:
    def __init__(self):
        self.messages = []

    def publish(self, msg):
        self.messages.append(msg)


@pytest.fixture
def ctx():
    c = rclpy.Context()
    rclpy.init(context=c, domain_id=testing.in_process_domain())
    yield c
    rclpy.try_shutdown(context=c)


@pytest.fixture
def node(ctx):
    n = TrajectoryNode(context=ctx, parameter_overrides=[Parameter('use_sim_time', value=True)])
    n._ref_pub, n._pose_pub = Capture(), Capture()
    yield n
    n.destroy_node()


def tick(node, t_ns):
    node.get_clock().set_ros_time_override(rclpy.time.Time(nanoseconds=t_ns))
    msg = Clock()
    ns_to_stamp(t_ns, msg.clock)
    node._on_clock(msg)


def run(node, start_ns, end_ns):
    for t in range(start_ns, end_ns, DT):
        tick(node, t)


def effective_reference(node):
    """What a controller uses at each dt: the newest window that covers the time (each
    window's samples up to the start of the next one)."""
    windows = [reference_window(m) for m in node._ref_pub.messages]
    out = {}
    for i, w in enumerate(windows):
        nxt = windows[i + 1].start_ns if i + 1 < len(windows) else None
        for t, smp in zip(w.t_ns, w.samples):
            if nxt is None or t < nxt:
                out[t] = smp
    keys = sorted(out)
    return (np.array(keys) / 1e9, np.array([out[t].eta for t in keys]),
            np.array([out[t].eta_dot for t in keys]),
            np.array([out[t].eta_ddot for t in keys]))


def assert_smooth(times, eta, eta_dot, eta_ddot):
    dt = np.diff(times)
    assert np.allclose(dt, 0.01)
    # pose moves no more than its rates allow, rate no more than its acceleration allows
    # (the sampled maxima, with a margin for the peaks between samples)
    v = np.max(np.abs(eta_dot), axis=0)
    a = np.max(np.abs(eta_ddot), axis=0)
    assert np.all(np.abs(np.diff(eta, axis=0)) <= 1.05 * 0.01 * v + 1e-4 * a + 1e-9)
    assert np.all(np.abs(np.diff(eta_dot, axis=0)) <= 1.05 * 0.01 * a + 1e-6)
    # and the published rate is the derivative of the published pose
    fd = np.diff(eta, axis=0) / 0.01
    mid = 0.5 * (eta_dot[1:] + eta_dot[:-1])
    np.testing.assert_allclose(fd, mid, atol=1e-3)


@pytest.mark.dds
def test_a_repeated_clock_sends_the_window_again(node):
    """The lockstep plant's resend repeats /clock: the window goes out again (the first
    may have been lost to a late match), while an advancing clock within the window
    sends nothing new."""
    run(node, 0, 5 * DT)
    assert len(node._ref_pub.messages) == 1
    tick(node, 4 * DT)                      # the same stamp again: a resend
    assert len(node._ref_pub.messages) == 2
    assert reference_window(node._ref_pub.messages[1]).start_ns == 4 * DT
    tick(node, 5 * DT)
    assert len(node._ref_pub.messages) == 2


@pytest.mark.dds
def test_switch_at_run_time_is_smooth_and_converges_to_the_new_path(node):
    run(node, 0, 5 * 10**9)
    result = node.set_parameters([Parameter('scenario', value='paper-spiral')])[0]
    assert result.successful, result.reason
    assert node.config.trajectory.scenario == 'paper-spiral' and node.switches == 1
    run(node, 5 * 10**9, 17 * 10**9)
    times, eta, eta_dot, eta_ddot = effective_reference(node)
    assert times[0] == 0.0 and times[-1] >= 16.9
    assert_smooth(times, eta, eta_dot, eta_ddot)
    old, new = make_trajectory(), node.config.trajectory
    for t, e, ed in zip(times, eta, eta_dot):
        if t <= 4.99:       # up to the switch (at the last tick, 4.99 s): the old path, untouched
            np.testing.assert_allclose(e, sample(old, t).eta, atol=1e-9)
        if t >= 15.0:       # after switch_time (10 s): exactly the new path
            np.testing.assert_allclose(e, sample(new, t).eta, atol=1e-9)
            np.testing.assert_allclose(ed, sample(new, t).eta_dot, atol=1e-9)
    # the depth really went from the circle's 10 m to the spiral's z = t
    assert abs(eta[times <= 4.99][-1][2] - 10.0) < 1e-9 and abs(eta[-1][2] - times[-1]) < 1e-9


@pytest.mark.dds
def test_switch_of_path_parameter_and_a_second_switch_during_the_first(node):
    run(node, 0, 2 * 10**9)
    assert node.set_parameters([Parameter('switch_time', value=4.0)])[0].successful
    assert node.switches == 0                       # not a trajectory change
    assert node.set_parameters([Parameter('radius', value=12.0)])[0].successful
    run(node, 2 * 10**9, 4 * 10**9)
    # both at once (set_parameters would make two switches, one per parameter)
    assert node.set_parameters_atomically([Parameter('scenario', value='helix'),
                                           Parameter('descent_rate', value=0.2)]).successful
    run(node, 4 * 10**9, 10 * 10**9)
    assert node.switches == 2
    times, eta, eta_dot, eta_ddot = effective_reference(node)
    assert_smooth(times, eta, eta_dot, eta_ddot)
    new = node.config.trajectory
    tail = times >= 8.0 + 1e-9
    expect = np.array([sample(new, t).eta for t in times[tail]])
    d = eta[tail] - expect
    d[:, 3] = [math.remainder(x, 2 * math.pi) for x in d[:, 3]]   # whole turns may differ
    np.testing.assert_allclose(d, 0.0, atol=1e-9)


@pytest.mark.dds
@pytest.mark.parametrize('name, value, words', [
    ('radius', -5.0, 'radius'), ('scenario', 'zigzag', 'scenario'),
    ('waypoints', [0.0, 1.0, 2.0], 'waypoints'), ('switch_time', -1.0, 'switch_time'),
    ('descent_rate', float('nan'), 'descent_rate')])
def test_invalid_value_at_run_time_is_refused_and_the_old_trajectory_goes_on(node, name, value,
                                                                            words):
    run(node, 0, 10**9)
    before = node.config
    result = node.set_parameters([Parameter(name, value=value)])[0]
    assert not result.successful and words in result.reason, result.reason
    assert node.config == before and node.switches == 0
    n = len(node._ref_pub.messages)
    run(node, 10**9, 2 * 10**9)
    assert len(node._ref_pub.messages) > n          # still publishing, the old path
    times, eta, *_ = effective_reference(node)
    np.testing.assert_allclose(eta, [sample(before.trajectory, t).eta for t in times],
                               atol=1e-9)


@pytest.mark.dds
def test_read_only_parameters_cannot_change(node):
    result = node.set_parameters([Parameter('dt', value=0.02)])[0]
    assert not result.successful and node.config.dt_ns == DT


@pytest.mark.dds
@pytest.mark.parametrize('name, value', [('radius', -5.0), ('horizon_steps', 1),
                                         ('scenario', 'zigzag'), ('waypoints', [0.0, 1.0])])
def test_invalid_start_value_refuses_to_start(ctx, name, value):
    # out of a descriptor's range, rclpy raises InvalidParameterValueException (not a
    # ValueError: see test_fault_injection for what that means for the process)
    with pytest.raises((ValueError, rclpy.exceptions.InvalidParameterValueException),
                       match=name):
        TrajectoryNode(context=ctx, parameter_overrides=[Parameter(name, value=value)])


@pytest.mark.parametrize('old, new', [
    (make_trajectory(), make_trajectory(scenario='excite')),
    (make_trajectory(heading=3.0), make_trajectory(heading=-3.0)),   # across +-pi
    (make_trajectory(scenario='lawnmower'), make_trajectory(scenario='helix', radius=3.0)),
])
def test_switch_is_c2_and_takes_the_yaw_the_short_way(old, new):
    f = switch_to(path_sampler(old), new, t0=3.0, duration=5.0)
    assert isinstance(f, Switch)
    h = 1e-4
    for t in np.linspace(2.5, 8.5, 61):
        s, sp, sm = f(t), f(t + h), f(t - h)
        np.testing.assert_allclose((sp.eta - sm.eta) / (2 * h), s.eta_dot, atol=1e-5)
        np.testing.assert_allclose((sp.eta_dot - sm.eta_dot) / (2 * h), s.eta_ddot, atol=1e-3)
    psi = np.array([f(t).eta[3] for t in np.linspace(3.0, 8.0, 501)])
    assert np.max(np.abs(np.diff(psi))) < 0.05           # no wrap jump
    # the blend turns at most half a turn beyond what the two paths turn by themselves
    turn = abs(f(8.0).eta[3] - f(3.0).eta[3])
    own = sum(abs(sample(p, 8.0).eta[3] - sample(p, 3.0).eta[3]) for p in (old, new))
    assert turn <= math.pi + own + 1e-9, (turn, own)


@pytest.mark.dds
def test_the_planned_path_is_latched_and_is_the_trajectory(node):
    from rclpy.qos import DurabilityPolicy
    assert node._path_pub.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL
    node._path_pub = Capture()
    node.publish_path(0.0)
    (path,) = node._path_pub.messages
    assert len(path.poses) == 301 and path.header.frame_id == 'odom_ned'   # 300 s, 1 s apart
    traj = node.config.trajectory
    for t in (0, 17, 300):
        pose = path.poses[t].pose
        eta = sample(traj, float(t)).eta
        assert (pose.position.x, pose.position.y, pose.position.z) == pytest.approx(eta[:3])
        assert pose.orientation.z == pytest.approx(math.sin(eta[3] / 2))
    node.set_parameters([Parameter('path_duration', value=0.0)])
    node.publish_path(0.0)
    assert len(node._path_pub.messages) == 1        # 0: no path
