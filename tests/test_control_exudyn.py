"""The control env's semi-active dampers on the Exudyn engine: the hanger connectors' damping set
before every step, to the coefficients a Newmark env run applied (mbs.engines.exudyn.
damping_replay) or interactively (engine="exudyn", mbs.engines.exudyn.damping_stepper), gives
the Newmark env's run under random actions."""
import gymnasium as gym
import numpy as np
import pytest

import envs  # noqa: F401  (registers the envs)
from mbs import ParameterError, simulate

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


def test_exudyn_env_agrees_with_the_newmark_env_on_random_actions():
    """MotorSuspensionControl-v0 with engine="exudyn" (the hanger connectors' damping set each
    step, the solve stepped chunk by chunk) against the Newmark env: the same random actions,
    the runs within 1e-5 nRMS, the observations (float32) and rewards within 1e-5."""
    kw = {"settle_s": 0.05, "episode_s": 0.1}
    acts = np.random.default_rng(1).uniform(-1, 1, (50, 8)).astype(np.float32)
    out = {}
    for engine in ("newmark", "exudyn"):
        env = gym.make("MotorSuspensionControl-v0", engine=engine, **kw)
        obs = [env.reset(seed=3)[0]]
        rew = []
        for a in acts:
            o, r, _, tr, _ = env.step(a)
            obs.append(o)
            rew.append(r)
        assert tr
        out[engine] = (env, np.array(obs, dtype=float), np.array(rew))
    (e1, o1, r1), (e2, o2, r2) = out["newmark"], out["exudyn"]
    assert e2.unwrapped.episode_result().engine == "exudyn"
    for key in SIGNALS:
        assert nrms(e2.unwrapped.episode_result().signal(key),
                    e1.unwrapped.episode_result().signal(key)) <= 1e-5, key
    for j in range(32):
        assert nrms(o2[:, j], o1[:, j]) <= 1e-5, j
    assert np.max(np.abs(r2 - r1) / np.abs(r1)) <= 1e-5
    obs, _ = e2.reset(seed=4)          # a reset stops the running solve and starts another
    assert obs.shape == (33,)
    with pytest.raises(ParameterError, match="semi-active"):
        gym.make("MotorSuspensionControl-v0", engine="exudyn", actuator="active", **kw)


def test_a_stepper_nobody_holds_stops_its_solver_thread():
    """The solver thread holds only what it shares with its stepper: dropping the stepper (an
    env evicted without close()) stops the solve and releases the Exudyn system, instead of
    leaving the thread waiting for ever; close() and a reset stop it too."""
    import gc
    import threading
    from mbs import Scenario
    from mbs.engines.exudyn.damping_stepper import ExudynDampingStepper

    def solver_threads():
        return [t for t in threading.enumerate() if t.name == "exudyn-damping" and t.is_alive()]

    before = len(solver_threads())
    st = ExudynDampingStepper(Scenario(duration=0.02, track="rigid"))
    st.advance(4, st.c_passive)
    assert len(solver_threads()) == before + 1
    thread = st._thread
    del st
    gc.collect()
    thread.join(timeout=10)
    assert not thread.is_alive() and len(solver_threads()) == before
    st = ExudynDampingStepper(Scenario(duration=0.02, track="rigid"))
    first = st._thread
    st.reset()
    first.join(timeout=10)
    assert not first.is_alive() and st._thread.is_alive()
    second = st._thread
    st.close()
    assert not second.is_alive() and st._thread is None
    assert len(solver_threads()) == before
