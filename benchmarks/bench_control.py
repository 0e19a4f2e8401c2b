"""Control steps per second of the Newmark stepper and of MotorSuspensionControl-v0, as ratios to
the engine's own full-run speed, measured in one process, rounds interleaved.

    python benchmarks/bench_control.py [--rounds 5] [--json FILE]

The floor: ``simulate(Scenario(duration=10), engine="newmark")`` (model built, 20 000 Newmark
steps) counted in control steps of 2 ms (5 000), per wall second. Variants, all at 250 km/h on
the ballasted track, control step 2 ms (4 Newmark steps):

* ``stepper passive``: ``NewmarkStepper.advance(4, c)`` with the scenario's own coefficients;
* ``stepper random, no lag``: a random coefficient in [c_min, c_max] per damper every step;
* ``stepper random, lag step`` / ``lag chunk``: the same with the 10 ms lag, updated every
  Newmark step / once per control step;
* ``env step``: ``env.step`` of the default env (10 ms lag, per control step) with random
  actions drawn beforehand, through ``gym.make``'s wrappers, resets excluded; ``env episode``: whole 2 s
  episodes with their resets (model build and settling, the passive normalisation episode
  cached after the first);
* ``batch N=64``: ``NewmarkBatch.advance`` of 64 vehicles (random coefficients, 10 ms lag per
  control step), per vehicle, on one thread and on two (``threads=2``); ``vector env N=64
  step``: ``MotorSuspensionControlVecEnv.step``
  (``gymnasium.make_vec(..., num_envs=64, vectorization_mode="vector_entry_point")``) with
  random actions, per vehicle, resets excluded (``, 2 threads``: ``threads=2``); ``vector env
  N=64 episode (0.5 s)``: whole 0.5 s
  episodes with their (auto)resets, per vehicle (seeds 1-64 every round: the models and
  normalisations cached after the first, as for ``env episode``).

Each round measures every variant once, so that the machine's load is shared; the ratios are
taken within a round. Prints and writes min / median / max of the rates and of the ratios.
"""
from __future__ import annotations

import argparse
import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(__file__))
from timing import load_average, spread, write_json  # noqa: E402

import gymnasium as gym  # noqa: E402

import envs  # noqa: E402,F401
from envs.motor_suspension_control import C_MAX, C_MIN  # noqa: E402
from mbs import Scenario, simulate  # noqa: E402
from mbs.engines.newmark_batch import NewmarkBatch  # noqa: E402
from mbs.engines.newmark_stepper import NewmarkStepper  # noqa: E402

N_VEC = 64


def floor_rate() -> float:
    sc = Scenario(duration=10.0)
    t0 = time.perf_counter()
    simulate(sc, engine="newmark", progress=False)
    return (sc.steps / 4) / (time.perf_counter() - t0)


def stepper_rate(st: NewmarkStepper, mode: str, rng) -> float:
    st.reset()
    n = st.steps_left // 4
    cs = rng.uniform(C_MIN, C_MAX, (n, 8))
    lag, upd = {"passive": (0.0, "step"), "random, no lag": (0.0, "step"),
                "random, lag step": (0.01, "step"), "random, lag chunk": (0.01, "chunk")}[mode]
    t0 = time.perf_counter()
    for k in range(n):
        st.advance(4, st.c_passive if mode == "passive" else cs[k], lag, lag_update=upd)
    return n / (time.perf_counter() - t0)


def random_actions(env, rng) -> np.ndarray:
    """An episode's random actions, drawn beforehand: the agent's cost is not the env's."""
    return rng.uniform(-1, 1, (env.unwrapped.n_control, 8)).astype(np.float32)


def env_step_rate(env, seed: int, rng) -> float:
    acts = random_actions(env, rng)
    env.reset(seed=seed)
    t0 = time.perf_counter()
    for a in acts:
        env.step(a)
    return len(acts) / (time.perf_counter() - t0)


def env_episode_rate(env, seeds, rng) -> float:
    acts = random_actions(env, rng)
    t0 = time.perf_counter()
    for s in seeds:
        env.reset(seed=s)
        for a in acts:
            env.step(a)
    return len(seeds) * len(acts) / (time.perf_counter() - t0)


def batch_rate(batch: NewmarkBatch, steppers, rng, n: int = 200) -> float:
    for i, st in enumerate(steppers):
        st.reset()
        batch.load(i, st)
    cs = rng.uniform(C_MIN, C_MAX, (n, batch.n, 8))
    t0 = time.perf_counter()
    for k in range(n):
        batch.advance(4, cs[k], 0.01, lag_update="chunk")
    return n * batch.n / (time.perf_counter() - t0)


