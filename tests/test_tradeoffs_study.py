"""studies.tradeoffs: its design spaces map through mbs.physics.mounts (one definition), the
scenario set is a +-20 % Latin hypercube, a --quick run marks every file it writes, and
results.json reads back through the typed schema (studies.tradeoffs.schema)."""
import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest

from mbs import Parameters
from mbs.physics import mounts
from studies.tradeoffs import cli, common, hysteretic, robust, viscous
from studies.tradeoffs.markdown import report
from studies.tradeoffs.schema import Results, SchemaError

DOCS = Path(__file__).resolve().parents[1] / "docs" / "tradeoffs"


def test_study_spaces_map_as_the_mounts_module_does():
    p = Parameters().replace(Jm=15.0, L1=0.33)
    X = np.array([[6e5, 4e5, 0.2, 0.1, 300.0, 50.0], [2e6, 1e6, 0.05, 0.3, 10.0, 1e4]])
    space = common.Space("hydraulic", damper_cost=0.01)
    phys = space.physical(X, p)
    for row, x in zip(phys, X):
        ref, _ = mounts.to_parameters("hydraulic", space.design(x), p)
        assert row == pytest.approx([ref[s] for s in common.SYMBOLS], rel=1e-12)
    assert space.cost(X) == pytest.approx(0.01 * (X[:, 4] + X[:, 5]) / 1e3)
    assert np.allclose(space.to_values(space.to_unit(X)), X)


def test_scenario_set_is_a_latin_hypercube_of_plus_minus_20_percent():
    sc = robust.scenario_set(2, seed=0)
    assert len(sc) == 2 * len(common.SPEEDS) * len(common.ROBUST_SPECTRA)
    f = np.array([[s.factors[k] for k in common.PERTURBED] for s in sc])
    assert f.min() >= 0.8 and f.max() <= 1.2
    # Latin: each factor's values fall one per stratum of width 0.4 / n
    strata = np.floor((f - 0.8) / 0.4 * len(sc)).astype(int)
    for j in range(f.shape[1]):
        assert sorted(strata[:, j]) == list(range(len(sc)))
    assert {(s.speed, s.spectrum) for s in sc} == {(v, x) for v in common.SPEEDS for x in common.ROBUST_SPECTRA}


def test_quick_run_marks_every_file(tmp_path, monkeypatch):
    tiny = dataclasses.replace(cli.config(True), pop=8, gens=2, cma=16, grid=3, sens=3, robust_per_combo=1,
                               robust_budget=8, check_per_combo=1, hyst_n=12)
    monkeypatch.setattr(cli, "config", lambda quick: tiny)
    monkeypatch.setattr(common, "SPEEDS", (250.0,))
    monkeypatch.setattr(common, "ROBUST_SPECTRA", ("german-low",))
    # every scenario on Table 1's parameters: one vehicle's receptances serve all of them (the
    # hypercube itself is the test above; this one is about what the files say)
    monkeypatch.setattr(common, "SPREAD", 0.0)
    tags = {}       # the plots' title prefix (drawing them is the study's job, not this test's)
    for module, name in ((viscous, "plot_pareto"), (viscous, "plot_landscape"), (viscous, "plot_sensitivity"),
                         (robust, "plot_robust"), (hysteretic, "plot_hysteretic")):
        monkeypatch.setattr(module, name, lambda *a, _n=name, **k: tags.__setitem__(_n, a[-1]))
    cli.main(["--quick", "--out", str(tmp_path), "--no-time-domain"])
    md = (tmp_path / "recommended.md").read_text()
    assert md.startswith("> **QUICK RUN")
    text = (tmp_path / "results.json").read_text()
    res = Results.from_dict(json.loads(text))
    assert res.quick is True and res.note.startswith("QUICK RUN")
    # what the run wrote reads back to the same file and the same report
    assert res.dumps() == text and report(res) == md
    assert res.config == tiny and list(res.speeds) == ["250"] and res.time_domain == []
    assert len(tags) == 5 and all(t.startswith("QUICK RUN") for t in tags.values())
    # both baselines side by side in every design space's table
    for m in common.SPACES:
        assert f"Design space `{m}`" in md
    assert md.count("gain vs T1 | gain vs rubber") == 3


