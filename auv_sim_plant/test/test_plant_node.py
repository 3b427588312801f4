"""plant_node in-process, driven through its topics (plant_harness): odometry at a
sensor's rate and delay in lockstep (the steps in between taken at once with the command
held, /clock at 0 until the first command), the 6-DOF vehicle's odometry and trail,
thrusters in the loop in real time and in lockstep, and disturbances drawn once per
state; each compared with the pure modules the offline run uses."""
import numpy as np
import pytest
from plant_harness import DT_NS

from auv_common.core.thrusters import layout
from auv_common.core.timebase import stamp_to_ns
from auv_common.ros.messages import odometry_roll_pitch, wrench6_of
from auv_common.testing import WAIT_S
from auv_sim_plant.config import PLANT_PARAMETERS, make_disturbances, true_plant
from auv_sim_plant.dynamics import (
    initial_state,
    pose_and_body_twist,
    pose_and_body_twist_values,
    rk4_step,
    rk4_values,
)
from auv_sim_plant.thruster_model import ThrusterPlant, ThrusterPlantParams
from auv_sim_plant.vehicle import FOUR_DOF_ROWS, Body6Run, Thrusters

pytestmark = pytest.mark.dds        # an rclpy context
H = DT_NS / 1e9


def pose_and_twist(msg) -> tuple[list[float], list[float]]:
    """[x, y, z, psi], [u, v, w, r] of a NED/FRD odometry message (yaw-only attitude)."""
    p, q = msg.pose.pose.position, msg.pose.pose.orientation
    lin, ang = msg.twist.twist.linear, msg.twist.twist.angular
    return ([p.x, p.y, p.z, 2.0 * np.arctan2(q.z, q.w)], [lin.x, lin.y, lin.z, ang.z])


def test_lockstep_publishes_each_sample_late_and_waits_for_its_command_only(make_plant):
    p = make_plant(odom_rate=20.0, odom_delay=0.03, clock_every=1, duration=0.2)
    p.connect()
    p.sample(0)                     # sample 0 goes out 3 steps late, then it waits
    p.take_ready()
    assert p.stamps() == [0] and set(p.clocks()) == {0}    # /clock held at 0
    p.command(DT_NS)                # not the one awaited: ignored
    p.command(0)                    # steps 3 -> 8 (sample 5 is out at 8)
    p.sample(5 * DT_NS)
    p.take_ready()
    assert p.stamps() == [0, 5 * DT_NS]
    clocks = p.clocks()
    moving = clocks[clocks.index(next(c for c in clocks if c)):]
    assert set(clocks[:len(clocks) - len(moving)]) == {0}
    assert moving == [k * DT_NS for k in range(4, 9)]      # every step once, from 4 on
    for t in (5, 10, 15):           # sample 20 is not out before the end (t = 0.2 s)
        p.command(t * DT_NS)
    p.spin_until(p.node.done.done, WAIT_S, 'the end of the run')
    p.take_ready()
    assert p.stamps() == [0, 5 * DT_NS, 10 * DT_NS, 15 * DT_NS]
    assert p.clocks()[-1] == 20 * DT_NS


def test_body6_odometry_carries_roll_and_pitch_and_the_trail_its_poses(make_plant):
    p = make_plant(model='body6', vehicle='bluerov2-heavy', trail_length=3)
    twin = Body6Run('bluerov2-heavy', [0.0] * 4, [0.0] * 4)
    tau = (30.0, 10.0, 5.0, 2.0)                     # heels it (docs/vehicles.md)
    p.connect()
    p.sample(0)
    for k in range(20):
        p.command(k * DT_NS, tau)
        twin.step(twin.demand6(tau), H)
        last = p.sample((k + 1) * DT_NS)
    phi, theta = odometry_roll_pitch(last)
    assert (phi, theta) == pytest.approx(twin.attitude, abs=1e-12)
    assert abs(phi) + abs(theta) > 1e-9
    ang = last.twist.twist.angular
    assert (ang.x, ang.y) == pytest.approx(twin.roll_pitch[2:], abs=1e-12)
    # the trail, once a second: the last trail_length samples
    p.spin_until(lambda: any(stamp_to_ns(t.poses[-1].header.stamp) == 20 * DT_NS
                             for t in p.trail.messages), WAIT_S, 'the trail of the last sample')
    trail = next(t for t in p.trail.messages
                 if stamp_to_ns(t.poses[-1].header.stamp) == 20 * DT_NS)
    assert [stamp_to_ns(pose.header.stamp) for pose in trail.poses] == [
        18 * DT_NS, 19 * DT_NS, 20 * DT_NS]
    assert trail.header.frame_id == 'odom_ned'
    assert trail.poses[-1].pose.position.x == last.pose.pose.position.x


