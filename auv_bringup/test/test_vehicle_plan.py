"""The vehicle plan (what vehicle_launch.py and auv-vehicle start), offline: the nodes a
profile and the arguments imply, their parameters and remappings, a params_file applied
last and checked, and every wrong argument refused with the reason before anything
starts. Also the command lines of auv-vehicle and auv-ctl."""
from __future__ import annotations

import re
from pathlib import Path

import pytest

from auv_bringup import ctl, vehicle_runner
from auv_bringup.node_parameter_files import file_parameters, name_matches, read_parameter_file
from auv_bringup.profiles import load_profile
from auv_bringup.vehicle_plan import ARGUMENT_NAMES, VEHICLE_ARGUMENTS, vehicle_plan

REPO = Path(__file__).resolve().parents[2]
ISSUE_ARGUMENTS = ('vehicle', 'odom_topic', 'cmd_wrench_topic', 'params_file', 'thrusters',
                   'namespace', 'record', 'bag_dir')
MAVROS = {'odom_topic': '/mavros/local_position/odom',
          'cmd_wrench_topic': '/bluerov2/cmd_wrench'}


@pytest.fixture
def rate_file(tmp_path: Path) -> str:
    """What a user gives today with gain_preset auto: the odometry rate."""
    path = tmp_path / 'vehicle.yaml'
    path.write_text('/**/controller:\n  ros__parameters:\n    expected_odom_rate: 10.0\n'
                    "    odom_frame_ids: ['map']\n")
    return str(path)


def plan(rate_file: str, **values: str):
    return vehicle_plan({'params_file': rate_file, **values})


def test_the_arguments_are_the_public_ones_each_explained() -> None:
    assert set(ISSUE_ARGUMENTS) <= set(ARGUMENT_NAMES)
    assert all(len(a.description) > 20 for a in VEHICLE_ARGUMENTS)
    assert next(a for a in VEHICLE_ARGUMENTS if a.name == 'vehicle').default is None
    shown = vehicle_runner.show_args()
    for name in ARGUMENT_NAMES:
        assert f"'{name}':" in shown


def test_the_vehicle_page_lists_every_argument() -> None:
    page = (REPO / 'docs' / 'vehicle.md').read_text()
    for name in ARGUMENT_NAMES:
        assert f'| `{name}` |' in page, name


def test_a_profile_with_thrusters_runs_the_allocator_and_every_node_gets_the_profile(
        rate_file) -> None:
    p = plan(rate_file, vehicle='bluerov2-heavy', **MAVROS)
    assert [n.name for n in p.nodes] == ['trajectory', 'controller', 'allocator']
    profile = load_profile('bluerov2-heavy').node_parameters()
    for node in p.nodes:
        assert node.parameters['use_sim_time'] is False
        assert profile[node.name].items() <= node.parameters.items()
    assert p.node('trajectory').parameters['start_mode'] == 'on_request'
    assert p.node('controller').parameters['autostart'] is False
    assert p.node('controller').parameters['odom_frame_ids'] == ['odom_ned', 'odom', 'map']
    assert p.node('allocator').parameters['layout'] == 'bluerov2-heavy'
    assert dict(p.node('controller').remappings) == {
        'odom': '/mavros/local_position/odom', 'cmd_wrench': '/bluerov2/cmd_wrench'}
    assert dict(p.node('trajectory').remappings) == {'odom': '/mavros/local_position/odom'}
    assert dict(p.node('allocator').remappings) == {'cmd_wrench': '/bluerov2/cmd_wrench'}
    assert (p.topic('odom'), p.topic('cmd_wrench')) == (MAVROS['odom_topic'],
                                                       MAVROS['cmd_wrench_topic'])


