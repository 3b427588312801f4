"""auv-bag analyze and rerun-controller on bags written from offline runs: every law,
a vehicle-style bag (a foreign odometry publisher, wall-clock stamps, no /clock, only
the controller's parameters), malformed and foreign messages, a lost estimate, a bag
cut by a kill and repaired. No DDS: the bags are written with BagWriter."""
from __future__ import annotations

import json
import re
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import Odometry
from rclpy.serialization import serialize_message
from std_msgs.msg import String

from auv_adaptive_control.controller_core import ControllerCore
from auv_adaptive_control.laws import law_names
from auv_bag import BagReader, BagWriter, qos_profile_map
from auv_bag.cli import main as bag_main
from auv_bag.roles import ROLES, ROLES_RECORD
from auv_bringup.offline import run_offline
from auv_bringup.offline_bag import WINDOW_POINTS, write_offline_bag
from auv_bringup.scenario import SimConfig
from auv_common.core.frames import ARRAY_MATH, WORLD_FRAME, rotate_to_body
from auv_common.core.metrics import RunLog, max_abs_difference, summarize
from auv_common.core.reference import ReferenceSample
from auv_common.ros import messages, qos, topics

DURATION = 3.0
WALL_T0_NS = 1_765_000_000_123_456_789          # a vehicle's stamps: wall-clock time


def _config(law: str) -> SimConfig:
    return SimConfig(scenario='paper-circle', law=law, duration=DURATION)


def _analyze(bag: Path, capsys: pytest.CaptureFixture[str], *extra: str) -> dict[str, Any]:
    assert bag_main(['analyze', str(bag), '--json', '--quiet', *extra]) == 0
    return json.loads(capsys.readouterr().out)


def _comparable(summary: dict[str, Any]) -> dict[str, Any]:
    return {k: v for k, v in summary.items() if k not in ('run', 'config', 'bag', 'segments')}


@pytest.fixture(scope='module')
def offline_runs() -> dict[str, tuple[SimConfig, Any]]:
    return {law: (_config(law), run_offline(_config(law))) for law in law_names()}


@pytest.mark.parametrize('law', law_names())
def test_analysis_of_every_law_equals_its_offline_summary(
        law: str, offline_runs: dict, tmp_path: Path,
        capsys: pytest.CaptureFixture[str]) -> None:
    config, log = offline_runs[law]
    write_offline_bag(config, log, tmp_path / 'bag')
    analysed = _analyze(tmp_path / 'bag', capsys)
    offline = summarize(log)
    expected_frame = ControllerCore(config.cores()[2]).law_frame
    assert analysed['tau_frame'] == offline['tau_frame'] == expected_frame
    assert law not in ('paper', 'slotine-li') or expected_frame == (
        'world' if law == 'paper' else 'body')
    assert analysed['samples'] == round(DURATION / config.dt) + 1
    assert max_abs_difference(_comparable(analysed), _comparable(offline)) <= 1e-9
    assert analysed['bag']['unknown'] == [] and not any(analysed['bag']['unmatched'].values())


