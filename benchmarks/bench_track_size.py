"""Cost per time step against the track window size (N sleepers, NM = 3N rail modes).

    python benchmarks/bench_track_size.py [--sleepers 40 60 120] [--repeat N] [--json FILE]

In the block-diagonal track basis (mbs.physics.track_basis) a step costs O(NM): the per-step cost should
grow about linearly with N (the dense window grew as NM^2). Both engines, ballasted track,
250 km/h, dt = 0.5 ms; Newmark over 10 s, Exudyn over 2 s; best and median of the repeats,
model building included (simulate), JIT and imports warmed up first.
"""
from __future__ import annotations

import argparse
import statistics
import time

from mbs import Scenario, simulate
from timing import write_json


def per_step_us(sc: Scenario, engine: str, repeat: int) -> tuple[float, float]:
    walls = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        simulate(sc, engine, progress=False)
        walls.append(1e6 * (time.perf_counter() - t0) / sc.steps)
    return min(walls), statistics.median(walls)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sleepers", type=int, nargs="+", default=[40, 60, 120])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--json", metavar="FILE")
    args = ap.parse_args(argv)
    for engine in ("newmark", "exudyn"):
        simulate(Scenario(duration=0.05), engine, progress=False)
    rows = []
    print(f"{'N':>5s} {'NM':>5s} {'engine':>8s} {'best us/step':>13s} {'median':>8s}")
    for N in args.sleepers:
        for engine, duration in (("newmark", 10.0), ("exudyn", 2.0)):
            sc = Scenario(n_sleepers=N, duration=duration)
            best, med = per_step_us(sc, engine, args.repeat if engine == "newmark" else 3)
            rows.append({"n_sleepers": N, "n_modes": sc.modes, "engine": engine,
                         "best_us_per_step": best, "median_us_per_step": med})
            print(f"{N:5d} {sc.modes:5d} {engine:>8s} {best:13.1f} {med:8.1f}", flush=True)
    if args.json:
        write_json(args.json, rows)


if __name__ == "__main__":
    main()
