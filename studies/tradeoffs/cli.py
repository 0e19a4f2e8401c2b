"""The study's command line: runs the five studies in order and writes results.json,
recommended.md and the plots (a checkpoint after the spectral studies, the whole at the end).

    python -m studies.tradeoffs --out docs/tradeoffs [--quick] [--workers 2] [--seed 0] [--no-time-domain]
"""
from __future__ import annotations

import argparse
import os
import sys
import time

from tqdm import tqdm

from envs.objective import Objective
from mbs import Parameters
from mbs.physics import mounts
from mbs.util.fileio import atomic_write, writable_folder
from studies.report import machine
from studies.tradeoffs import common, hysteretic, nominal, robust, time_domain, viscous
from studies.tradeoffs.common import (CONSTRAINTS, DAMPER_COST, MOTOR_OBJECTIVE, PENALTY, QUICK_NOTE,
                                      Evaluator, spaces)
from studies.tradeoffs.markdown import report
from studies.tradeoffs.schema import Config, RobustResults, Results, SpeedResults, WallTimes


def config(quick: bool) -> Config:
    """The run's sizes: the full run, or ``quick`` smoke-test ones."""
    q = quick
    return Config(quick=q, pop=24 if q else 48, gens=8 if q else 30, cma=240 if q else 1200,
                  grid=10 if q else 30, sens=12 if q else 40, robust_per_combo=1 if q else 3,
                  robust_budget=48 if q else 256, robust_starts=1 if q else 2,
                  robust_starts_hydraulic=1 if q else 3, check_per_combo=1 if q else 4,
                  seeds=(3,) if q else (3, 4, 5), td_speeds=(250.0,) if q else (250.0, 350.0),
                  td_duration=3.0 if q else 8.0, td_discard=1.0 if q else 3.0,
                  engines=("newmark",) if q else ("newmark", "exudyn"), damper_cost=DAMPER_COST,
                  hyst_n=60 if q else 240)


def parser() -> argparse.ArgumentParser:
    import studies.tradeoffs
    ap = argparse.ArgumentParser(description=studies.tradeoffs.__doc__.splitlines()[0])
    ap.add_argument("--out", default="docs/tradeoffs")
    ap.add_argument("--quick", action="store_true", help="smoke run (a few minutes); its files say so")
    ap.add_argument("--workers", type=int, default=2, help="processes for the time-domain runs")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--no-time-domain", action="store_true", help="skip the time-domain verification")
    return ap


class Plots:
    """What the plots draw beyond results.json: per speed the Pareto fronts, the marked designs,
    the landscapes; the hysteretic PSDs."""

    def __init__(self):
        self.fronts, self.marks, self.landscapes, self.gaps = {}, {}, {}, []


def nominal_speed(v: float, cfg: Config, seed: int, sp: dict, constrained: Objective, motor_only: Objective,
                  den_hartog: dict, plots: Plots, p: Parameters) -> tuple[SpeedResults, dict | None]:
    """Studies 1 and 2 at speed v (km/h): (its results, the sensitivities if v is 250 km/h)."""
    ev = Evaluator(v)
    base = nominal.baselines(ev, constrained)
    rec, mot = nominal.optima(ev, sp, constrained, motor_only, cfg.cma, seed)
    front = viscous.pareto_front(ev, cfg.pop, cfg.gens, seed)
    dh = viscous.den_hartog_checks(ev, den_hartog, constrained)
    F_of = lambda r: viscous.objectives_of(ev, r)  # noqa: E731
    plots.fronts[v] = front
    plots.marks[v] = {"recommended": F_of(rec["viscous"]), "elastomer": F_of(rec["elastomer"]),
                      "hydraulic": F_of(rec["hydraulic"]), "rubber": F_of(base.rubber),
                      "motor_only": F_of(mot), "den_hartog": dh["pitch"].F}
    plots.landscapes[v] = viscous.landscape(ev, rec["viscous"], constrained, cfg.grid, p)
    sens = viscous.sensitivity(ev, cfg.sens) if v == 250.0 else None
    return SpeedResults(table1=ev.baseline, baselines=base, recommended=rec, motor_only=mot, den_hartog=dh,
                        motor_only_objectives=F_of(mot).tolist(), pareto=front,
                        evaluations=ev.count), sens


