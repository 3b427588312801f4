"""The packages form layers and every arrow points down (static: the imports of every
module are parsed, nothing is imported).

    auv_common.core      pure numpy: imports no ROS at all and nothing above it
    auv_common.ros       the ROS 2 glue over the core
    auv_trajectory, auv_adaptive_control, auv_sim_plant, auv_bag
                         leaves: each imports auv_common and itself only
    auv_bringup          on top: launch files, profiles, the runner; may import every package

A package's own tests (``<package>/test``) stand in its layer: they import what the
package may import (those of auv_bringup, the top package, anything), so that each
package's tests run with only its declared dependencies installed. Each package's
package.xml declares every project package its modules and tests import, and the pure
core imports without rclpy in a fresh interpreter (checked by blocking rclpy).
"""
from __future__ import annotations

import ast
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
PROJECT = ('auv_common', 'auv_adaptive_control', 'auv_trajectory', 'auv_sim_plant', 'auv_bag',
           'auv_bringup')
LEAVES = ('auv_adaptive_control', 'auv_trajectory', 'auv_sim_plant', 'auv_bag')
TOP = 'auv_bringup'
ROS_ROOTS = ('rclpy', 'rosidl', 'launch', 'launch_ros', 'ament_index_python', 'rcl_interfaces',
             'builtin_interfaces', 'rosgraph_msgs')


def _modules(package: str) -> list[tuple[str, Path]]:
    root = REPO / package / package
    out = []
    for path in sorted(root.rglob('*.py')):
        rel = path.relative_to(root.parent).with_suffix('')
        parts = list(rel.parts)
        if parts[-1] == '__init__':
            parts = parts[:-1]
        out.append(('.'.join(parts), path))
    # launch files belong to their package's layer
    for path in sorted((REPO / package / 'launch').glob('*.py')):
        out.append((f'{package}.launch', path))
    return out


def _test_modules(package: str) -> list[tuple[str, Path]]:
    return [(f'{package}.test.{path.stem}', path)
            for path in sorted((REPO / package / 'test').glob('*.py'))]


def _imports(module: str, path: Path) -> set[str]:
    """Absolute names of every module ``path`` imports (relative imports resolved)."""
    tree = ast.parse(path.read_text(), str(path))
    package = module if path.name == '__init__.py' else module.rpartition('.')[0]
    names: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split('.')
                base = base[:len(base) - (node.level - 1)]
                target = '.'.join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ''
            names.add(target)
            # `from pkg import submodule` imports the submodule too
            names.update(f'{target}.{a.name}' for a in node.names)
    return names


def _layer(module: str) -> str:
    parts = module.split('.')
    if parts[0] == 'auv_common':
        return 'core' if parts[1:2] == ['core'] else 'common'
    return parts[0]


def _allowed(layer: str, target: str) -> bool:
    root = target.split('.')[0]
    if root not in PROJECT:
        return True
    if layer == TOP:
        return True
    target_layer = _layer(target)
    if layer == 'core':
        return target_layer == 'core' or target in ('auv_common',)
    if layer == 'common':
        return root == 'auv_common'
    # a leaf: the common layer and its own package
    return root == 'auv_common' or root == layer


ALL_MODULES = [(pkg, m, p) for pkg in PROJECT for m, p in _modules(pkg)]
TEST_MODULES = [(pkg, m, p) for pkg in PROJECT for m, p in _test_modules(pkg)]


def test_the_packages_hold_modules() -> None:
    # the parse below must see something: a moved or renamed tree fails here
    counts = {pkg: sum(1 for p, *_ in ALL_MODULES if p == pkg) for pkg in PROJECT}
    assert all(n >= 3 for n in counts.values()), counts
    tests = {pkg: sum(1 for p, *_ in TEST_MODULES if p == pkg) for pkg in PROJECT}
    assert all(n >= 3 for n in tests.values()), tests


@pytest.mark.parametrize('package,module,path', ALL_MODULES, ids=[m for _, m, _ in ALL_MODULES])
def test_every_import_points_down(package: str, module: str, path: Path) -> None:
    layer = _layer(module)
    wrong = sorted(t for t in _imports(module, path) if not _allowed(layer, t))
    assert not wrong, f'{module} ({layer}) imports {wrong}: an arrow up or sideways'


