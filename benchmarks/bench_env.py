"""MotorSuspension-v0 steps per second with the default kwargs on the spectral engine.

    python benchmarks/bench_env.py [--seconds S] [--rounds R] [--workers 2] [--json FILE]

Two variants, interleaved round by round (the machine is shared: the rounds see the same load):

* ``single``: one ``MotorSuspensionEnv(engine="spectral")``, ``reset()`` and ``step`` of a
  random action per episode. ``reset()`` draws a new irregularity realisation from the env's
  RNG, as a training loop does;
* ``subproc``: stable-baselines3's ``SubprocVecEnv`` of ``--workers`` such envs (auto-reset),
  steps counted over all workers (skipped without stable-baselines3, the ``rl`` extra).

Each variant is warmed up first (kernels, receptance, Table 1 baseline). Reports the min and
median steps/s over the rounds. To compare two trees, run the script from each (``PYTHONPATH``)
round by round and compare the medians as a ratio.
"""
from __future__ import annotations

import argparse
import sys
import time

import numpy as np
from timing import spread

from envs.motor_suspension import MotorSuspensionEnv


def make_env():
    return MotorSuspensionEnv(engine="spectral")


class Single:
    def __init__(self, seed: int = 0):
        self.env = make_env()
        self.env.reset(seed=seed)
        self.env.action_space.seed(seed)

    def steps(self) -> int:
        self.env.reset()
        self.env.step(self.env.action_space.sample())
        return 1

    def close(self):
        self.env.close()


class Subproc:
    def __init__(self, workers: int, seed: int = 0):
        from stable_baselines3.common.vec_env import SubprocVecEnv
        self.venv = SubprocVecEnv([make_env] * workers)
        self.venv.seed(seed)
        self.venv.reset()
        self.rng = np.random.default_rng(seed)
        self.shape = (workers,) + self.venv.action_space.shape

    def steps(self) -> int:
        self.venv.step(self.rng.uniform(-1, 1, self.shape).astype(np.float32))   # auto-resets
        return self.shape[0]

    def close(self):
        self.venv.close()


def rate(variant, seconds: float) -> float:
    n, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        n += variant.steps()
    return n / (time.perf_counter() - t0)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=5.0, help="length of one round per variant (s)")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--workers", type=int, default=2, help="SubprocVecEnv workers")
    ap.add_argument("--variants", nargs="+", default=["single", "subproc"], choices=["single", "subproc"])
    ap.add_argument("--json", metavar="FILE")
    args = ap.parse_args(argv)
    if args.seconds <= 0 or args.rounds < 1 or args.workers < 1:
        ap.error("--seconds must be > 0, --rounds and --workers at least 1")
    variants = {}
    if "single" in args.variants:
        variants["single"] = Single()
    if "subproc" in args.variants:
        try:
            variants["subproc"] = Subproc(args.workers)
        except ImportError:
            print("subproc: skipped (needs stable-baselines3, the rl extra)", file=sys.stderr)
    try:
        for v in variants.values():           # kernels, receptance, the Table 1 baseline
            for _ in range(3):
                v.steps()
        rates = {name: [] for name in variants}
        for _ in range(args.rounds):
            for name, v in variants.items():
                rates[name].append(rate(v, args.seconds))
    finally:
        for v in variants.values():
            v.close()
    for name, r in spread(rates, args.json).items():
        print(f"{name:8s} min {r['min']:7.1f}  median {r['median']:7.1f}  max {r['max']:7.1f} steps/s")


if __name__ == "__main__":
    main()
