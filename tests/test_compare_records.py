"""`mbs compare` reads what a record says about itself (issue 27, item 4): time units from the
column label, a track profile refused, a length or sampling mismatch warned, bands a record
cannot resolve left out, units in the table."""
import json

import numpy as np
import pytest

from mbs import ParameterError, Scenario, simulate
from mbs.analysis.compare import compare, summary
from mbs.cli import main


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    path = tmp_path_factory.mktemp("run") / "run.npz"
    res = simulate(Scenario(duration=2.0), "newmark", progress=False)
    res.save(str(path))
    return path, res


def _csv(path, t, y, header):
    path.write_text(header + "\n" + "".join(f"{a:.9g},{b:.9g}\n" for a, b in zip(t, y)))
    return path


def test_time_in_milliseconds_is_read_as_such(run, tmp_path):
    path, res = run
    y = res.signal("motor1_z_acc")
    seconds = compare(_csv(tmp_path / "s.csv", res.t, y, "t_s,a"), path, "motor1_z_acc")
    ms = compare(_csv(tmp_path / "ms.csv", 1e3 * res.t, y, "t_ms,a"), path, "motor1_z_acc")
    assert ms["duration_s"]["measured"] == pytest.approx(seconds["duration_s"]["measured"])
    assert ms["bands"][0]["rms_ratio"] == pytest.approx(1.0, rel=1e-6)
    assert not [w for w in ms["warnings"] if "lasts" in w or "sampled" in w]


def test_a_track_profile_is_no_time_record(run, tmp_path, capsys):
    path, _ = run
    x = np.arange(0, 100, 0.25)
    prof = _csv(tmp_path / "p.csv", x, 1e-3 * np.sin(x), "x,z")
    with pytest.raises(ParameterError, match="not a time"):
        compare(prof, path, "motor1_z_acc")
    assert main(["irregularity", "--length", "200", "--output", str(tmp_path / "irr.csv")]) == 0
    assert main(["compare", str(tmp_path / "irr.csv"), str(path), "--signal", "motor1_z_acc"]) == 2
    assert "track profile" in capsys.readouterr().err


def test_long_record_warned_and_unresolved_bands_left_out(run, tmp_path, capsys):
    path, res = run
    t = np.arange(0, 2000.0, 0.01)                        # 1000 x the run, at 100 Hz
    rec = _csv(tmp_path / "long.csv", t, np.sin(2 * np.pi * 3 * t), "t,a")
    c = compare(rec, path, "motor1_z_acc")
    assert any("the measured record lasts" in w and "ratio" in w for w in c["warnings"])
    assert all(o["psd_ratio"] > 0 for o in c["octaves"])
    out = tmp_path / "c.json"
    assert main(["compare", str(rec), str(path), "--signal", "motor1_z_acc", "--json", str(out)]) == 0
    assert "warning: the measured record lasts" in capsys.readouterr().err
    assert json.loads(out.read_text())["warnings"]


def test_units_in_the_table(run, tmp_path):
    path, res = run
    c = compare(_csv(tmp_path / "s.csv", res.t, res.signal("wheel1_force"), "t,F"), path,
                "wheel1_force")
    assert c["unit"] == "N" and "[N]" in summary(c).splitlines()[1]
