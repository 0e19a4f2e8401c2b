"""Ride comfort, running safety and motor health in the results of both kinds of engine: the
floor points, the connector forces against the motors' equations of motion, the limits of the
indices, and the spectral engine against the time domain on the same realisation."""
import json

import numpy as np
import pytest

from mbs import Parameters, Scenario, simulate
from mbs.analysis import comfort, safety
from mbs.engines import spectral
from mbs.util.errors import ParameterError
from mbs.physics.vehicle import IDX, connectors

NEW_KEYS = ([f"carbody_bogie{j}_z_acc_{s}" for j in (1, 2) for s in ("rms", "max")]
            + [f"{p}_{k}" for p in ("carbody", "carbody_bogie1", "carbody_bogie2")
               for k in ("sperling_z", "iso2631_z")]
            + [f"wheel{i}_unloading_max" for i in range(1, 5)]
            + [f"motor{i}_{k}" for i in range(1, 5)
               for k in ("air_gap_ratio_max", "km1_force_max", "km2_force_max", "bearing_force_max")])


@pytest.fixture(scope="module")
def run():
    return simulate(Scenario(duration=1.5, discard=0.5, seed=2), "newmark", progress=False)


def test_keys_everywhere(run, tmp_path):
    m = run.metrics()
    assert all(k in m for k in NEW_KEYS), [k for k in NEW_KEYS if k not in m]
    assert all(isinstance(m[k], float) for k in NEW_KEYS)
    run.to_json(tmp_path / "r.json")
    doc = json.loads((tmp_path / "r.json").read_text())
    assert doc["metrics"]["carbody_bogie1_sperling_z"] == pytest.approx(m["carbody_bogie1_sperling_z"])
    text = run.summary()
    assert "ride comfort" in text and "running safety" in text and "motor health" in text
    run.plot(tmp_path / "r.png")
    assert (tmp_path / "r.png").stat().st_size > 10_000


def test_floor_points_are_the_rigid_body_at_the_bogie_pivots(run):
    Lc = run.params.Lc
    for j, x in ((1, Lc), (2, -Lc)):
        for k, arr in (("disp", run.x), ("vel", run.v), ("acc", run.a)):
            expect = arr[:, IDX["zc"]] - x * arr[:, IDX["bc"]]
            assert np.allclose(run.signal(f"carbody_bogie{j}_z_{k}"), expect, rtol=0, atol=1e-15)
    m = run.metrics()
    assert m["carbody_bogie1_z_acc_rms"] > m["carbody_z_acc_rms"]      # pitch adds at the ends


def check_motor_balance(run, tol=1e-8):
    """Mm a_zm = -(sum over hangers and bearing of w[zm] f) + Mm e w^2 cos(w t) and
    Jm a_bm = -(sum of w[bm] f) for every motor at every step: the signs and lever arms of the
    connector forces against the engine's own equations of motion (to ``tol`` of the inertia
    force)."""
    p = run.params
    omega = run.inputs["rotor_speed"]
    unbalance = p.Mm * p.e * omega**2 * np.cos(omega * run.t)
    cons = {c.name: c for c in connectors(p)}
    for i in range(1, 5):
        names = {"Km1": f"motor{i}_km1_force", "Km2": f"motor{i}_km2_force", "Kmb": f"motor{i}_bearing_force"}
        bounce = sum(cons[f"motor{i}_{s}"].w[IDX[f"zm{i}"]] * run.signal(n) for s, n in names.items())
        pitch = sum(cons[f"motor{i}_{s}"].w[IDX[f"bm{i}"]] * run.signal(n) for s, n in names.items())
        inertia_z = p.Mm * run.a[:, IDX[f"zm{i}"]]
        inertia_b = p.Jm * run.a[:, IDX[f"bm{i}"]]
        assert np.abs(inertia_z + bounce - unbalance).max() < tol * np.abs(inertia_z).max()
        assert np.abs(inertia_b + pitch).max() < tol * np.abs(inertia_b).max()


def test_motor_forces_balance_the_motors_inertia(run):
    check_motor_balance(run)
    m = run.metrics()
    w = run.window
    assert m["motor1_km1_force_max"] == pytest.approx(np.abs(run.signal("motor1_km1_force")[w]).max())


def test_motor_forces_balance_in_the_multibody_engine():
    """Exudyn's small-angle suspension is the model's equation (1e-8). Its default native
    connectors have exact lever arms x cos(pitch): the hangers' static preload (~1 kN) on an arm
    that changes by x beta0 theta (static and dynamic pitch, 2e-4 and 1e-3 rad) leaves 1.7e-6
    of the pitch inertia moment, so 1e-5 there."""
    sc = Scenario(duration=0.4, seed=2)
    check_motor_balance(simulate(sc, "exudyn", progress=False, kinematics="small-angle"))
    check_motor_balance(simulate(sc, "exudyn", progress=False), tol=1e-5)


