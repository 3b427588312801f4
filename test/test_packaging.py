"""The install is what `ros2 run` / `ros2 launch` need: ament index, lib/<pkg>/ executables,
share/<pkg>/ config, package.xml; and the YAML defaults are the declared defaults."""
import ast
import os
import signal
import subprocess
import sys
import time
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest
import yaml
from ament_index_python.packages import get_package_prefix, get_package_share_directory

from auv_bringup.vehicle_plan import vehicle_plan
from auv_bringup.write_config import FILES as CONFIG_FILES
from auv_common.core.parameters import to_yaml

REPO = Path(__file__).resolve().parents[1]
OWN_PACKAGES = {'auv_common', 'auv_adaptive_control', 'auv_sim_plant', 'auv_trajectory', 'auv_bag',
                'auv_bringup'}
EXECUTABLES = [('auv_trajectory', 'trajectory_node'), ('auv_sim_plant', 'plant_node'),
               ('auv_adaptive_control', 'controller_node'),
               ('auv_bag', 'recorder_node'),
               ('auv_adaptive_control', 'allocator_node')]
# (package, file, spec) of every config YAML, from the list `make config` writes
SPECS = [(path.split('/')[0], path.rsplit('/', 1)[1], spec) for spec, path in CONFIG_FILES]


def ros2_run_path(package: str, executable: str) -> Path:
    """What `ros2 run` does: the package's prefix from the ament index, then
    <prefix>/lib/<package>/<executable>, which must be an executable file."""
    prefix = Path(get_package_prefix(package))
    path = prefix / 'lib' / package / executable
    assert path.is_file() and os.access(path, os.X_OK), path
    return path


@pytest.mark.parametrize('package,executable', EXECUTABLES)
def test_executables_resolve_like_ros2_run(package, executable):
    path = ros2_run_path(package, executable)
    assert path.read_text().startswith('#!/usr/bin/env python3')


@pytest.mark.dds
@pytest.mark.parametrize('package,executable', EXECUTABLES[:3])
def test_resolved_executable_starts_a_node_and_stops_on_sigint(package, executable,
                                                               domain_id):
    path = ros2_run_path(package, executable)
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain_id),
               PATH=f'{Path(sys.executable).parent}:{os.environ["PATH"]}')
    proc = subprocess.Popen([str(path), '--ros-args', '-r', '__ns:=/auv', '--log-level', 'debug'],
                            env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    try:
        time.sleep(3.0)
        assert proc.poll() is None, proc.stdout.read().decode()
        proc.send_signal(signal.SIGINT)
        assert proc.wait(15) == 0
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()


# when ros2 launch's forwarded SIGINT reaches nodes after the terminal's: they are stopping
SECOND_SIGNAL_AFTER_S = 0.05


@pytest.mark.dds
def test_nodes_of_a_busy_loop_stop_cleanly_on_a_doubled_sigint(domain_id):
    """Ctrl-C on ``ros2 launch`` signals every node twice within milliseconds (the
    terminal's group signal, then launch's own): each must stop as on one signal (exit 0,
    no traceback, no abort from an exception raised inside rclpy's callbacks)."""
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain_id),
               PATH=f'{Path(sys.executable).parent}:{os.environ["PATH"]}')
    nodes = {
        'plant': (('auv_sim_plant', 'plant_node', 'plant.yaml'), ['clock_mode:=realtime']),
        'controller': (('auv_adaptive_control', 'controller_node', 'controller.yaml'),
                       ['autostart:=true', 'use_sim_time:=true']),
        'trajectory': (('auv_trajectory', 'trajectory_node', 'trajectory.yaml'),
                       ['use_sim_time:=true'])}
    procs = {}
    try:
        for name, ((package, executable, config), params) in nodes.items():
            yaml_path = Path(get_package_share_directory(package)) / 'config' / config
            cmd = [str(ros2_run_path(package, executable)), '--ros-args', '-r', '__ns:=/auv',
                   '-r', f'__node:={name}', '--params-file', str(yaml_path)]
            for p in params:
                cmd += ['-p', p]
            procs[name] = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE,
                                           stderr=subprocess.STDOUT)
        time.sleep(4.0)                         # the loop runs: odometry, wrench, clock
        for name, proc in procs.items():
            assert proc.poll() is None, (name, proc.stdout.read().decode())
        for proc in procs.values():             # the terminal's signal, to the group
            proc.send_signal(signal.SIGINT)
        time.sleep(SECOND_SIGNAL_AFTER_S)        # launch's own, once it has acted on its
        for proc in procs.values():
            proc.send_signal(signal.SIGINT)
        for name, proc in procs.items():
            code = proc.wait(15)
            out = proc.stdout.read().decode()
            assert code == 0, (name, code, out)
            for sign in ('Traceback', 'Aborted', 'terminate called', 'again while stopping'):
                assert sign not in out, (name, out)
    finally:
        for proc in procs.values():
            if proc.poll() is None:
                proc.kill()
                proc.wait()


