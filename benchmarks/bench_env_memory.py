"""Memory over many consecutive episodes of MotorSuspension-v0 (a leak check, not a test).

    python benchmarks/bench_env_memory.py --episodes 200 --engine exudyn --duration 0.05

Prints the resident set size (VmRSS) every 20 episodes and the growth from episode 20 to the end
(the first episodes load libraries and fill caches).
"""
from __future__ import annotations

import argparse
import gc

import numpy as np

from envs.motor_suspension import MotorSuspensionEnv
from timing import write_json


def rss_mib() -> float:
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024
    return float("nan")


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--episodes", type=int, default=200)
    ap.add_argument("--engine", default="exudyn")
    ap.add_argument("--track", default="ballasted")
    ap.add_argument("--duration", type=float, default=0.05)
    ap.add_argument("--json")
    args = ap.parse_args(argv)
    env = MotorSuspensionEnv(engine=args.engine, track=args.track, duration=args.duration,
                             discard=0.0, common_random_numbers=True)
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    samples = []
    for ep in range(1, args.episodes + 1):
        env.reset()
        env.step(rng.uniform(-1, 1, 4).astype(np.float32))
        if ep % 20 == 0:
            gc.collect()
            samples.append((ep, rss_mib()))
            print(f"episode {ep:4d}: RSS {samples[-1][1]:8.1f} MiB", flush=True)
    growth = samples[-1][1] - samples[0][1]
    print(f"RSS growth from episode {samples[0][0]} to {samples[-1][0]}: {growth:+.1f} MiB "
          f"({growth / (samples[-1][0] - samples[0][0]) * 1024:+.1f} KiB per episode)")
    if args.json:
        write_json(args.json, {"samples": samples, "growth_mib": growth, **vars(args)})


if __name__ == "__main__":
    main()
