"""The separate motor rotor (Scenario(motor_rotor="separate"), docs/motor-rotor.md) against what
it did not compute itself: the closed-form rotor bounce and tilt on the bearings, the paper's
lumped model in the limit of a rigid coupling, the magnetic pull integrated from the air-gap
field, the other engines (Exudyn, the spectral engine on the same realisation), and the
refusals."""
from __future__ import annotations

import math

import numpy as np
import pytest

from mbs import Parameters, Scenario, simulate
from mbs.cli import main
from mbs.physics.vehicle import (COORDS, MU0, build_vehicle, coords, ump_stiffness)
from mbs.util.errors import ParameterError

from test_exudyn import AGREEMENT, AGREEMENT_EXACT, nrms

P = Parameters()


def test_default_is_the_papers_lumped_rotor():
    assert Scenario().motor_rotor == "lumped"
    assert build_vehicle(P).coords == COORDS
    full = coords(2, "separate")
    assert full[:18] == COORDS and full[18:20] == ("qc1", "qc2")
    assert full[20:] == ("zr1", "br1", "zr2", "br2", "zr3", "br3", "zr4", "br4")
    veh = build_vehicle(P, "elastic", 0, "separate")
    names = {c.name for c in veh.connectors}
    assert not any(n.endswith("_Kmb") for n in names)        # the bearings replace Kmb
    assert {"rotor1_bearing_outer", "rotor1_bearing_inner", "rotor1_coupling",
            "rotor1_ump_outer", "rotor1_ump_inner"} <= names
    iw, ir = veh.names.index("zw1"), veh.names.index("zr1")
    assert veh.M[iw, iw] == P.Mw - P.Mr and veh.M[ir, ir] == P.Mr
    # the total mass is the paper's: the rotor moved from the wheelset to its own body
    assert np.trace(veh.M[np.ix_(*[[veh.names.index(c) for c in veh.names if c[0] == "z"]] * 2)]) \
        == pytest.approx(np.trace(build_vehicle(P).M[np.ix_(*[[i for i, c in enumerate(COORDS)
                                                               if c[0] == "z"]] * 2)]))
    # the unbalance acts on the rotor, Mr e w^2
    assert veh.f_unbalance[ir] == 1.0 and veh.f_unbalance[veh.names.index("zm1")] == 0.0
    sc = Scenario(motor_rotor="separate")
    assert sc.unbalance_force == pytest.approx(P.Mr * P.e * sc.omega ** 2)


@pytest.mark.parametrize("B0", [0.0, 0.9, 1.2])
def test_rotor_on_its_bearings_with_the_stator_held(B0):
    """Stators held, no coupling: the rotor's bounce is sqrt((2 Kbr - k_ump)/Mr)/2pi and its
    tilt sqrt((2 Kbr Lbr^2 - k_ump Lr^2/12)/Jr)/2pi, from the assembled matrices."""
    p = P.replace(Kcp=0.0, Ccp=0.0, B0=B0)
    veh = build_vehicle(p, "elastic", 0, "separate")
    k = ump_stiffness(p)
    for i in range(1, 5):
        ix = [veh.names.index(f"zr{i}"), veh.names.index(f"br{i}")]
        K, M = veh.K[np.ix_(ix, ix)], veh.M[np.ix_(ix, ix)]
        assert abs(K[0, 1]) < 1e-6 * K[0, 0]            # symmetric bearings: bounce and tilt apart
        f = np.sqrt(np.diag(K) / np.diag(M)) / (2 * np.pi)
        assert f[0] == pytest.approx(math.sqrt((2 * p.Kbr - k) / p.Mr) / (2 * math.pi), rel=1e-12)
        assert f[1] == pytest.approx(math.sqrt((2 * p.Kbr * p.Lbr ** 2 - k * p.Lr ** 2 / 12) / p.Jr)
                                     / (2 * math.pi), rel=1e-12)


