"""What Mw holds (Mw_includes_rotor) and what a given g0 is: the separate rotor takes Mr off the
wheelset only where Mw includes it (the paper's Table 1, not the presets whose sources give the
wheelset alone), the model's weight is the static wheel load its contact uses, and an air gap set
to any value, the placeholder's included, counts as given (docs/motor-rotor.md, docs/indices.md)."""
from __future__ import annotations

import json

import numpy as np
import pytest

from mbs import ParameterError, Parameters, Scenario, simulate
from mbs.cli import main
from mbs.physics.paramfiles import export_toml, load
from mbs.physics.scenario import build
from mbs.physics.vehicle import GRAVITY, build_vehicle

WHEELSET_ALONE = ("ice3-coach", "shinkansen-300")


def _wheelset_and_rotor_mass(p, motor_rotor):
    """The masses on the wheelset 1 and rotor 1 coordinates of the assembled model."""
    veh = build_vehicle(p, "elastic", 0, motor_rotor)
    M = veh.M
    names = list(veh.names)
    mr = M[names.index("zr1"), names.index("zr1")] if "zr1" in names else 0.0
    return M[names.index("zw1"), names.index("zw1")], mr, veh


@pytest.mark.parametrize("preset", WHEELSET_ALONE)
def test_a_wheelset_alone_keeps_its_mass_with_a_separate_rotor(preset):
    p = load(preset).params
    assert p.Mw_includes_rotor is False
    for rotor in ("lumped", "separate"):
        mw, mr, _ = _wheelset_and_rotor_mass(p, rotor)
        assert mw == p.Mw                                   # 890-900 kg, not Mw - Mr
        assert mr == (p.Mr if rotor == "separate" else 0.0)


def test_the_papers_wheelset_gives_its_rotor_to_the_separate_rotor():
    p = load("paper-2020").params
    assert p.Mw_includes_rotor is True and p == Parameters()
    mw, _, _ = _wheelset_and_rotor_mass(p, "lumped")
    assert mw == p.Mw
    mw, mr, _ = _wheelset_and_rotor_mass(p, "separate")
    assert (mw, mr) == (p.Mw - p.Mr, p.Mr)


@pytest.mark.parametrize("preset", ("paper-2020",) + WHEELSET_ALONE)
@pytest.mark.parametrize("rotor", ("lumped", "separate"))
def test_the_static_wheel_load_is_the_models_weight(preset, rotor):
    """P0, which the contact linearisation and the unloading ratios use, is a quarter of the
    weight of the bodies the model has: with a separate rotor on a wheelset alone, the rotor's
    weight is added (it reaches the wheel through the hangers and the frame)."""
    p = load(preset).params
    veh = build_vehicle(p, "elastic", 0, rotor)
    weight = GRAVITY * sum(veh.M[i, i] for i, n in enumerate(veh.names) if n.startswith("z"))
    P0 = p.wheel_load(rotor == "separate")
    assert P0 == pytest.approx(weight / 4, rel=1e-12)
    sc = Scenario(params=p, motor_rotor=rotor, duration=0.02)
    assert build(sc).P0 == P0
    assert simulate(sc, "spectral").static_wheel_load == P0


def test_mass_bookkeeping_through_the_cli(capsys, tmp_path):
    assert main(["params", "--preset", "ice3-coach"]) == 0
    out = capsys.readouterr().out
    assert "Mw_includes_rotor" in out and "false" in out
    mr = Parameters().Mr
    assert f"--motor-rotor separate:      wheelset 900 kg (Mw, kept), rotor {mr:g} kg" in out
    assert main(["params"]) == 0
    assert (f"--motor-rotor separate:      wheelset {700 - mr:g} kg (Mw - Mr), rotor {mr:g} kg"
            in capsys.readouterr().out)
    f = tmp_path / "r.json"
    assert main(["simulate", "--engine", "spectral", "--preset", "ice3-coach",
                 "--motor-rotor", "separate", "--json", str(f)]) == 0
    rec = json.loads(f.read_text())
    assert rec["inputs"]["params"]["Mw_includes_rotor"] is False
    assert rec["metrics"]["static_wheel_load"] == pytest.approx(
        load("ice3-coach").params.wheel_load(True))


