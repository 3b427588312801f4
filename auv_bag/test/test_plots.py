"""The figures of auv-bag analyze and rerun-controller, on a small synthetic run: files
written, and what a reader needs on them (units, which law and frame, desired against
actual, steady-state panels, the rerun difference), read from matplotlib's objects."""
from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from auv_bag.analysis import RunData
from auv_common.core.metrics import RunLog
from auv_common.core.vehicle_parameters import PAPER_ALPHA as PAPER_ALPHA_TRUE

PAPER_PARAM_NAMES = ('m11', 'd11', 'm22', 'd22', 'm33', 'd33', 'm44', 'd44')

plots = pytest.importorskip('auv_bag.plots')
pytest.importorskip('matplotlib')
from matplotlib.figure import Figure  # noqa: E402

CONFIG = {'scenario': 'paper-spiral', 'law': 'paper', 'plant': 'body', 'gamma': 'recommended'}


def synthetic_run(law_frame: str = 'world', seconds: float = 120.0) -> RunData:
    t = np.arange(0.0, seconds + 1e-9, 0.1)
    eta_d = np.stack([10 * np.sin(0.01 * t), 10 * np.cos(0.01 * t), t, np.full_like(t, 1.0)], 1)
    error = np.exp(-t / 5.0)[:, None] * np.array([1.0, -2.0, 0.5, 0.1]) + 0.002
    eta = eta_d + error
    tau = np.stack([np.full_like(t, 3.0), np.sin(t), np.full_like(t, 236.0), 1e-9 * t], 1)
    theta = np.tile(0.5 * np.array(PAPER_ALPHA_TRUE), (len(t), 1))
    rate = np.gradient(eta_d, t, axis=0)
    log = RunLog(t_ns=(t * 1e9).astype(np.int64), eta=eta, eta_d=eta_d, tau_body=tau,
                 theta_hat=theta, names=PAPER_PARAM_NAMES, theta_true=PAPER_ALPHA_TRUE,
                 law_frame=law_frame, eta_dot=rate + 0.001, eta_d_dot=rate,
                 eta_d_ddot=np.zeros_like(rate))
    return RunData(log=log, metadata={'auv_run': {'sim_config': json.dumps(CONFIG)}})


def draw(monkeypatch: pytest.MonkeyPatch, out: Path, data: RunData | None) -> dict[str, Figure]:
    """run_figures(data, out), keeping every figure saved (by file name) for inspection
    after its file is written."""
    figures: dict[str, Figure] = {}
    original = Figure.savefig

    def keep(self: Figure, fname: Any, *args: Any, **kwargs: Any) -> None:
        figures[Path(fname).name] = self
        original(self, fname, *args, **kwargs)
    monkeypatch.setattr(Figure, 'savefig', keep)
    if data is not None:
        plots.run_figures(data, out)
    return figures


@pytest.fixture(scope='module')
def figure_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return tmp_path_factory.mktemp('figures')


@pytest.fixture(scope='module')
def saved(figure_dir: Path) -> dict[str, Figure]:
    """The figures of the synthetic run, drawn once into ``figure_dir`` for the tests
    that read them."""
    with pytest.MonkeyPatch.context() as monkeypatch:
        return draw(monkeypatch, figure_dir, synthetic_run())


def labels(fig: Figure) -> list[str]:
    return [ax.get_ylabel() for ax in fig.axes if ax.get_visible()]


def test_every_figure_is_written_with_units_and_the_run_named(
        saved: dict[str, Figure], figure_dir: Path) -> None:
    assert sorted(saved) == sorted(plots.figure_files('paper-spiral').values())
    for name in saved:
        assert (figure_dir / name).read_bytes()[:8] == b'\x89PNG\r\n\x1a\n', name
    for name, fig in saved.items():
        title = fig.get_suptitle()
        assert 'law paper (Gamma recommended), body plant; law force in the world frame' \
            in title, name
        for label in labels(fig):
            if label:
                assert label.endswith(')') and '(' in label, (name, label)   # a unit
    estimates = labels(saved['estimates.png'])
    assert 'm11 (kg)' in estimates and 'd33 (kg/m)' in estimates and 'm44 (kg m^2)' in estimates


def test_desired_and_actual_are_drawn_differently_and_named(saved: dict[str, Figure]) -> None:
    ax = saved['fig10_positions.png'].axes[0]
    desired, actual = ax.get_lines()[:2]
    assert (desired.get_label(), actual.get_label()) == ('desired', 'actual')
    assert desired.get_linestyle() != actual.get_linestyle()
    assert desired.get_color() != actual.get_color()
    assert desired.get_linewidth() > actual.get_linewidth()      # visible under the actual
    assert ax.get_legend() is not None


