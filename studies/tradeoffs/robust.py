"""Study 3, robust design: a scenario set of the speeds x spectra x a Latin hypercube
(scipy.stats.qmc) of +-SPREAD on PERTURBED, each scenario normalised by Table 1 in it. The
robust optimum per design space minimises mean + ROBUST_K std of (objective + penalty + cost)
over the set by a multistart CMA-ES; the nominal optima and the baselines are scored over the
same set and over an independent check set; and the plot of those spreads."""
from __future__ import annotations

import sys
from dataclasses import dataclass

import numpy as np
from scipy.stats import qmc
from tqdm import tqdm

from envs.motor_suspension import on_bound
from envs.objective import Objective
from mbs import Parameters
from mbs.physics import mounts
from studies.tradeoffs import common
from studies.tradeoffs.common import (PERTURBED, ROBUST_K, SMALL_DAMPER, SYMBOLS, TABLE1, Evaluator, Space,
                                      cma_minimise, describe, pyplot)
from studies.tradeoffs.schema import (Design, DesignResult, MountRecord, NominalSpread, RobustScenario,
                                      RobustSearch, RobustSpace, SearchRun, SearchStart, Spread,
                                      StartSpread)


def scenario_set(per_combo: int, seed: int) -> list[RobustScenario]:
    """The speeds x spectra, each ``per_combo`` times, with a Latin hypercube (scipy.stats.qmc)
    of +-SPREAD on PERTURBED over all of them (Table 1 values as centres)."""
    combos = [(v, sp) for v in common.SPEEDS for sp in common.ROBUST_SPECTRA]
    n = per_combo * len(combos)
    u = qmc.LatinHypercube(d=len(PERTURBED), seed=seed).random(n)
    factors = 1.0 + common.SPREAD * (2.0 * u - 1.0)
    p = Parameters()
    out = []
    for i in range(n):
        v, sp = combos[i % len(combos)]
        params = tuple(sorted((s, float(getattr(p, s) * f)) for s, f in zip(PERTURBED, factors[i])))
        out.append(RobustScenario(speed=v, spectrum=sp, params=params,
                                  factors=dict(zip(PERTURBED, factors[i].tolist()))))
    return out


class ScenarioSet:
    """Evaluators of a scenario set; ``totals`` of designs over all of them."""

    def __init__(self, scenarios: list[RobustScenario]):
        self.scenarios = scenarios
        self.evs = [Evaluator(s.speed, s.spectrum, s.params)
                    for s in tqdm(scenarios, desc="scenario set", file=sys.stderr, leave=False)]

    def totals(self, space: Space, X: np.ndarray, obj: Objective, which=None):
        """(totals (n_s, n), objective (n_s, n), feasible (n_s, n)) over the scenarios ``which``
        (indices; default all)."""
        idx = range(len(self.evs)) if which is None else which
        out = [self.evs[i].score(space, X, obj) for i in idx]
        return (np.array([s["total"] for s in out]), np.array([s["objective"] for s in out]),
                np.array([s["feasible"] for s in out]))

    def indices(self, speed=None) -> list[int]:
        return [i for i, s in enumerate(self.scenarios) if speed is None or s.speed == speed]


def robust_stats(T: np.ndarray, O: np.ndarray, F: np.ndarray) -> list[dict]:
    """Per design (columns): mean, std, worst, mean + ROBUST_K std of the totals; mean of the
    objective alone; the fraction of scenarios in which the design is feasible."""
    mean, std = T.mean(axis=0), T.std(axis=0, ddof=1) if len(T) > 1 else np.zeros(T.shape[1])
    return [{"mean": float(mean[j]), "std": float(std[j]), "worst": float(T[:, j].max()),
             "best": float(T[:, j].min()), "robust": float(mean[j] + ROBUST_K * std[j]),
             "objective_mean": float(O[:, j].mean()), "feasible_fraction": float(F[:, j].mean())}
            for j in range(T.shape[1])]


