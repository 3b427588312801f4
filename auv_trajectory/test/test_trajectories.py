import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from auv_trajectory.trajectories import (
    SCENARIOS,
    make_trajectory,
    sample,
    sample_values,
    smoothstep5,
)

CASES = [make_trajectory(scenario='paper-circle'), make_trajectory(scenario='paper-spiral'),
         make_trajectory(scenario='paper-spiral', blend_time=30.0,
                          blend_from=(1.0, -2.0, 0.5, -2.5))]


def test_paper_case_1_and_2_values():
    c = sample(CASES[0], 100.0)
    np.testing.assert_allclose(c.eta, [10 * math.sin(1.0), 10 * math.cos(1.0), 10.0, math.pi / 3])
    s = sample(CASES[1], 100.0)
    assert s.eta[2] == 100.0 and s.eta_dot[2] == 1.0


@pytest.mark.parametrize('params', CASES)
@given(t=st.floats(0.5, 200.0))
def test_rates_and_accelerations_are_the_derivatives(params, t):
    h = 1e-4
    a, b, c = sample(params, t - h), sample(params, t), sample(params, t + h)
    np.testing.assert_allclose(b.eta_dot, (c.eta - a.eta) / (2 * h), atol=1e-5)
    np.testing.assert_allclose(b.eta_ddot, (c.eta_dot - a.eta_dot) / (2 * h), atol=1e-5)


def test_blend_starts_at_rest_at_the_start_pose_and_joins_the_path_smoothly():
    p = CASES[2]
    s0 = sample(p, 0.0)
    np.testing.assert_allclose(s0.eta, p.blend_from)
    np.testing.assert_allclose(s0.eta_dot, 0.0)
    np.testing.assert_allclose(s0.eta_ddot, 0.0)
    path = make_trajectory(scenario='paper-spiral')
    for t in (30.0 - 1e-7, 30.0):
        a, b = sample(p, t), sample(path, t)
        np.testing.assert_allclose(a.eta_dot, b.eta_dot, atol=1e-5)
        np.testing.assert_allclose(a.eta_ddot, b.eta_ddot, atol=1e-5)


VALUE_CASES = CASES + [make_trajectory(scenario=s) for s in SCENARIOS
                       if not s.startswith('paper')] + [
    make_trajectory(scenario='paper-circle', blend_time=10.0, blend_from=(0.0, 0.0, 0.0, 0.0)),
    make_trajectory(scenario='paper-circle', blend_time=10.0, blend_from=(0, 0, 0, 6.5))]


@pytest.mark.parametrize('params', VALUE_CASES)
def test_sample_values_are_the_numbers_of_sample(params):
    # before, across and after a blend; the offline loop's fast path returns tuples
    for t in (0.0, 0.01, 9.99, 10.0, 10.01, 55.5, 300.0):
        s = sample(params, t)
        got = sample_values(params, t)
        assert [list(map(float, v)) for v in got] == [s.eta.tolist(), s.eta_dot.tolist(),
                                                      s.eta_ddot.tolist()], t


def test_smoothstep_end_conditions():
    assert smoothstep5(0.0) == (0.0, 0.0, 0.0) and smoothstep5(1.0) == (1.0, 0.0, 0.0)
    v, d, dd = smoothstep5(0.5)
    assert v == pytest.approx(0.5) and d == pytest.approx(1.875) and dd == pytest.approx(0.0)


@pytest.mark.parametrize('kwargs,match', [
    ({'scenario': 'square'}, 'scenario must be one of'),
    ({'radius': -1.0}, 'radius must be >= 0'),
    ({'blend_time': float('inf')}, 'blend_time must be finite'),
    ({'blend_from': (0, 0, 0)}, 'blend_from must have 4'),
])
def test_invalid_trajectory_parameters_are_refused(kwargs, match):
    with pytest.raises(ValueError, match=match):
        make_trajectory(**kwargs)


@pytest.mark.parametrize('scenario,blend_time', [('paper-circle', 0.0), ('paper-spiral', 0.0),
                                                 ('paper-circle', 5.0)])
def test_sampling_at_every_time_at_once_is_sampling_each(scenario, blend_time):
    from auv_trajectory.trajectories import sample_values_at
    p = make_trajectory(scenario, blend_time=blend_time, blend_from=(1.0, 2.0, 3.0, 0.5))
    t = np.arange(7 + int(blend_time * 100), 4000, 7) * 0.01     # from after the blend
    at_once = sample_values_at(p, t)
    assert at_once is not None and all(a.shape == (len(t), 4) for a in at_once)
    each = [np.array([sample_values(p, float(ti))[i] for ti in t]) for i in range(3)]
    for a, b in zip(at_once, each):      # numpy's sine and cosine for math's
        np.testing.assert_allclose(a, b, rtol=1e-14, atol=1e-14)


def test_sampling_at_once_declines_what_it_cannot_sample_so():
    from auv_trajectory.trajectories import sample_values_at
    t = np.arange(100) * 0.01
    assert sample_values_at(make_trajectory('helix'), t) is None          # no float path
    blended = make_trajectory('paper-circle', blend_time=5.0, blend_from=(1.0, 2.0, 3.0, 0.5))
    assert sample_values_at(blended, t) is None                 # the blend acts at t[0]
    assert sample_values_at(make_trajectory('paper-circle'), t[:0]) is None
