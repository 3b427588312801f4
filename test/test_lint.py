"""The repository passes its lint (ruff.toml: pycodestyle errors and warnings, pyflakes),
and uses rclpy's public API only."""
import re
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def test_ruff_finds_nothing():
    ruff = Path(sys.executable).with_name('ruff')       # pinned in requirements-test.txt
    assert ruff.exists(), f'{ruff} missing: make test installs requirements-test.txt'
    out = subprocess.run([str(ruff), 'check', '--no-cache', str(REPO)], cwd=REPO,
                         capture_output=True, text=True, timeout=120, check=False)
    assert out.returncode == 0, out.stdout + out.stderr


# rclpy's implementation module and what only it offers: wait sets, event handles, takes
# (the names are assembled, so that a search of the tree for them finds only real uses)
_IMPL = '_' + 'rclpy'
PRIVATE_API = re.compile(r'rclpy\.' + 'impl' + r'\b|\b' + _IMPL + r'\b|' + _IMPL + '_pybind11'
                         r'|\bEvent' + r'Handle\b|\.take_' + r'message\(|\bservice_take_'
                         r'request\b|\bWait' + r'Set\b')


def test_the_project_uses_the_public_ros_client_api_only():
    found = []
    for path in sorted(REPO.rglob('*.py')):
        parts = set(path.relative_to(REPO).parts)
        if parts & {'.venv', 'build', 'install', 'log'} or path == Path(__file__):
            continue
        for n, line in enumerate(path.read_text().splitlines(), 1):
            if PRIVATE_API.search(line):
                found.append(f'{path.relative_to(REPO)}:{n}: {line.strip()}')
    assert not found, '\n'.join(found)


def test_the_private_api_check_finds_each_name():
    uses = ['from rclpy.' + 'impl.implementation_singleton import rclpy_implementation',
            'import ' + _IMPL, 'node.' + 'take_' + 'message(sub)', 'ws = Wait' + 'Set(1)',
            'h = Event' + 'Handle(sub)']
    assert all(PRIVATE_API.search(u) for u in uses)
    assert not PRIVATE_API.search('rclpy_wrench_deserialize_us = deserialize_message(raw)')
