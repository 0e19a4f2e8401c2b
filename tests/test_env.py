"""MotorSuspension-v0: API conformance, the reward formula, determinism, vector envs, bad input."""
import math

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import envs
from envs.motor_suspension import DesignConditions, MotorSuspensionEnv, evaluate
from mbs import ParameterError, Parameters, Scenario, simulate

FAST = dict(duration=0.3, discard=0.05, engine="newmark")


def make(**kw):
    return gym.make("MotorSuspension-v0", **{**FAST, **kw})


def test_check_env_passes():
    env = make()
    check_env(env.unwrapped, skip_render_check=True)
    assert env.action_space.shape == (4,) and env.observation_space.shape == (3,)


def test_reward_is_formula_of_direct_simulations():
    env = make(weights=(1.0, 0.5, 2.0), speed_kmh=200.0)
    obs, info = env.reset(seed=11)
    seed = info["irregularity_seed"]
    action = np.array([0.3, -0.2, 0.5, -0.7], dtype=np.float32)
    _, reward, terminated, truncated, info = env.step(action)
    assert terminated and not truncated
    design = info["design"]
    assert design["Km1"] == pytest.approx(1e5 * 1e3 ** (1.3 / 2), rel=1e-6)
    assert design["Cm2"] == pytest.approx(10 * 1e4 ** (0.3 / 2), rel=1e-6)
    base = Scenario(speed_kmh=200.0, seed=seed, duration=FAST["duration"], discard=FAST["discard"])
    m_ref = simulate(base, engine="newmark", progress=False).metrics()
    m = simulate(base.replace(params=Parameters().replace(**design)), engine="newmark", progress=False).metrics()
    s = [m[k] / m_ref[k] for k in ("motor1_z_acc_rms", "motor1_pitch_acc_rms", "motor1_clearance_rms")]
    assert reward == pytest.approx(-(1.0 * s[0] + 0.5 * s[1] + 2.0 * s[2]), rel=1e-12)
    assert info["metrics"]["motor1_z_acc_rms"] == pytest.approx(m["motor1_z_acc_rms"], rel=1e-12)
    # high interference below 250 km/h: its RMS over 1-80 m, mm (by quadrature of the PSD)
    from mbs.excitation.irregularity import band_rms
    assert obs[0] == pytest.approx(200 / 350)
    assert obs[1] == pytest.approx(1e3 * band_rms("german-high", (1.0, 80.0)), rel=1e-6)


def test_table1_design_scores_minus_sum_of_weights():
    env = make(weights=(1.0, 2.0, 3.0))
    env.reset(seed=0)
    table1 = env.unwrapped.action_of({"Km1": 1e6, "Km2": 1e6, "Cm1": 100.0, "Cm2": 100.0})
    _, reward, *_ = env.step(table1)
    # float32 actions carry the design to ~1e-7 relative, the sigmas follow to ~1e-6
    assert reward == pytest.approx(-6.0, rel=1e-5)


def test_determinism_and_common_random_numbers():
    a = np.array([0.1, 0.2, -0.3, 0.4], dtype=np.float32)
    r = []
    for _ in range(2):
        env = make()
        env.reset(seed=5)
        r.append(env.step(a)[1])
    assert r[0] == r[1]
    env = make()
    seeds = {env.reset()[1]["irregularity_seed"] for _ in range(3)}
    assert len(seeds) == 3  # a new realisation each episode
    env = make(common_random_numbers=True)
    seeds = {env.reset(seed=s)[1]["irregularity_seed"] for s in (1, 2, 3)}
    assert len(seeds) == 1
    assert env.reset(options={"irregularity_seed": 42})[1]["irregularity_seed"] == 42


