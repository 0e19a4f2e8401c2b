"""The rail's beam theory (Euler-Bernoulli or Timoshenko), its damping and the track receptance
(mbs.physics.rail, mbs.physics.track_receptance, mbs.analysis.receptance, `mbs receptance`)."""
import json

import numpy as np
import pytest

from mbs import Parameters, Scenario
from mbs.analysis.receptance import point_receptance
from mbs.physics.rail import EB_RAIL_BAND_HZ, rail_modal, rail_modes, timoshenko_branches
from mbs.physics.scenario import scenario_track
from mbs.physics.track import build_track
from mbs.util.errors import ParameterError

P = Parameters()


def textbook_frequencies(p, L, n):
    """Hinged-hinged Timoshenko beam (Timoshenko 1921; Han, Benaroya & Wei 1999, J. Sound Vib.
    225: 935-988), written with the material constants: for a_n = n pi / L the two roots w^2 of
    (rho^2 I / (kappa G)) w^4 - (rho A + rho I a^2 + rho E I a^2 / (kappa G)) w^2 + E I a^4 = 0."""
    rho = p.mr / p.Ar
    a = n * np.pi / L
    coeffs = [rho**2 * p.Iy / (p.kappa_r * p.Gr),
              -(rho * p.Ar + rho * p.Iy * a**2 + rho * p.E * p.Iy * a**2 / (p.kappa_r * p.Gr)),
              p.E * p.Iy * a**4]
    return np.sort(np.roots(coeffs).real)


@pytest.mark.parametrize("n", [1, 2, 5, 20])
def test_simply_supported_timoshenko_span_both_branches(n):
    """Both branches against the textbook frequency equation of one span (ls), to 1e-10; the
    bending branch below Euler-Bernoulli's, the shear branch above the cut-on sqrt(kGA / rho I)."""
    lo, hi = textbook_frequencies(P, P.ls, n)
    w1, w2, _ = timoshenko_branches(P, np.array([n * np.pi / P.ls]))
    assert w1[0] == pytest.approx(lo, rel=1e-10) and w2[0] == pytest.approx(hi, rel=1e-10)
    eb = P.E * P.Iy / P.mr * (n * np.pi / P.ls) ** 4
    assert lo < eb and hi > P.kappa_r * P.Gr * P.Ar / (P.mr * P.Iy / P.Ar)


def test_window_rail_modes_are_the_bending_branch_with_its_modal_mass():
    """With the pads removed the window's rail modes are the free span's: K_kk / M_kk the
    textbook bending branch; M_kk the branch's modal mass, checked as the residue of the exact
    two-field (deflection, rotation) receptance of that sine load at its resonance."""
    p = P.replace(Kp=0.0, Cp=0.0)
    N, NM = 10, 40
    trk = build_track(p, N, NM, rail="timoshenko")
    L = N * p.ls
    rail = slice(0, NM)
    Kr, Mr = np.diag(trk.K[rail, rail]), np.diag(trk.M[rail, rail])
    assert np.abs(trk.K[rail, rail] - np.diag(Kr)).max() == 0.0
    for n in (1, 7, 30):
        assert Kr[n - 1] / Mr[n - 1] == pytest.approx(textbook_frequencies(p, L, n)[0], rel=1e-10)
        a = n * np.pi / L
        kGA, EI, rI = p.kappa_r * p.Gr * p.Ar, p.E * p.Iy, p.mr * p.Iy / p.Ar
        w2 = Kr[n - 1] / Mr[n - 1]
        eps = 1e-7
        w = np.sqrt(w2 * (1 - eps))
        D = np.array([[kGA * a**2 - p.mr * w**2, -kGA * a], [-kGA * a, kGA + EI * a**2 - rI * w**2]])
        H = np.linalg.inv(D)[0, 0]                 # W per unit amplitude of the load p sin(a x)
        # the modal model: W = P / (mr m_k (w_k^2 - w^2))
        assert H * p.mr * Mr[n - 1] * (w2 - w**2) == pytest.approx(1.0, rel=1e-5)
    # the Euler rail keeps the paper's unit modal mass and E Iy / mr a^4
    m, k, c = rail_modal(P, "euler-bernoulli", 5, L)
    assert np.all(m == 1.0) and np.all(c == 0.0)
    assert k == pytest.approx(P.E * P.Iy / P.mr * (np.arange(1, 6) * np.pi / L) ** 4, rel=1e-14)


