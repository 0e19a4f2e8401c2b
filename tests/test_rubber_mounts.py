"""Rubber hangers (Scenario mount_model="hysteretic", mbs.physics.rubber): the causal rubber and
its Maxwell-ladder fit, the spectral engine's exact K (1 + i eta), the Newmark engine's ladder,
the reference frequency f_Km, and the refusals (docs/mounts.md)."""
import math

import numpy as np
import pytest

from mbs import ParameterError, Parameters, Scenario, simulate
from mbs.engines.spectral.api import paired_rms, psd, solve as spectral_solve
from mbs.physics import mounts, rubber

ETAS = (0.05, 0.1, 0.2, 0.3)
# docs/mounts.md, the fit table: the causal rubber's magnitude against the constant |K (1 + i eta)|
# over 1-500 Hz, storage K at the Table 1 pitch frequency (lowest, highest)
DOCUMENTED_DEPARTURE = {0.05: (-0.0974, 0.0999), 0.1: (-0.185, 0.209), 0.2: (-0.333, 0.457),
                        0.3: (-0.450, 0.742)}
PITCH_HZ = 25.0726     # Table 1's motor pitch frequency on its hangers


def _maxwell(lad, f):
    """The ladder's stiffness per K from its elements: a0 + sum k tau s / (1 + tau s)."""
    s = 2j * math.pi * np.asarray(f)
    out = np.full(s.shape, lad.a0, dtype=complex)
    for a, tau in zip(lad.a, lad.tau):
        out += a * tau * s / (1 + tau * s)
    return out


@pytest.mark.parametrize("eta", ETAS)
def test_the_fit_is_a_passive_ladder_of_the_causal_rubber(eta):
    """Every element passive, a static stiffness, and within 5e-5 of the constant-loss rubber
    (1 + i eta) (f / f_ref)^n in magnitude and loss factor over 1-500 Hz (measured 1.2-2.3e-5)."""
    lad = rubber.hanger_ladder(eta, PITCH_HZ)
    assert lad.a0 > 0 and all(a > 0 for a in lad.a) and all(t > 0 for t in lad.tau)
    f = np.logspace(0, math.log10(500), 50)
    np.testing.assert_allclose(lad.stiffness(f), _maxwell(lad, f), rtol=1e-12)
    assert lad.stiffness(PITCH_HZ).real == pytest.approx(1.0, rel=1e-12)    # Km at the anchor
    e = rubber.fit_errors(rubber.fit(eta), PITCH_HZ)
    assert e["magnitude_error"] < 5e-5 and e["loss_factor_error"] < 5e-5
    lo, hi = DOCUMENTED_DEPARTURE[eta]
    assert e["magnitude_vs_constant"] == pytest.approx([lo, hi], abs=0.002)


def test_the_causal_rubber_is_the_constant_loss_element():
    """K_c = (1 + i eta)(f / f_ref)^n with tan(n pi / 2) = eta: its phase is arctan(eta) at
    every frequency, it is K (1 + i eta) at f_ref, and its magnitude is a power of frequency."""
    f = np.array([0.5, 3.0, 25.0, 78.0, 400.0])
    for eta in ETAS:
        k = rubber.constant_loss(eta, f, 25.0)
        np.testing.assert_allclose(k.imag / k.real, eta, rtol=1e-12)
        assert k[2] == pytest.approx(1 + 1j * eta, rel=1e-12)
        n = np.diff(np.log(np.abs(k))) / np.diff(np.log(f))
        np.testing.assert_allclose(n, 2 / math.pi * math.atan(eta), rtol=1e-12)
        assert math.tan(math.pi / 2 * rubber.exponent(eta)) == pytest.approx(eta, rel=1e-12)


