"""``auv-bag identify`` and ``auv-bag whatif`` on bags of offline closed-loop runs with
known truth (the body plant, the Table-1 vehicle, 1 mm and 1 mm/s odometry noise at
50 Hz), a bag whose supervisor was not ACTIVE for a while, a dive that excites too
little, and bags a user can break: too short, cut by a kill (then repaired), malformed,
without the topics (one line, exit 2, no traceback). No DDS."""
from __future__ import annotations

import json
import shutil
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.serialization import serialize_message

from auv_bag import BagReader, BagWriter, qos_profile_map
from auv_bag.cli import main as bag_main
from auv_bringup.identification.model import PARAMETERS
from auv_bringup.offline import run_offline
from auv_bringup.offline_bag import write_offline_bag
from auv_bringup.profiles import load_profile
from auv_bringup.scenario import SimConfig
from auv_common.core.metrics import SUMMARY_KEYS
from auv_common.core.vehicle_parameters import DAMPING_LINEAR, DAMPING_QUADRATIC, MASS
from auv_common.ros import messages, qos, topics

TRUTH = dict(zip(PARAMETERS, (*MASS, *DAMPING_LINEAR, *DAMPING_QUADRATIC)))
RATE_HZ = 50.0
NOISE = 1e-3


def _config(scenario: str, duration: float) -> SimConfig:
    return SimConfig(scenario=scenario, plant='body', law='slotine-li', start='reference',
                     duration=duration, noise_pose_std=(NOISE,) * 3 + (NOISE / 10,),
                     noise_twist_std=(NOISE,) * 3 + (NOISE / 10,), odom_rate=RATE_HZ,
                     gains='auto', seed=4, overrides={'controller': {'adaptation': 'projection'}})


def _bag(tmp: Path, scenario: str = 'excite', duration: float = 240.0) -> Path:
    config = _config(scenario, duration)
    return write_offline_bag(config, run_offline(config), tmp,
                             every=round(1.0 / (RATE_HZ * config.dt)))


