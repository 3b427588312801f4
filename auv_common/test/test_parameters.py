"""A node's parameter specs: a name declared twice is refused when the specs are made."""
import pytest

from auv_common.core.parameters import NodeParameters, ParamSpec


def test_a_parameter_declared_twice_is_refused_with_its_name() -> None:
    with pytest.raises(ValueError, match='trajectory: parameters declared twice: max_speed'):
        NodeParameters(node_name='trajectory', build=dict, specs=(
            ParamSpec('max_speed', 0.5, 'one'), ParamSpec('dt', 0.01, 'step'),
            ParamSpec('max_speed', 1.0, 'the other')))


def test_distinct_names_are_taken() -> None:
    specs = NodeParameters(node_name='plant', build=dict, specs=(
        ParamSpec('dt', 0.01, 'step'), ParamSpec('seed', 0, 'seed')))
    assert specs.defaults() == {'dt': 0.01, 'seed': 0}
