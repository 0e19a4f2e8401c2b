"""Flexible car body (free-free Euler-Bernoulli beam, mbs.physics.carbody) against what it did not compute
itself: the tabulated free-free roots and frequency formula, the beam's Rayleigh quotient and
orthogonality by quadrature, the other time-domain engine, the spectral engine, the rigid model
(as EIc grows), and a first-order estimate of the bending frequencies on the suspension.
"""
from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest

from mbs import ParameterError, Parameters, Scenario, simulate
from mbs.physics import carbody
from mbs.engines import spectral
from mbs.analysis.modes import modal_table
from mbs.physics.vehicle import COORDS, build_vehicle, carbody_point_weights, coords

BETA_L = {1: 4.7300, 2: 7.8532}      # free-free roots of cos(bL) cosh(bL) = 1, as tabulated


@pytest.mark.parametrize("Lcar,EIc", [(25.0, 2.095e9), (28.3, 5.0e9), (20.0, 1.0e8)])
def test_bending_frequencies_are_the_analytic_free_free_ones(Lcar, EIc):
    """The modal springs the vehicle is built with give omega_k = (b_k L)^2 sqrt(EI / (m L^4))."""
    p = Parameters().replace(Lcar=Lcar, EIc=EIc, Lc=min(9.0, 0.45 * Lcar))
    veh = build_vehicle(p, "elastic", 2)
    m = p.Mc / p.Lcar
    for k, bl in BETA_L.items():
        assert carbody.beta_L(k) == pytest.approx(bl, abs=5e-5)
        con = next(c for c in veh.connectors if c.name == f"carbody_bending{k}")
        i = veh.names.index(f"qc{k}")
        expect = bl**2 * math.sqrt(EIc / (m * Lcar**4))
        assert math.sqrt(con.k / veh.M[i, i]) == pytest.approx(expect, rel=2e-5)
        assert con.c == pytest.approx(2 * p.zeta_c * expect * p.Mc, rel=2e-5)


def test_mode_shapes_orthonormal_and_consistent_with_their_frequency():
    """By Gauss-Legendre quadrature over the beam: int m phi_i phi_j = Mc delta_ij, orthogonal to
    translation and rotation (free-free), and the Rayleigh quotient EI int phi''^2 / int m phi^2
    (phi'' by finite differences) equals omega_k^2."""
    p = Parameters()
    L, m = p.Lcar, p.Mc / p.Lcar
    xg, wg = np.polynomial.legendre.leggauss(200)
    x, w = xg * L / 2, wg * L / 2
    phi = np.array([carbody.mode_shape(k, x, L) for k in range(1, 7)])
    gram = (phi * m * w) @ phi.T
    assert np.abs(gram - p.Mc * np.eye(6)).max() < 1e-9 * p.Mc
    assert np.abs(phi @ (m * w)).max() < 1e-9 * p.Mc
    assert np.abs(phi @ (m * w * x)).max() < 1e-9 * p.Mc * L
    for k in range(1, 7):
        assert carbody.mode_shape(k, -L / 2, L) == pytest.approx(2.0, rel=1e-12)
        assert abs(carbody.mode_shape(k, L / 2, L)) == pytest.approx(2.0, rel=1e-12)
        xs = np.linspace(-L / 2, L / 2, 20001)
        d2 = np.gradient(np.gradient(carbody.mode_shape(k, xs, L), xs), xs)
        rayleigh = p.EIc * np.trapezoid(d2**2, xs) / (m * L)
        assert rayleigh == pytest.approx(carbody.omega(k, L, p.EIc, p.Mc) ** 2, rel=2e-3)


def test_point_weights_rigid_and_flexible():
    p = Parameters()
    rigid = carbody_point_weights(p, p.Lc)
    assert rigid.shape == (18,) and rigid[0] == 1.0 and rigid[1] == -p.Lc
    assert np.count_nonzero(rigid) == 2
    full = coords(2)
    assert full[:18] == COORDS and full[18:] == ("qc1", "qc2")
    w = carbody_point_weights(p, -p.Lc, full)
    assert np.array_equal(w[:18], carbody_point_weights(p, -p.Lc))
    assert w[18] == pytest.approx(carbody.mode_shape(1, -p.Lc, p.Lcar))
    assert w[19] == pytest.approx(carbody.mode_shape(2, -p.Lc, p.Lcar))
    # the secondary suspensions attach through the same weights
    veh = build_vehicle(p, "elastic", 2)
    sec = next(c for c in veh.connectors if c.name == "secondary1")
    assert sec.w[veh.names.index("qc1")] == pytest.approx(carbody.mode_shape(1, p.Lc, p.Lcar))


