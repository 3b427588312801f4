"""docs/sensor-rates.md's table: the lowest odometry rate at which each law converges,
with its default gains and with ``gains auto`` (gain_rule), without delay and with a
delay, on the 6-DOF plant (the paper's vehicle lifted to 6 DOF), Case 1 from the origin.

Converged: the run does not diverge and its RMS error after 50 s is below 5 cm in x, y,
z and below 0.05 rad in yaw, roll and pitch. Rates are tried from the highest down; the
lowest is the last one before the first that fails. Writes docs/sensor-rates.json and
rewrites the table between the markers in docs/sensor-rates.md.
Rerun:  .venv/bin/python bench/rate_table.py   (--duration to shorten, --jobs N)
"""
from __future__ import annotations

import math
import sys
from concurrent.futures import ProcessPoolExecutor

from common import table_command

from auv_common.core.metrics import summarize
from auv_sim_plant.offline import SimulationDiverged, run_offline
from auv_sim_plant.scenario import SimConfig

RATES = (100.0, 50.0, 20.0, 10.0, 5.0, 2.0, 1.0)
LAWS = ('paper', 'slotine-li')
GAINS = ('default', 'auto')
DELAYS = (0.0, 0.1)
LIMITS = {'x': 0.05, 'y': 0.05, 'z': 0.05, 'psi': 0.05, 'roll': 0.05, 'pitch': 0.05}


def run(case: tuple[str, str, float, float, float]) -> dict:
    law, gains, delay, rate, duration = case
    cfg = SimConfig(law=law, plant='body6', gains=gains, odom_rate=rate, odom_delay=delay,
                    duration=duration)
    try:
        rms = summarize(run_offline(cfg, engine='general'))['rms_error_after_50s']
    except SimulationDiverged:
        return {'law': law, 'gains': gains, 'delay': delay, 'rate': rate, 'converged': False,
                'rms': None}
    ok = all(v is not None and math.isfinite(v) and v < LIMITS[k] for k, v in rms.items())
    return {'law': law, 'gains': gains, 'delay': delay, 'rate': rate, 'converged': ok,
            'rms': rms}


def lowest_rates(duration: float, jobs: int) -> list[dict]:
    """Per (law, gains, delay): every rate tried down to the first failure."""
    series = [(law, gains, delay) for law in LAWS for gains in GAINS for delay in DELAYS]
    tried: dict[tuple, list[dict]] = {s: [] for s in series}
    with ProcessPoolExecutor(max_workers=jobs) as pool:
        for rate in RATES:        # one rate at a time for every series still converging
            active = [s for s in series if all(r['converged'] for r in tried[s])]
            for s, result in zip(active, pool.map(run, [(*s, rate, duration)
                                                        for s in active])):
                tried[s].append(result)
    out = []
    for (law, gains, delay), results in tried.items():
        good = [r['rate'] for r in results if r['converged']]
        out.append({'law': law, 'gains': gains, 'delay_s': delay,
                    'lowest_rate_hz': min(good) if good else None,
                    'first_failing_rate_hz': next((r['rate'] for r in results
                                                   if not r['converged']), None),
                    'runs': results})
    return out


def table(rows: list[dict], duration: float) -> str:
    lines = [f'Case 1 on the 6-DOF plant (paper vehicle), {duration:g} s, converged = RMS '
             'after 50 s below 5 cm and 0.05 rad on every axis; rates tried: '
             + ', '.join(f'{r:g}' for r in RATES) + ' Hz.', '',
             '| law | gains | delay | lowest rate that converges | first rate that fails |',
             '|---|---|---|---|---|']
    for r in rows:
        low = 'none' if r['lowest_rate_hz'] is None else f"{r['lowest_rate_hz']:g} Hz"
        fail = ('none tried' if r['first_failing_rate_hz'] is None
                else f"{r['first_failing_rate_hz']:g} Hz")
        lines.append(f"| {r['law']} | {r['gains']} | {r['delay_s'] * 1e3:g} ms | {low} "
                     f"| {fail} |")
    return '\n'.join(lines)


def rule_table() -> str:
    """Lambda by the rule (the x, y, z, yaw of the paper's vehicle; K_D kept) per rate."""
    lines = ['| law | delay | ' + ' | '.join(f'{r:g} Hz' for r in RATES) + ' |',
             '|---|---|' + '---|' * len(RATES)]
    for law in LAWS:
        for delay in DELAYS:
            cells = []
            for rate in RATES:
                lam = SimConfig(law=law, gains='auto', odom_rate=rate,
                                odom_delay=delay).node_parameters()['controller']['lambda']
                cells.append(', '.join(f'{v:.3g}' for v in lam))
            lines.append(f'| {law} | {delay * 1e3:g} ms | ' + ' | '.join(cells) + ' |')
    return '\n'.join(lines)


def make(duration: float, jobs: int) -> tuple[str, list[dict]]:
    rows = lowest_rates(duration, jobs)
    return (table(rows, duration) + '\n\nLambda (x, y, z, yaw) of `gains auto`; K_D stays 10, '
            '20, 50, 10:\n\n' + rule_table()), rows


def main(argv=None) -> int:
    return table_command(__doc__, make, 'sensor-rates', 'rate-table', argv)


if __name__ == '__main__':
    sys.exit(main())