def test_rail_loss_factor_is_modal_damping_eta_k_at_resonance():
    p = P.replace(eta_r=0.02)
    m, k, c = rail_modal(p, "timoshenko", 30, 36.0)
    w = np.sqrt(k / m)
    assert c * w == pytest.approx(0.02 * k, rel=1e-12)      # c w_k = eta K_k


@pytest.mark.parametrize("rail", ["euler-bernoulli", "timoshenko"])
def test_block_receptance_matches_the_dense_window(rail):
    """The block + Woodbury receptance against a dense solve of the physical window (ballasted,
    with the shear chain's rank-2 term and rail damping)."""
    p = P.replace(eta_r=0.02)
    trk = build_track(p, 12, 36, rail=rail)
    x = np.array([3.3, 3.6, 4.05])
    f = np.array([20.0, 150.0, 900.0, 1500.0])
    H = trk.receptance_at_rest(x, f)
    Z = np.zeros((x.size, trk.n))
    Z[:, :trk.NM] = trk.modes_at(x)
    for k, fk in enumerate(f):
        om = 2 * np.pi * fk
        D = trk.K + 1j * om * trk.C - om**2 * trk.M
        ref = Z @ np.linalg.solve(D, Z.T.astype(complex))
        assert np.abs(H[k] - ref).max() < 1e-9 * np.abs(ref).max()


# the mid-span pinned-pinned peak of the peer code (rolland, issue 41): Timoshenko and Euler
PINNED_PINNED = {("slab", "timoshenko"): 941.0, ("ballasted", "timoshenko"): 1068.0,
                 ("slab", "euler-bernoulli"): 1228.8, ("ballasted", "euler-bernoulli"): 1442.1}


@pytest.mark.parametrize("track,rail", list(PINNED_PINNED))
def test_pinned_pinned_resonance_against_the_peer_code(track, rail):
    """Within 1 % of the peer code's (measured: Timoshenko 944.9 Hz slab, 1073.0 Hz ballasted,
    +0.4 / +0.5 %, kappa_r = 0.4 where the peer's figures fit 0.39, docs/rail.md; Euler 1228.9
    and 1443.5 Hz); the Timoshenko rail's 23-26 % below the Euler rail's."""
    rec = point_receptance(Scenario(track=track, rail=rail, duration=0.01),
                           np.array([100.0, 1000.0]))
    fpp = rec.resonances["pinned_pinned"]
    assert fpp == pytest.approx(PINNED_PINNED[track, rail], rel=0.01)
    # the peak is the span's: within 0.3 % of one simply supported span's first frequency
    assert fpp == pytest.approx(rec.resonances["span_simply_supported"], rel=3e-3)


@pytest.mark.parametrize("track", ["ballasted", "slab"])
def test_euler_band_edge(track):
    """EB_RAIL_BAND_HZ: below it the Euler and Timoshenko point receptances (over a support and
    at mid-span) agree within 1 dB on both default tracks; just above it (ballasted, mid-span)
    they do not. At low frequency the Timoshenko rail is 4-8 % softer."""
    f = np.arange(10.0, EB_RAIL_BAND_HZ + 1.0, 10.0)
    H = {}
    for rail in ("euler-bernoulli", "timoshenko"):
        w = scenario_track(Scenario(track=track, rail=rail, duration=0.01))
        i0 = w.N // 2
        H[rail] = w.receptance_at_rest([(i0 + 0.5) * w.ls, (i0 + 1.0) * w.ls],
                                       np.append(f, 1.05 * EB_RAIL_BAND_HZ))
    dB = 20 * np.log10(np.abs(H["euler-bernoulli"]) / np.abs(H["timoshenko"]))
    assert np.abs(dB[:-1, 0, 0]).max() < 1.0 and np.abs(dB[:-1, 1, 1]).max() < 1.0
    soft = np.abs(H["timoshenko"][0]) / np.abs(H["euler-bernoulli"][0])
    assert 1.03 < soft[0, 0] < 1.09 and 1.03 < soft[1, 1] < 1.09
    if track == "ballasted":
        assert abs(dB[-1, 1, 1]) > 1.0


