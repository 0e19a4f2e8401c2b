"""The issue-8 speed table: default run in-process, whole CLI process, environment throughput.

    python benchmarks/bench_speed.py [--repeat N] [--env-seconds S] [--json FILE] [--skip-exudyn]

Rows (min and median over repeats; the 2 cores are shared, so compare runs of one session):
* default run in-process (ballasted, 250 km/h, 10 s, dt 0.5 ms) on Newmark and on Exudyn,
  through ``simulate`` (model building included), JIT and imports warmed up first;
* ``python -m mbs simulate --engine newmark --quiet`` as a whole process (warm caches), and
  ``python -c "import mbs"``;
* MotorSuspension-v0 evaluations per minute (its default 5 s runs, common random numbers):
  Newmark on one worker and on two (AsyncVectorEnv, SAME_STEP autoreset), Exudyn on one.

Targets (issue 8): Newmark <= 0.2 s, Exudyn <= 4 s, whole process <= 1.0 s, env Newmark >= 500/min
on one worker and >= 900/min on two, env Exudyn >= 30/min.
"""
from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import time

import numpy as np

from timing import write_json

TARGETS = {"newmark_default_s": ("<=", 0.2), "exudyn_default_s": ("<=", 4.0),
           "process_newmark_s": ("<=", 1.0), "env_newmark_1_per_min": (">=", 500),
           "env_newmark_2_per_min": (">=", 900), "env_exudyn_1_per_min": (">=", 30)}


def _stats(values):
    return {"min": min(values), "median": statistics.median(values), "n": len(values)}


def in_process(engine: str, repeat: int) -> dict:
    from mbs import Scenario, simulate
    simulate(Scenario(duration=0.05), engine, progress=False)   # JIT / import warm-up
    walls = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        simulate(Scenario(), engine, progress=False)
        walls.append(time.perf_counter() - t0)
    return _stats(walls)


def whole_process(args: list[str], repeat: int) -> dict:
    subprocess.run([sys.executable, *args], check=True, capture_output=True)  # warm the caches
    walls = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        subprocess.run([sys.executable, *args], check=True, capture_output=True)
        walls.append(time.perf_counter() - t0)
    return _stats(walls)


def env_rate(engine: str, workers: int, seconds: float, rounds: int) -> dict:
    """Evaluations per minute of MotorSuspension-v0, each round timed over ``seconds``."""
    import gymnasium as gym
    import envs  # noqa: F401  (registers the env)
    kw = dict(engine=engine, common_random_numbers=True)
    if workers == 1:
        env = gym.make("MotorSuspension-v0", **kw)
        env.reset(seed=0)
        env.step(env.action_space.sample())                    # baseline + warm-up
        step = lambda a: env.step(a[0])                        # noqa: E731
    else:
        env = gym.vector.AsyncVectorEnv([lambda: gym.make("MotorSuspension-v0", **kw)] * workers,
                                        autoreset_mode=gym.vector.AutoresetMode.SAME_STEP)
        env.reset(seed=0)
        env.step(env.action_space.sample())
        step = env.step
    rng = np.random.default_rng(1)
    rates = []
    for _ in range(rounds):
        n, t0 = 0, time.perf_counter()
        while time.perf_counter() - t0 < seconds:
            step(rng.uniform(-1, 1, (workers, 4)).astype(np.float32))
            n += workers
        rates.append(60.0 * n / (time.perf_counter() - t0))
    env.close()
    s = _stats(rates)
    # for a rate the best round is the maximum: report it under "min" of the time per evaluation
    return {"max": max(rates), "median": s["median"], "n": s["n"]}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=7, help="repeats of each timed run (default 7)")
    ap.add_argument("--env-seconds", type=float, default=15.0,
                    help="length of one environment-throughput round (s, default 15)")
    ap.add_argument("--skip-exudyn", action="store_true")
    ap.add_argument("--json", metavar="FILE")
    args = ap.parse_args(argv)
    rows = {}
    rows["newmark_default_s"] = in_process("newmark", args.repeat)
    if not args.skip_exudyn:
        rows["exudyn_default_s"] = in_process("exudyn", max(3, args.repeat // 2))
    rows["import_mbs_s"] = whole_process(["-c", "import mbs"], args.repeat)
    rows["process_newmark_s"] = whole_process(
        ["-m", "mbs", "simulate", "--engine", "newmark", "--quiet"], args.repeat)
    rows["env_newmark_1_per_min"] = env_rate("newmark", 1, args.env_seconds, 3)
    rows["env_newmark_2_per_min"] = env_rate("newmark", 2, args.env_seconds, 3)
    if not args.skip_exudyn:
        rows["env_exudyn_1_per_min"] = env_rate("exudyn", 1, 2 * args.env_seconds, 2)
    print(f"{'quantity':26s} {'best':>10s} {'median':>10s}  target")
    for key, r in rows.items():
        best = r.get("min", r.get("max"))
        op, lim = TARGETS.get(key, ("", None))
        ok = "" if lim is None else (
            f"{op} {lim:g}: " + ("met" if (best <= lim if op == "<=" else best >= lim) else "NOT met"))
        print(f"{key:26s} {best:10.3f} {r['median']:10.3f}  {ok}")
    if args.json:
        write_json(args.json, rows)


if __name__ == "__main__":
    main()
