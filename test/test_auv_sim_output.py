"""What a lockstep DDS run of auv-sim shows on a terminal, as `make demo` runs it: the
progress line and a short summary, at most 40 lines in all, naming the bag, the summary
file and the next command (`auv-bag analyze BAG --plots DIR`)."""
from __future__ import annotations

import json
import os
import pty
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.dds
MAX_LINES = 40


def _on_a_terminal(args: list[str], env: dict[str, str], cwd: Path) -> tuple[int, str]:
    """Run with stdout and stderr on one pseudo-terminal; (exit code, what it showed)."""
    master, slave = pty.openpty()
    proc = subprocess.Popen(args, env=env, stdout=slave, stderr=slave, cwd=cwd)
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
        proc.wait(timeout=600)
    finally:
        os.close(master)
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    return proc.returncode, b''.join(chunks).decode(errors='replace')


def test_a_lockstep_run_shows_at_most_40_lines_naming_the_bag_and_the_next_command(
        tmp_path: Path, domain_id: int) -> None:
    bag, out = tmp_path / 'bag', tmp_path / 'summary.json'
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain_id),
               ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    code, shown = _on_a_terminal(
        [sys.executable, '-m', 'auv_bringup.cli', '--scenario', 'paper-circle', '--plant',
         'paper', '--law', 'paper', '--gamma', 'paper', '--transport', 'dds', '--clock',
         'lockstep', '--duration', '20', '--bag', str(bag), '--summary', str(out)],
        env, tmp_path)
    assert code == 0, shown
    lines = shown.replace('\r\n', '\n').split('\n')
    if lines[-1] == '':
        lines.pop()
    assert len(lines) <= MAX_LINES, shown
    assert any(line.startswith('\rauv-sim: sim ') for line in lines), shown   # progress
    assert f'bag:      {bag}' in lines and f'summary:  {out}' in lines, shown
    assert lines[-1] == f'next:     auv-bag analyze {bag} --plots {bag}-plots', shown
    assert 'Traceback' not in shown and '{' not in shown
    summary = json.loads(out.read_text())
    assert summary['config']['transport'] == 'dds' and summary['samples'] == 2001
    assert (bag / 'metadata.yaml').is_file()
