"""docs/vehicles.md's table: what each adaptive law of the registry
(auv_adaptive_control.laws.adaptive_laws) does on the 6-DOF plant (both vehicles) and
with thrusters in the loop, beside the 4-DOF plants. Case 1
(circle, 700 s), alpha_hat(0) = 0.5 alpha, odometry every step. Writes
docs/vehicles.json and rewrites the table between the markers in docs/vehicles.md.
Rerun:  .venv/bin/python bench/vehicle_table.py   (--jobs N, --duration S)
"""
from __future__ import annotations

import math
import sys
from concurrent.futures import ProcessPoolExecutor

from common import table_command

from auv_adaptive_control.laws import adaptive_laws
from auv_bringup.offline import SimulationDiverged, run_offline
from auv_bringup.scenario import SimConfig
from auv_common.core.frames import wrap_angle
from auv_common.core.metrics import summarize

# (plant, vehicle, thrusters, start)
SETUPS = (('paper', 'paper', 'none', 'origin'), ('body', 'paper', 'none', 'origin'),
          ('body', 'paper', 'vectored4', 'origin'), ('body6', 'paper', 'none', 'origin'),
          ('body6', 'paper', 'bluerov2-heavy', 'origin'),
          ('body6', 'bluerov2-heavy', 'none', 'reference'),
          ('body6', 'bluerov2-heavy', 'bluerov2-heavy', 'reference'),
          ('body6', 'bluerov2-heavy', 'none', 'origin'),
          ('body6', 'bluerov2-heavy', 'bluerov2-heavy', 'origin'))
LAWS = tuple(law.name for law in adaptive_laws())


def run(case: tuple) -> dict:
    law, (plant, vehicle, thrusters, start), duration = case
    cfg = SimConfig(law=law, plant=plant, vehicle=vehicle, thrusters=thrusters, start=start,
                    duration=duration)
    row = {'law': law, 'plant': plant, 'vehicle': vehicle, 'thrusters': thrusters,
           'start': start}
    try:
        log = run_offline(cfg, engine='general')
    except SimulationDiverged as exc:
        return {**row, 'diverged': str(exc)}
    s = summarize(log)
    peak = (None if log.attitude is None     # wrapped: 180 deg is upside down
            else [float(v) for v in abs(wrap_angle(log.attitude)).max(axis=0)])
    return {**row, 'rms_error_after_50s': s['rms_error_after_50s'],
            'peak_abs_roll_pitch': peak, 'peak_abs_tau': s['peak_abs_tau']}


def _cell(v, scale, digits=3) -> str:
    return '-' if v is None else f'{v * scale:.{digits}g}'


def table(rows: list[dict], duration: float) -> str:
    lines = [f'Case 1, {duration:g} s; RMS after 50 s; roll and pitch: RMS after 50 s / peak '
             'over the run.', '',
             '| law | plant | vehicle | thrusters | start | x, y, z mm | psi mrad '
             '| roll deg | pitch deg |', '|---|---|---|---|---|---|---|---|---|']
    for r in rows:
        head = (f"| {r['law']} | {r['plant']} | {r['vehicle']} | {r['thrusters']} "
                f"| {r['start']} |")
        if 'diverged' in r:
            lines.append(f"{head} diverged ({r['diverged'].split(' (')[0]}) | | | |")
            continue
        e = r['rms_error_after_50s']
        pos = ' / '.join(_cell(e[a], 1e3) for a in ('x', 'y', 'z'))
        att = ['-', '-']
        if r['peak_abs_roll_pitch'] is not None:
            att = [f"{_cell(e[a], 180 / math.pi, 2)} / {_cell(p, 180 / math.pi, 2)}"
                   for a, p in zip(('roll', 'pitch'), r['peak_abs_roll_pitch'])]
        lines.append(f"{head} {pos} | {_cell(e['psi'], 1e3)} | {att[0]} | {att[1]} |")
    return '\n'.join(lines)


def make(duration: float, jobs: int) -> tuple[str, list[dict]]:
    cases = [(law, setup, duration) for law in LAWS for setup in SETUPS]
    with ProcessPoolExecutor(max_workers=jobs) as pool:
        rows = list(pool.map(run, cases))
    return table(rows, duration), rows


def main(argv=None) -> int:
    return table_command(__doc__, make, 'vehicles', 'vehicle-table', argv)


if __name__ == '__main__':
    sys.exit(main())