FLEX = Scenario(speed_kmh=200.0, duration=1.0, carbody="flexible")


@pytest.mark.parametrize("kinematics", ["small-angle", "exact"])
def test_newmark_and_exudyn_agree_on_the_flexible_body(kinematics):
    """The model's own (small-angle) suspension to AGREEMENT; Exudyn's default native
    connectors to AGREEMENT_EXACT (their O(pitch^2) geometry, docs/exudyn.md)."""
    pytest.importorskip("exudyn")
    from test_exudyn import AGREEMENT, AGREEMENT_EXACT, nrms
    bound = AGREEMENT if kinematics == "small-angle" else AGREEMENT_EXACT
    a = simulate(FLEX, "newmark", progress=False)
    b = simulate(FLEX, "exudyn", progress=False, kinematics=kinematics)
    assert a.coords == b.coords == coords(2)
    for name in ("carbody_z_acc", "carbody_bending1_acc", "carbody_bending2_acc",
                 "carbody_bogie1_z_acc", "carbody_bogie2_z_acc", "motor1_z_acc", "wheel1_force"):
        assert nrms(b.signal(name), a.signal(name)) < bound, name
    ma, mb = a.metrics(), b.metrics()
    for k, ref in ma.items():
        if isinstance(ref, float) and ref != 0.0:
            assert abs(mb[k] - ref) <= bound * abs(ref), k
    # the centre signal is the floor point at x = 0, bending included
    w0 = carbody_point_weights(FLEX.params, 0.0, a.coords)
    assert np.array_equal(a.signal("carbody_z_acc"), a.a @ w0)
    assert abs(w0[18]) > 1.0 and abs(w0[19]) < 1e-12          # mode 2 is antisymmetric


def test_stiff_beam_recovers_the_rigid_body():
    """EIc x 1e6 moves the bending modes to 10 kHz: every metric within 1e-5 of the rigid
    model's (the bending response falls as 1/EIc). With the default EIc the bending must show."""
    rigid = simulate(FLEX.replace(carbody="rigid"), "newmark", progress=False).metrics()
    p = FLEX.params
    stiff = simulate(FLEX.replace(params=p.replace(EIc=p.EIc * 1e6)), "newmark", progress=False).metrics()
    for k, ref in rigid.items():
        if isinstance(ref, float) and ref != 0.0:
            assert stiff[k] == pytest.approx(ref, rel=1e-5), k
        else:
            assert stiff[k] == ref, k
    soft = simulate(FLEX, "newmark", progress=False).metrics()
    assert soft["carbody_z_acc_rms"] > 1.1 * rigid["carbody_z_acc_rms"]


def test_spectral_flexible_paired_with_newmark():
    """As tests/test_spectral.py: the spectral engine's response to a seed's own lines (warped to
    the time step) against the Newmark RMS of that seed, every RMS output within 1 %."""
    sc = Scenario(speed_kmh=200.0, duration=8.0, discard=3.0, carbody="flexible")
    paired = spectral.paired_rms(sc, 3, warp=True)
    res = simulate(sc.replace(seed=3), "newmark", progress=False)
    m = res.metrics()
    td = {n: (float(np.std(res.signal(n)[res.window])) if n.endswith("_force") else m[f"{n}_rms"])
          for n in paired}
    worst = max(abs(paired[n] / td[n] - 1) for n in paired)
    assert worst < 0.01, {n: round(paired[n] / td[n] - 1, 4) for n in paired}
    # the flexible model's spectral RMS differs from the rigid one's where the bending acts
    rigid = spectral.solve(sc.replace(carbody="rigid")).metrics()
    flex = spectral.solve(sc).metrics()
    assert flex["carbody_z_acc_rms"] > 1.1 * rigid["carbody_z_acc_rms"]


