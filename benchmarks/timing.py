"""Shared timing helpers of the benchmark scripts."""
from __future__ import annotations

import json
import statistics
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


def spread(rates: dict, path: str | None = None) -> dict:
    """{variant: {min, median, max, rounds}} of {variant: [rate per round]}, also written to the
    JSON file ``path`` if given. The median is the figure to compare: the rounds of a shared
    machine differ by the other jobs' load, and interleaved variants see the same load."""
    rows = {name: {"min": min(r), "median": statistics.median(r), "max": max(r), "rounds": list(r)}
            for name, r in rates.items()}
    if path:
        with open(path, "w") as f:
            json.dump(rows, f, indent=1)
    return rows
