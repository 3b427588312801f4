"""The gain rule: its discrete-time loop against a fine-step simulation of the same
sampled, delayed loop; the gains it gives keep the margin and no more is given up."""
import math

import numpy as np
import pytest

from auv_adaptive_control.gain_rule import (
    closed_loop_radius,
    converges,
    gains_for_rate,
    loop_gains,
    robust,
)
from auv_adaptive_control.laws.base import PAPER_K_D, PAPER_LAMBDA
from auv_common.core.vehicle_parameters import DAMPING_LINEAR as DAMPING
from auv_common.core.vehicle_parameters import MASS


def simulated_growth(kp, kv, mass, damping, period, delay, periods=240, sub=200):
    """|state| growth per period of M e'' + d e' = u, with u computed from the state
    sampled every period and applied ``delay`` later, by a fine explicit integration."""
    h = period / sub
    e, v, t = 1.0, 0.0, 0.0
    pending = []          # (apply time, u)
    u = 0.0
    norms = []
    for k in range(periods * sub):
        if k % sub == 0:
            pending.append((t + delay - 1e-12, -kp * e - kv * v))
            norms.append(math.hypot(e, v))
        while pending and pending[0][0] <= t:
            u = pending.pop(0)[1]
        # midpoint step: exact enough at 200 steps a period
        a1 = (u - damping * v) / mass
        vm = v + 0.5 * h * a1
        e, v = e + h * vm, v + h * (u - damping * vm) / mass
        t += h
    # the slowest-decaying (or growing) mode dominates the second half: its rate is the
    # slope of log |state| (a fit, as an oscillating mode's norm wobbles period to period)
    tail = np.log(norms[periods // 2:])
    return float(np.exp(np.polyfit(np.arange(len(tail)), tail, 1)[0]))


@pytest.mark.parametrize('law,axis,period,delay', [
    ('slotine-li', 0, 0.2, 0.1), ('slotine-li', 3, 0.1, 0.0), ('paper', 0, 0.1, 0.0),
    ('paper', 2, 0.2, 0.3), ('slotine-li', 2, 0.05, 0.12)])
def test_radius_matches_a_fine_simulation_of_the_loop(law, axis, period, delay):
    # around the stability limit (Lambda where the radius crosses 1): both sides
    low, high = 1e-3, 1e3
    for _ in range(60):
        mid = (low * high) ** 0.5
        stable = converges(law, PAPER_K_D[axis], mid, MASS[axis], period, delay, 1.0,
                           DAMPING[axis])
        low, high = (mid, high) if stable else (low, mid)
    for scale, stable in ((0.5, True), (1.5, False)):
        kp, kv = loop_gains(law, PAPER_K_D[axis], scale * low, MASS[axis])
        rho = closed_loop_radius(kp, kv, MASS[axis], period, delay, DAMPING[axis])
        growth = simulated_growth(kp, kv, MASS[axis], DAMPING[axis], period, delay)
        assert (rho < 1.0) is stable and (growth < 1.0) is stable
        assert growth == pytest.approx(rho, abs=0.01)


def test_default_gains_stay_where_they_converge_with_margin():
    k_d, lam = gains_for_rate('slotine-li', 0.01, 0.0, MASS, PAPER_K_D, PAPER_LAMBDA, DAMPING)
    assert k_d == PAPER_K_D and lam == PAPER_LAMBDA


@pytest.mark.parametrize('law', ['paper', 'slotine-li'])
@pytest.mark.parametrize('period,delay', [(0.2, 0.1), (0.5, 0.0), (0.1, 0.05)])
def test_rule_keeps_the_margin_and_gives_up_no_more_than_needed(law, period, delay):
    k_d, lam = gains_for_rate(law, period, delay, MASS, PAPER_K_D, PAPER_LAMBDA, DAMPING)
    for i in range(4):
        assert robust(law, k_d[i], lam[i], MASS[i], period, delay, DAMPING[i])
        if lam[i] < PAPER_LAMBDA[i]:
            assert not robust(law, k_d[i], 1.01 * lam[i], MASS[i], period, delay, DAMPING[i])
    # at 5 Hz the defaults do not even converge: the rule is needed
    assert not all(converges(law, PAPER_K_D[i], PAPER_LAMBDA[i], MASS[i], 0.2, 0.1, 1.0,
                             DAMPING[i]) for i in range(4))


def test_bad_inputs_are_refused():
    with pytest.raises(ValueError, match='sample period'):
        gains_for_rate('paper', 0.0, 0.0, MASS, PAPER_K_D, PAPER_LAMBDA)
    with pytest.raises(ValueError, match='law must be'):
        gains_for_rate('lqr', 0.1, 0.0, MASS, PAPER_K_D, PAPER_LAMBDA)
    assert np.isfinite(closed_loop_radius(1.0, 1.0, 1.0, 0.1, 0.25))


def test_gain_preset_auto_is_the_rule_applied_in_the_controller_config():
    from auv_adaptive_control.controller_config import (
        CONTROLLER_PARAMETERS,
        build_for_measured_rate,
    )
    base = {'law': 'slotine-li', 'nominal_mass': list(MASS),
            'nominal_damping_linear': list(DAMPING)}
    rule = gains_for_rate('slotine-li', 0.2, 0.1, MASS, PAPER_K_D, PAPER_LAMBDA, DAMPING)
    # the measured rate is taken 20 % slower and later: its jitter keeps the margins
    slack = gains_for_rate('slotine-li', 0.24, 0.12, MASS, PAPER_K_D, PAPER_LAMBDA, DAMPING)
    auto = CONTROLLER_PARAMETERS.build_from({**base, 'gain_preset': 'auto',
                                             'expected_odom_rate': 5.0,
                                             'expected_odom_delay': 0.1})
    assert (auto.law.k_d, auto.law.lam) == rule and not auto.gains_follow_odometry
    assert 'expected odometry at 5 Hz' in auto.gains_source
    assert CONTROLLER_PARAMETERS.build_from(base).law.lam == tuple(PAPER_LAMBDA)
    # without a rate: no gains until the odometry is measured, then the rule's for it
    follow = {**base, 'gain_preset': 'auto'}
    waiting = CONTROLLER_PARAMETERS.build_from(follow)
    assert waiting.gains_await_rate and waiting.gains_follow_odometry
    measured = build_for_measured_rate(CONTROLLER_PARAMETERS.values(follow), 0.2, 0.1)
    assert (measured.law.k_d, measured.law.lam) == slack and not measured.gains_await_rate
    assert 'measured odometry at 5 Hz, 0.1 s late (+20%)' in measured.gains_source
    # an expected rate wins over the measurement, explicit gains over the rule
    assert build_for_measured_rate(CONTROLLER_PARAMETERS.values(
        {**follow, 'expected_odom_rate': 50.0}), 0.2, 0.1).law.lam != slack[1]
    given = build_for_measured_rate(CONTROLLER_PARAMETERS.values(
        {**follow, 'k_d': [1.0, 2.0, 3.0, 4.0]}), 0.2, 0.1)
    assert given.law.k_d == (1.0, 2.0, 3.0, 4.0) and given.law.lam == tuple(PAPER_LAMBDA)
    assert given.gains_source.startswith('given')


def test_rate_problem_names_the_slow_axes_and_the_rate_they_need():
    from auv_adaptive_control.gain_rule import fastest_needed_rate, rate_problem, robust
    assert rate_problem('slotine-li', 0.01, 0.0, MASS, PAPER_K_D, PAPER_LAMBDA, DAMPING) is None
    text = rate_problem('slotine-li', 0.1, 0.0, MASS, PAPER_K_D, PAPER_LAMBDA, DAMPING)
    assert text.startswith('odometry at 10 Hz') and 'x needs' in text
    need = fastest_needed_rate('slotine-li', PAPER_K_D[0], PAPER_LAMBDA[0], MASS[0], 0.0,
                               DAMPING[0])
    assert robust('slotine-li', PAPER_K_D[0], PAPER_LAMBDA[0], MASS[0], 1.0 / (need * 1.01),
                  0.0, DAMPING[0])
    assert not robust('slotine-li', PAPER_K_D[0], PAPER_LAMBDA[0], MASS[0], 1.0 / (need * 0.9),
                      0.0, DAMPING[0])
    k_d, lam = gains_for_rate('slotine-li', 0.2, 0.1, MASS, PAPER_K_D, PAPER_LAMBDA, DAMPING)
    assert rate_problem('slotine-li', 0.2, 0.1, MASS, k_d, lam, DAMPING) is None
