"""MotorSuspensionControl-v0, vectorised: N vehicles stepped in one compiled call per control step.

``gymnasium.make_vec("MotorSuspensionControl-v0", num_envs=64,
vectorization_mode="vector_entry_point", **env_kwargs)`` returns a
``MotorSuspensionControlVecEnv``: the same env as ``MotorSuspensionControlEnv`` (its
docstring gives the spaces, reward and episode), ``num_envs`` copies, each with its own
irregularity realisation, speed and RNG. Every control step advances all vehicles in one call of
``mbs.engines.newmark_batch`` (the single env's own kernel looped over stacked states), so that a
vehicle of the vector env follows, step for step, the single env with the same seed and
actions. Resets (model build, the passive normalisation episode, settling) run per vehicle
through a single env held for each slot (``envs[i]``), exactly as a ``SyncVectorEnv`` of single
envs would.

Spaces: ``single_action_space`` Box(-1, 1, (8,)), ``single_observation_space`` Box(-inf, inf,
(33,)); ``action_space`` and ``observation_space`` are their batches (num_envs, ...).

Seeding: ``reset(seed=s)`` resets vehicle i with seed s + i (a list gives one per vehicle),
as ``SyncVectorEnv`` does; later (auto)resets draw their realisations from each vehicle's RNG.
``reset(options=...)`` applies the same options (speed_kmh, irregularity; the track is the
vector env's) to every vehicle; ``options["reset_mask"]`` (num_envs,) bool resets only those.

Autoreset: ``autoreset_mode`` is Gymnasium's ``AutoresetMode.NEXT_STEP`` (the default, declared in
``metadata``): the step after a vehicle's episode ended resets it, ignores its action and
returns its first observation with reward 0; or ``"same_step"``: the vehicle is reset within
the step that ended its episode, the returned observation is the new episode's first and
``infos["final_obs"]`` / ``infos["final_info"]`` hold the last one (SB3's convention;
``envs.sb3_adapter`` uses it).

``threads`` (default 1): threads for the loop over the vehicles (numba prange; same results).

Infos: arrays (num_envs,) ``t``, ``cost_motion``, ``cost_rate``, ``contact_loss``, ``clipped``,
each with its ``_key`` mask, as ``SyncVectorEnv`` aggregates them.
"""
from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode
from gymnasium.vector.utils import batch_space

from mbs import ParameterError
from mbs.engines.newmark_batch import NewmarkBatch
from mbs.engines.newmark_stepper import N_DAMPERS, N_SENSORS

from .motor_suspension_control import N_OBS, MotorSuspensionControlEnv, motion_weights, step_cost

AUTORESET_MODES = {"next_step": AutoresetMode.NEXT_STEP, "same_step": AutoresetMode.SAME_STEP}


