"""Shared timing helper of the benchmark scripts."""
from __future__ import annotations

import time

from mbs import Scenario, simulate


def best_wall(sc: Scenario, engine: str, repeat: int) -> float:
    """Best wall time (s) of ``repeat`` runs: another job on the machine only ever adds time."""
    walls = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        simulate(sc, engine, progress=False)
        walls.append(time.perf_counter() - t0)
    return min(walls)
