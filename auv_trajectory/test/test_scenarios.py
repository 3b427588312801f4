"""The trajectory registry: each scenario declares the node parameters it reads and
builds its own validated path; the node's parameters and choices are the registry's."""
import dataclasses
import math

import numpy as np
import pytest

from auv_common.core.parameters import ParamSpec
from auv_common.core.reference import ReferenceSample
from auv_trajectory.config import TRAJECTORY_PARAMETERS
from auv_trajectory.scenarios import (
    all_scenarios,
    get_scenario,
    register_scenario,
    registered,
    scenario_names,
    scenario_parameters,
)
from auv_trajectory.trajectories import make_trajectory, sample

SPECS = {s.name: s for s in TRAJECTORY_PARAMETERS.specs}


def test_the_builtin_scenarios_in_the_order_of_the_choices():
    # the built-in scenarios first; a scenario added beside them comes after
    assert scenario_names()[:6] == ('paper-circle', 'paper-spiral', 'helix', 'waypoints',
                                    'lawnmower', 'excite')
    assert tuple(SPECS['scenario'].choices) == scenario_names()
    assert SPECS['scenario'].description.startswith(
        'paper-circle (Case 1), paper-spiral (Case 2), helix (the spiral, yaw along the '
        'tangent), waypoints, lawnmower')
    for scenario in all_scenarios():
        named = f'{scenario.name} ({scenario.summary})' if scenario.summary else scenario.name
        assert named in SPECS['scenario'].description


@pytest.mark.parametrize('name', scenario_names())
def test_each_scenario_has_a_duration_or_an_end(name):
    # what a simulation of it runs for when it is given no duration
    duration = getattr(get_scenario(name), 'duration', None)
    if duration is None:
        end = make_trajectory(name).end_time
        assert end is not None and math.isfinite(end) and end > 0, (name, end)
    else:
        assert math.isfinite(duration) and duration > 0, (name, duration)


def test_every_scenario_parameter_is_a_node_parameter_once():
    names = [s.name for s in scenario_parameters()]
    assert len(names) == len(set(names))
    for scenario in all_scenarios():
        for spec in scenario.parameters:
            assert SPECS[spec.name] == spec


@pytest.mark.parametrize('name', scenario_names())
def test_each_scenario_reads_only_its_own_parameters(name):
    """Changing another scenario's parameter leaves this trajectory as it is."""
    scenario = get_scenario(name)
    own = {s.name for s in scenario.parameters}
    base = make_trajectory(name)
    for spec in scenario_parameters():
        if spec.name in own or not isinstance(spec.default, float):
            continue
        assert make_trajectory(name, **{spec.name: spec.default * 1.1 + 0.01}) == base, spec.name
    s = sample(base, 3.0)
    assert all(np.all(np.isfinite(v)) for v in (s.eta, s.eta_dot, s.eta_ddot))


def test_unknown_names_are_refused():
    with pytest.raises(ValueError, match='scenario must be one of'):
        get_scenario('zigzag')
    with pytest.raises(ValueError, match='not a trajectory parameter: radios'):
        make_trajectory(radios=3.0)


def test_a_second_scenario_of_a_known_name_is_refused():
    class Impostor:
        name = 'helix'
    with pytest.raises(ValueError, match="scenario 'helix' is registered already"):
        register_scenario(Impostor())       # type: ignore[arg-type]


@dataclasses.dataclass(frozen=True)
class Line:
    """x = speed t, at rest elsewhere: a trajectory of a few lines."""

    speed: float = 1.0

    def sample(self, t: float) -> ReferenceSample:
        return ReferenceSample(np.array([self.speed * t, 0.0, 0.0, 0.0]),
                               np.array([self.speed, 0.0, 0.0, 0.0]), np.zeros(4))


class LineScenario:
    name = 'line'
    summary = 'a straight line'
    parameters = (ParamSpec('line_speed', 1.0, 'line: speed, m/s', low=0.0, high=10.0),)

    def build(self, values):
        if not math.isfinite(values['line_speed']):
            raise ValueError('line_speed must be finite')
        return Line(speed=values['line_speed'])


def test_a_new_scenario_is_one_registration(monkeypatch):
    monkeypatch.setitem(registered(), 'line', LineScenario())
    assert scenario_names()[-1] == 'line'
    traj = make_trajectory('line', line_speed=2.0, blend_time=5.0)
    assert sample(traj, 10.0).eta[0] == 20.0
    np.testing.assert_allclose(sample(traj, 0.0).eta, 0.0)
