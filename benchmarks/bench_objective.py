"""Design-objective evaluations per minute through ``envs.evaluate`` on the spectral engine, one
core, with an objective that includes the hanger DELs and constraints on the frame.

    python benchmarks/bench_objective.py [--seconds S] [--rounds R] [--json FILE]

Three variants, interleaved round by round (the machine is shared: the rounds see the same load):

* ``paper``: the default objective (motor 1's three sigmas), every output computed;
* ``design_all``: OBJECTIVE and CONSTRAINTS below, every output computed (``all_metrics=True``);
* ``design_fast``: the same, only the keys they need computed (``all_metrics=False``).

Target: >= 10 000 evaluations per minute for ``design_fast``. Random designs over the default
action box, Table 1 baseline cached (as in the env). Reports min and median over the rounds.
"""
from __future__ import annotations

import argparse
import time

import numpy as np
from timing import spread

from envs.motor_suspension import DEFAULT_BOUNDS, DesignConditions, evaluate, make_objective

SYMBOLS = ("Km1", "Km2", "Cm1", "Cm2")
OBJECTIVE = {"motor1_z_acc_rms": 1.0, "motor1_pitch_acc_rms": 1.0, "motor1_clearance_rms": 1.0,
             "frame1_z_acc_rms": 1.0, "motor1_km1_force_del": 1.0, "motor1_km2_force_del": 1.0}
CONSTRAINTS = {"frame1_motor1_km1_z_acc_rms": 1.1, "motor1_km1_force_del": 1.0,
               "motor1_km1_travel_rms": "1 mm"}


def random_designs(n: int, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    lo = np.log10([DEFAULT_BOUNDS[s][0] for s in SYMBOLS])
    hi = np.log10([DEFAULT_BOUNDS[s][1] for s in SYMBOLS])
    return 10 ** rng.uniform(lo, hi, (n, len(SYMBOLS)))


def rate(fn, designs, seconds: float) -> float:
    n, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        fn(dict(zip(SYMBOLS, designs[n % len(designs)])))
        n += 1
    return 60.0 * n / (time.perf_counter() - t0)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=5.0, help="length of one round (s)")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--json", metavar="FILE")
    args = ap.parse_args(argv)
    cond = DesignConditions(engine="spectral")
    obj = make_objective(OBJECTIVE, CONSTRAINTS, conditions=cond)
    variants = {
        "paper": lambda d: evaluate(d, conditions=cond),
        "design_all": lambda d: evaluate(d, conditions=cond, objective=obj),
        "design_fast": lambda d: evaluate(d, conditions=cond, objective=obj, all_metrics=False),
    }
    designs = random_designs(200000)
    for fn in variants.values():          # baseline, receptance, JIT
        fn({})
    rates = {name: [] for name in variants}
    for _ in range(args.rounds):
        for name, fn in variants.items():
            rates[name].append(rate(fn, designs, args.seconds))
    rows = spread(rates, args.json)
    for name, r in rows.items():
        print(f"{name:12s} min {r['min']:8.0f}  median {r['median']:8.0f}  max {r['max']:8.0f} per minute")
    r = rows["design_fast"]
    print(f"design_fast target >= 10000 per minute: {'met' if r['median'] >= 10000 else 'NOT met'} (median)")


if __name__ == "__main__":
    main()
