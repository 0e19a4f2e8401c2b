"""Speed-scheduled suspension by reinforcement learning, against CMA-ES run per speed.

    python -m studies.speed_scheduled_rl --out out/speed_rl [--steps 100000] [--algo ppo]
        [--speeds 200 350] [--speed-step 25] [--cma-budget 1500]
    python -m studies.speed_scheduled_rl --out out/speed_rl --quick     # a check run

A stable-baselines3 agent (the ``rl`` extra) is trained on the contextual MotorSuspension-v0
(spectral engine, noise-free; ``speed_range`` draws each episode's speed, which the agent sees in
its observation) for ``--steps`` one-step episodes: it learns a design as a function of speed.
Its deterministic design at each speed of the grid is then scored and compared with CMA-ES run
per speed on the same objective (two starts). Writes results.json, summary.md and
schedule.png to --out, with the wall times of the training and of the searches. Progress on
stderr. ``--quick`` is a check run of the whole pipeline (QUICK: 2 048 steps, a 50 km/h grid,
100 evaluations per speed); its numbers show that it runs, not what the agent learns.
"""
from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np
from tqdm import tqdm

from envs.motor_suspension import MotorSuspensionEnv
from studies.multifidelity_search import SYMBOLS, cma_search
from studies import rl
from studies.report import machine, parse_with_quick
from mbs import Scenario