@pytest.mark.parametrize('package,filename,spec', SPECS)
def test_installed_yaml_declares_exactly_the_node_defaults(package, filename, spec):
    path = Path(get_package_share_directory(package)) / 'config' / filename
    doc = yaml.safe_load(path.read_text())
    (key, section), = doc.items()
    assert key == f'/**/{spec.node_name}'
    values = section['ros__parameters']
    defaults = {k: list(v) if isinstance(v, tuple) else v for k, v in spec.defaults().items()}
    assert values == defaults
    for name, value in values.items():        # floats written as floats, for ROS typing
        assert type(value) is type(defaults[name]), name
    spec.build(values)                         # and they are valid


def test_the_yaml_files_are_what_make_config_writes():
    # comments (descriptions, ranges, choices) included: a stale one fails here
    stale = [path for spec, path in CONFIG_FILES if (REPO / path).read_text() != to_yaml(spec)]
    assert not stale, f'{stale} differ from their node specs: run make config'


def _launch_text(package: str, name: str) -> str:
    launch = Path(get_package_share_directory(package)) / 'launch' / name
    text = launch.read_text()
    compile(text, str(launch), 'exec')
    return text


def test_launch_file_is_installed_and_names_real_executables():
    text = _launch_text('auv_bringup', 'sim_launch.py')
    for package, executable in EXECUTABLES:
        assert f"package='{package}', executable='{executable}'" in text
    assert 'vehicle_plan(' in _launch_text('auv_bringup', 'vehicle_launch.py')


def test_the_vehicle_plan_names_real_executables(tmp_path):
    params = tmp_path / 'rate.yaml'
    params.write_text('/**/controller:\n  ros__parameters:\n    expected_odom_rate: 10.0\n')
    plan = vehicle_plan({'vehicle': 'bluerov2-heavy', 'record': 'true',
                         'params_file': str(params)})
    assert {(n.package, n.executable) for n in plan.nodes} <= set(EXECUTABLES)
    for node in plan.nodes:
        ros2_run_path(node.package, node.executable)


def test_the_controller_launch_starts_no_plant_and_no_trajectory():
    text = _launch_text('auv_bringup', 'controller_launch.py')
    for executable in ('controller_node', 'allocator_node', 'recorder_node'):
        assert f"executable='{executable}'" in text
    assert "package='auv_sim_plant'" not in text and "package='auv_trajectory'" not in text


@pytest.mark.parametrize('package', sorted(OWN_PACKAGES))
def test_package_xml_is_format_3_ament_python(package):
    root = ET.parse(Path(get_package_share_directory(package)) / 'package.xml').getroot()
    assert root.get('format') == '3' and root.findtext('name') == package
    assert root.find('export/build_type').text == 'ament_python'
    deps = {e.text for e in root.findall('exec_depend')}
    assert 'rclpy' in deps


# Every dependency key must resolve with rosdep on Jazzy. Checked by hand against
# ros/rosdistro (2026-12-16): jazzy/distribution.yaml at c3fd5fbf7f7f (the ROS packages'
# release repositories: rclpy, ament_index, rcl_interfaces (lifecycle_msgs among them),
# common_interfaces, launch, launch_ros; rosidl_runtime_py is a core package,
# ros-jazzy-rosidl-runtime-py) and rosdep/python.yaml (the python3-* and pip keys;
# python3-rosbags-pip and mcap-ros2-support are pip keys). There is no key for plain
# mcap, nor for zstandard.
ROS_PACKAGES = {'rclpy', 'ament_index_python', 'rosidl_runtime_py', 'rcl_interfaces',
                'builtin_interfaces',
                'rosgraph_msgs', 'std_msgs', 'geometry_msgs', 'nav_msgs', 'trajectory_msgs',
                'diagnostic_msgs', 'std_srvs', 'lifecycle_msgs', 'launch', 'launch_ros'}
