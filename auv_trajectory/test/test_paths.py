"""The scenarios beyond the paper: helix, waypoints, lawnmower, excite (C2, analytic
derivatives, yaw along the path, waypoint times, persistent excitation). The excite
wrench against the actuator limits needs the plant: auv_sim_plant/test/test_excite_wrench.py."""
import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
import yaml
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from auv_common.core.frames import world_to_body, wrap_angle
from auv_trajectory.config import TRAJECTORY_PARAMETERS
from auv_trajectory.excite import Excite
from auv_trajectory.paths import Lawnmower, WaypointPath
from auv_trajectory.trajectories import SCENARIOS, Trajectory, make_trajectory, sample

# a climb-only segment (heading held), a dwell, a turn through +-pi and unequal durations
WAYPOINTS = (0.0, 0.0, 0.0, 0.0, 10.0, 0.0, 0.0, 3.0, 30.0, 5.0, 5.0, 3.0, 35.0, 5.0, 5.0, 3.0,
             60.0, -5.0, 4.0, 1.0, 100.0, -5.0, -6.0, 1.0)
CASES = {
    'helix': make_trajectory(scenario='helix'),
    'helix-cw': make_trajectory(scenario='helix', angular_rate=-0.05, descent_rate=-0.2),
    'waypoints': make_trajectory(scenario='waypoints'),
    'waypoints-mixed': make_trajectory(scenario='waypoints', waypoints=WAYPOINTS),
    'lawnmower': make_trajectory(scenario='lawnmower'),
    'lawnmower-port': make_trajectory(scenario='lawnmower', lawnmower_spacing=-6.0,
                                       lawnmower_legs=3, lawnmower_heading=2.5,
                                       lawnmower_speed=1.0, lawnmower_start=(3.0, -2.0, 7.0)),
    'lawnmower-1-leg': make_trajectory(scenario='lawnmower', lawnmower_legs=1,
                                        lawnmower_leg_length=20.0),
    'excite': make_trajectory(scenario='excite'),
    'excite-blend': make_trajectory(scenario='excite', excite_center=(1.0, 2.0, 5.0, 0.5),
                                     blend_time=10.0, blend_from=(0.0, 0.0, 0.0, 0.0)),
}


def joints(p: Trajectory) -> list[float]:
    """Times where a piece of the path ends and the next begins."""
    if p.scenario == 'waypoints':
        return list(p.path.waypoints[0::4]) + [t - h for t, h in zip(p.path._times,
                                                                  p.path._half_turn)] + \
            [t + h for t, h in zip(p.path._times, p.path._half_turn)]
    if p.scenario == 'lawnmower':
        return list(p.path._starts) + [p.path.ramp_time, p.path.end_time - p.path.ramp_time]
    if p.scenario == 'excite':
        return [0.0, p.path.ramp_time]
    return [0.0]


def horizon(p: Trajectory) -> float:
    return p.end_time + 20.0 if p.end_time is not None else 800.0


@pytest.mark.parametrize('name', CASES)
@settings(max_examples=60, deadline=None)
@given(u=st.floats(0.0, 1.0))
def test_rates_and_accelerations_are_the_derivatives(name, u):
    p = CASES[name]
    t = 1e-3 + u * horizon(p)
    h = 1e-4
    # the jerk jumps at a joint (C2, not C3): central differences across one are O(h)
    assume(all(abs(t - j) > 2 * h for j in joints(p)))
    a, b, c = sample(p, t - h), sample(p, t), sample(p, t + h)
    np.testing.assert_allclose(b.eta_dot, (c.eta - a.eta) / (2 * h), atol=2e-6)
    np.testing.assert_allclose(b.eta_ddot, (c.eta_dot - a.eta_dot) / (2 * h), atol=2e-6)


@pytest.mark.parametrize('name', CASES)
def test_c2_at_every_joint(name):
    p = CASES[name]
    eps = 1e-8
    for t in joints(p):
        if t - eps < 0.0:
            continue
        a, b = sample(p, t - eps), sample(p, t + eps)
        for field in ('eta', 'eta_dot', 'eta_ddot'):
            np.testing.assert_allclose(getattr(a, field), getattr(b, field), atol=1e-6,
                                       err_msg=f'{field} at t = {t}')


