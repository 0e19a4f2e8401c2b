"""Running safety indices from the wheel-rail forces. Definitions: docs/indices.md.

Wheel unloading ratio (EN 14363 / GB 5599 "rate of wheel load reduction", vertical form):
(P0 - P) / P0 with P0 the static wheel load; with a unilateral contact P >= 0, so the ratio is 1
on loss of contact and negative while the wheel is loaded above P0.
"""
from __future__ import annotations

import numpy as np

from ..util.errors import ParameterError


def unloading_ratio(P, P0: float) -> np.ndarray:
    """(P0 - P) / P0 (dimensionless) of wheel forces P (N) for the static wheel load P0 (N)."""
    if not (np.isfinite(P0) and P0 > 0):
        raise ParameterError(f"static wheel load P0 must be in (0, inf) N, got {P0!r}")
    return (P0 - np.asarray(P, dtype=float)) / P0


def unloading_ratio_max(P, P0: float) -> float:
    """Largest wheel unloading ratio of a force history P (N)."""
    P = np.asarray(P, dtype=float)
    if P.size == 0:
        raise ParameterError("unloading_ratio_max needs at least one force sample")
    return float(np.max(unloading_ratio(P, P0)))
