"""The README's table "what the paper claims / what this implementation measures".

Runs Case 1 (circle, 700 s) and Case 2 (spiral, 1500 s) offline for both Gamma presets
and both plants, from the origin at rest with alpha_hat(0) = 0.5 alpha, prints a
Markdown table and writes the summaries as JSON. Rerun:  make paper-table
(the offline run equals the lockstep DDS run to 1e-9, test/test_dds_system.py).
``--readme README.md`` also puts the table between the README's paper-table markers.
"""
from __future__ import annotations

import argparse
import json
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from auv_bringup.offline import run_offline
from auv_bringup.scenario import SimConfig
from auv_common.core.metrics import summarize

README_START, README_END = '<!-- paper-table: make paper-table -->', '<!-- /paper-table -->'
CASES = [(scenario, duration, plant, gamma)
         for scenario, duration in (('paper-circle', 700.0), ('paper-spiral', 1500.0))
         for plant in ('paper', 'body') for gamma in ('paper', 'recommended')]


def run(case: tuple[str, float, str, str]) -> dict:
    scenario, duration, plant, gamma = case
    cfg = SimConfig(scenario=scenario, duration=duration, plant=plant, gamma=gamma,
                    start='origin', alpha0=0.5)
    summary = summarize(run_offline(cfg))
    summary['config'] = cfg.as_dict()
    return summary


def _fmt(v, scale=1.0, digits=3) -> str:
    return 'not settled' if v is None else f'{v * scale:.{digits}g}'


def table(results: list[dict]) -> str:
    head = ('| case | plant | Gamma | settle 0.1 m / 0.01 rad, s (x y z psi) '
            '| settle 1 cm / 1 mrad, s (x y z psi) | RMS error after 50 s, mm (x y z) '
            '| peak abs force, N (x y z) | force at 20 s, N (x y z) | final force, N (x y z) |')
    rows = [head, '|' + '---|' * 9]
    for r in results:
        c = r['config']
        st = ' '.join(_fmt(r['settle_time_s']['0.1'][a]) for a in 'x y z psi'.split())
        st2 = ' '.join(_fmt(r['settle_time_s']['0.01'][a]) for a in 'x y z psi'.split())
        rms = ' '.join(_fmt(r['rms_error_after_50s'][a], 1e3) for a in 'xyz')
        peak = ' '.join(_fmt(r['peak_abs_tau'][a]) for a in 'xyz')
        t20 = ' '.join(_fmt(r['tau_at_20s'][a]) for a in 'xyz')
        fin = ' '.join(_fmt(r['tau_final'][a]) for a in 'xyz')
        case = 'Case 1 circle' if c['scenario'] == 'paper-circle' else 'Case 2 spiral'
        rows.append(f'| {case} | {c["plant"]} | {c["gamma"]} | {st} | {st2} | {rms} | {peak} '
                    f'| {t20} | {fin} |')
    return '\n'.join(rows)


def write_readme(readme: Path, text: str) -> None:
    """Replace what stands between the paper-table markers of ``readme`` by ``text``."""
    page = readme.read_text()
    start, end = page.find(README_START), page.find(README_END)
    if start < 0 or end < start:
        raise SystemExit(f'paper_table: error: {readme} has no {README_START} ... '
                         f'{README_END} block')
    readme.write_text(page[:start + len(README_START)] + '\n' + text + '\n' + page[end:])


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument('--json', type=Path, default=Path('bench/results/paper_table.json'))
    p.add_argument('--jobs', type=int, default=2)
    p.add_argument('--readme', type=Path, help='also write the table into this README')
    args = p.parse_args(argv)
    with ProcessPoolExecutor(args.jobs) as pool:
        results = list(pool.map(run, CASES))
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(results, indent=1))
    text = table(results)
    print(text)
    print('\n(alpha_hat final, d33: ' + ', '.join(
        f'{r["config"]["scenario"]}/{r["config"]["plant"]}/{r["config"]["gamma"]}: '
        f'{r["alpha_hat_final"]["d33"]:.4g}' for r in results) + '; true 225.76)')
    if args.readme:
        write_readme(args.readme, text)
    return 0


if __name__ == '__main__':
    sys.exit(main())
