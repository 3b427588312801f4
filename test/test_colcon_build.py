"""`colcon build` of the six packages in a fresh workspace installs what `ros2 run` and
`ros2 launch` look for (colcon and colcon-ros come from PyPI); and each package builds
alone, in a workspace holding only it and the project packages its package.xml declares,
and every one of its modules imports there with every other project package hidden."""
import os
import shutil
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow      # seven colcon builds in fresh workspaces
REPO = Path(__file__).resolve().parents[1]
PACKAGES = ('auv_common', 'auv_adaptive_control', 'auv_sim_plant', 'auv_trajectory', 'auv_bag',
            'auv_bringup')
EXECUTABLES = {'auv_common': (),
               'auv_adaptive_control': ('controller_node', 'allocator_node'),
               'auv_sim_plant': ('plant_node',),
               'auv_trajectory': ('trajectory_node',),
               'auv_bag': ('recorder_node', 'auv-bag'),
               'auv_bringup': ('auv-sim', 'auv-vehicle', 'auv-ctl')}
LAUNCH_FILES = {'auv_bringup': ('sim_launch.py', 'vehicle_launch.py', 'controller_launch.py')}
# packages without a config/ of their own (their nodes' parameters come from the launch)
NO_CONFIG = ('auv_bag', 'auv_bringup')
COLCON = Path(sys.executable).parent / 'colcon'


def _declared(pkg: str) -> set[str]:
    root = ET.parse(REPO / pkg / 'package.xml').getroot()
    return {e.text.strip() for tag in ('depend', 'exec_depend', 'build_depend')
            for e in root.iter(tag)} & set(PACKAGES)


def _closure(pkg: str) -> set[str]:
    seen, todo = set(), [pkg]
    while todo:
        p = todo.pop()
        if p not in seen:
            seen.add(p)
            todo.extend(_declared(p))
    return seen


def _build(ws: Path, packages) -> Path:
    if not COLCON.exists():
        pytest.fail('colcon is not installed: requirements-test.txt lists it')
    for pkg in packages:
        shutil.copytree(REPO / pkg, ws / 'src' / pkg,
                        ignore=shutil.ignore_patterns('build', '*.egg-info', '__pycache__'))
    proc = subprocess.run([str(COLCON), 'build', '--event-handlers', 'console_direct-'],
                          cwd=ws, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    return ws / 'install'


@pytest.fixture(scope='module')
def colcon_install(tmp_path_factory):
    return _build(tmp_path_factory.mktemp('ws'), PACKAGES)


def test_colcon_orders_the_packages_by_their_dependencies(colcon_install):
    out = subprocess.run([str(COLCON), 'list', '--topological-order', '--names-only'],
                         cwd=colcon_install.parent, capture_output=True, text=True, timeout=120)
    order = out.stdout.split()
    assert sorted(order) == sorted(PACKAGES)
    for pkg in PACKAGES:          # every declared dependency is built before its user
        assert all(order.index(dep) < order.index(pkg) for dep in _declared(pkg)), order
        assert (colcon_install / pkg / 'share' / 'ament_index' / 'resource_index' /
                'packages' / pkg).exists()
    assert order[0] == 'auv_common' and order[-1] == 'auv_bringup'


@pytest.mark.parametrize('pkg', PACKAGES)
def test_executables_config_and_launch_installed_where_ros2_finds_them(colcon_install, pkg):
    prefix = colcon_install / pkg
    for exe in EXECUTABLES[pkg]:
        path = prefix / 'lib' / pkg / exe
        assert path.is_file() and os.access(path, os.X_OK), path
    if pkg not in NO_CONFIG:
        assert list((prefix / 'share' / pkg / 'config').rglob('*.yaml'))
    assert (prefix / 'share' / pkg / 'package.xml').exists()
    for name in LAUNCH_FILES.get(pkg, ()):
        assert (prefix / 'share' / pkg / 'launch' / name).exists()


def test_ament_index_resolves_the_colcon_install(colcon_install):
    env = dict(os.environ, AMENT_PREFIX_PATH=os.pathsep.join(
        str(colcon_install / p) for p in PACKAGES))
    code = ('from ament_index_python.packages import get_package_prefix as g; '
            'import sys; print(g(sys.argv[1]))')
    for pkg in PACKAGES:
        out = subprocess.run([sys.executable, '-c', code, pkg], env=env, capture_output=True,
                             text=True, timeout=60)
        assert out.returncode == 0 and Path(out.stdout.strip()) == colcon_install / pkg


IMPORT_ALL = '''
import importlib, pkgutil, sys
hidden = set(sys.argv[2].split(",")) - {""}
class Hide:
    def find_spec(self, name, path=None, target=None):
        if name.split(".")[0] in hidden:
            raise ImportError(f"{name}: not declared in package.xml")
sys.meta_path.insert(0, Hide())
pkg = importlib.import_module(sys.argv[1])
assert pkg.__file__.startswith(sys.argv[3]), pkg.__file__
names = [m.name for m in pkgutil.walk_packages(pkg.__path__, sys.argv[1] + ".")]
for name in names:
    importlib.import_module(name)
print(len(names))
'''


@pytest.mark.parametrize('pkg', PACKAGES)
def test_each_package_builds_and_imports_alone(tmp_path, pkg):
    packages = _closure(pkg)
    install = _build(tmp_path, sorted(packages))
    site = [str(p) for p in install.glob('*/lib/python3*/site-packages')]
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(site),
               AMENT_PREFIX_PATH=os.pathsep.join(str(install / p) for p in packages))
    hidden = ','.join(sorted(set(PACKAGES) - packages))
    out = subprocess.run([sys.executable, '-c', IMPORT_ALL, pkg, hidden, str(install)],
                         env=env, capture_output=True, text=True, timeout=300, cwd=tmp_path)
    assert out.returncode == 0, out.stderr[-3000:]
    assert int(out.stdout.split()[-1]) >= 3