@pytest.mark.parametrize('overrides, words', [
    (dict(odom_rate=30.0), 'whole number'),
    (dict(odom_delay=0.005), 'odom_delay'),
    (dict(model='body6', mismatch=[1.1] * 12), 'without current and mismatch'),
])
def test_bad_rates_and_6dof_options_are_refused(overrides, words):
    with pytest.raises(ValueError, match=words):
        PLANT_PARAMETERS.build_from(overrides)


def test_realtime_thrusters_drive_the_plant_through_the_thruster_model(make_plant):
    """In real time with thrusters the setpoints drive the vehicle through the thruster
    model (a failed thruster gives nothing, one in its dead band nothing either); a
    wrench on cmd_wrench only starts the clock."""
    p = make_plant(model='body', clock_mode='realtime', thrusters='vectored4',
                   failed_thrusters='t1', thruster_time_constant=0.05)
    setpoints = [30.0, 20.0, -10.0, 5.0, 40.0, 0.1]      # t6 inside its dead band
    for values in ([1.0] * 5, [float('nan')] * 6, setpoints, [1.0] * 5):
        p.setpoints(values)
    p.wait_rejected(3)                  # in order: the good ones are in before the last
    assert p.node.rejected_commands == 3
    p.connect()
    p.sample(0)
    p.command(0, (500.0, 0.0, 0.0, 0.0))                  # starts the clock, not applied
    got = p.sample(3 * DT_NS)
    model = ThrusterPlant(layout('vectored4'), ThrusterPlantParams(time_constant=0.05,
                                                                   failed=(0,)))
    cfg = p.node.config
    x = initial_state(cfg.plant, cfg.initial_pose, cfg.initial_twist).tolist()
    for _ in range(3):
        x = rk4_values(x, model.step(setpoints, H)[FOUR_DOF_ROWS].tolist(), cfg.plant, H,
                       current=[0.0, 0.0, 0.0])
    assert model.thrust[0] == 0.0 and model.thrust[5] == 0.0
    eta, nu = pose_and_body_twist_values(x, cfg.plant)
    got_eta, got_nu = pose_and_twist(got)
    assert got_eta == pytest.approx(eta, abs=1e-12) and got_nu == pytest.approx(nu, abs=1e-12)
    assert np.any(np.abs(nu) > 1e-6)


def test_unknown_failed_thrusters_and_a_step_too_long_for_the_attitude_hold_are_refused():
    with pytest.raises(ValueError, match='attitude hold'):
        PLANT_PARAMETERS.build_from({'model': 'body6', 'vehicle': 'bluerov2-heavy',
                                     'dt': 0.1})
    PLANT_PARAMETERS.build_from({'model': 'body6', 'vehicle': 'paper', 'dt': 0.1})
    with pytest.raises(ValueError, match='t9'):
        PLANT_PARAMETERS.build_from({'thrusters': 'vectored4', 'clock_mode': 'realtime',
                                     'failed_thrusters': 't2, t9'})


