"""NodeParameters.build_from: equal values give the same (frozen) core, others a new one,
and a refused value is refused every time."""
import pytest

from auv_adaptive_control.controller_config import CONTROLLER_PARAMETERS
from auv_common.core.parameters import BUILD_CACHE_SIZE, NodeParameters, ParamSpec


def test_equal_values_give_the_same_core_and_different_values_another():
    a = CONTROLLER_PARAMETERS.build_from({'k_d': [10.0, 20.0, 50.0, 10.0]})
    b = CONTROLLER_PARAMETERS.build_from({'k_d': [10, 20, 50, 10]})      # coerced equal
    c = CONTROLLER_PARAMETERS.build_from({'k_d': [10.0, 20.0, 50.0, 10.5]})
    assert a is b and a is not c and c.law.k_d == (10.0, 20.0, 50.0, 10.5)


def test_a_refused_value_is_refused_again_and_the_cache_stays_bounded():
    calls = []

    def build(values):
        calls.append(values['x'])
        if values['x'] < 0:
            raise ValueError('x must be >= 0')
        return ('core', values['x'])

    spec = NodeParameters('n', (ParamSpec('x', 0.0, 'a number'),), build)
    for _ in range(2):
        with pytest.raises(ValueError, match='x must be >= 0'):
            spec.build_from({'x': -1.0})
    assert calls == [-1.0, -1.0]
    for i in range(BUILD_CACHE_SIZE + 10):
        assert spec.build_from({'x': float(i)}) == ('core', float(i))
    assert len(spec._built) <= BUILD_CACHE_SIZE
    assert spec.build_from({'x': 0.0}) == ('core', 0.0)