def test_subset_of_actions_and_bounds():
    env = make(actions=("Km1",), bounds={"Km1": (2e5, 5e7)})
    assert env.action_space.shape == (1,)
    env.reset(seed=1)
    _, _, _, _, info = env.step(np.array([1.0], dtype=np.float32))
    assert info["design"]["Km1"] == pytest.approx(5e7)
    P = Parameters()                            # the others held at the base design, and said
    assert info["fixed"] == {"Km2": P.Km2, "Cm1": P.Cm1, "Cm2": P.Cm2}
    assert info["design"] == {"Km1": pytest.approx(5e7), **info["fixed"]}
    assert info["params"]["Km1"] == pytest.approx(5e7)


def test_async_vector_env_same_step():
    venv = gym.vector.AsyncVectorEnv([lambda: make() for _ in range(2)],
                                     autoreset_mode=gym.vector.AutoresetMode.SAME_STEP)
    try:
        obs, _ = venv.reset(seed=[1, 2])
        actions = np.array([[0.0, 0.0, 0.0, 0.0], [0.5, -0.5, 0.2, 0.1]], dtype=np.float32)
        obs, rew, term, trunc, info = venv.step(actions)
        assert term.all() and not trunc.any() and np.all(np.isfinite(rew))
        assert obs.shape == (2, 3)
        single = make()
        single.reset(seed=2)
        assert rew[1] == pytest.approx(single.step(actions[1])[1], rel=1e-12)
        obs, rew2, term, _, _ = venv.step(actions)  # already reset inside the previous step
        assert term.all()
    finally:
        venv.close()


def test_nan_action_refused_and_out_of_box_clipped():
    env = make()
    env.reset(seed=0)
    with pytest.raises(ValueError, match="NaN or inf"):
        env.step(np.array([np.nan, 0, 0, 0], dtype=np.float32))
    with pytest.raises(ValueError, match="NaN or inf"):
        env.step(np.array([0, np.inf, 0, 0], dtype=np.float32))
    _, r1, _, _, info = env.step(np.array([3.0, 0, 0, 0], dtype=np.float32))
    _, r2, _, _, info2 = env.step(np.array([1.0, 0, 0, 0], dtype=np.float32))
    assert info["clipped"] and not info2["clipped"] and r1 == r2


def test_failed_simulation_truncates_with_penalty():
    env = make(newmark_beta=0.02, failure_penalty=-50.0)  # explicit-like scheme: unstable rail modes
    env.reset(seed=0)
    obs, reward, terminated, truncated, info = env.step(np.zeros(4, dtype=np.float32))
    assert truncated and not terminated and reward == -50.0
    assert "SolverError" in info["error"] and "simulated time reached" in info["error"]


@pytest.mark.parametrize("kw,fragment", [
    (dict(actions=("Kxx",)), "actions"), (dict(actions=("Kpz",)), "bounds needed"),
    (dict(bounds={"Km1": (1e6, 1e5)}), "Km1"), (dict(weights=(1, 2)), "weights"),
    (dict(speed_kmh=-3), "speed_kmh"), (dict(motor="hub"), "motor"),
])
def test_bad_env_kwargs(kw, fragment):
    with pytest.raises(ValueError, match=fragment):
        MotorSuspensionEnv(**{**FAST, **kw})


def test_evaluate_matches_env():
    env = make()
    env.reset(options={"irregularity_seed": 9})
    action = env.unwrapped.action_of({"Km1": 2e6, "Km2": 5e5, "Cm1": 300.0, "Cm2": 50.0})
    _, reward, *_, info = env.step(action)
    ev = evaluate(info["design"], seed=9, **FAST)
    assert reward == -ev.objective
    assert ev.sigmas[0] == pytest.approx(ev.metrics["motor1_z_acc_rms"] / ev.baseline["motor1_z_acc_rms"])


_prop_env = MotorSuspensionEnv(duration=0.1, discard=0.0, engine="newmark")
_prop_env.reset(seed=0)


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(st.floats(min_value=-5, max_value=5, allow_nan=False), min_size=4, max_size=4))
def test_random_actions_never_crash(action):
    _, reward, terminated, truncated, info = _prop_env.step(np.array(action, dtype=np.float32))
    assert math.isfinite(reward) and (terminated or truncated)
    assert _prop_env.observation_space.contains(_prop_env._obs)


