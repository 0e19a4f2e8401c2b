"""Multi-fidelity design search: screen with the spectral engine, verify in the time domain.

    python -m studies.multifidelity_search --out out/multifidelity [--budget 3000] [--verify 8]
        [--verify-engine exudyn] [--seeds 3] [--speeds 200 250 300 350]

1. CMA-ES over the log-scaled motor suspension (Km1, Km2, Cm1, Cm2 in the env's default box) on
   the spectral engine's noise-free objective (w . sigma, Table 1 = 3), with ``--budget``
   evaluations through the batch API (one CMA population a call).
2. The Pareto front of (sigma1, sigma2, sigma3) over every design evaluated (plot).
3. ``--verify`` designs spread over the objective (the best, then evenly spaced objective levels
   up to the median of all evaluated designs) and Table 1 re-evaluated in the time domain
   (``--verify-engine``, ``--seeds`` realisations each, the env's 5 s runs), and the Spearman
   rank correlation between the two fidelities.
4. CMA-ES per speed (the speed-scheduled suspension): the optimum against speed (plot).
Writes results.json, summary.md, pareto.png and optimum_vs_speed.png to --out.
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
from tqdm import tqdm

from envs.evaluation import conditions_of
from envs.motor_suspension import DEFAULT_BOUNDS, SIGMA_METRICS, evaluate
from mbs import Scenario
from mbs.engines import spectral

SYMBOLS = ("Km1", "Km2", "Cm1", "Cm2")
TABLE1 = np.array([1e6, 1e6, 100.0, 100.0])
LO = np.log10([DEFAULT_BOUNDS[s][0] for s in SYMBOLS])
HI = np.log10([DEFAULT_BOUNDS[s][1] for s in SYMBOLS])


def to_design(x: np.ndarray) -> np.ndarray:
    """CMA's coordinates in [0, 1]^4 (clipped) -> physical values, log-uniform in the box."""
    return 10 ** (LO + np.clip(x, 0.0, 1.0) * (HI - LO))


def sigmas(sc: Scenario, values: np.ndarray) -> np.ndarray:
    """(n, 3) normalised RMS of motor 1 (the env's sigma) on the spectral engine."""
    m = spectral.evaluate_batch(sc, np.vstack([TABLE1, values]), SYMBOLS, keys=SIGMA_METRICS)
    s = np.column_stack([m[k] for k in SIGMA_METRICS])
    return s[1:] / s[0]


def cma_search(sc: Scenario, budget: int, seed: int, bar=None, x0=None):
    import cma
    start = np.full(4, 0.5) if x0 is None else np.clip(x0, 0.02, 0.98)
    es = cma.CMAEvolutionStrategy(start, 0.25, {"seed": seed + 1, "verbose": -9,
                                                "bounds": [0.0, 1.0]})
    X, S = [], []
    while len(X) < budget:
        xs = es.ask()
        vals = to_design(np.array(xs))
        sig = sigmas(sc, vals)
        es.tell(xs, sig.sum(axis=1).tolist())
        X.extend(vals)
        S.extend(sig)
        if bar is not None:
            bar.update(len(xs))
    return np.array(X[:budget]), np.array(S[:budget])