def vec_step_rate(venv, seed: int, rng, n: int = 200) -> float:
    acts = rng.uniform(-1, 1, (n, venv.num_envs, 8)).astype(np.float32)
    venv.reset(seed=seed)
    t0 = time.perf_counter()
    for a in acts:
        venv.step(a)
    return n * venv.num_envs / (time.perf_counter() - t0)


def vec_episode_rate(venv, seed: int, rng) -> float:
    """Whole episodes (NEXT_STEP autoreset: the step after the last one resets every vehicle)."""
    n = venv.envs[0].n_control + 1
    acts = rng.uniform(-1, 1, (n, venv.num_envs, 8)).astype(np.float32)
    venv.reset(seed=seed)
    t0 = time.perf_counter()
    for a in acts:
        venv.step(a)
    return (n - 1) * venv.num_envs / (time.perf_counter() - t0)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--json")
    args = ap.parse_args(argv)
    rng = np.random.default_rng(0)
    st = NewmarkStepper(Scenario(duration=2.5, seed=1))
    env = gym.make("MotorSuspensionControl-v0")
    steppers = [NewmarkStepper(Scenario(duration=2.5, seed=1 + i)) for i in range(N_VEC)]
    batch = NewmarkBatch(steppers[0], N_VEC)
    batch2 = NewmarkBatch(steppers[0], N_VEC, threads=2)
    venv = gym.make_vec("MotorSuspensionControl-v0", num_envs=N_VEC,
                        vectorization_mode="vector_entry_point")
    venv2 = gym.make_vec("MotorSuspensionControl-v0", num_envs=N_VEC, threads=2,
                         vectorization_mode="vector_entry_point")
    venv_short = gym.make_vec("MotorSuspensionControl-v0", num_envs=N_VEC, episode_s=0.5,
                              vectorization_mode="vector_entry_point")
    # warm-up: compile or load the kernels, build the first models and normalisations
    simulate(Scenario(duration=0.05), engine="newmark", progress=False)
    for mode in ("passive", "random, lag step"):
        stepper_rate(st, mode, rng)
    env_step_rate(env, 1, rng)
    for s in (1, 2):                       # the episode variant's seeds, normalised once
        env.reset(seed=s)
    batch_rate(batch, steppers, rng, 5)
    batch_rate(batch2, steppers, rng, 5)
    vec_step_rate(venv, 1, rng, 5)
    vec_step_rate(venv2, 1, rng, 5)
    load0 = load_average()
    rates: dict[str, list] = {}
    ratios: dict[str, list] = {}
    for r in range(args.rounds):
        row = {"floor": floor_rate()}
        for mode in ("passive", "random, no lag", "random, lag step", "random, lag chunk"):
            row[f"stepper {mode}"] = stepper_rate(st, mode, rng)
        row["env step"] = env_step_rate(env, 1, rng)
        row["env episode"] = env_episode_rate(env, (1, 2), rng)
        row[f"batch N={N_VEC}"] = batch_rate(batch, steppers, rng)
        row[f"batch N={N_VEC}, 2 threads"] = batch_rate(batch2, steppers, rng)
        row[f"vector env N={N_VEC} step"] = vec_step_rate(venv, 1, rng)
        row[f"vector env N={N_VEC} step, 2 threads"] = vec_step_rate(venv2, 1, rng)
        row[f"vector env N={N_VEC} episode (0.5 s)"] = vec_episode_rate(venv_short, 1, rng)
        for k, v in row.items():
            rates.setdefault(k, []).append(v)
            if k != "floor":
                ratios.setdefault(k, []).append(v / row["floor"])
        print(f"round {r + 1}: " + ", ".join(f"{k} {v / 1e3:.1f} k/s" for k, v in row.items()),
              file=sys.stderr)
    out = {"rates_per_s": spread(rates), "ratio_to_floor": spread(ratios),
           "load_average": [load0, load_average()], "rounds": args.rounds}
    print(f"{'variant':28s} {'rate k/s (min/median)':>24s} {'ratio (min/median)':>20s}")
    for k, v in out["rates_per_s"].items():
        ratio = out["ratio_to_floor"].get(k)
        rs = f"{ratio['min']:.2f} / {ratio['median']:.2f}" if ratio else "1"
        print(f"{k:28s} {v['min'] / 1e3:10.1f} / {v['median'] / 1e3:6.1f}     {rs:>16s}")
    print(f"load average before / after: {load0} / {load_average()}")
    if args.json:
        write_json(args.json, out)


if __name__ == "__main__":
    main()