def test_air_gap_ratio_and_unloading(run):
    m = run.metrics()
    w = run.window
    clear = run.signal("motor2_clearance")[w]
    assert m["motor2_air_gap_ratio_max"] == pytest.approx(np.abs(clear).max() / run.params.g0, rel=1e-12)
    P0 = run.static_wheel_load
    assert m["wheel3_unloading_max"] == pytest.approx((P0 - run.P[w, 2].min()) / P0, rel=1e-12)
    assert safety.unloading_ratio_max([0.0, 3e4, 8e4], 5e4) == 1.0          # loss of contact
    with pytest.raises(ParameterError, match="P0"):
        safety.unloading_ratio([1.0], 0.0)
    with pytest.raises(ParameterError, match="g0"):
        Parameters().replace(g0=0.0)


def test_absent_connectors_and_wheels_give_none():
    lumped = simulate(Scenario(duration=0.2, motor="lumped"), "newmark", progress=False).metrics()
    for i in range(1, 5):
        for k in ("km1_force_max", "km2_force_max", "bearing_force_max"):
            assert lumped[f"motor{i}_{k}"] is None
        assert lumped[f"wheel{i}_unloading_max"] is not None
    isolated = simulate(Scenario(duration=0.2, motor="isolated"), "newmark", progress=False).metrics()
    assert isolated["wheel1_unloading_max"] is None
    assert isolated["motor1_bearing_force_max"] > 0
    sp = spectral.solve(Scenario(motor="lumped")).metrics()
    assert "motor1_km1_force_std" not in sp and "carbody_bogie2_iso2631_z" in sp


def test_spectral_against_the_time_domain_on_one_realisation():
    """The spectral engine's linear response to a seed's own lines (paired_signals, at the
    trapezoidal rule's warped frequencies) against the Newmark run of that seed: floor-point
    RMS, ISO 2631 a_w, Sperling and hanger force standard deviations within 1 % (the tolerance
    of tests/test_spectral.py for the other RMS outputs; statistics after 6 s, as there)."""
    sc = Scenario(duration=16.0, discard=6.0)
    seed = 3
    names = ["carbody_z_acc", "carbody_bogie1_z_acc", "carbody_bogie2_z_acc",
             "motor1_km1_force", "motor2_km2_force", "motor3_bearing_force"]
    t, y = spectral.paired_signals(sc, seed, names, warp=True)
    res = simulate(sc.replace(seed=seed), "newmark", progress=False)
    w = res.window
    fs = res.fs
    for name in names:
        td = res.signal(name)[w]
        assert np.std(y[name]) == pytest.approx(np.std(td), rel=0.01), name
        if name.endswith("_z_acc"):
            assert comfort.iso2631_weighted_rms(y[name], fs) == pytest.approx(
                comfort.iso2631_weighted_rms(td, fs), rel=0.01), name
            assert comfort.sperling(y[name], fs) == pytest.approx(comfort.sperling(td, fs), rel=0.01), name
    m = res.metrics()
    assert m["carbody_bogie2_iso2631_z"] == pytest.approx(comfort.iso2631_weighted_rms(
        res.signal("carbody_bogie2_z_acc")[w], fs), rel=1e-12)


def test_spectral_expected_values_against_realisations():
    """Expected ISO a_w and expected Sperling index of the spectral engine against the mean over
    12 realisations of its own linear response (paired_signals, 10 s records): within 3 %."""
    sc = Scenario(duration=10.0, discard=0.0)
    expected = spectral.solve(sc).metrics()
    names = ["carbody_z_acc", "carbody_bogie1_z_acc"]
    fs = 1 / sc.dt
    iso = {n: [] for n in names}
    W10 = {n: [] for n in names}
    for seed in range(12):
        _, y = spectral.paired_signals(sc, seed, names)
        for n in names:
            iso[n].append(comfort.iso2631_weighted_rms(y[n], fs) ** 2)
            W10[n].append(comfort.sperling(y[n], fs) ** 10)
    for n in names:
        point = n[:-len("_z_acc")]
        assert np.sqrt(np.mean(iso[n])) == pytest.approx(expected[f"{point}_iso2631_z"], rel=0.03), n
        assert np.mean(W10[n]) ** 0.1 == pytest.approx(expected[f"{point}_sperling_z"], rel=0.03), n
