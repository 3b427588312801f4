"""PNG figures of a recorded run, laid out as the paper's Figs. 3-14, and of a controller rerun.

matplotlib is an optional extra (``pip install 'auv_bag[plots]'``): it is
imported only when a figure is drawn, with the non-interactive Agg backend, so the bag
tools work on a headless vehicle computer without it. ``MissingMatplotlib`` says how to
get it.
"""
from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from auv_common.core.metrics import AXES, RMS_AFTER_S, SETTLE_THRESHOLDS, summarize

from .analysis import RunData, config_of
from .reader import EPOCH_STAMP_NS

INSTALL_HINT = ("figures need matplotlib: pip install 'auv_bag[plots]' "
                "(or pip install matplotlib)")
# the paper's figure numbers: Case 1 (circle) is Figs. 3-8, Case 2 (spiral) Figs. 9-14
FIRST_FIGURE = {'paper-circle': 3, 'paper-spiral': 9}
GROUPS = ('path', 'positions', 'velocities', 'position_errors', 'velocity_errors', 'forces')
CASE = {'paper-circle': 'Case 1, circle', 'paper-spiral': 'Case 2, spiral'}
# the steady-state panels start where the summary's "after 50 s" figures start
STEADY_AFTER_S = RMS_AFTER_S
# the settle panel: the paper's settle claims are about the first 50 s
EARLY_S = RMS_AFTER_S
# desired under actual: a wide translucent dashed line stays visible where they coincide
DESIRED_STYLE = {'color': 'tab:red', 'linestyle': '--', 'linewidth': 2.4, 'alpha': 0.55}
ACTUAL_STYLE = {'color': 'tab:blue', 'linestyle': '-', 'linewidth': 1.0}
TRUE_STYLE = {'color': 'tab:red', 'linestyle': '--', 'linewidth': 1.6, 'alpha': 0.8}
RERUN_STYLE = {'color': 'tab:orange', 'linestyle': '--', 'linewidth': 1.4}
DIFFERENCE_STYLE = {'color': 'tab:purple', 'linestyle': '-', 'linewidth': 1.0}
# units of the estimates: masses, linear damping (force per speed), quadratic damping
# (force per speed squared: kg/m; yaw moment per rate squared: kg m^2)
PARAMETER_UNITS = {'m11': 'kg', 'm22': 'kg', 'm33': 'kg', 'm44': 'kg m^2',
                   'd11': 'kg/m', 'd22': 'kg/m', 'd33': 'kg/m', 'd44': 'kg m^2',
                   'Xu': 'kg/s', 'Yv': 'kg/s', 'Zw': 'kg/s', 'Nr': 'kg m^2/s',
                   'Xuu': 'kg/m', 'Yvv': 'kg/m', 'Zww': 'kg/m', 'Nrr': 'kg m^2'}


@dataclass(frozen=True)
class Axis:
    """One quantity of a figure: its label and unit, and how its steady-state panel shows
    it: unit and scale (errors in mm where the start is in metres), the smallest range of
    its y axis (numerical noise on a constant is not magnified into a pattern), and
    whether zero stays in view (a force that does not go to zero is seen not to)."""

    label: str
    unit: str
    steady_unit: str | None = None
    steady_scale: float = 1.0
    min_span: float = 0.0
    include_zero: bool = False

    def text(self, steady: bool = False) -> str:
        unit = self.steady_unit if steady and self.steady_unit else self.unit
        return f'{self.label} ({unit})'

    def steady_limits(self, values: np.ndarray) -> tuple[float, float]:
        finite = values[np.isfinite(values)]
        low, high = (float(finite.min()), float(finite.max())) if finite.size else (0.0, 0.0)
        if self.include_zero:
            low, high = min(low, 0.0), max(high, 0.0)
        if high - low < self.min_span:
            middle = (high + low) / 2
            low, high = middle - self.min_span / 2, middle + self.min_span / 2
        margin = 0.05 * (high - low)
        return low - margin, high + margin


@dataclass(frozen=True)
class Series:
    values: np.ndarray                  # (N, number of axes)
    legend: str
    style: Mapping[str, Any]


def _axes(names: Sequence[str], units: Sequence[str]) -> list[Axis]:
    return [Axis(n, u) for n, u in zip(names, units)]


def _error_axes(names: Sequence[str], units: Sequence[str],
                steady_units: Sequence[str]) -> list[Axis]:
    return [Axis(n, u, su, 1e3, min_span=1.0) for n, u, su in zip(names, units, steady_units)]


