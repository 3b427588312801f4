"""`colcon build` of the three packages in a fresh workspace installs what `ros2 run` and
`ros2 launch` look for (colcon and colcon-ros come from PyPI)."""
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
PACKAGES = ('auv_adaptive_control', 'auv_sim_plant', 'auv_trajectory')
EXECUTABLES = {'auv_adaptive_control': ('controller_node', 'recorder_node'),
               'auv_sim_plant': ('plant_node', 'auv-sim'),
               'auv_trajectory': ('trajectory_node',)}


@pytest.fixture(scope='module')
def colcon_install(tmp_path_factory):
    colcon = Path(sys.executable).parent / 'colcon'
    if not colcon.exists():
        pytest.fail('colcon is not installed: requirements-test.txt lists it')
    ws = tmp_path_factory.mktemp('ws')
    for pkg in PACKAGES:
        shutil.copytree(REPO / pkg, ws / 'src' / pkg,
                        ignore=shutil.ignore_patterns('build', '*.egg-info', '__pycache__'))
    proc = subprocess.run([str(colcon), 'build', '--event-handlers', 'console_direct-'],
                          cwd=ws, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    return ws / 'install'


def test_colcon_orders_the_packages_by_their_dependencies(colcon_install):
    # package.xml: auv_sim_plant needs the other two, auv_trajectory auv_adaptive_control
    colcon = Path(sys.executable).parent / 'colcon'
    out = subprocess.run([str(colcon), 'list', '--topological-order', '--names-only'],
                         cwd=colcon_install.parent, capture_output=True, text=True, timeout=120)
    assert out.stdout.split() == ['auv_adaptive_control', 'auv_trajectory', 'auv_sim_plant']
    for pkg in PACKAGES:
        assert (colcon_install / pkg / 'share' / 'ament_index' / 'resource_index' /
                'packages' / pkg).exists()


@pytest.mark.parametrize('pkg', PACKAGES)
def test_executables_config_and_launch_installed_where_ros2_finds_them(colcon_install, pkg):
    prefix = colcon_install / pkg
    for exe in EXECUTABLES[pkg]:
        path = prefix / 'lib' / pkg / exe
        assert path.is_file() and os.access(path, os.X_OK), path
    assert list((prefix / 'share' / pkg / 'config').glob('*.yaml'))
    assert (prefix / 'share' / pkg / 'package.xml').exists()
    if pkg == 'auv_adaptive_control':
        assert (prefix / 'share' / pkg / 'launch' / 'sim_launch.py').exists()


def test_ament_index_resolves_the_colcon_install(colcon_install):
    env = dict(os.environ, AMENT_PREFIX_PATH=os.pathsep.join(
        str(colcon_install / p) for p in PACKAGES))
    code = ('from ament_index_python.packages import get_package_prefix as g; '
            'import sys; print(g(sys.argv[1]))')
    for pkg in PACKAGES:
        out = subprocess.run([sys.executable, '-c', code, pkg], env=env, capture_output=True,
                             text=True, timeout=60)
        assert out.returncode == 0 and Path(out.stdout.strip()) == colcon_install / pkg
