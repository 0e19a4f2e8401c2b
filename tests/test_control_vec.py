"""The vectorised MotorSuspensionControl-v0 (envs.motor_suspension_control_vec, mbs.engines.
newmark_batch): Gymnasium's vector API (spaces, shapes, seeding, both autoreset modes), each
vehicle against the single env with the same seed and actions (and against a SyncVectorEnv of
single envs across episode ends), and the stable-baselines3 adapter (skipped without SB3)."""
import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

import envs  # noqa: F401  (registers the envs)
from envs.motor_suspension_control_vec import MotorSuspensionControlVecEnv
from mbs import ParameterError, Scenario
from mbs.engines.newmark_batch import NewmarkBatch
from mbs.engines.newmark_stepper import NewmarkStepper

KW = {"settle_s": 0.05, "episode_s": 0.02}          # 10 control steps an episode


def make(n=3, **kw):
    return gym.make_vec("MotorSuspensionControl-v0", num_envs=n,
                        vectorization_mode="vector_entry_point", **{**KW, **kw})


def actions(n_steps, n, seed=0):
    return np.random.default_rng(seed).uniform(-1.1, 1.1, (n_steps, n, 8)).astype(np.float32)


def test_make_vec_spaces_and_metadata():
    venv = make(4)
    assert isinstance(venv, MotorSuspensionControlVecEnv)
    assert venv.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
    single = gym.make("MotorSuspensionControl-v0", **KW)
    assert venv.single_action_space == single.action_space
    assert venv.single_observation_space == single.observation_space
    assert venv.action_space.shape == (4, 8) and venv.observation_space.shape == (4, 33)
    obs, info = venv.reset(seed=1)
    assert obs.shape == (4, 33) and obs.dtype == np.float32 and obs in venv.observation_space
    assert list(info["seed"]) == [1, 2, 3, 4]
    o, r, te, tr, inf = venv.step(venv.action_space.sample())
    assert o.shape == (4, 33) and r.shape == (4,) and te.shape == tr.shape == (4,)
    assert r.dtype == np.float64 and te.dtype == tr.dtype == np.bool_
    assert inf["cost_motion"].shape == (4,) and inf["_cost_motion"].all()
    same = make(2, autoreset_mode="same_step")
    assert same.metadata["autoreset_mode"] == AutoresetMode.SAME_STEP
    with pytest.raises(ParameterError, match="autoreset_mode"):
        make(2, autoreset_mode="never")
    with pytest.raises(ParameterError, match="num_envs"):
        make(0)
    with pytest.raises(ParameterError, match="Newmark"):
        make(2, engine="exudyn")


def run(venv, acts, seed):
    out = [venv.reset(seed=seed)[0]]
    rews, ends = [], []
    for a in acts:
        o, r, te, tr, info = venv.step(a)
        out.append(o)
        rews.append(r)
        ends.append(te | tr)
    return np.array(out), np.array(rews), np.array(ends)


def test_seeding_reproduces_and_seeds_differ():
    venv = make(2)
    acts = actions(5, 2)
    acts[:, 1] = acts[:, 0]                  # the same actions for both vehicles
    o1, r1, _ = run(venv, acts, seed=7)
    o2, r2, _ = run(venv, acts, seed=7)
    assert np.array_equal(o1, o2) and np.array_equal(r1, r2)
    o3, _, _ = run(venv, acts, seed=8)
    assert not np.array_equal(o1[1:, 0], o3[1:, 0])
    assert np.array_equal(o1[1:, 1], o3[1:, 0])         # seed 8 is vehicle 1 of seed 7


@pytest.mark.parametrize("actuator", ["semi-active", "active"])
def test_each_vehicle_is_the_single_env(actuator):
    """Vehicle i of the vector env follows the single env reset with seed + i and given the
    same actions (out-of-box ones included: both clip), to 1e-12."""
    n = 3
    venv = make(n, actuator=actuator, speed_kmh=300)
    acts = actions(10, n, seed=3)
    obs, rews, ends = run(venv, acts, seed=20)
    assert ends[-1].all() and not ends[:-1].any()
    for i in range(n):
        env = gym.make("MotorSuspensionControl-v0", actuator=actuator, speed_kmh=300, **KW)
        o, _ = env.reset(seed=20 + i)
        assert np.max(np.abs(o - obs[0, i])) <= 1e-12 * np.max(np.abs(o))
        for k, a in enumerate(acts):
            o, r, _, tr, _ = env.step(a[i])
            assert np.max(np.abs(o - obs[k + 1, i])) <= 1e-12 * np.max(np.abs(o)), (i, k)
            assert abs(r - rews[k, i]) <= 1e-12 * abs(r)
            assert tr == ends[k, i]


@pytest.mark.parametrize("mode", ["next_step", "same_step"])
def test_autoreset_matches_sync_vector_env(mode):
    """Across episode ends the vector env gives what Gymnasium's SyncVectorEnv of single envs
    gives in the same autoreset mode (the autoresets draw their seeds from each env's RNG)."""
    n = 2
    venv = make(n, autoreset_mode=mode)
    sync = gym.vector.SyncVectorEnv(
        [lambda: gym.make("MotorSuspensionControl-v0", **KW) for _ in range(n)],
        autoreset_mode=AutoresetMode(AutoresetMode.NEXT_STEP if mode == "next_step"
                                     else AutoresetMode.SAME_STEP))
    acts = actions(23, n, seed=4)
    o1, _ = venv.reset(seed=30)
    o2, _ = sync.reset(seed=30)
    assert np.max(np.abs(o1 - o2)) == 0
    for k, a in enumerate(acts):
        a1 = venv.step(a)
        a2 = sync.step(a)
        for x, y in zip(a1[:4], a2[:4]):
            assert np.allclose(x, y, rtol=1e-12, atol=0), k
        if mode == "same_step" and a2[3].any():
            for i in np.flatnonzero(a2[3]):
                assert np.allclose(a1[4]["final_obs"][i], a2[4]["final_obs"][i], rtol=1e-12, atol=0)
    assert venv.envs[0].scenario.seed == sync.envs[0].unwrapped.scenario.seed != 30