def test_rotor_bounce_in_the_modes_table():
    """The same through `mbs modes`' eigen analysis: stators of 1e9 kg (held), no coupling;
    the rotor modes are labelled as such."""
    from mbs.analysis.modes import modal_table
    p = P.replace(Kcp=0.0, Ccp=0.0, Cbr=0.0, Mm=1e9, Jm=1e9)
    table = modal_table(p, "isolated", motor_rotor="separate")
    bounce = [m for m in table["modes"] if m["label"].startswith("rotor") and "bounce" in m["label"]]
    assert len(bounce) == 4
    f0 = math.sqrt((2 * p.Kbr - ump_stiffness(p)) / p.Mr) / (2 * math.pi)
    for m in bounce:
        assert m["frequency_hz"] == pytest.approx(f0, rel=1e-6)
    # the default vehicle: rotor bounce and pitch modes, labelled
    labels = [m["label"] for m in modal_table(motor_rotor="separate")["modes"]]
    assert sum("rotors bounce" in s for s in labels) == 4 and sum("rotors pitch" in s for s in labels) == 4


def test_magnetic_pull_from_the_air_gap_field():
    """k_ump = pi Rr Lr B0^2 / (2 mu0 g0) against the Maxwell stress B^2/(2 mu0) integrated over
    an eccentric gap g = g0 - e cos(theta) carrying a rotating 4-pole field of peak B0 scaled by
    g0/g (the permeance of the gap), time-averaged: the ratio tends to 1 as e/g0 -> 0 and grows
    with e (the pull is stiffening, the linear k a small-eccentricity value)."""
    p = P
    theta = np.linspace(0.0, 2 * np.pi, 721)[:-1]
    wt = np.linspace(0.0, 2 * np.pi, 97)[:-1]
    ratios = []
    for eps in (1e-3, 1e-2, 0.1):
        e = eps * p.g0
        g = p.g0 - e * np.cos(theta)
        B = p.B0 * np.cos(2 * theta[None, :] - wt[:, None]) * p.g0 / g[None, :]
        pressure = (B ** 2 / (2 * MU0)).mean(axis=0)
        force = np.sum(pressure * np.cos(theta)) * (2 * np.pi / theta.size) * p.Rr * p.Lr
        ratios.append(force / (ump_stiffness(p) * e))
    assert ratios[0] == pytest.approx(1.0, abs=1e-5)
    assert 1.0 < ratios[1] < ratios[2] < 1.02


def test_refusals():
    with pytest.raises(ParameterError, match="Mr = 700 kg .* smaller than Mw"):
        Scenario(motor_rotor="separate", params=P.replace(Mr=700.0))
    with pytest.raises(ParameterError, match=r"magnetic pull .* bearing stiffness .* \(margin"):
        Scenario(motor_rotor="separate", params=P.replace(B0=2.5))
    # the lumped rotor would ignore the rotor's values: refused, not silently accepted (issue 39)
    with pytest.raises(ParameterError, match="B0=2.5: parameters of the separate rotor"):
        Scenario(params=P.replace(B0=2.5))
    with pytest.raises(ParameterError, match="motor_rotor"):
        Scenario(motor_rotor="detached")