@pytest.mark.parametrize("eta", ETAS)
def test_no_causal_model_meets_two_percent_over_1_500_hz(eta):
    """The issue's target (magnitude and loss factor within 2 % of K (1 + i eta) over 1-500 Hz)
    is beyond any passive ladder: a denser grid of relaxation times (6 per decade, two decades
    beyond the band) and no floor on the static stiffness still leave the minimax error above
    the Kramers-Kronig estimate's order, and far above 2 %."""
    from scipy.optimize import linprog
    f = np.logspace(0, math.log10(500), 200)
    fr = np.logspace(-2, math.log10(5e4), 6 * 7 + 1)
    tau = 1 / (2 * math.pi * fr)
    x = 2j * math.pi * f[:, None] * tau
    B = np.concatenate([np.ones((f.size, 1)), x / (1 + x)], axis=1)
    one = np.ones((f.size, 1))
    A = np.vstack([np.hstack([B.real, -one]), np.hstack([-B.real, -one]),
                   np.hstack([B.imag, -eta * one]), np.hstack([-B.imag, -eta * one])])
    b = np.concatenate([np.full(f.size, 1.0), np.full(f.size, -1.0), np.full(f.size, eta),
                        np.full(f.size, -eta)])
    res = linprog(np.r_[np.zeros(B.shape[1]), 1.0], A_ub=A, b_ub=b,
                  bounds=[(0, None)] * (B.shape[1] + 1), method="highs")
    assert res.success
    assert res.x[-1] > 0.02
    assert res.x[-1] > 0.2 * rubber.causal_storage_rise(eta)


def _hysteretic(eta=0.3, track="rigid", **kw):
    p = Parameters()
    design = {"Km1": p.Km1, "Km2": p.Km2, "eta1": eta, "eta2": eta}
    over = mounts.to_parameters("elastomer", design, p, mount_model="hysteretic")[0]
    visc = mounts.to_parameters("elastomer", design, p)[0]
    return (Scenario(params=p.replace(**over), mount_model="hysteretic", track=track, **kw),
            Scenario(params=p.replace(**visc), track=track, **kw))


NAMES = ("motor1_z_acc", "motor1_pitch_acc", "frame1_z_acc", "motor1_km1_force", "motor1_km2_force")


def test_spectral_exact_is_the_viscous_hanger_of_each_frequency():
    """At f, K (1 + i eta) is the dynamic stiffness of a viscous hanger with Cm = eta K / (2 pi f):
    the unchanged modal path with that Cm gives every PSD (forces too) the rubber gives."""
    sc, _ = _hysteretic(0.3, "ballasted")
    f = np.array([2.0, 14.0, 25.0, 47.0])
    got = psd(sc, f, NAMES)
    for j, fj in enumerate(f):
        c = 0.3 * 1e6 / (2 * math.pi * fj)
        ref = psd(Scenario(params=Parameters().replace(Cm1=c, Cm2=c)), fj, NAMES)
        for k in NAMES:
            assert got[k][j] == pytest.approx(ref[k][0], rel=1e-8), (k, fj)


def test_rubber_without_loss_is_the_viscous_model():
    """eta = 0 with the viscous Cm: the direct solve per frequency gives the modal path's numbers."""
    p = Parameters().replace(Cm1=700.0, Cm2=400.0)
    a = spectral_solve(Scenario(params=p, track="rigid")).metrics()
    b = spectral_solve(Scenario(params=p, track="rigid", mount_model="hysteretic")).metrics()
    for k in ("motor1_z_acc_rms", "motor1_pitch_acc_rms", "frame1_z_acc_rms", "motor1_km1_force_std"):
        assert b[k] == pytest.approx(a[k], rel=1e-6), k


