import numpy as np
import pytest
import scipy.signal

from mbs import Scenario
from mbs.cli import main
from mbs.irregularity import DX, band_rms, default_class, psd, sample


@pytest.mark.parametrize("spectrum", ["german-low", "german-high"])
def test_sample_reproduces_psd(spectrum):
    prof = sample(spectrum, 4000.0, seed=3, wavelengths=(1.0, 80.0))
    f, S_cyc = scipy.signal.welch(prof.z, fs=1 / DX, nperseg=16384)
    omega, S = 2 * np.pi * f, S_cyc / (2 * np.pi)  # one-sided, per rad/m
    edges = np.geomspace(2 * np.pi / 60, 2 * np.pi / 1.2, 9)
    for lo, hi in zip(edges[:-1], edges[1:]):
        band = (omega >= lo) & (omega < hi)
        ratio = S[band].mean() / psd(spectrum, omega[band]).mean()
        assert abs(ratio - 1) < 0.10, (lo, hi, ratio)


def test_rms_matches_reference_values():
    # values quoted in the track data sheet: 2.07 / 3.39 mm (1-80 m), 2.57 / 4.21 mm (0.5-120 m)
    assert band_rms("german-low") == pytest.approx(2.07e-3, rel=0.01)
    assert band_rms("german-high") == pytest.approx(3.39e-3, rel=0.01)
    assert band_rms("german-low", (0.5, 120)) == pytest.approx(2.57e-3, rel=0.01)
    assert band_rms("german-high", (0.5, 120)) == pytest.approx(4.21e-3, rel=0.01)
    z = sample("german-high", 4000.0, seed=1).z
    assert np.std(z) == pytest.approx(3.39e-3, rel=0.05)


def test_seed_and_prefix():
    a = sample("german-low", 500.0, seed=7)
    b = sample("german-low", 3000.0, seed=7)
    c = sample("german-low", 500.0, seed=8)
    x = np.linspace(0, 400, 1001)
    assert np.allclose(a(x), b(x))
    assert not np.allclose(a(x), c(x))


def test_default_class_follows_paper():
    assert default_class(250) == "german-low" and default_class(350) == "german-low"
    assert default_class(200) == "german-high"
    assert Scenario(speed_kmh=200).spectrum == "german-high"


def test_each_wheel_sees_the_profile_at_its_own_position():
    from mbs import build
    sc = Scenario(speed_kmh=216.0, duration=1.0, track="rigid")  # 60 m/s: 2 Lt = 80 steps
    m = build(sc)
    lag = int(round(2 * sc.params.Lt / sc.speed / sc.dt))  # wheel 2 is 2 Lt behind wheel 1
    assert lag == 80
    assert np.allclose(m.zv[:-lag, 0], m.zv[lag:, 1], rtol=0, atol=1e-12)


def test_cli_writes_columns(tmp_path):
    out = tmp_path / "irr.csv"
    assert main(["irregularity", "--spectrum", "german-high", "--length", "200", "--dx", "0.5",
                 "--seed", "2", "--output", str(out)]) == 0
    head = out.read_text().splitlines()[0]
    assert head == "x_m,z_m"
    data = np.loadtxt(out, delimiter=",", skiprows=1)
    assert data.shape == (401, 2) and data[-1, 0] == 200.0