def test_rail_option_is_validated_and_refused_where_ignored():
    with pytest.raises(ParameterError, match="rail must be one of"):
        Scenario(rail="rayleigh")
    with pytest.raises(ParameterError, match="rail: the rigid track has no rail beam"):
        Scenario(track="rigid", rail="timoshenko")
    with pytest.raises(ParameterError, match="kappa_r"):
        scenario_track(Scenario(rail="timoshenko", n_sleepers=50, duration=0.01,
                                params=P.replace(kappa_r=0.0)))
    assert Scenario(track="rigid").inputs()["rail"] is None
    assert Scenario(rail="timoshenko").inputs()["rail"] == "timoshenko"


def test_spectral_receptance_cache_keys_on_the_rail():
    from mbs.engines.spectral import receptance as r
    eb, tim = Scenario(duration=0.01), Scenario(duration=0.01, rail="timoshenko")
    k_eb, k_tim = r._key_text(eb, 4096.0), r._key_text(tim, 4096.0)
    assert k_eb != k_tim and json.loads(k_tim)["rail"] == "timoshenko"
    assert json.loads(k_eb)["version"] >= 3
    damped = Scenario(duration=0.01, params=P.replace(eta_r=0.02))
    assert r._key_text(damped, 4096.0) != k_eb                 # eta_r is a track symbol
    slab = r._key_text(Scenario(track="slab", rail="timoshenko", duration=0.01), 4096.0)
    assert slab != r._key_text(Scenario(track="slab", duration=0.01), 4096.0)


def test_euler_rail_beyond_its_band_warns():
    """Criterion (mbs.physics.rail_validity): the excitation's highest frequency above
    EB_RAIL_BAND_HZ with the Euler rail; impacts and kinks (sharp flats, dipped joints) always."""
    from mbs.physics.discretisation import discretisation_warnings as dw
    from mbs.physics.rail_validity import excitation_frequency
    flat = Scenario(speed_kmh=100.0, wheel_flats=((1, 0.04),), dt=1e-4)
    (w,) = dw(flat, "newmark")
    assert "Euler-Bernoulli rail's band" in w and "--rail timoshenko" in w
    assert dw(flat.replace(rail="timoshenko"), "newmark") == []
    assert dw(Scenario(), "newmark") == []                    # 2 m at 250 km/h: 35 Hz
    v, R = Scenario().speed, P.R
    n_hi = int(np.ceil(EB_RAIL_BAND_HZ * 2 * np.pi * R / v)) + 1
    poly = Scenario(wheel_polygons=((1, n_hi, 1e-5),), dt=1e-4)
    assert excitation_frequency(poly) > EB_RAIL_BAND_HZ and dw(poly, "newmark")
    assert dw(Scenario(wheel_polygons=((1, n_hi - 2, 1e-5),), dt=1e-4), "newmark") == []
    assert excitation_frequency(Scenario(rail_dips=((10.0, 1e-3, 1.0, "joint"),))) == np.inf
    assert excitation_frequency(Scenario(rail_dips=((10.0, 1e-3, 1.0),))) == pytest.approx(2 * v)


