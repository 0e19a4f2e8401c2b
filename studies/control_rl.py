"""Train PPO or SAC (stable-baselines3) on the vectorised MotorSuspensionControl-v0, under a wall-clock budget.

    python -m studies.control_rl --algo ppo --minutes 12 --out out/control_rl/ppo
    python -m studies.control_rl --algo sac --minutes 12 --out out/control_rl/sac
    python -m studies.control --rl out/control_rl/ppo out/control_rl/sac   # score them

Training runs on ``MotorSuspensionControlVecEnv`` through ``envs.sb3_adapter`` (SAME_STEP
autoreset), the default env (MR damper range, 10 ms lag, 0.5 s settling, 2 s episodes); vehicle i
runs at ``--speeds[i % len(speeds)]`` (200, 250, 300 km/h: the study's speeds). Its first
episodes use seeds ``--seed`` + i, the later ones seeds drawn from each vehicle's RNG (2^31
values: the study's held-out seeds 10000-10019 are as good as never drawn). Observations are
normalised by running means (SB3's VecNormalize, frozen and saved with the agent); rewards are
the env's. Torch runs on one thread (on this machine 2 threads made the updates many times
slower). Training stops at ``--minutes`` of wall time or ``--steps`` environment steps,
whichever comes first (the record gives the CPU time the process got: on a loaded machine
much less than the wall time); the folder gets model.zip, obs_norm.npz, curve.json (the learning
curve: environment steps, wall seconds, mean cost per step of the episodes finished since the
last point) and curve.png. Progress on stderr.

``RLController(folder)`` is the trained agent as an ``envs.controllers`` controller (deterministic
actions), for the study's held-out protocol.
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

import numpy as np

from mbs.util.fileio import atomic_write

ALGOS = ("ppo", "sac")


def make_agent(algo: str, venv, seed: int):
    import stable_baselines3 as sb3
    if algo == "ppo":
        return sb3.PPO("MlpPolicy", venv, n_steps=256, batch_size=256, n_epochs=5,
                       learning_rate=3e-4, gamma=0.98, gae_lambda=0.95, ent_coef=0.0,
                       policy_kwargs={"net_arch": [64, 64], "log_std_init": -0.5},
                       seed=seed, device="cpu", verbose=0)
    return sb3.SAC("MlpPolicy", venv, buffer_size=300_000, learning_starts=5_000,
                   batch_size=256, train_freq=1, gradient_steps=1, learning_rate=3e-4,
                   gamma=0.98, policy_kwargs={"net_arch": [64, 64]}, seed=seed, device="cpu",
                   verbose=0)


def train(algo: str, out: Path, minutes: float, steps: int, num_envs: int, speeds, seed: int,
          episode_s: float = 2.0) -> dict:
    import torch
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.vec_env import VecMonitor, VecNormalize
    from tqdm import tqdm

    from envs.sb3_adapter import sb3_vec_env

    torch.set_num_threads(1)
    out.mkdir(parents=True, exist_ok=True)
    base = sb3_vec_env(num_envs=num_envs, episode_s=episode_s)
    for i, e in enumerate(base.venv.envs):
        e.conditions["speed_kmh"] = float(speeds[i % len(speeds)])
    base.seed(seed)
    venv = VecNormalize(VecMonitor(base), norm_obs=True, norm_reward=False)
    agent = make_agent(algo, venv, seed)
    curve = {"steps": [], "wall_s": [], "cost": [], "episodes": []}
    t_start, cpu0 = time.perf_counter(), time.process_time()
    budget = minutes * 60.0

    class Budget(BaseCallback):
        def __init__(self):
            super().__init__()
            self.bar = tqdm(total=steps, desc=f"{algo} env steps", unit="step", file=sys.stderr,
                            mininterval=10.0)
            self.costs = []

        def _on_step(self):
            for info in self.locals.get("infos", []):
                ep = info.get("episode")
                if ep is not None:
                    self.costs.append(-ep["r"] / ep["l"])
            self.bar.update(num_envs)
            if self.costs and self.num_timesteps - (curve["steps"][-1] if curve["steps"] else 0) >= 10 * 1000:
                curve["steps"].append(int(self.num_timesteps))
                curve["wall_s"].append(time.perf_counter() - t_start)
                curve["cost"].append(float(np.mean(self.costs)))
                curve["episodes"].append(len(self.costs))
                self.bar.set_postfix(cost=f"{curve['cost'][-1]:.3f}")
                self.costs = []
            return time.perf_counter() - t_start < budget

    agent.learn(total_timesteps=steps, callback=Budget())
    wall, cpu = time.perf_counter() - t_start, time.process_time() - cpu0
    tmp = out / "model.tmp.zip"
    agent.save(tmp)
    os.replace(tmp, out / "model.zip")
    rms = venv.obs_rms
    with atomic_write(out / "obs_norm.npz", "wb") as f:
        np.savez(f, mean=rms.mean, var=rms.var, clip=venv.clip_obs, epsilon=venv.epsilon)
    info = {"algo": algo, "minutes_budget": minutes, "steps_budget": steps, "wall_s": wall,
            "cpu_s": cpu, "env_steps": int(agent.num_timesteps), "num_envs": num_envs,
            "speeds_kmh": list(speeds), "seed": seed, "episode_s": episode_s,
            "torch_threads": 1, "hyperparameters": _hyper(agent), "curve": curve,
            "load_average": os.getloadavg()}
    with atomic_write(out / "curve.json", "w") as f:
        json.dump(info, f, indent=1)
    plot_curves([out], out / "curve.png")
    venv.close()
    return info


def _hyper(agent) -> dict:
    keys = ("learning_rate", "gamma", "gae_lambda", "n_steps", "batch_size", "n_epochs",
            "buffer_size", "learning_starts", "train_freq", "gradient_steps", "ent_coef")
    h = {k: getattr(agent, k) for k in keys if hasattr(agent, k)}
    return {k: (v if isinstance(v, (int, float, str)) else str(v)) for k, v in h.items()}


def read_curve(folder: Path) -> dict:
    """The agent folder's curve.json, read defensively."""
    path = Path(folder) / "curve.json"
    try:
        with open(path) as f:
            info = json.load(f)
        info["curve"]["steps"]
    except (OSError, ValueError, KeyError, TypeError) as e:
        raise ValueError(f"{path}: not a training record of studies.control_rl ({e})") from e
    return info


