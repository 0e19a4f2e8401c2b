"""Input checks shared by every layer: one wording for "out of range" everywhere."""
from __future__ import annotations

import math

from .errors import ParameterError


def in_range(name: str, value, lo: float, hi: float, lo_open: bool = False,
             hi_open: bool = False) -> float:
    """``value`` as a float if it is finite and inside the interval, else a ParameterError that
    names ``name`` and the interval (``(`` / ``)`` for open ends)."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ParameterError(f"{name} must be a number, got {value!r}") from None
    ok = math.isfinite(v) and (v > lo if lo_open else v >= lo) and (v < hi if hi_open else v <= hi)
    if not ok:
        rng = f"{'(' if lo_open else '['}{lo:g}, {hi:g}{')' if hi_open else ']'}"
        raise ParameterError(f"{name} must be in {rng}, got {value!r}")
    return v


def choice(name: str, value, options) -> None:
    """A ParameterError naming ``name`` and the options unless ``value`` is one of them."""
    if value not in options:
        raise ParameterError(f"{name} must be one of {tuple(options)}, got {value!r}")
