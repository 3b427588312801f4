"""control_rate: the controller at its own rate from the newest predicted state; its
configuration, the gain rule it is given, and the node in-process."""
import math

import numpy as np
import pytest
from controller_harness import PAPER, ControllerUnderTest, samples

from auv_adaptive_control.controller_config import (
    CONTROLLER_PARAMETERS,
    build_for_measured_rate,
)
from auv_adaptive_control.controller_core import ControllerCore
from auv_adaptive_control.gain_rule import gains_for_rate, rule_period_and_delay
from auv_adaptive_control.laws.base import PAPER_K_D, PAPER_LAMBDA
from auv_adaptive_control.prediction import NominalModel, StatePredictor
from auv_adaptive_control.rate_monitor import timeout_problem
from auv_common.core import frames
from auv_common.ros.messages import reference_message, reference_window

MASS = (100.0, 109.0, 125.0, 28.8)
DAMPING = (10.0, 0.0, 10.0, 1.8)
SLOTINE = {'law': 'slotine-li', 'nominal_mass': list(MASS),
           'nominal_damping_linear': list(DAMPING)}


# --- configuration (pure) -------------------------------------------------------------
def test_default_is_no_control_rate():
    cfg = CONTROLLER_PARAMETERS.build_from({})
    assert cfg.control_rate == 0.0 and cfg.control_period is None
    assert cfg.odom_delay_compensation and cfg.max_prediction == 0.5


@pytest.mark.parametrize('values, reason', [
    ({'control_rate': -1.0}, 'control_rate'),
    ({'control_rate': float('nan')}, 'control_rate'),
    ({'control_rate': 5000.0}, 'control_rate'),
    ({'control_rate': 2.0}, 'not faster than output_timeout 0.3 s'),
    ({'control_rate': 20.0, 'output_timeout': 0.05}, 'not faster than output_timeout'),
    ({'max_prediction': 0.0}, 'max_prediction'),
    ({'max_prediction': 3.0}, 'max_prediction'),
    ({'max_prediction': float('inf')}, 'max_prediction'),
])
def test_bad_control_rate_settings_are_refused_with_the_reason(values, reason):
    with pytest.raises(ValueError, match=reason):
        CONTROLLER_PARAMETERS.build_from(values)


def test_auto_gains_are_for_the_control_rate_and_the_delay_left_after_prediction():
    auto = {**SLOTINE, 'gain_preset': 'auto', 'expected_odom_rate': 5.0,
            'expected_odom_delay': 0.1}
    cfg = CONTROLLER_PARAMETERS.build_from({**auto, 'control_rate': 20.0})
    # the newest state is at most 0.1 + 0.2 s old: within max_prediction, nothing left
    assert (cfg.law.k_d, cfg.law.lam) == gains_for_rate('slotine-li', 0.05, 0.0, MASS,
                                                         PAPER_K_D, PAPER_LAMBDA, DAMPING)
    short = CONTROLLER_PARAMETERS.build_from({**auto, 'control_rate': 20.0,
                                              'max_prediction': 0.25})
    assert short.law.lam == gains_for_rate('slotine-li', 0.05, 0.05, MASS, PAPER_K_D,
                                           PAPER_LAMBDA, DAMPING)[1]
    # without prediction the feedback is as new as the odometry: its rate and delay
    off = CONTROLLER_PARAMETERS.build_from({**auto, 'control_rate': 20.0,
                                            'odom_delay_compensation': False})
    assert off.law.lam == CONTROLLER_PARAMETERS.build_from(auto).law.lam
    assert off.law.lam == gains_for_rate('slotine-li', 0.2, 0.1, MASS, PAPER_K_D,
                                         PAPER_LAMBDA, DAMPING)[1]
    # no expected rate: no gains (and no command) until the odometry is measured, then
    # for the control rate and the delay left after prediction (none here)
    alone = {**SLOTINE, 'gain_preset': 'auto', 'control_rate': 50.0}
    waiting = CONTROLLER_PARAMETERS.build_from(alone)
    assert waiting.gains_await_rate and waiting.gains_follow_odometry
    measured = build_for_measured_rate(CONTROLLER_PARAMETERS.values(alone), 0.2, 0.1)
    assert measured.law.lam == gains_for_rate('slotine-li', 0.02, 0.0, MASS, PAPER_K_D,
                                              PAPER_LAMBDA, DAMPING)[1]


def test_rule_period_and_delay():
    assert rule_period_and_delay(0.2, 0.1) == (0.2, 0.1)
    assert rule_period_and_delay(0.2, 0.1, 0.05, True, 0.5) == (0.05, 0.0)
    assert rule_period_and_delay(0.2, 0.4, 0.05, True, 0.5) == pytest.approx((0.05, 0.1))
    assert rule_period_and_delay(0.2, 0.1, 0.05, False, 0.5) == (0.2, 0.1)
    with pytest.raises(ValueError, match='odometry rate'):
        rule_period_and_delay(None, 0.1, 0.05, False, 0.5)


def test_timeouts_with_a_control_rate():
    # commands come at the control rate: output_timeout is not the odometry's concern
    assert timeout_problem(0.4, 0.3, 0.5, control_period=0.05, delay=0.05,
                           stale_timeout=0.5) is None
    assert 'output_timeout' in timeout_problem(0.4, 0.3, 0.5)
    text = timeout_problem(0.4, 0.3, 0.5, control_period=0.05, delay=0.1, stale_timeout=0.5)
    assert 'stale_timeout 0.5 s' in text and 'output_timeout' not in text


# --- the node in-process, through its topics ----------------------------------------------
DT = 10_000_000
MS = 1_000_000
RATE = {**PAPER, 'control_rate': 20.0}
MOVING = {'nu': (0.5, 0.0, 0.0, 0.1)}


