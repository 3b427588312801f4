"""What the controller reports on /diagnostics (pure): level, message, every key."""
import pytest

from auv_adaptive_control import diagnostics as d


def status(**kw):
    base = dict(state='ACTIVE', reason='commanding', lifecycle='active', estop_latched=False,
                law='paper')
    return d.ControllerStatus(**{**base, **kw})


@pytest.mark.parametrize('kw, level', [
    ({}, d.OK),
    ({'recent_rejections': True}, d.WARN),
    ({'rate_warning': 'odometry at 5 Hz is too slow'}, d.WARN),
    ({'state': 'WAITING', 'reason': 'no command yet'}, d.ERROR),
    ({'state': 'ESTOP', 'reason': 'e-stop latched', 'estop_latched': True}, d.ERROR),
    ({'state': 'STALE', 'reason': 'no command for 0.31 s', 'rate_warning': 'slow'}, d.ERROR),
])
def test_level_is_ok_only_when_active_without_rejections_or_warning(kw, level):
    assert d.level(status(**kw)) == level


def test_message_is_state_reason_and_the_warning():
    assert d.message(status()) == 'ACTIVE: commanding'
    assert d.message(status(rate_warning='too slow')) == 'ACTIVE: commanding; too slow'


def test_every_key_with_its_value():
    values = d.values(status(
        output_age_s=0.0123, saturated=(True, False, True, False),
        actuator_limited=(False, True, False, False), publishers={'odometry': 1},
        rejected={'odom_jump': 3}, odometry=(0.2, 0.1), rate_warning='w',
        gains_source='gain rule for measured odometry at 5 Hz, 0.1 s late',
        k_d=(1.0, 2.0, 3.0, 4.0), lam=(0.5, 0.25, 1.0, 2.0)))
    assert values['output_age_s'] == '0.012' and values['saturated_axes'] == 'X,Z'
    assert values['actuator_limited_axes'] == 'Y' and values['estop'] == 'released'
    assert values['odom_publishers'] == '1' and values['reference_publishers'] == '0'
    assert values['rejected_odom_jump'] == '3'
    assert (values['odom_rate_hz'], values['odom_delay_s']) == ('5', '0.1')
    assert values['gains'].startswith('gain rule for measured') and values['rate_warning'] == 'w'
    assert values['k_d'] == '[1, 2, 3, 4]' and values['lambda'] == '[0.5, 0.25, 1, 2]'
    for key in ('state', 'reason', 'lifecycle', 'law', 'estimates_in_bounds',
                'adaptation_frozen', 'source_conflicts', 'qos_incompatible', 'messages_lost'):
        assert key in values


def test_nothing_measured_is_empty_not_zero():
    values = d.values(status())
    assert values['odom_rate_hz'] == values['odom_delay_s'] == values['rate_warning'] == ''
    assert values['output_age_s'] == ''
