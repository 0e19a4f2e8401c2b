"""Parameter files, presets and the `mbs params` listing."""
import json
import tomllib
from pathlib import Path

import pytest

from mbs import ParameterError, Parameters, Scenario
from mbs.cli import main
from mbs.physics.paramfiles import PRESETS_DIR, export_toml, load, preset_names, read_file


def _write(tmp_path, name, text):
    p = tmp_path / name
    p.write_text(text)
    return p


def test_params_lists_every_symbol_with_unit_convention_and_source(capsys):
    assert main(["params"]) == 0
    out = capsys.readouterr().out
    for row in Parameters.info():
        line = next(l for l in out.splitlines() if l.split()[0] == row["symbol"])
        assert row["unit"] in line and row["convention"] in line
        assert row["source"], row["symbol"]          # every default says where it comes from
    assert "per rail" in out and "per wheel" in out and "per motor" in out


def test_export_reads_back_identically(tmp_path):
    p = Parameters().replace(Km1=2.5e6, Lc=8.5, e=2e-4)
    f = tmp_path / "p.toml"
    export_toml(f, p, "test")
    data = tomllib.loads(f.read_text())             # valid TOML, units declared
    assert data["Mc"] == {"value": 17000.0, "unit": "kg"}
    assert load(files=[f]).params == p


def test_cli_export_then_params(tmp_path, capsys):
    f = tmp_path / "ice3.toml"
    assert main(["params", "--preset", "ice3-coach", "--export", str(f)]) == 0
    assert load(files=[f]).params == load("ice3-coach").params


def test_paper_preset_is_the_default_and_shipped_as_package_data():
    assert "paper-2020" in preset_names() and len(preset_names()) >= 3
    assert load("paper-2020").params == Parameters()
    pyproject = tomllib.loads((Path(__file__).parents[1] / "pyproject.toml").read_text())
    assert "presets/*.toml" in pyproject["tool"]["setuptools"]["package-data"]["mbs.physics"]
    for name in preset_names():
        text = (PRESETS_DIR / f"{name}.toml").read_text()
        assert "ource" in text                       # every preset cites its source


def test_published_presets_are_converted_from_full_vehicle_values():
    p = load("ice3-coach").params
    assert (p.Mc, p.Jc, p.Mt, p.Jt, p.Mw) == (23900, 978944, 1750, 857.5, 900)   # halved
    assert (p.Kpz, p.Ksz, p.Lc, p.Lt) == (1.2e6, 3.5e5, 8.6875, 1.25)             # per side / geometry
    assert (p.Km1, p.Mm) == (Parameters().Km1, Parameters().Mm)                   # motor stays Table 1
    s = load("shinkansen-300").params
    assert (s.Mc, s.Jc, s.Mt, s.Mw, s.Csz, s.Lc) == (20875, 1.04e6, 1520, 890, 9.02e4, 8.75)


def test_full_vehicle_convention_and_notes(tmp_path):
    f = _write(tmp_path, "car.toml", 'convention = "full-vehicle"\nMc = 34000\nJc = 2277000\n'
               'Kpz = 3e5\n[meta]\nsource = "my data sheet"\n')
    loaded = load(files=[f])
    assert loaded.params.Mc == 17000 and loaded.params.Jc == 1138500 and loaded.params.Kpz == 3e5
    note = " ".join(loaded.notes)
    assert "full-vehicle" in note and "Mc 34000 -> 17000" in note and "my data sheet" in note


def test_unit_spellings(tmp_path):
    f = _write(tmp_path, "u.toml", 'Jc = { value = 1e6, unit = "kg·m²" }\nCm1 = { value = 5, unit = "N*s/m" }\n'
               'Iy = { value = 3e-5, unit = "m^4" }\n')
    p = load(files=[f]).params
    assert (p.Jc, p.Cm1, p.Iy) == (1e6, 5, 3e-5)


def test_later_files_and_set_override_earlier(tmp_path):
    a = _write(tmp_path, "a.toml", "Km1 = 2e6\nCm1 = 500\n")
    b = _write(tmp_path, "b.json", json.dumps({"Km1": 3e6}))
    loaded = load(files=[a, b], overrides={"Cm1": "700"})
    assert (loaded.params.Km1, loaded.params.Cm1) == (3e6, 700)


def test_run_record_json_accepted(tmp_path):
    sc = Scenario(params=Parameters().replace(Km2=4e6))
    whole = _write(tmp_path, "run.json", json.dumps({"inputs": sc.inputs(), "metrics": {}},
                                                    default=str))
    block = _write(tmp_path, "inputs.json", json.dumps(sc.inputs(), default=str))
    assert load(files=[whole]).params.Km2 == 4e6
    assert load(files=[block]).params.Km2 == 4e6


def test_mass_without_inertia_warns_with_radius_of_gyration(tmp_path):
    f = _write(tmp_path, "m.toml", "Mc = 34000\n")
    with pytest.warns(UserWarning, match=r"Jc.*8\.18 to 5\.79 m"):
        load(files=[f])
    with pytest.warns(UserWarning, match="Jt"):
        load(overrides={"Mt": 3000})


