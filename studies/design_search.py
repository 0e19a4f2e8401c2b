"""Design search: optimisation agents against MotorSuspension-v0.

    python -m studies.design_search --agents cma random --budget 60 --out out/design_search
    python -m studies.design_search --agents ppo --budget 400      # needs stable-baselines3
    python -m studies.design_search --agents cma random ppo --quick   # a check run (QUICK)

Every agent sees the same irregularity realisation (common random numbers) and spends
``--budget`` simulations. Each design is scored by the env's reward (minus the weighted sum of
normalised RMS, Table 1 = -(w1 + w2 + w3)). Besides the agents, a one-at-a-time sweep of each
action parameter (``--sweep-points`` per parameter, the others at Table 1) gives the best point
of the parameter sweep for comparison. Writes results.json, summary.md and convergence.png.
With ``--workers > 1`` batches of designs run in an AsyncVectorEnv (SAME_STEP autoreset), and the
stable-baselines3 agents (ppo, sac) train on a SubprocVecEnv of that many envs. Every agent
spends exactly ``--budget`` simulations: a batch that does not fill the vector env runs its
rest in the main process, and the SB3 agents stop at the budget, inside a rollout if need be.
``--quick`` is a check run (QUICK: spectral engine, 40 evaluations, 3 sweep points).
"""
from __future__ import annotations

import argparse
import json
import os
import sys

import gymnasium as gym
import numpy as np
from tqdm import tqdm

from envs.motor_suspension import MotorSuspensionEnv, on_bound
from studies import rl
from studies.report import parse_with_quick

TABLE1 = {"Km1": 1e6, "Km2": 1e6, "Cm1": 100.0, "Cm2": 100.0}


class Objective:
    """Evaluates batches of actions on one irregularity realisation; keeps the history."""

    def __init__(self, env_kwargs: dict, seed: int, workers: int = 1):
        self.env_kwargs, self.seed = env_kwargs, seed
        self.env = MotorSuspensionEnv(**env_kwargs)
        self.env.reset(options={"irregularity_seed": seed})
        self.venv = None
        if workers > 1:
            self.venv = gym.vector.AsyncVectorEnv(
                [lambda: MotorSuspensionEnv(**env_kwargs) for _ in range(workers)],
                autoreset_mode=gym.vector.AutoresetMode.SAME_STEP)
            self.venv.reset(options={"irregularity_seed": seed})
        self.history: list[dict] = []

    def __call__(self, actions) -> list[float]:
        """Objective values (lower is better) of a batch of actions."""
        actions = np.atleast_2d(np.asarray(actions, dtype=np.float32))
        out = []
        if self.venv is None:
            out = [self._single(a) for a in actions]
        else:
            n = self.venv.num_envs
            full = len(actions) - len(actions) % n
            for i in range(0, full, n):
                _, rewards, _, _, infos = self.venv.step(actions[i:i + n])
                finals = infos.get("final_info", infos)
                for j, a in enumerate(actions[i:i + n]):
                    out.append(self._record(a, float(rewards[j]), _unbatch(finals, j)))
            # the rest of a batch that does not fill the vector env runs here: a vector env
            # steps every sub-env, and padding them would simulate designs beyond the budget
            for a in actions[full:]:
                out.append(self._single(a))
        return out

    def _single(self, action) -> float:
        self.env.reset(options={"irregularity_seed": self.seed})   # one design an episode
        _, reward, _, _, info = self.env.step(action)
        return self._record(action, reward, info)

    def _record(self, action, reward, info) -> float:
        self.history.append({"action": [float(x) for x in action], "design": info.get("design"),
                             "objective": -float(reward), "sigmas": info.get("sigmas"),
                             "error": info.get("error")})
        return -float(reward)

    def close(self):
        if self.venv is not None:
            self.venv.close()


def _unbatch(infos: dict, j: int) -> dict:
    """Sub-env j's info from a vector env's batched (possibly nested) info dict."""
    out = {}
    for k, v in infos.items():
        if k.startswith("_"):
            continue
        out[k] = _unbatch(v, j) if isinstance(v, dict) else v[j]
    return out


