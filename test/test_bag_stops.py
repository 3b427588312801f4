"""Stopping the recorder in the middle of a realtime run over DDS: the bag must survive.

The plant, controller and trajectory run as real processes in realtime (60 s run); the
recorder is stopped after about 3 s of stepping. SIGINT and SIGTERM must leave a complete
bag (metadata.yaml agrees with the MCAP summary, two independent readers decode every
message); SIGKILL leaves a cut-off file that ``auv-bag repair`` makes readable with every
complete chunk. Each test on its own ROS domain (the domain_id fixture), localhost
discovery; every process is ended by pid.
"""
from __future__ import annotations

import json
import os
import signal
import time
from pathlib import Path
from typing import Callable, Iterator

import pytest
import yaml
from bag_readers import counts_mcap, counts_rosbags
from mcap.records import Message
from mcap.stream_reader import StreamReader
from process_waits import wait_until

from auv_bag import BagError, BagReader
from auv_bag.cli import main as bag_cli
from auv_bringup.dds_run import run_metadata
from auv_bringup.processes import NodeProcess, parameters_yaml, ros_environment, start_node
from auv_bringup.scenario import SimConfig

pytestmark = pytest.mark.dds

REPO = Path(__file__).resolve().parents[1]
SOURCES = [REPO / 'auv_common', REPO / 'auv_adaptive_control', REPO / 'auv_sim_plant',
           REPO / 'auv_trajectory']
RUN_S = 3.0                 # wall seconds of stepping before the recorder is stopped
PROJECT_TOPICS = {'/clock', '/auv/odom', '/auv/reference', '/auv/reference/pose',
                  '/auv/cmd_wrench', '/auv/alpha_hat'}
# recorded by default beside the loop: the controller's status, parameter changes, the
# e-stop (listed, with no message: nobody pressed it), and every topic of the namespace
OTHER_TOPICS = {'/diagnostics', '/parameter_events', '/auv/estop'}


