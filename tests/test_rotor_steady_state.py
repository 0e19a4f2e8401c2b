"""The separate rotor's maxima in steady state and its magnetic stability (mbs.analysis.rotor_health,
docs/motor-rotor.md): the start-up transient of the unbalance ringing the rotor on its bearings is
excluded from the maxima, DELs, P_eq and the rub check (an audit measured the largest
eccentricity at 300 km/h as 3.85 % of g0 with it, 2.55 % in steady state, with the rotor
defaults of then); the nonlinear pull's stability limit, from the Maxwell stress itself."""
from __future__ import annotations

import math

import numpy as np
import pytest

from mbs import Parameters, Scenario, simulate
from mbs.analysis import rotor_health
from mbs.analysis.results import rotor_gap_warnings
from mbs.physics.vehicle import MU0, coords, ump_stiffness
from studies.motor_rotor import OLD_ROTOR_DEFAULTS

OLD = Parameters().replace(**OLD_ROTOR_DEFAULTS)


def _eccentricity(res, p, window):
    e = np.max([np.abs(res.signal(f"motor{i}_eccentricity_{b}")) for i in range(1, 5)
                for b in ("outer", "inner")], axis=0)
    return float(e[window].max() / p.g0)


def test_maxima_exclude_the_start_up_transient():
    sc = Scenario(speed_kmh=300, irregularity="german-low", motor_rotor="separate", duration=4.0,
                  params=OLD)
    assert sc.discard == 0.0
    res = simulate(sc, "newmark", progress=False)
    m = res.metrics()
    ratio = max(m[f"motor{i}_eccentricity_ratio_max"] for i in range(1, 5))
    everything = _eccentricity(res, OLD, res.t >= 0)
    assert everything == pytest.approx(0.0385, abs=0.0005)            # the audit's 3.85 %
    assert _eccentricity(res, OLD, res.t < 0.05) == everything         # in the first 50 ms
    assert ratio == pytest.approx(0.0255, abs=0.0005)                  # its 2.55 % in steady state
    settle = rotor_health.settling_time(OLD)
    assert settle == pytest.approx(math.log(100) * OLD.Mr / OLD.Cbr)   # bounce decays slower
    assert m["rotor_steady_state_from"] == settle
    assert ratio == pytest.approx(_eccentricity(res, OLD, res.t >= settle), rel=1e-12)
    # the same as a run discarding 1 s; the RMS values keep the statistics window
    d1 = simulate(sc.replace(discard=1.0), "newmark", progress=False).metrics()
    assert max(d1[f"motor{i}_eccentricity_ratio_max"] for i in range(1, 5)) == pytest.approx(ratio)
    assert d1["rotor_steady_state_from"] == 1.0
    w = res.window
    for key, sig in (("rotor1_z_acc_rms", "rotor1_z_acc"),
                     ("motor1_bearing_outer_force_rms", "motor1_bearing_outer_force")):
        assert m[key] == pytest.approx(float(np.sqrt(np.mean(res.signal(sig)[w] ** 2))), rel=1e-12)
    steady = res.rotor_window
    assert m["motor1_bearing_outer_force_max"] == pytest.approx(
        float(np.max(np.abs(res.signal("motor1_bearing_outer_force")[steady]))), rel=1e-12)
    assert not res.warnings


def test_a_run_too_short_for_steady_state_says_so():
    res = simulate(Scenario(motor_rotor="separate", duration=0.2), "newmark", progress=False)
    assert any("too short to leave the rotors' start-up transient" in w for w in res.warnings)
    assert res.metrics()["rotor_steady_state_from"] == 0.0


def test_the_nonlinear_pull_from_the_air_gap_field():
    """F = k_ump e (1 - eps^2)^-1.5: the Maxwell stress of a rotating 4-pole field over the
    eccentric gap, as in test_motor_rotor, up to eps = 0.6 (+1.5 % at eps = 0.1)."""
    p = Parameters()
    theta = np.linspace(0.0, 2 * np.pi, 2881)[:-1]
    wt = np.linspace(0.0, 2 * np.pi, 97)[:-1]
    for eps in (0.1, 0.3, 0.6):
        e = eps * p.g0
        B = p.B0 * np.cos(2 * theta[None, :] - wt[:, None]) * p.g0 / (p.g0 - e * np.cos(theta))[None, :]
        force = np.sum((B ** 2 / (2 * MU0)).mean(axis=0) * np.cos(theta)) * (2 * np.pi / theta.size) * p.Rr * p.Lr
        assert force / (ump_stiffness(p) * e) == pytest.approx((1 - eps ** 2) ** -1.5, rel=1e-6)
    assert (1 - 0.1 ** 2) ** -1.5 == pytest.approx(1.015, abs=5e-4)


def test_the_magnetic_stability_limit():
    p = Parameters()
    eps = rotor_health.critical_eccentricity_ratio(p)
    assert eps == pytest.approx(0.63, abs=0.01)                 # the audit's ~0.63 g0
    k = ump_stiffness(p)
    force = lambda x: k * x * p.g0 * (1 - x ** 2) ** -1.5
    h = 1e-7
    tangent = (force(eps + h) - force(eps - h)) / (2 * h * p.g0)
    assert tangent == pytest.approx(2 * p.Kbr, rel=1e-6)
    assert rotor_health.critical_eccentricity_ratio(p.replace(B0=0.0)) == 1.0
    # the warnings: below the limit none, between the limit and g0 the stability line, at g0 rub
    c = coords(0, "separate")
    x = np.zeros((50, len(c)))
    t = np.arange(50) * 0.1
    for ratio, expect in ((0.5 * eps, None), (0.5 * (1 + eps), "magnetic stability limit"),
                          (1.05, "rub the stator")):
        x[:, c.index("zr1")] = ratio * p.g0          # rotor 1 below its stator, both planes
        found = rotor_gap_warnings(x, c, p, t, 0.0)
        if expect is None:
            assert found == []
        else:      # the two bearing planes of motor 1, and nothing else
            assert len(found) == 2 and all(w.startswith("motor1_") and expect in w for w in found)
