"""The repository passes its lint (ruff.toml: pycodestyle errors and warnings, pyflakes)."""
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