def test_steady_state_panels_show_millimetres_and_forces_that_do_not_vanish(
        saved: dict[str, Figure]) -> None:
    errors = saved['fig12_position_errors.png']
    assert len(errors.axes) == 12       # whole run, the first 50 s, after 50 s, per axis
    right = [ax for ax in errors.axes if ax.get_ylabel() == 'e_x (mm)'][-1]
    t, e = right.get_lines()[0].get_data()
    assert t.min() >= 50.0 and e[-1] == pytest.approx(2.0, abs=0.01)   # 0.002 m in mm
    forces = saved['fig14_forces.png']
    heave = [ax for ax in forces.axes if ax.get_ylabel() == 'Z, world frame (N)']
    assert len(heave) == 2
    low, high = heave[1].get_ylim()
    assert low <= 0.0 and high >= 236.0                # zero in view: 236 N is not zero
    moment = [ax for ax in forces.axes if ax.get_ylabel() == 'N, world frame (N m)'][1]
    low, high = moment.get_ylim()
    assert high - low >= 1.0                           # noise on zero is not magnified


def test_the_first_50_s_panel_draws_the_settle_bounds_and_when_they_were_met(
        saved: dict[str, Figure]) -> None:
    errors = saved['fig12_position_errors.png']
    x_early, psi_early = errors.axes[1], errors.axes[10]     # the middle column, by rows
    assert x_early.get_ylabel() == 'e_x (mm)' and psi_early.get_ylabel() == 'e_psi (mrad)'
    assert x_early.get_title().startswith('first 50 s: settle bounds')
    t, e = x_early.get_lines()[0].get_data()
    assert t.min() == 0.0 and t.max() == pytest.approx(50.0)
    flat = [line.get_ydata()[0] for line in x_early.get_lines()[1:]
            if len(set(line.get_ydata())) == 1 and len(line.get_xdata()) == 2
            and line.get_xdata()[0] == 0]
    assert sorted(flat) == [-100.0, -10.0, 10.0, 100.0]       # 0.1 m and 1 cm
    assert x_early.get_ylim() == (-200.0, 200.0)
    # the error exp(-t/5) m + 2 mm is last above 0.1 m at 11.6 s, above 1 cm at 24.1 s
    vertical = sorted(line.get_xdata()[0] for line in x_early.get_lines()[1:]
                      if line.get_xdata()[0] == line.get_xdata()[1])
    assert vertical == [pytest.approx(11.6), pytest.approx(24.1)]
    psi_flat = sorted(line.get_ydata()[0] for line in psi_early.get_lines()[1:]
                      if line.get_ydata()[0] == line.get_ydata()[1])
    assert psi_flat == [-10.0, -1.0, 1.0, 10.0]               # 0.01 rad and 1 mrad


def test_the_force_names_the_law_frame() -> None:
    body = synthetic_run(law_frame='body', seconds=20.0)
    assert plots.run_label(body) == ('law paper (Gamma recommended), body plant; law force '
                                     'in the body frame')
    assert [a.text() for a in plots.force_axes('body')][0] == 'X, body frame (N)'
    unknown = RunData(log=body.log, metadata={})
    assert plots.run_label(unknown) == 'law unknown, recorded vehicle; law force in the body frame'


def test_a_short_run_gets_its_second_half_as_steady_state() -> None:
    assert plots._steady_start(np.arange(0.0, 20.01, 0.1)) == pytest.approx(10.0)
    assert plots._steady_start(np.arange(0.0, 700.01, 0.1)) == 50.0
    assert plots._steady_start(np.array([0.0, 0.1])) is None


def test_the_rerun_figure_has_the_difference_beside_each_axis(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    saved = draw(monkeypatch, tmp_path, None)
    t_ns = (np.arange(0, 100) * 1e7).astype(np.int64)
    recorded = np.tile([1.0, 2.0, 3.0, 4.0], (100, 1))
    rerun = recorded - np.array([0.5, 0.0, -0.25, 0.0])
    path = plots.rerun_figure(t_ns, recorded, rerun, tmp_path / 'sub' / 'rerun.png', 'k_d')
    assert path.exists()
    fig = saved['rerun.png']
    assert len(fig.axes) == 8
    difference = [ax for ax in fig.axes if ax.get_ylabel() == 'X difference (N)'][0]
    assert np.allclose(difference.get_lines()[0].get_data()[1], 0.5)
    heave = [ax for ax in fig.axes if ax.get_ylabel() == 'Z difference (N)'][0]
    assert np.allclose(heave.get_lines()[0].get_data()[1], -0.25)
    left = [ax for ax in fig.axes if ax.get_ylabel() == 'X (N)'][0]
    assert [line.get_label() for line in left.get_lines()] == ['recorded', 'rerun']
    assert 'body frame' in fig.get_suptitle()
