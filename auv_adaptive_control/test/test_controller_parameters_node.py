"""controller_node's parameters in-process, through its parameter services: a bad value
refused with the reason and the old kept; the values in force shown (presets write
through, a value given alone makes its preset custom); the envelope not raised while
active; gain_preset auto following the measured odometry rate."""
import numpy as np
import pytest
from controller_harness import WAIT_S, ControllerUnderTest
from rclpy.parameter import Parameter

from auv_adaptive_control.controller_node import ControllerNode
from auv_adaptive_control.gain_rule import gains_for_rate
from auv_adaptive_control.laws.base import PAPER_K_D, PAPER_LAMBDA
from auv_adaptive_control.rate_monitor import MIN_SAMPLES
from auv_common.core import lifecycle as lc

pytestmark = pytest.mark.dds


@pytest.fixture
def ctrl(ros_context):
    c = ControllerUnderTest(ros_context)
    yield c
    c.close()


@pytest.mark.parametrize('name, value, words', [
    ('k_d', [1.0, -2.0, 3.0, 4.0], 'k_d[1] must be > 0'),
    ('saturation', [1.0, 1.0], 'saturation'),
    ('watchdog_action', 'panic', 'watchdog_action'),
    ('odom_frame_ids', [''], 'odom_frame_ids'),
    ('hold_timeout', 5.0, 'hold_timeout'),
    ('use_sim_time', False, 'start-only'),
    ('autostart', False, 'read-only'),
])
def test_a_bad_value_is_refused_with_the_reason_and_the_old_one_kept(ctrl, name, value, words):
    old = ctrl.get_parameters(name)[name]
    result = ctrl.set_parameters(**{name: value})
    assert not result.successful and words in result.reason, result.reason
    assert ctrl.get_parameters(name)[name] == old


def test_an_invalid_start_parameter_refuses_to_start(ros_context):
    with pytest.raises(ValueError, match='gamma_preset must be one of'):
        ControllerNode(context=ros_context,
                       parameter_overrides=[Parameter('gamma_preset', value='fast')])


def test_the_parameters_show_the_values_in_force_from_the_start(ros_context):
    c = ControllerUnderTest(ros_context, {'law': 'paper', 'gamma_preset': 'paper',
                                          'saturation_preset': 'paper'})
    try:
        got = c.get_parameters('gamma', 'saturation', 'k_d', 'lambda')
    finally:
        c.close()
    assert got['gamma'] == [200.0, 10.0, 20.0, 0.0, 0.0, 0.0, 10.0, 10.0]
    assert got['saturation'] == [5000.0, 5000.0, 25000.0, 500.0]
    assert (got['k_d'], got['lambda']) == (list(PAPER_K_D), list(PAPER_LAMBDA))


def test_a_preset_writes_its_values_through_and_a_value_alone_makes_it_custom(ctrl):
    assert ctrl.transition(lc.DEACTIVATE)                # raising is for inactive times
    assert ctrl.set_parameters(saturation_preset='paper').successful
    assert ctrl.get_parameters('saturation')['saturation'] == [5000.0, 5000.0, 25000.0, 500.0]
    assert ctrl.set_parameters(saturation=[100.0, 100.0, 100.0, 20.0]).successful
    assert ctrl.get_parameters('saturation_preset', 'saturation') == {
        'saturation_preset': 'custom', 'saturation': [100.0, 100.0, 100.0, 20.0]}
    assert ctrl.set_parameters(gamma_preset='recommended').successful
    recommended = ctrl.get_parameters('gamma')['gamma']
    assert ctrl.set_parameters(gamma_preset='custom').successful        # keeps what was in force
    assert ctrl.get_parameters('gamma')['gamma'] == recommended
    assert ctrl.transition(lc.ACTIVATE)
    status = ctrl.wait_state('WAITING', since=len(ctrl.statuses()))
    assert status.values['lifecycle'] == 'active'


