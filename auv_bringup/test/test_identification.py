"""The identification core on dives with known truth (no bag, no ROS): the filters, the
model's equation against the plant's, open-loop dives of the body plant under a
multi-sine wrench with 1 mm/s noise (each parameter within its standard error bounds),
and dives that excite too little (said per parameter, never a confident number)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from auv_bringup.identification.estimation import Dive
from auv_bringup.identification.filtering import KernelFilter, kernel_integral
from auv_bringup.identification.identify import Settings, identify
from auv_bringup.identification.model import (
    PARAMETERS,
    BodyModel,
    acceleration_rows,
    motion_rows,
    simulate_twist,
    velocity_fit_percent,
)
from auv_bringup.identification.report import table, verdict
from auv_common.core.vehicle_parameters import DAMPING_LINEAR, DAMPING_QUADRATIC, MASS
from auv_sim_plant.dynamics import PlantParams, inverse_dynamics

TRUTH = BodyModel(MASS, DAMPING_LINEAR, DAMPING_QUADRATIC)
TRUE_VALUES = dict(zip(PARAMETERS, (*MASS, *DAMPING_LINEAR, *DAMPING_QUADRATIC)))
RATE_HZ = 50.0
NOISE = 1e-3                      # m/s on u, v, w; a tenth of it on r (rad/s)
DISTURBANCE = (1.0, 1.0, 1.0, 0.1)   # N, N m: the unrecorded force (std per axis)
# per axis: amplitude (N, N m) of each of three sinusoids at these frequencies (rad/s)
FORCES = (60.0, 90.0, 70.0, 5.0)
FREQUENCIES = ((0.21, 0.77, 1.9), (0.26, 0.91, 2.3), (0.31, 1.1, 2.7), (0.17, 0.62, 1.5))


def multisine_wrench(t: np.ndarray, axes=(0, 1, 2, 3), rng=None) -> np.ndarray:
    rng = rng or np.random.default_rng(3)
    tau = np.zeros((len(t), 4))
    for axis in axes:
        for w in FREQUENCIES[axis]:
            tau[:, axis] += FORCES[axis] / 3.0 * np.sin(w * t + rng.uniform(0, 2 * math.pi))
    return tau


def open_loop_dive(tau: np.ndarray, t: np.ndarray, noise: float = NOISE,
                   model: BodyModel = TRUTH, seed: int = 1, coriolis: bool = True) -> Dive:
    """The body plant (its RK4) driven by ``tau`` held from each stamp plus a small
    unrecorded force (the water's; DISTURBANCE, white at the command rate), its twist
    measured at the stamps with white noise."""
    rng = np.random.default_rng(seed)
    felt = tau + rng.normal(0.0, 1.0, tau.shape) * np.array(DISTURBANCE) * (noise > 0.0)
    nu = simulate_twist(model, t, np.zeros(4), np.zeros(4), t, felt, coriolis=coriolis)
    std = np.array([noise, noise, noise, noise / 10.0])
    return Dive(t=t, eta=np.zeros((len(t), 4)), nu=nu + rng.normal(0.0, 1.0, nu.shape) * std,
                t_cmd=t, tau=tau, spans=((float(t[0]), float(t[-1])),))


@pytest.fixture(scope='module')
def exciting_dive() -> Dive:
    t = np.arange(0.0, 300.0, 1.0 / RATE_HZ)
    return open_loop_dive(multisine_wrench(t), t)


def test_kernel_filters_differentiate_without_differencing() -> None:
    t = np.arange(0.0, 60.0, 0.1)                  # 10 Hz
    at = np.arange(5.0, 55.0, 0.25)
    f = KernelFilter(1.0, at)
    x = np.sin(0.9 * t)
    derivative = f.samples(t, x[:, None], derivative=True)[:, 0]
    of_derivative = f.samples(t, (0.9 * np.cos(0.9 * t))[:, None])[:, 0]
    assert np.max(np.abs(derivative - of_derivative)) < 1e-3 * 0.9
    assert np.allclose(kernel_integral(np.array([-2.0, -1.0, 0.0, 1.0, 2.0]), 1.0),
                       [0.0, 0.0, 0.5, 1.0, 1.0], atol=1e-15)
    # a held input: exactly the integral of the steps (sampled finely here)
    steps = np.sign(np.sin(0.7 * t))
    held = f.held(t, steps[:, None], end=60.0)[:, 0]
    fine_t = np.arange(0.0, 60.0, 1e-4)
    fine = f.samples(fine_t, steps[np.minimum((fine_t / 0.1 + 1e-9).astype(int),
                                              len(t) - 1)][:, None])[:, 0]
    assert np.max(np.abs(held - fine)) < 2e-3


def test_the_model_rows_are_the_plants_equation() -> None:
    rng = np.random.default_rng(0)
    params = PlantParams(model='body', mass=MASS, damping_linear=DAMPING_LINEAR,
                         damping_quadratic=DAMPING_QUADRATIC)
    theta = np.array([TRUE_VALUES[n] for n in PARAMETERS])
    for _ in range(20):
        nu, nu_dot = rng.normal(0.0, 0.5, 4), rng.normal(0.0, 0.2, 4)
        eta = np.array([0.0, 0.0, 0.0, 0.0])       # yaw 0: body and world rates agree
        eta_dot = nu
        # eta'' whose body acceleration is nu_dot: nu' = eta'' + [r v, -r u, 0, 0]
        eta_ddot = nu_dot - np.array([nu[3] * nu[1], -nu[3] * nu[0], 0.0, 0.0])
        expected = inverse_dynamics(eta, eta_dot, eta_ddot, params)
        rows = motion_rows(nu[None])[0] + acceleration_rows(nu_dot[None])[0]
        assert np.allclose(rows @ theta, expected, rtol=1e-12, atol=1e-9)


def test_an_exciting_dive_gives_each_parameter_within_its_standard_error(
        exciting_dive: Dive) -> None:
    result = identify(exciting_dive, Settings())
    assert all(e.status == 'good' for e in result.excitation.values()), result.excitation
    std = result.std
    for name, value in result.values.items():
        assert std[name] is not None and std[name] > 0.0
        # 4 standard errors: 12 parameters, each a Gaussian draw
        assert abs(value - TRUE_VALUES[name]) <= 4.0 * std[name], (name, value, std[name])
        if TRUE_VALUES[name]:
            assert abs(value / TRUE_VALUES[name] - 1.0) < 0.02, name
    assert result.delay_s < 0.005
    assert all(v is not None and v >= 95.0 for v in result.validation.fit_percent.values())
    assert result.trusted and verdict(result).startswith('trusted')
    assert result.coriolis == 'body' and result.uncoupled_residual_ratio > 10.0


def test_a_vehicle_whose_axes_do_not_couple_is_seen_so() -> None:
    """A simulator without the Coriolis terms (as some drivers' are): the uncoupled model
    is chosen and its masses found; forced to the body model, the fit says it is wrong."""
    t = np.arange(0.0, 200.0, 1.0 / RATE_HZ)
    dive = open_loop_dive(multisine_wrench(t), t, coriolis=False)
    result = identify(dive, Settings())
    assert result.coriolis == 'none'
    for name, value in result.values.items():
        assert abs(value - TRUE_VALUES[name]) <= 4.0 * result.std[name], name
        if not name.startswith('linear'):
            assert abs(value / TRUE_VALUES[name] - 1.0) < 0.02, name
    assert result.trusted
    forced = identify(dive, Settings(coriolis='body'))
    assert forced.coriolis == 'body' and not forced.trusted


@pytest.mark.slow
def test_the_standard_errors_are_honest_over_many_noise_draws() -> None:
    """Over independent noise draws the errors scatter as the standard errors say: the
    mean squared error over std^2 (the z-score's variance) is near 1."""
    t = np.arange(0.0, 120.0, 1.0 / RATE_HZ)
    tau = multisine_wrench(t)
    clean = simulate_twist(TRUTH, t, np.zeros(4), np.zeros(4), t, tau)
    z = []
    for seed in range(6):
        rng = np.random.default_rng(100 + seed)
        std = np.array([NOISE, NOISE, NOISE, NOISE / 10.0])
        dive = Dive(t=t, eta=np.zeros((len(t), 4)),
                    nu=clean + rng.normal(0.0, 1.0, clean.shape) * std, t_cmd=t, tau=tau,
                    spans=((0.0, float(t[-1])),))
        result = identify(dive, Settings(holdout=0.0, delay=0.0))
        z += [(v - TRUE_VALUES[n]) / result.std[n] for n, v in result.values.items()]
    variance = float(np.mean(np.square(z)))
    assert 0.4 < variance < 2.5, variance


def test_the_command_delay_is_found() -> None:
    t = np.arange(0.0, 120.0, 1.0 / RATE_HZ)
    tau = multisine_wrench(t)
    delay = 0.08
    nu = simulate_twist(TRUTH, t, np.zeros(4), np.zeros(4), t + delay, tau)
    dive = Dive(t=t, eta=np.zeros((len(t), 4)), nu=nu, t_cmd=t, tau=tau,
                spans=((0.0, float(t[-1])),))
    result = identify(dive, Settings())
    assert abs(result.delay_s - delay) < 0.003
    assert all(abs(v / TRUE_VALUES[n] - 1.0) < 0.02 for n, v in result.values.items()
               if TRUE_VALUES[n])


def test_damping_at_one_speed_is_reported_as_confounded_not_as_a_number() -> None:
    """Surge at one steady speed: linear and quadratic surge damping cannot be told
    apart (their columns u and |u| u are proportional); the report says so."""
    t = np.arange(0.0, 160.0, 1.0 / RATE_HZ)
    tau = multisine_wrench(t, axes=(1, 2, 3))
    ramp = np.clip(t / 20.0, 0.0, 1.0)
    tau[:, 0] = 40.0 * ramp ** 3 * (10 - 15 * ramp + 6 * ramp ** 2)   # then held
    dive = open_loop_dive(tau, t)
    steady = Dive(dive.t, dive.eta, dive.nu, dive.t_cmd, dive.tau, ((40.0, 160.0),))
    result = identify(steady, Settings())
    for name in ('linear_damping_x', 'quadratic_damping_x'):
        e = result.excitation[name]
        assert e.status == 'confounded', (name, e)
        assert e.partner == {'linear_damping_x': 'quadratic_damping_x',
                             'quadratic_damping_x': 'linear_damping_x'}[name]
        assert 'cannot be told apart' in e.reason()
    assert not result.trusted
    text = table(result, _record(result))
    assert 'linear_damping_x' in verdict(result)
    assert 'confounded: cannot be told apart from quadratic_damping_x' in text


def test_an_axis_that_never_moved_is_not_excited() -> None:
    t = np.arange(0.0, 200.0, 1.0 / RATE_HZ)
    tau = multisine_wrench(t, axes=(0, 1, 3))            # no heave force at all
    result = identify(open_loop_dive(tau, t, noise=0.0), Settings())
    for name in ('mass_z', 'linear_damping_z', 'quadratic_damping_z'):
        assert result.excitation[name].status == 'not_excited', name
        assert result.std[name] is None
    assert result.validation.fit_percent['w'] is None     # nothing to fit
    assert result.excitation['mass_x'].status == 'good'
    with pytest.raises(ValueError, match='mass_z is not determined'):
        result.model()
    model, kept, _ = result.model(TRUTH)
    assert set(kept) == {'mass_z', 'linear_damping_z', 'quadratic_damping_z'}
    assert model.mass[2] == MASS[2]


def test_too_little_data_is_one_reason() -> None:
    t = np.arange(0.0, 4.0, 1.0 / RATE_HZ)
    with pytest.raises(ValueError, match='too little data.*equations'):
        identify(open_loop_dive(multisine_wrench(t), t), Settings())


def test_the_fit_of_a_still_axis_is_none() -> None:
    v = np.sin(np.arange(100) / 10.0)
    measured = np.column_stack([v, np.zeros(100)])
    fit = velocity_fit_percent(measured, measured * 0.9)
    expected = 100.0 * (1.0 - np.linalg.norm(0.1 * v) / np.linalg.norm(v - v.mean()))
    assert fit[0] == pytest.approx(expected) and fit[1] is None


def _record(result):
    from auv_bringup.identification.bag_data import RecordedDive
    return RecordedDive(dive=None, origin_ns=0, topics={}, wrench='commanded', segments=[])


@pytest.mark.parametrize('vehicle', ['bluerov2-heavy', 'paper'])
def test_the_dive_at_a_profiles_limits_stays_within_them_and_the_saturation(
        vehicle: str) -> None:
    """The identification dive (excite within the profile's trajectory limits, as the
    profile sets the trajectory node's parameters): within the limits at every instant,
    and the wrench the profile's nominal model needs well within its saturation."""
    from auv_bringup.profiles import load_profile
    from auv_trajectory.trajectories import make_trajectory, sample
    profile = load_profile(vehicle)
    limits = profile.node_parameters()['trajectory']
    path = make_trajectory(scenario='excite', excite_within_limits=True, **limits)
    m = profile.model
    plant = PlantParams(model='body', mass=m.mass, damping_linear=m.linear_damping,
                        damping_quadratic=m.quadratic_damping)
    peak_wrench, peak_rates = np.zeros(4), np.zeros(4)
    for t in np.arange(0.0, 600.0, 0.1):
        ref = sample(path, float(t))
        peak_wrench = np.maximum(peak_wrench, np.abs(inverse_dynamics(
            ref.eta, ref.eta_dot, ref.eta_ddot, plant)))
        peak_rates = np.maximum(peak_rates, [
            np.linalg.norm(ref.eta_dot[:3]), np.linalg.norm(ref.eta_ddot[:3]),
            abs(ref.eta_dot[3]), abs(ref.eta_ddot[3])])
    bounds = [limits[k] for k in ('max_speed', 'max_acceleration', 'max_yaw_rate',
                                  'max_yaw_acceleration')]
    assert np.all(peak_rates <= np.array(bounds) * (1.0 + 1e-9))
    assert np.all(peak_wrench <= 0.7 * np.array(profile.saturation)), peak_wrench
