"""The elastomer and hydraulic optima with the rubber as rubber.

The trade-off study searches with the viscous stand-in of the rubber, Cm = eta K / omega_ref
(omega_ref the motor's pitch frequency on its hangers). This reruns its nominal constrained
search (study 1: nominal.constrained_optimum, with the study's objective, constraints, penalty,
damper cost, seed and CMA-ES budget, at its speeds) of the elastomer and hydraulic design spaces
with the hangers hysteretic, K (1 + i eta) exactly on the spectral engine (Scenario
``mount_model="hysteretic"``), beside the same search with the stand-in. Each optimum is
evaluated under both models, so that the move of the objective splits into what the model does
to a design and what re-optimising buys; the gains are stated against Table 1 and against the
rubber-damped Table 1 under each model.

    python -m studies.tradeoffs.rubber --out docs/tradeoffs/rubber [--speeds 250 350] [--quick]

Writes results.json (schema.RubberResults), optima.md (the tables) and optima.png in --out,
each atomically; progress on stderr. ``--speeds`` fewer than the study's is recorded in the
files' ``reductions``; ``--quick`` (the study's smoke-test budget) marks every file.
"""
from __future__ import annotations

import argparse
import os
import sys
import time

import numpy as np
from tqdm import tqdm

from envs.objective import Objective
from mbs.physics import mounts
from mbs.util.fileio import atomic_path, atomic_write, read_or_none, writable_folder
from studies.report import machine, markdown_table
from studies.tradeoffs import cli, common, nominal
from studies.tradeoffs.common import (CONSTRAINTS, DAMPER_COST, MOTOR_OBJECTIVE, PENALTY, Evaluator,
                                      describe, spaces)
from studies.tradeoffs.schema import PublishedCheck, Results, RubberResults, RubberSpeed

MODELS = ("viscous", "hysteretic")
RUBBER_SPACES = ("elastomer", "hydraulic")
PUBLISHED = os.path.join(os.path.dirname(__file__), "..", "..", "docs", "tradeoffs", "results.json")
QUICK_NOTE = ("QUICK RUN (--quick): the study's smoke-test budget; not results. The full run: "
              "python -m studies.tradeoffs.rubber --out docs/tradeoffs/rubber")


def speed_results(v: float, budget: int, seed: int, progress=None) -> RubberSpeed:
    """At speed v (km/h): the baselines under each model and, per design space, the constrained
    optimum searched under each model, each evaluated under both. ``progress`` (a tqdm) is
    advanced once per search."""
    constrained = Objective.parse(MOTOR_OBJECTIVE, CONSTRAINTS, PENALTY)
    sp = spaces()
    evs = {m: Evaluator(v, mount_model=m) for m in MODELS}
    base = {m: nominal.baselines(ev, constrained) for m, ev in evs.items()}
    optima = {}
    for name in RUBBER_SPACES:
        space, optima[name] = sp[name], {}
        for searched in MODELS:
            best = nominal.constrained_optimum(evs[searched], space, constrained, budget, seed)
            x = np.array([[best.design[k] for k in space.vars]])
            optima[name][searched] = {m: best if m == searched else describe(ev, space, x, constrained)
                                      for m, ev in evs.items()}
            if progress is not None:
                progress.update(1)
    return RubberSpeed(table1={m: ev.baseline for m, ev in evs.items()},
                       rubber={m: b.rubber for m, b in base.items()}, optima=optima,
                       evaluations={m: ev.count for m, ev in evs.items()})


def published_check(speeds: dict, path: str = PUBLISHED) -> PublishedCheck:
    """The viscous searches here against the trade-off study's results.json (read defensively):
    the same function, seed and budget give the same optima."""
    pub = read_or_none(path, Results.load, "trade-off results")
    rel_path = os.path.relpath(path)
    if pub is None:
        return PublishedCheck(path=rel_path, note="not available: no comparison")
    common_speeds = [v for v in speeds if v in pub.speeds]
    if not common_speeds:
        return PublishedCheck(path=rel_path, note="no speed in common: no comparison")
    d_rel, d_obj = 0.0, 0.0
    for v in common_speeds:
        for name in RUBBER_SPACES:
            mine, theirs = speeds[v].optima[name]["viscous"]["viscous"], pub.speeds[v].recommended[name]
            d_rel = max(d_rel, max(abs(mine.design[k] / theirs.design[k] - 1.0) for k in theirs.design))
            d_obj = max(d_obj, abs(mine.objective - theirs.objective))
    return PublishedCheck(path=rel_path, note=f"viscous optima at {', '.join(common_speeds)} km/h",
                          max_design_rel=d_rel, max_objective_abs=d_obj)


