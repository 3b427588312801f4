"""Offline runs on the vehicles people have: the 6-DOF plant, thrusters in the loop,
odometry at a sensor's rate and delay, gains by the rule. (Everything off by default
keeps the numbers of the 4-DOF runs: test_offline.py, test_batch.py and test_laws_offline.py.)"""
import math

import numpy as np
import pytest

from auv_bringup.batch import unsupported
from auv_bringup.offline import SimulationDiverged, run_offline
from auv_bringup.scenario import SimConfig
from auv_common.core.metrics import summarize

CASE1 = dict(scenario='paper-circle', law='slotine-li', start='origin', duration=700.0)


def rms(**kw):
    return summarize(run_offline(SimConfig(**{**CASE1, **kw}), engine='general'))[
        'rms_error_after_50s']


def assert_case1_converged(got):
    assert max(got['x'], got['y'], got['z']) < 0.01
    assert got['psi'] < 1e-3
    assert max(got['roll'], got['pitch']) < math.radians(2.0)


@pytest.mark.slow
def test_case1_slotine_li_on_the_6dof_plant():
    assert_case1_converged(rms(plant='body6'))


@pytest.mark.slow
def test_case1_slotine_li_on_the_bluerov2_from_the_origin_with_and_without_its_thrusters():
    """Its attitude hold keeps it upright through the transit to the circle (without
    it the Munk moments roll it over and the run diverges: docs/vehicles.md); on its
    eight thrusters it tracks within twice the exact wrench's error."""
    kw = dict(plant='body6', vehicle='bluerov2-heavy')
    runs = {}
    for thrusters in ('none', 'bluerov2-heavy'):
        log = run_offline(SimConfig(**{**CASE1, **kw, 'thrusters': thrusters}),
                          engine='general')
        runs[thrusters] = summarize(log)['rms_error_after_50s']
        assert_case1_converged(runs[thrusters])
        assert np.max(np.abs(log.attitude)) < math.radians(5.0)      # over the whole run
    wrench, thrust = runs['none'], runs['bluerov2-heavy']
    position = lambda r: math.sqrt(r['x'] ** 2 + r['y'] ** 2 + r['z'] ** 2)
    assert position(thrust) < 2.0 * position(wrench)
    assert thrust['psi'] < 2.0 * wrench['psi'] and thrust != wrench


@pytest.mark.slow
def test_case1_paper_law_on_the_bluerov2_from_the_origin_converges_after_its_tumble():
    """The paper's law applies its full gains to the start error (no blend-in): kilo-
    newtons on a 14 kg vehicle, which tumbles at the speeds they give whatever holds
    its attitude, and then tracks the circle upright."""
    log = run_offline(SimConfig(**{**CASE1, 'law': 'paper', 'plant': 'body6',
                                   'vehicle': 'bluerov2-heavy'}), engine='general')
    assert_case1_converged(summarize(log)['rms_error_after_50s'])
    assert np.max(np.abs(log.attitude[:, 0])) > math.pi       # rolled over at the start


@pytest.mark.slow
def test_case1_on_the_thruster_plant_within_twice_the_wrench_plant():
    wrench, thrust = rms(plant='body'), rms(plant='body', thrusters='vectored4')
    position = lambda r: math.sqrt(r['x'] ** 2 + r['y'] ** 2 + r['z'] ** 2)
    assert position(thrust) < 2.0 * position(wrench)
    assert thrust['psi'] < 2.0 * wrench['psi']
    assert thrust != wrench and 'roll' not in thrust       # the thrusters were in the loop


@pytest.mark.slow
@pytest.mark.parametrize('thrusters', ['none', 'bluerov2-heavy'])
def test_5hz_odometry_100ms_late_converges_with_the_rule_not_with_the_defaults(thrusters):
    # Case 1's first 300 s on the 6-DOF plant
    slow = dict(plant='body6', odom_rate=5.0, odom_delay=0.1, duration=300.0,
                thrusters=thrusters)
    got = rms(gains='auto', **slow)
    assert max(got['x'], got['y'], got['z']) < 0.01 and got['psi'] < 0.01
    assert max(got['roll'], got['pitch']) < math.radians(2.0)
    try:        # with the defaults: diverges, or (thrust limited) keeps a large error
        default = rms(gains='default', **slow)
    except SimulationDiverged:
        return
    assert max(default.values()) > 0.05