def test_newmark_ladder_matches_the_fitted_ladder_in_the_frequency_domain():
    """The Newmark engine's internal variables against the spectral engine's response to the same
    realisation with the same ladder (warped to the step): the time integration alone (measured
    0.0-0.3 %); and the eta = 0.3 design's Km1 force against its viscous stand-in's differs on
    Newmark by what the transfer functions predict."""
    hyst, visc = _hysteretic(0.3, "rigid", duration=2.0, discard=0.5)
    keep = lambda r: r.t >= 0.5 - 1e-12   # noqa: E731
    rh = simulate(hyst, engine="newmark", progress=False)
    nm = {k: float(np.sqrt(np.mean(rh.signal(k)[keep(rh)] ** 2))) for k in NAMES}
    ref = paired_rms(hyst, 0, NAMES, warp=True, hysteretic="fitted")
    for k in NAMES:
        assert nm[k] == pytest.approx(ref[k], rel=0.01), k
    rv = simulate(visc, engine="newmark", progress=False)
    f_visc = float(np.sqrt(np.mean(rv.signal("motor1_km1_force")[keep(rv)] ** 2)))
    predicted = ref["motor1_km1_force"] / paired_rms(visc, 0, ["motor1_km1_force"], warp=True)["motor1_km1_force"]
    assert nm["motor1_km1_force"] / f_visc == pytest.approx(predicted, rel=0.01)
    assert abs(predicted - 1) > 0.02        # the two hangers do differ


def test_exact_causal_fitted_and_viscous_differ_as_documented():
    """docs/mounts.md, rigid track, the eta = 0.3 design: the ladder is the causal rubber
    (responses within 1e-4); the causal rubber gives 1.126 x K (1 + i eta)'s motor pitch and
    1.047 x its Km1 force (the viscous stand-in 1.182 x and 1.142 x); without the unbalance (the
    track-excited response) the causal rubber is within 3 % of K (1 + i eta) on the motor, the
    frame and both hanger forces: the difference is the rubber's stiffening between the pitch
    frequency and the 78 Hz unbalance line."""
    keys = ("motor1_z_acc_rms", "motor1_pitch_acc_rms", "frame1_z_acc_rms", "motor1_km1_force_std",
            "motor1_km2_force_std")
    hyst, visc = _hysteretic(0.3, "rigid")
    ex = spectral_solve(hyst).metrics()
    ca = spectral_solve(hyst, "causal").metrics()
    ft = spectral_solve(hyst, "fitted").metrics()
    vi = spectral_solve(visc).metrics()
    for k in keys:
        assert ft[k] == pytest.approx(ca[k], rel=1e-4), k
    assert ca["motor1_pitch_acc_rms"] / ex["motor1_pitch_acc_rms"] == pytest.approx(1.126, abs=0.003)
    assert ca["motor1_km1_force_std"] / ex["motor1_km1_force_std"] == pytest.approx(1.047, abs=0.003)
    assert vi["motor1_pitch_acc_rms"] / ex["motor1_pitch_acc_rms"] == pytest.approx(1.182, abs=0.005)
    assert vi["motor1_km1_force_std"] / ex["motor1_km1_force_std"] == pytest.approx(1.142, abs=0.005)
    still = hyst.replace(params=hyst.params.replace(e=0.0))
    ex0, ft0 = spectral_solve(still).metrics(), spectral_solve(still, "fitted").metrics()
    for k in keys:
        assert ft0[k] == pytest.approx(ex0[k], rel=0.03), k


