"""DIR/report.md: a sweep's tables and figures, from its runs.

Tracking error: the RMS of the position error after 50 s (the norm of the summary's
``rms_error_after_50s`` x, y, z; mm) and of the yaw error (mrad). Tables: that error
against each factor (a grid option by value, a drawn number in bins of equal counts),
its distribution over the samples of each grid point, the worst runs with the command
that reproduces each, the failed runs by reason. Figures (matplotlib, optional) beside
it in DIR/figures/.
"""
from __future__ import annotations

import heapq
import math
import shlex
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable

import numpy as np

from .spec import SweepSpec
from .store import REPORT_FILE, RESULTS_FILE, RUNS_FILE

WORST = 10               # worst runs listed
BINS = 5                 # bins of a drawn number
GRID_ROWS = 40           # grid points listed in the distribution table
ERRORS = 10              # distinct failure reasons listed
FIGURES = 'figures'


@dataclass
class Runs:
    """What the report needs of each recorded run, in id order (a few numbers per run:
    the argv only of the worst runs and of the first failure of each reason)."""

    ids: list[int] = field(default_factory=list)
    values: list[dict[str, Any]] = field(default_factory=list)     # the factors' values
    position_mm: list[float] = field(default_factory=list)         # nan: failed or short
    yaw_mrad: list[float] = field(default_factory=list)
    argv: dict[int, list[str]] = field(default_factory=dict)
    errors: dict[str, list[int]] = field(default_factory=dict)     # reason -> run ids
    failed: set[int] = field(default_factory=set)
    _worst: list[tuple[float, int]] = field(default_factory=list)  # min-heap of WORST

    def add(self, values: dict[str, Any], rec: dict[str, Any]) -> None:
        run_id = rec['id']
        self.ids.append(run_id)
        self.values.append(values)
        rms = (rec['summary'] or {}).get('rms_error_after_50s') or {}
        xyz = [rms.get(a) for a in ('x', 'y', 'z')]
        position = 1e3 * math.hypot(*xyz) if None not in xyz else math.nan
        self.position_mm.append(position)
        psi = rms.get('psi')
        self.yaw_mrad.append(1e3 * psi if psi is not None else math.nan)
        if rec['error'] is not None:
            same = self.errors.setdefault(rec['error'], [])
            if not same:
                self.argv[run_id] = rec['argv']
            same.append(run_id)
            self.failed.add(run_id)
        elif math.isfinite(position):
            self.argv[run_id] = rec['argv']
            if len(self._worst) < WORST:
                heapq.heappush(self._worst, (position, run_id))
                return
            _, out = heapq.heappushpop(self._worst, (position, run_id))
            del self.argv[out]


def collect(pairs: Iterable[tuple[dict[str, Any], dict[str, Any]]]) -> Runs:
    runs = Runs()
    for values, rec in pairs:
        runs.add(values, rec)
    return runs


def _g(v: float) -> str:
    return '-' if v is None or not math.isfinite(v) else f'{v:.3g}'


def _cell(text: str) -> str:
    return str(text).replace('|', '\\|').replace('\n', ' ')


def _label(value: Any) -> str:
    if isinstance(value, list):
        return ','.join(map(_label, value))
    return repr(value) if isinstance(value, float) else str(value)


def _table(head: list[str], rows: list[list[str]]) -> list[str]:
    return ['| ' + ' | '.join(head) + ' |', '|' + '---|' * len(head),
            *('| ' + ' | '.join(_cell(c) for c in r) + ' |' for r in rows)]


def _stats(values: np.ndarray) -> list[str]:
    """median, 90 %, max of the finite values."""
    v = values[np.isfinite(values)]
    if not v.size:
        return ['-', '-', '-']
    return [_g(float(np.median(v))), _g(float(np.percentile(v, 90))), _g(float(v.max()))]


def _command(argv: list[str]) -> str:
    return f'`auv-sim {shlex.join(argv)}`'


