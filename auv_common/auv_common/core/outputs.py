"""Output paths of the command-line tools: written where the user said, never a
directory tree above them (a typo must not create directories at the root)."""
from __future__ import annotations

import os
from pathlib import Path


def missing_parent(path: Path | None) -> str | None:
    """Why ``path`` cannot be written (the directory it goes in does not exist), or
    None (also for no path)."""
    if path is None:
        return None
    parent = Path(path).absolute().parent
    if not parent.is_dir():
        return f'the directory {parent} does not exist (create it first)'
    return None


def _parent_problem(path: Path) -> str | None:
    """Why nothing can be created at ``path`` (its directory missing or not writable)."""
    missing = missing_parent(path)
    if missing:
        return missing
    parent = path.absolute().parent
    if not os.access(parent, os.W_OK | os.X_OK):
        return f'the directory {parent} is not writable'
    return None


def output_file_problem(path: Path | None) -> str | None:
    """Why a file cannot be written at ``path``, or None (also for no path)."""
    if path is None:
        return None
    if path.is_dir():
        return f'{path} is a directory: give a file name, e.g. {path / "summary.json"}'
    if path.exists() and not os.access(path, os.W_OK):
        return f'{path} is not writable'
    return _parent_problem(path)


def new_directory_problem(path: Path | None) -> str | None:
    """Why ``path`` cannot become a new directory (a bag's), or None (also for no
    path): it must not exist, or be an empty directory, in a writable directory."""
    if path is None:
        return None
    if path.exists() and not path.is_dir():
        return f'{path} exists and is not a directory: give a new directory'
    if path.is_dir():
        if any(path.iterdir()):
            return f'the directory {path} exists and is not empty: give a new one'
        if not os.access(path, os.W_OK | os.X_OK):
            return f'the directory {path} is not writable'
        return None
    return _parent_problem(path)