def test_damper_first_start_keeps_the_viscous_damping_in_the_damper():
    p = Parameters()
    phys = {"Km1": 8.6e5, "Km2": 4.8e5, "Cm1": 2.1e3, "Cm2": 1.7e3}
    space = common.Space("hydraulic")
    for damper_first in (False, True):
        d = space.from_physical(phys, p, damper_first=damper_first)
        row = space.physical(np.array([[d[k] for k in space.vars]]), p)[0]
        # exact where the damper takes the rest; within the damper's lower bound where rubber does
        tol = 1e-9 if damper_first else mounts.BOUNDS["Ch1"][0]
        assert row == pytest.approx([phys[s] for s in common.SYMBOLS], rel=1e-9, abs=tol)
        if damper_first:
            assert d["eta1"] == d["eta2"] == mounts.BOUNDS["eta1"][0]
            assert d["Ch1"] > 1.5e3 and d["Ch2"] > 1.2e3
        else:
            assert d["eta1"] > 0.25 and d["Ch1"] == mounts.BOUNDS["Ch1"][0]


class _Bowl:
    """A stand-in scenario set: two scenarios, total = squared distance to a point (unit cube)."""

    def __init__(self, space, centre):
        self.space, self.centre = space, np.asarray(centre)

    def totals(self, space, X, obj, which=None):
        d = ((space.to_unit(X) - self.centre) ** 2).sum(axis=1)
        T = np.vstack([d, 1.1 * d])
        return T, T, np.ones_like(T, dtype=bool)


def test_multistart_robust_search_keeps_the_best_of_its_runs_and_never_loses_a_start():
    space = common.Space("viscous")
    centre = [0.3, 0.6, 0.4, 0.7]
    good = dict(zip(space.vars, space.to_values(np.array([[0.32, 0.58, 0.41, 0.69]]))[0]))
    far = dict(zip(space.vars, space.to_values(np.array([[0.9, 0.1, 0.9, 0.1]]))[0]))
    starts = [("far", far), ("good", good), ("far too", far)]
    ro = robust.robust_optimum(_Bowl(space, centre), space, None, starts, budget=32, n_starts=2, seed=0)
    assert [r.start for r in ro.search.runs] == ["good", "far"]           # the best starts, in order
    assert ro.robust == min(r.robust for r in ro.search.runs)
    assert ro.robust <= min(s.robust for s in ro.search.starts)
    assert len(ro.search.starts) == 3 and ro.search.evaluations == 2 * 32 + 3
    assert ro.search.from_start == "good"


def test_published_results_round_trip_through_the_schema():
    """docs/tradeoffs/results.json (written before the schema) reads into the typed results,
    writes back byte for byte, and gives the published recommended.md."""
    text = (DOCS / "results.json").read_text()
    res = Results.from_dict(json.loads(text))
    assert Results.from_dict(res.to_dict()) == res
    assert res.dumps() == text
    assert report(res) == (DOCS / "recommended.md").read_text()
    # typed all the way down: the readers' fields, not string paths
    rec = res.speeds["250"].recommended["hydraulic"]
    assert rec.mount.technology == "hydraulic" and rec.mount.Ch1 == rec.design["Ch1"]
    assert res.robust.per_space["viscous"].nominal["250"].own_speed.totals
    assert res.sensitivity_250["Km1"].del_ and res.time_domain[0].seed == 3


def _broken(edit):
    data = json.loads((DOCS / "results.json").read_text())
    edit(data)
    with pytest.raises(SchemaError) as e:
        Results.from_dict(data)
    return str(e.value)


