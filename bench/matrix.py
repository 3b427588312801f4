"""The comparison: laws x plants x scenarios x disturbance sets, offline, in parallel.

    python bench/matrix.py [--quick] [--jobs 2] [--doc docs/control.md]   (make matrix)

Writes bench/results/matrix.md and bench/results/matrix.json; with ``--doc``, also the
tables between the page's matrix markers (docs/control.md section 6).
Every run starts at rest at the reference with alpha_hat(0) = 0.5 x nominal.
Columns: settle times (last time any of x, y, z was >= 0.1 m / 1 cm), RMS and max
position error after 50 s, peak and RMS force, control energy (integral of
|tau_xyz|^2 dt), the largest relative error of an estimate at the end, whether
everything stayed bounded (finite, estimates within 10x nominal, final error < 1 m),
and whether the Lyapunov function V = 1/2 s^T M* s + 1/2 theta~^T Gamma^-1 theta~ ever
grew in one step by more than the discretisation term 100 dt^2 V(0) (the paper's
proof claims it cannot; for slotine-li the theory says it cannot). Relative estimate
errors leave out parameters whose true value is 0 (Yv).
"""
from __future__ import annotations

import argparse
import json
import math
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from common import write_between_markers

from auv_adaptive_control.adaptation import MODES as ADAPTATION_MODES
from auv_adaptive_control.controller_config import CONTROLLER_PARAMETERS
from auv_adaptive_control.laws import adaptive_laws, all_laws
from auv_adaptive_control.laws.slotine_li import SLOTINE_LI_GAMMA_RECOMMENDED
from auv_bringup.offline import SimulationDiverged, run_offline
from auv_bringup.scenario import SimConfig
from auv_common.core.frames import world_to_body
from auv_common.core.metrics import summarize
from auv_sim_plant.config import PLANT_PARAMETERS, true_plant

RESULTS = Path('bench/results')
LIMITS = [200.0, 200.0, 300.0, 50.0]       # surge, sway (N), heave (N), yaw (N m)
IDENTIFICATION_GAMMA = [5.0 * g for g in SLOTINE_LI_GAMMA_RECOMMENDED]


def law_gammas() -> list[tuple[str, str]]:
    """(law, Gamma preset) of every registered law: a law whose presets give different
    Gammas runs with each named preset, any other with its default."""
    out = []
    for law in all_laws():
        named = [p for p in law.gamma_presets if p != 'default']
        distinct = {tuple(law.gamma_presets[p]) for p in named}
        out += [(law.name, p) for p in named] if len(distinct) > 1 else [(law.name, 'default')]
    return out


@dataclass(frozen=True)
class Case:
    name: str
    disturbance: str
    config: SimConfig
    tags: dict[str, Any] = field(default_factory=dict)


def cases(quick: bool) -> list[Case]:
    dur = {'paper-circle': 100.0 if quick else 700.0, 'paper-spiral': 100.0 if quick else 1500.0}
    out = []
    for scenario in ('paper-circle', 'paper-spiral'):
        for plant in ('paper', 'body'):
            for law, gamma in law_gammas():
                out.append(Case(f'{law}/{gamma}', 'none', SimConfig(
                    scenario=scenario, plant=plant, law=law, gamma=gamma, start='reference',
                    duration=dur[scenario])))
    sea = dict(current=(0.1, 0.0, 0.0), noise_pose_std=(0.01, 0.01, 0.01, 0.001),
               noise_twist_std=(0.01, 0.01, 0.01, 0.001), seed=1)
    long = 600.0 if quick else 6000.0
    for law in (law.name for law in adaptive_laws()):
        for mode in ADAPTATION_MODES:
            # dead zone above the noise-level |s| (~ Lambda x 1 cm + 1 cm/s = 0.5 m/s)
            extra = {'deadzone': 1.0} if mode == 'deadzone' else {}
            out.append(Case(f'{law}/{mode}', 'noise+current+saturation', SimConfig(
                scenario='paper-circle', plant='body', law=law, start='reference',
                duration=long, **sea,
                overrides={'controller': {'adaptation': mode, 'saturation': LIMITS, **extra}})))
    # identification: the same law with 5x the recommended Gamma (faster along the
    # weakly excited damping directions) on the persistently exciting path
    out.append(Case('slotine-li/identification', 'none (excite)', SimConfig(
        scenario='excite', plant='body', law='slotine-li', start='reference',
        duration=300.0 if quick else 3000.0,
        overrides={'controller': {'gamma_preset': 'custom', 'gamma': IDENTIFICATION_GAMMA}}),
        tags={'identifiability': True}))
    return out


