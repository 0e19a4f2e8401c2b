"""Measured track profiles (--profile): reading, refusals, round trip, a cosine against the
linear transfer function, and the spectral engine's Welch input."""
import numpy as np
import pytest

from mbs import ParameterError, Parameters, Scenario, build, simulate
from mbs.cli import main
from mbs.excitation.measured import read


def _csv(path, x, z, header="x_m,z_m"):
    np.savetxt(path, np.column_stack([x, *np.atleast_2d(z)]) if np.ndim(z) == 1 else
               np.column_stack([x, *z]), delimiter=",", header=header, comments="", fmt="%.9e")
    return str(path)


def _irr_file(tmp_path, start=-30.0, length=200.0, dx=0.05, spectrum="german-low", seed=4):
    f = tmp_path / "irr.csv"
    assert main(["irregularity", "--spectrum", spectrum, "--seed", str(seed), "--start", str(start),
                 "--length", str(length), "--dx", str(dx), "--output", str(f)]) == 0
    return str(f)


def test_reads_what_mbs_irregularity_writes_with_its_sign(tmp_path):
    from mbs.excitation.irregularity import sample
    f = _irr_file(tmp_path)
    prof = read(f)
    ref = sample("german-low", 300.0, seed=4)          # positive = rail lower, as the model's z_v
    assert prof.dx == pytest.approx(0.05) and prof.x[0] == -30.0
    assert np.allclose(prof.z, ref(prof.x), atol=1e-11)


def test_sign_convention_is_that_of_a_rail_dip(tmp_path):
    # a raised-cosine dip written as a profile (positive = lower) gives the wheels the same input
    # as the same dip given by --rail-dip
    x = np.arange(-25.0, 150.0, 0.01)
    d, L, x0 = 2e-3, 1.0, 40.0
    z = np.where(abs(x - x0) < L / 2, 0.5 * d * (1 + np.cos(2 * np.pi * (x - x0) / L)), 0.0)
    f = _csv(tmp_path / "dip.csv", x, z)
    kw = dict(speed_kmh=180, duration=1.5, track="rigid")
    a = build(Scenario(profile=f, profile_start=-25.0, **kw)).zv
    b = build(Scenario(irregularity="none", rail_dips=((x0, d, L),), **kw)).zv
    # equal up to the constant the reader removes (the file's mean level)
    assert np.ptp(a - b) < 1e-4 * d and np.ptp(a) == pytest.approx(d, rel=1e-3)
    assert np.array_equal(np.argmax(a, axis=0), np.argmax(b, axis=0))    # a dip, not a bump


def test_left_right_mm_and_positive_up_columns(tmp_path):
    x = np.arange(0.0, 50.0, 0.1)
    left, right = 1.0 * np.sin(x), 3.0 * np.sin(x)                       # mm
    prof = read(_csv(tmp_path / "lr.csv", x, [left, right], "x_m,left_mm,right_mm"))
    assert np.allclose(prof.z, 2e-3 * np.sin(x)) and any("averaged" in n for n in prof.notes)
    up = read(_csv(tmp_path / "up.csv", x, 1e-3 * np.sin(x), "x [m],level_up [m]"))
    assert np.allclose(up.z, -1e-3 * np.sin(x)) and any("flipped" in n for n in up.notes)


@pytest.mark.parametrize("make,fragment", [
    (lambda x, z: (x, np.where(np.arange(x.size) == 30, np.nan, z)), "line 32: NaN"),
    (lambda x, z: (np.where(np.arange(x.size) == 30, x[29], x), z), "line 32: duplicate position"),
    (lambda x, z: (np.where(np.arange(x.size) == 30, x[28] - 0.05, x), z), "positions must increase"),
    (lambda x, z: (x, z * 1e3), "look like millimetres"),
    (lambda x, z: (x[:10], z[:10]), "at least 16 needed"),
])
def test_bad_profiles_refused(tmp_path, make, fragment):
    x = np.arange(0.0, 300.0, 0.1)
    z = 1e-3 * np.cos(2 * np.pi * x / 7.0)
    f = _csv(tmp_path / "bad.csv", *make(x, z))
    with pytest.raises(ParameterError, match=fragment):
        Scenario(profile=f, duration=1.0)


