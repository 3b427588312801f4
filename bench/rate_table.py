"""docs/sensor-rates.md's table: the lowest odometry rate at which each adaptive law of
the registry (auv_adaptive_control.laws.adaptive_laws) converges, with its default gains
and with ``gains auto`` (gain_rule), without delay and with a delay, on the 6-DOF plant
(the paper's vehicle lifted to 6 DOF), Case 1 from the origin;
and with the controller at its own rate (``control_rate`` 20 and 50 Hz, the newest state
predicted to each command, ``gains auto``) with the delay, with the adaptation as printed
(auv-sim's default, ``none``) and with ``projection`` (the controller node's default).

Then the same loop measured over DDS: real node processes on the wall clock (the plant
in real time, odometry at 5 Hz, 100 ms late; Slotine-Li with ``gains auto``), answering
each sample and at control rates of 20 and 50 Hz, and at 50 Hz with projection
(``--dds-duration`` s each, 0: not run; ``--domain-id``, default $ROS_DOMAIN_ID or 0).

Converged: the run does not diverge and its RMS error after 50 s is below 5 cm in x, y,
z and below 0.05 rad in yaw, roll and pitch. Rates are tried from the highest down; the
lowest is the last one before the first that fails. Writes docs/sensor-rates.json and
rewrites the table between the markers in docs/sensor-rates.md.
Rerun:  .venv/bin/python bench/rate_table.py   (--duration to shorten, --jobs N,
        --dds-duration S, --domain-id N)
"""
from __future__ import annotations

import argparse
import math
import sys
from concurrent.futures import ProcessPoolExecutor

from common import table_command

from auv_adaptive_control.laws import adaptive_laws
from auv_bringup.offline import SimulationDiverged, run_offline
from auv_bringup.scenario import SimConfig
from auv_common.core.metrics import summarize
from auv_common.ros.ros_domain import resolve_domain_id

RATES = (100.0, 50.0, 20.0, 10.0, 5.0, 2.0, 1.0)
LAWS = tuple(law.name for law in adaptive_laws())
GAINS = ('default', 'auto')
DELAYS = (0.0, 0.1)
CONTROL_RATES = (20.0, 50.0)     # the controller at its own rate: with gains auto, 100 ms late
ADAPTATIONS = ('none', 'projection')
DDS_RUNS = ((0.0, 'none'), (20.0, 'none'), (50.0, 'none'), (50.0, 'projection'))
LIMITS = {'x': 0.05, 'y': 0.05, 'z': 0.05, 'psi': 0.05, 'roll': 0.05, 'pitch': 0.05}


def converged(rms: dict) -> bool:
    return all(v is not None and math.isfinite(v) and v < LIMITS[k] for k, v in rms.items())


def _adaptation(adaptation: str) -> dict:
    return {} if adaptation == 'none' else {'controller': {'adaptation': adaptation}}


def run(case: tuple[str, str, float, float, str, float, float]) -> dict:
    law, gains, delay, control, adaptation, rate, duration = case
    cfg = SimConfig(law=law, plant='body6', gains=gains, odom_rate=rate, odom_delay=delay,
                    control_rate=control, duration=duration, overrides=_adaptation(adaptation))
    out = {'law': law, 'gains': gains, 'delay': delay, 'control_rate': control,
           'adaptation': adaptation, 'rate': rate}
    try:
        rms = summarize(run_offline(cfg, engine='general'))['rms_error_after_50s']
    except SimulationDiverged:
        return {**out, 'converged': False, 'rms': None}
    return {**out, 'converged': converged(rms), 'rms': rms}


def lowest_rates(duration: float, jobs: int) -> list[dict]:
    """Per (law, gains, delay, control rate, adaptation): every rate tried down to the
    first failure."""
    series = [(law, gains, delay, 0.0, 'none') for law in LAWS for gains in GAINS
              for delay in DELAYS]
    series += [(law, 'auto', DELAYS[-1], c, a) for law in LAWS for c in CONTROL_RATES
               for a in ADAPTATIONS]
    tried: dict[tuple, list[dict]] = {s: [] for s in series}
    with ProcessPoolExecutor(max_workers=jobs) as pool:
        for rate in RATES:        # one rate at a time for every series still converging
            active = [s for s in series if all(r['converged'] for r in tried[s])]
            for s, result in zip(active, pool.map(run, [(*s, rate, duration)
                                                        for s in active])):
                tried[s].append(result)
    out = []
    for (law, gains, delay, control, adaptation), results in tried.items():
        good = [r['rate'] for r in results if r['converged']]
        out.append({'law': law, 'gains': gains, 'delay_s': delay, 'control_rate_hz': control,
                    'adaptation': adaptation,
                    'lowest_rate_hz': min(good) if good else None,
                    'first_failing_rate_hz': next((r['rate'] for r in results
                                                   if not r['converged']), None),
                    'runs': results})
    return out


