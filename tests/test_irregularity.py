import numpy as np
import pytest
import scipy.signal

from mbs import ParameterError, Scenario
from mbs.cli import main
from mbs.excitation.irregularity import DX, band_rms, default_class, psd, sample


ALL_SPECTRA = ["german-low", "german-high"] + [f"fra-{c}" for c in range(1, 7)]


@pytest.mark.parametrize("spectrum", ALL_SPECTRA)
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


# FRA classes: k A_v in cm^2 rad/m as tabulated (k = 0.25, Omega_c = 0.8245 rad/m), typed here
# again rather than read from the module
FRA_TABLE = {1: 1.2107, 2: 1.0181, 3: 0.6816, 4: 0.5376, 5: 0.2095, 6: 0.0339}


@pytest.mark.parametrize("cls", range(1, 7))
def test_fra_spectrum_and_band_rms(cls):
    A, wc = 0.25 * FRA_TABLE[cls] * 1e-4, 0.8245        # m^2 rad/m
    w = np.array([0.1, 1.0, 5.0])
    assert np.allclose(psd(f"fra-{cls}", w), A * wc**2 / (w**2 * (w**2 + wc**2)), rtol=1e-12)
    # closed-form band variance, by partial fractions: A [-1/W - atan(W/wc)/wc] from lo to hi
    prim = lambda W: A * (-1.0 / W - np.arctan(W / wc) / wc)
    lo, hi = 2 * np.pi / 80.0, 2 * np.pi / 1.0
    rms = np.sqrt(prim(hi) - prim(lo))
    assert band_rms(f"fra-{cls}") == pytest.approx(rms, rel=1e-6)
    z = sample(f"fra-{cls}", 4000.0, seed=5).z
    assert np.std(z) == pytest.approx(rms, rel=0.08)


def test_fra_classes_order_and_scale():
    r = [band_rms(f"fra-{c}") for c in range(1, 7)]
    assert all(a > b for a, b in zip(r, r[1:]))             # class 6 is the best track
    assert 2e-3 < r[-1] < 4e-3 and 15e-3 < r[0] < 20e-3      # mm-scale, not cm^2 -> m^2 slips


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
    lines = out.read_text().splitlines()
    assert lines[0].startswith("#") and "z positive down" in lines[0] and "[m]" in lines[0]
    assert lines[1] == "x,z"
    data = np.loadtxt(out, delimiter=",", skiprows=2)
    assert data.shape == (401, 2) and data[-1, 0] == 200.0


@pytest.mark.parametrize("shortest", [1.0, 0.1])
def test_interpolation_matches_the_harmonic_sum(shortest):
    # the continuous profile is the sum of its spectral lines (irregularity.lines); the Hermite
    # interpolation between grid points must be as close to it as a cubic spline is
    from scipy.interpolate import CubicSpline
    from mbs.excitation.irregularity import PROFILE_START, Profile, lines
    prof = sample("german-high", 500.0, seed=4, wavelengths=(shortest, 80.0))
    omega, c = lines("german-high", 500.0, seed=4, wavelengths=(shortest, 80.0))
    keep = np.abs(c) > 0
    s = np.random.default_rng(0).uniform(0.0, 300.0, 300)
    exact = (c[keep] * np.exp(1j * np.outer(s - PROFILE_START, omega[keep]))).real.sum(axis=1)
    rms = np.std(prof.z)
    i1 = int(350.0 / DX)
    spline = CubicSpline(prof.x[:i1], prof.z[:i1])(s)
    err = np.max(np.abs(prof(s) - exact)) / rms
    assert err <= 1.05 * np.max(np.abs(spline - exact)) / rms
    assert err < (1e-7 if shortest == 1.0 else 5e-5)
    # without the exact slopes (a measured profile): fourth-order differences, nearly as good
    fd = Profile(prof.spectrum, prof.seed, prof.wavelengths, prof.x, prof.z)
    assert np.max(np.abs(fd(s) - exact)) / rms < (2e-7 if shortest == 1.0 else 2e-4)
    with pytest.raises(ParameterError, match="outside the sampled profile"):
        prof([prof.x[-1] + 1.0])


def test_cli_npz_and_refusals(tmp_path, capsys):
    import json
    npz = tmp_path / "irr.npz"
    assert main(["irregularity", "--length", "100", "--output", str(npz)]) == 0
    data = np.load(npz)                                   # a real .npz, not CSV text
    assert data["x"].shape == data["z"].shape == (401,)
    assert json.loads(str(data["units"]))["units"] == {"x": "m", "z": "m"}
    capsys.readouterr()
    for argv, fragment in ((["--output", "/nonexistent-folder/x.csv"], "does not exist"),
                           (["--output", str(tmp_path / "x.txt")], ".csv or .npz"),
                           (["--dx", "5", "--output", str(tmp_path / "x.csv")], "too coarse"),
                           (["--dx", "0.3", "--wavelengths", "2", "80", "--output", str(tmp_path / "y.csv")], None)):
        status = main(["irregularity", "--length", "50", *argv])
        err = capsys.readouterr().err
        if fragment is None:                               # 0.3 m > 2 m / 8: accepted silently
            assert status == 0 and "warning" not in err
        else:
            assert status == 2 and fragment in err and "Traceback" not in err
    assert main(["irregularity", "--length", "50", "--dx", "0.3", "--output", str(tmp_path / "z.csv")]) == 0
    assert "fewer than 4 samples" in capsys.readouterr().err


