"""CPU placement of the node processes (auv-sim --cpu-affinity): the spec is parsed and
refused with a reason, and a started node (every thread of it) runs where it was put."""
import os

import pytest
from process_waits import started_threads

from auv_bringup.processes import cpu_affinity, ros_environment, start_node

pytestmark = pytest.mark.skipif(not hasattr(os, 'sched_getaffinity'),
                                reason='CPU affinity is Linux only')


def test_pair_puts_plant_and_controller_together_and_the_rest_elsewhere():
    got = cpu_affinity('pair', frozenset({0, 1, 2, 3}))
    assert got['plant'] == got['controller'] == {0}
    assert got['trajectory'] == got['recorder'] == got['allocator'] == {1, 2, 3}
    assert cpu_affinity('pair', frozenset({3, 5})) == {
        'plant': {3}, 'controller': {3}, 'trajectory': {5}, 'recorder': {5},
        'allocator': {5}}
    assert cpu_affinity('pair', frozenset({0})) == {}      # one CPU: nothing to separate
    assert cpu_affinity('off', frozenset({0, 1})) == {}


def test_auto_pins_the_pair_in_lockstep_only():
    cpus = frozenset({0, 1})
    assert cpu_affinity('auto', cpus, clock='lockstep') == cpu_affinity('pair', cpus)
    assert cpu_affinity('auto', cpus, clock='realtime') == {}


def test_explicit_spec_and_its_refusals():
    cpus = frozenset({0, 1})
    assert cpu_affinity('plant=0,controller=0+1', cpus) == {'plant': {0}, 'controller': {0, 1}}
    for spec, reason in (('plant=7', 'not available'), ('pilot=0', 'node one of'),
                         ('plant', 'or node=cpu'), ('plant=x', 'integers'),
                         ('plant=0,,', 'or node=cpu')):
        with pytest.raises(ValueError, match=reason):
            cpu_affinity(spec, cpus)


def test_cli_refuses_a_bad_spec_before_starting_anything(capsys):
    from auv_bringup.cli import main
    with pytest.raises(SystemExit) as exc:
        main(['--transport', 'dds', '--duration', '1', '--no-bag',
              '--cpu-affinity', 'plant=999'])
    assert exc.value.code == 2
    assert 'not available' in capsys.readouterr().err


@pytest.mark.dds
def test_a_started_node_and_all_its_threads_run_on_the_given_cpu(tmp_path, domain_id):
    cpu = min(os.sched_getaffinity(0))
    params = tmp_path / 'params.yaml'
    params.write_text('{}')
    proc = start_node('controller', params, ros_environment(domain_id), tmp_path,
                      cpus=frozenset({cpu}))
    try:
        for tid in started_threads(proc):
            assert os.sched_getaffinity(tid) == {cpu}
    finally:
        proc.stop()