def test_reset_options_and_mask():
    venv = make(2)
    venv.reset(seed=1, options={"speed_kmh": 200})
    assert [e.scenario.speed_kmh for e in venv.envs] == [200, 200]
    venv.step(np.zeros((2, 8), np.float32))
    obs, _ = venv.reset(seed=[5, 6], options={"reset_mask": np.array([False, True])})
    assert venv.envs[0].scenario.seed == 1 and venv.envs[1].scenario.seed == 6
    assert obs[1, 32] == 250
    with pytest.raises(ParameterError, match="track"):
        venv.reset(seed=1, options={"track": "slab"})
    with pytest.raises(ValueError, match="finite"):
        venv.step(np.full((2, 8), np.nan, np.float32))


def test_batch_slot_equals_stepper_histories_and_refuses_another_track():
    sc = Scenario(duration=0.02, seed=3)
    st = NewmarkStepper(sc)
    batch = NewmarkBatch(st, 2)
    batch.load(0, st)
    other = NewmarkStepper(sc.replace(seed=4, speed_kmh=300))
    batch.load(1, other)
    c = np.random.default_rng(1).uniform(2e3, 2e4, (10, 2, 8))
    for k in range(10):
        batch.advance(4, c[k], lag_s=0.01)
        st.advance(4, c[k, 0], lag_s=0.01)
        other.advance(4, c[k, 1], lag_s=0.01)
    for i, s in enumerate((st, other)):
        assert np.array_equal(batch.history("out_a", i), s.out_a[:s.n + 1])
        assert np.array_equal(batch.history("out_c", i), s.damping_history())
    with pytest.raises(ParameterError, match="template"):
        batch.load(0, NewmarkStepper(sc.replace(track="slab")))


def test_sb3_adapter():
    pytest.importorskip("stable_baselines3")
    from stable_baselines3.common.env_checker import check_env  # noqa: F401  (SB3 importable)
    from envs.sb3_adapter import sb3_vec_env
    venv = sb3_vec_env(num_envs=2, **KW)
    venv.seed(3)
    obs = venv.reset()
    assert obs.shape == (2, 33)
    assert [e.scenario.seed for e in venv.venv.envs] == [3, 4]
    for k in range(10):
        venv.step_async(np.zeros((2, 8), np.float32))
        obs, rew, dones, infos = venv.step_wait()
        assert rew.shape == (2,) and len(infos) == 2
    assert dones.all()
    assert all(i["TimeLimit.truncated"] and i["terminal_observation"].shape == (33,) for i in infos)
    assert not np.array_equal(obs[0], infos[0]["terminal_observation"])   # already reset
    with pytest.raises(ValueError, match="same_step"):
        sb3_vec_env(make(2))


def test_rl_controller_runs_a_saved_agent(tmp_path):
    """studies.control_rl.RLController: an (untrained) saved agent plays an episode of the
    single env through the study's protocol, on observations normalised by the saved stats."""
    pytest.importorskip("stable_baselines3")
    import json
    from envs.controllers import run_episode
    from envs.sb3_adapter import sb3_vec_env
    from studies.control_rl import RLController, make_agent
    venv = sb3_vec_env(num_envs=2, **KW)
    agent = make_agent("ppo", venv, seed=0)
    agent.save(tmp_path / "model.zip")
    mean, var = np.linspace(0, 1, 33), np.linspace(1, 2, 33)
    np.savez(tmp_path / "obs_norm.npz", mean=mean, var=var, clip=10.0, epsilon=1e-8)
    (tmp_path / "curve.json").write_text(json.dumps(
        {"algo": "ppo", "env_steps": 0, "wall_s": 0.0, "num_envs": 2, "curve": {"steps": []}}))
    ctl = RLController(tmp_path)
    env = gym.make("MotorSuspensionControl-v0", **KW)
    r = run_episode(env, ctl, seed=3)
    assert r["steps"] == 10 and np.isfinite(r["cost"])
    obs, _ = env.reset(seed=3)
    x = np.clip((obs - mean) / np.sqrt(var + 1e-8), -10, 10).astype(np.float32)
    assert np.array_equal(ctl(obs), agent.predict(x, deterministic=True)[0])
    (tmp_path / "curve.json").write_text("{")
    with pytest.raises(ValueError, match="curve.json"):
        RLController(tmp_path)


def test_batch_on_two_threads_gives_the_same_run():
    sc = Scenario(duration=0.01, seed=3)
    steppers = [NewmarkStepper(sc.replace(seed=s)) for s in (3, 4, 5)]
    c = np.random.default_rng(2).uniform(2e3, 2e4, (5, 3, 8))
    runs = []
    for threads in (1, 2):
        batch = NewmarkBatch(steppers[0], 3, threads=threads)
        for i, st in enumerate(steppers):
            batch.load(i, st)
        for k in range(5):
            batch.advance(4, c[k], lag_s=0.01, lag_update="chunk")
        runs.append([batch.history("out_a", i).copy() for i in range(3)])
    for a, b in zip(*runs):
        assert np.array_equal(a, b)
    with pytest.raises(ParameterError, match="threads"):
        NewmarkBatch(steppers[0], 3, threads=0)