def test_default_engine_is_exudyn_and_agrees():
    """The env runs on Exudyn unless told otherwise; its reward matches the Newmark engine's to
    the engines' agreement with Exudyn's native (geometrically exact) connectors, 3e-5 (their
    O(pitch^2) difference to the small-angle model; docs/exudyn.md)."""
    kw = dict(duration=0.3, discard=0.05)
    a = MotorSuspensionEnv(**kw)
    assert a.conditions.engine == "exudyn"
    b = MotorSuspensionEnv(engine="newmark", **kw)
    action = np.array([0.2, -0.4, 0.1, 0.3], dtype=np.float32)
    rewards = []
    for env in (a, b):
        env.reset(options={"irregularity_seed": 4})
        rewards.append(env.step(action)[1])
    assert rewards[0] == pytest.approx(rewards[1], rel=3e-5)
    assert rewards[0] != rewards[1]                 # two engines, not one result twice


def test_env_conditions_beyond_the_paper():
    """FRA spectra, the amplitude scale, the flexible car body and a polygonised wheel as design
    conditions: the observation's track quality follows the spectrum and the scale, and the
    objective is finite (spectral engine: fast, noise-free)."""
    from mbs.excitation.irregularity import band_rms
    env = gym.make("MotorSuspension-v0", engine="spectral", irregularity="fra-5", all_metrics=True,
                   irregularity_scale=0.5, carbody="flexible", wheel_polygons=((1, 20, 3e-5),))
    obs, _ = env.reset(seed=0)
    assert obs[1] == pytest.approx(0.5e3 * band_rms("fra-5", (1.0, 80.0)), rel=1e-6)
    assert env.observation_space.contains(obs)
    _, reward, terminated, _, info = env.step(np.zeros(4, dtype=np.float32))
    assert terminated and np.isfinite(reward)
    rigid = gym.make("MotorSuspension-v0", engine="spectral", irregularity="fra-5", all_metrics=True,
                     irregularity_scale=0.5, wheel_polygons=((1, 20, 3e-5),))
    rigid.reset(seed=0)
    info_rigid = rigid.step(np.zeros(4, dtype=np.float32))[4]
    flex, rig = info["metrics"]["carbody_z_acc_rms"], info_rigid["metrics"]["carbody_z_acc_rms"]
    assert flex > 1.05 * rig           # the bending adds to the centre (docs/validation.md)


def test_contextual_mode_keeps_one_spectrum_unless_asked():
    # the observation's track quality must not change with the drawn speed (3.39 mm = German
    # high over 1-80 m at every speed); "by-speed" restores the paper's switch at 250 km/h
    def qualities(**kw):
        env = MotorSuspensionEnv(engine="spectral", speed_range=(200.0, 300.0), speed_step=50.0, **kw)
        seen = {}
        for seed in range(20):
            obs, _ = env.reset(seed=seed)
            seen[round(float(obs[0]) * 350.0)] = round(float(obs[1]), 2)
        return seen
    assert set(qualities().values()) == {3.39}
    assert set(qualities(irregularity="german-low").values()) == {2.07}
    by_speed = qualities(irregularity="by-speed")
    assert by_speed[200] == 3.39 and by_speed[300] == 2.07


def test_step_after_terminated_warns():
    env = MotorSuspensionEnv(engine="spectral")
    env.reset(seed=0)
    _, _, terminated, _, _ = env.step(np.zeros(4, dtype=np.float32))
    assert terminated
    with pytest.warns(UserWarning, match="call reset"):
        env.step(np.zeros(4, dtype=np.float32))
    env.reset(seed=1)
    import warnings
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        env.step(np.zeros(4, dtype=np.float32))