def test_receptance_command_writes_json_and_plot(tmp_path):
    from mbs.cli import main
    js, png = tmp_path / "r.json", tmp_path / "r.png"
    assert main(["receptance", "--track", "slab", "--rail", "euler-bernoulli", "--freq", "50",
                 "1500", "--n-freq", "60", "--json", str(js), "--plot", str(png)]) == 0
    d = json.loads(js.read_text())
    assert len(d["f"]) == 60 and d["f"][0] == pytest.approx(50.0)
    for p in ("over_support", "mid_span"):
        assert len(d[p]["magnitude"]) == 60 and len(d[p]["phase"]) == 60
        assert 1e-10 < min(d[p]["magnitude"]) and max(d[p]["magnitude"]) < 1e-7
        assert all(-np.pi <= ph <= np.pi for ph in d[p]["phase"])
    assert d["resonances"]["pinned_pinned"] == pytest.approx(1228.8, rel=0.01)
    assert d["outside_validity"] is True and "Euler-Bernoulli" in d["warnings"][0]   # 1500 Hz
    assert png.stat().st_size > 10000 and not list(tmp_path.glob(".*tmp*"))


def test_moving_load_receptance_tends_to_the_bay_average_at_rest():
    """The spectral engine's moving-load receptance (impulse runs of the travelling window,
    averaged over RECEPTANCE_POSITIONS starts across a bay) at a very low speed: the wheel moves
    0.04 mm per 0.1 ms and a few cm while the track's response dies out, so its own entry tends
    to the at-rest point receptance (block solves, a different method) averaged over the
    positions the impulses start at, x_1 + m ls / RECEPTANCE_POSITIONS. Within 0.1 % at 5 km/h
    (measured 1e-4; 1.1e-3 at 20 km/h at the 51.6 Hz resonance), and at speed 0 (one position)
    the two methods agree to 1e-4."""
    from mbs.engines.spectral import receptance as moving
    from mbs.physics.scenario import wheel_schedule
    f = np.array([20.0, 51.6, 100.0, 146.0, 300.0, 450.0])
    for v in (0.0, 5.0):
        sc = Scenario(track="ballasted", speed_kmh=v, duration=1.0)
        R = moving.track_receptance(sc, 2 * np.pi * 500.0).at(2 * np.pi * f)[:, 0, 0]
        trk = scenario_track(sc)
        dt = moving.RECEPTANCE_DT
        x1 = wheel_schedule(sc.replace(dt=dt, duration=20 * dt, discard=0.0), trk,
                            np.array([0.0, dt]))[0][1, 0]
        n = moving.RECEPTANCE_POSITIONS if v > 0 else 1
        xs = x1 + np.arange(n) * trk.ls / n
        H = np.mean([trk.receptance_at_rest([x], f)[:, 0, 0] for x in xs], axis=0)
        np.testing.assert_allclose(np.abs(R), np.abs(H), rtol=1e-3 if v else 1e-4)
        np.testing.assert_allclose(np.angle(R), np.angle(H), atol=1e-3 if v else 1e-4)
    # the bay average lies between the extremes, over a support and at mid-span
    assert np.all(np.abs(R) > 0.99 * np.abs(trk.receptance_at_rest(xs, f)).min(axis=(1, 2)))


def test_receptance_command_at_speed(tmp_path):
    from mbs.cli import main
    js, png = tmp_path / "v.json", tmp_path / "v.png"
    assert main(["receptance", "--track", "slab", "--freq", "20", "400", "--n-freq", "40",
                 "--speed", "200", "--json", str(js), "--plot", str(png)]) == 0
    d = json.loads(js.read_text())
    assert d["speed_kmh"] == 200.0 and d["moving_load"]["x"] is None
    assert len(d["moving_load"]["magnitude"]) == 40 and len(d["moving_load"]["phase"]) == 40
    # below the pinned-pinned band the bay average sits close to both points at rest
    m, o, s = (np.array(d[p]["magnitude"]) for p in ("moving_load", "over_support", "mid_span"))
    assert np.all(m > 0.9 * np.minimum(o, s)) and np.all(m < 1.1 * np.maximum(o, s))
    assert png.stat().st_size > 10000
    assert main(["receptance", "--speed", "700"]) == 2
    assert main(["receptance", "--speed", "0.5"]) == 2     # the runs would grow as 1 / speed


