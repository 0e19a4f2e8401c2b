"""Damage-equivalent loads (mbs.analysis.fatigue): rainflow against hand counts, Dirlik against rainflow,
the hanger DEL keys of the engines, the static sag."""
import math

import numpy as np
import pytest
import scipy.signal as ss

from mbs import Parameters, Scenario, simulate
from mbs.analysis import fatigue
from mbs.engines import spectral
from mbs.util.errors import ParameterError
from mbs.physics.parameters import GRAVITY


def test_rainflow_del_of_the_astm_example():
    """ASTM E1049-85 section 5.4.4 (Fig. 6) counts its example history -2 1 -3 5 -1 3 -4 4 -2 by
    hand: half cycles of range 3, 6 and 9, one and a half of range 4 and one full cycle of 8."""
    x = [-2, 1, -3, 5, -1, 3, -4, 4, -2]
    ranges, counts = fatigue.rainflow_cycles(x)
    got = sorted(zip(ranges.tolist(), counts.tolist()))
    merged = {}
    for r, c in got:
        merged[r] = merged.get(r, 0.0) + c
    assert merged == {3.0: 0.5, 4.0: 1.5, 6.0: 0.5, 8.0: 1.0, 9.0: 0.5}
    for m in (3.0, 5.0):
        expect = ((0.5 * 3**m + 1.5 * 4**m + 0.5 * 6**m + 8**m + 0.5 * 9**m) / 2.0) ** (1 / m)
        assert fatigue.del_rainflow(x, m, n_eq=2.0) == pytest.approx(expect, rel=1e-12)


def test_rainflow_del_of_a_triangle_wave():
    """Hand count of 0, A, -A, A, ... (21 alternating points), 0: each of the 20 swings between
    +A and -A is a half cycle of range 2A (every three-point test has Y containing the start),
    so 10 cycles of 2A, and the first rise 0 -> A and the last fall A -> 0 are halves of A."""
    A = 2.0
    x = [0.0] + [A, -A] * 10 + [A, 0.0]
    r, c = fatigue.rainflow_cycles(x)
    assert np.sum(c[np.isclose(r, 2 * A)]) == pytest.approx(10.0)
    assert np.sum(c[np.isclose(r, A)]) == pytest.approx(1.0)
    m = 5.0
    expect = ((10.0 * (2 * A) ** m + 1.0 * A ** m) / 7.0) ** (1 / m)
    assert fatigue.del_rainflow(x, m, 7.0) == pytest.approx(expect, rel=1e-12)


def test_bad_input_is_refused():
    with pytest.raises(ParameterError, match="Wöhler exponent m"):
        fatigue.del_rainflow([0, 1, 0], m=0.5)
    with pytest.raises(ParameterError, match="n_eq"):
        fatigue.del_rainflow([0, 1, 0], 5, n_eq=0)
    with pytest.raises(ParameterError, match="NaN"):
        fatigue.del_rainflow([0, np.nan, 0], 5, 1)
    with pytest.raises(ParameterError, match="f_hz must increase"):
        fatigue.del_spectral([2.0, 1.0], [1.0, 1.0], 5, 1, 1)


def _gaussian_record(seed=1, fs=1000.0, T=600.0, band=(5.0, 40.0)):
    rng = np.random.default_rng(seed)
    b, a = ss.butter(4, band, btype="band", fs=fs)
    return ss.lfilter(b, a, rng.standard_normal(int(fs * T))), fs, T


@pytest.mark.parametrize("m", [3.0, 5.0])
def test_dirlik_against_rainflow_of_a_gaussian_record(m):
    """A 600 s broad-band Gaussian record: Dirlik's expected DEL from its Welch PSD within 4 %
    of the rainflow DEL of the record itself (Dirlik's typical accuracy is a few %)."""
    y, fs, T = _gaussian_record()
    f, G = ss.welch(y, fs=fs, nperseg=8192)
    assert fatigue.del_spectral(f, G, m, T, T) == pytest.approx(fatigue.del_rainflow(y, m, T), rel=0.04)


