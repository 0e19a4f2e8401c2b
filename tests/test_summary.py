"""The summary table: one layout for the time-domain and the spectral results."""
import pytest

from mbs import Parameters, Scenario, simulate


def labels(text):
    return [line[:36].strip() for line in text.splitlines()[1:] if line.startswith("  ")]


@pytest.fixture(scope="module")
def pair():
    sc = Scenario(duration=0.3)
    return simulate(sc, "newmark", progress=False).summary(), simulate(sc, "spectral").summary()


def test_same_rows_and_units_for_both_engines(pair):
    time_domain, spectral = pair
    rows_t, rows_s = labels(time_domain), labels(spectral)
    assert rows_t[:18] == rows_s[:18]                  # the quantity table, row for row
    assert "motor1 vertical acc [m/s2]" in rows_t and "wheel1" in rows_s
    assert all("_" not in r.split(" [")[0] for r in rows_s[:18])   # words, not metric keys
    assert "[N (std)]" not in spectral
    for text in pair:
        assert "wheel-rail force [kN]" in text and "motor health" in text
        assert "(model build and solve)" in text.splitlines()[0]


def test_air_gap_ratio_only_for_a_user_set_gap(pair):
    time_domain, _ = pair
    assert "|zm-zw| max [mm]" in time_domain and "/g0 max" not in time_domain
    p = Parameters().replace(g0=3e-3)
    text = simulate(Scenario(duration=0.3, params=p), "newmark", progress=False).summary()
    assert "|zm-zw|/g0 max, g0 3 mm [-]" in text


def test_isolated_spectral_header_names_no_track():
    text = simulate(Scenario(motor="isolated"), "spectral").summary()
    header = text.splitlines()[0]
    assert "isolated" in header and "ballasted" not in header and "german" not in header
    assert not any("car body" in l or "wheel" in l for l in text.splitlines()[1:])


def test_clearance_is_shown_in_mm():
    """The clearance in mm in the summary as in the plots (issue 27, item 8); the JSON keeps SI."""
    from mbs import Scenario, simulate
    res = simulate(Scenario(duration=0.2), "newmark", progress=False)
    row = next(ln for ln in res.summary().splitlines() if "motor1 clearance" in ln)
    assert "[mm]" in row
    assert float(row.split()[-2]) == pytest.approx(1e3 * res.metrics()["motor1_clearance_rms"], rel=1e-3)


def test_the_spectral_summary_shows_the_rotor_forces():
    """The rotor's zero-mean forces: RMS in the time domain, standard deviation (the same number)
    from the spectral engine; both fill the summary's rows."""
    from mbs import Scenario, simulate
    res = simulate(Scenario(motor_rotor="separate"), engine="spectral", progress=False)
    m = res.metrics()
    for label, key in (("coupling force RMS", "motor1_coupling_force_std"),
                       ("magnetic pull RMS", "motor1_ump_force_std"),
                       ("bearing outer force RMS", "motor1_bearing_outer_force_std")):
        line = next(l for l in res.summary().splitlines() if l.strip().startswith(label))
        assert line.split()[-4] == f"{m[key]:.4g}"
