"""The command line and the Python API produce the documented outputs."""
import json

import numpy as np
import pytest

from mbs import Parameters, Result, Scenario, simulate
from mbs.cli import main

METRIC_KEYS = (
    [f"motor{i}_{k}" for i in range(1, 5) for k in
     ("z_acc_rms", "z_acc_max", "pitch_acc_rms", "pitch_acc_max", "clearance_rms")]
    + ["carbody_z_acc_rms", "carbody_z_acc_max", "carbody_pitch_acc_rms"]
    + [f"frame{j}_{k}" for j in (1, 2) for k in ("z_acc_rms", "pitch_acc_rms")]
    + [f"wheel{i}_force_{k}" for i in range(1, 5) for k in ("max", "min")]
    + ["static_wheel_load", "contact_loss_steps"]
)


def test_simulate_cli_outputs(tmp_path, capsys):
    js, csv, npz, png = (tmp_path / n for n in ("r.json", "r.csv", "r.npz", "r.png"))
    assert main(["simulate", "--duration", "0.2", "--speed", "300", "--set", "Km1=2e6",
                 "--set", "Cm2=500", "--json", str(js), "--output", str(csv), "--plot", str(png),
                 "--seed", "5", "--discard", "0.05", "--quiet"]) == 0
    out = capsys.readouterr().out
    assert "motor1 vertical acc" in out and "wheel-rail force" in out
    d = json.loads(js.read_text())
    assert set(METRIC_KEYS) <= set(d["metrics"])
    assert d["inputs"]["params"]["Km1"] == 2e6 and d["inputs"]["params"]["Cm2"] == 500
    assert d["inputs"]["irregularity"] == "german-low" and d["inputs"]["rotor_speed"] == pytest.approx(588.0)
    assert d["inputs"]["discard"] == 0.05 and d["wall_time_s"] > 0
    lines = csv.read_text().splitlines()
    assert lines[0].startswith("# ") and "z positive down" in lines[0]
    units, header = lines[1].removeprefix("# units: ").split(","), lines[2].split(",")
    assert header[0] == "t" and "motor1_z_acc" in header and "wheel4_force" in header
    unit = dict(zip(header, units))
    assert (unit["t"], unit["motor1_z_acc"], unit["motor1_pitch_acc"], unit["wheel4_force"]) == \
        ("s", "m/s2", "rad/s2", "N")
    table = np.genfromtxt(csv, delimiter=",", names=True, skip_header=2)
    assert table["t"][-1] == pytest.approx(0.2) and table.dtype.names[1:] == tuple(header[1:])
    assert png.stat().st_size > 10_000
    assert main(["simulate", "--duration", "0.1", "--output", str(npz), "--quiet",
                 "--track", "rigid", "--motor", "lumped", "--rotor-speed", "300",
                 "--eccentricity", "2e-4"]) == 0
    data = np.load(npz)
    assert data["t"].shape == data["motor1_z_acc"].shape == (201,)
    meta = json.loads(str(data["units"]))
    assert meta["units"]["t"] == "s" and meta["units"]["motor1_clearance"] == "m"
    assert "z positive down" in meta["conventions"]


def test_modes_cli(tmp_path):
    js = tmp_path / "m.json"
    assert main(["modes", "--json", str(js), "--set", "Km1=2e6"]) == 0
    d = json.loads(js.read_text())
    f = d["frequencies_hz"]
    assert f == sorted(f) and len(f) == len(d["modes"])
    assert all("damping_ratio" in m and "label" in m for m in d["modes"])
    assert any(m["label"].startswith("motor") for m in d["modes"])


def test_modes_match_single_dof_estimates():
    """Isolated motor bounce: sqrt((Km1 + Km2 + Kmb) / Mm) up to the pitch coupling."""
    from mbs.analysis.modes import eigen_analysis
    p = Parameters().replace(L1=0.4, L2=0.4)  # symmetric supports decouple bounce and pitch
    modes = eigen_analysis(p, "isolated")
    bounce = [m for m in modes if "bounce" in m["label"]]
    pitch = [m for m in modes if "pitch" in m["label"]]
    f_b = np.sqrt((p.Km1 + p.Km2 + p.Kmb) / p.Mm) / (2 * np.pi)
    f_p = np.sqrt((p.Km1 + p.Km2) * 0.4**2 / p.Jm) / (2 * np.pi)
    assert len(bounce) == 4 and len(pitch) == 4
    assert all(m["frequency_hz"] == pytest.approx(f_b, rel=1e-9) for m in bounce)
    assert all(m["frequency_hz"] == pytest.approx(f_p, rel=1e-9) for m in pitch)


def test_python_api_result():
    res = simulate(Scenario(duration=0.1, motor="lumped"), engine="newmark", progress=False)
    assert isinstance(res, Result)
    m = res.metrics()
    assert set(METRIC_KEYS) <= set(m)
    f, S = res.psd("motor1_z_acc")
    assert f.shape == S.shape and np.all(S >= 0)
    # lumped motor moves with its frame
    d = res.inputs["params"]["Lb"] - res.inputs["params"]["L1"]
    assert np.allclose(res.signal("motor1_z_acc"),
                       res.signal("frame1_z_acc") - d * res.signal("frame1_pitch_acc"))


@pytest.mark.parametrize("argv,fragment", [
    (["simulate", "--carbody-modes", "3"], "--carbody-modes"),
    (["modes", "--carbody-modes", "3"], "--carbody-modes"),
    (["simulate", "--engine", "spectral", "--dt", "1e-4"], "--dt"),
    (["simulate", "--engine", "spectral", "--beta", "0.3"], "--beta"),
    (["modes", "--plot", "/nonexistent-folder/m.png"], "--plot"),
])
def test_ignored_inputs_are_refused(argv, fragment, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert fragment in err and "Traceback" not in err


def test_modes_shapes_in_json_and_plot(tmp_path):
    js, png = tmp_path / "m.json", tmp_path / "m.png"
    assert main(["modes", "--json", str(js), "--plot", str(png), "--plot-modes", "3"]) == 0
    modes = json.loads(js.read_text())["modes"]
    for m in modes:
        shape = np.array(list(m["shape"].values())) + 1j * np.array(list(m["shape_imag"].values()))
        assert np.max(np.abs(shape)) == pytest.approx(1.0)
        # the dominant coordinate of the kinetic energy moves in the shape
        lead = max(m["participation"], key=m["participation"].get)
        assert abs(shape[list(m["shape"]).index(lead)]) > 0.05
    assert png.stat().st_size > 10_000


def test_help_texts_have_no_empty_defaults():
    import contextlib, io
    for cmd in ("simulate", "modes", "irregularity"):
        buf = io.StringIO()
        with contextlib.redirect_stdout(buf), pytest.raises(SystemExit):
            main([cmd, "--help"])
        text = buf.getvalue()
        assert "(default: None)" not in text and "(default: [])" not in text
    assert "default: german-high" in text and "z positive down" in text