def test_the_flag_is_read_written_and_checked(tmp_path):
    p = Parameters().replace(Mw_includes_rotor="false")
    assert p.Mw_includes_rotor is False
    f = tmp_path / "p.toml"
    export_toml(f, p, "flag")
    assert load(files=[f]).params == p
    assert load(overrides={"Mw_includes_rotor": "0"}).params.Mw_includes_rotor is False
    bad = tmp_path / "bad.toml"
    bad.write_text("Mw_includes_rotor = 1.0\n")
    with pytest.raises(ParameterError, match="Mw_includes_rotor must be true or false"):
        load(files=[bad])
    with pytest.raises(ParameterError, match="Mw_includes_rotor must be true or false"):
        Parameters().replace(Mw_includes_rotor="maybe")
    # Mr >= Mw is refused only where the wheelset would give up the rotor's mass
    with pytest.raises(ParameterError, match="Mr = 800 kg"):
        Scenario(motor_rotor="separate", params=Parameters().replace(Mr=800.0))
    Scenario(motor_rotor="separate", params=Parameters().replace(Mr=800.0, Mw_includes_rotor=False,
                                                                  Mm=2000.0, Jm=120.0))


def _summary(capsys, argv):
    assert main(argv) == 0
    out = capsys.readouterr()
    return [l for l in (out.out + out.err).splitlines() if not l.startswith(("parameters:", "engine ", "compiling", "kernels"))]


@pytest.mark.parametrize("engine", ("spectral", "newmark"))
def test_a_given_g0_is_given_whatever_its_value(capsys, engine):
    """--set g0=0.002 (the placeholder's value) and g0=0.0020001 print the same summary and the
    same warnings, but for the value itself; the placeholder default prints the displacement
    with the note to set g0."""
    base = ["simulate", "--engine", engine, "--duration", "0.3"]
    given = _summary(capsys, base + ["--set", "g0=0.002"])
    near = _summary(capsys, base + ["--set", "g0=0.0020001"])
    words = lambda lines: [" ".join(l.replace("2.0001 mm", "2 mm").split()) for l in lines]
    assert words(near) == words(given)
    placeholder = _summary(capsys, base)
    if engine == "newmark":
        assert any(l.strip().startswith("|zm-zw|/g0 max, g0 2 mm") for l in given)
        assert sum("at or above the air gap g0 = 2 mm" in l for l in given) >= 1
        assert not any("at or above the air gap" in l for l in placeholder)
        assert any(l.strip().startswith("|zm-zw| max [mm]") for l in placeholder)


def test_a_given_g0_through_the_python_api_and_a_record(tmp_path):
    sc = Scenario(duration=0.3)
    assert not sc.params.given("g0") and sc.inputs()["params_placeholders"] == ["g0"]
    warned = lambda res: [w for w in res.warnings if "air gap g0" in w]
    for p in (Parameters(g0=0.002), Parameters().replace(g0=0.002), load(overrides={"g0": "0.002"}).params):
        assert p.given("g0")
        res = simulate(sc.replace(params=p), "newmark", progress=False)
        assert warned(res) and res.params.given("g0")
    res = simulate(sc, "newmark", progress=False)
    assert not warned(res) and not res.params.given("g0")
    # a run record read back as a parameter file keeps the placeholder a placeholder
    f = tmp_path / "r.json"
    assert main(["simulate", "--engine", "spectral", "--json", str(f)]) == 0
    assert not load(files=[f]).params.given("g0")
    assert main(["simulate", "--engine", "spectral", "--set", "g0=0.002", "--json", str(f)]) == 0
    assert load(files=[f]).params.given("g0")
    # and an exported file
    export_toml(tmp_path / "p.toml", Parameters())
    assert not load(files=[tmp_path / "p.toml"]).params.given("g0")
    assert load(files=[tmp_path / "p.toml"]).params == Parameters()
