"""Values outside what real vehicles have run with a warning naming the value and the range
(stderr and the JSON's warnings), never a refusal: a unit slip is likely, but a user may mean
it (issue 27, item 3)."""
import json

import pytest

from mbs import Parameters
from mbs.cli import main
from mbs.physics.paramfiles import load, preset_names
from mbs.physics.parameters import plausibility_warnings


@pytest.mark.parametrize("argv,needle", [
    (["--eccentricity", "0.15"], "e = 0.15 m lies outside the plausible range 0-0.002 m"),
    (["--set", "Mc=17"], "Mc = 17 kg lies outside the plausible range 4000-60000 kg"),
], ids=["eccentricity-in-mm", "car-body-in-tonnes"])
def test_implausible_value_runs_with_a_warning(argv, needle, tmp_path, capsys):
    out = tmp_path / "run.json"
    assert main(["simulate", "--engine", "newmark", "--duration", "0.05", "--quiet",
                 "--json", str(out), *argv]) == 0
    assert needle in capsys.readouterr().err
    record = json.loads(out.read_text())
    assert any(needle in w for w in record["warnings"]) and record["outside_validity"]


def test_spectral_engine_warns_too(capsys):
    assert main(["simulate", "--engine", "spectral", "--duration", "1", "--set", "Mm=0.22"]) == 0
    assert "Mm = 0.22 kg lies outside" in capsys.readouterr().err


def test_air_gap_reached_is_a_warning(capsys):
    assert main(["simulate", "--engine", "newmark", "--duration", "0.2", "--quiet",
                 "--set", "g0=1e-5"]) == 0
    err = capsys.readouterr().err
    assert "the rotor would touch the stator" in err and "g0 = 0.01 mm" in err


def test_defaults_and_presets_are_plausible():
    assert plausibility_warnings(Parameters()) == []
    for name in preset_names():
        assert plausibility_warnings(load(name).params) == [], name
