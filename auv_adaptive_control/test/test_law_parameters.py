"""A law with parameters of its own: the controller declares them under the law's prefix,
checks each against the range the law declares, and hands the running law's values to its
build, which validates them; proved with a throwaway law registered here."""
from __future__ import annotations

import dataclasses

import pytest

from auv_adaptive_control.controller_config import (
    CONTROLLER_PARAMETERS,
    law_parameter_specs,
)
from auv_adaptive_control.laws import (
    all_laws,
    law_names,
    law_parameter_name,
    register_law,
    registered,
)
from auv_adaptive_control.laws.base import PAPER_K_D
from auv_adaptive_control.laws.pd import PDLaw, PDParams
from auv_common.core.parameters import ParamSpec
from auv_common.core.validation import finite_vector


class SoftenedPD(PDLaw):
    """PD with K_D scaled per axis by weights and lowered by a softening fraction."""

    name = 'softened-pd'
    summary = 'pd with softened, weighted K_D'
    parameters = (ParamSpec('softening', 0.5, 'fraction of K_D taken off', low=0.0, high=0.9),
                  ParamSpec('weights', [1.0, 1.0, 1.0, 1.0], 'weights of K_D per axis, > 0'))

    def build(self, gains):
        own = gains.parameters
        weights = finite_vector(law_parameter_name(self.name, 'weights'), own['weights'], 4,
                                positive=True)
        return PDParams(k_d=tuple(k * (1.0 - own['softening']) * w
                                  for k, w in zip(gains.k_d, weights)), lam=gains.lam)


@pytest.fixture
def softened():
    """The throwaway law registered, and the controller's parameters with its own."""
    law = register_law(SoftenedPD())
    try:
        yield dataclasses.replace(CONTROLLER_PARAMETERS, specs=(
            *CONTROLLER_PARAMETERS.specs, *law_parameter_specs([law])))
    finally:
        registered().pop(law.name)


def test_the_law_declares_its_parameters_under_its_own_prefix(softened):
    specs = {s.name: s for s in softened.specs}
    assert 'softened-pd' in law_names()
    assert specs['softened_pd.softening'] == ParamSpec(
        'softened_pd.softening', 0.5, 'softened-pd law: fraction of K_D taken off', low=0.0,
        high=0.9)
    assert specs['softened_pd.weights'].default == [1.0] * 4
    own = {s.name for s in law_parameter_specs(all_laws())}
    assert own >= {'softened_pd.softening', 'softened_pd.weights'}
    assert not any('.' in s.name for s in softened.specs if s.name not in own)   # no collision


def test_its_values_reach_its_build(softened):
    law = softened.build_from({'law': 'softened-pd', 'softened_pd.softening': 0.25,
                               'softened_pd.weights': [1, 2, 1, 1]}).law
    assert law.k_d == (0.75 * PAPER_K_D[0], 1.5 * PAPER_K_D[1], 0.75 * PAPER_K_D[2],
                       0.75 * PAPER_K_D[3])
    defaults = softened.build_from({'law': 'softened-pd'}).law
    assert defaults.k_d == tuple(0.5 * k for k in PAPER_K_D)


def test_a_bad_value_is_refused_by_its_range_or_by_the_law(softened):
    with pytest.raises(ValueError, match='softened_pd.softening must be <= 0.9, got 2.0'):
        softened.build_from({'law': 'softened-pd', 'softened_pd.softening': 2.0})
    # checked whichever law runs: a bad value is not kept for later
    with pytest.raises(ValueError, match='softened_pd.softening must be finite'):
        softened.build_from({'law': 'paper', 'softened_pd.softening': float('nan')})
    with pytest.raises(ValueError, match=r'softened_pd.weights\[1\] must be > 0'):
        softened.build_from({'law': 'softened-pd', 'softened_pd.weights': [1, 0, 1, 1]})
    with pytest.raises(ValueError, match='softened_pd.weights must have 4 elements'):
        softened.build_from({'law': 'softened-pd', 'softened_pd.weights': [1, 1]})


def test_a_law_whose_parameters_could_collide_is_refused(softened):
    class Underscored(SoftenedPD):
        name = 'softened_pd'            # the same prefix as softened-pd's

    class Dotted(SoftenedPD):
        name = 'dotted'
        parameters = (ParamSpec('a.b', 1.0, 'a dotted name'),)

    class Twice(SoftenedPD):
        name = 'twice'
        parameters = (ParamSpec('a', 1.0, 'one'), ParamSpec('a', 2.0, 'two'))

    class Undeclared(SoftenedPD):
        name = 'undeclared'
        parameters = None

    with pytest.raises(ValueError, match="would be named softened_pd.* as those of law "
                                         "'softened-pd'"):
        register_law(Underscored())
    for law, reason in ((Dotted(), 'without dots'), (Twice(), 'unique'),
                        (Undeclared(), 'tuple of ParamSpecs')):
        with pytest.raises(ValueError, match=reason):
            register_law(law)
    assert set(registered()) >= {'softened-pd'} and not {'softened_pd', 'dotted', 'twice',
                                                          'undeclared'} & set(registered())


@pytest.mark.dds
def test_a_node_declares_them_and_refuses_a_bad_value_with_the_reason(softened, ros_context):
    """As the controller node declares its parameters: under the law's names, with the
    law's range in the descriptor, a bad value refused with the reason, the old kept."""
    import rclpy
    from rclpy.parameter import Parameter

    from auv_common.ros.ros_parameters import declare
    node = rclpy.create_node('law_parameters', context=ros_context,
                             parameter_overrides=[Parameter('law', value='softened-pd')])
    try:
        declared = declare(node, softened)
        described = node.describe_parameter('softened_pd.softening')
        assert described.floating_point_range[0].to_value == 0.9
        assert declared.core.law.k_d[0] == 0.5 * PAPER_K_D[0]
        result, = node.set_parameters([Parameter('softened_pd.weights',
                                                 value=[1.0, -1.0, 1.0, 1.0])])
        assert not result.successful and 'softened_pd.weights[1] must be > 0' in result.reason
        assert list(node.get_parameter('softened_pd.weights').value) == [1.0] * 4
        result, = node.set_parameters([Parameter('softened_pd.softening', value=0.1)])
        assert result.successful, result.reason
        assert declared.core.law.k_d[0] == pytest.approx(0.9 * PAPER_K_D[0])
    finally:
        node.destroy_node()