def main(argv=None):
    args = parser().parse_args(argv)
    cfg = config(args.quick)
    tag = "QUICK RUN - " if args.quick else ""
    why = writable_folder(args.out)                # refused before the study, not after
    if why:
        raise SystemExit(f"--out {args.out}: cannot write there ({why})")
    t0 = time.perf_counter()
    p = Parameters()
    sp = spaces()
    constrained = Objective.parse(MOTOR_OBJECTIVE, CONSTRAINTS, PENALTY)
    motor_only = Objective.parse(MOTOR_OBJECTIVE, None, PENALTY)
    dh = viscous.den_hartog(p)
    plots = Plots()
    speeds, nominal_designs, sens = {}, {}, None
    for v in tqdm(common.SPEEDS, desc="speeds (spectral)", file=sys.stderr):
        speeds[str(int(v))], s = nominal_speed(v, cfg, args.seed, sp, constrained, motor_only, dh, plots, p)
        sens = s if s is not None else sens
        nominal_designs[v] = speeds[str(int(v))].recommended
    t_nominal = time.perf_counter() - t0

    # robust design
    sset = robust.ScenarioSet(robust.scenario_set(cfg.robust_per_combo, args.seed))
    check = robust.ScenarioSet(robust.scenario_set(cfg.check_per_combo, args.seed + 1000))
    per_space = {}
    for m, space in tqdm(sp.items(), desc="robust optima", file=sys.stderr):
        per_space[m] = robust.robust_space(sset, check, space, constrained,
                                           {v: rec[m] for v, rec in nominal_designs.items()},
                                           per_space, cfg, args.seed, p)
    plots.gaps = [hysteretic.hysteretic_gap(mounts.rubber_baseline(p), 250.0, "rubber T1, 250 km/h", cfg.hyst_n)]
    for v in common.SPEEDS:
        plots.gaps.append(hysteretic.hysteretic_gap(nominal_designs[v]["elastomer"].design, v,
                                                    f"elastomer rec. {v:g} km/h", cfg.hyst_n))
    t_spectral = time.perf_counter() - t0

    # the spectral results first (the time domain takes longer): a checkpoint a later run overwrites
    results = Results(
        quick=bool(args.quick), note=QUICK_NOTE if args.quick else "full run", config=cfg,
        constraints=CONSTRAINTS, motor_objective=MOTOR_OBJECTIVE, penalty=PENALTY,
        damper_cost_per_kNs_per_m=DAMPER_COST, mount_reference=mounts.DEFAULT_REFERENCE, speeds=speeds,
        machine=machine(), den_hartog=dh, sensitivity_250=sens,
        robust=RobustResults(scenarios=sset.scenarios, check_scenarios=check.scenarios, k=common.ROBUST_K,
                             spread=common.SPREAD, perturbed=common.PERTURBED,
                             spectra=common.ROBUST_SPECTRA, per_space=per_space),
        hysteretic=[g.gap for g in plots.gaps], wall_s=WallTimes(nominal=t_nominal, spectral=t_spectral),
        time_domain=[])
    write_outputs(args.out, results, plots, tag)
    # time domain: baselines, each space's recommended design at the speed, the robust designs
    if not args.no_time_domain:
        td_designs = {}
        for i, v in enumerate(cfg.td_speeds):
            rs = speeds[str(int(v))]
            td_designs[v] = {"table1": {}, "rubber": rs.baselines.rubber.physical,
                             **{f"{m} recommended": nominal_designs[v][m].physical for m in sp},
                             **({f"{m} robust": per_space[m].robust_physical for m in sp} if i == 0 else {})}
        results.time_domain = time_domain.time_domain(td_designs, cfg.td_speeds, cfg.engines, cfg.seeds,
                                                      cfg.td_duration, cfg.td_discard, args.workers)
    results.wall_s = WallTimes(nominal=t_nominal, spectral=t_spectral, total=time.perf_counter() - t0)
    md = write_outputs(args.out, results, plots, tag)
    print(md)
    print(f"wall {results.wall_s.total:.0f} s (nominal {t_nominal:.0f} s, spectral in all "
          f"{t_spectral:.0f} s; {machine()})", file=sys.stderr)


def write_outputs(out: str, results: Results, plots: Plots, tag: str) -> str:
    """The plots, results.json and recommended.md (each written atomically); returns the markdown.
    The plot functions are looked up on their modules at call time (a test replaces them)."""
    viscous.plot_pareto(os.path.join(out, "pareto.png"), plots.fronts, plots.marks, tag)
    viscous.plot_landscape(os.path.join(out, "landscape.png"), plots.landscapes, tag)
    viscous.plot_sensitivity(os.path.join(out, "sensitivity.png"), results.sensitivity_250, tag)
    robust.plot_robust(os.path.join(out, "robust.png"), results.robust.per_space, tag)
    hysteretic.plot_hysteretic(os.path.join(out, "hysteretic.png"),
                               [plots.gaps[0]] + [g for g in plots.gaps[1:] if g.gap.speed == 250.0][:1], tag)
    results.save(os.path.join(out, "results.json"))
    md = report(results)
    with atomic_write(os.path.join(out, "recommended.md"), "w") as f:
        f.write(md)
    return md
