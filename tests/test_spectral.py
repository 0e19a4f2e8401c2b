"""Spectral engine against what it did not compute itself: the linearised model's FRF (solved
here), the static flexibility of the track, the time-domain engine on the same realisations and
over an ensemble of realisations, and a finer quadrature.

Numbers measured when the engine was written are in docs/spectral.md.
"""
import json
import subprocess
import sys

import numpy as np
import pytest

from mbs import Parameters, Scenario, simulate
from mbs.engines import spectral
from mbs.physics.scenario import build

from test_frequency_domain import frf_acceleration

SOFT = Parameters().replace(Km1=2e5, Km2=2e5, Cm1=200.0, Cm2=200.0)   # motor modes ~5-7 Hz, in band
STIFF = Parameters().replace(Km1=3e7, Km2=1e7, Cm1=1e4, Cm2=3e3)


def time_domain_stats(res, names):
    m = res.metrics()
    return {n: (float(np.std(res.signal(n)[res.window])) if n.endswith("_force") else m[f"{n}_rms"])
            for n in names}


@pytest.mark.parametrize("motor", ["elastic", "lumped", "isolated"])
@pytest.mark.parametrize("omega", [300.0, 490.0])
def test_unbalance_only_equals_the_frf(motor, omega):
    p = Parameters()
    res = spectral.solve(Scenario(params=p, track="rigid", irregularity="none", motor=motor,
                                  rotor_speed=omega))
    expect = frf_acceleration(p, motor, omega) * omega**2
    from mbs.physics.vehicle import IDX
    for coord, name in [("zm1", "motor1_z_acc"), ("bm1", "motor1_pitch_acc"),
                        ("zt1", "frame1_z_acc"), ("zc", "carbody_z_acc")]:
        ref = expect[IDX[coord]]
        got = res.lines[name]
        assert abs(got - ref) <= 1e-9 * max(abs(expect).max(), 1e-12), (name, got, ref)
        assert res.metrics()[f"{name}_rms"] == pytest.approx(abs(ref) / np.sqrt(2), rel=1e-9, abs=1e-12)


def test_receptance_at_rest_is_the_static_flexibility():
    """At 0 km/h and zero frequency the moving-load receptance is Z K^-1 Z^T of the window."""
    sc = Scenario(speed_kmh=0.0, duration=0.01)
    rec = spectral.track_receptance(sc, 600.0)
    model = build(sc)
    trk = model.track
    Z = trk.modes_at(model.xi[0])
    F = np.zeros((trk.n, 4))
    F[:trk.NM] = Z.T
    static = Z @ np.linalg.solve(trk.K, F)[:trk.NM]
    R0 = rec.at(np.array([0.0]))[0]
    assert np.abs(R0 - static).max() < 1e-5 * np.abs(static).max()
    assert rec.tail < 1e-3                         # the impulse responses have died out


CASES = [
    (250.0, "german-low", Parameters(), "table1-250"),
    (160.0, "german-high", Parameters(), "table1-160-high"),
    (350.0, "german-low", Parameters(), "table1-350"),
    (250.0, "german-high", SOFT, "soft-resonant-250-high"),
    (250.0, "german-low", STIFF, "stiff-250"),
]


@pytest.mark.parametrize("speed,spectrum,params,label", CASES, ids=[c[3] for c in CASES])
def test_paired_with_the_time_domain_on_the_same_realisation(speed, spectrum, params, label):
    """The linear response to a seed's own spectral lines against the Newmark engine's RMS of
    that seed, every RMS output and the wheel-force standard deviations, within 1 %. The
    spectral side is evaluated at the trapezoidal rule's warped frequencies, the discrete dynamics
    the time-domain engine integrates at dt = 0.5 ms (the stiff design puts a motor mode near the
    unbalance frequency, where that warping alone moves the car body RMS by 4 %; see the fine-step
    test below). The statistics start at 6 s: the lightly damped motor modes keep the time-domain
    start transient for seconds (docs/spectral.md)."""
    sc = Scenario(params=params, speed_kmh=speed, irregularity=spectrum, duration=16.0, discard=6.0)
    seed = 3
    paired = spectral.paired_rms(sc, seed, warp=True)
    td = time_domain_stats(simulate(sc.replace(seed=seed), "newmark", progress=False), paired)
    worst = max(abs(paired[n] / td[n] - 1) for n in paired)
    assert worst < 0.01, {n: round(paired[n] / td[n] - 1, 4) for n in paired}