# --- the report -------------------------------------------------------------------------------
def _pair(a: float, b: float, fmt: str = ".3f") -> str:
    return f"{a:{fmt}} / {b:{fmt}}"


def _pct(x: float) -> str:
    return f"{100.0 * x:.1f} %"


def optima_table(res: RubberResults) -> str:
    """Per design space, speed and the model the search used: the optimum, its objective under
    both models (viscous / hysteretic) and its gains against Table 1 and the rubber baseline
    under each."""
    rows = []
    for name in res.spaces:
        space_vars = mounts.VARIABLES[name]
        for v, r in res.speeds.items():
            for searched in res.models:
                ev = r.optima[name][searched]
                d = ev[searched].design
                row = {"space": name, "speed": f"{v} km/h", "searched with": searched}
                for k in ("Km1", "Km2", "eta1", "eta2", "Ch1", "Ch2"):
                    row[k] = (f"{d[k]:.3g}" if k in space_vars else "")
                V, H = ev["viscous"], ev["hysteretic"]
                row["motor, viscous / hysteretic"] = _pair(V.objective, H.objective)
                row["penalty + cost"] = _pair(V.penalty + V.cost, H.penalty + H.cost)
                row["gain vs T1"] = f"{_pct(1 - V.objective)} / {_pct(1 - H.objective)}"
                row["gain vs rubber"] = (f"{_pct(1 - V.objective / r.rubber['viscous'].objective)} / "
                                         f"{_pct(1 - H.objective / r.rubber['hysteretic'].objective)}")
                row["on bound"] = ", ".join(ev[searched].on_bound) or "no"
                rows.append(row)
    keys = [k for k in rows[0] if any(r[k] for r in rows)]      # no Ch columns without a hydraulic space
    return markdown_table(rows, keys, 3)


def move_table(res: RubberResults) -> str:
    """How the searched value (objective + penalty + damper cost) moves from the stand-in to the
    rubber: the model (the stand-in's optimum re-evaluated as rubber) and the re-optimisation
    (the rubber's optimum)."""
    rows = []
    for name in res.spaces:
        for v, r in res.speeds.items():
            vv = r.optima[name]["viscous"]["viscous"].total
            vh = r.optima[name]["viscous"]["hysteretic"].total
            hh = r.optima[name]["hysteretic"]["hysteretic"].total
            rows.append({"space": name, "speed": f"{v} km/h", "stand-in optimum, stand-in": vv,
                         "stand-in optimum, rubber": vh, "rubber optimum, rubber": hh,
                         "move": hh - vv, "of which the model": vh - vv, "of which re-optimising": hh - vh})
    return markdown_table(rows, list(rows[0]), 3)


def baseline_table(res: RubberResults) -> str:
    rows = [{"speed": f"{v} km/h", "rubber T1 motor, viscous": r.rubber["viscous"].objective,
             "rubber T1 motor, hysteretic": r.rubber["hysteretic"].objective,
             "hysteretic / viscous": r.rubber["hysteretic"].objective / r.rubber["viscous"].objective,
             "Table 1's metrics, largest hysteretic / viscous - 1":
                 max(abs(r.table1["hysteretic"][k] / r.table1["viscous"][k] - 1.0) for k in r.table1["viscous"])}
            for v, r in res.speeds.items()]
    return markdown_table(rows, list(rows[0]), 4)


def report(res: RubberResults) -> str:
    head = f"> **{res.note}**\n\n" if res.quick else ""
    pub = res.published
    check = (f"{pub.note}: designs within {pub.max_design_rel:.1e} (relative), objectives within "
             f"{pub.max_objective_abs:.1e} of `{pub.path}`" if pub.max_design_rel is not None
             else f"`{pub.path}`: {pub.note}")
    short = "; ".join(res.reductions) if res.reductions else "none"
    return (head + "# The elastomer and hydraulic optima with hysteretic rubber\n\n"
            f"Constrained CMA-ES of {res.budget} evaluations per space, speed and model (seed "
            f"{res.seed}), spectral engine, the rubber {res.hysteretic} K(1 + i eta) against the viscous "
            f"stand-in Cm = eta K / omega_ref. Each cell a / b: under the viscous stand-in / "
            f"hysteretic. Reductions against the study: {short}. The stand-in searches against "
            f"the study's: {check}. Wall time {res.wall_s:.0f} s; {res.machine} at the start, "
            f"{res.machine_end.split(', ', 1)[-1]} at the end.\n\n"
            "## Optima\n\n" + optima_table(res) +
            "\n## How the searched value (objective + penalty + cost) moves\n\n" + move_table(res) +
            "\n## Baselines\n\n" + baseline_table(res))


