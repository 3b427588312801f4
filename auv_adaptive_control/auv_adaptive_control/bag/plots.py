"""PNG figures of a recorded run, laid out as the paper's Figs. 3-14, and of a controller rerun.

matplotlib is an optional extra (``pip install 'auv_adaptive_control[plots]'``): it is
imported only when a figure is drawn, with the non-interactive Agg backend, so the bag
tools work on a headless vehicle computer without it. ``MissingMatplotlib`` says how to
get it.
"""
from __future__ import annotations

from pathlib import Path
from typing import Any, Sequence

import numpy as np

from ..metrics import AXES
from .analysis import RunData

INSTALL_HINT = ("figures need matplotlib: pip install 'auv_adaptive_control[plots]' "
                "(or pip install matplotlib)")
# the paper's figure numbers: Case 1 (circle) is Figs. 3-8, Case 2 (spiral) Figs. 9-14
FIRST_FIGURE = {'paper-circle': 3, 'paper-spiral': 9}
GROUPS = ('path', 'positions', 'velocities', 'position_errors', 'velocity_errors', 'forces')
CASE = {'paper-circle': 'Case 1, circle', 'paper-spiral': 'Case 2, spiral'}
POSE_UNITS = ('m', 'm', 'm', 'rad')
RATE_UNITS = ('m/s', 'm/s', 'm/s', 'rad/s')
FORCE_LABELS = ('X (N)', 'Y (N)', 'Z (N)', 'N (N m)')
EPOCH_STAMP_NS = 10**18      # stamps beyond this (2001) are wall-clock time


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


def _time_series(plt: Any, t: np.ndarray, series: Sequence[tuple[np.ndarray, str, str]],
                 labels: Sequence[str], title: str, ncols: int = 1) -> Any:
    """One subplot per column of the arrays in ``series`` ((values, legend, style))."""
    n = len(labels)
    nrows = -(-n // ncols)
    fig, axes = plt.subplots(nrows, ncols, sharex=True, figsize=(8 if ncols == 1 else 11,
                                                                   1.9 * nrows + 1.0),
                             squeeze=False)
    flat = axes.ravel()
    for i, label in enumerate(labels):
        ax = flat[i]
        for values, legend, style in series:
            ax.plot(t, values[:, i], style, label=legend, linewidth=1.0)
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.3)
    for ax in flat[n:]:
        ax.set_visible(False)
    for ax in axes[-1]:
        ax.set_xlabel('t (s)')
    if len(series) > 1:
        flat[0].legend(loc='best', fontsize='small')
    fig.suptitle(title)
    fig.tight_layout()
    return fig


def _path_figure(plt: Any, data: RunData, title: str) -> Any:
    eta, eta_d = data.log.eta, data.log.eta_d
    fig = plt.figure(figsize=(11, 5))
    ax3 = fig.add_subplot(1, 2, 1, projection='3d')
    ax3.plot(eta_d[:, 0], eta_d[:, 1], eta_d[:, 2], 'r--', label='desired', linewidth=1.0)
    ax3.plot(eta[:, 0], eta[:, 1], eta[:, 2], 'b-', label='actual', linewidth=1.0)
    ax3.set_xlabel('x (m, north)')
    ax3.set_ylabel('y (m, east)')
    ax3.set_zlabel('z (m, down)')
    ax3.invert_zaxis()                  # NED: depth increases downwards
    ax3.legend(loc='best', fontsize='small')
    ax2 = fig.add_subplot(1, 2, 2)
    ax2.plot(eta_d[:, 0], eta_d[:, 1], 'r--', label='desired', linewidth=1.0)
    ax2.plot(eta[:, 0], eta[:, 1], 'b-', label='actual', linewidth=1.0)
    ax2.plot(eta[:1, 0], eta[:1, 1], 'ko', label='start')
    ax2.set_xlabel('x (m, north)')
    ax2.set_ylabel('y (m, east)')
    ax2.set_aspect('equal', adjustable='datalim')
    ax2.grid(True, alpha=0.3)
    ax2.legend(loc='best', fontsize='small')
    fig.suptitle(title)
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
    pose_labels = [f'{a} ({u})' for a, u in zip(AXES, POSE_UNITS)]
    rate_labels = [f"{a}' ({u})" for a, u in zip(AXES, RATE_UNITS)]
    error_rates = data.eta_dot - data.eta_d_dot
    frame = 'world' if log.law_frame == 'world' else 'body'
    figures = {
        'path': _path_figure(plt, data, _title(scenario, 'path',
                                               'path in 3-D and in the horizontal plane')),
        'positions': _time_series(
            plt, t, [(log.eta_d, 'desired', 'r--'), (log.eta, 'actual', 'b-')], pose_labels,
            _title(scenario, 'positions', 'positions and heading against the desired ones')),
        'velocities': _time_series(
            plt, t, [(data.eta_d_dot, 'desired', 'r--'), (data.eta_dot, 'actual', 'b-')],
            rate_labels, _title(scenario, 'velocities',
                                'velocities (world frame) against the desired ones')),
        'position_errors': _time_series(
            plt, t, [(log.errors(), 'error', 'b-')],
            [f'e_{a} ({u})' for a, u in zip(AXES, POSE_UNITS)],
            _title(scenario, 'position_errors', 'position and heading errors')),
        'velocity_errors': _time_series(
            plt, t, [(error_rates, 'error', 'b-')],
            [f"e_{a}' ({u})" for a, u in zip(AXES, RATE_UNITS)],
            _title(scenario, 'velocity_errors', 'velocity errors')),
        'forces': _time_series(
            plt, t, [(log.law_force(), 'tau', 'b-')], FORCE_LABELS,
            _title(scenario, 'forces', f'forces and yaw moment of the law ({frame} frame)')),
    }
    truth = np.broadcast_to(np.asarray(log.theta_true, dtype=float), log.theta_hat.shape)
    figures['estimates'] = _time_series(
        plt, t, [(truth, 'true', 'r--'), (log.theta_hat, 'estimate', 'b-')],
        list(log.names), 'parameter estimates alpha_hat against the true values', ncols=2)
    written = []
    for group, fig in figures.items():
        path = out_dir / names[group]
        fig.savefig(path, dpi=110)
        plt.close(fig)
        written.append(path)
    return written


def rerun_figure(t_ns: np.ndarray, recorded: np.ndarray, rerun: np.ndarray, path: Path,
                 title: str) -> Path:
    """Recorded against rerun body-frame commands, one subplot per axis, to ``path``."""
    plt = _pyplot()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig = _time_series(plt, _seconds(t_ns), [(recorded, 'recorded', 'b-'), (rerun, 'rerun', 'r--')],
                       FORCE_LABELS, title)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


__all__ = ['INSTALL_HINT', 'MissingMatplotlib', 'figure_files', 'rerun_figure', 'run_figures']