def table(rows: list[dict], duration: float) -> str:
    lines = [f'Case 1 on the 6-DOF plant (paper vehicle), {duration:g} s, converged = RMS '
             'after 50 s below 5 cm and 0.05 rad on every axis; rates tried: '
             + ', '.join(f'{r:g}' for r in RATES) + ' Hz.', '',
             '| law | gains | delay | control rate | adaptation | lowest odometry rate that '
             'converges | first rate that fails |',
             '|---|---|---|---|---|---|---|']
    for r in rows:
        low = 'none' if r['lowest_rate_hz'] is None else f"{r['lowest_rate_hz']:g} Hz"
        fail = ('none tried' if r['first_failing_rate_hz'] is None
                else f"{r['first_failing_rate_hz']:g} Hz")
        lines.append(f"| {r['law']} | {r['gains']} | {r['delay_s'] * 1e3:g} ms "
                     f"| {_control(r['control_rate_hz'])} | {r['adaptation']} | {low} "
                     f"| {fail} |")
    return '\n'.join(lines)


def _control(rate: float) -> str:
    return f'{rate:g} Hz' if rate else 'each sample'


def dds_rows(duration: float, domain: int) -> list[dict]:
    """The DDS runs: Slotine-Li, gains auto, 5 Hz odometry 100 ms late, real time."""
    from auv_bringup.dds_run import run_dds
    from auv_bringup.processes import permitted_rt_priority
    priority, _ = permitted_rt_priority('auto', 'realtime')
    rows = []
    for control, adaptation in DDS_RUNS:
        cfg = SimConfig(law='slotine-li', plant='body6', gains='auto', odom_rate=5.0,
                        odom_delay=0.1, control_rate=control, duration=duration,
                        clock='realtime', overrides=_adaptation(adaptation))
        result = run_dds(cfg, None, domain_id=domain, rt_priority=priority)
        row = {'law': cfg.law, 'gains': cfg.gains, 'odom_rate_hz': 5.0, 'delay_s': 0.1,
               'control_rate_hz': control, 'adaptation': adaptation,
               'duration_s': duration, 'status': result.status,
               'converged': False, 'rms': None, 'samples': 0}
        if result.ok and result.log is not None:
            summary = summarize(result.log)
            row.update(rms=summary['rms_error_after_50s'], samples=summary['samples'],
                       converged=converged(summary['rms_error_after_50s']))
        rows.append(row)
    return rows


def dds_table(rows: list[dict]) -> str:
    lines = ['| law | gains | odometry | control rate | adaptation | run | RMS after 50 s: '
             'x, y, z (mm), yaw, roll, pitch (mrad) | converged |',
             '|---|---|---|---|---|---|---|---|']
    for r in rows:
        rms = ('none: ' + r['status'] if r['rms'] is None else ', '.join(
            '-' if r['rms'][k] is None else f"{r['rms'][k] * 1e3:.2g}"
            for k in ('x', 'y', 'z', 'psi', 'roll', 'pitch')))
        lines.append(f"| {r['law']} | {r['gains']} | {r['odom_rate_hz']:g} Hz, "
                     f"{r['delay_s'] * 1e3:g} ms late | {_control(r['control_rate_hz'])} "
                     f"| {r['adaptation']} "
                     f"| {r['duration_s']:g} s, {r['samples']} samples | {rms} "
                     f"| {'yes' if r['converged'] else 'no'} |")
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
                                odom_delay=delay).cores()[2].law.lam
                cells.append(', '.join(f'{v:.3g}' for v in lam))
            lines.append(f'| {law} | {delay * 1e3:g} ms | ' + ' | '.join(cells) + ' |')
    return '\n'.join(lines)


def make(duration: float, jobs: int, dds_duration: float = 0.0, domain: int = 0
         ) -> tuple[str, list[dict]]:
    rows = lowest_rates(duration, jobs)
    text = (table(rows, duration) + '\n\nLambda (x, y, z, yaw) of `gains auto` answering each '
            'sample; K_D stays 10, 20, 50, 10:\n\n' + rule_table())
    if dds_duration > 0.0:
        dds = dds_rows(dds_duration, domain)
        rows = rows + [{'dds': r} for r in dds]
        text += ('\n\nOver DDS on the wall clock (node processes, the 6-DOF plant in real '
                 'time; converged as above):\n\n' + dds_table(dds))
    return text, rows


def main(argv=None) -> int:
    p = argparse.ArgumentParser(add_help=False)
    p.add_argument('--dds-duration', type=float, default=120.0)
    p.add_argument('--domain-id', type=int, default=None)
    own, rest = p.parse_known_args(argv)
    domain = resolve_domain_id(own.domain_id)
    return table_command(__doc__, lambda d, j: make(d, j, own.dds_duration, domain),
                         'sensor-rates', 'rate-table', rest)


if __name__ == '__main__':
    sys.exit(main())
