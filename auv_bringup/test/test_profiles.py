"""Vehicle profiles: the installed ones load and give parameters the nodes accept, the
BlueROV2 profile is the 4-DOF part of the 6-DOF preset, and a profile that asks for more
than its thrusters give, or is malformed, is refused with the reason."""
from __future__ import annotations

import copy

import numpy as np
import pytest
import yaml

from auv_adaptive_control.allocator_config import ALLOCATOR_PARAMETERS
from auv_adaptive_control.controller_config import CONTROLLER_PARAMETERS
from auv_bringup.profiles import (
    load_profile,
    profile_directory,
    profile_from_mapping,
    profile_names,
    thruster_wrench_limits,
    write_profile,
)
from auv_common.core import vehicle_parameters as table1
from auv_common.core.thrusters import layout
from auv_sim_plant.dynamics6 import BLUEROV2_HEAVY


def _doc(name: str) -> dict:
    return yaml.safe_load((profile_directory() / f'{name}.yaml').read_text())


def test_the_installed_profiles_are_there() -> None:
    assert {'bluerov2-heavy', 'paper'} <= set(profile_names())


@pytest.mark.parametrize('name', profile_names())
def test_an_installed_profile_gives_parameters_the_nodes_accept(name: str) -> None:
    profile = load_profile(name)
    nodes = profile.node_parameters()
    # gains auto: the controller measures the odometry rate and takes the gains for it
    controller = CONTROLLER_PARAMETERS.build(CONTROLLER_PARAMETERS.values(nodes['controller']))
    assert controller.gains_follow_odometry == (profile.gains == 'auto')
    if 'allocator' in nodes:
        ALLOCATOR_PARAMETERS.build(ALLOCATOR_PARAMETERS.values(nodes['allocator']))
    assert set(nodes['trajectory']) == {'max_speed', 'max_acceleration', 'max_yaw_rate',
                                        'max_yaw_acceleration'}


def test_the_bluerov2_profile_is_the_4dof_part_of_the_6dof_preset() -> None:
    model = load_profile('bluerov2-heavy').model
    v = BLUEROV2_HEAVY
    axes = [0, 1, 2, 5]
    rigid = [v.mass, v.mass, v.mass, v.inertia[2]]
    np.testing.assert_allclose(model.mass, [r + v.added_mass[i] for r, i in zip(rigid, axes)])
    np.testing.assert_allclose(model.linear_damping, [v.damping_linear[i] for i in axes])
    np.testing.assert_allclose(model.quadratic_damping, [v.damping_quadratic[i] for i in axes])


def test_the_paper_profile_is_table_1() -> None:
    model = load_profile('paper').model
    assert model.mass == table1.MASS
    assert model.linear_damping == table1.DAMPING_LINEAR
    assert model.quadratic_damping == table1.DAMPING_QUADRATIC


def test_the_bluerov2_saturation_is_within_what_its_thrusters_give() -> None:
    profile = load_profile('bluerov2-heavy')
    positive, negative = thruster_wrench_limits(layout(profile.thrusters))
    np.testing.assert_allclose(positive[0], 129.68, atol=0.01)       # surge, 16 V T200s
    assert all(s <= min(p, n) for s, p, n in zip(profile.saturation, positive, negative))


def test_a_saturation_beyond_the_thrusters_is_refused_with_the_axis() -> None:
    doc = _doc('bluerov2-heavy')
    doc['saturation'] = [250.0, 116.0, 165.0, 31.0]
    with pytest.raises(ValueError, match=r'saturation x = 250 N is more than the thrusters'):
        profile_from_mapping(doc, 'mine.yaml')


@pytest.mark.parametrize('change,message', [
    (lambda d: d.update(extra=1), "unknown key 'extra'"),
    (lambda d: d.pop('model'), "missing key 'model'"),
    (lambda d: d.update(profile=2), 'profile format 2'),
    (lambda d: d['model'].update(mass=[1.0, 1.0, -1.0, 1.0]), 'model.mass'),
    (lambda d: d.update(law='bang-bang'), 'law'),
    (lambda d: d.update(projection_bounds=[0.8, 1.2]), '50 % off its nominal'),
    (lambda d: d['trajectory'].update(max_speed=0.0), 'trajectory.max_speed'),
    (lambda d: d['trajectory'].update(top_speed=1.0), "trajectory: unknown key 'top_speed'"),
    (lambda d: d.update(parameters={'plant': {'dt': 0.1}}), "unknown node 'plant'"),
    (lambda d: d.update(thrusters='nine-thrusters'), 'thruster layout'),
])
def test_a_malformed_profile_is_refused_with_the_reason(change, message: str) -> None:
    doc = copy.deepcopy(_doc('bluerov2-heavy'))
    change(doc)
    with pytest.raises(ValueError, match=message) as info:
        profile_from_mapping(doc, 'mine.yaml')
    assert 'vehicle profile mine.yaml' in str(info.value)


def test_an_unknown_name_lists_the_installed_profiles(tmp_path) -> None:
    with pytest.raises(ValueError, match='bluerov2-heavy'):
        load_profile('no-such-vehicle')


def test_a_written_profile_loads_back_the_same(tmp_path) -> None:
    profile = load_profile('bluerov2-heavy')
    path = write_profile(profile, tmp_path / 'mine.yaml', header='identified from a dive')
    assert path.read_text().startswith('# identified from a dive\n')
    assert load_profile(path) == profile


def test_raw_parameters_come_last() -> None:
    doc = _doc('paper')
    doc['parameters'] = {'controller': {'saturation': [100.0, 100.0, 100.0, 20.0]}}
    nodes = profile_from_mapping(doc, 'mine.yaml').node_parameters()
    assert nodes['controller']['saturation'] == [100.0, 100.0, 100.0, 20.0]