# TB/T 3352-2014 vertical profile, typed here again: breaks (1/m), A (mm^2/(1/m)), n
CN_BREAKS = (0.005, 0.0187, 0.0474, 0.1533, 0.5)
CN_A = (1.0544e-5, 3.5588e-3, 1.9784e-2, 3.9488e-4)
CN_N = (3.3891, 1.9271, 1.3643, 3.4516)


def _cn_formula(f):
    """S(f) in mm^2/(1/m) at f (1/m), by segment."""
    f = np.atleast_1d(f)
    out = np.empty_like(f)
    for lo, hi, A, n in zip(CN_BREAKS[:-1], CN_BREAKS[1:], CN_A, CN_N):
        sel = (f >= lo) & (f <= hi)
        out[sel] = A / f[sel] ** n
    return out


def test_cn_hsr_formula_band_rms_and_junctions():
    f = np.geomspace(0.0051, 0.499, 50)
    # S_v(Omega) in m^2/(rad/m) = 1e-6 S(f) / (2 pi)
    assert np.allclose(psd("cn-hsr", 2 * np.pi * f), 1e-6 * _cn_formula(f) / (2 * np.pi), rtol=1e-12)
    # closed-form variance, sum of A (f^(1-n)) / (1-n) over the segments, 2-200 m
    var = sum(A * (hi ** (1 - n) - lo ** (1 - n)) / (1 - n)
              for lo, hi, A, n in zip(CN_BREAKS[:-1], CN_BREAKS[1:], CN_A, CN_N))
    assert np.sqrt(var) == pytest.approx(1.22, abs=0.005)                  # mm
    assert band_rms("cn-hsr", (2.0, 200.0)) == pytest.approx(np.sqrt(var) * 1e-3, rel=1e-6)
    for b, (a1, n1, a2, n2) in zip(CN_BREAKS[1:-1], zip(CN_A, CN_N, CN_A[1:], CN_N[1:])):
        assert abs(a1 / b**n1 / (a2 / b**n2) - 1) < 0.004                   # segments join


def test_cn_hsr_sample_reproduces_psd():
    prof = sample("cn-hsr", 4000.0, seed=3, wavelengths=(2.0, 200.0))
    f, S_cyc = scipy.signal.welch(prof.z, fs=1 / DX, nperseg=32768)
    S = S_cyc * 1e6                                         # mm^2/(1/m), one-sided per cycle/m
    edges = np.geomspace(1 / 150, 1 / 2.4, 9)
    for lo, hi in zip(edges[:-1], edges[1:]):
        band = (f >= lo) & (f < hi)
        ratio = S[band].mean() / _cn_formula(f[band]).mean()
        assert abs(ratio - 1) < 0.10, (lo, hi, ratio)
    assert np.std(prof.z) == pytest.approx(1.22e-3, rel=0.05)


def test_cn_hsr_band_defaults_to_validity_and_outside_is_refused(capsys):
    from mbs import ParameterError
    assert Scenario(irregularity="cn-hsr").wavelengths == (2.0, 200.0)
    assert Scenario(irregularity="cn-hsr", wavelengths=(5, 100)).wavelengths == (5.0, 100.0)
    assert Scenario().wavelengths == (1.0, 80.0)
    with pytest.raises(ParameterError, match="cn-hsr spectrum is defined for wavelengths 2-200 m"):
        Scenario(irregularity="cn-hsr", wavelengths=(1.0, 80.0))
    with pytest.raises(ParameterError, match="2-200 m"):
        sample("cn-hsr", 1000.0, wavelengths=(2.0, 300.0))
    assert main(["simulate", "--irregularity", "cn-hsr", "--wavelengths", "1", "80",
                 "--engine", "spectral"]) == 2
    assert "2-200 m" in capsys.readouterr().err


def test_default_band_follows_a_change_of_spectrum():
    assert Scenario().replace(irregularity="cn-hsr").wavelengths == (2.0, 200.0)
    assert Scenario(irregularity="cn-hsr").replace(irregularity="german-low").wavelengths == (1.0, 80.0)
    assert Scenario(wavelengths=(2.0, 50.0)).replace(seed=3).wavelengths == (2.0, 50.0)
