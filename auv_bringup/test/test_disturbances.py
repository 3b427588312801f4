"""Disturbances of the simulated vehicle: Gauss-Markov current, measurement noise, model
mismatch; their parameters, flags, and that all of it off changes nothing."""
import dataclasses
import json
import math
import re
from pathlib import Path

import numpy as np
import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st

from auv_adaptive_control.controller_config import CONTROLLER_PARAMETERS
from auv_adaptive_control.controller_core import ControllerCore
from auv_bringup.cli import attach_negative_values, build_parser, config_from_args
from auv_bringup.cli import main as auv_sim
from auv_bringup.offline import run_offline
from auv_bringup.scenario import SimConfig, true_parameters
from auv_common.core import frames
from auv_common.core.reference import ReferenceSample
from auv_common.core.timebase import seconds
from auv_common.core.vehicle_parameters import MASS
from auv_sim_plant.config import PLANT_PARAMETERS, make_disturbances, true_plant
from auv_sim_plant.disturbances import (
    DisturbanceParams,
    Disturbances,
    apply_mismatch,
    gm_coefficients,
)
from auv_sim_plant.dynamics import (
    PlantParams,
    derivative,
    initial_state,
    inverse_dynamics,
    pose_and_body_twist,
    rk4_step,
)
from auv_trajectory.config import TRAJECTORY_PARAMETERS
from auv_trajectory.scenarios import registered
from auv_trajectory.trajectories import sample

MEAN = (0.2, -0.1, 0.05)


def gm_series(params, n, dt, mean=MEAN):
    d = Disturbances(params, mean, dt)
    return np.array([d.current(k) for k in range(n)])


# --- current ------------------------------------------------------------------------------
def test_gauss_markov_current_has_the_stated_mean_std_and_time_constant():
    tau, sigma, dt, n = 5.0, 0.1, 0.5, 200_000
    c = gm_series(DisturbanceParams(current_gm_time_constant=tau, current_gm_sigma=sigma,
                                    seed=3), n, dt)
    # about n dt / (2 tau) = 10 000 independent samples per axis
    np.testing.assert_allclose(c.mean(axis=0), MEAN, atol=4 * sigma / math.sqrt(1e4))
    np.testing.assert_allclose(c.std(axis=0), sigma, rtol=0.05)
    x = c - c.mean(axis=0)
    for lag in (1, 10):                      # autocorrelation exp(-lag dt / tau)
        rho = np.sum(x[lag:] * x[:-lag], axis=0) / np.sum(x * x, axis=0)
        np.testing.assert_allclose(rho, math.exp(-lag * dt / tau), atol=0.02)
    rho1 = np.sum(x[1:] * x[:-1], axis=0) / np.sum(x * x, axis=0)
    np.testing.assert_allclose(-dt / np.log(rho1), tau, rtol=0.05)


def test_a_batch_of_runs_draws_each_run_its_own_numbers():
    """One model for one run and for many: run i of a stacked instance gives, bit for bit,
    what its own one-run instance gives (the same seeded streams, in blocks of draws)."""
    runs = [DisturbanceParams(10.0 + i, 0.05 * (i + 1), noise_pose_std=(0.01 * (i + 1),) * 4,
                              noise_twist_std=(0.02,) * 4, seed=100 + i) for i in range(3)]
    means = [MEAN, (0.0, 0.1, 0.0), (-0.1, 0.0, 0.02)]
    batch = Disturbances(runs, means, 0.01)
    ones = [Disturbances(p, m, 0.01) for p, m in zip(runs, means)]
    eta, nu = np.arange(12.0).reshape(4, 3) * 0.1, np.ones((4, 3))
    for k in range(150):                     # across blocks of draws
        eta_m, nu_m = batch.measure_values(eta, nu)
        current = batch.current(k)
        for i, one in enumerate(ones):
            got = one.measure_values(eta[:, i].tolist(), nu[:, i].tolist())
            assert (got[0], got[1]) == (eta_m[:, i].tolist(), nu_m[:, i].tolist())
            assert one.current(k) == current[:, i].tolist()
    with pytest.raises(ValueError, match='share the disturbance switches'):
        Disturbances([DisturbanceParams(), DisturbanceParams(10.0, 0.1)], [MEAN] * 2, 0.01)


