"""auv-sweep on real Dask processes on loopback: a `dask scheduler` and `dask worker`
processes (their own free ports, each ended by its pid), a worker killed mid-sweep, the
sweep itself stopped by SIGINT and killed by SIGKILL. Every run is there once, equal to
auv-sim run alone with its argv (to 1e-9); a resume runs nothing new; runs.jsonl holds
whole lines only. Offline runs: no DDS."""
from __future__ import annotations

import json
import signal
import subprocess
import sys
from pathlib import Path
from typing import Iterator

import distributed
import pytest
from test_docs import link_targets, table_problems

from auv_bringup.cli import main as auv_sim
from auv_common.core.metrics import max_abs_difference
from auv_common.testing import wait_until

pytestmark = pytest.mark.slow     # a cluster of processes and tens of runs: minutes in all

BIN = Path(sys.executable).parent
START_S = 120.0          # how long a process may take to start on a loaded machine
SWEEP_S = 900.0          # a hang guard, not a speed limit

# 16 runs the batch engine takes (2 a task: 8 tasks) and 16 that auv-sim refuses
SPEC = """\
base: {duration: 60, plant: body, noise: [0.01, 0.01]}
grid: {gamma: [paper, no-such-preset]}
samples:
  n: 16
  seed: 5
  vary:
    alpha0: {uniform: [0.3, 1.4]}
    current: {normal: [[0.05, 0, 0], [0.02, 0.02, 0]]}
"""


def stop(proc: subprocess.Popen, sig: int = signal.SIGTERM) -> None:
    """End ``proc`` by its pid: ``sig``, then SIGKILL if it lingers."""
    if proc.poll() is None:
        proc.send_signal(sig)
        try:
            proc.wait(30)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(30)


def lines(path: Path) -> list[bytes]:
    return path.read_bytes().splitlines(keepends=True) if path.exists() else []


@pytest.fixture
def cluster(tmp_path: Path) -> Iterator[dict]:
    """A scheduler on a free loopback port and two single-thread workers, without
    nannies (a killed worker stays dead): {'address', 'workers': [Popen, Popen]}."""
    file = tmp_path / 'scheduler.json'
    logs = tmp_path / 'cluster-logs'
    logs.mkdir()
    procs: list[subprocess.Popen] = []

    def start(name: str, *args: str) -> subprocess.Popen:
        with open(logs / f'{name}.log', 'w') as log:
            procs.append(subprocess.Popen([str(BIN / 'dask'), *args], stdout=log,
                                          stderr=subprocess.STDOUT, cwd=tmp_path))
        return procs[-1]

    def tails() -> str:
        return '\n'.join(f'--- {p.name}\n{p.read_text()[-2000:]}' for p in logs.iterdir())
    try:
        start('scheduler', 'scheduler', '--host', '127.0.0.1', '--port', '0',
              '--no-dashboard', '--scheduler-file', str(file))
        wait_until(lambda: file.exists() and 'address' in file.read_text(), START_S,
                   'the scheduler file', detail=tails)
        address = json.loads(file.read_text())['address']
        workers = [start(f'worker{i}', 'worker', address, '--nworkers', '1', '--nthreads',
                         '1', '--no-nanny', '--no-dashboard', '--name', f'w{i}',
                         '--local-directory', str(tmp_path / f'w{i}')) for i in (1, 2)]
        with distributed.Client(address, timeout=START_S) as client:
            client.wait_for_workers(2, timeout=START_S)
        yield {'address': address, 'workers': workers, 'logs': tails}
    finally:
        for proc in reversed(procs):
            stop(proc)


def sweep(tmp_path: Path, *args: str, spec: str = SPEC) -> subprocess.Popen:
    (tmp_path / 'spec.yaml').write_text(spec)
    return subprocess.Popen([str(BIN / 'auv-sweep'), str(tmp_path / 'spec.yaml'), '--out',
                             str(tmp_path / 'out'), *args], stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True, cwd=tmp_path)


def finish(proc: subprocess.Popen) -> tuple[int, str]:
    out, _ = proc.communicate(timeout=SWEEP_S)
    return proc.returncode, out


def records(out: Path) -> list[dict]:
    return [json.loads(line) for line in lines(out / 'runs.jsonl')]


