"""How large one auv-sim run may be: its steps, the memory its log needs and the disk
its bag needs, checked before it starts so that a tiny --dt or a huge --duration is
refused at once instead of filling the machine."""
from __future__ import annotations

import math
import shutil
from pathlib import Path

# plant steps of one run: 50,000 s at the default dt of 0.01 s
MAX_STEPS = 5_000_000
# memory of the run per step (the samples kept for the summary, an offline log or a DDS
# run read back from its bag), with a margin over what such runs were seen to hold
LOG_BYTES_PER_STEP = 4_000
# a DDS run's bag per step: odometry, command, estimate, clock and reference windows
BAG_BYTES_PER_STEP = 600
# what the log may take of the memory the machine has available
MEMORY_SHARE = 0.8


def available_memory() -> int | None:
    """Bytes of memory available to a new process (Linux: MemAvailable), or None."""
    try:
        for line in Path('/proc/meminfo').read_text().splitlines():
            if line.startswith('MemAvailable:'):
                return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    return None


def _gb(n: float) -> str:
    return f'{n / 1e9:.1f} GB' if n >= 1e8 else f'{n / 1e6:.0f} MB'


def run_size_problem(duration: float, dt: float, bag: Path | None = None,
                     memory: int | None = None) -> str | None:
    """Why a run of ``duration`` s in steps of ``dt`` s cannot be made here (more steps
    than MAX_STEPS, a log larger than the memory available, a bag larger than the free
    space of ``bag``'s disk), or None. ``memory``: the bytes available (default: the
    machine's)."""
    steps = duration / dt
    fix = 'raise --dt or shorten --duration'
    if not math.isfinite(steps) or steps > MAX_STEPS:
        count = f'{steps:,.0f}' if steps < 1e12 else f'{steps:.3g}'
        return (f'--duration {duration:g} --dt {dt:g}: {count} steps, more than the '
                f'{MAX_STEPS:,} a run may take; {fix}')
    need = steps * LOG_BYTES_PER_STEP
    have = available_memory() if memory is None else memory
    if have is not None and need > MEMORY_SHARE * have:
        return (f'--duration {duration:g} --dt {dt:g}: {steps:,.0f} steps need about '
                f'{_gb(need)} of memory, {_gb(have)} is available; {fix}')
    if bag is not None:
        disk = _existing_parent(bag)
        free = shutil.disk_usage(disk).free
        size = steps * BAG_BYTES_PER_STEP
        if size > free:
            return (f'--bag {bag}: the bag of {steps:,.0f} steps needs about {_gb(size)}, '
                    f'{disk} has {_gb(free)} free; free space, or {fix}')
    return None


def _existing_parent(path: Path) -> Path:
    path = path.absolute()
    while not path.exists() and path != path.parent:
        path = path.parent
    return path if path.is_dir() else path.parent


__all__ = ['MAX_STEPS', 'available_memory', 'run_size_problem']