def lyapunov(log, case: Case) -> np.ndarray | None:
    """V along the run (world s; M* = J M J^T for the body plant), or None without rates."""
    if getattr(log, 'eta_dot', None) is None or not log.names:
        return None
    params = case.config.node_parameters()
    ctrl = CONTROLLER_PARAMETERS.build_from(params['controller'])
    plant = true_plant(PLANT_PARAMETERS.build_from(params['plant']))
    lam, gamma = np.asarray(ctrl.law.lam), np.asarray(ctrl.law.gamma)
    e_p = log.eta - log.eta_d
    e_p[:, 3] = (e_p[:, 3] + math.pi) % (2 * math.pi) - math.pi
    s = (log.eta_dot - log.eta_d_dot) + lam * e_p
    m = np.asarray(plant.mass)
    if plant.model == 'body':
        s = np.array([world_to_body(psi, v) for psi, v in zip(log.eta[:, 3], s)])
    err = log.theta_hat - np.asarray(log.theta_true)
    adapted = gamma > 0
    return 0.5 * np.sum(m * s * s, axis=1) + 0.5 * np.sum(err[:, adapted] ** 2 / gamma[adapted],
                                                          axis=1)


def run_case(case: Case) -> dict[str, Any]:
    t0 = time.perf_counter()
    try:
        log = run_offline(case.config)
    except (SimulationDiverged, OverflowError, FloatingPointError) as exc:
        return {'law': case.name, 'plant': case.config.plant, 'scenario': case.config.scenario,
                'disturbance': case.disturbance, 'duration_s': case.config.duration,
                'diverged': str(exc), 'bounded': False, 'wall_s': time.perf_counter() - t0}
    summary = summarize(log)
    t = log.t_ns / 1e9
    dt = float(t[1] - t[0])
    err = log.errors()
    tau = log.law_force() if log.law_frame == 'world' else log.tau_body
    late = t >= 50.0
    pos = np.linalg.norm(err[:, :3], axis=1)
    theta, true = log.theta_hat, np.asarray(log.theta_true)
    nonzero = true != 0          # relative errors only where the truth is not 0 (Yv)
    rel = np.abs(theta[-1][nonzero] - true[nonzero]) / np.abs(true[nonzero])
    names = [n for n, z in zip(log.names, nonzero) if z]
    # bounded: finite, the vehicle within 1 m, every estimate within 10 x its own scale
    # (|true|, or the mean |true| for a parameter whose truth is 0 or tiny)
    scale = np.maximum(np.abs(true), np.mean(np.abs(true))) if true.size else true
    bounded = bool(np.all(np.isfinite(theta)) and np.all(np.isfinite(tau)) and pos[-1] < 1.0
                   and (not true.size or np.all(np.abs(theta) <= 10 * scale)))
    v = lyapunov(log, case)
    v_growth = None if v is None else float(np.max(np.diff(v)) / v[0]) if v[0] > 0 else 0.0
    settle = summary['settle_time_s']
    row = {
        'law': case.name, 'plant': case.config.plant, 'scenario': case.config.scenario,
        'disturbance': case.disturbance, 'duration_s': case.config.duration,
        'settle_0.1_s': _worst(settle['0.1'], 'xyz'),
        'settle_0.01_s': _worst(settle['0.01'], 'xyz'),
        'rms_error_after_50s_m': float(np.sqrt(np.mean(pos[late] ** 2))) if late.any() else None,
        'max_error_after_50s_m': float(np.max(pos[late])) if late.any() else None,
        'peak_force_N': float(np.max(np.abs(tau[:, :3]))),
        'rms_force_N': float(np.sqrt(np.mean(np.sum(tau[:, :3] ** 2, axis=1)))),
        'control_energy_N2s': float(np.sum(tau[:, :3] ** 2) * dt),
        'max_force_beyond_limits_N': float(np.max(np.abs(log.tau_body) - np.asarray(LIMITS))),
        'param_error_max_rel': float(np.max(rel)) if rel.size else None,
        'params_within_5pct': [n for n, r in zip(names, rel) if r <= 0.05],
        'bounded': bounded,
        'lyapunov_max_step_growth_rel': v_growth,
        # beyond the O(dt^2) discretisation term (~100 dt^2 V(0) seen in
        # test_slotine_li_closed_loop.py)
        'lyapunov_increased': None if v_growth is None else v_growth > 100 * dt ** 2,
        'alpha_hat_final': summary['alpha_hat_final'], 'alpha_true': summary['alpha_true'],
        'wall_s': time.perf_counter() - t0,
    }
    if case.tags.get('identifiability'):
        row['excitation_share'] = excitation(case, log)
    return row