POSES = _axes(AXES, ('m', 'm', 'm', 'rad'))
RATES = _axes([f"{a}'" for a in AXES], ('m/s', 'm/s', 'm/s', 'rad/s'))
POSE_ERRORS = _error_axes([f'e_{a}' for a in AXES], ('m', 'm', 'm', 'rad'),
                          ('mm', 'mm', 'mm', 'mrad'))
RATE_ERRORS = _error_axes([f"e_{a}'" for a in AXES], ('m/s', 'm/s', 'm/s', 'rad/s'),
                          ('mm/s', 'mm/s', 'mm/s', 'mrad/s'))
FORCE_NAMES = ('X', 'Y', 'Z', 'N')
FORCE_UNITS = ('N', 'N', 'N', 'N m')
FORCES = _axes(FORCE_NAMES, FORCE_UNITS)


def force_axes(frame: str) -> list[Axis]:
    """The law's force and moment in ``frame``; the steady panel keeps zero in view and
    at least 1 N (N m) of range."""
    return [Axis(f'{n}, {frame} frame', u, min_span=1.0, include_zero=True)
            for n, u in zip(FORCE_NAMES, FORCE_UNITS)]


class MissingMatplotlib(ImportError):
    """matplotlib is not installed; ``str()`` is the one line telling how to install it."""


def _pyplot() -> Any:
    try:
        import matplotlib
    except ImportError:
        raise MissingMatplotlib(INSTALL_HINT) from None
    matplotlib.use('Agg', force=True)       # files only: no display on a vehicle or in CI
    import matplotlib.pyplot as plt
    return plt


def figure_files(scenario: str) -> dict[str, str]:
    """Group -> PNG file name: ``fig03_path.png``... for the paper's scenarios (numbered as
    in the paper), ``path.png``... for any other run, plus ``estimates.png``."""
    first = FIRST_FIGURE.get(scenario)
    names = {g: (f'fig{first + i:02d}_{g}.png' if first else f'{g}.png')
             for i, g in enumerate(GROUPS)}
    names['estimates'] = 'estimates.png'
    return names


def _title(scenario: str, group: str, text: str) -> str:
    first = FIRST_FIGURE.get(scenario)
    if first is None or group not in GROUPS:
        return text
    return f'Fig. {first + GROUPS.index(group)} ({CASE[scenario]}): {text}'


def run_label(data: RunData) -> str:
    """Which law drove which plant, and the frame of the law's force: the line under
    every figure's title."""
    config = config_of(data.metadata)
    controller = json.loads(data.metadata.get('auv_node_parameters', {}).get('controller', '{}')
                            or '{}')
    law = config.get('law') or controller.get('law') or 'unknown'
    gamma = config.get('gamma') or controller.get('gamma_preset')
    plant = config.get('plant')
    return (f'law {law}' + (f' (Gamma {gamma})' if gamma else '') + ', '
            + (f'{plant} plant' if plant else 'recorded vehicle')
            + f'; law force in the {data.log.law_frame} frame')


def _steady_start(t: np.ndarray) -> float | None:
    """Where the steady-state panels begin: after 50 s, or after the first half of a run
    too short for that; None for a run without samples after it."""
    if len(t) < 4:
        return None
    start = STEADY_AFTER_S if t[-1] > 2 * STEADY_AFTER_S else t[-1] / 2
    return start if np.count_nonzero(t >= start) >= 2 else None


@dataclass(frozen=True)
class SettleBounds:
    """The 0-50 s panel of the position errors: each axis's settle bounds (in the
    steady-state unit) and the times the error last left them."""

    bounds: Sequence[tuple[float, float]]          # per axis (wide, narrow)
    settled: Sequence[tuple[float | None, float | None]]


def _settle_bounds(data: RunData) -> SettleBounds:
    summary = summarize(data.log)
    labels = list(SETTLE_THRESHOLDS)
    bounds = [tuple(SETTLE_THRESHOLDS[label][i] * 1e3 for label in labels)
              for i in range(len(AXES))]
    settled = [tuple(summary['settle_time_s'][label][a] for label in labels) for a in AXES]
    return SettleBounds(bounds, settled)


def _columns(t: np.ndarray, steady: bool, early: SettleBounds | None
             ) -> list[tuple[str, np.ndarray | None]]:
    """(title, samples shown or None for all) of each column: the whole run, the first
    EARLY_S with the settle bounds, after the steady-state start at its own scale."""
    cols: list[tuple[str, np.ndarray | None]] = [('whole run', None)]
    if early is not None and len(t) >= 2:
        end = min(EARLY_S, float(t[-1]))
        cols.append((f'first {end:g} s: settle bounds dashed (0.1 m, 0.01 rad) and dotted '
                     '(1 cm, 1 mrad)', t <= end))
    start = _steady_start(t) if steady else None
    if start is not None:
        cols.append((f'after {start:g} s (shaded on the left), at its own scale', t >= start))
    return cols


