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
PRIVATE_RCLPY = re.compile(r'rclpy\.impl\b|\b_rclpy\b|_rclpy_pybind11|\bEventHandle\b'
                           r'|\.take_message\(|\bservice_take_request\b|\bWaitSet\b')


def test_no_private_rclpy_api():
    found = []
    for path in sorted(REPO.rglob('*.py')):
        parts = set(path.relative_to(REPO).parts)
        if parts & {'.venv', 'build', 'install', 'log'} or path == Path(__file__):
            continue
        for n, line in enumerate(path.read_text().splitlines(), 1):
            if PRIVATE_RCLPY.search(line):
                found.append(f'{path.relative_to(REPO)}:{n}: {line.strip()}')
    assert not found, '\n'.join(found)