def excitation(case: Case, log) -> dict[str, float]:
    """Identifiability on the run's path: with the information matrix
    W = sum_k (Y_k S)^T (Y_k S) dt (S = each parameter's scale, |true| or the mean |true|),
    sqrt((W^-1)_ii) is the relative error of parameter i that 1 N of force error would
    leave; well below 0.05 means the path tells it apart from the others, large means it
    is unexcited or collinear (e.g. linear vs quadratic damping at near-constant speed)."""
    from auv_common.core.reference import ReferenceSample
    law = CONTROLLER_PARAMETERS.build_from(case.config.node_parameters()['controller']).law
    true = np.asarray(log.theta_true)
    scale = np.maximum(np.abs(true), np.mean(np.abs(true)))
    dt = float(log.t_ns[1] - log.t_ns[0]) / 1e9
    w = np.zeros((len(true), len(true)))
    for k in range(0, len(log.t_ns), 10):
        ref = ReferenceSample(log.eta_d[k], log.eta_d_dot[k], log.eta_d_ddot[k])
        y = law.evaluate(log.eta[k], log.eta_dot[k], ref, true).regressor * scale
        w += (y.T @ y) * (10 * dt)
    return {n: float(v) for n, v in zip(log.names, np.sqrt(np.diag(np.linalg.pinv(w))))}


def _worst(per_axis: dict, axes: str) -> float | None:
    vals = [per_axis[a] for a in ('x', 'y', 'z') if a[0] in axes]
    return None if any(v is None for v in vals) else max(vals)


def _f(v, fmt='{:.3g}') -> str:
    if v is None:
        return 'not settled'
    if isinstance(v, bool):
        return 'yes' if v else 'no'
    return fmt.format(v)


def markdown(rows: list[dict]) -> str:
    head = ('| scenario | plant | law / Gamma or mode | disturbance | settle 0.1 m, s | '
            'settle 1 cm, s | RMS err >50 s, mm | max err >50 s, mm | peak force, N | '
            'RMS force, N | energy, kN^2 s | worst est. error | bounded | V grew |')
    lines = [head, '|' + '---|' * 14]
    for r in rows:
        if 'diverged' in r:
            lines.append(f"| {r['scenario']} | {r['plant']} | {r['law']} | {r['disturbance']} | "
                         f"diverged: {r['diverged']} |" + ' |' * 9 + ' no | - |')
            continue
        lines.append('| ' + ' | '.join([
            r['scenario'], r['plant'], r['law'], r['disturbance'], _f(r['settle_0.1_s']),
            _f(r['settle_0.01_s']),
            _f(None if r['rms_error_after_50s_m'] is None else 1e3 * r['rms_error_after_50s_m']),
            _f(None if r['max_error_after_50s_m'] is None else 1e3 * r['max_error_after_50s_m']),
            _f(r['peak_force_N']), _f(r['rms_force_N']), _f(r['control_energy_N2s'] / 1e6),
            '-' if r['param_error_max_rel'] is None else f'{100 * r["param_error_max_rel"]:.0f} %',
            _f(r['bounded']),
            '-' if r['lyapunov_increased'] is None else _f(r['lyapunov_increased'])]) + ' |')
    return '\n'.join(lines)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument('--quick', action='store_true', help='short runs (minutes -> seconds)')
    p.add_argument('--jobs', type=int, default=2)
    p.add_argument('--doc', type=Path,
                   help='also write the tables between the matrix markers of this page')
    args = p.parse_args(argv)
    todo = cases(args.quick)
    with ProcessPoolExecutor(args.jobs) as pool:
        rows = list(pool.map(run_case, todo))
    RESULTS.mkdir(parents=True, exist_ok=True)
    (RESULTS / 'matrix.json').write_text(json.dumps(rows, indent=1))
    table = markdown(rows)
    ident = [r for r in rows if 'excitation_share' in r]
    notes = []
    for r in ident:
        rel = {n: abs(r['alpha_hat_final'][n] - r['alpha_true'][n]) / abs(r['alpha_true'][n])
               for n in r['alpha_true'] if r['alpha_true'][n]}
        notes.append(f'Identifiability on `excite` (slotine-li, body plant, noise-free, '
                     f'{r["duration_s"]:.0f} s):\n\n| parameter | relative error per N of force '
                     'error (identifiable if << 0.05) | estimate error at the end |\n'
                     '|---|---|---|\n' + '\n'.join(
                         f'| {n} | {v:.2g} | ' + (f'{100 * rel[n]:.1f} %' if n in rel else
                                                  f'{r["alpha_hat_final"][n]:.3g} (true 0)') + ' |'
                         for n, v in r['excitation_share'].items()))
    text = table + '\n\n' + '\n'.join(notes) + '\n'
    (RESULTS / 'matrix.md').write_text(text)
    print(text)
    if args.doc:
        write_between_markers(args.doc, 'matrix', text.rstrip('\n'))
    return 0


if __name__ == '__main__':
    sys.exit(main())