def plot(path: str, res: RubberResults, tag: str = "") -> None:
    plt = common.pyplot()
    fig, axes = plt.subplots(1, len(res.spaces), figsize=(11, 4), constrained_layout=True, sharey=True)
    v = [float(s) for s in res.speeds]
    for ax, name in zip(np.atleast_1d(axes), res.spaces):
        for searched, color in zip(res.models, ("C0", "C1")):
            for model, ls in zip(res.models, ("-", "--")):
                y = [r.optima[name][searched][model].objective for r in res.speeds.values()]
                ax.plot(v, y, color=color, ls=ls, marker="o",
                        label=f"{searched} optimum, under {model}")
        for model, ls in zip(res.models, ("-", "--")):
            ax.plot(v, [r.rubber[model].objective for r in res.speeds.values()], color="0.5", ls=ls,
                    marker="s", label=f"rubber Table 1, under {model}")
        ax.set_title(name)
        ax.set_xlabel("speed [km/h]")
        ax.grid(alpha=0.3)
    np.atleast_1d(axes)[0].set_ylabel("motor objective / Table 1 [-]")
    np.atleast_1d(axes)[0].legend(fontsize=7)
    fig.suptitle(tag + "Constrained optima with the viscous stand-in and with hysteretic rubber "
                 "K(1 + i eta), spectral engine", fontsize=10)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def write_outputs(out: str, res: RubberResults) -> str:
    """results.json, optima.md and optima.png in ``out``, each written atomically; the markdown."""
    os.makedirs(out, exist_ok=True)
    tag = "QUICK RUN - " if res.quick else ""
    with atomic_path(os.path.join(out, "optima.png")) as tmp:
        plot(tmp, res, tag)
    res.save(os.path.join(out, "results.json"))
    md = report(res)
    with atomic_write(os.path.join(out, "optima.md"), "w") as f:
        f.write(md)
    return md


def parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="docs/tradeoffs/rubber")
    ap.add_argument("--speeds", type=float, nargs="+", default=None,
                    help=f"km/h (default the study's: {', '.join(f'{v:g}' for v in common.SPEEDS)}); "
                         "fewer is recorded in the files")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--quick", action="store_true", help="the study's smoke-test budget; its files say so")
    return ap


def main(argv=None) -> RubberResults:
    args = parser().parse_args(argv)
    t0 = time.perf_counter()
    start = machine()
    study = tuple(common.SPEEDS)
    speeds = tuple(args.speeds) if args.speeds else study
    bad = [v for v in speeds if not 0.0 < v <= 600.0]
    if bad:
        raise SystemExit(f"--speeds: each must lie in (0, 600] km/h, got {bad}")
    why = writable_folder(args.out)                # refused before the searches, not after
    if why:
        raise SystemExit(f"--out {args.out}: cannot write there ({why})")
    budget = cli.config(args.quick).cma
    reductions = []
    if set(speeds) != set(study):
        reductions.append(f"speeds {', '.join(f'{v:g}' for v in speeds)} km/h of the study's "
                          f"{', '.join(f'{v:g}' for v in study)} (--speeds)")
    if args.quick:
        reductions.append(f"CMA-ES budget {budget} of the study's {cli.config(False).cma} (--quick)")
    results = {}
    with tqdm(total=len(speeds) * len(RUBBER_SPACES) * len(MODELS), desc="optima (space x speed x model)",
              file=sys.stderr) as bar:
        for v in speeds:
            results[str(int(v))] = speed_results(v, budget, args.seed, bar)
    res = RubberResults(
        quick=bool(args.quick), note=QUICK_NOTE if args.quick else "full run", models=MODELS,
        hysteretic="exact", spaces=RUBBER_SPACES, speeds=results, study_speeds=study, reductions=reductions,
        budget=budget, seed=args.seed, constraints=CONSTRAINTS, motor_objective=MOTOR_OBJECTIVE,
        penalty=PENALTY, damper_cost_per_kNs_per_m=DAMPER_COST, mount_reference=mounts.DEFAULT_REFERENCE,
        published=published_check(results), machine=start, machine_end=machine(),
        wall_s=time.perf_counter() - t0)
    md = write_outputs(args.out, res)
    print(md)
    print(f"wall {res.wall_s:.0f} s ({start} at the start, {res.machine_end} at the end)", file=sys.stderr)
    return res


if __name__ == "__main__":
    main()