def test_receptance_command_refuses_bad_input(tmp_path, capsys):
    from mbs.cli import main
    params = tmp_path / "p.json"
    params.write_text("{}")
    cases = [(["--slab-base", "elastic"], "--slab-base"), (["--freq", "100", "10"], "--freq"),
             (["--json", str(params), "--params", str(params)], "--params input"),
             (["--json", str(tmp_path / "a.json"), "--plot", str(tmp_path / "a.txt")], "--plot"),
             (["--set", "eta_r=-1"], "eta_r")]
    for extra, what in cases:
        assert main(["receptance", *extra]) == 2, extra
        assert what in capsys.readouterr().err, extra


def nrms(x, ref):
    return np.sqrt(np.mean((x - ref) ** 2)) / np.sqrt(np.mean((ref - ref.mean()) ** 2))


@pytest.mark.parametrize("track", ["ballasted", "slab"])
def test_newmark_and_exudyn_agree_on_the_timoshenko_rail(track):
    """The same equations (Exudyn's small-angle kinematics) to 1e-6, as on the Euler rail
    (tests/test_reference_engines.py, tests/test_slab.py), with the rail's loss factor on; and
    the rail matters: the Euler rail's wheel force differs by more than 1e-3."""
    pytest.importorskip("exudyn")
    from mbs import simulate
    sc = Scenario(track=track, rail="timoshenko", duration=0.2, seed=3,
                  params=P.replace(eta_r=0.02))
    a = simulate(sc, "newmark", progress=False)
    b = simulate(sc, "exudyn", progress=False, kinematics="small-angle")
    for name in ("carbody_z_acc", "frame1_z_acc", "wheelset1_z_acc", "motor1_z_acc",
                 "motor1_pitch_acc", "wheel1_force", "wheel4_force", "rail1_deflection"):
        assert nrms(b.signal(name), a.signal(name)) < 1e-6, name
    eb = simulate(sc.replace(rail="euler-bernoulli"), "newmark", progress=False)
    assert nrms(eb.signal("wheel1_force"), a.signal("wheel1_force")) > 1e-3


def test_spectral_engine_paired_with_newmark_on_the_timoshenko_rail():
    """A seed's own spectral lines through the linearised model (its moving-load receptance from
    impulse runs of the Timoshenko window) against the Newmark RMS of that seed: within 1 %, as
    tests/test_spectral.py holds the Euler rail (the 48-seed ensemble: the next test).

    The wheel forces: the spectral engine averages the receptance over a bay and has no
    sleeper-passing (parametric) force; the Timoshenko rail, softer between the sleepers, makes
    that force 3.5 times the Euler rail's (std 850 N against 243 N on a smooth track, 250 km/h),
    which alone puts the time-domain std 1.2 % above the paired one (0.1 % on the Euler rail). It
    is taken out in quadrature (a different frequency: uncorrelated), measured on the smooth track."""
    from mbs import simulate
    from mbs.engines import spectral
    sc = Scenario(rail="timoshenko", duration=16.0, discard=6.0, params=P.replace(eta_r=0.02))
    paired = spectral.paired_rms(sc, 3, warp=True)
    res = simulate(sc.replace(seed=3), "newmark", progress=False)
    smooth = simulate(sc.replace(irregularity="none", duration=3.0, discard=1.0), "newmark",
                      progress=False)
    m = res.metrics()
    td = {}
    for n in paired:
        if n.endswith("_force") and n.startswith("wheel"):
            rough, parametric = (float(np.std(r.signal(n)[r.window])) for r in (res, smooth))
            assert parametric > 0.1 * rough                  # the reason for the correction
            td[n] = np.sqrt(rough**2 - parametric**2)
        else:
            td[n] = float(np.std(res.signal(n)[res.window])) if n.endswith("_force") else m[f"{n}_rms"]
    worst = max(abs(paired[n] / td[n] - 1) for n in paired)
    assert worst < 0.01, {n: round(paired[n] / td[n] - 1, 4) for n in paired}


