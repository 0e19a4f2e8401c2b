"""Stamping of linear spring-dampers into stiffness and damping matrices.

A connector is described by its elongation as a linear combination of the coordinates,
elongation = w . x, so its contribution k w w^T is symmetric by construction.
"""
from __future__ import annotations

import numpy as np


def stamp(K: np.ndarray, C: np.ndarray, idx, w, k: float, c: float) -> None:
    """Add k w w^T to K and c w w^T to C on the coordinates ``idx`` (weights ``w``)."""
    idx = np.asarray(idx, dtype=int)
    w = np.asarray(w, dtype=float)
    ww = np.outer(w, w)
    K[np.ix_(idx, idx)] += k * ww
    C[np.ix_(idx, idx)] += c * ww
