"""Exudyn engine speed against the Newmark engine, warm, in one process, interleaved rounds.

    python benchmarks/bench_exudyn.py [--rounds N] [--duration S] [--speed KMH]
                                      [--exudyn-duration S] [--json FILE]

Default case: ballasted track, 250 km/h, 10 s, dt = 0.5 ms, through simulate() (model building
included), after a warm-up (numba caches, Exudyn import). Each round times, back to back:
the Newmark engine, the Exudyn engine's default path (newton="accelerated", native connectors),
its small-angle suspension (kinematics="small-angle") and, on --exudyn-duration seconds,
Exudyn's own Newton (newton="exudyn", the path of mbs.SolveDynamic) and, where the tree has it,
the contact as Exudyn connectors (build_system(sc, contact="connector"), also Exudyn's Newton;
build included as in simulate). Ratios are formed per
round (the cores are shared: a ratio from one round is what compares), reported as min and
median over the rounds, with Exudyn's Newton statistics. Runs on any version of the package
that has simulate() (options it lacks are left out), so that two trees can be compared
side by side: run it with each tree first on sys.path, alternately.
"""
from __future__ import annotations

import argparse
import inspect
import os
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))     # the tree this script is in

from mbs import Scenario, simulate  # noqa: E402
from timing import write_json  # noqa: E402

HAS_KINEMATICS = "kinematics" in inspect.signature(simulate).parameters
try:
    from mbs.engines.exudyn import build_system as _build_system
    HAS_CONNECTOR = "contact" in inspect.signature(_build_system).parameters
except ImportError:         # pragma: no cover - a tree without the Exudyn engine
    HAS_CONNECTOR = False


def wall(sc, **kw) -> float:
    t0 = time.perf_counter()
    simulate(sc, progress=False, **kw)
    return time.perf_counter() - t0


def wall_connector(sc) -> float:
    from mbs.engines.exudyn import build_system
    t0 = time.perf_counter()
    system = build_system(sc, contact="connector")
    system.solve(progress=False)
    system.release()
    return time.perf_counter() - t0


def newton_stats(sc) -> dict:
    from mbs.engines.exudyn import build_system
    out = {}
    for newton in ("accelerated", "exudyn"):
        system = build_system(sc)
        system.solve(newton=newton, progress=False)
        out[newton] = dict(system.last_stats)
        system.release()
    if HAS_CONNECTOR:
        system = build_system(sc, contact="connector")
        system.solve(progress=False)
        out["connector"] = dict(system.last_stats)
        system.release()
    return out


def summary(values) -> dict:
    return {"min": min(values), "median": statistics.median(values), "n": len(values)}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--duration", type=float, default=10.0)
    ap.add_argument("--speed", type=float, default=250.0)
    ap.add_argument("--exudyn-duration", type=float, default=0.5)
    ap.add_argument("--json")
    args = ap.parse_args(argv)

    load_before = os.getloadavg()
    warm = Scenario(duration=0.05)
    for kw in ({"engine": "newmark"}, {"engine": "exudyn"}, {"engine": "exudyn", "newton": "exudyn"}):
        simulate(warm, progress=False, **kw)
    if HAS_CONNECTOR:
        wall_connector(warm)

    sc = Scenario(speed_kmh=args.speed, duration=args.duration)
    short = sc.replace(duration=args.exudyn_duration)
    rows = {"newmark": [], "exudyn": [], "exudyn_small_angle": [], "newmark_short": [],
            "exudyn_newton": [], "exudyn_connector": []}
    for _ in range(args.rounds):
        rows["newmark"].append(wall(sc, engine="newmark"))
        rows["exudyn"].append(wall(sc, engine="exudyn"))
        if HAS_KINEMATICS:
            rows["exudyn_small_angle"].append(wall(sc, engine="exudyn", kinematics="small-angle"))
        rows["newmark_short"].append(wall(short, engine="newmark"))
        rows["exudyn_newton"].append(wall(short, engine="exudyn", newton="exudyn"))
        if HAS_CONNECTOR:
            rows["exudyn_connector"].append(wall_connector(short))
    r = args.rounds
    ratio = {
        "exudyn_over_newmark": summary([rows["exudyn"][i] / rows["newmark"][i] for i in range(r)]),
        # per step: the Exudyn-Newton path runs the short case
        "exudyn_newton_over_default": summary([
            (rows["exudyn_newton"][i] / short.steps) / (rows["exudyn"][i] / sc.steps)
            for i in range(r)]),
    }
    if HAS_CONNECTOR:
        ratio["connector_over_default"] = summary([
            (rows["exudyn_connector"][i] / short.steps) / (rows["exudyn"][i] / sc.steps)
            for i in range(r)])
        ratio["connector_over_exudyn_newton"] = summary([
            rows["exudyn_connector"][i] / rows["exudyn_newton"][i] for i in range(r)])
    if HAS_KINEMATICS:
        ratio["small_angle_over_newmark"] = summary(
            [rows["exudyn_small_angle"][i] / rows["newmark"][i] for i in range(r)])
    out = {"speed_kmh": args.speed, "duration_s": args.duration, "steps": sc.steps,
           "exudyn_newton_duration_s": args.exudyn_duration,
           "wall_s": {k: summary(v) for k, v in rows.items() if v}, "ratios": ratio,
           "newton_stats": newton_stats(short), "source": str(Path(__file__).resolve().parents[1]),
           "load_average": {"before": load_before, "after": os.getloadavg()}}
    print(f"ballasted, {args.speed:.0f} km/h, {args.duration:g} s, dt = {sc.dt * 1e3:g} ms "
          f"({sc.steps} steps), {r} interleaved rounds; tree {out['source']}; load average "
          f"{out['load_average']['before'][0]:.2f} before, {out['load_average']['after'][0]:.2f} after "
          f"({os.cpu_count()} cores)")
    for k, v in out["wall_s"].items():
        print(f"  {k:20s} wall min {v['min']:.3f} s, median {v['median']:.3f} s")
    for k, v in ratio.items():
        print(f"  {k:28s} min {v['min']:.2f}, median {v['median']:.2f}")
    for newton, st in out["newton_stats"].items():
        print(f"  {newton}: {st['newton_iterations'] / st['steps']:.2f} iterations per "
              f"step, {st['jacobians']} Jacobian(s) in {st['steps']} steps")
    if args.json:
        write_json(args.json, out, indent=2)


if __name__ == "__main__":
    main()
