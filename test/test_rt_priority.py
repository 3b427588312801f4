"""Scheduling of the loop pair (auv-sim --rt-priority): the spec is parsed and
refused with a reason, the permission probe leaves this process as it was, a started node
(every thread of it, those started later too) runs under SCHED_FIFO, or SCHED_BATCH
(auto in lockstep), and a priority that is not permitted is an error when asked for and
a note under auto."""
import os

import pytest
from process_waits import started_threads

from auv_bringup import cli
from auv_bringup.processes import (
    RT_PRIORITY_DEFAULT,
    loop_batch,
    realtime_refusal,
    ros_environment,
    rt_priority,
    start_node,
)

pytestmark = pytest.mark.skipif(not hasattr(os, 'SCHED_FIFO'),
                                reason='SCHED_FIFO is Linux only')


def test_modes_and_refusals():
    assert rt_priority('off', 'realtime') is None
    assert rt_priority('auto', 'lockstep') is None          # FIFO there would be throttled
    assert rt_priority('auto', 'realtime') == RT_PRIORITY_DEFAULT
    assert rt_priority('55', 'lockstep') == 55               # asked for: given in any clock
    for spec, reason in (('0', '1-99'), ('100', '1-99'), ('high', 'auto, off or a priority')):
        with pytest.raises(ValueError, match=reason):
            rt_priority(spec, 'realtime')


def test_lockstep_auto_is_batch_scheduling_and_nothing_else_is():
    assert loop_batch('auto', 'lockstep')
    assert not loop_batch('auto', 'realtime')       # a wake-up must preempt there
    assert not loop_batch('off', 'lockstep')
    assert not loop_batch('40', 'lockstep')         # FIFO asked for: that, not batch


def test_the_probe_answers_without_changing_this_process():
    before = os.sched_getscheduler(0)
    answer = realtime_refusal(RT_PRIORITY_DEFAULT)
    assert answer is None or 'not permitted' in answer
    assert os.sched_getscheduler(0) == before


@pytest.mark.dds
def test_a_started_node_and_all_its_threads_run_under_sched_fifo(tmp_path, domain_id):
    refusal = realtime_refusal(RT_PRIORITY_DEFAULT)
    if refusal:
        pytest.skip(refusal)
    params = tmp_path / 'params.yaml'
    params.write_text('{}')
    proc = start_node('controller', params, ros_environment(domain_id), tmp_path,
                      rt_priority=RT_PRIORITY_DEFAULT)
    try:
        for tid in started_threads(proc):
            assert os.sched_getscheduler(tid) == os.SCHED_FIFO
            assert os.sched_getparam(tid).sched_priority == RT_PRIORITY_DEFAULT
    finally:
        proc.stop()


@pytest.mark.dds
def test_a_node_started_for_batch_runs_every_thread_under_sched_batch(tmp_path, domain_id):
    params = tmp_path / 'params.yaml'
    params.write_text('{}')
    proc = start_node('controller', params, ros_environment(domain_id), tmp_path, batch=True)
    try:
        for tid in started_threads(proc):
            assert os.sched_getscheduler(tid) == os.SCHED_BATCH
    finally:
        proc.stop()


def test_cli_errors_when_asked_and_notes_under_auto(monkeypatch, capsys):
    from auv_bringup import processes
    monkeypatch.setattr(processes, 'realtime_refusal', lambda p: f'priority {p} is not permitted')
    parser = cli.build_parser()
    with pytest.raises(SystemExit) as exc:
        cli.loop_rt_priority(parser, '30', 'realtime')
    assert exc.value.code == 2
    assert 'priority 30 is not permitted' in capsys.readouterr().err
    assert cli.loop_rt_priority(parser, 'auto', 'realtime') is None
    assert 'without real-time priority: priority 40 is not permitted' in capsys.readouterr().err
    assert cli.loop_rt_priority(parser, 'auto', 'lockstep') is None      # nothing to ask
    assert capsys.readouterr().err == ''
