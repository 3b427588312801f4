"""auv-sim as a user runs it: killed, interrupted, on a terminal (at most 40 lines, naming
the bag and the next command), with bad domains and output paths; and every law's short
DDS run analysed as its offline run.

Each test uses its own ROS_DOMAIN_ID (the domain_id fixture's) and
localhost discovery; auv-sim runs with TMPDIR in the test's directory, so its temporary
directory can be watched. Every process started is ended by its pid.
"""
from __future__ import annotations

import json
import os
import pty
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from auv_bringup.dds_run import run_dds
from auv_bringup.offline import run_offline
from auv_bringup.scenario import SimConfig
from auv_common.core.metrics import max_abs_difference, summarize
from auv_common.testing import wait_until

pytestmark = pytest.mark.dds
AUV_SIM = [sys.executable, '-m', 'auv_bringup.cli']
LONG_RUN = ['--transport', 'dds', '--duration', '600', '--quiet']   # stopped long before


def _env(tmp_path: Path, domain: int) -> dict[str, str]:
    env = dict(os.environ, TMPDIR=str(tmp_path), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    env['ROS_DOMAIN_ID'] = str(domain)
    return env


def _children(pid: int) -> list[int]:
    out: list[int] = []
    for task in os.listdir(f'/proc/{pid}/task'):
        try:
            out += [int(c) for c in Path(f'/proc/{pid}/task/{task}/children').read_text().split()]
        except OSError:
            pass
    return out


def _alive(pid: int) -> bool:
    """Running (not gone, not a zombie waiting for its new parent to reap it)."""
    try:
        status = Path(f'/proc/{pid}/status').read_text()
    except OSError:
        return False
    return '\nState:\tZ' not in status


def _start_long_run(tmp_path: Path, domain: int, *extra: str) -> tuple[subprocess.Popen,
                                                                         list[int]]:
    """auv-sim over DDS, once its four nodes (and its reaper) run and the bag has data."""
    proc = subprocess.Popen([*AUV_SIM, *LONG_RUN, '--bag', str(tmp_path / 'bag'), *extra],
                            env=_env(tmp_path, domain), stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    try:
        wait_until(lambda: len(_children(proc.pid)) >= 5, 120, 'the nodes and the reaper')
        wait_until(lambda: any(p.stat().st_size > 100_000
                               for p in (tmp_path / 'bag').glob('*.mcap')),
                   300, 'the run to record')
    except BaseException:
        proc.kill()
        proc.wait()
        raise
    return proc, _children(proc.pid)


def _temp_dirs(tmp_path: Path) -> list[Path]:
    return list(tmp_path.glob('auv-sim-*'))


def _cmdline(pid: int) -> str:
    try:
        return Path(f'/proc/{pid}/cmdline').read_text(errors='replace')
    except OSError:
        return ''


def test_sigkill_of_auv_sim_takes_its_nodes_and_temp_dir(tmp_path: Path, domain_id: int) -> None:
    proc, children = _start_long_run(tmp_path, domain_id)
    nodes = [c for c in children if '--ros-args' in _cmdline(c)]
    assert len(nodes) == 4 and _temp_dirs(tmp_path)
    for pid in nodes:               # the user's ROS_DOMAIN_ID reached every node
        environ = Path(f'/proc/{pid}/environ').read_bytes().split(b'\0')
        assert f'ROS_DOMAIN_ID={domain_id}'.encode() in environ
    proc.kill()
    proc.wait()
    try:
        wait_until(lambda: not any(_alive(c) for c in nodes), 30, 'the nodes to end with auv-sim')
    finally:
        for pid in [c for c in nodes if _alive(c)]:    # never left behind, whatever the outcome
            os.kill(pid, signal.SIGKILL)
    wait_until(lambda: not _temp_dirs(tmp_path), 30, 'the temporary directory to go')


# A parent that starts one node with the ROS wheels' start-up re-exec still to come (its
# guard variable removed), prints the node's pid and waits to be killed.
_PARENT = """
import sys, time
from pathlib import Path
from auv_bringup.processes import parameters_yaml, ros_environment, start_node
tmp = Path(sys.argv[1])
(tmp / 'params.yaml').write_text(parameters_yaml({'controller': {}}))
env = ros_environment(int(sys.argv[2]))
env.pop('_ROS_WHEELS_BOOTSTRAP_COMPLETE', None)
node = start_node('controller', tmp / 'params.yaml', env, tmp / 'logs')
print(node.pid, flush=True)
time.sleep(600)
"""


def test_the_parent_death_signal_survives_the_interpreters_re_exec(tmp_path: Path,
                                                                   domain_id: int) -> None:
    parent = subprocess.Popen([sys.executable, '-c', _PARENT, str(tmp_path), str(domain_id)],
                              stdout=subprocess.PIPE, text=True, env=_env(tmp_path, domain_id))
    try:
        node = int(parent.stdout.readline())
        wait_until(lambda: 'controller_node' in _cmdline(node) and
                   len(os.listdir(f'/proc/{node}/task')) > 3, 120, 'the node to start')
    finally:
        parent.kill()
        parent.wait()
    try:
        wait_until(lambda: not _alive(node), 10, 'the node to die with its parent')
    finally:
        if _alive(node):
            os.kill(node, signal.SIGKILL)


@pytest.mark.parametrize('signum,code', [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_signal_stops_the_nodes_closes_the_bag_and_says_where(tmp_path: Path, signum: int,
                                                              code: int, domain_id: int) -> None:
    proc, children = _start_long_run(tmp_path, domain_id)
    proc.send_signal(signum)
    try:
        _, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == code, err
    assert 'Traceback' not in err
    assert f'stopped by {signal.Signals(signum).name}' in err
    assert f'bag (closed) in {tmp_path / "bag"}' in err
    assert (tmp_path / 'bag' / 'metadata.yaml').is_file()
    assert not [c for c in children if _alive(c)]
    wait_until(lambda: not _temp_dirs(tmp_path), 30, 'the temporary directory to go')


def _run_on_a_terminal(args: list[str], env: dict[str, str],
                       stdout_too: bool = False) -> tuple[int, str]:
    """Run with stderr (and stdout with ``stdout_too``) on a pseudo-terminal; (exit code,
    what it wrote there)."""
    master, slave = pty.openpty()
    proc = subprocess.Popen(args, env=env, stdout=slave if stdout_too else subprocess.DEVNULL,
                            stderr=slave, cwd=env.get('TMPDIR'))
    os.close(slave)
    chunks = []
    try:
        while True:
            try:
                chunk = os.read(master, 4096)
            except OSError:         # the terminal closed with the process
                break
            if not chunk:
                break
            chunks.append(chunk)
        proc.wait(timeout=300)
    finally:
        os.close(master)
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    return proc.returncode, b''.join(chunks).decode(errors='replace')


def test_progress_on_a_terminal_only(tmp_path: Path, domain_id: int) -> None:
    args = [*AUV_SIM, '--transport', 'dds', '--duration', '30', '--no-bag']
    code, shown = _run_on_a_terminal(args, _env(tmp_path, domain_id))
    assert code == 0, shown
    assert 'auv-sim: sim ' in shown and ' / 30.0 s' in shown, shown
    assert 'steps/s' in shown and 'ETA' in shown, shown
    code, quiet = _run_on_a_terminal([*args, '--quiet'], _env(tmp_path, domain_id))
    assert code == 0 and 'auv-sim: sim' not in quiet
    piped = subprocess.run(args, env=_env(tmp_path, domain_id), capture_output=True, text=True,
                           timeout=300)
    assert piped.returncode == 0 and 'auv-sim: sim' not in piped.stderr


def test_a_lockstep_run_shows_at_most_40_lines_naming_the_bag_and_the_next_command(
        tmp_path: Path, domain_id: int) -> None:
    """As `make demo` shows it on a terminal: the progress line and the short summary."""
    bag, out = tmp_path / 'bag', tmp_path / 'summary.json'
    code, shown = _run_on_a_terminal(
        [*AUV_SIM, '--scenario', 'paper-circle', '--plant', 'paper', '--law', 'paper',
         '--gamma', 'paper', '--transport', 'dds', '--clock', 'lockstep', '--duration', '20',
         '--bag', str(bag), '--summary', str(out)], _env(tmp_path, domain_id),
        stdout_too=True)
    assert code == 0, shown
    lines = shown.replace('\r\n', '\n').split('\n')
    if lines[-1] == '':
        lines.pop()
    assert len(lines) <= 40, shown
    assert any(line.startswith('\rauv-sim: sim ') for line in lines), shown   # progress
    assert f'bag:      {bag}' in lines and f'summary:  {out}' in lines, shown
    assert lines[-1] == f'next:     auv-bag analyze {bag} --plots {bag}-plots', shown
    assert 'Traceback' not in shown and '{' not in shown
    summary = json.loads(out.read_text())
    assert summary['config']['transport'] == 'dds' and summary['samples'] == 2001
    assert (bag / 'metadata.yaml').is_file()


@pytest.mark.parametrize('args,env_domain,reason', [
    (['--domain-id', '500'], None, '--domain-id must be 0-232'),
    (['--domain-id', '-1'], None, '--domain-id must be 0-232'),
    ([], '233', 'ROS_DOMAIN_ID must be 0-232'),
    ([], 'forty', 'ROS_DOMAIN_ID must be an integer'),
    (['--summary', '/nonexistent-auv-dir/x.json'], None,
     '--summary: the directory /nonexistent-auv-dir does not exist'),
    (['--bag', '/nonexistent-auv-dir/bag'], None,
     '--bag: the directory /nonexistent-auv-dir does not exist'),
])
def test_bad_domains_and_output_paths_are_refused(tmp_path: Path, args: list[str],
                                                  env_domain: str | None, reason: str) -> None:
    env = _env(tmp_path, 26)
    if env_domain is not None:
        env['ROS_DOMAIN_ID'] = env_domain
    proc = subprocess.run([*AUV_SIM, '--transport', 'dds', '--duration', '1', *args],
                          env=env, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2 and reason in proc.stderr, proc.stderr
    assert not Path('/nonexistent-auv-dir').exists()


def test_a_domain_in_the_ephemeral_port_range_is_warned(tmp_path: Path, domain_id: int) -> None:
    proc = subprocess.run([*AUV_SIM, '--transport', 'dds', '--duration', '0.5', '--no-bag',
                           '--quiet', '--domain-id', '150'], env=_env(tmp_path, domain_id),
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert 'ephemeral' in proc.stderr


@pytest.mark.parametrize('law', ['slotine-li', 'pd', 'computed-torque'])
def test_every_law_over_dds_is_analysed_as_offline(tmp_path: Path, law: str,
                                                   domain_id: int) -> None:
    cfg = SimConfig(scenario='paper-circle', law=law, duration=3.0)
    result = run_dds(cfg, tmp_path / 'bag', domain_id=domain_id)
    assert result.ok, (result.status, result.exit_codes, result.logs)
    dds, offline = summarize(result.log), summarize(run_offline(cfg))
    offline.pop('run')
    assert dds['tau_frame'] == offline['tau_frame']
    assert max_abs_difference(dds, offline) <= 1e-9
    analysed = subprocess.run([sys.executable, '-m', 'auv_bag.cli', 'analyze',
                               str(tmp_path / 'bag'), '--json', '--quiet'],
                              capture_output=True, text=True, timeout=120)
    assert analysed.returncode == 0, analysed.stderr
    summary = json.loads(analysed.stdout)
    for key in ('run', 'config', 'bag', 'segments'):      # what only a bag has
        summary.pop(key)
    assert max_abs_difference(summary, offline) <= 1e-9