@pytest.mark.parametrize('name', ['lawnmower', 'lawnmower-port', 'lawnmower-1-leg', 'excite',
                                  'waypoints', 'waypoints-mixed'])
def test_starts_at_rest(name):
    s = sample(CASES[name], 0.0)
    np.testing.assert_allclose(s.eta_dot, 0.0, atol=1e-15)
    np.testing.assert_allclose(s.eta_ddot, 0.0, atol=1e-15)


def test_waypoint_times_are_honoured_at_rest():
    p = CASES['waypoints-mixed']
    for i in range(len(WAYPOINTS) // 4):
        t, *point = WAYPOINTS[4 * i:4 * i + 4]
        s = sample(p, t)
        np.testing.assert_allclose(s.eta[:3], point, atol=1e-12)
        np.testing.assert_allclose(s.eta_dot[:3], 0.0, atol=1e-12)    # (the yaw may turn)
        np.testing.assert_allclose(s.eta_ddot[:3], 0.0, atol=1e-12)
    # before the first and after the last: at rest at the end points
    np.testing.assert_allclose(sample(p, 200.0).eta[:3], WAYPOINTS[-3:])
    assert p.end_time == 100.0


def test_waypoint_yaw_is_along_each_segment_and_held_without_horizontal_motion():
    p = CASES['waypoints-mixed'].path
    # mid-segment (outside the turn windows) the yaw is the direction of motion
    for t in (20.0, 47.5, 80.0):
        s = p.sample(t)
        assert wrap_angle(s.eta[3] - math.atan2(s.eta_dot[1], s.eta_dot[0])) == \
            pytest.approx(0.0, abs=1e-12)
        assert s.eta_dot[3] == 0.0
    # climb-only first segment: the first valid heading (of the next segment, 45 deg)
    assert p.sample(5.0).eta[3] == pytest.approx(math.pi / 4)
    # the dwell at (5, 5, 3) between 30 s and 35 s: heading between 45 deg and the next
    assert p._headings[2] == p._headings[1] == pytest.approx(math.pi / 4)
    # shortest turns: atan2(-1, -10) is reached by +2.46 rad from 45 deg (not -3.83), and
    # -pi/2 from there by +1.47 rad (not -4.81)
    assert abs(p._headings[4] - p._headings[3]) < math.pi


@settings(max_examples=100, deadline=None)
@given(t=st.floats(0.0, 120.0))
def test_waypoint_yaw_is_c1_and_its_rate_is_bounded(t):
    p = CASES['waypoints-mixed']
    h = 1e-6
    a, b = sample(p, t), sample(p, t + h)
    assert abs(b.eta[3] - a.eta[3]) < 1e-4               # continuous (no wrap jumps)
    assert abs(b.eta_dot[3] - a.eta_dot[3]) < 1e-4       # psi' continuous: C1 (C2 above)


def test_helix_yaw_is_the_tangent():
    for name in ('helix', 'helix-cw'):
        p = CASES[name]
        for t in np.linspace(0.0, 700.0, 37):
            s = sample(p, t)
            assert wrap_angle(s.eta[3] - math.atan2(s.eta_dot[1], s.eta_dot[0])) == \
                pytest.approx(0.0, abs=1e-9)
            assert s.eta_dot[3] == -p.path.angular_rate and s.eta_dot[2] == p.path.descent_rate
            assert math.hypot(s.eta[0], s.eta[1]) == pytest.approx(p.path.radius)


@pytest.mark.parametrize('name', ['lawnmower', 'lawnmower-port', 'lawnmower-1-leg'])
def test_lawnmower_yaw_is_along_the_path_and_the_geometry_is_a_survey(name):
    p = CASES[name]
    path: Lawnmower = p.path
    for t in np.arange(0.0, path.end_time + 10.0, 0.25):
        s = sample(p, t)
        assert s.eta[2] == path.start[2] and s.eta_dot[2] == 0.0
        speed = math.hypot(s.eta_dot[0], s.eta_dot[1])
        assert speed <= path.speed * (1.0 + 1e-12)
        if speed > 1e-9:
            assert wrap_angle(s.eta[3] - math.atan2(s.eta_dot[1], s.eta_dot[0])) == \
                pytest.approx(0.0, abs=1e-9)
    # leg k runs from start + k spacing (starboard) along +-heading, and it ends at rest
    h = path.heading
    d0 = np.array([math.cos(h), math.sin(h)])
    across = np.array([-math.sin(h), math.cos(h)])
    start = np.array(path.start[:2])
    for k, (t0, kind, _) in enumerate(x for x in path._pieces if x[1] == 'leg'):
        expected = start + k * path.spacing * across + (k % 2) * path.leg_length * d0
        np.testing.assert_allclose(sample(p, t0).eta[:2], expected, atol=1e-9)
    legs = path.legs
    end = start + (legs - 1) * path.spacing * across + (legs % 2) * \
        path.leg_length * d0
    final = sample(p, path.end_time)
    np.testing.assert_allclose(final.eta[:2], end, atol=1e-9)
    np.testing.assert_allclose(final.eta_dot, 0.0, atol=1e-12)


def _body_motion(s):
    nu = world_to_body(s.eta[3], s.eta_dot)
    r = s.eta_dot[3]
    nu_dot = world_to_body(s.eta[3], s.eta_ddot) + np.array([r * nu[1], -r * nu[0], 0, 0])
    return nu, nu_dot


def _regressor(nu, nu_dot):
    """docs/control.md 4 with perfect tracking (nu_r = nu): columns m11, m22, m33, m44, Xu, Yv,
    Zw, Nr, Xuu, Yvv, Zww, Nrr."""
    u, v, w, r = nu
    ud, vd, wd, rd = nu_dot
    y = np.zeros((4, 12))
    y[0, [0, 1, 4, 8]] = [ud, -v * r, u, abs(u) * u]
    y[1, [1, 0, 5, 9]] = [vd, u * r, v, abs(v) * v]
    y[2, [2, 6, 10]] = [wd, w, abs(w) * w]
    y[3, [3, 1, 0, 7, 11]] = [rd, v * u, -u * v, r, abs(r) * r]
    return y


def test_excite_is_persistently_exciting_the_circle_is_not():
    def min_eig(p):
        gram = np.zeros((12, 12))
        for t in np.arange(0.0, 600.0, 0.1):
            y = _regressor(*_body_motion(sample(p, t)))
            gram += y.T @ y
        d = np.sqrt(np.diag(gram))
        d[d == 0.0] = 1.0
        return np.linalg.eigvalsh(gram / np.outer(d, d)).min()
    assert min_eig(CASES['excite']) > 0.02
    assert min_eig(make_trajectory(scenario='paper-circle')) < 1e-9


def test_excite_moves_every_axis_with_varying_speed():
    p = CASES['excite']
    nus = np.array([_body_motion(sample(p, t))[0] for t in np.arange(100.0, 700.0, 0.5)])
    assert np.all(np.std(nus, axis=0) > [0.1, 0.1, 0.2, 0.1])
    assert np.all(np.max(np.abs(nus), axis=0) > [0.3, 0.3, 0.5, 0.25])


def test_excite_starts_at_rest_at_its_center():
    p = Excite(center=(1.0, -2.0, 3.0, 0.4))
    s = p.sample(0.0)
    np.testing.assert_allclose(s.eta, [1.0, -2.0, 3.0, 0.4])
    np.testing.assert_allclose(s.eta_dot, 0.0)


@pytest.mark.parametrize('kwargs,match', [
    ({'waypoints': (0.0, 0.0, 0.0, 0.0)}, 'waypoints must be a flat list'),
    ({'waypoints': (0.0, 0.0, 0.0, 0.0, 1.0, 1.0, 1.0)}, 'waypoints must be a flat list'),
    ({'waypoints': (0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 1.0, 1.0)}, 'waypoints times must increase'),
    ({'waypoints': (0.0, 0.0, 0.0, math.nan, 1.0, 1.0, 1.0, 1.0)}, r'waypoints\[3\] must be '
                                                                    'finite'),
    ({'waypoint_turn_fraction': 0.6}, 'waypoint_turn_fraction must be <= 0.5'),
    ({'lawnmower_legs': 0}, 'lawnmower_legs must be an integer >= 1'),
    ({'lawnmower_speed': 0.0}, 'lawnmower_speed must be > 0'),
    ({'lawnmower_spacing': 0.0}, 'lawnmower_spacing must not be 0'),
    ({'lawnmower_leg_length': 5.0}, 'lawnmower_leg_length .* must be at least'),
    ({'lawnmower_start': (0.0, 0.0)}, 'lawnmower_start must have 3'),
    ({'excite_amplitude': (1.0, -1.0, 1.0, 1.0)}, r'excite_amplitude\[1\] must be >= 0'),
    ({'excite_center': (0.0, 0.0, 0.0)}, 'excite_center must have 4'),
    ({'excite_frequency': 0.0}, 'excite_frequency must be > 0'),
    ({'ramp_time': 0.0}, 'ramp_time must be > 0'),
    ({'scenario': 'zigzag'}, 'scenario must be one of'),
])
def test_invalid_new_trajectory_parameters_are_refused(kwargs, match):
    with pytest.raises(ValueError, match=match):
        make_trajectory(**kwargs)


def test_waypoint_path_refuses_a_bad_turn_fraction_by_name():
    with pytest.raises(ValueError, match='waypoint_turn_fraction must be > 0'):
        WaypointPath(turn_fraction=0.0)


@pytest.mark.parametrize('scenario', SCENARIOS)
def test_every_scenario_is_a_node_parameter_choice_with_valid_defaults(scenario):
    cfg = TRAJECTORY_PARAMETERS.build_from({'scenario': scenario})
    s = sample(cfg.trajectory, 12.345)
    assert all(np.all(np.isfinite(v)) for v in (s.eta, s.eta_dot, s.eta_ddot))


def test_source_yaml_declares_exactly_the_node_defaults():
    path = Path(__file__).resolve().parents[1] / 'config' / 'trajectory.yaml'
    (key, section), = yaml.safe_load(path.read_text()).items()
    assert key == '/**/trajectory'
    values = section['ros__parameters']
    assert values == TRAJECTORY_PARAMETERS.defaults()
    for name, value in values.items():
        assert type(value) is type(TRAJECTORY_PARAMETERS.defaults()[name]), name


@pytest.mark.parametrize('params', [
    # blend_from's yaw is -2.5, the path's pi/3: the shortest turn crosses +-pi
    make_trajectory(scenario='paper-spiral', blend_time=30.0, blend_from=(1.0, -2.0, 0.5, -2.5)),
    # the path's own yaw crosses +-pi during the blend
    make_trajectory(scenario='helix', angular_rate=0.2, blend_time=30.0,
                     blend_from=(0.0, 0.0, 0.0, 2.0)),
])
def test_blend_yaw_is_continuous_across_the_wrap(params):
    np.testing.assert_allclose(sample(params, 0.0).eta, params.blend_from)
    h = 1e-4
    for t in np.arange(1e-3, 60.0, 0.0137):
        a, b, c = sample(params, t - h), sample(params, t), sample(params, t + h)
        np.testing.assert_allclose(b.eta_dot, (c.eta - a.eta) / (2 * h), atol=1e-6)
    after = sample(params, 45.0)
    path = sample(dataclasses.replace(params, blend_time=0.0), 45.0)
    assert wrap_angle(after.eta[3] - path.eta[3]) == pytest.approx(0.0, abs=1e-12)
    np.testing.assert_array_equal(after.eta[:3], path.eta[:3])
