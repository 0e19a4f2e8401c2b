"""Spectral engine speed: objective evaluations per minute, one core.

    python benchmarks/bench_spectral.py [--seconds S] [--json FILE]

* through ``envs.evaluate`` (the environment's objective, Table 1 baseline cached), one design at
  a time, random designs over the default action box;
* through the batch API ``mbs.engines.spectral.evaluate_batch`` (vectorised over designs), with
  every output and with only the three the objective needs (``keys=SIGMA_METRICS``);
* the moving-load receptance built from scratch (once per track and speed; cached afterwards).

Targets (issue 9): >= 10 000 evaluations per minute through envs.evaluate (aim >= 100 000 per
minute through the batch API). Best and median of three rounds.
"""
from __future__ import annotations

import argparse
import statistics
import tempfile
import time

import numpy as np

from envs.evaluation import conditions_of
from envs.motor_suspension import DEFAULT_BOUNDS, SIGMA_METRICS, evaluate
from mbs import Scenario
from mbs.engines import spectral
from timing import write_json

SYMBOLS = ("Km1", "Km2", "Cm1", "Cm2")


def random_designs(n: int, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    lo = np.log10([DEFAULT_BOUNDS[s][0] for s in SYMBOLS])
    hi = np.log10([DEFAULT_BOUNDS[s][1] for s in SYMBOLS])
    return 10 ** rng.uniform(lo, hi, (n, len(SYMBOLS)))


def rate(fn, seconds: float) -> float:
    n, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        n += fn()
    return 60.0 * n / (time.perf_counter() - t0)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=10.0, help="length of one round (s)")
    ap.add_argument("--json", metavar="FILE")
    args = ap.parse_args(argv)
    rows = {}

    with tempfile.TemporaryDirectory() as tmp:          # a cold receptance, not the disk cache
        import os
        old = os.environ.get("MBS_CACHE")
        os.environ["MBS_CACHE"] = tmp
        spectral._MEMORY.clear()
        t0 = time.perf_counter()
        spectral.track_receptance(Scenario(speed_kmh=275.0), 600.0)
        rows["receptance_build_s"] = time.perf_counter() - t0
        if old is None:
            del os.environ["MBS_CACHE"]
        else:
            os.environ["MBS_CACHE"] = old

    cond = conditions_of(engine="spectral")
    designs = random_designs(100000)
    evaluate(cond.base_design(), conditions=cond)        # baseline, receptance, JIT
    it = iter(range(10**9))

    def one():
        d = designs[next(it) % len(designs)]
        evaluate(dict(zip(SYMBOLS, d)), conditions=cond)
        return 1

    sc = Scenario()
    spectral.evaluate_batch(sc, designs[:8], SYMBOLS)

    def batch():
        k = next(it) % (len(designs) - 64)
        spectral.evaluate_batch(sc, designs[k:k + 64], SYMBOLS)
        return 64

    def batch_objective():
        k = next(it) % (len(designs) - 64)
        spectral.evaluate_batch(sc, designs[k:k + 64], SYMBOLS, keys=SIGMA_METRICS)
        return 64

    for name, fn in (("evaluate_per_min", one), ("batch_per_min", batch),
                     ("batch_objective_per_min", batch_objective)):
        rates = [rate(fn, args.seconds) for _ in range(3)]
        rows[name] = {"best": max(rates), "median": statistics.median(rates)}
    print(f"receptance build (cold, one speed): {rows['receptance_build_s']:.2f} s")
    for name, target in (("evaluate_per_min", 10000), ("batch_per_min", 100000),
                         ("batch_objective_per_min", 100000)):
        r = rows[name]
        print(f"{name:24s} best {r['best']:9.0f}  median {r['median']:9.0f}  "
              f"target >= {target}: {'met' if r['best'] >= target else 'NOT met'}")
    if args.json:
        write_json(args.json, rows)


if __name__ == "__main__":
    main()