ROSDEP_KEYS = {'python3-numpy', 'python3-yaml', 'python3-pytest', 'python3-hypothesis',
               'python3-matplotlib', 'python3-rosbags-pip', 'mcap-ros2-support'}
# third-party modules the packages import -> the key that installs them
MODULE_KEYS = {'numpy': 'python3-numpy', 'yaml': 'python3-yaml', 'mcap': 'mcap-ros2-support',
               'rclpy': 'rclpy', 'ament_index_python': 'ament_index_python',
               'rosidl_runtime_py': 'rosidl_runtime_py',
               'launch': 'launch', 'launch_ros': 'launch_ros',
               'matplotlib': 'python3-matplotlib', 'pytest': 'python3-pytest',
               'hypothesis': 'python3-hypothesis', 'rosbags': 'python3-rosbags-pip',
               'mcap_ros2': 'mcap-ros2-support'}


# third-party modules without a rosdep key: rosdep/base.yaml and python.yaml of
# ros/rosdistro (at 8468e88ccd52) have none for dask or distributed, auv-sweep's engine.
# pip installs them (requirements.txt); docs/sweeps.md says so for a colcon workspace, and
# auv-sweep says so when they are missing.
PIP_ONLY = {'dask', 'distributed'}


def _dependencies(package: str) -> dict[str, set[str]]:
    root = ET.parse(REPO / package / 'package.xml').getroot()
    return {tag: {e.text for e in root.findall(tag)}
            for tag in ('depend', 'exec_depend', 'build_depend', 'test_depend')}


@pytest.mark.parametrize('package', sorted(OWN_PACKAGES))
def test_package_xml_keys_resolve_with_rosdep(package):
    for tag, keys in _dependencies(package).items():
        unknown = keys - OWN_PACKAGES - ROS_PACKAGES - ROSDEP_KEYS
        assert not unknown, f'{package} {tag}: keys rosdep does not know: {sorted(unknown)}'


@pytest.mark.parametrize('package', sorted(OWN_PACKAGES))
def test_every_third_party_import_has_its_dependency_key(package):
    # the package's own tests too: colcon test runs them with what package.xml declares
    deps = _dependencies(package)
    run_keys = deps['depend'] | deps['exec_depend']
    missing = set()
    sources = [*(REPO / package / package).rglob('*.py'), *(REPO / package / 'launch').glob('*.py'),
               *(REPO / package / 'test').glob('*.py')]
    for path in sources:
        for node in ast.walk(ast.parse(path.read_text())):
            names = ([a.name for a in node.names] if isinstance(node, ast.Import) else
                     [node.module] if isinstance(node, ast.ImportFrom) and node.level == 0
                     and node.module else [])
            for name in names:
                top = name.split('.')[0]
                if (top in sys.stdlib_module_names or top in OWN_PACKAGES or top in PIP_ONLY
                        or (path.parent / f'{top}.py').exists()):      # a test's helper
                    continue
                if top.endswith(('_msgs', '_srvs', '_interfaces')):
                    key = top
                else:
                    assert top in MODULE_KEYS, f'{path}: import {name}: which rosdep key?'
                    key = MODULE_KEYS[top]
                if key not in run_keys and key not in deps['test_depend']:
                    missing.add((key, str(path.relative_to(REPO))))
    assert not missing, f'imports without a dependency key: {sorted(missing)}'


def test_the_demo_domain_is_none_the_tests_or_the_benchmarks_take():
    """`make demo` beside `make test` or `make bench` must not hear their nodes."""
    from auv_common import testing
    from auv_common.ros.ros_domain import BENCHMARK_DOMAINS
    line = next(s for s in (REPO / 'Makefile').read_text().splitlines()
                if s.startswith('DEMO_DOMAIN ?='))
    fallback = int(line.rsplit(',', 1)[1].rstrip(')'))
    taken = {*testing.IN_PROCESS_DOMAINS, *testing.SYSTEM_DOMAINS, *BENCHMARK_DOMAINS}
    assert fallback not in taken, line
