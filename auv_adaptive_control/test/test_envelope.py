"""The envelope bound while active, and the parameters in force (pure): presets write
their values through, a value given alone makes its preset custom."""
import pytest

from auv_adaptive_control.controller_config import (
    CONTROLLER_PARAMETERS,
    implied_values,
    shown_values,
)
from auv_adaptive_control.envelope import Envelope, raise_problem
from auv_adaptive_control.laws.base import PAPER_K_D, PAPER_LAMBDA

VEHICLE = CONTROLLER_PARAMETERS.build_from({})


@pytest.mark.parametrize('change, words', [
    ({'saturation_preset': 'custom', 'saturation': [250.0, 250.0, 1e6, 50.0]},
     'saturation[2] 1e+06 > 250'),
    ({'saturation_preset': 'paper'}, 'saturation[0] 5000 > 250'),
    ({'k_d': [10.0, 20.0, 1e5, 10.0]}, 'k_d[2] 100000 > 50'),
    ({'lambda': [50.0, 10.0, 20.0, 21.0]}, 'lambda[3] 21 > 20'),
    ({'gamma_preset': 'recommended'}, 'gamma[3] 10 > 0'),
])
def test_raising_the_envelope_beyond_its_value_at_activation_is_refused(change, words):
    new = CONTROLLER_PARAMETERS.build_from(change)
    problem = raise_problem(Envelope.of(VEHICLE), Envelope.of(new))
    assert problem and words in problem and 'deactivate, set it, then activate' in problem


def test_lowering_and_raising_back_up_to_the_bound_are_allowed():
    bound = Envelope.of(VEHICLE)
    low = CONTROLLER_PARAMETERS.build_from({'saturation_preset': 'custom',
                                            'saturation': [100.0, 100.0, 100.0, 10.0],
                                            'k_d': [1.0, 1.0, 1.0, 1.0]})
    assert low.saturation == (100.0, 100.0, 100.0, 10.0)
    assert raise_problem(bound, Envelope.of(low)) is None
    assert raise_problem(bound, Envelope.of(VEHICLE)) is None


@pytest.mark.parametrize('values, key, expected', [
    ({'law': 'paper', 'gamma_preset': 'paper'}, 'gamma', [200, 10, 20, 0, 0, 0, 10, 10]),
    ({'saturation_preset': 'paper'}, 'saturation', [5000, 5000, 25000, 500]),
    ({'saturation_preset': 'vehicle', 'saturation': [1.0, 1.0, 1.0, 1.0]}, 'saturation',
     [250, 250, 250, 50]),
    ({'law': 'slotine-li'}, 'gamma', list(CONTROLLER_PARAMETERS.build_from(
        {'law': 'slotine-li'}).law.gamma)),
    ({'gain_preset': 'auto', 'expected_odom_rate': 5.0, 'law': 'slotine-li'}, 'lambda',
     list(CONTROLLER_PARAMETERS.build_from({'gain_preset': 'auto', 'law': 'slotine-li',
                                            'expected_odom_rate': 5.0}).law.lam)),
])
def test_the_values_shown_are_those_in_force(values, key, expected):
    shown = shown_values(CONTROLLER_PARAMETERS.build_from(values))
    assert shown[key] == [float(x) for x in expected]


def _given(**values):
    return CONTROLLER_PARAMETERS.values(values)


def test_a_value_given_alone_makes_its_preset_as_given():
    given = _given(saturation_preset='paper')
    shown = shown_values(CONTROLLER_PARAMETERS.build(given))
    assert implied_values(given, shown, {'saturation': [1.0, 2.0, 3.0, 4.0]}) == {
        'saturation_preset': 'custom'}
    # the value in force given again changes nothing
    assert implied_values(given, shown, {'saturation': shown['saturation']}) == {}
    # given with its preset: the preset decides
    assert implied_values(given, shown, {'saturation': [1.0] * 4,
                                         'saturation_preset': 'vehicle'}) == {}


def test_gains_given_alone_under_auto_make_it_default_keeping_the_other_in_force():
    given = _given(gain_preset='auto', expected_odom_rate=5.0, law='slotine-li')
    shown = shown_values(CONTROLLER_PARAMETERS.build(given))
    out = implied_values(given, shown, {'k_d': [1.0, 2.0, 3.0, 4.0]})
    assert out == {'gain_preset': 'default', 'lambda': shown['lambda']}


def test_a_preset_made_custom_keeps_what_was_in_force():
    given = _given(law='paper', gamma_preset='paper')
    shown = shown_values(CONTROLLER_PARAMETERS.build(given))
    out = implied_values(given, shown, {'gamma_preset': 'custom'})
    assert out == {'gamma': [200.0, 10.0, 20.0, 0.0, 0.0, 0.0, 10.0, 10.0]}
    config = CONTROLLER_PARAMETERS.build({**given, 'gamma_preset': 'custom', **out})
    assert list(config.law.gamma) == out['gamma']


def test_auto_given_alone_starts_from_the_default_gains():
    given = _given(k_d=[1.0, 2.0, 3.0, 4.0])
    shown = shown_values(CONTROLLER_PARAMETERS.build(given))
    out = implied_values(given, shown, {'gain_preset': 'auto'})
    assert out == {'k_d': list(PAPER_K_D), 'lambda': list(PAPER_LAMBDA)}