@pytest.mark.parametrize('values,nodes', [
    ({'vehicle': 'paper'}, ['trajectory', 'controller']),
    ({'vehicle': 'bluerov2-heavy', 'thrusters': 'bluerov2-heavy'},
     ['trajectory', 'controller', 'allocator']),
    ({'vehicle': 'bluerov2-heavy', 'thrusters': 'none'}, ['trajectory', 'controller']),
    ({'vehicle': 'bluerov2-heavy', 'record': 'true'}, ['recorder', 'trajectory',
                                                       'controller', 'allocator']),
])
def test_every_node_a_profile_or_an_argument_implies_runs(rate_file, values, nodes) -> None:
    assert [n.name for n in plan(rate_file, **values).nodes] == nodes


def test_the_recorder_records_the_remapped_topics_in_its_own_directory(rate_file,
                                                                      tmp_path) -> None:
    p = plan(rate_file, vehicle='bluerov2-heavy', record='true',
             bag_dir=str(tmp_path / 'dive1'), **MAVROS)
    recorder = p.node('recorder').parameters
    assert recorder['bag_dir'] == str(tmp_path / 'dive1') == p.bag_dir
    assert {'/mavros/local_position/odom', '/bluerov2/cmd_wrench'} <= set(recorder['topics'])
    default = plan(rate_file, vehicle='paper', record='true').bag_dir
    assert re.search(r'/bags/vehicle-\d{8}-\d{6}$', default), default


def test_a_relative_topic_is_in_the_namespace(rate_file) -> None:
    p = plan(rate_file, vehicle='paper', namespace='rov', odom_topic='nav/odom')
    assert p.namespace == '/rov' and p.topic('odom') == '/rov/nav/odom'
    assert p.topic('cmd_wrench') == '/rov/cmd_wrench'


def test_the_saturation_is_checked_against_the_thrusters_as_params_file_sets_it(
        tmp_path) -> None:
    lower = tmp_path / 'lower.yaml'
    lower.write_text('/**/controller:\n  ros__parameters:\n    expected_odom_rate: 10.0\n'
                     '    saturation: [100.0, 100.0, 80.0, 20.0]\n')
    p = vehicle_plan({'vehicle': 'paper', 'thrusters': 'vectored4', 'params_file': str(lower)})
    assert p.node('allocator').parameters['layout'] == 'vectored4'


def test_the_params_file_overrides_the_profile_and_is_checked(tmp_path, rate_file) -> None:
    p = plan(rate_file, vehicle='bluerov2-heavy')
    assert p.params_file == rate_file
    bad = tmp_path / 'bad.yaml'
    bad.write_text('/**/controller:\n  ros__parameters:\n    expected_odom_rate: 10.0\n'
                   '    saturation: [116.0, 116.0, -1.0, 31.0]\n')
    with pytest.raises(ValueError, match=rf'controller \(params_file {bad}\):.*saturation'):
        vehicle_plan({'vehicle': 'bluerov2-heavy', 'params_file': str(bad)})
    unknown = tmp_path / 'unknown.yaml'
    unknown.write_text('/**/trajectory:\n  ros__parameters:\n    top_speed: 3.0\n'
                       '/**/controller:\n  ros__parameters:\n    expected_odom_rate: 10.0\n')
    with pytest.raises(ValueError, match="unknown parameter 'top_speed'"):
        vehicle_plan({'vehicle': 'bluerov2-heavy', 'params_file': str(unknown)})


@pytest.mark.parametrize('values,message', [
    ({}, 'vehicle is required'),
    ({'vehicle': 'no-such-rov'}, 'neither an installed profile'),
    ({'vehicle': 'paper', 'odometry': 'x'}, "unknown argument 'odometry'"),
    ({'vehicle': 'paper', 'record': 'maybe'}, 'record must be true or false'),
    ({'vehicle': 'paper', 'namespace': 'my rov'}, 'namespace must be a ROS namespace'),
    ({'vehicle': 'paper', 'thrusters': 'vectored4 '}, 'thruster layout'),
    ({'vehicle': 'paper', 'thrusters': 'bluerov2-heavy'},
     'vehicle paper with thrusters bluerov2_heavy.*: saturation x = 250 N is more than'),
    ({'vehicle': 'paper', 'thruster_topic_pattern': 't{number}'}, 'needs thrusters'),
    ({'vehicle': 'bluerov2-heavy', 'thruster_topic_pattern': 't/{id}'},
     'allocator.*only {name}'),
    ({'vehicle': 'paper', 'odom_topic': ''}, 'odom_topic must not be empty'),
    ({'vehicle': 'paper', 'params_file': '/no/such/file.yaml'}, 'params_file /no/such'),
])
def test_a_wrong_argument_is_refused_with_the_reason(rate_file, values, message) -> None:
    with pytest.raises(ValueError, match=message):
        vehicle_plan({'params_file': rate_file, **values})


