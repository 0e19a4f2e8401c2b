"""Design-objective evaluations per minute through ``envs.evaluate`` on the spectral engine, one
core, with an objective that includes the hanger DELs and constraints on the frame.

    python benchmarks/bench_objective.py [--seconds S] [--rounds R] [--json FILE]
    python benchmarks/bench_objective.py --before TREE [--after .] [--seconds S] [--rounds R]

Three variants, interleaved round by round (the machine is shared: the rounds see the same load):

* ``paper``: the default objective (motor 1's three sigmas), every output computed;
* ``design_all``: OBJECTIVE and CONSTRAINTS below, every output computed (``all_metrics=True``);
* ``design_fast``: the same, only the keys they need computed (``all_metrics=False``).

Target: >= 10 000 evaluations per minute for ``design_fast``. Random designs over the default
action box, Table 1 baseline cached (as in the env). Reports min and median over the rounds.

Side by side with another tree (``--before``, e.g. ``git archive 33f1d60 | tar -x -C /tmp/old``):
each round runs one fresh process per tree and variant (PYTHONPATH and cwd at the tree, its own
caches: timing.tree_env), the trees alternating, warmed up (kernels, receptance, baseline)
before the timed ``--seconds``. The variants use only what both trees have:

* ``evaluate``: ``envs.evaluate(design, engine="spectral")`` with its defaults, one design a call;
* ``batch``: ``mbs.engines.spectral.evaluate_batch(Scenario(), designs, SYMBOLS,
  keys=SIGMA_METRICS)``, 64 designs a call, the objective's keys;
* ``batch_fast``: the same with ``quadrature="fast"`` in the ``--after`` tree (against ``batch``
  in the ``--before`` tree, which may not have the option).

``--grid-error N`` reports instead the largest relative difference of every key between
``quadrature="fast"`` and the standard grid over N random designs in several conditions.

Reports each tree's min and median designs per minute of wall time and of the process's CPU
time (on cores shared with other jobs the CPU time is the steadier measure of the work) and the
after / before ratio per round, with the machine and its load averages.
"""
from __future__ import annotations

import argparse
import time

import numpy as np
import json
import os
import sys

from timing import child_rates, load_average, machine, ratios, spread, write_json

SYMBOLS = ("Km1", "Km2", "Cm1", "Cm2")
OBJECTIVE = {"motor1_z_acc_rms": 1.0, "motor1_pitch_acc_rms": 1.0, "motor1_clearance_rms": 1.0,
             "frame1_z_acc_rms": 1.0, "motor1_km1_force_del": 1.0, "motor1_km2_force_del": 1.0}
CONSTRAINTS = {"frame1_motor1_km1_z_acc_rms": 1.1, "motor1_km1_force_del": 1.0,
               "motor1_km1_travel_rms": "1 mm"}


def random_designs(n: int, seed: int = 0) -> np.ndarray:
    from envs.motor_suspension import DEFAULT_BOUNDS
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


BATCH = 64                  # designs per evaluate_batch call in the ``batch`` variant


def child(variant: str, seconds: float) -> dict:
    """Designs per minute of wall time ("rate") and of the process's CPU time ("cpu_rate") of one
    side-by-side variant in this process's tree, after warm-up."""
    from envs.motor_suspension import SIGMA_METRICS, evaluate
    from mbs import Scenario
    from mbs.engines import spectral
    designs = random_designs(200000)
    if variant == "evaluate":
        def fn(k):
            evaluate(dict(zip(SYMBOLS, designs[k % len(designs)])), engine="spectral")
            return 1
    else:
        sc = Scenario()
        kw = {"quadrature": "fast"} if variant == "batch_fast" else {}

        def fn(k):
            k %= len(designs) - BATCH
            spectral.evaluate_batch(sc, designs[k:k + BATCH], SYMBOLS, keys=SIGMA_METRICS, **kw)
            return BATCH
    for k in range(3):
        fn(k)
    n, t0, c0 = 0, time.perf_counter(), time.process_time()
    while time.perf_counter() - t0 < seconds:
        n += fn(n)
    return {"rate": 60.0 * n / (time.perf_counter() - t0),
            "cpu_rate": 60.0 * n / (time.process_time() - c0)}