def robust_objective(sset: ScenarioSet, space: Space, obj: Objective):
    def fun(U):
        T, O, F = sset.totals(space, space.to_values(U), obj)
        return np.array([r["robust"] for r in robust_stats(T, O, F)])
    return fun


def spread_of(sset: ScenarioSet, space: Space, design: Design, obj: Objective, which=None) -> Spread:
    """One design's spread over the scenarios ``which`` of sset (default all)."""
    X = np.array([[design[v] for v in space.vars]])
    T, O, F = sset.totals(space, X, obj, which)
    return Spread(**robust_stats(T, O, F)[0], totals=T[:, 0].tolist())


def robust_starts(space: Space, nominal: list[tuple], robust: dict[str, RobustSpace],
                  p: Parameters) -> list[tuple]:
    """(label, design) starts of a space's robust search: its nominal optima (speed, design),
    the robust optima of the spaces searched before it (rubber first and, for the hydraulic
    mount, damper first) and, for the hydraulic mount, the elastomer robust optimum with a small
    damper."""
    starts = [(f"nominal optimum {v:g} km/h", d) for v, d in nominal]
    for m, r in robust.items():
        starts.append((f"{m} robust, rubber first", space.from_physical(r.robust_physical, p)))
        if space.mount == "hydraulic":
            starts.append((f"{m} robust, damper first",
                           space.from_physical(r.robust_physical, p, damper_first=True)))
    if space.mount == "hydraulic" and "elastomer" in robust:
        starts.append((f"elastomer robust + {SMALL_DAMPER:g} N s/m dampers",
                       {**robust["elastomer"].robust_design, "Ch1": SMALL_DAMPER, "Ch2": SMALL_DAMPER}))
    return starts


@dataclass
class RobustOptimum:
    """The result of robust_optimum: the best design found and the search that found it."""
    design: Design
    robust: float                   # its mean + ROBUST_K std over the set [-]
    on_bound: dict[str, str]
    search: RobustSearch


def robust_optimum(sset: ScenarioSet, space: Space, obj: Objective, starts: list[tuple], budget: int,
                   n_starts: int, seed: int) -> RobustOptimum:
    """Multistart CMA-ES of mean + 2 std: every start scored over the set, a search of
    ``budget`` evaluations from each of the ``n_starts`` best, the best point found kept."""
    fun = robust_objective(sset, space, obj)
    S = np.array([[d[k] for k in space.vars] for _, d in starts])
    f0 = fun(space.to_unit(S))
    order = np.argsort(f0)[:n_starts]
    runs, best = [], None
    for j, k in enumerate(order):
        u, val = cma_minimise(fun, space.to_unit(S[k:k + 1])[0], budget, seed + 97 * j, sigma=0.15)
        runs.append(SearchRun(start=starts[k][0], start_robust=float(f0[k]), robust=float(val),
                              design=space.design(space.to_values(u[None, :])[0])))
        if best is None or val < best[1]:
            best = (u, val, starts[k][0])
    X = space.to_values(best[0][None, :])
    return RobustOptimum(
        design=space.design(X[0]), robust=best[1], on_bound=on_bound(space.design(X[0]), space.bounds()),
        search=RobustSearch(starts=[SearchStart(label=lab, design=d, robust=float(v))
                                    for (lab, d), v in zip(starts, f0)],
                            runs=runs, from_start=best[2], budget_per_start=budget,
                            evaluations=budget * len(order) + len(starts)))


