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