def test_cli_refuses_the_pull_with_one_line(capsys):
    assert main(["simulate", "--motor-rotor", "separate", "--set", "Kbr=1e7", "--duration", "0.1",
                 "--engine", "newmark", "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "magnetic pull" in err[0] and "margin" in err[0]


LIMIT = P.replace(e=0.0)        # no unbalance: the models place it on different bodies


def _limit(Kcp):
    """The paper's limit of the separate rotor: rigid coupling, Kbr = Kmb/2 (no damping), no
    pull, a rotor without pitch inertia."""
    return LIMIT.replace(Kcp=Kcp, Ccp=0.0, Kbr=LIMIT.Kmb / 2, Cbr=0.0, B0=0.0, Jr=1e-4)


def test_papers_limit_reproduces_the_lumped_model():
    """The separate rotor tends to the paper's model as 1/Kcp: spectral RMS values (every one
    but the static sags, which carry the rotor on the hangers, and the Gaussian tail
    probabilities) within 1e-4 at Kcp = 1e11 N/m (4.1e-5) and 10x closer than at 1e10; Newmark
    displacement histories within 2e-4 nRMS and every history within 1.5 %, but the wheelsets'
    accelerations and the wheel forces: they carry the coupling's own mode (rotor against
    wheelset, 4.2 kHz at 1e11 N/m), far above the 1 kHz Nyquist rate of the 0.5 ms step, which
    the trapezoidal rule keeps undamped; it falls ~sqrt(10) per decade of Kcp (7 % at 1e11,
    2 % at 1e12), as a limit should."""
    ref = simulate(Scenario(params=LIMIT), "spectral").metrics()
    worst = []
    for Kcp in (1e10, 1e11):
        m = simulate(Scenario(params=_limit(Kcp), motor_rotor="separate"), "spectral").metrics()
        worst.append(max(abs(m[k] / ref[k] - 1) for k, v in ref.items()
                         if isinstance(v, float) and v != 0.0 and k in m
                         and "sag" not in k and "probability" not in k))
    assert worst[1] < 1e-4 and 7 < worst[0] / worst[1] < 13, worst
    sc = Scenario(params=LIMIT, duration=0.3, track="rigid")
    a = simulate(sc, "newmark", progress=False)
    common = [n for n in a.signal_names() if "bearing" not in n]
    on_coupling = [n for n in common if n.startswith(("wheelset", "wheel")) and not n.endswith("_disp")]
    error = []
    for Kcp in (1e10, 1e11):
        b = simulate(sc.replace(params=_limit(Kcp), motor_rotor="separate"), "newmark", progress=False)
        error.append(max(nrms(b.signal(n), a.signal(n)) for n in on_coupling))
    assert max(nrms(b.signal(n), a.signal(n)) for n in common if n.endswith("_disp")) < 2e-4
    assert max(nrms(b.signal(n), a.signal(n)) for n in common if n not in on_coupling) < 1.5e-2
    assert error[0] / error[1] > 3, error


SEPARATE = Scenario(duration=0.2, motor_rotor="separate", seed=2)


@pytest.mark.parametrize("motor,kinematics,newton", [
    ("elastic", "small-angle", "accelerated"), ("elastic", "exact", "accelerated"),
    ("lumped", "exact", "accelerated"), ("isolated", "exact", "accelerated"),
    ("elastic", "exact", "exudyn")])
def test_newmark_and_exudyn_agree(motor, kinematics, newton):
    """Every signal, the rotor's included: the model's kinematics to AGREEMENT, Exudyn's native
    connectors to AGREEMENT_EXACT (3e-5; their O(pitch^2) geometry with the ~1.3 mrad static
    pitch of a motor carrying its rotor). With the lumped motor the rotor turns in a stator that
    is part of the frame; with the isolated one, in a stator on fixed hangers, coupled to a
    held wheelset. Exudyn's own Newton over 0.05 s."""
    pytest.importorskip("exudyn")
    sc = SEPARATE.replace(motor=motor, duration=0.05 if newton == "exudyn" else SEPARATE.duration)
    ref = simulate(sc, "newmark", progress=False)
    res = simulate(sc, "exudyn", progress=False, kinematics=kinematics, newton=newton)
    assert ref.signal_names() == res.signal_names()
    bound = AGREEMENT if kinematics == "small-angle" else AGREEMENT_EXACT
    bad = {n: nrms(res.signal(n), ref.signal(n)) for n in ref.signal_names()}
    assert max(bad.values()) < bound, max(bad.items(), key=lambda kv: kv[1])


def test_exudyn_holds_the_separate_rotor_at_rest():
    """At rest on the rigid track (no irregularity, no unbalance) the Exudyn model stays at its
    static equilibrium: the couplings are aligned and the residual resolution covers the stiff
    bearings."""
    pytest.importorskip("exudyn")
    sc = Scenario(duration=0.1, track="rigid", irregularity="none", rotor_speed=0.0,
                  motor_rotor="separate")
    res = simulate(sc, "exudyn", progress=False)
    assert np.abs(res.signal("motor1_pitch_disp")).max() < 1e-8
    assert np.abs(res.signal("rotor1_z_disp")).max() < 1e-9


def test_spectral_against_the_time_domain_on_the_same_realisation():
    """The spectral engine's linear response to one seed's own lines against Newmark's RMS of
    that seed on the rigid track, within 1 % for every RMS output the rotor adds (and the motor
    and wheel ones); the 3 % ensemble bound of the issue follows, as the paired difference is the
    engine's whole error (test_spectral.py)."""
    from mbs.engines import spectral
    sc = Scenario(motor_rotor="separate", track="rigid", duration=8.0, discard=3.0)
    names = ["rotor1_z_acc", "rotor1_pitch_acc", "motor1_z_acc", "motor1_eccentricity_outer",
             "motor4_eccentricity_inner", "motor1_bearing_outer_force", "motor1_coupling_force",
             "motor1_ump_force", "frame1_z_acc"]
    paired = spectral.paired_rms(sc, 3, names, warp=True)
    td = simulate(sc.replace(seed=3), "newmark", progress=False)
    worst = {n: paired[n] / td.rms(n) - 1 for n in names}
    assert max(abs(v) for v in worst.values()) < 0.01, worst


def test_outputs_and_motor_health():
    res = simulate(Scenario(duration=0.3, motor_rotor="separate"), "newmark", progress=False)
    p, m = res.params, res.metrics()
    x = lambda c: res.x[:, res.coords.index(c)]                  # noqa: E731
    # the eccentricity at the outer bearing plane (x = +Lbr on motor 1): rotor minus stator
    e = (x("zr1") - p.Lbr * x("br1")) - (x("zm1") - p.Lbr * x("bm1"))
    assert np.allclose(res.signal("motor1_eccentricity_outer"), e, rtol=0, atol=1e-15)
    # the magnetic pull of the two Gauss points: -k_ump times the centre's eccentricity
    ump = -ump_stiffness(p) * (x("zm1") - x("zr1"))
    assert np.allclose(res.signal("motor1_ump_force"), ump, rtol=1e-9, atol=1e-9)
    w = res.window
    peak = max(np.abs(res.signal("motor1_eccentricity_outer")[w]).max(),
               np.abs(res.signal("motor1_eccentricity_inner")[w]).max())
    assert m["motor1_eccentricity_ratio_max"] == pytest.approx(peak / p.g0)
    assert m["motor1_air_gap_ratio_max"] == pytest.approx(peak / p.g0)     # from the rotor now
    assert m["motor1_air_gap_min"] == pytest.approx(p.g0 - peak)
    assert m["motor1_bearing_force_max"] is None                           # no Kmb
    for key in ("rotor1_z_acc_rms", "motor1_bearing_outer_force_rms", "motor1_bearing_outer_force_del",
                "motor1_bearing_inner_equivalent_load", "motor1_coupling_force_max",
                "motor1_ump_force_rms"):
        assert m[key] > 0, key
    # the equivalent load is at least the static share, at most static + max dynamic
    from mbs.analysis.rotor_health import static_bearing_load
    F0 = static_bearing_load(p)
    assert F0 < m["motor1_bearing_outer_equivalent_load"] < F0 + m["motor1_bearing_outer_force_max"]
    text = res.summary()
    assert "eccentricity" in text and "set the motor's air gap" not in text
    assert "bearing force std" not in text          # the paper's Kmb row, all dashes here


def test_spectral_against_an_ensemble_of_time_domain_runs():
    """Expected RMS (std for forces) against the mean over 24 Newmark realisations of 8 s on the
    rigid track (statistics after 2 s): within 3 % (measured: 0.1-0.9 %), and within three
    standard errors of the mean plus 1 %: the outputs the unbalance line dominates (the rotor's
    bounce, its eccentricity, bearing and pull forces) have a standard error of ~0.05 %, below
    the time step's own effect on that line (the trapezoidal rule integrates 78 Hz at dt = 0.5 ms
    at a frequency warped by ~0.5 %, which the spectral engine's continuous model does not
    have; the paired test above removes it with warp=True)."""
    sc = Scenario(motor_rotor="separate", track="rigid", duration=8.0, discard=2.0)
    names = ["rotor1_z_acc", "rotor1_pitch_acc", "motor1_eccentricity_outer",
             "motor4_eccentricity_inner", "motor1_bearing_outer_force", "motor1_coupling_force",
             "motor1_ump_force", "motor1_z_acc", "frame1_z_acc"]
    expected = simulate(sc, "spectral").metrics()
    samples = {n: [] for n in names}
    for seed in range(24):
        res = simulate(sc.replace(seed=seed), "newmark", progress=False)
        for n in names:
            w = res.signal(n)[res.window]
            samples[n].append(float(np.std(w)) if n.endswith("_force") else res.rms(n))
    for n in names:
        key = f"{n}_std" if n.endswith("_force") else f"{n}_rms"
        mean = np.mean(samples[n])
        se = np.std(samples[n], ddof=1) / np.sqrt(len(samples[n]))
        assert abs(expected[key] / mean - 1) < 0.03, (n, expected[key], mean)
        assert abs(expected[key] - mean) < 3 * se + 1e-2 * mean, (n, expected[key], mean, se)
