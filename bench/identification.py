"""docs/identification.md's tables: how well ``auv-bag identify`` finds vehicles whose truth
is known. Each case is an offline closed-loop dive of the excite scenario within the
vehicle profile's trajectory limits (the dive docs/identification.md describes), the
controller slotine-li with gains auto, odometry with 1 mm / 1 mm/s white noise (a tenth
of it on yaw and yaw rate) at 50 Hz or 10 Hz, recorded as a bag at that rate; then the
command a user runs, ``auv-bag identify BAG --summary FILE`` (with --bias on the 6-DOF
plant, whose buoyancy is a constant heave force), and its parameters compared with the
truth: the body plant with the Table-1 vehicle and with the BlueROV2 Heavy values, and the
6-DOF plant (roll and pitch present, the truth its 4-DOF view). A second table: the
BlueROV2 dive at 10 Hz for several durations; and what the dive asks of each installed
profile's vehicle. Writes docs/identification.json and
rewrites the tables between the markers in docs/identification.md.
Rerun:  .venv/bin/python bench/identification.py   (--jobs N, --no-write)
"""
from __future__ import annotations

import argparse
import contextlib
import io
import json
import math
import sys
import tempfile
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

from common import publish_table

MARKER = 'identification-table'
DOC = 'identification'
NOISE = 1e-3
DURATION = 600.0
DURATIONS = (120.0, 300.0)           # the second table, beside the 600 s case of the first
TARGET_PERCENT = 5.0                  # masses and quadratic damping, body plant
FIT_TARGET = 90.0
# (plant, vehicle profile, odometry rate Hz, fit a bias)
CASES = (('body', 'paper', 50.0, False), ('body', 'paper', 10.0, False),
         ('body', 'bluerov2-heavy', 50.0, False), ('body', 'bluerov2-heavy', 10.0, False),
         ('body6', 'bluerov2-heavy', 50.0, True), ('body6', 'bluerov2-heavy', 10.0, True),
         ('body6', 'paper', 50.0, True))
DURATION_CASE = ('body', 'bluerov2-heavy', 10.0, False)
HEADER = ('| plant | vehicle | odometry | dive | masses, max error | linear damping, max '
          'error | quadratic damping, max error | held-out fit u / v / w / r | '
          'parameters good | target |')
RULE = '|---|---|---|---|---|---|---|---|---|---|'


def truth(plant: str, vehicle: str) -> dict[str, float]:
    """The 4-DOF model of the simulated vehicle, by parameter name."""
    from auv_bringup.identification.model import PARAMETERS
    from auv_bringup.profiles import load_profile
    from auv_sim_plant.dynamics6 import VEHICLES
    from auv_sim_plant.vehicle import four_dof_view
    if plant == 'body6':
        four = four_dof_view(VEHICLES[vehicle])
        values = (*four['mass'], *four['damping_linear'], *four['damping_quadratic'])
    else:
        m = load_profile(vehicle).model
        values = (*m.mass, *m.linear_damping, *m.quadratic_damping)
    return dict(zip(PARAMETERS, (float(v) for v in values)))


def dive_config(plant: str, vehicle: str, rate: float, duration: float, seed: int = 1):
    """The simulated dive: excite within the profile's limits, from rest at its start."""
    from auv_bringup.profiles import load_profile
    from auv_bringup.scenario import SimConfig
    profile = load_profile(vehicle)
    overrides: dict[str, dict[str, Any]] = {
        'trajectory': {'excite_within_limits': True, **profile.node_parameters()['trajectory']},
        'controller': {'adaptation': 'projection'}}
    if plant == 'body':
        m = profile.model
        overrides['plant'] = {'mass': list(m.mass), 'damping_linear': list(m.linear_damping),
                              'damping_quadratic': list(m.quadratic_damping)}
    return SimConfig(scenario='excite', plant=plant, law='slotine-li', start='reference',
                     duration=duration, noise_pose_std=(NOISE,) * 3 + (NOISE / 10.0,),
                     noise_twist_std=(NOISE,) * 3 + (NOISE / 10.0,), odom_rate=rate,
                     seed=seed, gains='auto',
                     vehicle=vehicle if plant == 'body6' else 'paper', overrides=overrides)