def test_gauss_markov_step_is_the_exact_discretisation():
    a, b = gm_coefficients(20.0, 0.3, 0.01)
    assert a == pytest.approx(math.exp(-0.01 / 20.0), rel=1e-15)
    assert b ** 2 + (a * 0.3) ** 2 == pytest.approx(0.3 ** 2, rel=1e-12)   # variance kept


def test_current_is_constant_without_the_gauss_markov_process_and_draws_nothing():
    d = Disturbances(DisturbanceParams(seed=5), MEAN, 0.01)
    assert all(np.array_equal(d.current(k), MEAN) for k in range(100))
    assert d._current_rng.bit_generator.state == \
        Disturbances(DisturbanceParams(seed=5), MEAN, 0.01)._current_rng.bit_generator.state


def test_current_only_moves_forward():
    d = Disturbances(DisturbanceParams(10.0, 0.1), MEAN, 0.1)
    c5 = d.current(5)
    np.testing.assert_array_equal(d.current(5), c5)          # asked again: the same value
    with pytest.raises(ValueError, match='only moves forward'):
        d.current(4)


def test_seeds_reproduce_and_noise_does_not_change_the_current_sequence():
    gm = dict(current_gm_time_constant=10.0, current_gm_sigma=0.1)
    a = gm_series(DisturbanceParams(**gm, seed=7), 500, 0.1)
    b = gm_series(DisturbanceParams(**gm, seed=7), 500, 0.1)
    other = gm_series(DisturbanceParams(**gm, seed=8), 500, 0.1)
    np.testing.assert_array_equal(a, b)
    assert not np.allclose(a, other)
    noisy = Disturbances(DisturbanceParams(**gm, seed=7, noise_pose_std=(0.1,) * 4,
                                           noise_twist_std=(0.1,) * 4), MEAN, 0.1)
    mixed = []
    for k in range(500):            # interleave measurements: the current is unaffected
        noisy.measure(np.zeros(4), np.zeros(4))
        mixed.append(noisy.current(k))
    np.testing.assert_array_equal(np.array(mixed), a)


def test_measurement_noise_statistics_and_reproducibility():
    p = DisturbanceParams(noise_pose_std=(0.1, 0.2, 0.0, 0.01),
                          noise_twist_std=(0.05, 0.0, 0.02, 0.001), seed=11)
    eta, nu = np.array([1.0, 2.0, 3.0, 0.5]), np.array([0.3, 0.0, -0.1, 0.02])

    def draws(n=20000):
        d = Disturbances(p, (0.0, 0.0, 0.0), 0.01)
        return np.array([np.concatenate(d.measure(eta, nu)) for _ in range(n)])
    m = draws()
    np.testing.assert_array_equal(m, draws())
    np.testing.assert_allclose(m.mean(axis=0), [*eta, *nu], atol=0.005)
    np.testing.assert_allclose(m.std(axis=0), [*p.noise_pose_std, *p.noise_twist_std],
                               rtol=0.03, atol=1e-15)


def test_no_noise_returns_the_state_unchanged():
    d = Disturbances(DisturbanceParams(seed=1), (0.0, 0.0, 0.0), 0.01)
    eta, nu = np.array([1.0, -0.0, 3.0, 0.5]), np.array([-0.0, 1e-300, -0.1, 0.02])
    eta_m, nu_m = d.measure(eta, nu)
    assert eta_m.tobytes() == eta.tobytes() and nu_m.tobytes() == nu.tobytes()


# --- the plant with a current -------------------------------------------------------------
@settings(max_examples=30, deadline=None)
@given(st.lists(st.floats(-1.0, 1.0), min_size=3, max_size=3), st.floats(-3.0, 3.0))
def test_a_current_given_per_step_is_the_current_parameter(current, psi):
    base = PlantParams(model='body')
    x = initial_state(base, (0, 0, 0, psi), (0.5, -0.2, 0.1, 0.1))
    tau = np.array([20.0, -5.0, 3.0, 1.0])
    with_param = rk4_step(x, tau, dataclasses.replace(base, current=tuple(current)), 0.01)
    np.testing.assert_array_equal(rk4_step(x, tau, base, 0.01, current=current), with_param)


