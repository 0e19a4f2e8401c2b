"""mbs compare: a record made from a run compares with ratio 1, a scaled one with its scale."""
import json

import numpy as np
import pytest
import scipy.signal

from mbs import ParameterError, Scenario, simulate
from mbs.cli import main
from mbs.analysis.compare import compare


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    d = tmp_path_factory.mktemp("cmp")
    res = simulate(Scenario(speed_kmh=250, duration=3.0, track="rigid", irregularity="german-low"),
                   engine="newmark", progress=False)
    res.save(d / "run.npz")
    res.save(d / "run.csv")
    return d, res


def _live(c):
    top = max(o["run_power"] for o in c["octaves"])
    return [o for o in c["octaves"] if o["run_power"] > 1e-9 * top]


def _record(path, t, y, header="t_s,a_m_s2"):
    np.savetxt(path, np.column_stack([t, y]), delimiter=",", header=header, comments="", fmt="%.12e")
    return str(path)


def test_record_from_the_run_gives_ratio_one(run, capsys):
    d, res = run
    meas = _record(d / "m.csv", res.t, res.signal("motor1_z_acc"))
    c = compare(meas, d / "run.npz", "motor1_z_acc")
    assert [tuple(r["band_hz"]) for r in c["bands"]][1:] == [(1.0, 10.0), (10.0, 100.0), (100.0, 400.0)]
    for r in c["bands"]:
        assert r["rms_ratio"] == pytest.approx(1.0, abs=1e-9) and r["max_ratio"] == pytest.approx(1.0, abs=1e-9)
    assert len(c["octaves"]) >= 8
    for o in _live(c):            # (bands with power, not the CSV's rounding in empty ones)
        assert o["psd_ratio"] == pytest.approx(1.0, abs=1e-9)
    js, png = d / "c.json", d / "c.png"
    assert main(["compare", meas, str(d / "run.csv"), "--signal", "motor1_z_acc", "--json", str(js),
                 "--plot", str(png)]) == 0
    assert "octave band PSD ratio" in capsys.readouterr().out
    assert json.loads(js.read_text())["bands"][0]["rms_ratio"] == pytest.approx(1.0)
    assert png.stat().st_size > 10000


def test_scaled_and_resampled_records(run):
    d, res = run
    y = res.signal("motor1_z_acc")
    c = compare(_record(d / "s.csv", res.t, 1.7 * y), d / "run.npz", "motor1_z_acc")
    assert all(r["rms_ratio"] == pytest.approx(1.7, rel=1e-9) for r in c["bands"])
    assert all(o["psd_ratio"] == pytest.approx(1.7 ** 2, rel=1e-9) for o in _live(c))
    # in g, at a quarter of the sampling rate: the same within the resampling's error below the
    # lower Nyquist frequency (2 kHz -> 500 Hz: bands up to 0.8 x 250 Hz)
    yd = scipy.signal.decimate(y, 4, ftype="fir")
    # (the bands that hold the signal's power: the motor's lies below 100 Hz)
    c = compare(_record(d / "g.csv", res.t[::4], yd / 9.81, "time_s,acc_g"), d / "run.npz",
                "motor1_z_acc", bands=[(1.0, 10.0), (10.0, 100.0)])
    assert "from g" in c["note"]
    for r in c["bands"]:
        assert r["rms_ratio"] == pytest.approx(1.0, abs=0.02), r        # measured: 0.4 %
    for o in c["octaves"]:
        if o["centre_hz"] <= 64:
            assert o["psd_ratio"] == pytest.approx(1.0, abs=0.02), o     # measured: 0.6 %


def test_bad_inputs(run, tmp_path):
    d, res = run
    meas = _record(tmp_path / "m.csv", res.t, res.signal("motor1_z_acc"))
    with pytest.raises(ParameterError, match="no signal 'motor9_z_acc'"):
        compare(meas, d / "run.npz", "motor9_z_acc")
    with pytest.raises(ParameterError, match="band"):
        compare(meas, d / "run.npz", "motor1_z_acc", bands=[(10.0, 5000.0)])
    with pytest.raises(ParameterError, match="cannot read"):
        compare(tmp_path / "none.csv", d / "run.npz", "motor1_z_acc")
    assert main(["compare", str(tmp_path / "none.csv"), str(d / "run.npz")]) == 2


def test_every_rms_states_its_band_and_a_band_compare_chose_says_so(run, tmp_path, capsys):
    """Two cosines, 5 Hz (amplitude 2) and 50 Hz (0.5), whole periods over the 3 s record (so
    that the even extension the band-pass filters is the same cosines): each row's RMS is that
    of the cosines inside the band it states (A / sqrt 2), the bands compare chose by itself are
    marked and explained, and each octave names its edges."""
    d, res = run
    y = 2.0 * np.cos(2 * np.pi * 5.0 * res.t) + 0.5 * np.cos(2 * np.pi * 50.0 * res.t)
    meas, js = _record(tmp_path / "two.csv", res.t, y), tmp_path / "c.json"
    assert main(["compare", meas, str(d / "run.npz"), "--json", str(js)]) == 0
    out = capsys.readouterr().out
    c = json.loads(js.read_text())
    assert c["bands_asked"] is False and [r["asked"] for r in c["bands"]] == [False] * 4
    assert c["bands"][0]["band_hz"] == c["common_band_hz"]
    rms = {tuple(r["band_hz"]): r["measured_rms"] for r in c["bands"]}
    assert rms[(1.0, 10.0)] == pytest.approx(2.0 / np.sqrt(2), rel=1e-3)
    assert rms[(10.0, 100.0)] == pytest.approx(0.5 / np.sqrt(2), rel=1e-3)
    assert rms[(100.0, 400.0)] < 1e-3
    assert rms[tuple(c["common_band_hz"])] == pytest.approx(np.sqrt(2.0 + 0.125), rel=1e-3)
    for r in c["bands"]:
        lo, hi = r["band_hz"]
        assert f"\n{lo:.3g}-{hi:.4g}* " in out
    assert "* a band compare chose, none given (--band LO HI): the common band" in out
    for o in c["octaves"]:
        lo, hi = o["band_hz"]
        assert hi / lo == pytest.approx(2.0) and np.sqrt(lo * hi) == pytest.approx(o["centre_hz"])
    assert main(["compare", meas, str(d / "run.npz"), "--band", "4", "6", "--json", str(js)]) == 0
    out = capsys.readouterr().out
    c = json.loads(js.read_text())
    assert c["bands_asked"] is True and c["bands"][0]["asked"] is True
    assert c["bands"][0]["measured_rms"] == pytest.approx(2.0 / np.sqrt(2), rel=1e-3)
    assert "\n4-6 " in out and "*" not in out and "compare chose" not in out