class MotorSuspensionControlVecEnv(gym.vector.VectorEnv):
    metadata = {"render_modes": [], "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(self, num_envs: int = 8, autoreset_mode="next_step", threads: int = 1,
                 max_episode_steps=None, **env_kwargs):
        if not (isinstance(num_envs, (int, np.integer)) and num_envs >= 1):
            raise ParameterError(f"num_envs must be an integer >= 1, got {num_envs!r}")
        mode = AUTORESET_MODES.get(getattr(autoreset_mode, "value", autoreset_mode))
        if mode is None:
            raise ParameterError(f"autoreset_mode must be one of {tuple(AUTORESET_MODES)} "
                                 f"(or the AutoresetMode), got {autoreset_mode!r}")
        if max_episode_steps is not None:
            raise ParameterError("max_episode_steps: the episode's length is episode_s / "
                                 "control_dt; set episode_s")
        if env_kwargs.get("engine", "newmark") != "newmark":
            raise ParameterError("the vector env steps the Newmark engine only (engine="
                                 f"'newmark'); got engine={env_kwargs['engine']!r}")
        self.num_envs = int(num_envs)
        self.autoreset_mode = mode
        self.metadata = {**type(self).metadata, "autoreset_mode": mode}
        self.envs = [MotorSuspensionControlEnv(**env_kwargs) for _ in range(self.num_envs)]
        e0 = self.envs[0]
        self.single_action_space = e0.action_space
        self.single_observation_space = e0.observation_space
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        if not (isinstance(threads, (int, np.integer)) and threads >= 1):
            raise ParameterError(f"threads must be an integer >= 1, got {threads!r}")
        self.threads = int(threads)
        self.batch: NewmarkBatch | None = None
        n = self.num_envs
        self._k = np.zeros(n, dtype=np.int64)
        self._prev = np.zeros((n, N_DAMPERS))
        self._norm = np.ones((n, 3))
        self._speed = np.zeros(n)
        self._autoreset = np.zeros(n, dtype=bool)
        self._obs = np.zeros((n, N_OBS), dtype=np.float32)
        self._w_motion = motion_weights(e0.weights)
        self._w_rate = e0.weights["rate"]

    # --- resets ----------------------------------------------------------------------------
    def _reset_slot(self, i, seed, options):
        env = self.envs[i]
        if options and options.get("track", env.conditions["track"]) != env.conditions["track"]:
            raise ParameterError("reset options: the vector env's vehicles share one track; "
                                 f"make it with track={options['track']!r} instead")
        obs, info = env.reset(seed=seed, options=options)
        if self.batch is None:
            self.batch = NewmarkBatch(env.stepper, self.num_envs, self.threads)
        self.batch.load(i, env.stepper)
        self._k[i] = 0
        self._prev[i] = env._prev
        self._norm[i] = env._norm
        self._speed[i] = env.scenario.speed_kmh
        self._obs[i] = obs
        return info

    def reset(self, *, seed=None, options=None):
        # the vector env's own np_random (unused by the vehicles)
        super().reset(seed=int(seed) if isinstance(seed, (int, np.integer)) else None)
        n = self.num_envs
        if seed is None:
            seeds = [None] * n
        elif isinstance(seed, (int, np.integer)):
            seeds = [int(seed) + i for i in range(n)]
        else:
            seeds = list(seed)
            if len(seeds) != n:
                raise ParameterError(f"seed: a list must have num_envs = {n} entries, got {len(seeds)}")
        options = dict(options or {})
        mask = np.asarray(options.pop("reset_mask", np.ones(n, dtype=bool)), dtype=bool)
        if mask.shape != (n,):
            raise ParameterError(f"options['reset_mask'] must have shape ({n},), got {mask.shape}")
        if self.batch is None and not mask.all():
            raise ParameterError("the first reset must reset every vehicle (reset_mask all True)")
        infos = {}
        for i in np.flatnonzero(mask):
            infos = self._add_info(infos, self._reset_slot(i, seeds[i], options), i)
        self._autoreset[mask] = False
        return self._obs.copy(), infos

    # --- steps -----------------------------------------------------------------------------
    def step(self, actions):
        if self.batch is None:
            raise RuntimeError("call reset() before step()")
        n, e0 = self.num_envs, self.envs[0]
        a = np.asarray(actions, dtype=float).reshape(n, N_DAMPERS)
        lo, hi = a.min(axis=1), a.max(axis=1)
        if not (np.all(-math.inf < lo) and np.all(hi < math.inf)):     # NaN fails too
            raise ValueError("actions must be finite")
        clipped = (lo < -1.0) | (hi > 1.0)
        if clipped.any():
            a = np.clip(a, -1.0, 1.0)
        run = ~self._autoreset if self.autoreset_mode == AutoresetMode.NEXT_STEP else np.ones(n, bool)
        if e0.actuator == "semi-active":
            c = e0.c_min + (a + 1.0) * (0.5 * (e0.c_max - e0.c_min))
            sensors, msq, pmin = self.batch.advance(e0.substeps, c, e0.lag_s, run=run,
                                                    lag_update=e0.lag_update)
        else:
            c = np.broadcast_to(self.batch.template.c_passive, (n, N_DAMPERS))
            sensors, msq, pmin = self.batch.advance(e0.substeps, c, e0.lag_s, a * e0.f_max,
                                                    run=run, lag_update=e0.lag_update)
        motion, rate, cost = step_cost(msq, self._norm, self._w_motion, self._w_rate, a,
                                       self._prev)
        rewards = -cost
        self._prev = np.where(run[:, None], a, self._prev)
        self._k += run
        truncated = run & (self._k >= e0.n_control)
        terminated = np.zeros(n, dtype=bool)
        obs = self._obs
        obs[run, :N_SENSORS] = sensors[run]
        obs[run, N_SENSORS] = self._speed[run]
        if e0.sensor_noise is not None:
            for i in np.flatnonzero(run):
                obs[i] = self.envs[i]._observe(sensors[i])
        infos = {"t": self.batch.steps * self.batch.dt,
                 "cost_motion": motion, "cost_rate": rate, "contact_loss": pmin <= 0.0,
                 "clipped": clipped}
        infos = {k: np.where(run, v, np.zeros_like(v)) for k, v in infos.items()}
        for k in list(infos):
            infos[f"_{k}"] = run.copy()
        rewards = np.where(run, rewards, 0.0)
        if self.autoreset_mode == AutoresetMode.NEXT_STEP:
            for i in np.flatnonzero(~run):
                infos = self._add_info(infos, self._reset_slot(i, None, None), i)
            self._autoreset = truncated | terminated
        else:
            for i in np.flatnonzero(truncated | terminated):
                last = obs[i].copy()
                final_info = {k: infos[k][i] for k in ("t", "cost_motion", "cost_rate",
                                                       "contact_loss", "clipped")}
                infos = self._add_info(infos, {"final_obs": last, "final_info": final_info}, i)
                infos = self._add_info(infos, self._reset_slot(i, None, None), i)
        return obs.copy(), rewards, terminated, truncated, infos

    def close_extras(self, **kwargs):
        self.batch = None
        for e in self.envs:
            e.close()


def make_vec_env(num_envs: int = 8, **kwargs) -> MotorSuspensionControlVecEnv:
    """The vector entry point (``gymnasium.make_vec(..., vectorization_mode="vector_entry_point")``)."""
    return MotorSuspensionControlVecEnv(num_envs=num_envs, **kwargs)
