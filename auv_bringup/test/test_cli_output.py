"""What an offline auv-sim run prints: a short summary (settle times, RMS in mm, peak
forces in N, the bag, the summary file, the next command), the JSON only when asked."""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from auv_bag.cli import main as auv_bag
from auv_bringup import cli
from auv_bringup.run_summary import compact, summary_lines

MAX_LINES = 40
RUN = ['--scenario', 'paper-circle', '--duration', '60', '--transport', 'offline']


def _row(lines: list[str], label: str) -> list[str]:
    """The cells of the summary row that starts with ``label`` (value and unit pairs)."""
    line, = (ln for ln in lines if ln.startswith(label))
    return line[len(label):].split()


def test_an_offline_run_prints_a_short_summary_naming_the_bag_and_the_next_command(tmp_path):
    bag, out = tmp_path / 'bag', tmp_path / 'summary.json'
    done = subprocess.run([sys.executable, '-m', 'auv_bringup.cli', *RUN, '--bag', str(bag),
                           '--summary', str(out)], capture_output=True, text=True,
                          timeout=300, cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    lines = (done.stdout + done.stderr).splitlines()
    assert 8 <= len(lines) <= MAX_LINES, lines
    summary = json.loads(out.read_text())
    assert f'bag:      {bag}' in lines and f'summary:  {out}' in lines
    assert lines[-1] == f'next:     auv-bag analyze {bag} --plots {bag}-plots'
    assert (bag / 'metadata.yaml').is_file()
    rms = _row(lines, 'RMS error after 50 s')
    assert rms[1::2] == ['mm', 'mm', 'mm', 'mrad']
    assert rms[0::2] == [compact(1000 * summary['rms_error_after_50s'][a])
                         for a in ('x', 'y', 'z', 'psi')]
    peak = ' '.join(_row(lines, 'peak |force| (world frame)'))
    assert peak == ' '.join(f'{compact(summary["peak_abs_tau"][a])} {unit}' for a, unit in
                            (('x', 'N'), ('y', 'N'), ('z', 'N'), ('psi', 'N m')))
    assert _row(lines, 'settled to 0.1 m, 0.01 rad')[1::2] == ['s'] * 4


def test_the_next_command_it_names_works(tmp_path, capsys):
    pytest.importorskip('matplotlib')
    bag = tmp_path / 'bag'
    assert cli.main([*RUN, '--duration', '10', '--bag', str(bag)]) == 0
    next_line = capsys.readouterr().out.splitlines()[-1]
    command = next_line.split(None, 1)[1].split()
    assert command[:2] == ['auv-bag', 'analyze']
    assert auv_bag(command[1:]) == 0
    assert sorted(Path(command[-1]).glob('*.png'))


def test_the_json_goes_to_stdout_only_when_asked(tmp_path, capsys):
    out = tmp_path / 's.json'
    assert cli.main([*RUN, '--duration', '5', '--summary', str(out), '--json']) == 0
    printed = json.loads(capsys.readouterr().out)
    assert printed == json.loads(out.read_text())
    assert printed['config']['transport'] == 'offline' and printed['samples'] == 501
    assert cli.main([*RUN, '--duration', '5', '--quiet']) == 0
    assert capsys.readouterr() == ('', '')


def test_without_a_bag_or_a_summary_file_it_says_how_to_get_them(capsys):
    assert cli.main([*RUN, '--duration', '5']) == 0
    lines = capsys.readouterr().out.splitlines()
    assert 'bag:      none (an offline run writes one with --bag DIR)' in lines
    assert 'summary:  not written (--summary FILE.json writes the JSON)' in lines
    assert lines[-1].startswith('next:     run with --bag DIR, then auv-bag analyze DIR')


def test_summary_lines_of_a_6dof_run_and_of_unsettled_axes():
    summary = {
        'settle_time_s': {'0.1': {'x': 0.0, 'y': 1.5, 'z': None, 'psi': 12.0},
                          '0.01': {'x': None, 'y': None, 'z': None, 'psi': None}},
        'rms_error_after_50s': {'x': 0.0012, 'y': 2e-9, 'z': None, 'psi': 0.0,
                                'roll': 0.001, 'pitch': 0.002},
        'peak_abs_tau': {'x': 12345.6, 'y': 0.5, 'z': 0.0, 'psi': 3.0},
        'tau_frame': 'body', 'samples': 11, 'duration_s': 0.1,
        'config': {'scenario': 'helix', 'law': 'slotine-li', 'gamma': 'default',
                   'plant': 'body6', 'duration': 0.1, 'dt': 0.01, 'transport': 'dds',
                   'clock': 'realtime'}}
    lines = summary_lines(summary, None, None, '--no-bag')
    assert lines[0] == ('auv-sim: helix, law slotine-li (Gamma default), plant body6, 0.1 s in '
                        'steps of 0.01 s, over DDS (realtime)')
    assert _row(lines, 'settled to 1 cm, 1 mrad') == ['not', 'settled'] * 4
    assert _row(lines, 'RMS error after 50 s') == ['1.2', 'mm', '2.0e-06', 'mm', '-', '0',
                                                   'mrad']
    assert _row(lines, 'peak |force| (body frame)') == ['12346', 'N', '0.5', 'N', '0', 'N',
                                                        '3', 'N', 'm']
    assert 'roll, pitch RMS after 50 s: 1 mrad, 2 mrad' in lines
    assert 'bag:      none (--no-bag)' in lines
    # the cells of every row stay apart, whatever their width
    header = lines[1].split()
    assert header == ['x', 'y', 'z', 'psi']