def test_paired_at_a_fine_step_without_warping():
    """At dt = 0.1 ms the time-domain engine approaches the continuous model: the spectral
    engine's own (unwarped) transfer functions then agree within 1 % too, for the design whose
    motor mode sits near the unbalance frequency."""
    sc = Scenario(params=STIFF, duration=16.0, discard=6.0, dt=1e-4)
    paired = spectral.paired_rms(sc, 3)
    td = time_domain_stats(simulate(sc.replace(seed=3), "newmark", progress=False), paired)
    worst = max(abs(paired[n] / td[n] - 1) for n in paired)
    assert worst < 0.01, {n: round(paired[n] / td[n] - 1, 4) for n in paired}


def test_ensemble_mean_of_48_seeds():
    """Expected RMS against the mean over 48 realisations of 10 s (statistics after 1 s): within
    3 %, and within three standard errors of the mean."""
    sc = Scenario(duration=10.0, discard=1.0)
    expected = spectral.solve(sc).metrics()
    names = [k[:-4] for k in expected if k.endswith("_rms")] + [f"wheel{i}_force" for i in range(1, 5)]
    samples = {n: [] for n in names}
    for seed in range(48):
        stats = time_domain_stats(simulate(sc.replace(seed=seed), "newmark", progress=False), names)
        for n in names:
            samples[n].append(stats[n])
    check_ensemble(expected, samples)


def check_ensemble(expected, samples):
    """Each output's expected RMS (std for the wheel forces) against the mean of its samples
    over the realisations: within 3 %, and within three standard errors of the mean (plus 1e-3
    of it)."""
    for n, values in samples.items():
        key = f"{n}_std" if n.endswith("_force") else f"{n}_rms"
        mean = np.mean(values)
        se = np.std(values, ddof=1) / np.sqrt(len(values))
        assert abs(expected[key] / mean - 1) < 0.03, (n, expected[key], mean)
        assert abs(expected[key] - mean) < 3 * se + 1e-3 * mean, (n, expected[key], mean, se)


def test_psd_shape_band_averaged():
    """Octave-band powers of the spectral PSD against periodograms (one Hann window over each
    32 s record, 0.03 Hz resolution) averaged over 16 realisations: within 10 % in every band
    that holds at least 1 % of the output's random variance, the band of the unbalance line
    left out. (A record's band power can only be estimated to within its window's leakage: at
    the car body's bogie-spacing notch, 1.9 Hz at 250 km/h, coarse windows or coarse bands
    read 15-40 % high; docs/spectral.md.)"""
    sc = Scenario(duration=36.0, discard=4.0)
    edges = np.array([1.0, 2.0, 4.0, 8.0, 16.0, 32.0, 60.0])
    f_r = sc.omega / (2 * np.pi)
    names = ("motor1_pitch_acc", "carbody_z_acc", "wheel1_force", "motor1_clearance")
    runs = [simulate(sc.replace(seed=seed), "newmark", progress=False) for seed in range(16)]
    f_fine = np.linspace(edges[0], edges[-1], 20001)
    S_sp = spectral.psd(sc, f_fine, names)
    for name in names:
        periodograms = [r.psd(name, nperseg=int(round((sc.duration - sc.discard) / sc.dt)))
                        for r in runs]
        f = periodograms[0][0]
        S_td = np.mean([S for _, S in periodograms], axis=0)
        total = np.trapezoid(S_sp[name], f_fine)
        for lo, hi in zip(edges[:-1], edges[1:]):
            sel = (f_fine >= lo) & (f_fine <= hi)
            p_sp = np.trapezoid(S_sp[name][sel], f_fine[sel])
            if lo <= f_r <= hi or p_sp < 0.01 * total:
                continue
            p_td = np.sum(S_td[(f >= lo) & (f < hi)]) * (f[1] - f[0])
            assert abs(p_sp / p_td - 1) < 0.10, (name, lo, hi, p_sp, p_td)


def test_batch_equals_single_solves():
    sc = Scenario()
    designs = [{"Km1": 2e6, "Cm2": 300.0}, {"Km1": 1e5, "Cm2": 10.0}, {"Km1": 5e7, "Cm2": 1e4}]
    batch = spectral.evaluate_batch(sc, designs)
    for i, d in enumerate(designs):
        single = spectral.solve(sc.replace(params=sc.params.replace(**d))).metrics()
        for k, v in batch.items():
            assert v[i] == pytest.approx(single[k], rel=1e-8), k   # summation order only
    keys = ("motor1_z_acc_rms", "motor2_pitch_acc_rms", "motor3_km2_force_std", "wheel4_force_std")
    some = spectral.evaluate_batch(sc, designs, keys=keys)     # only those outputs computed
    assert set(some) == set(keys)
    for k in keys:
        assert np.allclose(some[k], batch[k], rtol=1e-12), k