def test_the_paper_model_refuses_any_current():
    x = np.zeros(8)
    with pytest.raises(ValueError, match='current must be'):
        derivative(x, np.zeros(4), PlantParams(model='paper'), current=(0.1, 0.0, 0.0))
    with pytest.raises(ValueError, match='current_gm_sigma must be 0 for the paper model'):
        PLANT_PARAMETERS.build_from({'model': 'paper', 'current_gm_time_constant': 10.0,
                                     'current_gm_sigma': 0.1})
    with pytest.raises(ValueError, match='current must be'):
        PLANT_PARAMETERS.build_from({'model': 'paper', 'current': [0.1, 0.0, 0.0]})
    # a zero current is fine for it
    np.testing.assert_array_equal(rk4_step(x, np.ones(4), PlantParams(), 0.01, current=(0, 0, 0)),
                                  rk4_step(x, np.ones(4), PlantParams(), 0.01))


@pytest.mark.parametrize('model', ['paper', 'body'])
def test_inverse_dynamics_is_the_inverse_of_the_plant(model):
    plant = PlantParams(model=model, current=(0.1, 0.2, 0.0) if model == 'body' else (0, 0, 0))
    eta, eta_dot = np.array([1.0, 2.0, 3.0, 0.7]), np.array([0.4, -0.3, 0.2, 0.15])
    eta_ddot = np.array([0.05, 0.1, -0.02, 0.03])
    tau = inverse_dynamics(eta, eta_dot, eta_ddot, plant)
    if model == 'paper':
        xd = derivative(np.concatenate((eta, eta_dot)), tau, plant)
        np.testing.assert_allclose(xd[4:], eta_ddot, atol=1e-12)
    else:
        nu = frames.world_to_body(eta[3], eta_dot)
        xd = derivative(np.concatenate((eta, nu)), tau, plant)
        np.testing.assert_allclose(xd[:4], eta_dot, atol=1e-12)
        # eta'' = J nu' + J' nu, J' nu = r [-v, u, 0, 0] rotated
        r = eta_dot[3]
        world = frames.body_to_world(eta[3], xd[4:] + np.array([-r * nu[1], r * nu[0], 0, 0]))
        np.testing.assert_allclose(world, eta_ddot, atol=1e-12)


# --- mismatch -----------------------------------------------------------------------------
def test_mismatch_scales_exactly_the_right_parameters():
    f = tuple(1.0 + 0.01 * i for i in range(12))
    nominal = PlantParams(model='body', current=(0.1, 0.0, 0.0))
    true = apply_mismatch(nominal, f)
    assert true.mass == tuple(m * s for m, s in zip(nominal.mass, f[:4]))
    assert true.damping_linear == tuple(d * s for d, s in zip(nominal.damping_linear, f[4:8]))
    assert true.damping_quadratic == tuple(d * s for d, s in
                                           zip(nominal.damping_quadratic, f[8:]))
    assert true.model == nominal.model and true.current == nominal.current
    assert apply_mismatch(nominal) is nominal


def test_the_controller_is_told_the_nominal_plant_and_the_log_keeps_the_true_one():
    cfg = SimConfig(plant='body', law='slotine-li', start='reference', duration=2.0,
                    mismatch=(1.5,) * 12)
    params = cfg.node_parameters()
    assert params['controller']['nominal_mass'] == list(MASS)
    plant_cfg = PLANT_PARAMETERS.build_from(params['plant'])
    assert plant_cfg.plant.mass == MASS          # nominal
    assert true_plant(plant_cfg).mass == tuple(1.5 * m for m in MASS)
    log = run_offline(cfg)
    np.testing.assert_allclose(log.theta_true, true_parameters('slotine-li',
                                                               true_plant(plant_cfg)))
    matched = run_offline(dataclasses.replace(cfg, mismatch=(1.0,) * 12))
    assert not np.allclose(log.eta, matched.eta, atol=1e-9, rtol=0)