def run(case: tuple) -> dict[str, Any]:
    plant, vehicle, rate, bias, duration = case
    from auv_bag.cli import main as bag_main
    from auv_bringup.offline import run_offline
    from auv_bringup.offline_bag import write_offline_bag
    config = dive_config(plant, vehicle, rate, duration)
    with tempfile.TemporaryDirectory(prefix='identification-') as work:
        bag = write_offline_bag(config, run_offline(config), Path(work) / 'bag',
                                every=round(1.0 / (rate * config.dt)))
        summary = Path(work) / 'summary.json'
        args = ['identify', str(bag), '--quiet', '--summary', str(summary)]
        if bias:
            args.append('--bias')
        with contextlib.redirect_stdout(io.StringIO()):        # its table: the JSON has it
            code = bag_main(args)
        if code != 0:
            return {'plant': plant, 'vehicle': vehicle, 'rate_hz': rate, 'bias': bias,
                    'duration_s': duration, 'failed': f'exit {code}'}
        doc = json.loads(summary.read_text())
    true = truth(plant, vehicle)
    motion = doc['motion']
    errors = {}
    for name, p in doc['parameters'].items():
        if name not in true or p['value'] is None:
            continue
        value, t = p['value'], true[name]
        if name.startswith('linear'):
            # against the axis' damping coefficient at the dive's top speed
            axis = ('u', 'v', 'w', 'r')[('x', 'y', 'z', 'yaw').index(name.rsplit('_', 1)[1])]
            scale = t + true[name.replace('linear', 'quadratic')] * motion[axis]['top_speed']
            errors[name] = 100.0 * abs(value - t) / scale
        else:
            errors[name] = 100.0 * abs(value / t - 1.0)
    return {'plant': plant, 'vehicle': vehicle, 'rate_hz': rate, 'bias': bias,
            'duration_s': duration, 'errors_percent': errors,
            'values': {n: p['value'] for n, p in doc['parameters'].items()}, 'truth': true,
            'fit': doc['fit']['velocity_nrmse_percent'],
            'good': sum(e['status'] == 'good' for e in doc['excitation'].values()),
            'parameters': len(doc['excitation']), 'trusted': doc['trusted'],
            'command_delay_s': doc['command_delay_s'],
            'top_speed': {a: m['top_speed'] for a, m in motion.items()}}


def dive_plan(vehicle: str, duration: float = DURATION, dt: float = 0.05) -> dict[str, Any]:
    """The dive at a profile's limits: the scale of the design, the bounds of its rates,
    how far it moves from the start (bound, per axis) and the largest wrench the
    profile's nominal model needs along it (inverse dynamics of the body plant), as a
    share of the profile's saturation."""
    import numpy as np

    from auv_bringup.profiles import load_profile
    from auv_sim_plant.dynamics import PlantParams, inverse_dynamics
    from auv_trajectory.trajectories import make_trajectory, sample
    profile = load_profile(vehicle)
    limits = profile.node_parameters()['trajectory']
    path = make_trajectory(scenario='excite', excite_within_limits=True, **limits)
    excite = path.path
    design = make_trajectory(scenario='excite').path
    m = profile.model
    plant = PlantParams(model='body', mass=m.mass, damping_linear=m.linear_damping,
                        damping_quadratic=m.quadratic_damping)
    peak = np.zeros(4)
    for t in np.arange(0.0, duration, dt):
        ref = sample(path, float(t))
        peak = np.maximum(peak, np.abs(inverse_dynamics(ref.eta, ref.eta_dot, ref.eta_ddot,
                                                        plant)))
    return {'vehicle': vehicle, 'limits': limits,
            'scale': [excite.amplitude[0] / design.amplitude[0],
                      excite.amplitude[3] / design.amplitude[3]],
            'peak_rates_bound': list(excite.peak_rates()),
            'excursion_bound': [float(v) for v in excite.peaks()[0]],
            'peak_wrench_percent': [float(100.0 * p / s)
                                    for p, s in zip(peak, profile.saturation)]}