def test_malformed_or_old_results_name_the_field():
    def drop(d):
        del d["speeds"]["250"]["recommended"]["viscous"]["objective"]
    assert "speeds['250'].recommended['viscous'].objective: missing field 'objective'" in _broken(drop)

    def retype(d):
        d["robust"]["per_space"]["elastomer"]["robust_spread"]["totals"][2] = "0.9"
    assert "robust.per_space['elastomer'].robust_spread.totals[2]: expected float" in _broken(retype)

    def rename(d):      # a file of another layout: an unknown key is refused, not dropped
        d["robust"]["per_space"]["viscous"]["robust_stats"] = d["robust"]["per_space"]["viscous"].pop("robust_spread")
    msg = _broken(rename)
    assert "robust.per_space['viscous']" in msg and "robust_stats" in msg

    def no_bool(d):
        d["speeds"]["200"]["baselines"]["rubber"]["feasible"] = 1
    assert "speeds['200'].baselines.rubber.feasible: expected bool" in _broken(no_bool)


def test_results_load_names_the_file(tmp_path):
    path = tmp_path / "results.json"
    path.write_text(json.dumps({"quick": True}))
    with pytest.raises(SchemaError, match=r"results.json: results: note: missing field 'note'"):
        Results.load(str(path))


def test_the_old_module_still_serves_its_names():
    import importlib
    import sys
    sys.modules.pop("studies.suspension_tradeoffs", None)
    with pytest.warns(DeprecationWarning, match="studies.tradeoffs"):
        old = importlib.import_module("studies.suspension_tradeoffs")
    assert old.main is cli.main and old.Space is common.Space and old.scenario_set is robust.scenario_set
    assert all(hasattr(old, n) for n in old.__all__)


def test_hysteretic_rerun_searches_and_scores_the_rubber_as_rubber(tmp_path, monkeypatch):
    """The rerun (nominal.constrained_optimum with a hysteretic evaluator) scores its designs as
    envs.evaluate does with a hysteretic template (a path written apart from the study's batch),
    not as the viscous stand-in; its files read back and say what they left out."""
    import envs
    from studies.tradeoffs import rubber
    from studies.tradeoffs.schema import RubberResults
    tiny = dataclasses.replace(cli.config(True), cma=16)
    monkeypatch.setattr(cli, "config", lambda quick: tiny)
    monkeypatch.setattr(rubber, "plot", lambda path, res, tag="": open(path, "wb").close())
    res = rubber.main(["--speeds", "250", "--out", str(tmp_path)])
    r = res.speeds["250"]
    for name in rubber.RUBBER_SPACES:
        best = r.optima[name]["hysteretic"]["hysteretic"]
        assert best.mount.mount_model == "hysteretic" and best.physical["eta1"] == best.design["eta1"]
        e = envs.evaluate(best.design, engine="spectral", speed_kmh=250.0, mount=name,
                          mount_model="hysteretic", objective=common.MOTOR_OBJECTIVE,
                          constraints=common.CONSTRAINTS, constraint_penalty=common.PENALTY,
                          damper_cost=common.DAMPER_COST if name == "hydraulic" else 0.0)
        assert e.inputs["mount"]["mount_model"] == "hysteretic"
        assert best.objective == pytest.approx(e.objective, rel=1e-9)
        assert best.total == pytest.approx(e.total, rel=1e-9)
        # the rubber baseline under the hysteretic model is the env's reference
        assert r.rubber["hysteretic"].objective == pytest.approx(e.references["rubber"], rel=1e-9)
        # the same design under the viscous stand-in is another number: the model moves it
        visc = r.optima[name]["hysteretic"]["viscous"]
        assert visc.design == best.design and visc.mount.mount_model is None
        assert abs(visc.objective / best.objective - 1.0) > 1e-3
    assert r.optima["elastomer"]["viscous"]["viscous"].mount.mount_model is None
    # Table 1 has no loss factor: it normalises both models alike
    assert all(r.table1["hysteretic"][k] == pytest.approx(x, rel=1e-9) for k, x in r.table1["viscous"].items())
    text = (tmp_path / "results.json").read_text()
    assert RubberResults.from_dict(json.loads(text)).dumps() == text
    assert res.budget == 16 and any("speeds 250 km/h of the study's" in x for x in res.reductions)
    md = (tmp_path / "optima.md").read_text()
    assert rubber.report(res) == md and "| hydraulic | 250 km/h | hysteretic |" in md