def test_modes_table_has_the_bending_modes_near_their_estimate():
    """On the suspension the bending modes shift from the free-free values; to first order
    (frames fixed at 10 Hz: they bounce near 3 Hz, so their secondary springs act almost as on
    ground) omega^2 = omega_k^2 + Ksz (phi_k(Lc)^2 + phi_k(-Lc)^2) / Mc. The coupled
    eigenfrequency is within 1 % of that estimate and within 5 % of the free-free value."""
    p = Parameters()
    table = modal_table(p, carbody_modes=2)
    for k in (1, 2):
        label = f"car body bending {k}"
        modes = [m for m in table["modes"] if m["label"] == label]
        assert len(modes) == 1, [m["label"] for m in table["modes"]]
        free = carbody.omega(k, p.Lcar, p.EIc, p.Mc)
        shape = carbody.mode_shape(k, np.array([p.Lc, -p.Lc]), p.Lcar)
        est = math.sqrt(free**2 + p.Ksz * np.sum(shape**2) / p.Mc) / (2 * math.pi)
        f = modes[0]["frequency_hz"]
        assert f == pytest.approx(est, rel=0.01)
        assert f == pytest.approx(free / (2 * math.pi), rel=0.05)
        assert modes[0]["participation"][f"carbody_bending{k}"] > 0.5
    rigid = modal_table(p)
    assert not any("bending" in m["label"] for m in rigid["modes"])
    assert len(table["undamped_frequencies_hz"]) == len(rigid["undamped_frequencies_hz"]) + 2


@pytest.mark.parametrize("kw,names", [
    ({"carbody": "elastic"}, ("carbody", "rigid", "flexible")),
    ({"carbody": "flexible", "carbody_modes": 0}, ("carbody_modes", "[1, 6]")),
    ({"carbody": "flexible", "carbody_modes": 7}, ("carbody_modes", "[1, 6]")),
    ({"carbody_modes": 2.5}, ("carbody_modes",)),
])
def test_bad_input_is_refused(kw, names):
    with pytest.raises(ParameterError) as exc:
        Scenario(**kw)
    assert all(n in str(exc.value) for n in names), str(exc.value)


def test_bad_parameters_are_refused():
    for over, names in (({"Lc": 12.5}, ("Lc", "Lcar/2")), ({"Lcar": 17.0}, ("Lc", "Lcar/2")),
                        ({"EIc": 0.0}, ("EIc",)),
                        ({"zeta_c": 1.0}, ("zeta_c",)), ({"zeta_c": -0.1}, ("zeta_c",))):
        with pytest.raises(ParameterError) as exc:
            Parameters().replace(**over)
        assert all(n in str(exc.value) for n in names), str(exc.value)
    with pytest.raises(ParameterError, match="Lcar/2"):
        carbody_point_weights(Parameters(), 13.0)


def test_cli_flexible(tmp_path):
    run = lambda *a: subprocess.run([sys.executable, "-m", "mbs", *a], capture_output=True, text=True)
    out = run("modes", "--carbody", "flexible", "--carbody-modes", "1")
    assert out.returncode == 0 and "car body bending 1" in out.stdout and "bending 2" not in out.stdout
    bad = run("simulate", "--carbody", "flexible", "--carbody-modes", "9", "--duration", "0.01")
    assert bad.returncode == 2 and "carbody_modes" in bad.stderr
    bad = run("modes", "--carbody", "flexible", "--carbody-modes", "0")
    assert bad.returncode == 2 and "carbody_modes" in bad.stderr
    bad = run("simulate", "--carbody", "beam")
    assert bad.returncode == 2 and "--carbody" in bad.stderr
    ok = run("simulate", "--carbody", "flexible", "--engine", "newmark", "--duration", "0.05",
             "--track", "rigid", "--output", str(tmp_path / "h.npz"), "--quiet")
    assert ok.returncode == 0, ok.stderr
    h = np.load(tmp_path / "h.npz")
    assert {"carbody_bending1_acc", "carbody_bending2_disp", "carbody_bogie2_z_acc"} <= set(h.files)


def test_study_runs_small(tmp_path):
    from studies import flexible_carbody
    flexible_carbody.main(["--quick", "--out", str(tmp_path)])
    import json
    doc = json.loads((tmp_path / "results.json").read_text())
    rigid, flex = doc["results"]["rigid (paper)"], doc["results"]["flexible, 2 modes"]
    assert flex["centre"]["rms"]["mean"] > rigid["centre"]["rms"]["mean"]
    assert (tmp_path / "psd.png").stat().st_size > 10_000