def plan_table(plans: list[dict]) -> list[str]:
    lines = ['The dive at each installed profile\'s limits (excite_within_limits): the '
             'scale of the design amplitudes (x, y, z; yaw), how far the reference moves '
             'from the start at most, and the largest wrench the profile\'s nominal '
             f'model needs over {DURATION:g} s as a share of its saturation.', '',
             '| profile | scale x, y, z / yaw | max excursion x / y / z | max excursion '
             'yaw | peak wrench X / Y / Z / N |', '|---|---|---|---|---|']
    for p in plans:
        e = p['excursion_bound']
        lines.append(f"| {p['vehicle']} | {p['scale'][0]:.2g} / {p['scale'][1]:.2g} | "
                     f"{e[0]:.2g} / {e[1]:.2g} / {e[2]:.2g} m | {e[3]:.2g} rad | "
                     + ' / '.join(f'{v:.2g}' for v in p['peak_wrench_percent'])
                     + ' % of the saturation |')
    return lines


def _worst(row: dict, prefix: tuple[str, ...]) -> float:
    return max(v for n, v in row['errors_percent'].items() if n.startswith(prefix))


def _cell(v: float | None, digits: int = 2) -> str:
    return '-' if v is None or not math.isfinite(v) else f'{v:.{digits}g}'


def target_met(row: dict) -> bool:
    """Within TARGET_PERCENT for masses and quadratic damping and every fit >= FIT_TARGET."""
    fits = [v for v in row['fit'].values() if v is not None]
    return (_worst(row, ('mass', 'inertia')) <= TARGET_PERCENT
            and _worst(row, ('quadratic',)) <= TARGET_PERCENT
            and bool(fits) and min(fits) >= FIT_TARGET)


def table_row(row: dict) -> str:
    head = (f"| {row['plant']} | {row['vehicle']} | {row['rate_hz']:g} Hz | "
            f"{row['duration_s']:g} s{', bias' if row['bias'] else ''} |")
    if 'failed' in row:
        return f"{head} failed ({row['failed']}) | | | | | |"
    fit = ' / '.join(_cell(row['fit'][a], 3) for a in ('u', 'v', 'w', 'r'))
    # the target is the body plant's; the 6-DOF rows show what is left of it
    target = ('met' if target_met(row) else 'not met') if row['plant'] == 'body' else \
        ('within' if target_met(row) else 'outside')
    return (f"{head} {_cell(_worst(row, ('mass', 'inertia')))} % | "
            f"{_cell(_worst(row, ('linear',)))} % | {_cell(_worst(row, ('quadratic',)))} % | "
            f"{fit} % | {row['good']} of {row['parameters']} | {target} |")


def table(rows: list[dict], durations: list[dict], plans: list[dict]) -> str:
    """The tables of the page (what stands between its markers)."""
    lines = plan_table(plans) + [
        '', f'Dives of {DURATION:g} s (a quarter held out for the fit), errors against the '
             'truth: masses and quadratic damping relative to their value, linear damping '
             "relative to the axis' damping coefficient at the dive's top speed (the true "
             'linear damping of the BlueROV2 in sway and yaw is 0). Target (body plant): '
             f'masses and quadratic damping within {TARGET_PERCENT:g} %, fit >= '
             f'{FIT_TARGET:g} %; the 6-DOF rows say whether they are within the same '
             'bounds.', '', HEADER, RULE]
    lines += [table_row(r) for r in rows]
    lines += ['', 'How long to dive: the BlueROV2 Heavy on the body plant at 10 Hz odometry.',
              '', HEADER, RULE]
    lines += [table_row(r) for r in durations]
    return '\n'.join(lines)


PROFILES = ('bluerov2-heavy', 'paper')


def make(jobs: int) -> tuple[str, dict[str, Any]]:
    cases = [(*c, DURATION) for c in CASES]
    extra = [(*DURATION_CASE, d) for d in DURATIONS]
    with ProcessPoolExecutor(max_workers=jobs) as pool:
        plans = list(pool.map(dive_plan, PROFILES))
        results = list(pool.map(run, cases + extra))
    rows, more = results[:len(cases)], results[len(cases):]
    same = [r for r in rows if (r['plant'], r['vehicle'], r['rate_hz'], r['bias']) ==
            DURATION_CASE]
    durations = more + same
    return table(rows, durations, plans), {'rows': rows, 'durations': durations,
                                           'plans': plans}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument('--jobs', type=int, default=2, help='dives at a time')
    p.add_argument('--no-write', action='store_true', help='print only')
    args = p.parse_args(argv)
    text, data = make(args.jobs)
    print(text)
    if not args.no_write:
        publish_table(DOC, MARKER, text, data)
    return 0


if __name__ == '__main__':
    sys.exit(main())