def plot_curves(folders, path: Path, references: dict | None = None) -> None:
    """Learning curves (mean cost per step of the training episodes vs environment steps) of
    the agents in ``folders``, with horizontal ``references`` {name: score}."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(8, 4.5), constrained_layout=True)
    for folder in folders:
        info = read_curve(folder)
        c = info["curve"]
        ax.plot(c["steps"], c["cost"], lw=1.2,
                label=f"{info['algo'].upper()} ({info['wall_s'] / 60:.0f} min, {info['num_envs']} envs)")
    for name, v in (references or {}).items():
        ax.axhline(v, ls="--", lw=0.8, color="grey")
        ax.text(ax.get_xlim()[0], v, f" {name}", va="bottom", fontsize=8, color="grey")
    ax.axhline(1.0, lw=0.8, color="k")
    ax.set_xlabel("environment steps (2 ms control steps)")
    ax.set_ylabel("training episodes' mean cost per step\n(1 = passive Table 1)")
    ax.set_yscale("log")
    ax.grid(alpha=0.3, which="both")
    ax.legend()
    fig.savefig(path, dpi=110)
    plt.close(fig)


class RLController:
    """A trained agent (a folder written by ``train``) as a controller: deterministic actions
    on the observations normalised with the frozen training statistics."""

    def __init__(self, folder):
        import stable_baselines3 as sb3
        self.folder = Path(folder)
        info = read_curve(self.folder)
        self.info = info
        cls = {"ppo": sb3.PPO, "sac": sb3.SAC}[info["algo"]]
        self.agent = cls.load(self.folder / "model.zip", device="cpu")
        with np.load(self.folder / "obs_norm.npz") as z:
            self.mean, self.var = z["mean"], z["var"]
            self.clip, self.eps = float(z["clip"]), float(z["epsilon"])
        self.name = f"{info['algo'].upper()} ({info['env_steps'] / 1e6:.2g} M steps, {info['wall_s'] / 60:.0f} min)"

    def reset(self, env) -> None:
        if env.actuator != "semi-active":
            raise ValueError("the agents were trained on the semi-active env")

    def __call__(self, obs):
        x = np.clip((np.asarray(obs, dtype=np.float64) - self.mean) / np.sqrt(self.var + self.eps),
                    -self.clip, self.clip).astype(np.float32)
        a, _ = self.agent.predict(x, deterministic=True)
        return np.asarray(a, dtype=np.float32)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0],
                                 formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    ap.add_argument("--algo", choices=ALGOS, required=True)
    ap.add_argument("--out", required=True, help="the agent's folder")
    ap.add_argument("--minutes", type=float, default=12.0, help="wall-clock budget")
    ap.add_argument("--steps", type=int, default=5_000_000, help="environment-step budget")
    ap.add_argument("--num-envs", type=int, default=None,
                    help="vehicles in the vector env (default: ppo 16, sac 8)")
    ap.add_argument("--speeds", type=float, nargs="+", default=[200.0, 250.0, 300.0])
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    if not args.minutes > 0 or args.steps < 1:
        ap.error("--minutes must be > 0 and --steps >= 1")
    n = args.num_envs or (16 if args.algo == "ppo" else 8)
    info = train(args.algo, Path(args.out), args.minutes, args.steps, n, args.speeds, args.seed)
    print(f"{args.algo}: {info['env_steps']} env steps in {info['wall_s'] / 60:.1f} min; "
          f"last training cost {info['curve']['cost'][-1] if info['curve']['cost'] else float('nan'):.3f}; "
          f"wrote {args.out}/model.zip, obs_norm.npz, curve.json, curve.png")


if __name__ == "__main__":
    main()
