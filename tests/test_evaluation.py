"""envs.evaluation: the conditions as a Scenario template (issue 40, item 3). Any Scenario (a
slab base, a tread, a preset's parameters) is the template, the design overrides its
parameters, and the result is simulate's on that scenario."""
import warnings

import numpy as np
import pytest

import envs
from envs import evaluation
from envs.motor_suspension import MotorSuspensionEnv
from mbs import ParameterError, Scenario, simulate

DESIGN = {"Km1": 2e6, "Km2": 5e5, "Cm1": 300.0, "Cm2": 50.0}


def _same_metrics(got: dict, want: dict):
    assert set(got) == set(want)
    for k, v in want.items():
        if v is None or got[k] is None:
            assert got[k] is v, k
        else:
            np.testing.assert_allclose(got[k], v, rtol=1e-12, atol=0, err_msg=k)


@pytest.mark.parametrize("scenario", [
    Scenario(track="slab", slab_base="elastic", tread="conical"),
    pytest.param("ice3-coach", id="preset"),
])
def test_evaluate_on_a_scenario_gives_simulate_metrics(scenario):
    if isinstance(scenario, str):
        from mbs.physics.paramfiles import load
        scenario = Scenario(params=load(scenario).params, speed_kmh=300.0)
    ev = envs.evaluate(DESIGN, scenario=scenario, engine="spectral", all_metrics=True)
    sc = scenario.replace(params=scenario.params.replace(**DESIGN))
    _same_metrics(ev.metrics, simulate(sc, engine="spectral", progress=False).metrics())
    # the baseline is the template's own design (its hangers), not Table 1's
    _same_metrics(ev.baseline, simulate(scenario, engine="spectral", progress=False).metrics())
    assert ev.inputs["params"] == sc.inputs()["params"]


def test_the_flat_conditions_are_the_template_they_build():
    """evaluate(**flat keywords) and the deprecated DesignConditions are the Scenario template
    of the same fields: the same numbers through every spelling."""
    flat = dict(engine="spectral", speed_kmh=200.0, irregularity="fra-6", params=(("Kpz", 3e5),))
    cond = evaluation.conditions_of(**flat)
    assert isinstance(cond, envs.Conditions) and cond.params == (("Kpz", 3e5),)
    assert cond.template.duration == 5.0 and cond.template.discard == 0.5 and cond.speed_kmh == 200.0
    with pytest.warns(DeprecationWarning, match="DesignConditions is deprecated"):
        legacy = envs.DesignConditions(**flat)
    assert legacy.conditions() == cond and legacy.scenario(DESIGN, 3) == cond.scenario(DESIGN, 3)
    a = envs.evaluate(DESIGN, **flat)
    b = envs.evaluate(DESIGN, conditions=legacy)
    c = envs.evaluate(DESIGN, scenario=cond.template, engine="spectral")
    assert a.total == b.total == c.total and a.metrics == c.metrics


def test_the_env_takes_a_scenario():
    sc = Scenario(track="slab", slab_base="elastic", tread="conical", speed_kmh=280.0)
    env = MotorSuspensionEnv(scenario=sc, engine="spectral", params={"Kpz": 3e5})
    assert env.conditions.template.slab_base == "elastic" and env.conditions.params == (("Kpz", 3e5),)
    obs, info = env.reset(seed=0)
    assert obs[0] == pytest.approx(280.0 / 350.0)
    action = env.action_of(DESIGN)
    _, reward, _, _, info = env.step(action)
    base = sc.replace(params=sc.params.replace(Kpz=3e5))
    assert reward == -envs.evaluate(info["design"], scenario=base, engine="spectral").total
    # the contextual mode replaces the template's speed and keeps one spectrum
    ctx = MotorSuspensionEnv(scenario=sc, engine="spectral", speed_range=(200.0, 300.0), speed_step=50.0)
    assert ctx.conditions.speed_kmh == 200.0 and ctx.conditions.irregularity == "german-high"
    assert len({float(ctx.reset(seed=s)[0][0]) for s in range(12)}) > 1     # drawn per episode


def test_a_scenario_takes_only_the_evaluation_settings_beside_it():
    sc = Scenario()
    with pytest.raises(ParameterError, match="speed_kmh: with scenario= set them on the Scenario"):
        envs.evaluate(DESIGN, scenario=sc, engine="spectral", speed_kmh=200.0)
    with pytest.raises(ParameterError, match="conditions= or scenario="):
        envs.evaluate(DESIGN, scenario=sc, conditions=envs.Conditions(sc, engine="spectral"))
    with pytest.raises(ParameterError, match="preset and params_file"):
        MotorSuspensionEnv(scenario=sc, engine="spectral", preset="ice3-coach")
    with pytest.raises(ParameterError, match="must be an mbs.Scenario"):
        envs.Conditions("slab")
    with pytest.raises(ParameterError, match="engine must be one of"):
        envs.Conditions(sc, engine="bogus")


def test_baselines_are_keyed_on_the_template():
    """One baseline per template and engine, shared by every realisation on a seed-free engine;
    a different template (here a tread) is a different baseline."""
    spectral = envs.Conditions(Scenario(), engine="spectral")
    assert evaluation.baseline_key(spectral, 1) == evaluation.baseline_key(spectral, 2)
    newmark = envs.Conditions(Scenario(), engine="newmark")
    assert evaluation.baseline_key(newmark, 1) != evaluation.baseline_key(newmark, 2)
    conical = envs.Conditions(Scenario(tread="conical"), engine="spectral")
    assert evaluation.baseline_key(conical, 1) != evaluation.baseline_key(spectral, 1)
    # the design space does not change the reference design
    elastomer = envs.Conditions(Scenario(), engine="spectral", mount="elastomer")
    assert evaluation.baseline_key(elastomer, 1) == evaluation.baseline_key(spectral, 1)


def test_the_env_does_not_use_the_deprecated_front():
    with warnings.catch_warnings():
        warnings.simplefilter("error", DeprecationWarning)
        env = MotorSuspensionEnv(engine="spectral", speed_range=(200.0, 250.0))
        env.reset(seed=0)
        env.step(np.zeros(4, dtype=np.float32))
        envs.evaluate(DESIGN, engine="spectral")


def test_a_measured_profile_is_the_realisation(tmp_path):
    """The env on a measured profile (impossible before: the conditions had no profile field):
    the profile is the realisation, so every episode sees it and shares one baseline, and the
    observation's track quality is its RMS over its band."""
    from mbs.cli import main
    f = tmp_path / "irr.csv"
    assert main(["irregularity", "--spectrum", "german-low", "--seed", "4", "--start", "-30",
                 "--length", "120", "--dx", "0.05", "--output", str(f)]) == 0
    sc = Scenario(profile=str(f), track="rigid", duration=0.3, discard=0.05)
    env = MotorSuspensionEnv(scenario=sc, engine="newmark")
    rewards = []
    for seed in (1, 2):
        obs, _ = env.reset(seed=seed)
        _, reward, _, _, info = env.step(env.action_of(DESIGN))
        rewards.append(reward)
    assert rewards[0] == rewards[1] and env.conditions.seed_free
    assert obs[1] == pytest.approx(1e3 * sc.placed_profile().band_rms(sc.wavelengths), rel=1e-6)
    direct = simulate(sc.replace(params=sc.params.replace(**DESIGN)), engine="newmark", progress=False)
    ev = envs.evaluate(DESIGN, seed=7, scenario=sc, engine="newmark")
    assert ev.seed == 0 and ev.metrics == direct.metrics()
    assert -envs.evaluate(info["design"], seed=7, scenario=sc, engine="newmark").total == rewards[0]