# --- all off: nothing changes -------------------------------------------------------------
def _undisturbed_offline(config):
    """The offline loop as it was before disturbances existed."""
    params = config.node_parameters()
    traj = TRAJECTORY_PARAMETERS.build_from(params['trajectory'])
    plant_cfg = PLANT_PARAMETERS.build_from(params['plant'])
    ctrl = ControllerCore(CONTROLLER_PARAMETERS.build_from(params['controller']))
    plant, dt_ns, steps = plant_cfg.plant, plant_cfg.dt_ns, plant_cfg.steps
    x = initial_state(plant, plant_cfg.initial_pose, plant_cfg.initial_twist)
    out = []
    for k in range(steps + 1):
        eta, nu = pose_and_body_twist(x, plant)
        eta_m, eta_dot_m = frames.state_from_odometry(*frames.odometry_fields(eta, nu))
        s = sample(traj.trajectory, seconds(k * dt_ns))
        ref = type(s)(*frames.reference_from_fields(*frames.reference_fields(
            s.eta, s.eta_dot, s.eta_ddot)))
        tau = ctrl.step(k * dt_ns, eta_m, eta_dot_m, ref)
        out.append(np.concatenate((eta_m, tau, ctrl.theta_hat)))
        if k < steps:
            x = rk4_step(x, tau, plant, seconds(dt_ns))
    return np.array(out)


@pytest.mark.parametrize('cfg', [
    SimConfig(duration=3.0),
    SimConfig(plant='body', law='slotine-li', start='reference', duration=3.0, seed=99,
              overrides={'plant': {'current': [0.1, -0.05, 0.02]}}),
    SimConfig(scenario='excite', plant='body', law='slotine-li', duration=3.0,
              current=(0.05, 0.0, 0.0)),
])
def test_disturbances_off_give_bit_identical_runs_to_before(cfg):
    log = run_offline(cfg)
    new = np.concatenate((log.eta, log.tau_body, log.theta_hat), axis=1)
    assert new.tobytes() == _undisturbed_offline(cfg).tobytes()


def test_disturbances_off_leave_the_node_parameters_as_they_were():
    assert set(SimConfig(seed=0).node_parameters()['plant']) == {
        'model', 'dt', 'duration', 'clock_mode', 'initial_pose'}


def test_offline_run_with_disturbances_is_reproducible_and_seeded():
    kw = dict(scenario='excite', plant='body', law='slotine-li', start='reference',
              duration=3.0, current=(0.1, 0.0, 0.0), current_gm_time_constant=10.0,
              current_gm_sigma=0.05, noise_pose_std=(0.01, 0.01, 0.01, 0.001),
              noise_twist_std=(0.01, 0.01, 0.01, 0.001), mismatch=(1.2,) * 12)
    a, b = run_offline(SimConfig(**kw, seed=1)), run_offline(SimConfig(**kw, seed=1))
    c = run_offline(SimConfig(**kw, seed=2))
    assert a.eta.tobytes() == b.eta.tobytes() and a.tau_body.tobytes() == b.tau_body.tobytes()
    assert not np.allclose(a.eta, c.eta, rtol=0, atol=1e-6)
    # the logged pose is the measured one: noise around a smooth motion
    assert np.std(np.diff(a.eta[:, 0], 2)) > 0.005