@pytest.mark.parametrize('text,message', [
    ('just text', 'expected node names with ros__parameters'),
    ('controller: 3', 'not a mapping'),
    ('/**/controller:\n  ros__parameters: [1, 2]', 'not a mapping of parameter names'),
    ('a: [', 'not YAML'),
])
def test_a_parameters_file_that_is_not_one_is_refused(tmp_path, text, message) -> None:
    path = tmp_path / 'p.yaml'
    path.write_text(text)
    with pytest.raises(ValueError, match=message):
        read_parameter_file(path)


def test_the_sections_that_apply_to_a_node_as_ros_matches_them(tmp_path) -> None:
    path = tmp_path / 'p.yaml'
    path.write_text('\n'.join([
        '/**:', '  ros__parameters:', '    a: 1', '    b: 1',
        'auv:', '  controller:', '    ros__parameters:', '      b: 2', '      nested:',
        '        c: 3',
        '/other/controller:', '  ros__parameters:', '    a: 9',
        '/*/controller:', '  ros__parameters:', '    d: 4', '']))
    sections = read_parameter_file(path)
    assert file_parameters(sections, '/auv/controller') == {'a': 1, 'b': 2, 'nested.c': 3,
                                                            'd': 4}
    assert file_parameters(sections, '/auv/trajectory') == {'a': 1, 'b': 1}
    assert name_matches('/**/controller', '/controller')
    assert name_matches('/**/controller', '/a/b/controller')
    assert not name_matches('/*/controller', '/a/b/controller')
    assert not name_matches('controller', '/auv/controller')


def test_the_launch_file_and_the_runner_build_the_same_plan() -> None:
    launch = (REPO / 'auv_bringup' / 'launch' / 'vehicle_launch.py').read_text()
    compile(launch, 'vehicle_launch.py', 'exec')
    assert 'vehicle_plan(' in launch and 'OpaqueFunction(function=_nodes)' in launch
    runner = (REPO / 'auv_bringup' / 'auv_bringup' / 'vehicle_runner.py').read_text()
    assert 'vehicle_plan(' in runner


@pytest.mark.parametrize('argv,message', [
    (['vehicle=paper'], "expected name:=value, got 'vehicle=paper'"),
    (['vehicle:=paper', 'vehicle:=paper'], 'vehicle given twice'),
    (['vehicle:=nope'], 'neither an installed profile'),
    ([], 'vehicle is required'),
])
def test_auv_vehicle_refuses_a_wrong_command_line_with_one_line(capsys, argv, message):
    assert vehicle_runner.main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err[0].startswith('usage: auv-vehicle') and message in err[1] and len(err) == 2


def test_auv_vehicle_shows_its_arguments(capsys) -> None:
    assert vehicle_runner.main(['--show-args']) == 0
    assert "'thruster_topic_pattern':" in capsys.readouterr().out


@pytest.mark.parametrize('argv', [['launch'], ['status', '--timeout', '-1'],
                                  ['status', '--timeout', 'soon'],
                                  ['status', '--namespace', 'my auv'], []])
def test_auv_ctl_refuses_a_wrong_command_line(capsys, argv) -> None:
    with pytest.raises(SystemExit) as exit_:
        ctl.main(argv)
    assert exit_.value.code == 2
    assert 'Traceback' not in capsys.readouterr().err