def check_every_run_once_as_auv_sim_alone(out: Path, tmp_path: Path) -> None:
    recs = records(out)
    assert sorted(r['id'] for r in recs) == list(range(32))        # each once
    ran = [r for r in recs if r['error'] is None]
    refused = [r for r in recs if r['error'] is not None]
    assert sorted(r['id'] for r in ran) == list(range(16))
    assert all('--gamma' in r['error'] and r['summary'] is None for r in refused)
    for rec in ran:
        path = tmp_path / 'alone.json'
        assert auv_sim([*rec['argv'], '--quiet', '--summary', str(path)]) == 0
        alone = json.loads(path.read_text())
        alone.pop('run')
        assert max_abs_difference(rec['summary'], alone) < 1e-9, rec['id']
    assert len({r['summary']['rms_error_after_50s']['x'] for r in ran}) == 16


def test_a_lost_worker_s_tasks_run_elsewhere_and_every_run_is_there_once(cluster, tmp_path):
    out = tmp_path / 'out'
    proc = sweep(tmp_path, '--scheduler', cluster['address'], '--batch', '2')
    try:
        # the refused runs' 16 rows come first, then the first finished task's
        wait_until(lambda: len(lines(out / 'runs.jsonl')) >= 18 or proc.poll() is not None,
                   SWEEP_S, 'a first task to finish', detail=cluster['logs'])
        assert proc.poll() is None, 'the sweep ended before a worker could be lost'
        assert len(lines(out / 'runs.jsonl')) < 30, 'too few tasks left to lose one'
        lost = cluster['workers'][0]
        lost.kill()                                     # by its pid
        lost.wait(30)
        code, text = finish(proc)
    finally:
        stop(proc)
    assert code == 0, text + cluster['logs']()
    log = (tmp_path / 'cluster-logs' / 'scheduler.log').read_text().splitlines()
    assert any('Remove worker' in line and 'name: w1' in line for line in log)    # lost
    assert 'auv-sweep: 32 of 32 runs' in text and '(16 done, 16 failed)' in text
    check_every_run_once_as_auv_sim_alone(out, tmp_path)
    report = (out / 'report.md').read_text()
    assert table_problems(report) == []
    assert all((out / t).exists() for t in link_targets(report))
    # the same command again: nothing new, the files as they were
    before = (out / 'runs.jsonl').read_bytes()
    code, text = finish(sweep(tmp_path, '--scheduler', cluster['address'], '--batch', '2'))
    assert code == 0 and 'nothing to run' in text, text
    assert (out / 'runs.jsonl').read_bytes() == before


def test_a_killed_sweep_leaves_whole_lines_and_the_same_command_finishes_it(cluster,
                                                                             tmp_path):
    out = tmp_path / 'out'
    proc = sweep(tmp_path, '--scheduler', cluster['address'], '--batch', '2')
    try:
        wait_until(lambda: len(lines(out / 'runs.jsonl')) >= 18 or proc.poll() is not None,
                   SWEEP_S, 'a first task to finish', detail=cluster['logs'])
        proc.kill()                                     # SIGKILL: no handler runs
        proc.wait(30)
    finally:
        stop(proc)
    kept = lines(out / 'runs.jsonl')
    assert 18 <= len(kept) < 32 and all(line.endswith(b'\n') for line in kept)
    assert all(json.loads(line)['id'] in range(32) for line in kept)
    code, text = finish(sweep(tmp_path, '--scheduler', cluster['address'], '--batch', '2'))
    assert code == 0, text
    assert f'{len(kept)} already in' in text
    assert lines(out / 'runs.jsonl')[:len(kept)] == kept         # kept as they were
    check_every_run_once_as_auv_sim_alone(out, tmp_path)


def test_ctrl_c_on_a_local_cluster_keeps_every_finished_run(tmp_path):
    out = tmp_path / 'out'
    proc = sweep(tmp_path, '--workers', '2', '--batch', '2')
    try:
        wait_until(lambda: len(lines(out / 'runs.jsonl')) >= 18 or proc.poll() is not None,
                   SWEEP_S, 'a first task to finish')
        proc.send_signal(signal.SIGINT)
        code, text = finish(proc)
    finally:
        stop(proc)
    kept = lines(out / 'runs.jsonl')
    assert code == 130, text
    assert 'stopped by SIGINT' in text and 'Traceback' not in text, text
    assert 18 <= len(kept) < 32 and all(line.endswith(b'\n') for line in kept)
    assert 'the same command again' in text
    assert 'Runs are missing' in (out / 'report.md').read_text()
    code, text = finish(sweep(tmp_path, '--workers', '2', '--batch', '2'))
    assert code == 0 and f'{len(kept)} already in' in text, text
    assert sorted(r['id'] for r in records(out)) == list(range(32))