GRID_CONDITIONS = [{"speed_kmh": 160.0}, {"speed_kmh": 250.0}, {"speed_kmh": 350.0},
                   {"track": "slab", "speed_kmh": 300.0}, {"track": "rigid"},
                   {"irregularity": "german-high"}]


def grid_error(n: int, path: str | None) -> None:
    """Largest |fast / standard - 1| of every key of evaluate_batch over n random designs (the
    contact-loss probabilities left out: Gaussian tails of the wheel-force stds, which are in)."""
    from mbs import Scenario
    from mbs.engines import spectral
    designs = random_designs(n, seed=7)
    rows = {}
    for kw in GRID_CONDITIONS:
        sc = Scenario(**kw)
        std = spectral.evaluate_batch(sc, designs, SYMBOLS)
        fast = spectral.evaluate_batch(sc, designs, SYMBOLS, quadrature="fast")
        err = {k: float(np.nanmax(np.abs(fast[k] / v - 1))) for k, v in std.items()
               if not k.endswith("_contact_loss_probability") and np.all(v > 0)}
        worst = max(err, key=err.get)
        obj = max(err[k] for k in ("motor1_z_acc_rms", "motor1_pitch_acc_rms", "motor1_clearance_rms"))
        label = ", ".join(f"{k}={v}" for k, v in kw.items())
        rows[label] = {"max": err[worst], "key": worst, "objective_keys": obj}
        print(f"{label:32s} max {100 * err[worst]:.3f} % ({worst}); objective's keys "
              f"{100 * obj:.3f} %; {n} designs")
    print(f"largest over all: {100 * max(r['max'] for r in rows.values()):.3f} % (bound 0.3 %)")
    if path:
        write_json(path, {"designs": n, "conditions": rows})


def side_by_side(args) -> None:
    trees = {"before": os.path.abspath(args.before), "after": os.path.abspath(args.after)}
    load0 = load_average()
    out = {"machine": machine(), "trees": trees, "seconds": args.seconds, "variants": {}}
    for variant in args.variants:
        run = {"before": "batch", "after": variant} if variant == "batch_fast" else variant
        got = child_rates(trees, __file__, run, args.seconds, args.rounds)
        out["variants"][variant] = {}
        for measure, label in (("rate", "wall"), ("cpu_rate", "CPU")):
            rates = {k: [r[measure] for r in v] for k, v in got.items()}
            rows = spread(rates)
            rows["ratio"] = ratios(rates, "after", "before")
            out["variants"][variant][measure] = rows
            for k in trees:
                print(f"{variant:10s} {k:6s} min {rows[k]['min']:8.0f}  median {rows[k]['median']:8.0f} "
                      f"per minute of {label} time")
            r = rows["ratio"]
            print(f"{variant:10s} after / before ({label}) per round: min {r['min']:.2f}, median "
                  f"{r['median']:.2f} ({', '.join(f'{x:.2f}' for x in r['rounds'])})")
    out["load_average"] = [load0, load_average()]
    print(f"machine: {out['machine']['cpu']}, {out['machine']['cores']} cores; load average "
          f"{load0} at the start, {out['load_average'][1]} at the end; before = {trees['before']}")
    if args.json:
        write_json(args.json, out)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=5.0, help="length of one round (s)")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--json", metavar="FILE")
    ap.add_argument("--before", metavar="TREE", help="side by side with this source tree")
    ap.add_argument("--after", metavar="TREE", default=os.path.join(os.path.dirname(__file__), ".."),
                    help="the tree measured against --before (default: this one)")
    ap.add_argument("--variants", nargs="+", default=["evaluate", "batch", "batch_fast"],
                    choices=["evaluate", "batch", "batch_fast"], help="side-by-side variants")
    ap.add_argument("--child", choices=["evaluate", "batch", "batch_fast"], help=argparse.SUPPRESS)
    ap.add_argument("--grid-error", type=int, metavar="N",
                    help="report the fast quadrature's error over N random designs instead")
    args = ap.parse_args(argv)
    if args.seconds <= 0 or args.rounds < 1:
        ap.error("--seconds must be > 0 and --rounds at least 1")
    if args.child:
        print(json.dumps(child(args.child, args.seconds)))
        return
    if args.grid_error:
        grid_error(args.grid_error, args.json)
        return
    if args.before:
        side_by_side(args)
        return
    from envs.motor_suspension import evaluate, make_objective
    from envs.evaluation import conditions_of
    cond = conditions_of(engine="spectral")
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