# --- parameters, config, flags ------------------------------------------------------------
@pytest.mark.parametrize('kwargs,match', [
    ({'current_gm_time_constant': -1.0}, 'current_gm_time_constant must be >= 0'),
    ({'current_gm_sigma': -0.1}, 'current_gm_sigma must be >= 0'),
    ({'current_gm_sigma': 0.1}, 'current_gm_sigma must be 0 when current_gm_time_constant'),
    ({'current_gm_time_constant': math.inf}, 'current_gm_time_constant must be finite'),
    ({'noise_pose_std': (0.1, 0.1, 0.1)}, 'noise_pose_std must have 4'),
    ({'noise_twist_std': (0.1, -0.1, 0.1, 0.1)}, r'noise_twist_std\[1\] must be >= 0'),
    ({'seed': -1}, r'seed must be an integer in \[0, 2147483647\]'),
    ({'seed': 2 ** 31}, 'seed must be an integer in'),
    ({'seed': 1.5}, 'seed must be an integer in'),
])
def test_invalid_disturbance_parameters_are_refused(kwargs, match):
    with pytest.raises(ValueError, match=match):
        DisturbanceParams(**kwargs)


@pytest.mark.parametrize('overrides,match', [
    ({'mismatch': [1.0] * 11}, 'mismatch must have 12'),
    ({'mismatch': [1.0] * 11 + [0.0]}, r'mismatch\[11\] must be > 0'),
    ({'seed': 2.0}, 'parameter seed must be a int'),
    ({'noise_pose_std': [0.1, 0.1, 0.1, math.nan]}, r'noise_pose_std\[3\] must be finite'),
])
def test_invalid_plant_disturbance_parameters_are_refused(overrides, match):
    with pytest.raises(ValueError, match=match):
        PLANT_PARAMETERS.build_from({'model': 'body', **overrides})


def test_plant_parameters_build_the_disturbances():
    cfg = PLANT_PARAMETERS.build_from({
        'model': 'body', 'current': [0.1, 0.0, 0.0], 'current_gm_time_constant': 30.0,
        'current_gm_sigma': 0.02, 'noise_pose_std': [0.1, 0.1, 0.1, 0.01],
        'noise_twist_std': [0.0, 0.0, 0.0, 0.0], 'seed': 4, 'mismatch': [2.0] * 12})
    assert cfg.disturbances == DisturbanceParams(30.0, 0.02, (0.1, 0.1, 0.1, 0.01),
                                                 (0.0,) * 4, 4)
    assert true_plant(cfg).mass[0] == 200.0
    d = make_disturbances(cfg)
    c = np.array([d.current(k) for k in range(2000)])
    assert np.all(np.abs(c.mean(axis=0) - [0.1, 0.0, 0.0]) < 0.03)


def parse(*argv):
    return config_from_args(build_parser().parse_args(list(argv)))


def test_disturbance_and_controller_flags_map_to_the_config():
    cfg = parse('--plant', 'body', '--law', 'slotine-li', '--current', '0.1,-0.2,0',
                '--current-gm', '60,0.05', '--noise', '0.02,0.01', '--mismatch', '1.3',
                '--seed', '9', '--saturation', '200,200,300,50', '--adaptation', 'projection')
    assert cfg.current == (0.1, -0.2, 0.0)
    assert (cfg.current_gm_time_constant, cfg.current_gm_sigma) == (60.0, 0.05)
    assert cfg.noise_pose_std == (0.02, 0.02, 0.02, 0.002)      # angles: a tenth
    assert cfg.noise_twist_std == (0.01, 0.01, 0.01, 0.001)
    assert cfg.mismatch == (1.3,) * 12 and cfg.seed == 9
    assert cfg.overrides['controller'] == {'saturation_preset': 'custom',
                                           'saturation': [200.0, 200.0, 300.0, 50.0],
                                           'adaptation': 'projection'}
    plant = cfg.node_parameters()['plant']
    assert plant['current'] == [0.1, -0.2, 0.0] and plant['seed'] == 9
    assert plant['current_gm_time_constant'] == 60.0 and plant['mismatch'] == [1.3] * 12


def test_negative_list_values_need_no_equals_sign(tmp_path):
    assert attach_negative_values(['--current', '-0.1,0,0', '--dt', '0.01', '--noise',
                                   '0.1,0.1']) == ['--current=-0.1,0,0', '--dt', '0.01',
                                                   '--noise', '0.1,0.1']
    out = tmp_path / 's.json'
    assert auv_sim(['--plant', 'body', '--current', '-0.1,0.05,0', '--duration', '0.05',
                    '--quiet', '--summary', str(out)]) == 0
    assert json.loads(out.read_text())['config']['current'] == [-0.1, 0.05, 0.0]


