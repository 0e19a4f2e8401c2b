"""Cost per time step on slab track against the ballasted track, and against run length.

    python benchmarks/bench_slab.py [--repeat N] [--durations 2 8 32] [--json FILE]

Both tracks at their defaults (ballasted: 60 sleepers, 3 rail modes per bay; slab: 120 fastener
bays on the rigid base, 180 on the elastic base, 3 rail and 2 slab modes per bay), and the slab
windows of the former default, 60 bays (receptance off by up to 4.5 / 12 %, docs/reliability.md),
for what the longer windows cost; 300 km/h, dt = 0.5 ms, German low irregularity. The cases run
interleaved, round by round, so that the load of the shared machine falls on all of them alike;
best and median of the rounds. Wall time per step, model building included, at each run
length: flat in the run length when the window's cost does not grow with distance (the fixed
set-up cost weighs most in the shortest run). Exudyn runs the two shorter lengths only.
"""
from __future__ import annotations

import argparse
import statistics
import time

from mbs import Scenario, simulate
from timing import write_json

CASES = {"ballasted": {"track": "ballasted"}, "slab": {"track": "slab"},
         "slab, elastic base": {"track": "slab", "slab_base": "elastic"},
         "slab, 60 bays": {"track": "slab", "n_sleepers": 60},
         "slab, elastic, 60 bays": {"track": "slab", "slab_base": "elastic", "n_sleepers": 60}}


def wall(sc: Scenario, engine: str) -> float:
    t0 = time.perf_counter()
    simulate(sc, engine, progress=False)
    return time.perf_counter() - t0


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--durations", type=float, nargs="+", default=[2.0, 8.0, 32.0])
    ap.add_argument("--engines", nargs="+", default=["newmark", "exudyn"])
    ap.add_argument("--json", metavar="FILE")
    args = ap.parse_args(argv)
    for kw in CASES.values():                                   # JIT, imports, windows
        for engine in args.engines:
            simulate(Scenario(duration=0.05, **kw), engine, progress=False)
    times = {}
    for _ in range(args.repeat):
        for engine in args.engines:
            durations = args.durations if engine == "newmark" else args.durations[:2]
            for T in durations:
                for name, kw in CASES.items():
                    sc = Scenario(duration=T, speed_kmh=300.0, **kw)
                    times.setdefault((engine, name, T), []).append(wall(sc, engine) / sc.steps)
    rows = []
    print(f"{'engine':>8s} {'track':>20s} {'T (s)':>6s} {'best us/step':>13s} {'median':>8s}")
    for (engine, name, T), w in times.items():
        best, med = 1e6 * min(w), 1e6 * statistics.median(w)
        rows.append({"engine": engine, "track": name, "duration_s": T,
                     "best_us_per_step": best, "median_us_per_step": med})
        print(f"{engine:>8s} {name:>20s} {T:6.1f} {best:13.2f} {med:8.2f}")
    print("ratio slab / ballasted of the per-step cost at the longest run (best, median):")
    for engine in args.engines:
        T = max(t for (e, _, t) in times if e == engine)
        for name in CASES:
            if name == "ballasted":
                continue
            a, b = times[(engine, name, T)], times[(engine, "ballasted", T)]
            print(f"  {engine:>8s} {name:>20s}: {min(a) / min(b):.2f}, "
                  f"{statistics.median(a) / statistics.median(b):.2f}")
        for name, short in (("slab", "slab, 60 bays"), ("slab, elastic base", "slab, elastic, 60 bays")):
            a, b = times[(engine, name, T)], times[(engine, short, T)]
            print(f"  {engine:>8s} {name:>20s} against 60 bays: {min(a) / min(b):.2f}, "
                  f"{statistics.median(a) / statistics.median(b):.2f}")
    if args.json:
        write_json(args.json, rows)


if __name__ == "__main__":
    main()
