"""The classical controllers of the hanger dampers on MotorSuspensionControl-v0, on held-out seeds.

    python -m studies.control --out docs/control            # 20 seeds x 3 speeds
    python -m studies.control --out out/control --quick     # a check run (2 seeds x 3 speeds, 1 s)
    python -m studies.control --out docs/control --rl out/control_rl/ppo out/control_rl/sac

``--rl FOLDER ...`` adds trained agents (folders written by ``studies.control_rl``, which trains
them; nothing is trained here) to the controllers, scored on the same episodes, and plots their
learning curves (learning_curves.png) against the classical controllers' scores.

Each controller of ``CONTROLLERS`` (envs.controllers) runs the same episodes: speeds
``--speeds`` (km/h) x seeds ``--seed0`` .. ``--seed0 + --seeds - 1`` (held out: no controller
was tuned on them), the default semi-active env (MR damper range, 10 ms lag, 0.5 s settling,
``--episode`` s of control). The score of an episode is its mean cost per step, which is its
cost ratio to the passive Table 1 design on the same episode (the env's normalisation); the
table gives its mean over the episodes with the standard deviation, min and max, per speed and
over all. Writes results.json (atomically), summary.md, psd.png (motor 1's vertical and pitch
acceleration, one episode per controller) and history.png (a time history). Progress on stderr.
"""
from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import gymnasium as gym
import numpy as np
from tqdm import tqdm

import envs  # noqa: F401  (registers the envs)
from envs.controllers import ClippedLQR, Constant, Groundhook, Hybrid, Skyhook, run_episode
from mbs.util.fileio import atomic_write
from studies.report import machine, parse_with_quick

QUICK = {"seeds": 2, "episode": 1.0}