def _under_test(context, extra=None):
    return ControllerUnderTest(context, {**RATE, **(extra or {})})


def _window(n=300):
    return samples(n, psi=1.0, velocity=(1.0, 0.0, 0.0, 0.0))


@pytest.fixture
def rate_node(ros_context):
    c = _under_test(ros_context)
    yield c
    c.close()


@pytest.mark.dds
def test_commands_come_from_the_newest_state_predicted_to_their_time(rate_node):
    c = rate_node
    cfg = CONTROLLER_PARAMETERS.build_from(RATE)
    core = ControllerCore(cfg)
    predictor = StatePredictor(NominalModel(cfg.nominal_mass, cfg.nominal_damping_linear,
                                            cfg.nominal_damping_quadratic), cfg.max_prediction)
    c.set_clock(100 * MS)
    c.reference(0, window=_window())
    ref = reference_window(reference_message(0, DT, _window(), frames.WORLD_FRAME))
    c.odom(0, **MOVING)                               # 100 ms late
    c.take_ready()
    assert not any(np.any(tau) for _, tau in c.wrenches())   # the timer commands
    eta, eta_dot = frames.state_values_from_odometry(*frames.odometry_fields(
        np.array([0.0, 9.0, 9.0, 1.0]), np.array(MOVING['nu'])))
    core.step_values(0, eta, eta_dot, ref.values_at(0))       # the estimator's step
    predictor.set_sample(0, eta, eta_dot)
    for t in (150 * MS, 200 * MS, 250 * MS):
        c.set_clock(t)
        tau = c.wait_command(t)
        eta_p, eta_dot_p = predictor.predict(t)
        want = core.command_values(t, eta_p, eta_dot_p, ref.values_at(t))
        predictor.record_command(t, want)
        np.testing.assert_array_equal(tau, want)
    assert eta_p[0] > 0.05                            # it was predicted (0.25 s at 0.5 m/s)
    c.spin_until(lambda: len(c.estimates) >= 3, 10.0, 'the estimates')
    np.testing.assert_array_equal(c.estimates.messages[-1].data, core.theta_hat)
    # a resent sample is not a new one: the estimate does not move
    c.odom(0, **MOVING)
    c.set_clock(300 * MS)
    c.wait_command(300 * MS)
    c.spin_until(lambda: len(c.estimates) >= 4, 10.0, 'the estimate')
    np.testing.assert_array_equal(c.estimates.messages[-1].data, core.theta_hat)
    assert len([t for t, tau in c.wrenches() if t < 300 * MS and np.any(tau)]) == 3


@pytest.mark.dds
def test_a_stale_state_gives_no_command_and_the_supervisor_goes_stale(rate_node):
    c = rate_node
    c.set_clock(0)
    c.reference(0, window=_window())
    c.odom(0, **MOVING)
    c.set_clock(50 * MS)
    c.wait_command(50 * MS)
    # the odometry stops: commands until the state is older than stale_timeout (0.5 s)
    for t in range(100 * MS, 1200 * MS, 50 * MS):
        c.set_clock(t)
        c.reference(t, window=_window())
        c.take_ready()                          # the control timer due now
    c.wait_state('STALE')
    c.spin_until(lambda: c.wrenches()[-1][0] >= 1100 * MS, 10.0, 'the safe output')
    law = [t for t, tau in c.wrenches() if np.any(tau)]
    assert max(law) <= 500 * MS
    last = c.wrenches()[-1]
    assert last[0] > 500 * MS and not np.any(last[1])       # the safe output: zero


@pytest.mark.dds
def test_the_timer_commands_at_the_control_rate_on_sim_time(rate_node):
    c = rate_node
    for k in range(0, 201):                   # 2 s of sim time in 10 ms steps
        t = k * DT
        c.set_clock(t)
        if k % 10 == 0:
            c.reference(t, window=_window())
        if k % 20 == 10:                      # 5 Hz odometry, 100 ms late
            c.odom(t - 100 * MS, eta=(0.001 * k, 9.0, 9.0, 1.0))
        c.take_ready()                        # the control timer due now
    law = [t for t, tau in c.wrenches() if np.any(tau)]
    assert len(law) == len(set(law))
    gaps = np.diff(law)
    # 20 Hz on the node clock from the first command on
    assert len(law) >= 35 and np.all(np.abs(gaps - 50 * MS) <= 10 * MS), gaps
    assert all(math.isfinite(v) for _, tau in c.wrenches() for v in tau)


@pytest.mark.dds
@pytest.mark.parametrize('extra, warning', [
    ({}, 'commands at 20 Hz with 0 s of the odometry delay left after prediction '
         '(odometry at 5 Hz, 0.1 s late) are too slow'),
    ({'odom_delay_compensation': False}, 'odometry at 5 Hz, 0.1 s late, is too slow'),
    ({'gain_preset': 'auto', 'expected_odom_rate': 5.0, 'expected_odom_delay': 0.1}, ''),
])
def test_the_rate_warning_is_for_the_control_rate(ros_context, extra, warning):
    c = _under_test(ros_context, {'law': 'slotine-li', **extra})
    try:
        for k in range(12):                        # 5 Hz, 100 ms late
            t = k * 200 * MS
            c.set_clock(t + 100 * MS)
            c.reference(t, window=_window())
            c.odom(t, eta=(0.001 * k, 9.0, 9.0, 1.0))
            c.take_ready()
        values = c.wait_status(lambda s: s.values['odom_rate_hz'] != '', 'a measured rate',
                               since=len(c.statuses())).values
        assert float(values['odom_rate_hz']) == pytest.approx(5.0)
        assert values['rate_warning'].startswith(warning) if warning else \
            values['rate_warning'] == '', values['rate_warning']
    finally:
        c.close()