def test_dominant_sine_on_noise():
    """A sine 6x the noise's RMS at 80 Hz on a 5-40 Hz noise: the spectral DEL with the sine as a
    line between -1 % and +7 % of rainflow (the sine-riding estimate adds the full 2a to every
    noise cycle, an upper bound; treating the sine as Gaussian would be ~27 % high at m = 5)."""
    y, fs, T = _gaussian_record(T=200.0)
    f, G = ss.welch(y, fs=fs, nperseg=8192)
    a = 6 * np.sqrt(2) * y.std()
    t = np.arange(y.size) / fs
    x = y + a * np.cos(2 * np.pi * 80.0 * t)
    for m in (3.0, 5.0):
        ratio = fatigue.del_spectral(f, G, m, T, T, lines=((80.0, a),)) / fatigue.del_rainflow(x, m, T)
        assert 0.99 < ratio < 1.07, (m, ratio)
    g = math.gamma(1 + 5 / 2) ** (1 / 5)
    assert g > 1.25        # why the Gaussian treatment of a sine is not used alone


@pytest.mark.parametrize("design", [{"Km1": 1e7, "Km2": 1e7}, {"Km1": 2e5, "Km2": 2e6, "Cm1": 1e3, "Cm2": 1e3}],
                         ids=["stiff-unbalance-dominated", "asymmetric"])
def test_spectral_del_against_rainflow_of_the_same_linear_response(design):
    """The spectral engine's hanger DELs (Dirlik with the unbalance line) against rainflow counting
    of its own response synthesised in time for one seed (paired_signals), 20 s: within 10 %
    (the 60 s study over six designs: docs/indices.md)."""
    sc = Scenario(params=Parameters().replace(**design), duration=21.0, discard=1.0, seed=3)
    m = simulate(sc, engine="spectral").metrics()
    names = ("motor1_km1_force", "motor1_km2_force")
    t, y = spectral.paired_signals(sc, 3, names)
    for name in names:
        for exponent, suffix in ((5.0, "_del"), (3.0, "_del_m3")):
            rf = fatigue.del_rainflow(y[name], exponent, t[-1] - t[0])
            assert m[name + suffix] == pytest.approx(rf, rel=0.10), (name, suffix)


def test_time_domain_del_keys_and_static_sag():
    """Result's hanger DEL keys are del_rainflow of the force over the statistics window (1 cycle
    per second); the static sags carry the motor's weight with zero moment about its centre."""
    sc = Scenario(duration=0.6, discard=0.1)
    res = simulate(sc, engine="newmark", progress=False)
    m = res.metrics()
    w = res.window
    record = res.t[w][-1] - res.t[w][0]
    f = res.signal("motor2_km1_force")[w]
    assert m["motor2_km1_force_del"] == pytest.approx(fatigue.del_rainflow(f, 5.0, record), rel=1e-12)
    assert m["motor2_km1_force_del_m3"] == pytest.approx(fatigue.del_rainflow(f, 3.0, record), rel=1e-12)
    travel = res.signal("motor2_km1_travel")[w]
    assert m["motor2_km1_travel_rms"] == pytest.approx(np.sqrt(np.mean(travel ** 2)))
    p = sc.params
    f1, f2 = p.Km1 * m["motor1_km1_static_sag"], p.Km2 * m["motor1_km2_static_sag"]
    assert f1 + f2 == pytest.approx(p.Mm * GRAVITY, rel=1e-12)
    assert f1 * p.L1 == pytest.approx(f2 * p.L2, rel=1e-12)
    lumped = simulate(sc.replace(motor="lumped"), engine="newmark", progress=False).metrics()
    assert lumped["motor1_km1_force_del"] is None and lumped["motor1_km1_static_sag"] is None
