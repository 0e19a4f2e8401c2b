"""Newmark engine speed: simulated seconds per wall second for the default coupled run.

    python benchmarks/bench_newmark.py [--json FILE]

Cases: ballasted track, dt = 0.5 ms, (250 km/h, 10 s) - the target is at most 2 s wall -,
(350 km/h, 10 s) and (250 km/h, 30 s): with the travelling track window the cost per simulated
second must not grow with the distance travelled. The JIT is warmed up first and excluded; the
wall time includes building the model (matrices, irregularity, static equilibrium).
"""
from __future__ import annotations

import argparse

from mbs import Scenario, simulate
from timing import best_wall, write_json

CASES = [(250.0, 10.0), (350.0, 10.0), (250.0, 30.0)]


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--json")
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args(argv)
    simulate(Scenario(duration=0.05), engine="newmark", progress=False)  # compile / load the JIT cache
    rows = []
    for speed, duration in CASES:
        sc = Scenario(speed_kmh=speed, duration=duration)
        wall = best_wall(sc, "newmark", args.repeat)
        rows.append({"speed_kmh": speed, "duration_s": duration, "distance_m": sc.speed * duration,
                     "wall_s": wall, "sim_s_per_wall_s": duration / wall,
                     "us_per_step": 1e6 * wall / sc.steps})
        print(f"{speed:5.0f} km/h {duration:4.0f} s ({sc.speed * duration:6.0f} m): wall {wall:6.3f} s, "
              f"{duration / wall:6.2f} simulated s per wall s, {1e6 * wall / sc.steps:6.1f} us/step")
    if args.json:
        write_json(args.json, rows, indent=2)


if __name__ == "__main__":
    main()