def test_lockstep_thrusters_allocate_each_command_and_answer_it_before_the_next_state(
        make_plant):
    """In lockstep the plant allocates the stamped command itself (the allocator's core,
    with the BlueROV2's attitude hold in the demand) and publishes what allocator_node
    would, stamped and framed like the command. (That it does so before the next
    odometry sample, which no subscriber can tell across topics, shows in
    test/test_dds_system.py: the lockstep run equals the offline one.)"""
    p = make_plant(model='body6', vehicle='bluerov2-heavy', thrusters='bluerov2-heavy')
    twin = Body6Run('bluerov2-heavy', [0.0] * 4, [0.0] * 4)
    thrusters = Thrusters('bluerov2-heavy')
    p.connect()
    p.sample(0)
    for k, tau in enumerate([(30.0, 10.0, 5.0, 2.0), (400.0, 0.0, 0.0, 0.0)]):
        p.command(k * DT_NS, tau, 'base_link')                         # FLU
        expected = thrusters.allocate(twin.demand6(tau))
        twin.step(thrusters.wrench6(twin.demand6(tau), H), H)
        p.sample((k + 1) * DT_NS)
        p.spin_until(lambda: len(p.achievable) > k, WAIT_S, 'the achievable wrench')
        setpoints, achievable = p.setpoints_out.messages[k], p.achievable.messages[k]
        assert len(p.normalized) >= k + 1
        assert setpoints.data.tolist() == expected.forces.tolist()
        assert stamp_to_ns(achievable.header.stamp) == k * DT_NS
        assert achievable.header.frame_id == 'base_link'
        np.testing.assert_allclose(wrench6_of(achievable), expected.achieved, atol=1e-12)
    assert expected.saturated           # 400 N of surge is beyond the thrusters


def test_realtime_thrusters_add_the_attitude_hold_to_the_allocators_setpoints(make_plant):
    """In real time the allocator node's setpoints carry no roll or pitch moment: the
    BlueROV2's attitude hold is allocated on its own and added to them. One thruster on
    heels the vehicle; the plant follows the twin that adds the hold, not the one that
    does not."""
    p = make_plant(model='body6', vehicle='bluerov2-heavy', clock_mode='realtime',
                   thrusters='bluerov2-heavy')
    setpoints = [20.0] + [0.0] * 7
    p.setpoints(setpoints)
    p.setpoints([1.0])                                   # refused: after the good ones
    p.wait_rejected(1)
    p.connect()
    p.sample(0)
    p.command(0)                                         # starts the clock
    steps = 20
    got = odometry_roll_pitch(p.sample(steps * DT_NS))
    twins = {}
    for holds in (True, False):
        twin, thrusters = Body6Run('bluerov2-heavy', [0.0] * 4, [0.0] * 4), \
            Thrusters('bluerov2-heavy')
        for _ in range(steps):
            hold = (thrusters.allocator.allocate(twin.demand6([0.0] * 4)).forces
                    if holds else np.zeros(8))
            twin.step(thrusters.plant.step([s + f for s, f in zip(setpoints, hold)], H), H)
        twins[holds] = twin.attitude
    assert got == pytest.approx(twins[True], abs=1e-12)
    assert abs(twins[True][0] - twins[False][0]) > 1e-6        # the hold made a difference


def test_lockstep_resends_the_same_measurement_and_matches_the_core(make_plant):
    """Noise, current and mismatch: a resend repeats the very sample (the noise is drawn
    once per state), and the numbers are the core's, called as the offline run calls it."""
    overrides = {'model': 'body', 'noise_pose_std': [0.1, 0.1, 0.1, 0.01],
                 'noise_twist_std': [0.05, 0.05, 0.05, 0.005], 'current': [0.1, 0.0, 0.0],
                 'current_gm_time_constant': 20.0, 'current_gm_sigma': 0.1, 'seed': 3,
                 'mismatch': [1.1] * 12}
    p = make_plant(**overrides, resend_period=0.05)
    tau = np.array([10.0, -5.0, 2.0, 1.0])
    p.connect()
    p.spin_until(lambda: p.stamps()[:2] == [0, 0], WAIT_S, 'the first sample sent again')
    p.command(0, tau)
    p.sample(DT_NS)
    msgs = p.odometry.messages
    assert msgs[0] == msgs[1] and msgs[1] != msgs[p.stamps().index(DT_NS)]
    cfg = PLANT_PARAMETERS.build_from(overrides)
    plant, dist = true_plant(cfg), make_disturbances(cfg)
    x = initial_state(plant, cfg.initial_pose, cfg.initial_twist)
    expected = [dist.measure(*pose_and_body_twist(x, plant))]
    x = rk4_step(x, tau, plant, H, current=dist.current(0))
    expected.append(dist.measure(*pose_and_body_twist(x, plant)))
    for msg, (eta, nu) in zip((msgs[0], msgs[p.stamps().index(DT_NS)]), expected):
        pos, lin = msg.pose.pose.position, msg.twist.twist.linear
        assert [pos.x, pos.y, pos.z, lin.x, lin.y, lin.z] == [*eta[:3], *nu[:3]]
