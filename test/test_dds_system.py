"""System test: the three node processes (plus the recorder) over DDS in lockstep.

The run must converge, leave a readable bag, and give the same trajectory as the
offline run of the same configuration to 1e-9.
"""
import json
import subprocess
import sys

import numpy as np
import pytest

from auv_bringup.dds_run import run_dds
from auv_bringup.offline import run_offline
from auv_bringup.scenario import SimConfig
from auv_common.core.metrics import max_abs_difference, summarize

pytestmark = pytest.mark.dds


def assert_same_run(dds, offline, tol=1e-9):
    np.testing.assert_array_equal(dds.t_ns, offline.t_ns)
    for name in ('eta', 'eta_d', 'tau_body', 'theta_hat'):
        a, b = getattr(dds, name), getattr(offline, name)
        assert np.max(np.abs(a - b)) <= tol * max(1.0, np.max(np.abs(b))), name


@pytest.mark.parametrize('plant,start,gamma', [('paper', 'origin', 'paper'),
                                               ('body', 'reference', 'recommended')])
def test_lockstep_dds_run_equals_offline_and_converges(tmp_path, domain_id, plant, start,
                                                       gamma):
    cfg = SimConfig(scenario='paper-circle', plant=plant, start=start, gamma=gamma,
                    duration=15.0)
    result = run_dds(cfg, tmp_path / 'bag', domain_id=domain_id)
    assert result.ok, (result.status, result.exit_codes, result.logs)
    assert (tmp_path / 'bag' / 'metadata.yaml').exists()
    offline = run_offline(cfg)
    assert len(result.log.t_ns) == int(15.0 / 0.01) + 1      # every step, none lost
    assert_same_run(result.log, offline)
    dds_summary, off_summary = summarize(result.log), summarize(offline)
    off_summary.pop('run')
    assert max_abs_difference(dds_summary, off_summary) <= 1e-9
    assert all(abs(e) < 0.1 for e in dds_summary['final_abs_error'].values())


