"""A short CMA-ES search with the fast engine beats the Table 1 design."""
import json

from studies.design_search import search, write_outputs


def test_short_cma_search_beats_table1(tmp_path):
    env_kwargs = {"duration": 0.6, "discard": 0.1, "engine": "newmark"}
    res = search(["cma", "random"], budget=16, env_kwargs=env_kwargs, seed=3, sweep_points=3,
                 progress=False)
    table1 = res["table1"]["objective"]
    assert abs(table1 - 3.0) < 1e-5  # Table 1 is its own reference: sigma = 1
    cma = res["agents"]["cma"]
    assert cma["evaluations"] == 16 and cma["best_objective"] < table1
    assert cma["curve"] == sorted(cma["curve"], reverse=True)
    write_outputs(res, tmp_path)
    saved = json.loads((tmp_path / "results.json").read_text())
    assert saved["agents"]["cma"]["best_design"] == cma["best_design"]
    assert (tmp_path / "convergence.png").stat().st_size > 5000
    assert "Table 1" in (tmp_path / "summary.md").read_text()


def test_sb3_agents_run_on_one_step_env():
    """The optional RL agents (extra 'rl': stable-baselines3) spend exactly the budget."""
    import pytest
    pytest.importorskip("stable_baselines3")
    env_kwargs = {"duration": 0.2, "discard": 0.05, "engine": "newmark"}
    res = search(["ppo"], budget=16, env_kwargs=env_kwargs, seed=1, sweep_points=0, progress=False)
    ppo = res["agents"]["ppo"]
    assert ppo["evaluations"] == 16 and ppo["failed"] == 0
    assert ppo["best_objective"] <= max(h["objective"] for h in ppo["history"])


def _count_simulations(monkeypatch):
    """Counts every env step that simulates (in this process: vector envs made in-process)."""
    from envs.motor_suspension import MotorSuspensionEnv
    calls = []
    real = MotorSuspensionEnv.step

    def step(self, action):
        calls.append(1)
        return real(self, action)

    monkeypatch.setattr(MotorSuspensionEnv, "step", step)
    return calls


SPECTRAL = {"engine": "spectral"}


def test_every_agent_spends_exactly_its_budget(monkeypatch):
    """PPO collects whole rollouts (n_steps = 8 here: 24 steps for a budget of 20 before the
    stop); CMA-ES and random search pad the last vector batch. None may simulate more."""
    import gymnasium as gym
    import pytest
    pytest.importorskip("stable_baselines3")
    from stable_baselines3.common import vec_env
    # the same vector envs, in this process, so that every simulation is counted
    monkeypatch.setattr(gym.vector, "AsyncVectorEnv", gym.vector.SyncVectorEnv)
    monkeypatch.setattr(vec_env, "SubprocVecEnv", vec_env.DummyVecEnv)
    calls = _count_simulations(monkeypatch)
    for agents, budget, workers in ((["ppo"], 20, 1), (["sac"], 13, 1), (["ppo", "sac"], 11, 2),
                                    (["cma", "random"], 11, 2)):
        calls.clear()
        res = search(agents, budget=budget, env_kwargs=SPECTRAL, seed=1, workers=workers,
                     sweep_points=0, progress=False)
        assert len(calls) == 1 + budget * len(agents), (agents, budget, workers)    # + Table 1
        for a in agents:
            r = res["agents"][a]
            assert r["evaluations"] == budget and r["failed"] == 0
            assert r["envs"] == workers
            assert len(r["curve"]) == budget


def test_sb3_agents_run_on_subprocess_vector_env_with_workers():
    import pytest
    pytest.importorskip("stable_baselines3")
    res = search(["ppo"], budget=9, env_kwargs=SPECTRAL, seed=2, workers=2, sweep_points=0,
                 progress=False)
    ppo = res["agents"]["ppo"]
    assert (ppo["vector_env"], ppo["envs"]) == ("SubprocVecEnv", 2)
    assert ppo["evaluations"] == 9 and ppo["failed"] == 0
    assert len({h["design"]["Km1"] for h in ppo["history"]}) > 1     # a policy that explores


def test_quick_mode_sets_defaults_that_explicit_options_override(tmp_path, capsys):
    import argparse
    from studies.design_search import QUICK, main
    from studies.report import parse_with_quick

    def parser():
        ap = argparse.ArgumentParser()
        ap.add_argument("--budget", type=int, default=60)
        ap.add_argument("--engine", default="exudyn")
        return ap

    assert vars(parse_with_quick(parser(), [], {"budget": 4})) == {"budget": 60, "engine": "exudyn", "quick": False}
    assert vars(parse_with_quick(parser(), ["--quick"], {"budget": 4})) == {"budget": 4, "engine": "exudyn", "quick": True}
    assert parse_with_quick(parser(), ["--quick", "--budget", "7"], {"budget": 4}).budget == 7
    main(["--quick", "--agents", "cma", "--budget", "12", "--out", str(tmp_path)])
    # the summary states its conditions, units and bound flags (issue 27, item 9)
    summary = (tmp_path / "summary.md").read_text()
    assert "Conditions: spectral engine, 250 km/h" in summary and "Wall time" in summary
    assert "Km1 [N/m]" in summary and "Cm2 [N s/m]" in summary and "(lower) or (upper)" in summary
    res = json.loads((tmp_path / "results.json").read_text())
    assert res["env"]["engine"] == QUICK["engine"] == "spectral"
    assert res["agents"]["cma"]["evaluations"] == 12
    assert res["sweep_best"]["points"] == QUICK["sweep_points"] * 4
    assert "One evaluation took" in capsys.readouterr().err          # the time estimate


def test_rl_studies_run_torch_on_one_thread():
    """torch's default intra-op threads spin against the env's simulations on a shared machine
    (PPO's updates 17-20x slower on 2 threads than on 1): the studies' SB3 runs on one."""
    import pytest
    torch = pytest.importorskip("torch")
    pytest.importorskip("stable_baselines3")
    from studies import rl
    before = torch.get_num_threads()
    try:
        torch.set_num_threads(2)
        assert rl.sb3().PPO is not None and torch.get_num_threads() == 1
    finally:
        torch.set_num_threads(before)