@pytest.fixture
def realtime_run(tmp_path: Path, domain_id: int, monkeypatch: pytest.MonkeyPatch
                 ) -> Iterator[Callable[[], tuple[dict[str, NodeProcess], Path]]]:
    """Starts recorder + controller + trajectory + realtime plant on the test's domain,
    lets the plant step for RUN_S; ends every process in the end, whatever happened."""
    monkeypatch.setenv('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    procs: dict[str, NodeProcess] = {}

    def start() -> tuple[dict[str, NodeProcess], Path]:
        cfg = SimConfig(scenario='paper-circle', start='reference', duration=60.0,
                        clock='realtime')
        params = cfg.node_parameters()
        params['plant']['min_odom_subscribers'] = 2            # controller + recorder
        bag = tmp_path / 'bag'
        params_file = tmp_path / 'params.yaml'
        params_file.write_text(parameters_yaml({**params, 'recorder': {
            'bag_dir': str(bag), 'run_metadata': json.dumps(run_metadata(cfg, params))}}))
        env = ros_environment(domain_id, 'LOCALHOST')
        env['PYTHONPATH'] = os.pathsep.join(
            [*map(str, SOURCES), *filter(None, [os.environ.get('PYTHONPATH')])])
        sim_time = ('-p', 'use_sim_time:=true')
        logs = tmp_path / 'logs'
        for name, extra in (('recorder', sim_time), ('controller', sim_time),
                            ('trajectory', sim_time), ('plant', ())):
            procs[name] = start_node(name, params_file, env, logs, 'auv', extra)
        wait_until(lambda: 'starting:' in procs['plant'].log_path.read_text(), 60,
                  'the plant to start stepping', procs)
        # the run the stop comes in the middle of: what the bag must hold is RUN_S of it
        time.sleep(RUN_S)
        alive = {n: p.poll() for n, p in procs.items()}
        assert all(c is None for c in alive.values()), alive
        return procs, bag

    try:
        yield start
    finally:
        for name in ('plant', 'trajectory', 'controller', 'recorder'):
            if name in procs:
                procs[name].stop(grace=10.0)


# --- checks -------------------------------------------------------------------------------
def check_readable(bag: Path) -> dict[str, int]:
    """metadata.yaml = MCAP summary = what both readers decode; returns counts per topic."""
    with BagReader(bag) as r:
        own = {t: i.count for t, i in r.topics().items()}
        total = r.message_count
        mcap_path = r.mcap_path
        assert sum(1 for _ in r.messages()) == total
    info = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert info['message_count'] == total
    assert {e['topic_metadata']['name']: e['message_count']
            for e in info['topics_with_message_count']} == own
    assert info['files'][0]['message_count'] == total
    assert {t: n for t, n in own.items() if n} == counts_mcap(mcap_path)
    assert {t: n for t, n in own.items() if n} == counts_rosbags(bag)
    assert PROJECT_TOPICS <= set(own)
    # beside them only the defaults outside the namespace and what the namespace holds
    assert all(t in PROJECT_TOPICS | OTHER_TOPICS or t.startswith('/auv/') for t in own), \
        sorted(own)
    return own


def messages_in_complete_chunks(path: Path) -> int:
    """Messages a reader that scans from the start finds before the cut (independent of
    repair: mcap's own stream reader, with CRC checks)."""
    n = 0
    with path.open('rb') as f:
        try:
            for record in StreamReader(f, validate_crcs=True).records:
                if isinstance(record, Message):
                    n += 1
        except Exception:        # the cut-off record at the end: stop there
            pass
    return n


# --- tests --------------------------------------------------------------------------------
@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM], ids=['SIGINT', 'SIGTERM'])
def test_stop_signal_mid_run_leaves_a_complete_bag(realtime_run: Callable, sig: int) -> None:
    procs, bag = realtime_run()
    rec = procs['recorder']
    os.kill(rec.pid, sig)
    code = rec.popen.wait(timeout=30)
    assert code == 0, rec.log_tail()
    assert f'stopping on {signal.Signals(sig).name}' in rec.log_path.read_text()
    counts = check_readable(bag)
    # about RUN_S s at 100 Hz (a realtime loop on a busy machine may lag: be generous)
    assert counts['/auv/odom'] >= 0.3 * RUN_S * 100, counts
    assert all(counts[t] >= 1 for t in PROJECT_TOPICS), counts
    assert bag_cli(['info', str(bag)]) == 0
    assert procs['plant'].poll() is None        # the loop went on without the recorder
    # a realtime log: the controller rerun with the recorded parameters reproduces it
    out = bag.parent / 'rerun.json'
    assert bag_cli(['rerun-controller', str(bag), '--summary', str(out), '--quiet']) == 0
    doc = json.loads(out.read_text())
    assert doc['samples_compared'] >= 0.3 * RUN_S * 100, doc
    assert max(doc['difference']['max_abs'].values()) <= 1e-9, doc['difference']


def test_sigkill_mid_run_then_repair_recovers_every_complete_chunk(
        realtime_run: Callable, capsys: pytest.CaptureFixture[str]) -> None:
    procs, bag = realtime_run()
    rec = procs['recorder']
    os.kill(rec.pid, signal.SIGKILL)
    assert rec.popen.wait(timeout=30) == -signal.SIGKILL
    assert not (bag / 'metadata.yaml').exists()
    with pytest.raises(BagError, match='repair'):
        BagReader(bag)
    for tool in ('info', 'analyze', 'rerun-controller', 'play'):
        assert bag_cli([tool, str(bag)]) == 2, tool
    capsys.readouterr()

    assert bag_cli(['repair', str(bag)]) == 0
    assert 'recovered' in capsys.readouterr().out
    corrupt = bag / 'bag_0.mcap.corrupt'
    assert corrupt.exists()
    counts = check_readable(bag)
    assert all(counts[t] >= 1 for t in PROJECT_TOPICS), counts
    assert sum(counts.values()) == messages_in_complete_chunks(corrupt) > 0
    with BagReader(bag) as r:
        meta = r.metadata()
    assert {'auv_run', 'auv_node_parameters'} <= set(meta)
    assert meta['auv_run']['clock_mode'] == 'sim'
    assert {'controller', 'plant', 'trajectory'} <= set(meta['auv_node_parameters'])
    assert bag_cli(['repair', str(bag)]) == 0      # a second repair changes nothing
    assert 'nothing to repair' in capsys.readouterr().out