def controllers(env) -> list:
    u = env.unwrapped
    return [Constant(None, "MR off (c_min)"), Constant(u.c_max, "MR on (c_max)"),
            Skyhook("on-off"), Skyhook("continuous"), Groundhook(), Hybrid(0.5),
            ClippedLQR(rho=1.0)]   # rho chosen among 1e-4 .. 1e2 on seed 11, not a held-out seed


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0],
                                 formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    ap.add_argument("--out", default="out/control", help="output folder")
    ap.add_argument("--speeds", type=float, nargs="+", default=[200.0, 250.0, 300.0])
    ap.add_argument("--seeds", type=int, default=20, help="held-out seeds per speed")
    ap.add_argument("--seed0", type=int, default=10_000, help="first held-out seed")
    ap.add_argument("--episode", type=float, default=2.0, help="s of control per episode")
    ap.add_argument("--rl", nargs="+", default=[], metavar="FOLDER",
                    help="trained agents (studies.control_rl folders) to score beside them")
    args = parse_with_quick(ap, argv, QUICK)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    env = gym.make("MotorSuspensionControl-v0", episode_s=args.episode)
    ctls = controllers(env)
    if args.rl:
        from studies.control_rl import RLController
        ctls += [RLController(f) for f in args.rl]
    seeds = list(range(args.seed0, args.seed0 + args.seeds))
    rows = {c.name: [] for c in ctls}
    t0 = time.perf_counter()
    with tqdm(total=len(args.speeds) * len(seeds) * len(ctls), desc="control episodes") as bar:
        for v in args.speeds:
            for s in seeds:
                for c in ctls:
                    r = run_episode(env, c, seed=s, options={"speed_kmh": v})
                    rows[c.name].append({"speed_kmh": v, "seed": s, **r})
                    bar.update(1)
    wall = time.perf_counter() - t0
    steps = sum(r["steps"] for rs in rows.values() for r in rs)

    def stats(xs):
        xs = np.asarray(xs)
        return {"mean": float(xs.mean()), "std": float(xs.std(ddof=1)) if xs.size > 1 else 0.0,
                "min": float(xs.min()), "max": float(xs.max()), "n": int(xs.size)}

    table = {}
    for name, rs in rows.items():
        table[name] = {"all": stats([r["cost"] for r in rs]),
                       "motion_all": stats([r["cost_motion"] for r in rs]),
                       "contact_loss_steps": int(sum(r["contact_loss"] for r in rs))}
        for v in args.speeds:
            table[name][f"{v:g}"] = stats([r["cost"] for r in rs if r["speed_kmh"] == v])
    u = env.unwrapped
    results = {"speeds_kmh": args.speeds, "seeds": seeds, "episode_s": args.episode,
               "settle_s": u.settle_s, "control_dt": u.control_dt, "lag_s": u.lag_s,
               "c_min": u.c_min, "c_max": u.c_max, "weights": u.weights, "quick": args.quick,
               "wall_s": wall, "control_steps": steps, "machine": machine(), "table": table,
               "rl": {c.name: c.info for c in ctls if hasattr(c, "info")},
               "episodes": rows}
    with atomic_write(out / "results.json", "w") as f:
        json.dump(results, f, indent=1)
    head = "| controller | " + " | ".join(f"{v:g} km/h" for v in args.speeds) + " | all | motion only |"
    lines = ["# Semi-active hanger dampers: classical controllers on held-out seeds", "",
             f"MotorSuspensionControl-v0, semi-active, c in [{u.c_min:.4g}, {u.c_max:.4g}] N s/m, "
             f"lag {u.lag_s * 1e3:g} ms, control step {u.control_dt * 1e3:g} ms, {u.settle_s:g} s "
             f"settling + {args.episode:g} s of control; seeds {seeds[0]}-{seeds[-1]} at each speed. "
             "Score: mean cost ratio to the passive Table 1 design (1 = Table 1; lower is "
             "better) +- its standard deviation over the episodes, [min, max] over all. "
             f"{steps} control steps in {wall:.0f} s on {machine()}."
             + (" A --quick check run." if args.quick else ""), "",
             head, "|---|" + "---|" * (len(args.speeds) + 2),
             "| passive Table 1 (the reference) | " + " | ".join("1" for _ in args.speeds)
             + " | 1 | 1 |"]
    for name, t in table.items():
        cells = [f"{t[f'{v:g}']['mean']:.3f} ± {t[f'{v:g}']['std']:.3f}" for v in args.speeds]
        a, m = t["all"], t["motion_all"]
        lines.append(f"| {name} | " + " | ".join(cells)
                     + f" | {a['mean']:.3f} ± {a['std']:.3f} [{a['min']:.3f}, {a['max']:.3f}] "
                     f"| {m['mean']:.3f} |")
    (out / "summary.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    plots(env, ctls, out, speed=args.speeds[-1], seed=seeds[0])
    if args.rl:
        from studies.control_rl import plot_curves
        refs = {n: table[n]["all"]["mean"] for n in ("MR off (c_min)", "clipped LQR rho=1")
                if n in table}
        plot_curves(args.rl, out / "learning_curves.png", refs)
    print(f"wrote {out}/results.json, summary.md, psd.png, history.png"
          + (", learning_curves.png" if args.rl else ""))


def plots(env, ctls, out: Path, speed: float, seed: int) -> None:
    """psd.png: motor 1's vertical and pitch acceleration PSDs over the control part of one
    episode per controller (and the passive Table 1 run); history.png: its time history and
    the dampers' coefficient of motor 1's end-beam hanger."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import scipy.signal
    u = env.unwrapped
    passive = gym.make("MotorSuspensionControl-v0", episode_s=u.episode_s, c_min=u.params.Cm1)
    runs = [("passive Table 1", passive, Constant(u.params.Cm1, "passive"))]
    runs += [(c.name, env, c) for c in ctls if c.name in ("MR off (c_min)", "skyhook on-off",
                                                          "skyhook continuous", "groundhook on-off",
                                                          "clipped LQR rho=1")
                                          or c.name.startswith(("PPO", "SAC"))]
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.2), constrained_layout=True)
    fig2, ax2 = plt.subplots(2, 1, figsize=(11, 6), sharex=True, constrained_layout=True)
    for name, e, c in runs:
        run_episode(e, c, seed=seed, options={"speed_kmh": speed})
        res = e.unwrapped.episode_result()
        k0 = e.unwrapped.settle_steps
        fs = 1.0 / (res.t[1] - res.t[0])
        for ax, key, unit in ((axes[0], "motor1_z_acc", "(m/s²)²/Hz"),
                              (axes[1], "motor1_pitch_acc", "(rad/s²)²/Hz")):
            f, P = scipy.signal.welch(res.signal(key)[k0:], fs=fs, nperseg=int(0.5 * fs))
            ax.semilogy(f, P, label=name, lw=1)
            ax.set_xlim(0, 300); ax.set_xlabel("frequency [Hz]"); ax.set_ylabel(f"PSD [{unit}]")
            ax.set_title(key); ax.grid(alpha=0.3, which="both")
        sl = slice(k0, k0 + int(0.3 * fs))
        ax2[0].plot(res.t[sl], res.signal("motor1_z_acc")[sl], lw=0.8, label=name)
        ax2[1].plot(res.t[sl], e.unwrapped.stepper.damping_history()[sl, 0], lw=0.8, label=name)
    axes[0].legend(fontsize=8)
    fig.suptitle(f"motor 1 acceleration PSD, {speed:g} km/h, seed {seed}")
    fig.savefig(out / "psd.png", dpi=110)
    ax2[0].set_ylabel("motor 1 z acc [m/s²]"); ax2[0].legend(fontsize=8, ncol=3)
    ax2[1].set_ylabel("motor 1 Cm1 [N s/m]"); ax2[1].set_yscale("log"); ax2[1].set_xlabel("t [s]")
    for a in ax2:
        a.grid(alpha=0.3)
    fig2.savefig(out / "history.png", dpi=110)


if __name__ == "__main__":
    main()
