"""Shared timing helpers of the benchmark scripts: best wall time, min / median over rounds, and
running one script in several source trees as alternating processes (side by side with an older
version of the package)."""
from __future__ import annotations

import json
import os
import platform
import statistics
import subprocess
import sys
import time


def best_wall(sc, engine: str, repeat: int) -> float:
    """Best wall time (s) of ``repeat`` runs: another job on the machine only ever adds time."""
    from mbs import simulate
    walls = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        simulate(sc, engine, progress=False)
        walls.append(time.perf_counter() - t0)
    return min(walls)


def spread(rates: dict, path: str | None = None) -> dict:
    """{variant: {min, median, max, rounds}} of {variant: [rate per round]}, also written to the
    JSON file ``path`` if given. The median is the figure to compare: the rounds of a shared
    machine differ by the other jobs' load, and interleaved variants see the same load."""
    rows = {name: {"min": min(r), "median": statistics.median(r), "max": max(r), "rounds": list(r)}
            for name, r in rates.items()}
    if path:
        write_json(path, rows)
    return rows


def write_json(path, obj, indent: int = 1) -> None:
    """``obj`` as JSON in ``path``, atomically: a results file that a later comparison reads is
    complete or absent, never half written by an interrupted benchmark."""
    from mbs.util.fileio import atomic_write
    with atomic_write(path, "w") as f:
        json.dump(obj, f, indent=indent)


def load_average() -> list:
    """The 1, 5 and 15 minute load averages (what `uptime` prints), [] where unknown."""
    try:
        return [round(x, 2) for x in os.getloadavg()]
    except OSError:
        return []


def machine() -> dict:
    """What the figures were measured on."""
    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as f:
            cpu = next(l.split(":", 1)[1].strip() for l in f if l.startswith("model name"))
    except (OSError, StopIteration):
        pass
    return {"cpu": cpu, "cores": os.cpu_count(), "python": platform.python_version(),
            "platform": platform.platform()}


def tree_env(tree: str) -> dict:
    """The environment of a process that runs the package of source tree ``tree``: the tree first
    on PYTHONPATH (an installed or editable copy elsewhere is not picked up) and its own result
    and kernel cache (MBS_CACHE=<tree>/.cache-mbs-bench), so that neither tree reads the other's
    files."""
    return {**os.environ, "PYTHONPATH": tree, "MBS_CACHE": os.path.join(tree, ".cache-mbs-bench")}


def run_in_tree(tree: str, args: list, capture: bool = False):
    """Run ``python *args`` with cwd and PYTHONPATH at ``tree``; (wall time s, stdout or None)."""
    t0 = time.perf_counter()
    done = subprocess.run([sys.executable, *args], cwd=tree, env=tree_env(tree), check=True,
                          stdout=subprocess.PIPE if capture else subprocess.DEVNULL,
                          stderr=subprocess.DEVNULL, text=True)
    return time.perf_counter() - t0, (done.stdout if capture else None)


def alternate(trees: dict, rounds: int, measure, log=sys.stderr) -> dict:
    """{tree name: [measure(name, tree) per round]}, the trees in alternating order (A B, B A,
    ...) so that a change in the machine's load falls on all of them alike."""
    names = list(trees)
    out = {k: [] for k in names}
    for i in range(rounds):
        for k in (names if i % 2 == 0 else names[::-1]):
            out[k].append(measure(k, trees[k]))
        show = lambda v: f"{v:.4g}" if isinstance(v, (int, float)) else json.dumps(
            {a: round(b, 1) for a, b in v.items()})
        print(f"{i + 1:3d}/{rounds}: " + ", ".join(f"{k} {show(out[k][-1])}" for k in names)
              + f"  (load {load_average()[:1]})", file=log)
    return out


def child_rates(trees: dict, script: str, variant, seconds: float, rounds: int) -> dict:
    """{tree name: [rate per round]} of ``script --child variant --seconds S`` run in each tree
    (a fresh process per round, which prints one JSON line {"rate": ...}: the rate, or the
    whole line where it has more); ``variant`` a name, or {tree name: name} where the trees run
    different variants."""
    script = os.path.abspath(script)
    of = variant if isinstance(variant, dict) else dict.fromkeys(trees, variant)

    def measure(name, tree):
        _, out = run_in_tree(tree, [script, "--child", of[name], "--seconds", str(seconds)], True)
        got = json.loads(out.strip().splitlines()[-1])
        return got["rate"] if len(got) == 1 else got

    return alternate(trees, rounds, measure)


def ratios(rates: dict, after: str, before: str) -> dict:
    """Per-round ratios after / before, and their min and median."""
    r = [a / b for a, b in zip(rates[after], rates[before])]
    return {"rounds": r, "min": min(r), "median": statistics.median(r)}
