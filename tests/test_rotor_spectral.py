"""The separate rotor on the spectral engine against the time domain on the ballasted track
(docs/motor-rotor.md, Validation; the full figures: python -m studies.rotor_validation): the
expected RMS against a small Newmark ensemble, and the bearing forces' Dirlik DELs against
rainflow counting."""
from __future__ import annotations

import numpy as np
import pytest

from mbs import Parameters, Scenario, simulate
from mbs.analysis import fatigue
from mbs.engines import spectral

from studies.rotor_validation import ensemble

# every kind of output the rotor touches: motor, rotor, eccentricity, bearing, coupling and pull
# forces, frame, car body, wheel force
NAMES = ("motor1_z_acc", "motor1_pitch_acc", "rotor1_z_acc", "rotor1_pitch_acc",
         "motor1_eccentricity_outer", "motor4_eccentricity_inner", "motor1_bearing_outer_force",
         "motor1_coupling_force", "motor1_ump_force", "frame1_z_acc", "carbody_z_acc",
         "wheel1_force")
SEEDS = 12


def test_spectral_against_an_ensemble_on_the_ballasted_track():
    """Expected RMS (std for forces) against the mean of 12 Newmark realisations of 6 s on the
    ballasted track at 250 km/h (statistics after 2 s): within three standard errors of the
    ensemble mean plus 1 %, the allowance of the rigid-track test (test_motor_rotor.py) for the
    time step's warping of the 78 Hz unbalance line, which the paired comparison removes (the
    outputs that line dominates have standard errors of ~0.05 %). The 48-seed figures of the
    study: docs/motor-rotor.md."""
    sc = Scenario(motor_rotor="separate", track="ballasted", duration=6.0, discard=2.0)
    rows = ensemble(sc, range(SEEDS), NAMES, progress=False)
    for n, r in rows.items():
        assert abs(r["deviation"]) < 3 * r["rel_se"] + 0.01, (n, r)


def test_bearing_dels_dirlik_against_rainflow():
    """The spectral engine's bearing DELs (Dirlik with the unbalance line) against rainflow
    counting of its own response synthesised in time for one seed (20 s) and of Newmark's run of
    that seed (the engine's steady-state DEL keys, 10 s): within 10 %, the method's accuracy of
    the hanger DELs (docs/indices.md), for the default rotor (the 78 Hz line 8x the random part)
    and without unbalance (e = 0: the random part alone)."""
    for design in ({}, {"e": 0.0}):
        sc = Scenario(params=Parameters().replace(**design), motor_rotor="separate",
                      duration=21.0, discard=1.0, seed=3)
        m = simulate(sc, "spectral").metrics()
        names = ("motor1_bearing_outer_force", "motor1_bearing_inner_force")
        t, y = spectral.paired_signals(sc, 3, names)
        td = simulate(sc.replace(duration=11.0), "newmark", progress=False).metrics()
        for name in names:
            for exponent, suffix in ((5.0, "_del"), (3.0, "_del_m3")):
                rf = fatigue.del_rainflow(y[name], exponent, t[-1] - t[0])
                assert m[name + suffix] == pytest.approx(rf, rel=0.10), (design, name, suffix)
                assert m[name + suffix] == pytest.approx(td[name + suffix], rel=0.10), (design, name, suffix)


def test_bearing_dels_from_a_batch_are_those_of_a_solve():
    """evaluate_batch gives the bearing DELs (by key, alone) as solve() does."""
    sc = Scenario(motor_rotor="separate")
    keys = ["motor2_bearing_inner_force_del", "motor2_bearing_inner_force_del_m3"]
    batch = spectral.evaluate_batch(sc, [{"Km1": 2e6}], keys=keys)
    one = simulate(sc.replace(params=sc.params.replace(Km1=2e6)), "spectral").metrics()
    assert set(batch) == set(keys)
    for k in keys:
        assert batch[k][0] == pytest.approx(one[k], rel=1e-9)
    assert np.isfinite(batch[keys[0]][0]) and batch[keys[0]][0] > 0
