"""The control env's semi-active dampers on the Exudyn engine (mbs.engines.exudyn.damping_replay):
the hanger connectors' damping set before every step to the coefficients the Newmark env applied
under random actions gives the Newmark env's run."""
import gymnasium as gym
import numpy as np
import pytest

import envs  # noqa: F401  (registers the envs)
from mbs import simulate

pytest.importorskip("exudyn")
from mbs.engines.exudyn.damping_replay import replay  # noqa: E402

SIGNALS = ("motor1_z_acc", "motor1_pitch_acc", "motor3_z_acc", "frame1_z_acc", "wheel1_force",
           "carbody_z_acc", "motor1_clearance")


def nrms(x, ref):
    return np.sqrt(np.mean((x - ref) ** 2)) / np.sqrt(np.mean((ref - ref.mean()) ** 2))


def test_exudyn_replay_of_random_actions_agrees_with_the_newmark_env():
    """Random actions (10 ms lag) move the coefficients over most of the MR range; Exudyn with
    the same coefficient each step agrees within 1e-5 nRMS (measured: 2e-7 on the motor's
    pitch acceleration, below 1e-7 elsewhere; its exact kinematics differ from the model's
    small-angle ones by O(pitch^2)), while the passive run differs by far more."""
    env = gym.make("MotorSuspensionControl-v0", settle_s=0.05, episode_s=0.1)
    u = env.unwrapped
    env.reset(seed=3)
    env.action_space.seed(1)
    done = False
    while not done:
        *_, done, _ = env.step(env.action_space.sample())
    c = u.stepper.damping_history()[u.settle_steps + 1:]
    assert np.ptp(c) > 0.5 * (u.c_max - u.c_min)
    ref = u.episode_result()
    res = replay(u.stepper)
    passive = simulate(u.scenario, engine="newmark", progress=False)
    for key in SIGNALS:
        assert nrms(res.signal(key), ref.signal(key)) <= 1e-5, key
    assert nrms(passive.signal("motor1_z_acc"), ref.signal("motor1_z_acc")) > 1e-2