def test_the_rule_keeps_the_default_gains_at_the_plant_rate():
    # auto is the controller's own gain_preset, for the run's odometry rate and delay
    auto = SimConfig(gains='auto', law='slotine-li')
    assert auto.node_parameters()['controller']['gain_preset'] == 'auto'
    law = auto.cores()[2].law
    assert law.k_d == (10.0, 20.0, 50.0, 10.0) and law.lam == (50.0, 10.0, 20.0, 20.0)
    assert 'gain_preset' not in SimConfig(law='slotine-li').node_parameters()['controller']
    slow = SimConfig(gains='auto', law='slotine-li', odom_rate=5.0, odom_delay=0.1)
    assert slow.node_parameters()['controller']['expected_odom_rate'] == 5.0
    assert max(slow.cores()[2].law.lam) < 5.0


def test_odometry_line_holds_the_command_between_samples():
    log = run_offline(SimConfig(**{**CASE1, 'duration': 2.0, 'plant': 'body6',
                                   'odom_rate': 5.0, 'odom_delay': 0.1}), engine='general')
    tau = log.tau_body
    assert np.all(tau[:10] == 0.0)                       # nothing before the first arrival
    changes = np.nonzero(np.any(np.diff(tau, axis=0) != 0.0, axis=1))[0] + 1
    # a new command only when a sample arrives: every 20 steps, 10 steps after it is taken
    assert len(changes) >= 5 and set(changes) <= set(range(10, 201, 20))


def test_new_options_are_checked_and_kept_out_of_the_batch():
    for kw, reason in ((dict(vehicle='bluerov2-heavy'), 'needs the 6-DOF plant'),
                       (dict(odom_rate=3.0), 'whole number'),
                       (dict(odom_delay=0.015), 'odom_delay'),
                       (dict(plant='body6', current=(0.1, 0, 0)), 'without current'),
                       (dict(thrusters='t200x3'), 'thrusters must be one of'),
                       (dict(gains='fast'), 'gains must be one of')):
        with pytest.raises(ValueError, match=reason):
            SimConfig(**kw)
    cfg = SimConfig(plant='body6', thrusters='vectored4', odom_rate=10.0)
    assert cfg.vehicle_options == ['plant body6', 'thrusters', 'odom_rate']
    assert 'does not simulate plant body6' in unsupported([cfg])
    # the plant node of the 6-DOF BlueROV2: the vehicle, its 4-DOF view the nominal plant
    body6 = SimConfig(plant='body6', vehicle='bluerov2-heavy', odom_rate=10.0)
    plant = body6.node_parameters()['plant']
    assert (plant['model'], plant['vehicle'], plant['odom_rate']) == ('body6',
                                                                     'bluerov2-heavy', 10.0)
    assert body6.cores()[1].plant.mass == pytest.approx([13.5 + 6.36, 13.5 + 7.12,
                                                         13.5 + 18.68, 0.37 + 0.222])
    assert body6.cores()[1].odom_every == 10


def test_command_line(tmp_path):
    from auv_bringup.cli import main
    out = tmp_path / 'summary.json'
    assert main(['--plant', 'body6', '--law', 'slotine-li', '--thrusters', 'bluerov2-heavy',
                 '--odom-rate', '10', '--odom-delay', '0.05', '--gains', 'auto',
                 '--duration', '60', '--quiet', '--summary', str(out)]) == 0
    import json
    summary = json.loads(out.read_text())
    assert set(summary['rms_error_after_50s']) == {'x', 'y', 'z', 'psi', 'roll', 'pitch'}
    assert summary['config']['gains'] == 'auto' and summary['config']['odom_rate'] == 10.0


def test_offline_thrusters_feed_the_achievable_wrench_to_the_anti_windup(monkeypatch):
    """As allocator_node answers every command with cmd_wrench/achievable: the paper's
    law from the origin asks more than the thrusters give, and the axes they cannot
    give stop adapting."""
    from auv_adaptive_control.controller_core import ControllerCore
    cfg = SimConfig(plant='body', law='paper', thrusters='vectored4', start='origin',
                    duration=5.0)
    fed = run_offline(cfg, engine='general')
    calls = []
    monkeypatch.setattr(ControllerCore, 'set_achievable',
                        lambda self, commanded, achievable: calls.append(achievable))
    unfed = run_offline(cfg, engine='general')
    assert len(calls) == 500               # every command but the last is answered
    assert not np.array_equal(fed.theta_hat, unfed.theta_hat)