@pytest.mark.parametrize("text,fragment", [
    ("Kmx = 1e6\n", r"bad\.toml: unknown parameter 'Kmx' \(did you mean Km"),
    ('Km1 = { value = 1e6, unit = "N/m" }\nCm1 = 100\n', r"bad\.toml: Cm1 has no unit"),
    ('Km1 = { value = 1e6, unit = "kg" }\n', r"bad\.toml: Km1 is in N/m.*'kg'"),
    ("Km1 = -5\n", r"bad\.toml: parameter Km1 .*must be in \[0, inf\), got -5"),
    ('Km1 = "stiff"\n', r"bad\.toml: Km1 must be a number"),
    ('convention = "half"\nKm1 = 1\n', r"bad\.toml: convention must be one of"),
    ("Km1 = = 1\n", r"bad\.toml.*is not valid TOML"),
])
def test_bad_file_refused_naming_file_and_key(tmp_path, text, fragment):
    f = _write(tmp_path, "bad.toml", text)
    with pytest.raises(ParameterError, match=fragment):
        read_file(f)


def test_unreadable_or_wrong_suffix(tmp_path, capsys):
    with pytest.raises(ParameterError, match="cannot read"):
        read_file(tmp_path / "missing.toml")
    with pytest.raises(ParameterError, match=r"\.toml or \.json"):
        read_file(_write(tmp_path, "p.txt", "Km1=1"))
    assert main(["modes", "--params", str(tmp_path / "missing.toml")]) == 2
    assert "error: --params: cannot read" in capsys.readouterr().err


def test_inconsistent_result_names_the_files(tmp_path):
    f = _write(tmp_path, "geo.toml", "L1 = 1.9\n")           # a valid length, but beyond Lb
    with pytest.raises(ParameterError, match=r"parameters from .*geo\.toml: L1 = 1\.9 m must be smaller than Lb"):
        load(files=[f])


def test_simulate_with_preset_and_params_prints_and_records(tmp_path, capsys):
    motor = _write(tmp_path, "my_motor.toml", "Km1 = 2e6\nKm2 = 2e6\n")
    js = tmp_path / "run.json"
    assert main(["simulate", "--engine", "spectral", "--preset", "ice3-coach", "--params",
                 str(motor), "--json", str(js)]) == 0
    out = capsys.readouterr().out
    assert "parameters: preset ice3-coach" in out and "full-vehicle" in out and "my_motor.toml" in out
    rec = json.loads(js.read_text())
    assert rec["inputs"]["params"]["Mc"] == 23900 and rec["inputs"]["params"]["Km1"] == 2e6
    assert any("ice3-coach" in n for n in rec["inputs"]["parameter_sources"]["notes"])
    # the run's own record reads back as a parameter file
    assert load(files=[js]).params == load("ice3-coach", [motor]).params


def test_env_takes_a_preset_and_parameter_files(tmp_path):
    from envs.motor_suspension import MotorSuspensionEnv
    f = _write(tmp_path, "base.toml", "Kpz = 4e5\n")
    env = MotorSuspensionEnv(engine="spectral", preset="ice3-coach", params_file=str(f),
                             params={"Cpz": 2e4})
    base = dict(env.conditions.params)
    assert base["Mc"] == 23900 and base["Kpz"] == 4e5 and base["Cpz"] == 2e4
    sc = env.conditions.scenario({**env.conditions.base_design(), "Km1": 3e6}, 0)
    assert (sc.params.Mc, sc.params.Km1) == (23900, 3e6)
    assert sc.params.Km2 == env.conditions.template.params.Km2     # the preset's, held


def test_each_value_cites_the_file_it_came_from(tmp_path, capsys):
    """The export and the listing name, per value, the preset or file that set it; values a
    layer left alone keep their own source (issue 27, item 6)."""
    from mbs.cli import main
    mine = tmp_path / "mine.toml"
    mine.write_text("Km1 = 2e6\nMm = 250.0\n")
    out = tmp_path / "out.toml"
    assert main(["params", "--preset", "ice3-coach", "--params", str(mine), "--export", str(out)]) == 0
    lines = {ln.split(" = ", 1)[0]: ln for ln in out.read_text().splitlines() if " = {" in ln}
    assert "preset ice3-coach" in lines["Kpz"] and "Table 1" not in lines["Kpz"]
    assert lines["Km1"].endswith(str(mine)) and lines["Mm"].endswith(str(mine))
    assert "Table 1" in lines["Km2"]                        # kept from the paper's defaults
    err = capsys.readouterr().err
    assert "changes Mm" in err and "but not Jm" in err     # the file's mass without inertia
    assert main(["params", "--params", str(mine)]) == 0
    listing = capsys.readouterr().out
    km1 = next(ln for ln in listing.splitlines() if ln.startswith("Km1 "))
    assert km1.endswith(f"[{mine}]")
    loaded = load(files=[mine], warn=False)
    assert loaded.record()["sources"] == {"Km1": str(mine), "Mm": str(mine)}
