"""Local defects (rail dips, wheel flats, wheel polygons) and the irregularity amplitude scale:
geometry against formulas typed here, the excitation frequency in the responses, the spectral
engine's polygon lines against the time domain, both time-domain engines on impacts, refusal of
bad values (docs/excitations.md)."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest

from mbs import Parameters, ParameterError, Scenario, build, simulate
from mbs.cli import main
from mbs.engines import spectral
from mbs.physics.scenario import wheel_offsets

R = 0.4575          # default wheel radius (m)
QUIET = dict(irregularity="none", rotor_speed=0.0)


def s_wheels(m):
    return m.scenario.speed * m.t[:, None] - wheel_offsets(m.scenario.params)[None, :]


def test_rail_dip_is_a_raised_cosine_under_every_wheel():
    sc = Scenario(speed_kmh=100.0, duration=1.0, track="rigid", rail_dips=((6.0, 2e-3, 0.8),), **QUIET)
    m = build(sc)
    s = s_wheels(m)
    u = s - 6.0
    expect = np.where(np.abs(u) < 0.4, 1e-3 * (1 + np.cos(np.pi * u / 0.4)), 0.0)
    assert np.allclose(m.zv, expect, rtol=0, atol=1e-15)
    assert m.zv.max() == pytest.approx(2e-3, rel=1e-4)      # the bottom is reached (dt fine)


def test_dipped_joint_is_a_v():
    sc = Scenario(speed_kmh=100.0, duration=1.0, track="rigid",
                  rail_dips=((8.0, 4e-3, 2.0, "joint"),), **QUIET)
    m = build(sc)
    u = s_wheels(m) - 8.0
    assert np.allclose(m.zv, np.clip(4e-3 * (1 - np.abs(u)), 0, None), rtol=0, atol=1e-15)


def test_rounded_flat_geometry_and_gentler_impact():
    """The worn flat: a haversine drop of depth L^2/(16 R) centred where the sharp flat's middle
    is, smooth (no kink); at low speed its impact is far below the sharp flat's of the same
    length, and both exceed the static load."""
    L = 0.06
    sc = Scenario(speed_kmh=36.0, duration=1.0, dt=1e-4, track="rigid",
                  wheel_flats=((2, L, "rounded"),), **QUIET)
    m = build(sc)
    s, z = s_wheels(m)[:, 1], m.zv[:, 1]
    D = L**2 / (16 * R)
    assert z.max() == pytest.approx(D, rel=1e-4)
    k = np.round((s - math.pi * R) / (2 * math.pi * R))
    d = s - (math.pi * R + 2 * math.pi * R * k)
    inside = np.abs(d) < L / 2
    assert np.allclose(z[inside], 0.5 * D * (1 + np.cos(2 * np.pi * d[inside] / L)), atol=1e-15)
    assert np.all(z[~inside] == 0.0)
    slope = np.diff(z) / np.diff(s)
    assert np.abs(np.diff(slope)).max() < 2 * np.pi**2 * D / L**2 * 2 * np.diff(s).max() * 1.01
    peaks = {}
    for shape in ("sharp", "rounded"):
        run = simulate(Scenario(speed_kmh=30.0, duration=0.4, dt=1e-4, wheel_flats=((1, 0.04, shape),),
                                **QUIET), engine="newmark", progress=False)
        peaks[shape] = run.metrics()["wheel1_force_max"]
    P0 = Parameters().static_wheel_load
    assert P0 < peaks["rounded"] < P0 + 0.5 * (peaks["sharp"] - P0)


def test_wheel_flat_geometry():
    L = 0.04
    sc = Scenario(speed_kmh=36.0, duration=1.0, dt=1e-4, track="rigid",
                  wheel_flats=((2, L),), **QUIET)
    m = build(sc)
    s = s_wheels(m)[:, 1]
    z = m.zv[:, 1]
    assert not np.any(m.zv[:, [0, 2, 3]])                  # only wheelset 2
    depth = R - math.sqrt(R**2 - L**2 / 4)                 # sagitta of the chord
    assert depth == pytest.approx(L**2 / (8 * R), rel=1e-3)
    # the middle is a kink of slope L / (2 R): the samples (v dt = 1 mm apart) miss at most this
    assert 0 <= depth - z.max() <= L / (2 * R) * sc.speed * sc.dt
    # the drop is confined to |s - s_k| < L/2 around s_k = pi R + k 2 pi R, once per revolution
    k = np.round((s - math.pi * R) / (2 * math.pi * R))
    d = s - (math.pi * R + 2 * math.pi * R * k)
    assert np.all(z[np.abs(d) >= L / 2] == 0.0)
    assert np.all(z[np.abs(d) < L / 2 - 1e-3] > 0.0)
    hits = np.unique(k[z > 0.5 * depth])
    assert hits.size >= 2 and np.all(np.diff(hits) == 1)
    # pivoting on an edge: the wheel centre stays at R from the edge resting on the rail
    on = np.abs(d) < L / 2
    edge = np.sign(d[on]) * L / 2
    assert np.allclose(np.hypot(d[on] - edge, R - z[on]), R, rtol=0, atol=1e-12)


def test_wheel_polygon_input():
    sc = Scenario(speed_kmh=200.0, duration=0.2, track="rigid",
                  wheel_polygons=((3, 4, 1e-4, 0.7), (3, 9, 2e-5)), **QUIET)
    m = build(sc)
    s = s_wheels(m)[:, 2]
    expect = -1e-4 * np.cos(4 * s / R + 0.7) - 2e-5 * np.cos(9 * s / R)
    assert np.allclose(m.zv[:, 2], expect, rtol=0, atol=1e-15)
    assert not np.any(m.zv[:, [0, 1, 3]])


def test_polygon_frequency_dominates_wheel_force_and_motor():
    """Order 3 at 250 km/h: 3 v / (2 pi R) = 72.5 Hz, alone, then over the German profile."""
    n = 3
    sc = Scenario(speed_kmh=250.0, duration=2.0, discard=0.5, wheel_polygons=((1, n, 2e-4),),
                  **QUIET)
    f0 = n * sc.speed / (2 * math.pi * R)
    res = simulate(sc, "newmark", progress=False)
    # (not motor pitch: its start transient, a mode at 25 Hz with damping ratio ~1e-3, still
    # rings after 2 s and outweighs the line there)
    for name in ("wheel1_force", "motor1_z_acc", "frame1_z_acc"):
        f, S = res.psd(name, nperseg=2048)
        assert abs(f[np.argmax(S[1:]) + 1] - f0) <= f[1], name
    rough = simulate(sc.replace(irregularity="german-low"), "newmark", progress=False)
    f, S = rough.psd("wheel1_force", nperseg=2048)
    assert abs(f[np.argmax(S[1:]) + 1] - f0) <= f[1]


def lock_in(t, y, w):
    """Complex amplitude of y at angular frequency w (a whole number of periods is not needed:
    the window is long against the period)."""
    return 2 * np.mean(y * np.exp(-1j * w * t))


def test_spectral_polygon_line_matches_the_time_domain():
    """Small polygons (linear contact) on wheelsets 1 and 4, orders 3 and 5: the spectral
    engine's line amplitudes against a lock-in of the Newmark histories at the same frequencies
    (the sleeper-passing and start transients are elsewhere in frequency)."""
    sc = Scenario(speed_kmh=250.0, duration=3.0, discard=1.0,
                  wheel_polygons=((1, 3, 2e-5), (4, 5, 1e-5, 1.0)), **QUIET)
    res = simulate(sc, "newmark", progress=False)
    assert res.metrics()["contact_loss_steps"] == 0
    lin, values = spectral._design_split(sc)
    system = spectral.LinearSystem(sc, values, spectral.LINEAR_SYMBOLS, lin)
    w, Y = system.polygon_response(warp_dt=sc.dt)
    assert np.allclose(w, [3 * sc.speed / R, 5 * sc.speed / R])
    t = res.t[res.window]
    # the lines each polygon drives directly (cross-coupled lines, e.g. wheel 1's force at
    # wheel 4's order, are 1e-3 of these and drown in the lock-in's leakage)
    for name, k in (("wheel1_force", 0), ("motor1_z_acc", 0), ("frame1_z_acc", 0),
                    ("carbody_z_acc", 0), ("wheel4_force", 1), ("motor4_z_acc", 1),
                    ("motor4_pitch_acc", 1)):
        y = res.signal(name)[res.window]
        ref = Y[name][0, k]
        got = lock_in(t, y - y.mean(), w[k])
        assert abs(got - ref) < 0.02 * abs(ref), (name, w[k], got, ref)
    # and the engine's own result: its variance holds the lines (at the continuous frequencies)
    _, Yc = system.polygon_response()
    out = simulate(sc, "spectral").metrics()
    for name in ("wheel1_force", "wheel4_force"):
        assert out[f"{name}_std"] == pytest.approx(
            math.sqrt(0.5 * np.sum(np.abs(Yc[name][0]) ** 2)), rel=1e-12)
    assert out["motor4_z_acc_rms"] == pytest.approx(
        math.sqrt(0.5 * np.sum(np.abs(Yc["motor4_z_acc"][0]) ** 2)), rel=1e-12)


def test_irregularity_scale():
    base = Scenario(speed_kmh=250.0, duration=1.5, discard=0.5, rotor_speed=0.0)
    m1, m2 = build(base), build(base.replace(irregularity_scale=2.0))
    assert np.allclose(m2.zv, 2 * m1.zv, rtol=0, atol=1e-15)
    assert not np.any(build(base.replace(irregularity_scale=0.0)).zv)
    a = simulate(base, "spectral").metrics()
    b = simulate(base.replace(irregularity_scale=2.0), "spectral").metrics()
    for k in ("motor1_z_acc_rms", "carbody_z_acc_rms", "wheel1_force_std", "motor2_clearance_rms"):
        assert b[k] == pytest.approx(2 * a[k], rel=1e-12), k
    # time domain: linear up to the Hertz contact's curvature, so about twice
    r1 = simulate(base, "newmark", progress=False).metrics()
    r2 = simulate(base.replace(irregularity_scale=2.0), "newmark", progress=False).metrics()
    assert r2["motor1_z_acc_rms"] / r1["motor1_z_acc_rms"] == pytest.approx(2.0, rel=0.03)
    assert r2["wheel1_force_std"] / r1["wheel1_force_std"] == pytest.approx(2.0, rel=0.03)


@pytest.mark.slow
def test_engines_agree_on_dip_and_flat_impacts():
    """A deep short dip and a 50 mm flat at 120 km/h: both lose contact; the Exudyn and
    Newmark engines solve the same nonlinear model to solver tolerance (tests/test_exudyn.py)."""
    pytest.importorskip("exudyn")
    sc = Scenario(speed_kmh=120.0, duration=0.6, rail_dips=((6.0, 3e-3, 0.4),),
                  wheel_flats=((3, 0.05),), **QUIET)
    ra = simulate(sc, "newmark", progress=False)
    rb = simulate(sc, "exudyn", progress=False)
    # the histories, sample by sample (an RMS or a peak alone would not see a sign or a phase)
    for name in ("wheel1_force", "wheel3_force", "motor1_z_acc", "motor3_z_acc"):
        x, ref = rb.signal(name), ra.signal(name)
        assert np.sqrt(np.mean((x - ref) ** 2)) < 1e-6 * np.sqrt(np.mean((ref - ref.mean()) ** 2)), name
    a, b = ra.metrics(), rb.metrics()
    assert a["contact_loss_steps"] > 0 and a["contact_loss_steps"] == b["contact_loss_steps"]
    assert a["wheel1_force_max"] > 2 * a["static_wheel_load"]          # a real impact
    for k in ("wheel1_force_max", "wheel3_force_max", "motor1_z_acc_rms", "motor3_z_acc_rms",
              "motor1_z_acc_max"):
        assert b[k] == pytest.approx(a[k], rel=1e-6), k


BAD = [
    (dict(rail_dips=((5.0, -1e-3, 0.5),)), "--rail-dip"),
    (dict(rail_dips=((5.0, 1e-3, 0.0),)), "length"),
    (dict(rail_dips=((500.0, 1e-3, 0.5),)), "the wheels run over"),
    (dict(rail_dips=((5.0, float("nan"), 0.5),)), "depth"),
    (dict(rail_dips=((5.0, 1e-3),)), "3 or 4 values"),
    (dict(rail_dips=((5.0, 1e-3, 0.5, "square"),)), "shape"),
    (dict(wheel_flats=((0, 0.03),)), "wheelset must be an integer in [1, 4]"),
    (dict(wheel_flats=((5, 0.03),)), "wheelset"),
    (dict(wheel_flats=((1, -0.03),)), "chord"),
    (dict(wheel_flats=((1, 0.5),)), "chord"),
    (dict(wheel_flats=((1, 0.03), (1, 0.04))), "one flat per wheelset"),
    (dict(wheel_polygons=((1, 0, 1e-4),)), "order must be an integer in [1, 100]"),
    (dict(wheel_polygons=((1, 2.5, 1e-4),)), "order"),
    (dict(wheel_polygons=((1, 3, 0.0),)), "amplitude"),
    (dict(wheel_polygons=((1, 3, float("inf")),)), "amplitude"),
    (dict(wheel_polygons=((1, 50, 1e-3),)), "amplitude"),     # A n^2 > R: no envelope
    (dict(rail_dips=((5.0, 1e-3, 0.04),)), "reduce dt"),          # v dt = 27.8 mm
    (dict(wheel_flats=((1, 0.05),)), "reduce dt"),
    (dict(wheel_polygons=((1, 30, 1e-5),)), "reduce dt"),          # 2 pi R / 30 = 96 mm
    (dict(irregularity_scale=-1.0), "irregularity_scale"),
    (dict(irregularity_scale=float("nan")), "irregularity_scale"),
]


@pytest.mark.parametrize("kw,words", BAD)
def test_bad_values_refused(kw, words):
    with pytest.raises(ParameterError, match=None) as err:
        Scenario(speed_kmh=100.0 if words != "reduce dt" else 200.0, duration=0.5, **kw)
    assert words in str(err.value)


def test_spectral_refuses_dips_and_flats():
    for kw in (dict(rail_dips=((5.0, 1e-3, 0.5),)), dict(wheel_flats=((1, 0.03),))):
        with pytest.raises(ParameterError, match="non-stationary"):
            simulate(Scenario(speed_kmh=100.0, duration=0.5, **kw), "spectral")


def test_cli_options_json_and_summary(tmp_path, capsys):
    out = tmp_path / "r.json"
    assert main(["simulate", "--engine", "newmark", "--duration", "0.3", "--speed", "100",
                 "--irregularity", "fra-5", "--irregularity-scale", "0.5",
                 "--rail-dip", "3", "0.001", "0.5", "--rail-dip", "6", "0.002", "1",
                 "--dipped-joint", "4", "0.003", "2",
                 "--wheel-flat", "2", "0.03", "--rounded-flat", "3", "0.06",
                 "--wheel-polygon", "4", "6", "5e-5",
                 "--quiet", "--json", str(out)]) == 0
    head = capsys.readouterr().out.splitlines()[0]
    for word in ("fra-5", "irregularity x0.5", "dip 1 mm / 0.5 m at 3 m", "dipped joint 3 mm / 2 m at 4 m", "flat 30 mm on wheelset 2",
                 "rounded flat 60 mm on wheelset 3", "polygon n=6 0.05 mm on wheelset 4"):
        assert word in head, word
    inputs = json.loads(out.read_text())["inputs"]
    assert inputs["rail_dips"] == [[3.0, 0.001, 0.5, "cosine"], [6.0, 0.002, 1.0, "cosine"],
                                   [4.0, 0.003, 2.0, "joint"]]
    assert inputs["wheel_flats"] == [[2, 0.03, "sharp"], [3, 0.06, "rounded"]]
    assert inputs["wheel_polygons"] == [[4, 6, 5e-5, 0.0]]
    assert inputs["irregularity_scale"] == 0.5 and inputs["irregularity"] == "fra-5"
    for argv in (["--rail-dip", "3", "-0.001", "0.5"], ["--wheel-flat", "7", "0.03"],
                 ["--wheel-polygon", "1", "0", "1e-4"], ["--irregularity-scale", "-2"],
                 ["--engine", "spectral", "--wheel-flat", "1", "0.03"]):
        assert main(["simulate", "--duration", "0.3", "--quiet", *argv]) == 2, argv
        assert "error:" in capsys.readouterr().err


def test_cli_irregularity_writes_fra(tmp_path):
    out = tmp_path / "fra.csv"
    assert main(["irregularity", "--spectrum", "fra-6", "--length", "100", "--output", str(out)]) == 0


@pytest.mark.parametrize("study", ["rail_dip_p2", "wheel_flat_impact"])
def test_study_quick_smoke(study, tmp_path):
    import importlib
    mod = importlib.import_module(f"studies.{study}")
    mod.main(["--quick", "--out", str(tmp_path)])
    assert len(list(tmp_path.glob("*.png"))) == 1 and len(list(tmp_path.glob("*.md"))) == 1


def test_wheel_flat_p1_p2_on_both_rails():
    """studies.wheel_flat_impact --rails at 300 km/h, sharp 40 mm flat: P1 (raw peak) far above
    P2 (the low-passed response to that impact), P2 above P0 and after P1; the Timoshenko rail
    lowers P1 (by 3.3 %, docs/rail.md) and leaves P2 within 0.5 %."""
    from studies.wheel_flat_impact import run_p1_p2
    eb, ti = (run_p1_p2(300.0, 0.04, "sharp", rail) for rail in ("euler-bernoulli", "timoshenko"))
    for r in (eb, ti):
        assert r["P1_kN"] > 2 * r["P2_kN"] and r["P2_kN"] > r["P0_kN"]
        assert 0.0 < r["t_P2_after_P1_ms"] < 1e3 / r["f_P2_Hz"]
        assert 38.0 < r["f_P2_Hz"] < 46.0
    assert ti["P1_kN"] < 0.99 * eb["P1_kN"]
    assert ti["P2_kN"] == pytest.approx(eb["P2_kN"], rel=5e-3)