@pytest.fixture(scope='module')
def dive_bag(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return _bag(tmp_path_factory.mktemp('dive') / 'bag')


@pytest.fixture(scope='module')
def short_bag(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return _bag(tmp_path_factory.mktemp('short') / 'bag', duration=60.0)


def _identify(bag: Path, tmp: Path, capsys, *extra: str) -> tuple[dict[str, Any], str]:
    summary = tmp / 'identify.json'
    assert bag_main(['identify', str(bag), '--quiet', '--summary', str(summary),
                     *extra]) == 0
    return json.loads(summary.read_text()), capsys.readouterr().out


def _one_line_error(capsys, *args: str) -> str:
    assert bag_main(list(args)) == 2
    err = capsys.readouterr().err
    assert 'Traceback' not in err and len(err.strip().splitlines()) == 1, err
    return err


@pytest.mark.slow
def test_identify_finds_the_vehicle_of_a_closed_loop_dive(dive_bag: Path, tmp_path: Path,
                                                          capsys) -> None:
    doc, out = _identify(dive_bag, tmp_path, capsys, '--profile',
                         str(tmp_path / 'mine.yaml'), '--plots', str(tmp_path / 'figs'))
    assert set(doc['parameters']) == set(PARAMETERS)
    for name, p in doc['parameters'].items():
        assert set(p) == {'value', 'std'}
        assert doc['excitation'][name]['status'] == 'good', (name, doc['excitation'][name])
        assert abs(p['value'] - TRUTH[name]) <= 4.0 * p['std'], (name, p)
        if TRUTH[name]:
            assert abs(p['value'] / TRUTH[name] - 1.0) < 0.02, (name, p)
    fit = doc['fit']['velocity_nrmse_percent']
    assert set(fit) == {'u', 'v', 'w', 'r'} and min(fit.values()) >= 90.0
    assert doc['trusted'] is True and doc['segments']['source'] == 'commands'
    assert doc['segments']['training'] and doc['segments']['holdout']
    assert 'trusted: every parameter' in out and 'mass_x' in out
    profile = load_profile(tmp_path / 'mine.yaml')
    assert profile.model.mass == pytest.approx(MASS, rel=0.02)
    assert profile.law == 'slotine-li'
    pytest.importorskip('matplotlib')
    assert sorted(p.name for p in (tmp_path / 'figs').iterdir()) == ['residuals.png',
                                                                     'velocities.png']


@pytest.mark.slow
def test_whatif_ranks_a_detuned_controller_below_the_recorded_one(
        dive_bag: Path, tmp_path: Path, capsys) -> None:
    _identify(dive_bag, tmp_path, capsys, '--profile', str(tmp_path / 'mine.yaml'))
    runs = {}
    for label, extra in (('recorded', []),
                         ('detuned', ['--param', 'controller.gain_preset="default"',
                                      '--param', 'controller.k_d=[2.0, 2.0, 2.0, 0.4]',
                                      '--param', 'controller.lambda=[0.5, 0.5, 0.5, 0.5]'])):
        path = tmp_path / f'{label}.json'
        assert bag_main(['whatif', str(dive_bag), '--profile', str(tmp_path / 'mine.yaml'),
                         '--quiet', '--summary', str(path), *extra]) == 0
        runs[label] = json.loads(path.read_text())
        assert set(SUMMARY_KEYS) <= set(runs[label]['recorded'])
        assert set(SUMMARY_KEYS) <= set(runs[label]['predicted'])
    out = capsys.readouterr().out
    assert 'recorded' in out and 'predicted' in out
    recorded = runs['recorded']['recorded']['rms_error_after_50s']
    as_recorded = runs['recorded']['predicted']['rms_error_after_50s']
    detuned = runs['detuned']['predicted']['rms_error_after_50s']
    for axis in ('x', 'y', 'z', 'psi'):
        # the recorded controller on the identified model: as it tracked (the bag also
        # holds 1 mm of odometry noise, the prediction none)
        assert as_recorded[axis] <= recorded[axis] + 2e-3, axis
        assert detuned[axis] > 3.0 * as_recorded[axis], axis
    assert runs['detuned']['overrides']['k_d'] == [2.0, 2.0, 2.0, 0.4]
    assert runs['recorded']['overrides'] == {}


def _status(stamp_ns: int, state: str) -> bytes:
    array = DiagnosticArray()
    array.header.stamp.sec, array.header.stamp.nanosec = divmod(stamp_ns, 1_000_000_000)
    array.status = [DiagnosticStatus(name='/auv/controller: adaptive control', values=[
        KeyValue(key='state', value=state), KeyValue(key='reason', value='test')])]
    return serialize_message(array)


@pytest.mark.slow
def test_only_active_time_is_used(dive_bag: Path, tmp_path: Path, capsys) -> None:
    """A span the supervisor was in ESTOP, whose recorded commands are not what moved the
    vehicle, is left out: the estimates stay those of the whole dive."""
    estop = (100 * 10**9, 130 * 10**9)
    bag = tmp_path / 'bag'
    with BagReader(dive_bag) as reader:
        info, metadata, msgs = reader.topics(), reader.metadata(), list(reader.messages())
    with BagWriter(bag) as w:
        ids = {t: w.add_topic(t, i.type, [qos_profile_map(qos.LOOP)]) for t, i in info.items()}
        diag = w.add_topic(topics.DIAGNOSTICS, 'diagnostic_msgs/msg/DiagnosticArray',
                           [qos_profile_map(qos.LOOP)])
        for name, record in metadata.items():
            w.add_run_metadata(name, record)
        for t in range(0, 241 * 10**9, 10**9):
            state = 'ESTOP' if estop[0] <= t < estop[1] else 'ACTIVE'
            w.write(diag, _status(t, state), t, t)
        for m in msgs:
            data = m.data
            if m.topic.endswith('/' + topics.CMD_WRENCH) and estop[0] <= m.log_time_ns < estop[1]:
                data = messages.wrench_bytes(m.log_time_ns - 2_000, np.zeros(4), 'base_link_frd')
            w.write(ids[m.topic], data, m.log_time_ns, m.publish_time_ns)
    doc, out = _identify(bag, tmp_path, capsys)
    assert doc['segments']['source'] == 'diagnostics'
    assert [s['state'] for s in doc['segments']['supervisor']] == ['ACTIVE', 'ESTOP', 'ACTIVE']
    assert all(not (a < 130.0 and b > 100.0) for a, b in doc['segments']['training'])
    for name, p in doc['parameters'].items():
        if TRUTH[name]:
            assert abs(p['value'] / TRUTH[name] - 1.0) < 0.03, (name, p)
    assert 'ACTIVE time (supervisor states)' in out


@pytest.mark.slow
def test_a_dive_that_excites_too_little_is_not_trusted(tmp_path: Path, capsys) -> None:
    bag = _bag(tmp_path / 'bag', scenario='paper-circle', duration=200.0)
    doc, out = _identify(bag, tmp_path, capsys)
    poor = {n: e for n, e in doc['excitation'].items() if e['status'] != 'good'}
    assert poor and doc['trusted'] is False
    assert 'not trusted yet' in out
    for name, e in poor.items():
        assert e['reason'] and e['status'] in ('confounded', 'weak', 'not_excited')
        assert f'{name} ' in out and e['status'] in out


def test_a_short_bag_is_one_line(tmp_path: Path, capsys) -> None:
    bag = _bag(tmp_path / 'bag', duration=5.0)
    err = _one_line_error(capsys, 'identify', str(bag), '--quiet')
    assert 'too little data' in err and 'docs/identification.md' in err


def test_a_bag_cut_by_a_kill_is_identified_after_repair(short_bag: Path, tmp_path: Path,
                                                        capsys) -> None:
    bag = tmp_path / 'bag'
    shutil.copytree(short_bag, bag)
    mcap = next(bag.glob('*.mcap'))
    data = mcap.read_bytes()
    mcap.write_bytes(data[:int(len(data) * 0.8)])
    (bag / 'metadata.yaml').unlink()
    assert 'auv-bag repair' in _one_line_error(capsys, 'identify', str(bag), '--quiet')
    assert bag_main(['repair', str(bag)]) == 0
    capsys.readouterr()
    doc, _ = _identify(bag, tmp_path, capsys)
    assert doc['equations'] > 0 and set(doc['parameters']) == set(PARAMETERS)


def test_malformed_and_foreign_bags_are_one_line(short_bag: Path, tmp_path: Path,
                                                 capsys) -> None:
    with BagReader(short_bag) as reader:
        info, msgs = reader.topics(), list(reader.messages())
    garbage = tmp_path / 'garbage'
    no_odometry = tmp_path / 'no_odometry'
    for bag, keep in ((garbage, None), (no_odometry, lambda t: not t.endswith('/odom'))):
        with BagWriter(bag) as w:
            ids = {t: w.add_topic(t, i.type, [qos_profile_map(qos.LOOP)])
                   for t, i in info.items() if keep is None or keep(t)}
            for m in msgs:
                if m.topic not in ids:
                    continue
                data = b'\x00\x01\x00\x00' + bytes(7) if m.topic.endswith('/odom') else m.data
                w.write(ids[m.topic], data, m.log_time_ns, m.publish_time_ns)
    assert 'usable odometry' in _one_line_error(capsys, 'identify', str(garbage), '--quiet')
    assert 'no odometry' in _one_line_error(capsys, 'identify', str(no_odometry), '--quiet')
    not_mcap = tmp_path / 'x.mcap'
    not_mcap.write_bytes(b'not a bag at all' * 10)
    assert 'not an MCAP file' in _one_line_error(capsys, 'identify', str(not_mcap))
    _one_line_error(capsys, 'identify', str(tmp_path / 'missing'))
    _one_line_error(capsys, 'identify', str(short_bag), '--holdout', '2')
    _one_line_error(capsys, 'identify', str(short_bag), '--summary',
                    str(tmp_path / 'no' / 'x.json'))


def test_whatif_refuses_what_it_cannot_run_in_one_line(short_bag: Path, tmp_path: Path,
                                                       capsys) -> None:
    _one_line_error(capsys, 'whatif', str(short_bag), '--profile', str(tmp_path / 'no.yaml'))
    _one_line_error(capsys, 'whatif', str(short_bag), '--profile', 'paper', '--param',
                    'k_d=[1, 1, 1, 1]')
    assert 'k_d' in _one_line_error(capsys, 'whatif', str(short_bag), '--profile', 'paper',
                                    '--param', 'controller.k_d=[-1, 1, 1, 1]')
    no_reference = tmp_path / 'no_reference'
    with BagReader(short_bag) as reader:
        info, msgs = reader.topics(), list(reader.messages())
    with BagWriter(no_reference) as w:
        ids = {t: w.add_topic(t, i.type, [qos_profile_map(qos.LOOP)]) for t, i in info.items()
               if not t.endswith('/reference')}
        for m in msgs:
            if m.topic in ids:
                w.write(ids[m.topic], m.data, m.log_time_ns, m.publish_time_ns)
    assert 'reference' in _one_line_error(capsys, 'whatif', str(no_reference), '--profile',
                                          'paper')


def test_a_drivers_remapped_topics_are_found_by_the_recorded_roles(
        short_bag: Path, tmp_path: Path, capsys) -> None:
    """Odometry on /mavros/local_position/odom and commands on /bluerov/wrench, named by
    the roles record, beside another odometry topic that is not the vehicle's."""
    renamed = {'/auv/odom': '/mavros/local_position/odom', '/auv/cmd_wrench': '/bluerov/wrench'}
    bag = tmp_path / 'bag'
    with BagReader(short_bag) as reader:
        info, metadata, msgs = reader.topics(), reader.metadata(), list(reader.messages())
    with BagWriter(bag) as w:
        ids = {t: w.add_topic(renamed.get(t, t), i.type, [qos_profile_map(qos.LOOP)])
               for t, i in info.items()}
        decoy = w.add_topic('/sonar/odom', topics.TYPES[topics.ODOM],
                            [qos_profile_map(qos.LOOP)])
        for name, record in metadata.items():
            w.add_run_metadata(name, record)
        w.add_run_metadata('auv_topic_roles', {'odometry': renamed['/auv/odom'],
                                               'command': renamed['/auv/cmd_wrench']})
        for m in msgs:
            w.write(ids[m.topic], m.data, m.log_time_ns, m.publish_time_ns)
            if m.topic == '/auv/odom':
                w.write(decoy, messages.odometry_bytes(m.log_time_ns, np.zeros(4), np.ones(4),
                                                       'odom_ned', 'base_link_frd'),
                        m.log_time_ns, m.publish_time_ns)
    doc, _ = _identify(bag, tmp_path, capsys)
    assert doc['topics']['odometry'] == renamed['/auv/odom']
    assert doc['topics']['wrench'] == renamed['/auv/cmd_wrench']