QUICK = {"steps": 2048, "speed_step": 50, "cma_budget": 100}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0],
                                 formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    ap.add_argument("--out", default="out/speed_rl", help="output folder")
    ap.add_argument("--steps", type=int, default=100000, help="training steps (one step an episode)")
    ap.add_argument("--algo", choices=["ppo", "sac"], default="ppo", help="stable-baselines3 algorithm")
    ap.add_argument("--speeds", type=float, nargs=2, default=[200.0, 350.0], metavar=("LO", "HI"),
                    help="speed range (km/h) of the contextual environment (speed_range)")
    ap.add_argument("--speed-step", type=float, default=25.0,
                    help="grid step (km/h) of the speeds drawn in the range and searched by CMA-ES")
    ap.add_argument("--cma-budget", type=int, default=1500, help="spectral evaluations per speed")
    ap.add_argument("--seed", type=int, default=0, help="seed of the training and the searches")
    args = parse_with_quick(ap, argv, QUICK)
    if args.steps < 64 or args.cma_budget < 1:
        ap.error("--steps must be at least 64 and --cma-budget at least 1")
    sb3 = rl.sb3()
    from stable_baselines3.common.callbacks import BaseCallback
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    env = MotorSuspensionEnv(engine="spectral", speed_range=tuple(args.speeds),
                             speed_step=args.speed_step)
    env.reset(seed=args.seed)

    class Bar(BaseCallback):
        def __init__(self, bar):
            super().__init__()
            self.bar = bar

        def _on_step(self) -> bool:
            self.bar.update(1)
            return True

    cls = {"ppo": sb3.PPO, "sac": sb3.SAC}[args.algo]
    kw = {"n_steps": 256, "batch_size": 64, "gamma": 0.0} if args.algo == "ppo" else {"gamma": 0.0}
    model = cls("MlpPolicy", env, seed=args.seed, verbose=0, **kw)
    t0 = time.perf_counter()
    with tqdm(total=args.steps, desc=f"{args.algo} training (spectral, contextual)") as bar:
        model.learn(total_timesteps=args.steps, callback=Bar(bar))
    train_s = time.perf_counter() - t0

    rows = []
    t0 = time.perf_counter()
    for v in tqdm(env.speeds, desc="per speed: agent and CMA-ES"):
        # the training env's spectrum at every speed (the contextual mode keeps one)
        probe = MotorSuspensionEnv(engine="spectral", speed_kmh=float(v),
                                   irregularity=env.conditions.irregularity)
        obs, _ = probe.reset(seed=0)
        action, _ = model.predict(obs, deterministic=True)
        _, r_agent, _, _, info = probe.step(action)
        sc = Scenario(speed_kmh=float(v), irregularity=env.conditions.irregularity)
        runs = [cma_search(sc, max(1, args.cma_budget // 2), args.seed, x0=x0)
                for x0 in (None, np.full(4, 0.95))]
        X, S = (np.vstack(p) for p in zip(*runs))
        k = int(np.argmin(S.sum(axis=1)))
        rows.append({"speed_kmh": float(v), "agent_objective": float(-r_agent),
                     "agent_design": info["design"], "cma_objective": float(S[k].sum()),
                     "cma_design": dict(zip(SYMBOLS, X[k].tolist()))})
    search_s = time.perf_counter() - t0
    results = {"algo": args.algo, "steps": args.steps, "speeds": list(args.speeds),
               "speed_step": args.speed_step, "cma_budget": args.cma_budget, "seed": args.seed,
               "quick": args.quick, "irregularity": env.conditions.irregularity,
               "train_wall_s": train_s, "search_wall_s": search_s, "machine": machine(),
               "rows": rows}
    (out / "results.json").write_text(json.dumps(results, indent=1))
    lines = [f"# Speed-scheduled design: {args.algo.upper()} ({args.steps} steps) against CMA-ES per speed",
             "", f"Contextual MotorSuspension-v0 on the spectral engine, {args.speeds[0]:g}-{args.speeds[1]:g} km/h "
             f"every {args.speed_step:g} km/h, one spectrum for all speeds ({env.conditions.irregularity}); "
             f"{args.algo.upper()} seed {args.seed}; CMA-ES {args.cma_budget} evaluations per speed (two starts). "
             f"Wall time: training {train_s / 60:.1f} min, CMA-ES and scoring {search_s / 60:.1f} min, "
             f"on {machine()}." + (" A --quick check run: the agent is barely trained." if args.quick else ""),
             "", "| speed | agent objective | CMA-ES objective | agent Km1, Km2, Cm1, Cm2 | CMA-ES Km1, Km2, Cm1, Cm2 |",
             "|---|---|---|---|---|"]
    for r in rows:
        a = ", ".join(f"{r['agent_design'][s]:.3g}" for s in SYMBOLS)
        c = ", ".join(f"{r['cma_design'][s]:.3g}" for s in SYMBOLS)
        lines.append(f"| {r['speed_kmh']:.0f} | {r['agent_objective']:.3f} | {r['cma_objective']:.3f} | {a} | {c} |")
    (out / "summary.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))

    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(1, 2, figsize=(12, 4), constrained_layout=True)
    v = [r["speed_kmh"] for r in rows]
    axes[0].plot(v, [r["agent_objective"] for r in rows], "o-", label=f"{args.algo.upper()} policy")
    axes[0].plot(v, [r["cma_objective"] for r in rows], "s--", label="CMA-ES per speed")
    axes[0].axhline(3.0, color="0.5", lw=0.8, label="Table 1")
    axes[0].set_xlabel("speed [km/h]"); axes[0].set_ylabel("objective (lower is better)")
    axes[0].legend(); axes[0].grid(alpha=0.3)
    for i, s in enumerate(SYMBOLS):
        axes[1].semilogy(v, [r["agent_design"][s] for r in rows], "o-", color=f"C{i}", label=f"{s} policy")
        axes[1].semilogy(v, [r["cma_design"][s] for r in rows], "s--", color=f"C{i}", alpha=0.6,
                         label=f"{s} CMA-ES")
    axes[1].set_xlabel("speed [km/h]"); axes[1].set_ylabel("design value")
    axes[1].legend(fontsize=7, ncol=2); axes[1].grid(alpha=0.3, which="both")
    fig.savefig(out / "schedule.png", dpi=110)
    print(f"wrote {out}/results.json, summary.md, schedule.png")


if __name__ == "__main__":
    main()