def test_auv_sim_cli_over_dds_prints_and_writes_the_summary(tmp_path, domain_id):
    out = tmp_path / 'summary.json'
    proc = subprocess.run(
        [sys.executable, '-m', 'auv_bringup.cli', '--scenario', 'paper-spiral',
         '--plant', 'paper', '--law', 'paper', '--gamma', 'recommended', '--alpha0', '0.5',
         '--start', 'reference', '--duration', '3', '--transport', 'dds', '--clock',
         'lockstep', '--bag', str(tmp_path / 'bag'), '--summary', str(out), '--json',
         '--domain-id', str(domain_id)], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    summary = json.loads(out.read_text())
    assert json.loads(proc.stdout) == summary
    assert summary['samples'] == 301 and summary['config']['transport'] == 'dds'
    assert list(summary['alpha_hat_final']) == ['m11', 'd11', 'm22', 'd22', 'm33', 'd33',
                                                'm44', 'd44']


def test_realtime_dds_run_completes_and_tracks(tmp_path, domain_id):
    cfg = SimConfig(scenario='paper-circle', start='reference', duration=4.0, clock='realtime')
    result = run_dds(cfg, None, domain_id=domain_id)
    assert result.ok, (result.status, result.exit_codes, result.logs)
    # a wall-clock loop skips samples when other work takes the CPUs: the run must go on
    # and track, not answer every sample
    assert len(result.log.t_ns) >= 0.5 * 401
    assert max(abs(v) for v in summarize(result.log)['final_abs_error'].values()) < 0.05


def test_best_effort_loop_subscriptions_lockstep_equals_offline_and_realtime_runs(
        tmp_path, domain_id):
    """loop_reliability best_effort (controller, plant, recorder): same numbers in
    lockstep, the bag still lists the publishers' reliable QoS, and realtime runs."""
    import yaml
    cfg = SimConfig(scenario='paper-circle', duration=5.0, loop_reliability='best_effort')
    result = run_dds(cfg, tmp_path / 'bag', domain_id=domain_id)
    assert result.ok, (result.status, result.exit_codes, result.logs)
    assert_same_run(result.log, run_offline(cfg))
    meta = yaml.safe_load((tmp_path / 'bag' / 'metadata.yaml').read_text())
    topics = {t['topic_metadata']['name']: t['topic_metadata']
              for t in meta['rosbag2_bagfile_information']['topics_with_message_count']}
    assert [q['reliability'] for q in topics['/auv/odom']['offered_qos_profiles']] == \
        ['reliable']
    realtime = SimConfig(scenario='paper-circle', start='reference', duration=3.0,
                         clock='realtime', loop_reliability='best_effort')
    rt = run_dds(realtime, None, domain_id=domain_id)
    assert rt.ok, (rt.status, rt.exit_codes, rt.logs)
    assert len(rt.log.t_ns) >= 0.5 * 301       # a busy machine skips some: see above


def test_loop_reliability_is_refused_unless_known():
    with pytest.raises(ValueError, match='loop_reliability'):
        SimConfig(loop_reliability='sometimes')


def test_lockstep_body6_at_a_sensor_rate_equals_offline(tmp_path, domain_id):
    """The 6-DOF plant with odometry at 20 Hz, 50 ms late: each published sample is the
    offline run's measurement of that step, its command the one offline applies once the
    sample has arrived, to 1e-9; the odometry carries the vehicle's roll and pitch."""
    from auv_bag.reader import BagReader
    from auv_bringup.dds_run import published_sample_steps
    from auv_common.ros.messages import odometry_fields

    cfg = SimConfig(scenario='paper-circle', plant='body6', law='slotine-li', start='origin',
                    duration=4.0, odom_rate=20.0, odom_delay=0.05)
    result = run_dds(cfg, tmp_path / 'bag', domain_id=domain_id)
    assert result.ok, (result.status, result.exit_codes, result.logs)
    offline = run_offline(cfg)
    taken = np.array(published_sample_steps(cfg))
    assert taken[1] == 5 and len(taken) == 80        # 1 / 20 Hz = 5 steps, 5 steps late
    np.testing.assert_array_equal(result.log.t_ns, offline.t_ns[taken])
    answered = taken + 5        # the command of a sample goes out when it arrives
    for name, rows in (('eta', taken), ('eta_d', taken), ('tau_body', answered),
                       ('theta_hat', answered)):
        a, b = getattr(result.log, name), getattr(offline, name)[rows]
        assert np.max(np.abs(a - b)) <= 1e-9 * max(1.0, np.max(np.abs(b))), name
    samples = {f.stamp_ns: f for f in (odometry_fields(m.data) for m in
                                       BagReader(tmp_path / 'bag').messages()
                                       if m.topic.endswith('/odom'))}   # resends repeat
    assert sorted(samples) == list(result.log.t_ns)
    tilt = max(max(abs(f.orientation[0]), abs(f.orientation[1])) for f in samples.values())
    rates = max(max(abs(f.angular[0]), abs(f.angular[1])) for f in samples.values())
    assert tilt > 1e-6 and rates > 1e-6          # roll and pitch, p and q are sent
    np.testing.assert_allclose(result.log.attitude, offline.attitude[taken], rtol=0,
                               atol=1e-9)            # the summary's roll and pitch
    assert {'roll', 'pitch'} <= set(summarize(result.log)['rms_error_after_50s'])


def test_realtime_dds_run_with_thrusters_tracks_through_the_allocator(tmp_path, domain_id):
    """--thrusters over DDS: allocator_node turns the commands into setpoints and the
    plant's thruster model drives the vehicle (the wrench on cmd_wrench is not applied):
    it still tracks."""
    cfg = SimConfig(scenario='paper-circle', plant='body', start='reference', duration=4.0,
                    clock='realtime', thrusters='vectored4')
    assert cfg.node_parameters()['plant']['thrusters'] == 'vectored4'
    result = run_dds(cfg, None, domain_id=domain_id, log_dir=tmp_path / 'logs')
    assert result.ok, (result.status, result.exit_codes, result.logs)
    assert set(result.exit_codes) == {'allocator', 'recorder', 'controller', 'trajectory',
                                      'plant'}
    assert len(result.log.t_ns) >= 0.9 * 401
    assert max(abs(v) for v in summarize(result.log)['final_abs_error'].values()) < 0.1
    assert 'refused' not in (tmp_path / 'logs' / 'plant.log').read_text()


@pytest.mark.parametrize('kw', [
    # the paper's law from the origin asks far more than the thrusters give: the
    # allocation scales the wrench and the achievable wrench stops adaptation
    dict(plant='body', law='paper', gamma='paper', thrusters='vectored4'),
    # the BlueROV2 on its eight thrusters, its attitude hold in the demand, odometry at
    # 20 Hz, 50 ms late
    dict(plant='body6', vehicle='bluerov2-heavy', thrusters='bluerov2-heavy',
         law='slotine-li', odom_rate=20.0, odom_delay=0.05)])
def test_lockstep_with_thrusters_equals_offline(tmp_path, domain_id, kw):
    """--thrusters in lockstep: the plant allocates each stamped command (no allocator
    node) and answers it on cmd_wrench/achievable before the next state, so the
    controller's anti-windup sees what the offline run feeds it: the same run to 1e-9."""
    from auv_bag.reader import BagReader
    from auv_bringup.dds_run import published_sample_steps
    from auv_common.ros.messages import wrench_fields

    cfg = SimConfig(scenario='paper-circle', start='origin', duration=4.0, **kw)
    assert cfg.node_parameters()['plant']['thrusters'] == kw['thrusters']
    result = run_dds(cfg, tmp_path / 'bag', domain_id=domain_id)
    assert result.ok, (result.status, result.exit_codes, result.logs)
    assert 'allocator' not in result.exit_codes
    offline = run_offline(cfg)
    taken = np.array(published_sample_steps(cfg))
    delay = round(cfg.odom_delay / cfg.dt)
    np.testing.assert_array_equal(result.log.t_ns, offline.t_ns[taken])
    for name, rows in (('eta', taken), ('eta_d', taken), ('tau_body', taken + delay),
                       ('theta_hat', taken + delay)):
        a, b = getattr(result.log, name), getattr(offline, name)[rows]
        assert np.max(np.abs(a - b)) <= 1e-9 * max(1.0, np.max(np.abs(b))), name
    # every command but the last (the run ends) is answered with its achievable wrench
    wrenches = {}
    for m in BagReader(tmp_path / 'bag').messages():
        if m.topic.endswith('/cmd_wrench') or m.topic.endswith('/cmd_wrench/achievable'):
            t_ns, _, tau = wrench_fields(m.data)
            wrenches.setdefault(m.topic.rsplit('/', 1)[-1], {})[t_ns] = tau
    commands, achievable = wrenches['cmd_wrench'], wrenches['achievable']
    assert set(achievable) >= set(result.log.t_ns[:-1]) and set(achievable) <= set(commands)
    short = [t for t in achievable if not np.allclose(achievable[t], commands[t], rtol=1e-6)]
    if kw['law'] == 'paper':
        assert len(short) > 10         # the anti-windup acted