@pytest.mark.parametrize('package,module,path', TEST_MODULES,
                         ids=[m for _, m, _ in TEST_MODULES])
def test_the_tests_of_a_package_import_only_its_layer(package: str, module: str,
                                                       path: Path) -> None:
    layer = _layer(module)
    wrong = sorted(t for t in _imports(module, path) if not _allowed(layer, t))
    assert not wrong, (f'{module} imports {wrong}: {package} cannot declare them; the test '
                       'belongs to a package above (or to test/)')


@pytest.mark.parametrize('module,path', [(m, p) for _, m, p in ALL_MODULES
                                         if _layer(m) == 'core'])
def test_the_core_imports_no_ros(module: str, path: Path) -> None:
    ros = sorted(t for t in _imports(module, path)
                 if t.split('.')[0] in ROS_ROOTS or t.split('.')[0].endswith('_msgs')
                 or t.startswith('auv_common.ros'))
    assert not ros, f'{module} is in the pure core but imports {ros}'


def _declared(package: str, tags: tuple[str, ...] = ('depend', 'exec_depend')) -> set[str]:
    root = ET.parse(REPO / package / 'package.xml').getroot()
    return {e.text.strip() for tag in tags for e in root.iter(tag)}


@pytest.mark.parametrize('package', PROJECT)
def test_package_xml_declares_every_project_package_imported(package: str) -> None:
    used = {t.split('.')[0] for _, m, p in ALL_MODULES if _ == package
            for t in _imports(m, p)} & set(PROJECT)
    missing = used - {package} - _declared(package)
    assert not missing, f'{package}/package.xml does not declare {sorted(missing)}'
    used_by_tests = {t.split('.')[0] for _, m, p in TEST_MODULES if _ == package
                     for t in _imports(m, p)} & set(PROJECT)
    missing = used_by_tests - {package} - _declared(package, ('depend', 'exec_depend',
                                                              'test_depend'))
    assert not missing, f'{package}/package.xml does not declare {sorted(missing)} (its tests)'


@pytest.mark.parametrize('package', PROJECT)
def test_package_xml_declares_nothing_above_it(package: str) -> None:
    order = {'auv_common': 0, **dict.fromkeys(LEAVES, 1), TOP: 2}
    above = sorted(d for d in _declared(package) if d in order and d != package
                   and order[d] >= order[package])
    assert not above, f'{package} declares {above}: a dependency up or sideways'


def test_the_core_imports_in_a_fresh_interpreter_with_ros_blocked() -> None:
    core = [m for _, m, _ in ALL_MODULES if _layer(m) == 'core']
    code = ('import sys\n'
            'class Block:\n'
            '    def find_spec(self, name, path=None, target=None):\n'
            '        root = name.split(".")[0]\n'
            '        if (root in ("rclpy", "rosidl_runtime_py", "launch")\n'
            '                or root.endswith("_msgs")):\n'
            '            raise ImportError(f"{name} is blocked: the core must not need it")\n'
            'sys.meta_path.insert(0, Block())\n'
            f'for m in {core!r}:\n'
            '    __import__(m)\n'
            'print(len([m for m in sys.modules if m.startswith("auv_common.core")]))\n')
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                         timeout=120)
    assert out.returncode == 0, out.stderr
    assert int(out.stdout) >= len(core)


def _module_graph() -> dict[str, set[str]]:
    """Project module -> the project modules it imports, function-local imports included
    (``from pkg import name`` counts as an import of ``pkg.name`` only where that is a
    module)."""
    modules = {m for _, m, _ in ALL_MODULES if not m.endswith('.launch')}
    graph: dict[str, set[str]] = {}
    for _, module, path in ALL_MODULES:
        if module in modules:
            graph[module] = {t for t in _imports(module, path) if t in modules and t != module}
    return graph


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in graph[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return found


def test_no_module_imports_itself_through_others() -> None:
    # a package's __init__ importing its own modules is a face, not a cycle: leave it out
    graph = {m: {t for t in ts if not m.startswith(t + '.')} for m, ts in _module_graph().items()}
    assert len(graph) > 50
    assert not _cycles(graph), f'import cycles: {_cycles(graph)}'


def test_the_cycle_check_finds_a_cycle() -> None:
    assert _cycles({'a': {'b'}, 'b': {'c'}, 'c': {'a'}, 'd': {'a'}}) == [['a', 'b', 'c']]
