import numpy as np
import pytest

from auv_common.core.metrics import RunLog, Summary, max_abs_difference, summarize


def log_with_error(err_x, dt=0.01):
    n = len(err_x)
    eta = np.zeros((n, 4))
    eta[:, 0] = err_x
    return RunLog(t_ns=np.arange(n) * int(dt * 1e9), eta=eta, eta_d=np.zeros((n, 4)),
                  tau_body=np.ones((n, 4)), theta_hat=np.ones((n, 2)), names=['a', 'b'],
                  theta_true=[1.0, 2.0], law_frame='body')


def test_settle_time_is_last_time_at_or_above_threshold():
    log = log_with_error(np.zeros(4), dt=1.0)
    log.eta[:, 0] = [1.0, 0.1, 0.05, 0.0]      # exactly 0.1 counts as "at or above"
    log.eta[:, 1] = [0.0, 0.0, 0.0, 0.5]       # still above at the end
    assert summarize(log)['settle_time_s']['0.1'] == {'x': 1.0, 'y': None, 'z': 0.0, 'psi': 0.0}


def test_a_summary_fed_in_blocks_of_stacked_runs_is_each_runs_summary():
    """The batch's use: N runs side by side, a few steps at a time."""
    rng = np.random.default_rng(3)
    logs = [log_with_error(np.r_[np.full(2000, 1.0), rng.normal(0, 0.05, 5501)])
            for _ in range(3)]
    for log in logs:
        log.tau_body = rng.normal(0.0, 10.0, log.tau_body.shape)
        log.law_frame = 'world'
    t = logs[0].t_ns / 1e9
    err = np.stack([log.errors() for log in logs], axis=2)
    tau = np.stack([log.law_force() for log in logs], axis=2)
    summary = Summary(3)
    for k in range(0, len(t), 256):
        summary.add(t[k:k + 256], err[k:k + 256], tau[k:k + 256])
    got = summary.results(np.ones((2, 3)), ['a', 'b'], [[1.0, 2.0]] * 3, 'world')
    for log, s in zip(logs, got):
        assert max_abs_difference(s, summarize(log)) < 1e-12


def test_summary_keys_and_rms_after_50s():
    err = np.r_[np.full(5000, 3.0), np.full(5001, 0.02)]
    s = summarize(log_with_error(err))
    assert s['rms_error_after_50s']['x'] == pytest.approx(0.02)
    assert s['settle_time_s']['0.1']['x'] == pytest.approx(49.99)
    assert s['settle_time_s']['0.01']['x'] is None
    assert s['tau_at_20s'] == {'x': 1.0, 'y': 1.0, 'z': 1.0, 'psi': 1.0}
    assert s['alpha_hat_final'] == {'a': 1.0, 'b': 1.0} and s['alpha_true'] == {'a': 1.0, 'b': 2.0}


def test_world_frame_force_is_rotated_back_from_the_body_command():
    log = log_with_error(np.zeros(3))
    log.law_frame = 'world'
    log.eta[:, 3] = np.pi / 2
    log.tau_body[:] = [1.0, 0.0, 0.0, 0.0]
    np.testing.assert_allclose(log.law_force()[0], [0.0, 1.0, 0.0, 0.0], atol=1e-15)


def test_short_run_reports_nulls_not_zeros():
    s = summarize(log_with_error(np.zeros(100)))
    assert s['rms_error_after_50s']['x'] is None and s['tau_at_20s']['x'] is None


def test_max_abs_difference():
    a = {'x': 1.0, 'y': {'z': None}}
    assert max_abs_difference(a, {'x': 1.5, 'y': {'z': None}}) == 0.5
    assert max_abs_difference(a, {'x': 1.0, 'y': {'z': 0.0}}) == float('inf')