def _vehicle_bag(bag: Path, config: SimConfig, log: Any, *, extras: bool,
                 names: dict[str, str] | None = None,
                 states: list[tuple[float, str]] | None = None) -> None:
    """The run as a vehicle would record it: odometry from another driver (REP-103
    odom/base_link frames, covariances filled, serialised by rclpy), wall-clock stamps,
    no /clock, the controller's parameters as the only metadata. ``extras``: one
    malformed odometry message, a topic named like a run topic but of another type, and
    a foreign topic. ``names``: leaf -> the topic it was remapped to, and the roles
    record the recorder writes for them; ``states``: (time s, state) of controller
    statuses on /diagnostics."""
    profile = [qos_profile_map(qos.LOOP)]
    names = names or {}
    nu = np.stack(rotate_to_body(log.eta[:, 3], log.eta_dot.T, ARRAY_MATH), axis=1)
    samples = [ReferenceSample(*v) for v in zip(log.eta_d, log.eta_d_dot, log.eta_d_ddot)]
    label = ','.join(log.names)
    with BagWriter(bag) as w:
        ids = {leaf: w.add_topic(names.get(leaf, topics.resolve(leaf)), topics.TYPES[leaf],
                                 profile)
               for leaf in (topics.ODOM, topics.CMD_WRENCH, topics.ALPHA_HAT, topics.REFERENCE)}
        if names:
            w.add_run_metadata(ROLES_RECORD, {
                'controller': '/auv/controller',
                **{role: names.get(spec.default, topics.resolve(spec.default))
                   for role, spec in ROLES.items()}})
        if states:
            status_id = w.add_topic('/diagnostics', 'diagnostic_msgs/msg/DiagnosticArray',
                                    profile)
            for t_s, state in states:
                t = WALL_T0_NS + round(t_s * 1e9)
                w.write(status_id, _status(t, state), t, t)
        if extras:
            other = w.add_topic('/sonar/cmd_wrench', 'std_msgs/msg/String', profile)
            chatter = w.add_topic('/chatter', 'std_msgs/msg/String', profile)
        w.add_run_metadata('auv_node_parameters', {
            'controller': json.dumps(config.node_parameters()['controller'])})
        rng = np.random.default_rng(3)
        for k, t_sim in enumerate(log.t_ns.tolist()):
            t = WALL_T0_NS + t_sim
            if k % (WINDOW_POINTS // 2) == 0:
                w.write(ids[topics.REFERENCE], messages.reference_bytes(
                    t, 10_000_000, samples[k:k + WINDOW_POINTS], WORLD_FRAME), t, t)
            odom = Odometry()
            odom.header.frame_id, odom.child_frame_id = 'odom', 'base_link'
            messages.fill_odometry(odom, t, log.eta[k], nu[k])
            odom.pose.covariance = rng.uniform(0, 1e-3, 36).tolist()
            odom.twist.covariance = rng.uniform(0, 1e-3, 36).tolist()
            w.write(ids[topics.ODOM], serialize_message(odom), t + 500_000, t + 400_000)
            if extras and k == 40:
                w.write(ids[topics.ODOM], b'\x00\x01\x00\x00not an odometry', t + 600_000,
                        t + 600_000)
                w.write(other, serialize_message(String(data='ping')), t, t)
                w.write(chatter, serialize_message(String(data='hello')), t, t)
            cmd = WrenchStamped()
            cmd.header.frame_id = 'base_link'
            messages.fill_wrench(cmd, t, log.tau_body[k])
            w.write(ids[topics.CMD_WRENCH], serialize_message(cmd), t + 900_000, t + 800_000)
            w.write(ids[topics.ALPHA_HAT], messages.alpha_hat_bytes(label, log.theta_hat[k]),
                    t + 950_000, t + 850_000)


def _status(t_ns: int, state: str) -> bytes:
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
    msg = DiagnosticArray(status=[DiagnosticStatus(
        name='/auv/controller: adaptive control', level=DiagnosticStatus.OK,
        values=[KeyValue(key='state', value=state),
                KeyValue(key='reason', value=f'{state.lower()} for the test')])])
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(t_ns, 1_000_000_000)
    return serialize_message(msg)


def test_a_vehicle_bag_with_remapped_topics_is_measured_over_active_time_only(
        offline_runs: dict, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """A driver's own topic names, found through the roles the bag names; an e-stop from
    1 s and the controller inactive until 2 s: those samples are not in the numbers, and
    the segments are listed in the JSON and the table."""
    config, log = offline_runs['paper']
    names = {topics.ODOM: '/mavros/local_position/odom', topics.CMD_WRENCH: '/bluerov/wrench'}
    states = [(t / 4, 'ACTIVE') for t in range(4)] + [(t / 4, 'ESTOP') for t in range(4, 8)] \
        + [(2.0, 'INACTIVE')] + [(t / 4, 'ACTIVE') for t in range(9, 13)]
    _vehicle_bag(tmp_path / 'bag', config, log, extras=False, names=names, states=states)
    analysed = _analyze(tmp_path / 'bag', capsys)
    report = analysed['bag']
    assert report['roles_recorded'] and report['topics'][topics.ODOM] == names[topics.ODOM]
    assert report['topics'][topics.CMD_WRENCH] == names[topics.CMD_WRENCH]
    t = log.t_ns / 1e9
    keep = (t < 1.0 + 1e-9) | (t > 2.0 - 1e-9)     # strictly inside the e-stop and inactive
    assert report['skipped']['not_active'] == int(np.count_nonzero(~keep)) == 99
    subset = RunLog(**{f: (getattr(log, f)[keep] if isinstance(getattr(log, f), np.ndarray)
                           else getattr(log, f)) for f in RunLog.__dataclass_fields__})
    assert max_abs_difference({k: v for k, v in _comparable(analysed).items()
                               if k != 'alpha_true'},
                              {k: v for k, v in _comparable(summarize(subset)).items()
                               if k not in ('alpha_true', 'run')}) <= 1e-9
    assert [(s['state'], s['start_s'], s['end_s']) for s in analysed['segments']] == [
        ('ACTIVE', 0.0, 1.0), ('ESTOP', 1.0, 2.0), ('INACTIVE', 2.0, 2.25),
        ('ACTIVE', 2.25, 3.0)]
    assert analysed['segments'][1]['reason'] == 'estop for the test'
    assert bag_main(['analyze', str(tmp_path / 'bag'), '--quiet']) == 0
    table = capsys.readouterr().out
    assert 'of ACTIVE time' in table and 'left out 99 samples outside ACTIVE time' in table
    assert re.search(r'\n  ESTOP +1\.000 +2\.000  estop for the test\n', table), table


@pytest.mark.parametrize('law', ['paper', 'slotine-li'])
def test_vehicle_bag_is_analysed_with_what_is_unknown_said(
        law: str, offline_runs: dict, tmp_path: Path,
        capsys: pytest.CaptureFixture[str]) -> None:
    config, log = offline_runs[law]
    _vehicle_bag(tmp_path / 'bag', config, log, extras=True)
    analysed = _analyze(tmp_path / 'bag', capsys)
    report = analysed['bag']
    assert report['skipped']['malformed'] == {'/auv/odom': 1}
    assert report['skipped']['foreign_type'] == {'/sonar/cmd_wrench': 'std_msgs/msg/String'}
    assert report['skipped']['other_topics'] == {'/chatter': 1}
    assert report['time_origin_ns'] == WALL_T0_NS
    assert any('true parameters' in u for u in report['unknown'])
    assert set(analysed['alpha_true'].values()) == {None}
    offline = summarize(log)
    assert analysed['tau_frame'] == offline['tau_frame']
    assert analysed['samples'] == offline['samples']
    assert max_abs_difference({k: v for k, v in _comparable(analysed).items()
                               if k != 'alpha_true'},
                              {k: v for k, v in _comparable(offline).items()
                               if k != 'alpha_true'}) <= 1e-9
    # the table says it too
    assert bag_main(['analyze', str(tmp_path / 'bag'), '--quiet']) == 0
    printed = capsys.readouterr().out
    assert 'skipped malformed messages: 1 on /auv/odom' in printed
    assert 'unknown: the true parameters' in printed


def test_rerun_controller_reproduces_a_vehicle_bag(offline_runs: dict, tmp_path: Path,
                                                   capsys: pytest.CaptureFixture[str]) -> None:
    config, log = offline_runs['slotine-li']
    _vehicle_bag(tmp_path / 'bag', config, log, extras=True)
    out = tmp_path / 'rerun.json'
    assert bag_main(['rerun-controller', str(tmp_path / 'bag'), '--summary', str(out),
                     '--quiet']) == 0
    result = json.loads(out.read_text())
    assert result['law'] == 'slotine-li'
    assert result['samples_compared'] == len(log.t_ns)
    assert result['skipped']['malformed_odometry'] == 1
    assert max(result['difference']['max_abs'].values()) <= 1e-6
    capsys.readouterr()


def test_a_lost_estimate_leaves_out_its_sample_only(offline_runs: dict, tmp_path: Path,
                                                    capsys: pytest.CaptureFixture[str]) -> None:
    config, log = offline_runs['paper']
    write_offline_bag(config, log, tmp_path / 'full')
    with BagReader(tmp_path / 'full') as reader:
        info, metadata = reader.topics(), reader.metadata()
        msgs = list(reader.messages())
    lost = {100, len(log.t_ns) - 1}             # the estimates of samples 100 and the last
    with BagWriter(tmp_path / 'bag') as w:
        ids = {t: w.add_topic(t, i.type, [qos_profile_map(qos.LOOP)]) for t, i in info.items()}
        for name, record in metadata.items():
            w.add_run_metadata(name, record)
        n_est = 0
        for m in msgs:
            if m.topic.endswith(topics.ALPHA_HAT):
                n_est += 1
                if n_est - 1 in lost:
                    continue
            w.write(ids[m.topic], m.data, m.log_time_ns, m.publish_time_ns)
    analysed = _analyze(tmp_path / 'bag', capsys)
    assert analysed['bag']['unmatched']['commands_without_estimate'] == 2
    assert analysed['samples'] == len(log.t_ns) - 2
    full = _analyze(tmp_path / 'full', capsys)
    # the estimates of the others are still theirs (paired by publish time, not by order)
    assert analysed['alpha_hat_final'] != full['alpha_hat_final']
    keep = np.ones(len(log.t_ns), bool)
    keep[list(lost)] = False
    expected = {n: float(v) for n, v in zip(log.names, log.theta_hat[keep][-1])}
    assert analysed['alpha_hat_final'] == expected


def test_a_bag_cut_by_a_kill_is_analysed_after_repair(offline_runs: dict, tmp_path: Path,
                                                      capsys: pytest.CaptureFixture[str]) -> None:
    config, log = offline_runs['slotine-li']
    bag = write_offline_bag(config, log, tmp_path / 'bag')
    mcap = next(bag.glob('*.mcap'))
    data = mcap.read_bytes()
    mcap.write_bytes(data[:int(len(data) * 0.7)])      # no summary, no footer: as killed
    (bag / 'metadata.yaml').unlink()
    assert bag_main(['analyze', str(bag), '--quiet']) == 2
    assert 'auv-bag repair' in capsys.readouterr().err
    assert bag_main(['repair', str(bag)]) == 0
    capsys.readouterr()
    analysed = _analyze(bag, capsys)
    assert 0 < analysed['samples'] < len(log.t_ns)
    assert analysed['tau_frame'] == 'body'          # the parameters survived the repair
    unmatched = analysed['bag']['unmatched']
    assert unmatched['estimates_without_command'] == 0
    assert unmatched['commands_without_estimate'] <= 1     # the cut may fall between them


def test_outputs_in_a_missing_directory_are_refused(offline_runs: dict, tmp_path: Path,
                                                    capsys: pytest.CaptureFixture[str]) -> None:
    config, log = offline_runs['paper']
    bag = write_offline_bag(config, log, tmp_path / 'bag')
    for args in (['analyze', str(bag), '--summary', str(tmp_path / 'no' / 'x.json')],
                 ['analyze', str(bag), '--plots', str(tmp_path / 'no' / 'figs')],
                 ['rerun-controller', str(bag), '--plot', str(tmp_path / 'no' / 'x.png')]):
        assert bag_main(args) == 2
        err = capsys.readouterr().err
        assert 'does not exist' in err and 'Traceback' not in err
    assert not (tmp_path / 'no').exists()


def test_play_leaves_out_a_type_it_does_not_know_and_says_so(offline_runs: dict,
                                                            tmp_path: Path) -> None:
    from auv_bag.play import PlayOptions, select
    with BagWriter(tmp_path / 'bag') as w:
        odom = w.add_topic('/auv/odom', topics.TYPES[topics.ODOM], [qos_profile_map(qos.LOOP)])
        vendor = w.add_topic('/dvl/raw', 'vendor_msgs/msg/DvlRaw', [qos_profile_map(qos.LOOP)],
                             topic_type_hash='', definition='float64 range\n')
        w.write(odom, messages.odometry_bytes(0, np.zeros(4), np.zeros(4), 'odom', 'base_link'),
                1, 1)
        w.write(vendor, b'\x00\x01\x00\x00' + bytes(8), 2, 2)
    said: list[str] = []
    with BagReader(tmp_path / 'bag') as reader:
        assert select(reader, PlayOptions(), said.append) == {'/auv/odom':
                                                              topics.TYPES[topics.ODOM]}
        assert len(said) == 1 and '/dvl/raw' in said[0] and 'vendor_msgs' in said[0]
        with pytest.raises(Exception, match='vendor_msgs'):
            select(reader, PlayOptions(topics=('/dvl/raw',)))


def test_analyze_reads_past_a_damaged_chunk_and_says_what_it_skipped(
        offline_runs: dict, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    config, log = offline_runs['paper']
    bag = write_offline_bag(config, log, tmp_path / 'bag')
    mcap = next(bag.glob('*.mcap'))
    from mcap.reader import make_reader
    with mcap.open('rb') as f:
        index = sorted(make_reader(f).get_summary().chunk_indexes,
                       key=lambda c: c.chunk_start_offset)
    hit = index[len(index) // 2]
    data = bytearray(mcap.read_bytes())
    middle = hit.chunk_start_offset + hit.chunk_length // 2
    data[middle:middle + 64] = bytes(64)                # inside the compressed records
    mcap.write_bytes(bytes(data))
    out_json = tmp_path / 'summary.json'
    assert bag_main(['analyze', str(bag), '--quiet', '--summary', str(out_json)]) == 0
    out, err = capsys.readouterr()
    assert 'skipped 1 damaged chunks' in out and 'Traceback' not in out + err
    summary = json.loads(out_json.read_text())
    skipped = summary['bag']['skipped']['damaged_chunks']
    assert len(skipped) == 1 and skipped[0]['offset'] == hit.chunk_start_offset
    lost = skipped[0]['lost']['/auv/odom']
    assert lost > 0 and summary['samples'] <= len(log.t_ns) - lost
    assert bag_main(['repair', str(bag)]) == 0
    assert 'lost in 1 damaged chunks' in capsys.readouterr().out
    assert bag_main(['analyze', str(bag), '--quiet', '--json']) == 0
    repaired = json.loads(capsys.readouterr().out)
    assert repaired['samples'] == summary['samples']
    assert repaired['bag']['skipped']['damaged_chunks'] == []