def test_spectral_engine_against_an_ensemble_on_the_timoshenko_rail():
    """As tests/test_spectral.py's 48-seed check on the Euler rail: the spectral engine's
    expected RMS (std for the wheel forces) against the mean of 48 Newmark realisations of 10 s
    (statistics after 1 s), 250 km/h, Timoshenko rail: within 3 % and within three standard
    errors of the mean (plus 1e-3 of it); for the wheel forces the sleeper-passing force the
    spectral engine lacks is taken out in quadrature, as in the paired check above (left in, it
    put the paired check's wheel-force std 1.0-1.3 % above). Undamped rail (eta_r = 0; 0.02
    gives the same to 1e-4). Measured: worst motor2_pitch_acc +2.7 % (1.9 standard errors),
    wheel forces +0.1 to +0.4 % (docs/rail.md)."""
    from mbs import simulate
    from mbs.engines import spectral
    from tests.test_spectral import check_ensemble
    sc = Scenario(rail="timoshenko", duration=10.0, discard=1.0)
    expected = spectral.solve(sc).metrics()
    names = [k[:-4] for k in expected if k.endswith("_rms")] + [f"wheel{i}_force" for i in range(1, 5)]
    smooth = simulate(sc.replace(irregularity="none", duration=3.0, discard=1.0), "newmark",
                      progress=False)
    parametric = {n: float(np.std(smooth.signal(n)[smooth.window])) for n in names
                  if n.endswith("_force")}
    samples = {n: [] for n in names}
    for seed in range(48):
        res = simulate(sc.replace(seed=seed), "newmark", progress=False)
        m = res.metrics()
        for n in names:
            if n.endswith("_force"):
                samples[n].append(np.sqrt(np.std(res.signal(n)[res.window]) ** 2 - parametric[n] ** 2))
            else:
                samples[n].append(m[f"{n}_rms"])
    check_ensemble(expected, samples)


def test_rail_loss_factor_converges_the_pinned_pinned_peak():
    """Undamped, the mid-span peak height doubles with the window (the pinned-pinned mode barely
    touches the supports, so only the window's ends limit it; measured 7.7e-9, 1.55e-8, 3.1e-8
    m/N for 60, 120, 240 bays, slab); with eta_r = 0.02 it is converged (3.07e-9, 3.10e-9,
    3.11e-9), and so is its frequency (946.1, 946.5, 946.4 Hz)."""
    peak = {}
    for eta in (0.0, 0.02):
        for N in (60, 120):
            sc = Scenario(track="slab", rail="timoshenko", n_sleepers=N, duration=0.01,
                          params=P.replace(eta_r=eta))
            r = point_receptance(sc, np.array([100.0, 200.0]), ("mid_span",))
            fpp = r.resonances["pinned_pinned"]
            peak[eta, N] = (fpp, abs(scenario_track(sc).receptance_at_rest([r.x["mid_span"]],
                                                                            [fpp])[0, 0, 0]))
    assert peak[0.0, 120][1] > 1.5 * peak[0.0, 60][1]
    assert peak[0.02, 120][1] == pytest.approx(peak[0.02, 60][1], rel=0.03)
    assert peak[0.02, 120][0] == pytest.approx(peak[0.02, 60][0], rel=1e-3)


@pytest.mark.parametrize("m", [1, 3, 4, 5, 8])
def test_rail_modes_are_the_sines_for_any_number_of_wheels(m):
    """The recurrence runs the wheels four at a time: each count (a partial group too) gives
    scale sin(k pi x / L), zero off the span, and leaves the entries off ``pos`` alone."""
    L, scale, NM = 60.0, 0.13, 180
    xi = np.linspace(-2.0, 63.0, m)           # wheels before, on and past the span
    pos = np.arange(NM) * 2                   # a layout with gaps, as the track basis' work layout
    Z = np.full((m, 2 * NM), 7.0)
    rail_modes(xi, L, scale, Z, pos)
    on = (xi >= 0) & (xi <= L)
    ref = np.where(on[:, None], scale * np.sin(np.outer(xi, np.arange(1, NM + 1)) * np.pi / L), 0.0)
    assert np.abs(Z[:, pos] - ref).max() < 1e-13
    assert (Z[:, pos + 1] == 7.0).all()
