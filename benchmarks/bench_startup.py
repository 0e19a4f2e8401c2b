"""Whole-process time of a warm command-line run, one tree against another (interleaved).

    python benchmarks/bench_startup.py --before /tmp/mbs-main [--after .] [--repeat 15] [--json FILE]

Each tree runs ``python -m mbs simulate --engine newmark --quiet`` (the default scenario: 250 km/h,
10 s, dt 0.5 ms, ballasted track) in a fresh interpreter with PYTHONPATH at the tree and its own cache
(timing.tree_env), after one untimed run that fills its numba cache. Runs alternate between the trees, so a change in the
machine's load falls on both; the figures are the min and median of the wall times and their
ratios (after / before). ``--before`` is typically a checkout of main, e.g.
``git worktree add /tmp/mbs-main main`` or ``git archive main | tar -x -C /tmp/mbs-main``.
"""
from __future__ import annotations

import argparse
import os
import statistics
import sys

from timing import alternate, load_average, machine, run_in_tree, write_json

COMMAND = ["-m", "mbs", "simulate", "--engine", "newmark", "--quiet"]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    ap.add_argument("--before", required=True, help="tree of the reference version (e.g. main)")
    ap.add_argument("--after", default=".", help="tree of the version measured")
    ap.add_argument("--repeat", type=int, default=15, help="timed runs per tree")
    ap.add_argument("--json", metavar="FILE", help="write the wall times and statistics as JSON")
    args = ap.parse_args(argv)
    trees = {"before": os.path.abspath(args.before), "after": os.path.abspath(args.after)}
    load0 = load_average()
    for t in trees.values():
        run_in_tree(t, COMMAND)        # warm-up: numba cache filled, files in the OS cache
    walls = alternate(trees, args.repeat, lambda k, t: run_in_tree(t, COMMAND)[0])
    stats = {k: {"min_s": min(w), "median_s": statistics.median(w)} for k, w in walls.items()}
    ratio = {s: stats["after"][s] / stats["before"][s] for s in ("min_s", "median_s")}
    per_round = sorted(a / b for a, b in zip(walls["after"], walls["before"]))
    print(f"machine: {machine()['cpu']}, {machine()['cores']} cores; load average "
          f"{load0} at the start, {load_average()} at the end")
    for k in trees:
        print(f"{k:6s} ({trees[k]}): min {stats[k]['min_s']:.2f} s, median {stats[k]['median_s']:.2f} s")
    print(f"after / before: min {ratio['min_s']:.2f}, median {ratio['median_s']:.2f} "
          f"(per pair: median {statistics.median(per_round):.2f}, "
          f"{per_round[0]:.2f}-{per_round[-1]:.2f})")
    if args.json:
        write_json(args.json, {"command": ["python", *COMMAND], "trees": trees,
                               "walls_s": walls, "stats": stats, "ratio": ratio,
                               "machine": machine(), "load_average": [load0, load_average()]},
                   indent=2)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
