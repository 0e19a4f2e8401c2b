"""Exudyn engine speed: the default coupled run, and its ratio to the Newmark engine in the same run.

    python benchmarks/bench_exudyn.py [--repeat N] [--duration S] [--speed KMH] [--json FILE]

Default case: ballasted track, 250 km/h, 10 s, dt = 0.5 ms (issue #3: at most 20 s wall on a
2-core machine). Both engines are warmed up first (numba caches, Exudyn import) and timed with the
same model-building overhead (simulate()); the best of N repeats is reported, since another job
on the machine inflates single runs. Also prints Exudyn's Newton statistics for the run.
"""
from __future__ import annotations

import argparse
import json

from mbs import Scenario, simulate
from timing import best_wall
from mbs.engines import exudyn as exudyn_engine
from mbs.model import build

TARGET_WALL_S = 20.0


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=1)
    ap.add_argument("--duration", type=float, default=10.0)
    ap.add_argument("--speed", type=float, default=250.0)
    ap.add_argument("--json")
    args = ap.parse_args(argv)

    warm = Scenario(duration=0.05)
    simulate(warm, "newmark", progress=False)
    simulate(warm, "exudyn", progress=False)

    sc = Scenario(speed_kmh=args.speed, duration=args.duration)
    wall_exu = best_wall(sc, "exudyn", args.repeat)
    wall_nm = best_wall(sc, "newmark", max(args.repeat, 3))

    stats = {}
    exudyn_engine._run(exudyn_engine._Build(build(sc.replace(duration=min(1.0, sc.duration)))),
                       progress=False, stats=stats)
    row = {"speed_kmh": args.speed, "duration_s": args.duration, "steps": sc.steps,
           "exudyn_wall_s": wall_exu, "exudyn_sim_s_per_wall_s": args.duration / wall_exu,
           "exudyn_us_per_step": 1e6 * wall_exu / sc.steps,
           "newmark_wall_s": wall_nm, "newmark_sim_s_per_wall_s": args.duration / wall_nm,
           "exudyn_over_newmark": wall_exu / wall_nm,
           "newton_iterations_per_step": stats["newton_iterations"] / stats["steps"],
           "jacobians": stats["jacobians"]}
    print(f"ballasted, {args.speed:.0f} km/h, {args.duration:g} s, dt = {sc.dt * 1e3:g} ms "
          f"({sc.steps} steps)")
    met = wall_exu * 10.0 / args.duration <= TARGET_WALL_S
    print(f"  exudyn : wall {wall_exu:7.2f} s, {row['exudyn_sim_s_per_wall_s']:6.3f} simulated s "
          f"per wall s, {row['exudyn_us_per_step']:6.0f} us/step "
          f"(target <= {TARGET_WALL_S:g} s per 10 s: {'met' if met else 'NOT met'})")
    print(f"  newmark: wall {wall_nm:7.2f} s, {row['newmark_sim_s_per_wall_s']:6.2f} simulated s per wall s")
    print(f"  ratio exudyn / newmark: {row['exudyn_over_newmark']:.1f}")
    print(f"  exudyn Newton: {row['newton_iterations_per_step']:.2f} iterations per step, "
          f"{stats['jacobians']} Jacobian factorisation(s) in {stats['steps']} steps (1 s run)")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(row, f, indent=2)


if __name__ == "__main__":
    main()
