"""stable-baselines3's VecEnv over MotorSuspensionControlVecEnv (SB3 imported on first use).

    from envs.sb3_adapter import sb3_vec_env
    venv = sb3_vec_env(num_envs=16, episode_s=2.0)        # or sb3_vec_env(vec_env=existing)
    model = stable_baselines3.PPO("MlpPolicy", venv)

The vector env runs in Gymnasium's ``same_step`` autoreset mode, which is SB3's convention:
``step_wait`` returns the new episode's first observation for a vehicle whose episode ended,
with ``infos[i]["terminal_observation"]`` the last one and ``infos[i]["TimeLimit.truncated"]``
True (episodes are truncated, never terminated: SB3 then bootstraps the value). ``seed(s)``
(SB3's API) seeds the next reset: vehicle i gets s + i.
"""
from __future__ import annotations

import numpy as np


def sb3_vec_env(vec_env=None, **kwargs):
    """An SB3 VecEnv of ``vec_env`` (a same_step MotorSuspensionControlVecEnv), or of a new one
    made with ``kwargs`` (num_envs and the env's arguments)."""
    from stable_baselines3.common.vec_env import VecEnv

    from .motor_suspension_control_vec import AutoresetMode, MotorSuspensionControlVecEnv

    if vec_env is None:
        vec_env = MotorSuspensionControlVecEnv(autoreset_mode="same_step", **kwargs)
    elif vec_env.autoreset_mode != AutoresetMode.SAME_STEP:
        raise ValueError("sb3_vec_env: the vector env must use autoreset_mode='same_step' "
                         f"(SB3's convention), got {vec_env.autoreset_mode}")

    class MotorSuspensionControlSB3(VecEnv):
        def __init__(self, venv):
            self.venv = venv
            super().__init__(venv.num_envs, venv.single_observation_space,
                             venv.single_action_space)
            self._actions = None

        def reset(self):
            seeds = self._seeds if any(s is not None for s in self._seeds) else None
            obs, _ = self.venv.reset(seed=seeds)
            self._reset_seeds()
            self.reset_infos = [{} for _ in range(self.num_envs)]
            return obs

        def step_async(self, actions):
            self._actions = np.asarray(actions)

        def step_wait(self):
            obs, rew, term, trunc, info = self.venv.step(self._actions)
            dones = term | trunc
            infos = [{} for _ in range(self.num_envs)]
            for i in range(self.num_envs):
                for k in ("cost_motion", "cost_rate", "contact_loss", "clipped"):
                    infos[i][k] = info[k][i]
                if dones[i]:
                    infos[i]["terminal_observation"] = info["final_obs"][i]
                    infos[i]["TimeLimit.truncated"] = bool(trunc[i] and not term[i])
            return obs, rew.astype(np.float32), dones, infos

        def close(self):
            self.venv.close()

        def get_attr(self, attr_name, indices=None):
            return [getattr(self.venv.envs[i], attr_name) for i in self._get_indices(indices)]

        def set_attr(self, attr_name, value, indices=None):
            for i in self._get_indices(indices):
                setattr(self.venv.envs[i], attr_name, value)

        def env_method(self, method_name, *args, indices=None, **kwargs):
            return [getattr(self.venv.envs[i], method_name)(*args, **kwargs)
                    for i in self._get_indices(indices)]

        def env_is_wrapped(self, wrapper_class, indices=None):
            return [False for _ in self._get_indices(indices)]

        def _get_indices(self, indices):
            if indices is None:
                return range(self.num_envs)
            return [indices] if isinstance(indices, int) else indices

    return MotorSuspensionControlSB3(vec_env)