def test_the_reference_frequency_anchors_the_rubber():
    """f_Km moves where the storage stiffness is Km: the ladder follows it on every engine, a
    higher anchor makes the rubber softer below it, and it is refused out of range or unused."""
    hyst, _ = _hysteretic(0.3, "rigid")
    at40 = hyst.replace(params=hyst.params.replace(f_Km=40.0))
    a, b = spectral_solve(hyst, "fitted").metrics(), spectral_solve(at40, "fitted").metrics()
    assert b["motor1_pitch_acc_rms"] == pytest.approx(spectral_solve(at40, "causal").metrics()["motor1_pitch_acc_rms"], rel=1e-4)
    assert b["motor1_pitch_acc_rms"] < 0.97 * a["motor1_pitch_acc_rms"]
    assert mounts.rubber_reference_hz(hyst.params) == pytest.approx(PITCH_HZ, rel=1e-5)
    with pytest.raises(ParameterError, match="f_Km.*mount_model='hysteretic' only"):
        Scenario(params=Parameters().replace(f_Km=30.0))
    with pytest.raises(ParameterError, match=r"f_Km.*\[1, 500\] Hz"):
        Scenario(params=hyst.params.replace(f_Km=0.5), mount_model="hysteretic")
    # ignored inputs: plain springs have no loss to anchor, K (1 + i eta) has no reference
    with pytest.raises(ParameterError, match="f_Km.*eta1 = eta2 = 0.*ignore it"):
        Scenario(params=Parameters().replace(f_Km=30.0), mount_model="hysteretic")
    with pytest.raises(ParameterError, match="f_Km = 40 Hz.*causal rubber only"):
        simulate(at40, engine="spectral")
    with pytest.raises(ParameterError, match="--hysteretic causal.*--mount-model hysteretic only"):
        simulate(Scenario(track="rigid"), engine="spectral", hysteretic="causal")
    assert simulate(at40, engine="spectral", hysteretic="causal").metrics()["motor1_pitch_acc_rms"] == \
        pytest.approx(spectral_solve(at40, "causal").metrics()["motor1_pitch_acc_rms"], rel=1e-12)
    # an elastomer design mapped at a fixed reference carries it to the rubber
    over, record = mounts.to_parameters("elastomer", {"Km1": 1e6, "Km2": 1e6, "eta1": 0.3, "eta2": 0.3},
                                        Parameters(), 12.0, mount_model="hysteretic")
    assert over["f_Km"] == 12.0 and record["reference_hz"] == 12.0
    # a reference frequency the parameters give is kept by the default (pitch) mapping
    given = Parameters().replace(f_Km=0.5)
    over, record = mounts.to_parameters("elastomer", {"Km1": 1e6, "Km2": 1e6, "eta1": 0.3, "eta2": 0.3},
                                        given, mount_model="hysteretic")
    assert over["f_Km"] == 0.5 and record["reference_hz"] == 0.5
    with pytest.raises(ParameterError, match=r"f_Km.*\[1, 500\] Hz"):
        Scenario(params=given.replace(**over), mount_model="hysteretic")


def test_refusals():
    with pytest.raises(ParameterError, match="eta1.*mount_model='hysteretic'"):
        Scenario(params=Parameters().replace(eta1=0.2))
    with pytest.raises(ParameterError, match="mount_model"):
        Scenario(mount_model="fractional")
    with pytest.raises(ParameterError, match="eta2.*\\[0, 1\\]"):
        Scenario(params=Parameters().replace(eta2=1.5), mount_model="hysteretic")
    with pytest.raises(ParameterError, match="exudyn engine has the viscous hangers only"):
        simulate(Scenario(mount_model="hysteretic", duration=0.05, track="rigid"), engine="exudyn")


def test_evaluate_and_the_cli_map_an_elastomer_design_to_rubber(capsys):
    from envs import evaluate
    from mbs.cli import main
    hyst, _ = _hysteretic(0.3, "rigid")
    tpl = Scenario(track="rigid", mount_model="hysteretic")
    design = {"Km1": 1e6, "Km2": 1e6, "eta1": 0.3, "eta2": 0.3}
    ev = evaluate(design, scenario=tpl, engine="spectral", mount="elastomer", all_metrics=True)
    direct = spectral_solve(hyst).metrics()
    assert ev.metrics["motor1_pitch_acc_rms"] == pytest.approx(direct["motor1_pitch_acc_rms"], rel=1e-9)
    assert ev.inputs["mount"]["mount_model"] == "hysteretic"
    assert main(["simulate", "--engine", "spectral", "--track", "rigid", "--mount", "elastomer",
                 "--mount-model", "hysteretic", "--mount-set", "eta1=0.3",
                 "--mount-set", "eta2=0.3"]) == 0
    out = capsys.readouterr().out
    pitch = [line for line in out.splitlines() if "motor1 pitch acc" in line][0]
    assert float(pitch.split()[-2]) == pytest.approx(direct["motor1_pitch_acc_rms"], rel=1e-3)