def _draw_bounds(ax: Any, bounds: tuple[float, float],
                 settled: tuple[float | None, float | None]) -> None:
    for bound, style, when in zip(bounds, ('--', ':'), settled):
        for sign in (1, -1):
            ax.axhline(sign * bound, color='tab:green', linestyle=style, linewidth=1.0)
        if when:
            ax.axvline(when, color='tab:green', linestyle=style, linewidth=0.8)
    ax.set_ylim(-2 * bounds[0], 2 * bounds[0])


def _time_series(plt: Any, t: np.ndarray, series: Sequence[Series], axes: Sequence[Axis],
                 title: str, subtitle: str, steady: bool = False, ncols: int = 1,
                 early: SettleBounds | None = None) -> Any:
    """One subplot per axis (the columns of each series' values); with ``steady``, a
    column with the same quantities after STEADY_AFTER_S at their own scale; with
    ``early``, one of the first EARLY_S with the settle bounds, in between."""
    columns = _columns(t, steady, early)
    n = len(axes)
    cols = len(columns) if len(columns) > 1 else ncols
    nrows = n if len(columns) > 1 else -(-n // ncols)
    fig, grid = plt.subplots(nrows, cols, figsize=({1: 8, 2: 11.5}.get(cols, 15.5),
                                                   1.9 * nrows + 1.3),
                             squeeze=False, sharex='col')
    # (matplotlib axes, index of the quantity, samples shown or None: the whole run)
    if len(columns) == 1:
        panels = [(grid.ravel()[i], i, None, 0) for i in range(n)]
        for ax in grid.ravel()[n:]:
            ax.set_visible(False)
    else:
        panels = [(grid[i, c], i, shown, c) for c, (_title, shown) in enumerate(columns)
                  for i in range(n)]
    steady_at = _steady_start(t) if steady else None
    for ax, i, shown, c in panels:
        spec = axes[i]
        scaled = shown is not None
        for s in series:
            if scaled:
                ax.plot(t[shown], s.values[shown, i] * spec.steady_scale, label=s.legend,
                        **s.style)
            else:
                ax.plot(t, s.values[:, i], label=s.legend, **s.style)
        if scaled and early is not None and c == 1:
            _draw_bounds(ax, early.bounds[i], early.settled[i])
        elif scaled:
            ax.set_ylim(*spec.steady_limits(np.concatenate(
                [s.values[shown, i] * spec.steady_scale for s in series])))
            ax.ticklabel_format(axis='y', useOffset=False)
        elif steady_at is not None:
            ax.axvspan(steady_at, t[-1], color='0.92', zorder=0)   # what the right panel shows
        ax.set_ylabel(spec.text(scaled))
        ax.grid(True, alpha=0.3)
    for ax in grid[-1]:
        ax.set_xlabel('t (s)')
    if len(columns) > 1:
        for c, (text, _shown) in enumerate(columns):
            grid[0, c].set_title(text, fontsize='medium')
    if len(series) > 1:
        grid[0, 0].legend(loc='best', fontsize='small')
    fig.suptitle(f'{title}\n{subtitle}')
    fig.tight_layout()
    return fig


def _path_figure(plt: Any, data: RunData, title: str, subtitle: str) -> Any:
    eta, eta_d = data.log.eta, data.log.eta_d
    fig = plt.figure(figsize=(11, 5.3))
    ax3 = fig.add_subplot(1, 2, 1, projection='3d')
    ax3.plot(eta_d[:, 0], eta_d[:, 1], eta_d[:, 2], label='desired', **DESIRED_STYLE)
    ax3.plot(eta[:, 0], eta[:, 1], eta[:, 2], label='actual', **ACTUAL_STYLE)
    ax3.set_xlabel('x (m, north)')
    ax3.set_ylabel('y (m, east)')
    ax3.set_zlabel('z (m, down)')
    ax3.invert_zaxis()                  # NED: depth increases downwards
    ax3.legend(loc='best', fontsize='small')
    ax2 = fig.add_subplot(1, 2, 2)
    ax2.plot(eta_d[:, 0], eta_d[:, 1], label='desired', **DESIRED_STYLE)
    ax2.plot(eta[:, 0], eta[:, 1], label='actual', **ACTUAL_STYLE)
    ax2.plot(eta[:1, 0], eta[:1, 1], 'ko', label='start')
    ax2.set_xlabel('x (m, north)')
    ax2.set_ylabel('y (m, east)')
    ax2.set_aspect('equal', adjustable='datalim')
    ax2.grid(True, alpha=0.3)
    ax2.legend(loc='best', fontsize='small')
    fig.suptitle(f'{title}\n{subtitle}')
    fig.tight_layout()
    return fig


def _seconds(t_ns: np.ndarray) -> np.ndarray:
    """Simulation time as it is; wall-clock stamps (a vehicle log) from the first sample."""
    return (t_ns - t_ns[0]) / 1e9 if t_ns[0] > EPOCH_STAMP_NS else t_ns / 1e9


def run_figures(data: RunData, out_dir: Path) -> list[Path]:
    """Write the run's figures into ``out_dir`` (created); returns the files written."""
    plt = _pyplot()
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    log, scenario = data.log, data.scenario
    t = _seconds(log.t_ns)
    names = figure_files(scenario)
    label = run_label(data)
    frame = log.law_frame
    forces = force_axes(frame)

    def desired_actual(desired: np.ndarray, actual: np.ndarray) -> list[Series]:
        return [Series(desired, 'desired', DESIRED_STYLE), Series(actual, 'actual', ACTUAL_STYLE)]

    figures = {
        'path': _path_figure(plt, data, _title(scenario, 'path',
                                               'path in 3-D and in the horizontal plane'),
                             label),
        'positions': _time_series(
            plt, t, desired_actual(log.eta_d, log.eta), POSES,
            _title(scenario, 'positions', 'positions and heading against the desired ones'),
            label),
        'velocities': _time_series(
            plt, t, desired_actual(data.eta_d_dot, data.eta_dot), RATES,
            _title(scenario, 'velocities', 'velocities (world frame) against the desired ones'),
            label),
        'position_errors': _time_series(
            plt, t, [Series(log.errors(), 'error', ACTUAL_STYLE)], POSE_ERRORS,
            _title(scenario, 'position_errors', 'position and heading errors'), label,
            steady=True, early=_settle_bounds(data)),
        'velocity_errors': _time_series(
            plt, t, [Series(data.eta_dot - data.eta_d_dot, 'error', ACTUAL_STYLE)], RATE_ERRORS,
            _title(scenario, 'velocity_errors', 'velocity errors (world frame)'), label,
            steady=True),
        'forces': _time_series(
            plt, t, [Series(log.law_force(), 'tau', ACTUAL_STYLE)], forces,
            _title(scenario, 'forces', f'forces and yaw moment of the law ({frame} frame)'),
            label, steady=True),
    }
    truth = np.broadcast_to(np.asarray(log.theta_true, dtype=float), log.theta_hat.shape)
    figures['estimates'] = _time_series(
        plt, t, [Series(truth, 'true', TRUE_STYLE), Series(log.theta_hat, 'estimate',
                                                           ACTUAL_STYLE)],
        [Axis(n, PARAMETER_UNITS.get(n, '-')) for n in log.names],
        'parameter estimates against the true values', label, ncols=2)
    written = []
    for group, fig in figures.items():
        path = out_dir / names[group]
        fig.savefig(path, dpi=110)
        plt.close(fig)
        written.append(path)
    return written


def rerun_figure(t_ns: np.ndarray, recorded: np.ndarray, rerun: np.ndarray, path: Path,
                 title: str, subtitle: str = 'commands as published: body frame') -> Path:
    """Recorded against rerun body-frame commands, one row per axis, and their difference
    (recorded - rerun) beside them, to ``path``."""
    plt = _pyplot()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    t = _seconds(np.asarray(t_ns))
    recorded, rerun = np.asarray(recorded, dtype=float), np.asarray(rerun, dtype=float)
    fig, grid = plt.subplots(len(FORCES), 2, figsize=(11.5, 1.9 * len(FORCES) + 1.3),
                             squeeze=False, sharex=True)
    for i, spec in enumerate(FORCES):
        left, right = grid[i]
        left.plot(t, recorded[:, i], label='recorded', **ACTUAL_STYLE)
        left.plot(t, rerun[:, i], label='rerun', **RERUN_STYLE)
        left.set_ylabel(spec.text())
        right.plot(t, recorded[:, i] - rerun[:, i], label='recorded - rerun',
                   **DIFFERENCE_STYLE)
        right.set_ylabel(f'{spec.label} difference ({spec.unit})')
        for ax in (left, right):
            ax.grid(True, alpha=0.3)
    grid[0, 0].set_title('recorded and rerun', fontsize='medium')
    grid[0, 1].set_title('difference, recorded - rerun', fontsize='medium')
    grid[0, 0].legend(loc='best', fontsize='small')
    for ax in grid[-1]:
        ax.set_xlabel('t (s)')
    fig.suptitle(f'{title}\n{subtitle}')
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


__all__ = ['INSTALL_HINT', 'MissingMatplotlib', 'figure_files', 'rerun_figure', 'run_figures',
           'run_label']