def test_unreadable_too_short_and_too_coarse(tmp_path, capsys):
    with pytest.raises(ParameterError, match="cannot read"):
        Scenario(profile=str(tmp_path / "none.csv"))
    (tmp_path / "text.csv").write_text("x,z\n" + "1,a\n" * 20)
    with pytest.raises(ParameterError, match="line 2: 'a' is not a number"):
        Scenario(profile=str(tmp_path / "text.csv"))
    x = np.arange(0.0, 100.0, 0.5)
    f = _csv(tmp_path / "short.csv", x, 1e-3 * np.sin(x / 10))
    with pytest.raises(ParameterError, match=r"covers 99\.5 m .*at 250 km/h for 10 s the wheels need 714\.8 m"):
        Scenario(profile=f)
    with pytest.raises(ParameterError, match="spacing 0.5 m is too coarse for the shortest wavelength 1 m"):
        Scenario(profile=f, duration=1.0, wavelengths=(1.0, 20.0))
    assert main(["simulate", "--profile", f, "--engine", "newmark"]) == 2
    assert "wheels need 714.8 m" in capsys.readouterr().err
    with pytest.raises(ParameterError, match="not both"):
        Scenario(profile=f, irregularity="german-low", duration=0.5)


def test_round_trip_through_mbs_irregularity_gives_the_same_metrics(tmp_path):
    # the file of `mbs irregularity` (seed 4, dx 0.05 m), placed where it was sampled, against the
    # run on the spectrum and seed itself: the wheel inputs differ by the cubic interpolation
    # between the file's samples (0.05 m) and the 0.025 m grid of the sampled profile only
    f = _irr_file(tmp_path, start=-30.0, length=140.0)
    kw = dict(speed_kmh=250, duration=1.5, discard=0.3)
    ref = Scenario(irregularity="german-low", seed=4, **kw)
    meas = Scenario(profile=f, profile_start=-30.0, **kw)
    zr, zm = build(ref).zv, build(meas).zv
    # the reader removes the file's mean level (a constant offset moves the static state only)
    assert np.ptp(zm - zr) < 2e-4 * np.max(np.abs(zr))
    a = simulate(ref, engine="newmark", progress=False).metrics()
    b = simulate(meas, engine="newmark", progress=False).metrics()
    for k in ("motor1_z_acc_rms", "motor1_clearance_rms", "carbody_z_acc_rms", "wheel1_force_max",
              "frame1_z_acc_rms", "motor1_pitch_acc_rms"):
        assert b[k] == pytest.approx(a[k], rel=1e-5), k          # measured: 1e-6 and below


def test_round_trip_on_exudyn_too(tmp_path):
    f = _irr_file(tmp_path, start=-30.0, length=80.0)
    kw = dict(speed_kmh=250, duration=0.4, track="rigid")
    a = simulate(Scenario(irregularity="german-low", seed=4, **kw), engine="exudyn", progress=False)
    b = simulate(Scenario(profile=f, profile_start=-30.0, **kw), engine="exudyn", progress=False)
    for k in ("motor1_z_acc_rms", "wheel1_force_max", "carbody_z_acc_rms"):
        assert b.metrics()[k] == pytest.approx(a.metrics()[k], rel=1e-5), k


def test_cosine_profile_against_the_linear_transfer_function(tmp_path):
    # z = A cos(2 pi x / lambda) at v: the wheel force and motor acceleration are harmonics at
    # v / lambda whose amplitudes are |H| A, H the linearised model's transfer function
    # (the spectral engine's, rigid track, no unbalance); A small so that the contact stays linear
    from mbs.engines.spectral.linear import LINEAR_SYMBOLS, _design_split
    from mbs.engines.spectral.system import LinearSystem
    lam, A, v_kmh = 4.0, 2e-5, 180.0
    v = v_kmh / 3.6
    x = np.arange(-25.0, 230.0, 0.01)
    f = _csv(tmp_path / "cos.csv", x, A * np.cos(2 * np.pi * x / lam))
    sc = Scenario(profile=f, profile_start=-25.0, speed_kmh=v_kmh, duration=4.0, discard=2.0,
                  track="rigid", params=Parameters().replace(e=0.0))
    res = simulate(sc, engine="newmark", progress=False)
    w = 2 * np.pi * v / lam
    lin, values = _design_split(sc)
    H = LinearSystem(sc, values, LINEAR_SYMBOLS, lin).irregularity_transfer(np.array([[w]]))
    t = res.t[res.window]
    basis = np.column_stack([np.cos(w * t), np.sin(w * t), np.ones_like(t)])
    # (lambda = 4 m puts the bogies 18 m apart in antiphase: the car body's bounce cancels)
    for name in ("wheel1_force", "wheel3_force", "motor1_z_acc", "motor2_z_acc", "frame1_z_acc"):
        y = res.signal(name)[res.window]
        c = np.linalg.lstsq(basis, y, rcond=None)[0]
        amp = np.hypot(c[0], c[1])
        resid = np.std(y - basis @ c)
        # measured: within 0.05 % (the trapezoidal rule's period error at this dt is 0.05 %)
        assert amp == pytest.approx(abs(H[name][0, 0]) * A, rel=2e-3), name
        assert resid < 2e-3 * amp, name                     # a pure line at v / lambda