def test_the_docs_commands_run(capsys):
    """docs/mounts.md's command lines run as printed (the Newmark one shortened to 0.1 s)."""
    import pathlib
    import shlex
    from mbs.cli import main
    text = (pathlib.Path(__file__).parent.parent / "docs" / "mounts.md").read_text(encoding="utf-8")
    lines = [ln for ln in text.splitlines() if ln.startswith("python -m mbs ")]
    assert len(lines) >= 2
    for ln in lines:
        args = shlex.split(ln)[3:]
        if "newmark" in args:
            args += ["--duration", "0.1"]
        assert main(args + ["--quiet"]) == 0, ln
        capsys.readouterr()


def test_the_sweep_runs_rubber_hangers(tmp_path):
    """`--mount-model hysteretic` on the sweep: an elastomer case's loss factors reach the engine
    as rubber (the stored metric is the hysteretic scenario's), not as the viscous stand-in."""
    import json
    from studies.sweep import main
    store = tmp_path / "r.jsonl"
    assert main(["--param", "eta1", "--values", "0.3", "--mount", "elastomer", "--mount-set",
                 "eta2=0.3", "--mount-model", "hysteretic", "--engine", "spectral", "--workers",
                 "1", "--store", str(store)]) == 0
    rec = json.loads(store.read_text().splitlines()[-1])
    hyst, visc = _hysteretic(0.3, "ballasted")
    got = rec["metrics"]["motor1_pitch_acc_rms"]
    assert got == pytest.approx(spectral_solve(hyst).metrics()["motor1_pitch_acc_rms"], rel=1e-9)
    assert abs(got / spectral_solve(visc).metrics()["motor1_pitch_acc_rms"] - 1) > 0.05


def test_rubber_hangers_without_loss_are_refused_where_asked_for(tmp_path, capsys):
    """--mount-model hysteretic with no loss factor anywhere would run the viscous model."""
    from mbs.cli import main as cli_main
    from studies.sweep import main as sweep_main
    assert cli_main(["simulate", "--engine", "spectral", "--mount-model", "hysteretic"]) == 2
    assert "--mount-model hysteretic: the hangers have no loss factor" in capsys.readouterr().err
    assert sweep_main(["--param", "Km1", "--values", "1e6", "2e6", "--mount-model", "hysteretic",
                       "--engine", "spectral", "--store", str(tmp_path / "s.jsonl")]) == 2
    assert "no case gives the hangers a loss factor" in capsys.readouterr().err


def test_rubber_over_the_viscous_space_without_loss_is_refused_by_evaluate_and_the_env():
    import gymnasium as gym
    import envs
    from envs import base_design, evaluate
    tpl = Scenario(track="rigid", mount_model="hysteretic")
    with pytest.raises(ParameterError, match="mount_model='hysteretic' with mount='viscous'"):
        evaluate(base_design(scenario=tpl), scenario=tpl, engine="spectral")
    with pytest.raises(ParameterError, match="mount_model='hysteretic' with mount='viscous'"):
        gym.make("MotorSuspension-v0", engine="spectral", mount_model="hysteretic")
    # the rubber's reference frequency on the spectral engine's K (1 + i eta), which has none
    design = {"Km1": 1e6, "Km2": 1e6, "eta1": 0.3, "eta2": 0.3}
    with pytest.raises(ParameterError, match="mount_reference='bounce'.*would ignore it"):
        evaluate(design, scenario=tpl, engine="spectral", mount="elastomer", mount_reference="bounce")
    nm = evaluate(design, scenario=tpl.replace(duration=0.2, discard=0.0), engine="newmark",
                  mount="elastomer", mount_reference="bounce")
    assert nm.inputs["mount"]["reference"] == "bounce" and nm.inputs["params"]["f_Km"] > 10
    # with the template's loss factors, the viscous space's designs are rubber with dampers
    lossy = tpl.replace(params=tpl.params.replace(eta1=0.2, eta2=0.2))
    plain = Scenario(track="rigid")
    a = evaluate(base_design(scenario=lossy), scenario=lossy, engine="spectral", all_metrics=True)
    b = evaluate(base_design(scenario=plain), scenario=plain, engine="spectral", all_metrics=True)
    assert a.metrics["motor1_pitch_acc_rms"] < 0.9 * b.metrics["motor1_pitch_acc_rms"]
    assert envs is not None
