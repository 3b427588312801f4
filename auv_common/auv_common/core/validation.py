"""Checks shared by every core's parameter dataclass: one place, one wording."""
from __future__ import annotations

import math
from typing import Iterable


def finite_vector(name: str, value: Iterable[float], size: int, *, positive: bool = False,
                  nonnegative: bool = False) -> tuple[float, ...]:
    """``value`` as a tuple of ``size`` finite floats, or ValueError naming the field."""
    try:
        vec = tuple(float(v) for v in value)
    except (TypeError, ValueError) as exc:
        raise ValueError(f'{name} must be a list of {size} numbers, got {value!r}') from exc
    if len(vec) != size:
        raise ValueError(f'{name} must have {size} elements, got {len(vec)}: {list(vec)}')
    for i, v in enumerate(vec):
        if not math.isfinite(v):
            raise ValueError(f'{name}[{i}] must be finite, got {v}')
        if positive and v <= 0.0:
            raise ValueError(f'{name}[{i}] must be > 0, got {v}')
        if nonnegative and v < 0.0:
            raise ValueError(f'{name}[{i}] must be >= 0, got {v}')
    return vec


def finite_scalar(name: str, value: float, *, low: float | None = None,
                  high: float | None = None, low_open: bool = False) -> float:
    """``value`` as a finite float within [low, high] (or (low, high] with low_open)."""
    v = float(value)
    if not math.isfinite(v):
        raise ValueError(f'{name} must be finite, got {v}')
    if low is not None and (v <= low if low_open else v < low):
        raise ValueError(f'{name} must be {">" if low_open else ">="} {low}, got {v}')
    if high is not None and v > high:
        raise ValueError(f'{name} must be <= {high}, got {v}')
    return v


def choice(name: str, value: str, allowed: Iterable[str]) -> str:
    allowed = tuple(allowed)
    if value not in allowed:
        raise ValueError(f'{name} must be one of {", ".join(allowed)}; got {value!r}')
    return value
