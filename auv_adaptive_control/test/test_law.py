import math

import numpy as np
import pytest

from auv_adaptive_control.laws.base import AdaptiveController
from auv_adaptive_control.laws.paper import (
    GAMMA_PRESETS,
    PAPER_ALPHA_TRUE,
    PaperLawParams,
    paper_law,
    paper_regressor,
)
from auv_common.core.reference import ReferenceSample, ReferenceWindow


def ref(eta=(1.0, 2.0, 3.0, 0.5), d=(0.1, -0.2, 1.0, 0.01), dd=(-0.01, 0.02, 0.0, 0.0)):
    return ReferenceSample(np.array(eta), np.array(d), np.array(dd))


def test_regressor_structure_matches_eq_37():
    r = ref()
    y = paper_regressor(r)
    assert y.shape == (4, 8)
    for i in range(4):
        assert y[i, 2 * i] == r.eta_ddot[i]
        assert y[i, 2 * i + 1] == abs(r.eta_dot[i]) * r.eta_dot[i]
        others = [j for j in range(8) if j not in (2 * i, 2 * i + 1)]
        assert not y[i, others].any()


def test_feedforward_with_true_parameters_is_inverse_dynamics_of_desired_motion():
    r = ref()
    alpha = np.array(PAPER_ALPHA_TRUE)
    out = paper_law(r.eta.copy(), r.eta_dot.copy(), r, alpha, PaperLawParams())
    m = alpha[0::2]
    d = alpha[1::2]
    np.testing.assert_allclose(out.tau, m * r.eta_ddot + d * np.abs(r.eta_dot) * r.eta_dot)
    np.testing.assert_allclose(out.s, 0.0)
    np.testing.assert_allclose(out.theta_rate, 0.0)


def test_sliding_variable_and_pd_term():
    r = ref()
    p = PaperLawParams()
    eta = r.eta + np.array([0.1, 0.0, -0.2, 0.0])
    out = paper_law(eta, r.eta_dot.copy(), r, np.zeros(8), p)
    np.testing.assert_allclose(out.s, np.array(p.lam) * [0.1, 0.0, -0.2, 0.0])
    np.testing.assert_allclose(out.tau, -np.array(p.k_d) * out.s)


def test_yaw_error_is_wrapped():
    r = ref(eta=(0, 0, 0, math.pi - 0.01))
    eta = np.array([0, 0, 0, -math.pi + 0.01])
    out = paper_law(eta, r.eta_dot.copy(), r, np.zeros(8), PaperLawParams())
    assert out.s[3] == pytest.approx(20.0 * 0.02)


def test_printed_gamma_never_adapts_d22_m33_d33():
    ctrl = AdaptiveController(PaperLawParams(gamma=GAMMA_PRESETS['paper']))
    theta0 = ctrl.theta_hat.copy()
    rng = np.random.default_rng(1)
    for k in range(50):
        r = ref(d=tuple(rng.normal(size=4)), dd=tuple(rng.normal(size=4)))
        ctrl.update(k * 10_000_000, r.eta + rng.normal(size=4), rng.normal(size=4), r)
    changed = ctrl.theta_hat != theta0
    assert list(changed) == [True, True, True, False, False, False, True, True]


def test_euler_integration_of_the_estimate_between_samples():
    p = PaperLawParams(gamma=GAMMA_PRESETS['recommended'])
    ctrl = AdaptiveController(p)
    r = ref()
    eta = r.eta + 0.1
    first = ctrl.update(0, eta, r.eta_dot.copy(), r)
    theta0 = ctrl.theta_hat.copy()
    ctrl.update(20_000_000, eta, r.eta_dot.copy(), r)
    np.testing.assert_allclose(ctrl.theta_hat, theta0 + 0.02 * first.theta_rate)
    with pytest.raises(ValueError, match='not after'):
        ctrl.update(20_000_000, eta, r.eta_dot.copy(), r)


def test_long_gap_freezes_estimate():
    ctrl = AdaptiveController(PaperLawParams(gamma=GAMMA_PRESETS['recommended']))
    r = ref()
    ctrl.update(0, r.eta + 1.0, r.eta_dot.copy(), r)
    theta = ctrl.theta_hat.copy()
    ctrl.update(5_000_000_000, r.eta + 1.0, r.eta_dot.copy(), r)
    np.testing.assert_array_equal(ctrl.theta_hat, theta)


@pytest.mark.parametrize('field,value,match', [
    ('k_d', (1.0, 2.0, 3.0), 'k_d must have 4'),
    ('k_d', (1.0, 0.0, 3.0, 4.0), r'k_d\[1\] must be > 0'),
    ('lam', (1.0, 2.0, float('nan'), 4.0), r'lambda\[2\] must be finite'),
    ('gamma', (1.0,) * 7 + (-1.0,), r'gamma\[7\] must be >= 0'),
    ('alpha0', (1.0,) * 9, 'alpha0 must have 8'),
])
def test_invalid_gains_are_refused_with_the_reason(field, value, match):
    with pytest.raises(ValueError, match=match):
        PaperLawParams(**{field: value})


def test_reference_window_exact_interpolated_and_out_of_range():
    a, b = ref(eta=(0, 0, 0, 3.1)), ref(eta=(1, 2, 3, -3.1))
    w = ReferenceWindow((100, 200), (a, b))
    assert w.sample_at(100) is a and w.sample_at(200) is b
    mid = w.sample_at(150)
    np.testing.assert_allclose(mid.eta[:3], [0.5, 1.0, 1.5])
    # yaw interpolates across the +-pi cut, not through zero
    assert abs(abs(mid.eta[3]) - math.pi) < 1e-9
    with pytest.raises(ValueError, match='outside'):
        w.sample_at(201)
    with pytest.raises(ValueError, match='increase'):
        ReferenceWindow((2, 1), (a, b))