def pareto_mask(S: np.ndarray) -> np.ndarray:
    """Non-dominated rows of S (all objectives minimised)."""
    keep = np.ones(len(S), dtype=bool)
    for i in range(len(S)):
        if keep[i]:
            dominated = np.all(S[i] <= S, axis=1) & np.any(S[i] < S, axis=1)
            keep &= ~dominated
    return keep


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0],
                                 formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    ap.add_argument("--out", default="out/multifidelity", help="output folder")
    ap.add_argument("--budget", type=int, default=3000, help="spectral evaluations of the main search")
    ap.add_argument("--verify", type=int, default=8, help="best designs verified in the time domain")
    ap.add_argument("--verify-engine", default="exudyn", choices=["exudyn", "newmark"],
                    help="time-domain engine that re-evaluates the best designs of the spectral search")
    ap.add_argument("--seeds", type=int, default=3, help="realisations per verified design")
    ap.add_argument("--speeds", type=float, nargs="+", default=[200.0, 250.0, 300.0, 350.0],
                    metavar="KMH", help="speeds (km/h) of the per-speed spectral searches")
    ap.add_argument("--speed-budget", type=int, default=3000, help="spectral evaluations per speed")
    ap.add_argument("--speed", type=float, default=250.0, help="speed of the main search (km/h)")
    ap.add_argument("--seed", type=int, default=0, help="seed of the searches and realisations")
    ap.add_argument("--preset", default=None, help="base vehicle (a preset of `mbs params`); the "
                    "reference motor suspension stays Table 1's")
    ap.add_argument("--params", action="append", default=[], metavar="FILE",
                    help="parameter file(s) for the base vehicle (as `mbs simulate --params`)")
    args = ap.parse_args(argv)
    from mbs import ParameterError, Parameters
    from mbs.physics.paramfiles import load
    try:
        base = load(args.preset, args.params).params
    except ParameterError as exc:
        ap.error(str(exc))
    table1 = Parameters().as_dict()
    base_overrides = tuple(sorted((k, v) for k, v in base.as_dict().items() if v != table1[k]))
    for name in ("budget", "verify", "seeds", "speed_budget"):
        if getattr(args, name) < 1:
            ap.error(f"--{name.replace('_', '-')} must be at least 1")
    if not all(0 < v <= 600 for v in args.speeds + [args.speed]):
        ap.error("speeds must be in (0, 600] km/h")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)

    sc = Scenario(speed_kmh=args.speed, params=base)
    with tqdm(total=args.budget, desc=f"CMA-ES, spectral, {args.speed:.0f} km/h") as bar:
        X, S = cma_search(sc, args.budget, args.seed, bar)
    J = S.sum(axis=1)
    front = pareto_mask(S)

    # designs spread over the objective (levels from the best to the median of all evaluated,
    # so the rank correlation is not decided by noise between near-equal optima) and Table 1,
    # verified in the time domain
    order = np.argsort(J)
    levels = np.linspace(J[order[0]], min(3.0, np.median(J)), args.verify)
    chosen = []
    for level in levels:            # the design nearest each objective level, each used once
        for i in np.argsort(np.abs(J - level)):
            if int(i) not in chosen:
                chosen.append(int(i))
                break
    designs = [dict(zip(SYMBOLS, X[i])) for i in chosen] + [dict(zip(SYMBOLS, TABLE1))]
    spec_obj = [float(J[i]) for i in chosen] + [3.0]
    cond = conditions_of(engine=args.verify_engine, speed_kmh=args.speed, params=base_overrides)
    td_obj = []
    with tqdm(total=len(designs) * args.seeds, desc=f"verify, {args.verify_engine}") as bar:
        for d in designs:
            vals = []
            for seed in range(args.seeds):
                vals.append(evaluate(d, seed=seed, conditions=cond).objective)
                bar.update(1)
            td_obj.append(float(np.mean(vals)))
    from scipy.stats import spearmanr
    rho = float(spearmanr(spec_obj, td_obj).statistic)

    per_speed = []
    x_best = (np.log10(X[order[0]]) - LO) / (HI - LO)
    for v in tqdm(args.speeds, desc="CMA-ES per speed"):
        # two starts, the box centre and the main search's optimum (the landscape has several
        # basins; a single run lands in either), half the budget each
        runs = [cma_search(Scenario(speed_kmh=v, params=base), max(1, args.speed_budget // 2), args.seed, x0=x0)
                for x0 in (None, x_best)]
        Xv, Sv = (np.vstack(p) for p in zip(*runs))
        k = int(np.argmin(Sv.sum(axis=1)))
        per_speed.append({"speed_kmh": v, "design": dict(zip(SYMBOLS, Xv[k].tolist())),
                          "objective": float(Sv[k].sum()), "sigmas": Sv[k].tolist()})

    results = {"speed_kmh": args.speed, "budget": args.budget,
               "best": {"design": dict(zip(SYMBOLS, X[order[0]].tolist())), "objective": float(J[order[0]]),
                        "sigmas": S[order[0]].tolist()},
               "pareto_size": int(front.sum()),
               "verified": [{"design": d, "spectral": s, args.verify_engine: t}
                            for d, s, t in zip(designs, spec_obj, td_obj)],
               "spearman": rho, "verify_engine": args.verify_engine, "seeds": args.seeds,
               "per_speed": per_speed}
    (out / "results.json").write_text(json.dumps(results, indent=1))
    lines = [f"# Multi-fidelity search at {args.speed:.0f} km/h",
             f"{args.budget} spectral evaluations (CMA-ES); best objective {J[order[0]]:.3f} "
             f"(Table 1 = 3): " + ", ".join(f"{s} = {v:.3g}" for s, v in zip(SYMBOLS, X[order[0]])),
             f"Pareto front of (sigma1, sigma2, sigma3): {int(front.sum())} designs.",
             "", f"| design | spectral objective | {args.verify_engine} objective (mean of {args.seeds} seeds) |",
             "|---|---|---|"]
    for d, s, t in zip(designs, spec_obj, td_obj):
        lines.append("| " + ", ".join(f"{k}={v:.3g}" for k, v in d.items()) + f" | {s:.3f} | {t:.3f} |")
    lines += ["", f"Spearman rank correlation of the two fidelities: {rho:.3f}", "",
              "| speed | best objective | Km1 | Km2 | Cm1 | Cm2 |", "|---|---|---|---|---|---|"]
    for r in per_speed:
        d = r["design"]
        lines.append(f"| {r['speed_kmh']:.0f} | {r['objective']:.3f} | {d['Km1']:.3g} | {d['Km2']:.3g} | "
                     f"{d['Cm1']:.3g} | {d['Cm2']:.3g} |")
    (out / "summary.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))

    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(1, 3, figsize=(14, 4.3), constrained_layout=True)
    labels = ("sigma1 (vertical acc)", "sigma2 (pitch acc)", "sigma3 (clearance)")
    for ax, (a, b) in zip(axes, ((0, 1), (0, 2), (1, 2))):
        ax.scatter(S[:, a], S[:, b], s=3, c="0.75", label="evaluated")
        ax.scatter(S[front, a], S[front, b], s=8, c="C3", label="Pareto front")
        ax.scatter([1], [1], marker="*", s=120, c="k", label="Table 1")
        ax.set_xlabel(labels[a]); ax.set_ylabel(labels[b]); ax.set_xscale("log"); ax.set_yscale("log")
        ax.grid(alpha=0.3, which="both")
    axes[0].legend(fontsize=8)
    fig.suptitle(f"Spectral engine, {args.speed:.0f} km/h: {args.budget} CMA-ES evaluations")
    fig.savefig(out / "pareto.png", dpi=110)
    plt.close(fig)
    fig, ax = plt.subplots(figsize=(7, 4), constrained_layout=True)
    for s in SYMBOLS:
        ax.semilogy([r["speed_kmh"] for r in per_speed], [r["design"][s] for r in per_speed], "o-", label=s)
    ax.set_xlabel("speed [km/h]"); ax.set_ylabel("optimal value [N/m or N s/m]")
    ax.grid(alpha=0.3, which="both"); ax.legend()
    ax.set_title("Speed-scheduled optimum (spectral engine, CMA-ES per speed)")
    fig.savefig(out / "optimum_vs_speed.png", dpi=110)
    print(f"wrote {out}/results.json, summary.md, pareto.png, optimum_vs_speed.png")


if __name__ == "__main__":
    main()