def test_bogus_engines_and_malformed_actions_are_refused():
    from mbs import ParameterError
    with pytest.raises(ParameterError, match="engine must be one of"):
        MotorSuspensionEnv(engine="bogus")
    with pytest.raises(ParameterError, match="each parameter once"):
        MotorSuspensionEnv(engine="spectral", actions=("Km1", "Km1"))
    env = MotorSuspensionEnv(engine="spectral")
    env.reset(seed=0)
    for action, fragment in ((np.full(4, 0.5 + 0.5j), "real numbers"),
                             (np.zeros((2, 2)), r"shape \(4,\)"),
                             (np.array(["0"] * 4), "real numbers")):
        with pytest.raises(ValueError, match=fragment):
            env.step(action)
    assert env.design_of(np.zeros((1, 4)))[0] == env.design_of(np.zeros(4))[0]   # a row is fine


def test_spectral_baseline_is_computed_once_for_all_realisations(monkeypatch):
    """The spectral engine ignores the realisation, so a new irregularity seed per episode must
    not compute the Table 1 baseline again (it used to, halving the env's rate)."""
    from envs import evaluation as ms
    from mbs.util.cache import BoundedCache
    monkeypatch.setattr(ms, "_BASELINES", BoundedCache(ms.BASELINES_KEPT))
    table1_runs = []
    real = ms.simulate

    def counting(sc, *a, **kw):
        if sc.params == Parameters():
            table1_runs.append(sc.seed)
        return real(sc, *a, **kw)

    monkeypatch.setattr(ms, "simulate", counting)
    env = MotorSuspensionEnv(engine="spectral")
    seeds, rewards = set(), []
    for _ in range(4):
        seeds.add(env.reset()[1]["irregularity_seed"])
        rewards.append(env.step(np.array([0.3, -0.2, 0.5, -0.7], dtype=np.float32))[1])
    assert len(seeds) == 4 and len(table1_runs) == 1
    assert len(set(rewards)) == 1          # noise-free: the same design scores the same
    # the premise of the shared entry: the spectral result does not depend on the seed ...
    cond = DesignConditions(engine="spectral")
    m = [simulate(cond.base_scenario(s), engine="spectral", progress=False).metrics() for s in (1, 2)]
    assert m[0]["motor1_z_acc_rms"] == m[1]["motor1_z_acc_rms"]
    # ... and a time-domain engine keeps one baseline per realisation
    td = DesignConditions(engine="newmark")
    assert ms.baseline_key(td, 1) != ms.baseline_key(td, 2)
    assert ms.baseline_key(cond, 1) == ms.baseline_key(cond, 2)


def test_package_version_is_read_once_per_process(monkeypatch):
    """importlib.metadata parses the distribution's METADATA on every call: an env step must not
    ask for it (it did twice per spectral step, through the receptance cache key)."""
    import importlib.metadata
    from mbs.util import kernel_cache
    calls = []
    real = importlib.metadata.version

    def counting(name):
        calls.append(name)
        return real(name)

    env = MotorSuspensionEnv(engine="spectral")
    env.reset(seed=0)
    clear = getattr(kernel_cache.package_version, "cache_clear", lambda: None)
    clear()                                 # the first call after this one reads it
    monkeypatch.setattr(importlib.metadata, "version", counting)
    try:
        for _ in range(3):
            env.reset()
            env.step(env.action_space.sample())
        assert calls.count("mbs-rail-motor") <= 1
        assert kernel_cache.package_version() == kernel_cache.package_version()
    finally:
        clear()


def test_stable_baselines3_check_env_passes():
    """The env as the SB3 agents of the studies get it (the rl extra): SB3's own checker."""
    pytest.importorskip("stable_baselines3")
    from stable_baselines3.common.env_checker import check_env as sb3_check_env
    sb3_check_env(MotorSuspensionEnv(engine="spectral"), warn=True)


