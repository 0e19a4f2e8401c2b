"""The engine registry (issue 40, item 2): engines by name, one run path, third-party engines
through the ``mbs.engines`` entry-point group."""
import importlib.metadata
import warnings

import numpy as np
import pytest

from mbs import ParameterError, Scenario, engines, simulate
from mbs.engines import registry

SHORT = Scenario(duration=0.2)


@pytest.fixture
def fresh_registry(monkeypatch):
    """A registry with nothing added, whose entry points are read again; restored after."""
    monkeypatch.setattr(registry, "_added", {})
    monkeypatch.setattr(registry, "_discovered", False)
    yield registry


def test_an_engine_under_another_name_gives_the_same_result_bit_for_bit(fresh_registry):
    engines.register("mine", engines.get("newmark"))
    assert "mine" in engines.names()
    ref = simulate(SHORT, "newmark", progress=False)
    res = simulate(SHORT, "mine", progress=False)
    for name in ("t", "x", "v", "a", "P", "zr", "zv"):
        assert np.array_equal(getattr(ref, name), getattr(res, name)), name
    assert res.metrics() == ref.metrics()


def test_names_and_unknown_engines(fresh_registry):
    assert engines.names()[:3] == ("newmark", "exudyn", "spectral")
    with pytest.raises(ParameterError, match=r"engine must be one of \('newmark', 'exudyn', "
                                             r"'spectral'\), got 'bogus'"):
        engines.get("bogus")
    with pytest.raises(ParameterError, match="engine must be one of"):
        simulate(SHORT, "bogus")
    with pytest.raises(ParameterError, match="built in"):
        engines.register("newmark", engines.get("spectral"))
    engines.register("mine", engines.get("newmark"))
    with pytest.raises(ParameterError, match="already registered"):
        engines.register("mine", engines.get("newmark"))
    engines.register("mine", engines.get("spectral"), replace=True)
    engines.unregister("mine")
    assert "mine" not in engines.names()
    with pytest.raises(ParameterError, match="lacks run"):
        engines.register("broken", object())


def test_options_are_checked_against_the_engine(fresh_registry):
    with pytest.raises(ParameterError, match="newton= selects the exudyn engine's Newton path; "
                                             "engine 'newmark' has none"):
        simulate(SHORT, "newmark", newton="exudyn")
    with pytest.raises(ParameterError, match="kinematics= .* engine 'spectral'"):
        simulate(SHORT, "spectral", kinematics="exact")
    with pytest.raises(ParameterError, match="sensors_dir= is an option of engine 'exudyn'"):
        simulate(SHORT, "newmark", sensors_dir="out")
    with pytest.raises(ParameterError, match="tolerance= is not an option of engine 'newmark'"):
        simulate(SHORT, "newmark", tolerance=1e-3)
    assert engines.resolve_options("exudyn", {"newton": "exudyn"}) == {
        "newton": "exudyn", "kinematics": "exact", "contact": "object", "sensors_dir": None,
        "solution_file": None}


class _Recorder(engines.EngineBase):
    """A third-party engine: records what simulate passes it."""
    name = "recorder"
    options = (engines.Option("gain", 1.0, cli="--gain", help="a test option"),)

    def __init__(self):
        self.calls = []

    def run(self, scenario, progress=None, gain=1.0):
        self.calls.append((scenario, progress, gain))
        return "result"


class _EntryPoint:
    def __init__(self, name, value, load):
        self.name, self.value, self._load = name, value, load

    def load(self):
        return self._load()


def _broken():
    raise ImportError("no module named 'absent'")


def test_third_party_engines_come_from_entry_points_and_a_broken_one_warns(fresh_registry,
                                                                          monkeypatch):
    recorder = _Recorder()
    points = [_EntryPoint("recorder", "third.party:ENGINE", lambda: recorder),
              _EntryPoint("absent", "absent.engine:ENGINE", _broken)]
    seen = []

    def entry_points(group=None, **kw):
        seen.append(group)
        return points if group == "mbs.engines" else []
    monkeypatch.setattr(importlib.metadata, "entry_points", entry_points)
    with pytest.warns(RuntimeWarning, match=r"'absent' \(absent.engine:ENGINE\).*could not be "
                                            "loaded.*ImportError"):
        names = engines.names()
    assert "recorder" in names and "absent" not in names
    with warnings.catch_warnings():
        warnings.simplefilter("error")          # read once: no second warning
        assert engines.get("recorder") is recorder
        engines.names()
    assert seen == ["mbs.engines"]
    assert simulate(SHORT, "recorder", gain=2.0) == "result"
    (sc, progress, gain), = recorder.calls
    assert sc is SHORT and progress is False and gain == 2.0
    from mbs.simulation import ENGINES, SEED_FREE_ENGINES
    assert "recorder" in ENGINES and SEED_FREE_ENGINES == {"spectral"}


def test_the_memory_check_applies_to_time_domain_engines_only(monkeypatch, fresh_registry):
    from mbs import simulation
    monkeypatch.setattr(simulation, "available_memory", lambda: 10**3)
    recorder = _Recorder()
    engines.register("recorder", recorder)
    with pytest.raises(ParameterError, match="GB of time histories"):
        simulate(SHORT, "recorder")
    recorder.time_domain = False
    assert simulate(SHORT, "recorder") == "result"


def test_the_command_line_reads_the_engines_declarations(fresh_registry, capsys):
    from mbs.cli import main
    recorder = _Recorder()
    engines.register("recorder", recorder)
    assert main(["simulate", "--engine", "newmark", "--gain", "3", "--duration", "0.01"]) == 2
    assert ("--gain applies to the recorder engine only (--engine recorder), not 'newmark'"
            in capsys.readouterr().err)