def test_spectral_engine_uses_the_profiles_welch_psd(tmp_path):
    # a long profile of a known spectrum: the spectral engine on its Welch PSD gives the RMS of
    # the spectral engine on the spectrum itself, within the Welch estimate's scatter
    f = _irr_file(tmp_path, start=-30.0, length=4000.0, dx=0.1, spectrum="german-high", seed=2)
    ref = simulate(Scenario(irregularity="german-high", speed_kmh=200, wavelengths=(1.0, 50.0)),
                   engine="spectral")
    meas = simulate(Scenario(profile=f, speed_kmh=200, wavelengths=(1.0, 50.0)), engine="spectral")
    for k in ("motor1_z_acc_rms", "carbody_z_acc_rms", "wheel1_force_std"):
        assert meas.metrics()[k] == pytest.approx(ref.metrics()[k], rel=0.03), k          # measured: 1.1 % and below
    assert "profile irr.csv: 4000.0 m, dx 0.1 m, band-pass filtered to 1-50 m" in meas.summary()


def test_cli_summary_names_length_sampling_band_rms_and_part_used(tmp_path, capsys):
    f = _irr_file(tmp_path, start=-30.0, length=120.0)
    assert main(["simulate", "--engine", "newmark", "--track", "rigid", "--duration", "0.5",
                 "--quiet", "--profile", f]) == 0
    out = capsys.readouterr().out
    assert "profile irr.csv: 120.0 m, dx 0.05 m, as measured, RMS" in out
    assert "used x = -30.0 to 25.1 m" in out           # first sample under the last wheelset
    # each RMS names its band: the file's own over all it holds (what `mbs irregularity`
    # reports for it), and the default band's, said to be neither asked for nor applied
    z = np.loadtxt(f, delimiter=",", comments="#", skiprows=2)[:, 1]
    assert (f"RMS {np.std(z) * 1e3:.3f} mm over every wavelength it holds (0.1-120 m) and "
            in out)
    assert "(the default band, not asked for with --wavelengths and not applied" in out


@pytest.mark.parametrize("header,scale", [("x_m,z_m", 1.0), ("x [m],z [m]", 1.0),
                                          ("position (m),level (mm)", 1e-3),
                                          ("x_m,z_mm_positive_down", 1e-3)])
def test_plain_and_unit_labelled_headers(tmp_path, header, scale):
    x = np.arange(0.0, 40.0, 0.1)
    z = np.sin(x) * (1e-3 / scale)
    prof = read(_csv(tmp_path / "h.csv", x, z, header))
    assert np.allclose(prof.z, 1e-3 * np.sin(x))


def test_commented_header_and_npz_forms(tmp_path):
    import json
    x = np.arange(0.0, 40.0, 0.1)
    z = 1e-3 * np.sin(x)
    f = tmp_path / "c.csv"
    np.savetxt(f, np.column_stack([x, z]), delimiter=",", comments="",
               header="# german-low, seed 1; x: track position [m], z: vertical irregularity [m], "
                      "z positive down (rail below its design level)\nx,z")
    assert np.allclose(read(f).z, z)
    g = tmp_path / "p.npz"
    np.savez(g, x=x, z=z * 1e3, units=np.array(json.dumps({"units": {"x": "m", "z": "mm"}})))
    assert np.allclose(read(g).z, z)