def test_spectral_env_computes_what_its_objective_needs_by_default():
    """The default info holds the objective's keys and says so; all_metrics=True gives every
    output with the same objective (issue 30, item 1)."""
    action = np.array([0.3, -0.2, 0.5, -0.7], dtype=np.float32)
    infos = {}
    for flag in (False, True):
        env = MotorSuspensionEnv(engine="spectral", **({"all_metrics": True} if flag else {}))
        env.reset(seed=0)
        infos[flag] = env.step(action)[4]
    slim, full = infos[False], infos[True]
    assert slim["all_metrics"] is False and full["all_metrics"] is True
    assert set(slim["metrics"]) < set(full["metrics"]) and len(slim["metrics"]) < 10
    assert set(slim["baseline"]) == set(slim["metrics"])             # slim for vector envs
    assert len(full["baseline"]) > 50
    assert slim["objective"] == pytest.approx(full["objective"], rel=1e-9)


def test_context_can_be_chosen_at_reset():
    """reset(options={"speed_kmh": v, "irregularity": cls}) evaluates a policy at a chosen
    context (issue 31, item 5): the observation and the reward are those of the fixed-condition
    env at that context; bad values are one clear error; the next plain reset draws again."""
    action = np.array([0.1, 0.2, -0.3, 0.4], dtype=np.float32)
    env = MotorSuspensionEnv(engine="spectral", speed_range=(200.0, 300.0))
    obs, _ = env.reset(seed=1, options={"speed_kmh": 280.0, "irregularity": "fra-6"})
    reward, info = env.step(action)[1::3]
    fixed = MotorSuspensionEnv(engine="spectral", speed_kmh=280.0, irregularity="fra-6")
    obs_f, _ = fixed.reset(seed=1)
    assert np.array_equal(obs, obs_f) and info["speed_kmh"] == 280.0
    assert reward == pytest.approx(fixed.step(action)[1], rel=1e-12)
    with pytest.raises(ParameterError, match="speed_kmh"):
        env.reset(options={"speed_kmh": "fast"})
    with pytest.raises(ParameterError, match="irregularity"):
        env.reset(options={"irregularity": "bumpy"})
    speeds = {env.reset()[0][0] for _ in range(12)}
    assert len(speeds) > 1                                  # drawn again


def test_rgb_array_render_draws_the_design():
    """render_mode="rgb_array" (issue 31, item 7): an image of the side view whose motors sit
    lower for soft hangers; Gymnasium's checker accepts the mode; a bad mode is refused."""
    from gymnasium.utils.env_checker import check_env
    env = MotorSuspensionEnv(engine="spectral", render_mode="rgb_array")
    check_env(env, skip_render_check=False)
    env.reset(seed=0)
    env.step(np.zeros(4, dtype=np.float32))
    img = env.render()
    assert img.dtype == np.uint8 and img.ndim == 3 and img.shape[2] == 3 and img.shape[1] >= 1200
    green = np.all(np.abs(img.astype(int) - [89, 191, 111]) < 30, axis=-1)
    assert green.sum() > 4 * 150                            # the four motors
    assert MotorSuspensionEnv(engine="spectral").render() is None
    with pytest.raises(ParameterError, match="render_mode"):
        MotorSuspensionEnv(engine="spectral", render_mode="human")


def test_the_docstring_frames_the_env_and_its_suggested_wrapper_works():
    """The env says it is a one-step bandit with CMA-ES as the recommended optimiser, and the
    log reward it suggests runs as written (issue 31, item 6)."""
    import math
    from gymnasium.wrappers import TransformReward
    doc = MotorSuspensionEnv.__doc__
    assert "one-step (contextual) bandit" in doc and "CMA-ES" in doc
    env = TransformReward(MotorSuspensionEnv(engine="spectral"), lambda r: -math.log(-r))
    env.reset(seed=0)
    _, r, _, _, info = env.step(np.zeros(4, dtype=np.float32))
    assert r == pytest.approx(-math.log(info["objective"] + info["penalty"]), rel=1e-12)