def test_per_axis_noise_flags_and_twelve_mismatch_factors():
    f = ','.join(str(1 + i / 10) for i in range(12))
    cfg = parse('--plant', 'body', '--noise', '0.1,0.1', '--noise-pose', '0.1,0.2,0.3,0.04',
                '--noise-twist', '0.01,0.02,0.03,0.004', '--mismatch', f)
    assert cfg.noise_pose_std == (0.1, 0.2, 0.3, 0.04)
    assert cfg.noise_twist_std == (0.01, 0.02, 0.03, 0.004)
    assert cfg.mismatch == tuple(1 + i / 10 for i in range(12))


def test_param_wins_over_the_flags_and_defaults_are_off():
    cfg = parse('--saturation', '1,2,3,4', '--param', 'controller.saturation=[5,6,7,8]')
    assert cfg.overrides['controller']['saturation'] == [5, 6, 7, 8]
    plain = parse()
    assert plain.overrides == {} and plain.seed == 0 and plain.mismatch == (1.0,) * 12


@pytest.mark.parametrize('scenario,duration', [('paper-circle', 700.0), ('helix', 700.0),
                                               ('excite', 600.0), ('waypoints', 160.0),
                                               ('lawnmower', 471.25)])
def test_default_durations(scenario, duration):
    assert parse('--scenario', scenario).duration == duration


@dataclasses.dataclass(frozen=True)
class _Rest:
    """At rest at the origin for ever: a path without an end."""

    def sample(self, t: float) -> ReferenceSample:
        return ReferenceSample(np.zeros(4), np.zeros(4), np.zeros(4))


class _HoldOrigin:
    """A scenario added beside the built-in ones."""

    name = 'hold-origin'
    summary = ''
    parameters = ()

    def build(self, values):
        return _Rest()


def test_a_new_scenario_runs_for_its_duration_or_asks_for_one(monkeypatch):
    scenario = _HoldOrigin()
    monkeypatch.setitem(registered(), scenario.name, scenario)
    monkeypatch.setattr(scenario, 'duration', 12.5, raising=False)
    assert parse('--scenario', scenario.name).duration == 12.5
    assert parse('--scenario', scenario.name, '--duration', '3').duration == 3.0
    monkeypatch.delattr(scenario, 'duration')       # the attribute is optional
    with pytest.raises(ValueError, match="scenario 'hold-origin' has no end and no duration "
                                         "of its own: give --duration"):
        parse('--scenario', scenario.name)


def test_waypoints_duration_follows_the_waypoints_and_the_dt_grid():
    cfg = parse('--scenario', 'waypoints', '--param',
                'trajectory.waypoints=[0,0,0,0,12.345,1,1,1]')
    assert cfg.duration == 12.35


@pytest.mark.parametrize('argv,match', [
    (['--current', '1,2'], 'expected 3 comma-separated'),
    (['--mismatch', '1,2'], 'expected 1 or 12'),
    (['--noise', 'a,b'], 'expected 2 comma-separated'),
    (['--adaptation', 'magic'], 'invalid choice'),
    (['--current', '0.1,0,0'], 'current must be'),                  # paper plant
    (['--plant', 'body', '--noise', '-1,0'], r'--noise: expected 2 .* each >= 0'),
])
def test_bad_flags_are_usage_errors(capsys, argv, match):
    with pytest.raises(SystemExit) as exc:
        auv_sim(argv)
    assert exc.value.code == 2
    assert re.search(match, capsys.readouterr().err)


def test_source_yaml_declares_exactly_the_plant_defaults():
    path = Path(__file__).resolve().parents[2] / 'auv_sim_plant' / 'config' / 'plant.yaml'
    (key, section), = yaml.safe_load(path.read_text()).items()
    assert key == '/**/plant'
    values = section['ros__parameters']
    assert values == PLANT_PARAMETERS.defaults()
    for name, value in values.items():
        assert type(value) is type(PLANT_PARAMETERS.defaults()[name]), name