def test_quadrature_is_converged(monkeypatch):
    """Against panels five times finer with ten Gauss points each: within 1e-3."""
    cases = [Scenario(), Scenario(params=SOFT, irregularity="german-high"), Scenario(speed_kmh=350.0)]
    ref_metrics = [spectral.solve(sc).metrics() for sc in cases]
    monkeypatch.setattr(spectral.inputs, "GAUSS_POINTS", 10)
    monkeypatch.setattr(spectral.inputs, "BASE_PANELS", 150)
    monkeypatch.setattr(spectral.inputs, "REFINE", tuple(np.geomspace(0.1, 60.0, 30)))
    for sc, ref in zip(cases, ref_metrics):
        fine = spectral.solve(sc).metrics()
        for k, v in ref.items():
            # the contact-loss probability is Phi(-P0/sigma) of the wheel-force std checked here:
            # its relative change is (P0/sigma)^2 ~ 100 times the std's, a tail, not a quadrature
            if isinstance(v, float) and v and not k.endswith("_contact_loss_probability"):
                assert abs(v / fine[k] - 1) < 1e-3, (k, v, fine[k])


def test_simulate_cli_and_json(tmp_path):
    res = simulate(Scenario(), "spectral")
    m = res.metrics()
    assert not any(k.endswith("_max") for k in m)
    assert "wheel1_force_std" in m and "motor1_pitch_acc_rms" in m
    out = tmp_path / "s.json"
    run = subprocess.run([sys.executable, "-m", "mbs", "simulate", "--engine", "spectral",
                          "--json", str(out)], capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    doc = json.loads(out.read_text())
    assert doc["inputs"]["engine"] == "spectral"
    assert doc["metrics"]["motor1_z_acc_rms"] == pytest.approx(m["motor1_z_acc_rms"], rel=1e-12)
    bad = subprocess.run([sys.executable, "-m", "mbs", "simulate", "--engine", "spectral",
                          "--output", str(tmp_path / "x.npz")], capture_output=True, text=True)
    assert bad.returncode == 2 and "--output" in bad.stderr and "Traceback" not in bad.stderr


def test_environment_on_the_spectral_engine_is_noise_free():
    import gymnasium as gym
    from gymnasium.utils.env_checker import check_env
    import envs  # noqa: F401
    env = gym.make("MotorSuspension-v0", engine="spectral").unwrapped
    check_env(env, skip_render_check=True)
    action = np.array([0.2, -0.4, 0.1, 0.5], dtype=np.float32)
    rewards = []
    for seed in (0, 1):
        env.reset(seed=seed)
        _, r, terminated, _, info = env.step(action)
        assert terminated and info["noise_free"]
        rewards.append(r)
    assert rewards[0] == rewards[1]
    env.reset(seed=0)
    _, r_table1, _, _, _ = env.step(env.action_of({"Km1": 1e6, "Km2": 1e6, "Cm1": 100.0, "Cm2": 100.0}))
    assert r_table1 == pytest.approx(-3.0, abs=1e-6)


def test_bad_batch_input_is_refused():
    from mbs import ParameterError
    with pytest.raises(ParameterError, match="varies only"):
        spectral.evaluate_batch(Scenario(), [{"Mc": 1.0}])
    with pytest.raises(ParameterError, match="finite"):
        spectral.evaluate_batch(Scenario(), np.array([[np.nan]]), ("Km1",))
    with pytest.raises(ParameterError, match="unknown keys"):
        spectral.evaluate_batch(Scenario(), [{"Km1": 2e6}], keys=("motor1_z_acc_max",))


def test_contextual_environment_draws_the_speed_per_episode():
    import gymnasium as gym
    from gymnasium.utils.env_checker import check_env
    import envs
    env = gym.make("MotorSuspension-v0", engine="spectral", speed_range=(200.0, 300.0),
                   speed_step=50.0).unwrapped
    check_env(env, skip_render_check=True)
    table1 = env.action_of({"Km1": 1e6, "Km2": 1e6, "Cm1": 100.0, "Cm2": 100.0})
    speeds = set()
    for seed in range(30):
        obs, _ = env.reset(seed=seed)
        _, r, _, _, info = env.step(table1)
        assert obs[0] * 350.0 == pytest.approx(info["speed_kmh"], rel=1e-6)
        assert r == pytest.approx(-3.0, abs=1e-6)           # normalised at that speed
        speeds.add(info["speed_kmh"])
    assert speeds == {200.0, 250.0, 300.0}
    design = {**envs.base_design(engine="spectral"), "Km1": 3e6, "Km2": 5e5}
    mean, evals = envs.evaluate_over_speeds(design, [200.0, 300.0], engine="spectral")
    singles = [envs.evaluate(design, engine="spectral", speed_kmh=v).objective for v in (200.0, 300.0)]
    assert mean == pytest.approx(np.mean(singles), rel=1e-12)
    with pytest.raises(Exception, match="speed_range"):
        gym.make("MotorSuspension-v0", speed_range=(300.0, 200.0))


def test_multifidelity_study_runs_small(tmp_path):
    from studies import multifidelity_search
    multifidelity_search.main(["--out", str(tmp_path), "--budget", "24", "--verify", "3",
                               "--verify-engine", "newmark", "--seeds", "1", "--speeds", "250",
                               "--speed-budget", "16"])
    res = json.loads((tmp_path / "results.json").read_text())
    assert res["best"]["objective"] < 3.0                 # better than Table 1
    assert len(res["verified"]) == 4 and -1.0 <= res["spearman"] <= 1.0
    assert (tmp_path / "pareto.png").stat().st_size > 0


def test_speed_scheduled_rl_study_runs_small(tmp_path):
    pytest.importorskip("stable_baselines3")
    from studies import speed_scheduled_rl
    speed_scheduled_rl.main(["--out", str(tmp_path), "--steps", "256", "--cma-budget", "16",
                             "--speeds", "200", "300", "--speed-step", "100", "--quick"])
    res = json.loads((tmp_path / "results.json").read_text())
    assert [r["speed_kmh"] for r in res["rows"]] == [200.0, 300.0]
    assert all(r["cma_objective"] < 3.0 for r in res["rows"])
    # --quick is recorded; the options given explicitly override its defaults
    assert res["quick"] is True and (res["steps"], res["cma_budget"]) == (256, 16)
    assert res["irregularity"] == "german-high" and res["train_wall_s"] > 0
    summary = (tmp_path / "summary.md").read_text()
    assert "Wall time: training" in summary and "cores" in summary and "--quick" in summary


@pytest.mark.parametrize("kw", [{}, {"motor": "lumped"}, {"carbody": "flexible", "carbody_modes": 3}])
def test_symmetric_split_of_the_modes_changes_nothing(kw):
    """The vehicle's complex modes solved on the fore-aft symmetric and antisymmetric halves give
    the receptance of the direct solve at least as accurately as the whole 2n x 2n problem (the
    whole one mixes the near-equal pairs of the two bogies), and the same outputs."""
    import dataclasses
    sc = Scenario(**kw)
    lin, _ = spectral._design_split(sc)
    assert lin.symmetry is not None
    values = np.array([[getattr(sc.params, s) for s in spectral.LINEAR_SYMBOLS]] * 3)
    values[1, 0], values[2, 3] = 3e7, 2e4
    split = spectral.LinearSystem(sc, values, spectral.LINEAR_SYMBOLS, lin)
    whole = spectral.LinearSystem(sc, values, spectral.LINEAR_SYMBOLS,
                                  dataclasses.replace(lin, symmetry=None))
    for w in (2 * np.pi * 0.7, 2 * np.pi * 15.9, 2 * np.pi * 25.5, 2 * np.pi * 120.0):
        direct = np.linalg.inv(split.dynamic_stiffness(w))
        err = {}
        for name, sys_ in (("split", split), ("whole", whole)):
            G = (sys_.Vx * (1.0 / (1j * w - sys_.lam))[:, None, :]) @ sys_.L
            err[name] = np.abs(G - direct).max() / np.abs(direct).max()
        assert err["split"] <= max(10 * err["whole"], 1e-11), (w, err)
    w = np.broadcast_to(np.geomspace(2.0, 1000.0, 60), (3, 60)).copy()
    a, b = split.irregularity_transfer(w), whole.irregularity_transfer(w)
    for name in a:
        assert np.allclose(a[name], b[name], rtol=1e-6, atol=1e-9 * np.abs(b[name]).max()), name