def run_cma(obj: Objective, budget: int, seed: int, bar) -> None:
    import cma
    x0 = obj.env.action_of({k: TABLE1[k] for k in obj.env.actions})
    es = cma.CMAEvolutionStrategy(x0.astype(float), 0.4,
                                  {"bounds": [-1, 1], "seed": seed + 1, "verbose": -9,
                                   "popsize": max(4, min(8, budget // 4))})
    used = 0
    while used < budget:
        X = es.ask()[: budget - used]
        f = obj(X)
        used += len(f)
        bar.update(len(f))
        if len(f) == es.popsize:
            es.tell(X, f)


def run_random(obj: Objective, budget: int, seed: int, bar) -> None:
    rng = np.random.default_rng(seed)
    k = obj.env.action_space.shape[0]
    batch = max(1, obj.venv.num_envs if obj.venv else 1)
    used = 0
    while used < budget:
        n = min(batch, budget - used)
        obj(rng.uniform(-1, 1, size=(n, k)))
        used += n
        bar.update(n)


class FixedRealisation(gym.Wrapper):
    """One design an episode on the search's realisation. ``skip_next()`` makes the next step a
    placeholder that simulates nothing (reward 0, truncated, ``info["skipped"]``): a vector env
    steps every sub-env, and the last step of a budget that does not fill it must not simulate
    more designs than the budget. Training stops at that step (BudgetStop), so no placeholder
    reaches a gradient update."""

    def __init__(self, env, seed: int):
        super().__init__(env)
        self.seed, self._skip, self._obs = int(seed), False, None

    def reset(self, *, seed=None, options=None):
        self._obs, info = self.env.reset(seed=seed, options={"irregularity_seed": self.seed})
        return self._obs, info

    def skip_next(self) -> None:
        self._skip = True

    def step(self, action):
        if self._skip:
            self._skip = False
            return self._obs.copy(), 0.0, False, True, {"skipped": True}
        return self.env.step(action)


def budget_vec_env(env_kwargs: dict, seed: int, workers: int, budget: int, record, bar):
    """The stable-baselines3 VecEnv of the SB3 agents: SubprocVecEnv of ``workers`` envs
    (DummyVecEnv for one), each a FixedRealisation, that records every evaluation in the main
    process and never simulates more than ``budget`` designs."""
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv, VecEnvWrapper

    def make():
        return FixedRealisation(MotorSuspensionEnv(**env_kwargs), seed)

    class Budgeted(VecEnvWrapper):
        def __init__(self, venv):
            super().__init__(venv)
            self.used = 0

        def reset(self):
            return self.venv.reset()

        def step_async(self, actions):
            room = budget - self.used
            if room < self.num_envs:
                self.venv.env_method("skip_next", indices=list(range(max(room, 0), self.num_envs)))
            self._actions = np.asarray(actions)
            self.venv.step_async(actions)

        def step_wait(self):
            obs, rewards, dones, infos = self.venv.step_wait()
            for a, r, info in zip(self._actions, rewards, infos):
                if not info.get("skipped"):
                    record(a, float(r), info)
                    self.used += 1
                    bar.update(1)
            return obs, rewards, dones, infos

    cls = SubprocVecEnv if workers > 1 else DummyVecEnv
    return Budgeted(cls([make] * workers))


def run_sb3(obj: Objective, budget: int, seed: int, bar, algo: str, workers: int = 1) -> dict:
    """PPO or SAC for exactly ``budget`` evaluations, on ``workers`` parallel envs. Returns
    what it ran on (the vector env's class and size)."""
    sb3 = rl.sb3()
    from stable_baselines3.common.callbacks import BaseCallback
    venv = budget_vec_env(obj.env_kwargs, obj.seed, workers, budget, obj._record, bar)

    class BudgetStop(BaseCallback):
        # SB3 collects whole rollouts (PPO: n_steps per env); stopping here ends learn() before
        # the unfinished rollout is used, so the agent spends the budget and not a rollout more
        def _on_step(self) -> bool:
            return venv.used < budget

    cls = {"ppo": sb3.PPO, "sac": sb3.SAC}[algo]
    # PPO: rollouts of about a quarter of the budget, 8-64 steps per env, a multiple of the
    # minibatch of 8 (SB3 warns otherwise)
    kw = {"n_steps": 8 * max(1, min(8, budget // (32 * workers))), "batch_size": 8} if algo == "ppo" else \
        {"learning_starts": max(4, budget // 10), "batch_size": 16}
    try:
        model = cls("MlpPolicy", venv, seed=seed, verbose=0, **kw)
        model.learn(total_timesteps=budget, callback=BudgetStop())
        return {"vector_env": type(venv.venv).__name__, "envs": venv.num_envs}
    finally:
        venv.close()


def sweep_best(obj: Objective, points: int, bar=None) -> dict:
    """Best design of a one-at-a-time log sweep of each action parameter (others at Table 1)."""
    env = obj.env
    base = env.action_of({k: TABLE1[k] for k in env.actions})
    actions = []
    for i in range(len(env.actions)):
        for v in np.linspace(-1, 1, points):
            a = base.copy()
            a[i] = v
            actions.append(a)
    n0 = len(obj.history)
    step = obj.venv.num_envs if obj.venv is not None else 1
    for i in range(0, len(actions), step):        # in small batches, so progress shows
        obj(actions[i:i + step])
        if bar is not None:
            bar.update(len(actions[i:i + step]))
    hist = obj.history[n0:]
    del obj.history[n0:]
    best = min(hist, key=lambda h: h["objective"])
    return {"design": best["design"], "objective": best["objective"], "sigmas": best["sigmas"],
            "points": len(hist)}


def search(agents, budget: int, env_kwargs: dict, seed: int = 0, workers: int = 1,
           sweep_points: int = 7, progress: bool = True) -> dict:
    results = {"env": env_kwargs, "seed": seed, "budget": budget, "agents": {}}
    obj = Objective(env_kwargs, seed, workers)
    try:
        n_sweep = sweep_points * len(obj.env.actions)
        with tqdm(total=1 + n_sweep, desc="Table 1 + sweep", file=sys.stderr,
                  disable=not progress) as bar:
            table1 = obj([obj.env.action_of({k: TABLE1[k] for k in obj.env.actions})])[0]
            bar.update(1)
            obj.history.clear()
            results["table1"] = {"design": TABLE1, "objective": table1}
            if sweep_points:
                results["sweep_best"] = sweep_best(obj, sweep_points, bar)
        for agent in agents:
            obj.history = []
            ran_on = {"vector_env": "AsyncVectorEnv" if obj.venv else None,
                      "envs": obj.venv.num_envs if obj.venv else 1}
            with tqdm(total=budget, desc=agent, file=sys.stderr, disable=not progress) as bar:
                if agent == "cma":
                    run_cma(obj, budget, seed, bar)
                elif agent == "random":
                    run_random(obj, budget, seed, bar)
                elif agent in ("ppo", "sac"):
                    ran_on = run_sb3(obj, budget, seed, bar, agent, workers)
                else:
                    raise SystemExit(f"unknown agent {agent!r}: cma, random, ppo, sac")
            ok = [h for h in obj.history if h["error"] is None]
            best = min(ok, key=lambda h: h["objective"])
            results["agents"][agent] = {
                "best_design": best["design"], "best_objective": best["objective"],
                "best_sigmas": best["sigmas"], "evaluations": len(obj.history),
                "failed": len(obj.history) - len(ok), **ran_on,
                "curve": np.minimum.accumulate([h["objective"] if h["error"] is None else np.inf
                                                for h in obj.history]).tolist(),
                "history": obj.history}
    finally:
        obj.close()
    return results


def write_outputs(results: dict, out: str) -> None:
    os.makedirs(out, exist_ok=True)
    with open(os.path.join(out, "results.json"), "w") as f:
        json.dump(results, f, indent=1, default=float)
    cond = results.get("conditions", {})
    bounds = cond.get("bounds", {})
    lines = []
    if cond:
        lines += [f"Conditions: {cond['engine']} engine, {cond['speed_kmh']:g} km/h, "
                  f"{cond['duration']:g} s per evaluation ({cond['discard']:g} s discarded), "
                  f"irregularity {cond.get('irregularity') or 'the paper class for the speed'}, "
                  f"seed {cond['seed']}; actions {', '.join(cond['actions'])} within "
                  + ", ".join(f"{k} {lo:g}-{hi:g} {UNITS[k]}" for k, (lo, hi) in bounds.items())
                  + f". Wall time {cond['wall_s']:.0f} s on {cond['cores']} cores "
                  f"(load average {cond['load']:.1f} at the start).", "",
                  "Objective: w1 sigma1 + w2 sigma2 + w3 sigma3, each sigma the RMS of a motor 1 "
                  "output over its Table 1 value (lower is better; Table 1 = 3). A design value "
                  "marked (lower) or (upper) sits on that bound of the search box.", ""]
    lines += ["| design | objective | sigma1 | sigma2 | sigma3 | Km1 [N/m] | Km2 [N/m] | "
              "Cm1 [N s/m] | Cm2 [N s/m] |",
              "|---|---|---|---|---|---|---|---|---|"]

    def row(label, obj_, sig, d):
        sig = sig or (1.0, 1.0, 1.0)
        flags = on_bound(d, bounds) if bounds else {}
        vals = [f"{d.get(k, TABLE1[k]):.4g}" + (f" ({flags[k]})" if k in flags else "")
                for k in ("Km1", "Km2", "Cm1", "Cm2")]
        lines.append(f"| {label} | {obj_:.4f} | " + " | ".join(f"{s:.3f}" for s in sig) + " | " +
                     " | ".join(vals) + " |")

    row("Table 1", results["table1"]["objective"], None, TABLE1)
    if "sweep_best" in results:
        sb = results["sweep_best"]
        row(f"best of one-at-a-time sweep ({sb['points']} points)", sb["objective"], sb["sigmas"], sb["design"])
    for name, r in results["agents"].items():
        row(f"{name} ({r['evaluations']} evaluations)", r["best_objective"], r["best_sigmas"], r["best_design"])
    with open(os.path.join(out, "summary.md"), "w") as f:
        f.write("\n".join(lines) + "\n")
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(7, 4), constrained_layout=True)
    for name, r in results["agents"].items():
        ax.plot(np.arange(1, len(r["curve"]) + 1), r["curve"], label=name)
    ax.axhline(results["table1"]["objective"], color="k", ls="--", label="Table 1")
    if "sweep_best" in results:
        ax.axhline(results["sweep_best"]["objective"], color="gray", ls=":", label="best sweep point")
    ax.set_xlabel("evaluations")
    ax.set_ylabel("best objective  w·σ  (lower is better)")
    ax.grid(alpha=0.3)
    ax.legend()
    fig.savefig(os.path.join(out, "convergence.png"), dpi=110)
    plt.close(fig)
    print("\n".join(lines))


UNITS = {"Km1": "N/m", "Km2": "N/m", "Cm1": "N s/m", "Cm2": "N s/m"}
AGENTS = ("cma", "random", "ppo", "sac")
QUICK = {"budget": 40, "engine": "spectral", "sweep_points": 3}


def main(argv=None):
    from mbs.simulation import DEFAULT_ENGINE, ENGINES
    fmt = argparse.ArgumentDefaultsHelpFormatter
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0], formatter_class=fmt)
    ap.add_argument("--agents", nargs="+", default=["cma", "random"], choices=AGENTS,
                    help="optimisation agents (ppo and sac need stable-baselines3, the rl extra)")
    ap.add_argument("--budget", type=int, default=60, help="simulations per agent")
    ap.add_argument("--out", default="out/design_search", help="output folder")
    ap.add_argument("--speed", type=float, default=250.0, help="train speed (km/h)")
    ap.add_argument("--duration", type=float, default=3.0, help="simulated time per evaluation (s)")
    ap.add_argument("--discard", type=float, default=0.5,
                    help="leading seconds left out of the RMS (as the environment: the start from "
                         "the static equilibrium weighs the same for every design; `mbs simulate` "
                         "reports the whole run, --discard 0)")
    ap.add_argument("--engine", default=DEFAULT_ENGINE, choices=ENGINES, help="simulation engine")
    ap.add_argument("--seed", type=int, default=0, help="irregularity realisation and agent seed")
    ap.add_argument("--workers", type=int, default=1, help="parallel simulations (AsyncVectorEnv)")
    ap.add_argument("--sweep-points", type=int, default=7,
                    help="points per parameter of the one-at-a-time comparison sweep (0: none)")
    ap.add_argument("--actions", nargs="+", default=["Km1", "Km2", "Cm1", "Cm2"],
                    help="parameter symbols the agents choose")
    ap.add_argument("--preset", default=None, help="base vehicle (a preset of `mbs params`)")
    ap.add_argument("--params", action="append", default=[], metavar="FILE",
                    help="parameter file(s) for the base vehicle (as `mbs simulate --params`)")
    args = parse_with_quick(ap, argv, QUICK)
    # everything is checked before any simulation
    if args.budget < 1:
        ap.error(f"--budget must be at least 1, got {args.budget}")
    if args.workers < 1 or args.sweep_points < 0:
        ap.error("--workers must be at least 1 and --sweep-points at least 0")
    if any(a in ("ppo", "sac") for a in args.agents):
        try:
            rl.sb3()
        except SystemExit as exc:
            ap.error(f"the ppo/sac agents: {exc}")
    env_kwargs = {"speed_kmh": args.speed, "duration": args.duration, "discard": args.discard,
                  "actions": tuple(args.actions), "engine": args.engine}
    if args.preset or args.params:
        env_kwargs.update(preset=args.preset, params_file=tuple(args.params))
    try:
        env = MotorSuspensionEnv(**env_kwargs)     # validates speed, duration, actions, bounds
    except Exception as exc:                     # ParameterError and friends: one clear line
        ap.error(str(exc))
    n_evals = 1 + args.sweep_points * len(env.actions) + len(args.agents) * args.budget
    per_eval = time_one_evaluation(env)
    parallel = max(1, min(args.workers or 1, os.cpu_count() or 1))
    print(f"design search: {', '.join(args.agents)}, {args.budget} evaluations each on {args.engine}; "
          "first the Table 1 baseline and the one-at-a-time sweep. One evaluation took "
          f"{per_eval:.3g} s here, so the {n_evals} evaluations take about "
          f"{_minutes(n_evals * per_eval / parallel)} on {parallel} worker(s) (RL agents add "
          "their training)", file=sys.stderr, flush=True)
    import time
    started, load = time.perf_counter(), os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    res = search(args.agents, args.budget, env_kwargs, args.seed, args.workers, args.sweep_points)
    # what the summary states besides res["env"] (the env's kwargs): the resolved conditions
    res["conditions"] = {**{k: v for k, v in env_kwargs.items() if k != "actions"},
                         "actions": list(env.actions), "irregularity": env.conditions.irregularity,
                         "bounds": {k: list(env.bounds[k]) for k in env.actions},
                         "seed": args.seed, "wall_s": time.perf_counter() - started,
                         "cores": os.cpu_count(), "load": load}
    write_outputs(res, args.out)


def time_one_evaluation(env) -> float:
    """Wall time (s) of one evaluation of the Table 1 design (a warm one, after a first)."""
    import time
    action = env.action_of({k: TABLE1[k] for k in env.actions})
    env.reset(seed=0)
    env.step(action)
    env.reset(seed=0)
    t0 = time.perf_counter()
    env.step(action)
    return time.perf_counter() - t0


def _minutes(seconds: float) -> str:
    return f"{seconds:.0f} s" if seconds < 120 else f"{seconds / 60:.1f} min"


if __name__ == "__main__":
    main()