def factor_groups(spec: SweepSpec, name: str, runs: Runs) -> list[tuple[str, np.ndarray]]:
    """(label, indices of runs) per value of a factor: a grid option's or a choice's
    values in the spec's order, a drawn number (a list: its norm) in bins of equal
    counts."""
    got = [v.get(name) for v in runs.values]
    if name in spec.grid or spec.vary[name].distribution == 'choice':
        values = spec.grid[name] if name in spec.grid else list(spec.vary[name].args)
        labels = list(dict.fromkeys(_label(v) for v in values))
        where = np.array([_label(v) for v in got], dtype=object)
        return [(label, np.flatnonzero(where == label)) for label in labels]
    x = np.array([float(np.linalg.norm(v)) for v in got])
    edges = np.unique(np.quantile(x, np.linspace(0.0, 1.0, BINS + 1))) if x.size else []
    out = []
    for i, (lo, hi) in enumerate(zip(edges[:-1], edges[1:])):
        inside = (x >= lo) & ((x <= hi) if i == len(edges) - 2 else (x < hi))
        out.append((f'{lo:.3g} to {hi:.3g}', np.flatnonzero(inside)))
    return out


def write_report(directory: Path, spec: SweepSpec, spec_name: str, runs: Runs) -> Path:
    """DIR/report.md (and DIR/figures/*.png where matplotlib is installed)."""
    position, yaw = np.array(runs.position_mm), np.array(runs.yaw_mrad)
    failed = runs.failed
    done = len(runs.ids) - len(failed)
    plt = _pyplot()
    figures = directory / FIGURES
    lines = [f'# Sweep {spec_name}', '',
             *_table(['runs', 'done', 'failed', 'not run yet', 'grid points',
                      'samples per point', 'seed'],
                     [[str(len(spec)), str(done), str(len(failed)),
                       str(len(spec) - len(runs.ids)), str(spec.grid_points), str(spec.n),
                       str(spec.seed)]]), '',
             f'From `{RUNS_FILE}`; every run\'s options and numbers are in `{RESULTS_FILE}`. '
             'Tracking error: RMS after 50 s of the position error (norm of x, y, z; mm) '
             'and of the yaw error (mrad), as in each run\'s summary.', '']
    if len(spec) > len(runs.ids):
        lines += ['Runs are missing: run the same auv-sweep command again to run them '
                  '(it keeps every finished run).', '']
    if done and not np.isfinite(position).any():
        lines += ['No run lasts beyond 50 s: give `duration` above 50 for a tracking error.',
                  '']
    if plt is None:
        lines += ['Figures: matplotlib is not installed here. `pip install matplotlib`, '
                  'then run the same auv-sweep command again: it runs nothing new and '
                  'draws them.', '']
    head = ['runs', 'failed', 'position RMS mm: median', '90 %', 'max',
            'yaw RMS mrad: median']
    for name in spec.factors:
        draw = spec.vary.get(name)
        how = ('grid' if draw is None else
               f'drawn: {draw.distribution} [{", ".join(map(_label, draw.args))}]')
        rows = []
        for label, idx in factor_groups(spec, name, runs):
            fails = sum(runs.ids[i] in failed for i in idx)
            rows.append([label, str(len(idx)), str(fails), *_stats(position[idx]),
                         _stats(yaw[idx])[0]])
        lines += [f'## Tracking error against {name} ({how})', '',
                  *_table([name, *head], rows), '']
        if plt is not None and rows:
            lines += [_factor_figure(plt, figures, spec, name, runs, position), '']
    if spec.n > 1:
        lines += _distributions(spec, runs, position, head)
        if plt is not None:
            lines += [_distribution_figure(plt, figures, spec, runs, position), '']
    lines += _worst(spec, runs, position, yaw)
    lines += _failures(runs)
    path = directory / REPORT_FILE
    path.write_text('\n'.join(lines).rstrip() + '\n')
    return path


def _point_label(spec: SweepSpec, values: dict[str, Any]) -> str:
    return ', '.join(f'{k}={_label(values[k])}' for k in spec.grid) or 'all runs'


