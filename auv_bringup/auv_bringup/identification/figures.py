"""Figures of an identification (matplotlib, optional as for every figure of the bag
tools): the measured body velocities against the identified model's simulation over the
held-out data, and the residuals of the fitted equations per axis."""
from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from auv_bag.plots import INSTALL_HINT, MissingMatplotlib

from .identify import Identification
from .model import AXES, VELOCITIES

VELOCITY_UNITS = ('m/s', 'm/s', 'm/s', 'rad/s')
FORCE_UNITS = ('N', 'N', 'N', 'N m')


def _pyplot() -> Any:
    try:
        import matplotlib
    except ImportError:
        raise MissingMatplotlib(INSTALL_HINT) from None
    matplotlib.use('Agg', force=True)
    import matplotlib.pyplot as plt
    return plt


def identification_figures(result: Identification, out_dir: Path, title: str) -> list[Path]:
    """``velocities.png`` (held-out data, when there is some) and ``residuals.png`` in
    ``out_dir`` (created)."""
    plt = _pyplot()
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    written = []
    v = result.validation
    if len(v.t):
        fig, axes = plt.subplots(4, 1, figsize=(10, 8.5), sharex=True)
        for i, ax in enumerate(axes):
            ax.plot(v.t, v.measured[:, i], color='tab:blue', linewidth=1.0, label='measured')
            ax.plot(v.t, v.simulated[:, i], color='tab:orange', linestyle='--',
                    linewidth=1.2, label='identified model')
            fit = v.fit_percent[VELOCITIES[i]]
            ax.set_ylabel(f'{VELOCITIES[i]} ({VELOCITY_UNITS[i]})')
            ax.set_title(f'fit {fit:.1f} %' if fit is not None else 'fit -',
                         fontsize='small', loc='right')
            ax.grid(True, alpha=0.3)
        axes[0].legend(loc='upper left', fontsize='small')
        axes[-1].set_xlabel('t (s)')
        fig.suptitle(f'{title}\nheld-out data: measured and simulated body velocities')
        fig.tight_layout()
        written.append(_save(plt, fig, out_dir / 'velocities.png'))
    fig, grid = plt.subplots(4, 2, figsize=(12, 8.5), sharex=True, squeeze=False)
    residual = result.solution.residual
    t = result.equation_times
    for i, (left, right) in enumerate(grid):
        left.plot(t, result.wrench[:, i], color='tab:blue', linewidth=1.0,
                  label='filtered wrench')
        left.plot(t, result.wrench[:, i] - residual[:, i], color='tab:orange',
                  linestyle='--', linewidth=1.0, label='identified model')
        right.plot(t, residual[:, i], color='tab:purple', linewidth=1.0)
        rms = float(np.sqrt(np.mean(residual[:, i] ** 2))) if len(residual) else float('nan')
        left.set_ylabel(f'{AXES[i]} ({FORCE_UNITS[i]})')
        right.set_ylabel(f'{AXES[i]} residual ({FORCE_UNITS[i]})')
        right.set_title(f'RMS {rms:.3g} {FORCE_UNITS[i]}', fontsize='small', loc='right')
        for ax in (left, right):
            ax.grid(True, alpha=0.3)
    grid[0, 0].legend(loc='upper left', fontsize='small')
    for ax in grid[-1]:
        ax.set_xlabel('t (s)')
    fig.suptitle(f'{title}\nfitted equations: the filtered wrench, the model\'s, and what '
                 'it leaves')
    fig.tight_layout()
    written.append(_save(plt, fig, out_dir / 'residuals.png'))
    return written


def _save(plt: Any, fig: Any, path: Path) -> Path:
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def whatif_figure(result, out_dir: Path, title: str) -> Path:
    """``tracking_errors.png`` in ``out_dir``: the recorded and the predicted tracking
    error per axis."""
    plt = _pyplot()
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    fig, axes = plt.subplots(4, 1, figsize=(10, 8.5), sharex=True)
    units = ('m', 'm', 'm', 'rad')
    for i, ax in enumerate(axes):
        ax.plot(result.t, result.recorded_error[:, i], color='tab:blue', linewidth=1.0,
                label='recorded')
        if len(result.predicted_error):
            ax.plot(result.t, result.predicted_error[:, i], color='tab:orange',
                    linestyle='--', linewidth=1.2, label='predicted')
        ax.set_ylabel(f'{("x", "y", "z", "psi")[i]} error ({units[i]})')
        ax.grid(True, alpha=0.3)
    axes[0].legend(loc='upper right', fontsize='small')
    axes[-1].set_xlabel('t (s)')
    changed = ', '.join(f'{k}={v}' for k, v in result.overrides.items()) or 'as recorded'
    fig.suptitle(f'{title}\ntracking error, recorded and predicted ({changed})')
    fig.tight_layout()
    return _save(plt, fig, out_dir / 'tracking_errors.png')
