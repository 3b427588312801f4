"""Output paths of the command-line tools: written where the user said, never a
directory tree above them (a typo must not create directories at the root)."""
from __future__ import annotations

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