def robust_space(sset: ScenarioSet, check: ScenarioSet, space: Space, obj: Objective,
                 nominal: dict[float, DesignResult], robust: dict[str, RobustSpace], cfg, seed: int,
                 p: Parameters) -> RobustSpace:
    """One design space over the scenario set: its robust optimum (the search starts from the
    best, over the set, of this space's nominal optima ``nominal`` {speed: optimum} and of the
    robust optima found so far in the other spaces, as near as this space gets to them; more
    searches for the 6-variable hydraulic space, whose budget per start also grows with the
    dimension) and the spreads of it, the starts, the baselines and the nominal optima."""
    starts = robust_starts(space, [(v, nominal[v].design) for v in common.SPEEDS], robust, p)
    budget = int(cfg.robust_budget * len(space.vars) / 4)
    ro = robust_optimum(sset, space, obj, starts, budget,
                        cfg.robust_starts_hydraulic if space.mount == "hydraulic" else cfg.robust_starts, seed)
    phys, record = mounts.to_parameters(space.mount, ro.design, p)
    table1 = dict(zip(SYMBOLS, TABLE1[0]))
    viscous, elastomer = Space("viscous"), Space("elastomer")
    return RobustSpace(
        robust_design=ro.design, robust_physical={k: float(phys[k]) for k in SYMBOLS},
        robust_mount=MountRecord(**record), robust_on_bound=ro.on_bound, robust_search=ro.search,
        start_spreads={lab: StartSpread(design=d, all=spread_of(sset, space, d, obj),
                                        check=spread_of(check, space, d, obj))
                       for lab, d in starts if "robust" in lab},
        robust_spread=spread_of(sset, space, ro.design, obj),
        robust_check=spread_of(check, space, ro.design, obj),
        table1=spread_of(sset, viscous, table1, obj),
        table1_check=spread_of(check, viscous, table1, obj),
        rubber=spread_of(sset, elastomer, mounts.rubber_baseline(p), obj),
        rubber_check=spread_of(check, elastomer, mounts.rubber_baseline(p), obj),
        nominal={str(int(v)): NominalSpread(design=r.design, all=spread_of(sset, space, r.design, obj),
                                            check=spread_of(check, space, r.design, obj),
                                            own_speed=spread_of(sset, space, r.design, obj, sset.indices(v)))
                 for v, r in nominal.items()},
        robust_own_speed={str(int(v)): spread_of(sset, space, ro.design, obj, sset.indices(v))
                          for v in common.SPEEDS},
        robust_nominal={str(int(v)): describe(Evaluator(v), space,
                                              np.array([[ro.design[k] for k in space.vars]]), obj)
                        for v in common.SPEEDS})


def plot_robust(path, robust: dict[str, RobustSpace], tag: str = ""):
    """Per design space: the distribution of objective + penalty (+ cost) over the scenario set
    of Table 1, its rubber-damped version, each speed's nominal optimum and the robust optimum."""
    plt = pyplot()
    fig, axes = plt.subplots(1, len(robust), figsize=(5.2 * len(robust), 4.6), constrained_layout=True,
                             squeeze=False, sharey=True)
    for ax, (mount, r) in zip(axes[0], robust.items()):
        labels = ["Table 1", "rubber T1"] + [f"nominal {v}" for v in r.nominal] + ["robust"]
        data = [r.table1.totals, r.rubber.totals] + [d.all.totals for d in r.nominal.values()] \
            + [r.robust_spread.totals]
        ax.boxplot(data, whis=(0, 100))
        ax.set_xticks(range(1, len(labels) + 1), labels, rotation=35, ha="right", fontsize=8)
        ax.axhline(1.0, color="0.5", lw=0.7, ls="--", label="Table 1's objective (its penalty aside)")
        ax.set_yscale("log")
        ax.set_ylabel("motor objective + penalty (+ cost) / Table 1 [-]")
        ax.set_title(f"{mount}: {len(r.robust_spread.totals)} scenarios", fontsize=10)
        ax.grid(alpha=0.3, which="both", axis="y")
        ax.legend(fontsize=7, loc="upper right")
    fig.suptitle(tag + "Over the scenario set (speeds 200-350 km/h, 4 spectra, +-20 % on Mm, Jm, Kmb, "
                 "L1, L2, Kpz, Cpz; whiskers: min-max)", fontsize=10)
    fig.savefig(path, dpi=110)
    plt.close(fig)