def test_raising_the_envelope_while_active_is_refused_lowering_is_not(ctrl):
    assert ctrl.lifecycle() == 'active'
    for values, words in (({'saturation': [250.0, 250.0, 1e6, 50.0]}, 'saturation[2]'),
                          ({'saturation_preset': 'paper'}, 'saturation[0]'),
                          ({'k_d': [10.0, 20.0, 1e5, 10.0]}, 'k_d[2]'),
                          ({'gamma': [1e6] * 8}, 'gamma[0]')):
        result = ctrl.set_parameters(**values)
        assert not result.successful and words in result.reason, (values, result.reason)
        assert 'while active is refused' in result.reason
    assert ctrl.get_parameters('saturation', 'saturation_preset') == {
        'saturation': [250.0, 250.0, 250.0, 50.0], 'saturation_preset': 'vehicle'}
    assert ctrl.set_parameters(saturation=[100.0, 100.0, 100.0, 20.0]).successful      # lowered
    assert ctrl.set_parameters(saturation=[250.0, 250.0, 250.0, 50.0]).successful      # back up
    assert ctrl.transition(lc.DEACTIVATE)
    assert ctrl.set_parameters(saturation=[300.0, 300.0, 300.0, 60.0]).successful      # inactive
    assert ctrl.transition(lc.ACTIVATE)
    assert not ctrl.set_parameters(saturation=[400.0, 300.0, 300.0, 60.0]).successful  # new bound


MASS = (100.0, 109.0, 125.0, 28.8)
DAMPING = (10.0, 0.0, 10.0, 1.8)


def test_auto_gains_follow_the_measured_odometry_rate_before_the_first_command(ros_context):
    """Odometry at 5 Hz, no rate given: WAITING while it is measured, then the gain rule's
    gains for it, shown on /diagnostics and in k_d and lambda, and commands."""
    c = ControllerUnderTest(ros_context, {
        'law': 'slotine-li', 'gain_preset': 'auto', 'nominal_mass': list(MASS),
        'nominal_damping_linear': list(DAMPING), 'saturation_preset': 'paper'})
    period = 200_000_000
    try:
        c.set_clock(0)
        c.reference(0, n=20)
        c.odom(0)
        waiting = c.wait_status(lambda s: 'measuring the odometry rate' in s.reason,
                                'the reason')
        assert waiting.state == 'WAITING'
        before = c.get_parameters('lambda')['lambda']
        for k in range(1, MIN_SAMPLES + 1):              # the rate measured from these
            c.set_clock(k * period)
            c.reference(k * period, n=30)
            c.odom(k * period)
        c.take_ready()
        assert not any(c.law_commands(k * period) for k in range(MIN_SAMPLES + 1))
        # the supervisor (10 Hz) derives the gains: the parameters show them in force
        c.spin_until(lambda: c.get_parameters('lambda')['lambda'] != before, WAIT_S,
                     'the gains for the measured rate')
        t = (MIN_SAMPLES + 1) * period
        c.set_clock(t)
        c.reference(t, n=30)
        c.odom(t)
        command = c.wait_command(t)
        got = c.get_parameters('k_d', 'lambda')
        status = c.wait_status(lambda s: s.state == 'ACTIVE', 'ACTIVE',
                               since=len(c.statuses()) - 1)
    finally:
        c.close()
    k_d, lam = gains_for_rate('slotine-li', 0.24, 0.0, MASS, PAPER_K_D, PAPER_LAMBDA,
                              DAMPING)                  # measured, 20 % slower
    np.testing.assert_allclose(got['k_d'], k_d)
    np.testing.assert_allclose(got['lambda'], lam)
    assert status.values['gains'] == 'gain rule for measured odometry at 5 Hz, 0 s late (+20%)'
    assert np.any(command)
    assert not np.allclose(lam, PAPER_LAMBDA)           # the rule lowered them for 5 Hz