def _distributions(spec: SweepSpec, runs: Runs, position: np.ndarray, head: list[str]
                   ) -> list[str]:
    points: dict[int, list[int]] = {}
    for i, run_id in enumerate(runs.ids):
        points.setdefault(run_id // spec.n, []).append(i)
    rows = []
    for point, idx in points.items():
        values = position[idx]
        v = values[np.isfinite(values)]
        spread = (f'{np.percentile(v, 10):.3g} to {np.percentile(v, 90):.3g}' if v.size
                  else '-')
        rows.append((float(np.median(v)) if v.size else -1.0, [
            _point_label(spec, runs.values[idx[0]]), str(len(idx)),
            str(sum(runs.ids[i] in runs.failed for i in idx)), *_stats(values)[:1], spread,
            _stats(values)[2]]))
    shown = rows if len(rows) <= GRID_ROWS else sorted(rows, key=lambda r: -r[0])[:GRID_ROWS]
    note = ('' if len(rows) <= GRID_ROWS else
            f' The {GRID_ROWS} grid points of largest median of {len(rows)}; the others are '
            f'in `{RESULTS_FILE}`.')
    return [f'## Distribution over the {spec.n} samples of each grid point', '',
            *_table(['grid point', 'runs', 'failed', 'position RMS mm: median',
                     '10 % to 90 %', 'max'], [r for _, r in shown]), '',
            f'Drawn per run: {", ".join(spec.vary) or "the seed only"}.{note}', '']


def _worst(spec: SweepSpec, runs: Runs, position: np.ndarray, yaw: np.ndarray) -> list[str]:
    order = [i for i in np.argsort(-np.nan_to_num(position, nan=-1.0))
             if np.isfinite(position[i])][:WORST]
    if not order:
        return []
    rows = [[str(runs.ids[i]), _g(position[i]), _g(yaw[i]),
             ', '.join(f'{k}={_label(runs.values[i].get(k))}' for k in spec.factors) or '-',
             _command(runs.argv[runs.ids[i]])] for i in order]
    return [f'## The {len(rows)} worst runs', '',
            *_table(['run', 'position RMS mm', 'yaw RMS mrad', 'factors',
                     'to run it alone'], rows), '']


def _failures(runs: Runs) -> list[str]:
    if not runs.errors:
        return []
    ranked = sorted(runs.errors.items(), key=lambda e: -len(e[1]))
    rows = [[reason, str(len(ids)), str(ids[0]), _command(runs.argv[ids[0]])]
            for reason, ids in ranked[:ERRORS]]
    more = (f'{len(ranked) - ERRORS} more reasons in `{RESULTS_FILE}` (column error).'
            if len(ranked) > ERRORS else '')
    return [f'## Failed runs ({sum(map(len, runs.errors.values()))})', '',
            *_table(['reason', 'runs', 'first run', 'to run it alone'], rows), '', more]


# --- figures -------------------------------------------------------------------------------
def _pyplot() -> Any:
    try:
        import matplotlib
        matplotlib.use('Agg')
        import matplotlib.pyplot as plt
    except ImportError:
        return None
    return plt


def _save(plt: Any, fig: Any, figures: Path, name: str) -> str:
    figures.mkdir(exist_ok=True)
    fig.tight_layout()
    fig.savefig(figures / name, dpi=100)
    plt.close(fig)
    return f'![{name}]({FIGURES}/{name})'


def _factor_figure(plt: Any, figures: Path, spec: SweepSpec, name: str, runs: Runs,
                   position: np.ndarray) -> str:
    fig, ax = plt.subplots(figsize=(7, 4))
    numeric = name in spec.vary and spec.vary[name].distribution != 'choice'
    if numeric:
        x = np.array([float(np.linalg.norm(v.get(name))) for v in runs.values])
        ax.plot(x, position, '.', alpha=0.6)
        ax.set_xlabel(name if not isinstance(runs.values[0].get(name), list)
                      else f'|{name}|')
    else:
        groups = factor_groups(spec, name, runs)
        data = [position[idx][np.isfinite(position[idx])] for _, idx in groups]
        ax.boxplot(data, tick_labels=[label for label, _ in groups])
        ax.set_xlabel(name)
    ax.set_ylabel('position RMS after 50 s, mm')
    ax.grid(True, alpha=0.3)
    return _save(plt, fig, figures, f'rms-vs-{name}.png')


def _distribution_figure(plt: Any, figures: Path, spec: SweepSpec, runs: Runs,
                         position: np.ndarray) -> str:
    fig, ax = plt.subplots(figsize=(7, 4))
    finite = np.isfinite(position)
    points = sorted({run_id // spec.n for run_id in runs.ids})
    if 1 < len(points) <= 6:
        point_of = np.array([run_id // spec.n for run_id in runs.ids])
        for p in points:
            idx = np.flatnonzero((point_of == p) & finite)
            if idx.size:
                ax.hist(position[idx], bins=20, histtype='step',
                        label=_point_label(spec, runs.values[idx[0]]))
        ax.legend(fontsize=7)
    else:
        ax.hist(position[finite], bins=30)
    ax.set_xlabel('position RMS after 50 s, mm')
    ax.set_ylabel('runs')
    ax.grid(True, alpha=0.3)
    return _save(plt, fig, figures, 'rms-distribution.png')
