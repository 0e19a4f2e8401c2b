"""Ride comfort indices (mbs.analysis.comfort) against their closed forms and the standard's tables."""
import math

import numpy as np
import pytest

from mbs.analysis import comfort
from mbs.util.errors import ParameterError

FS = 200.0


def sine(amp, f, T, fs=FS, phase=0.3):
    t = np.arange(int(round(T * fs))) / fs
    return amp * np.sin(2 * np.pi * f * t + phase)


def sperling_closed_form(amp_ms2, f):
    """W = 0.896 (a^3 F / f)^(1/10), a in cm/s^2, F of GB 5599 written out by hand."""
    F = 0.325 * f**2 if f < 5.9 else (400.0 / f**2 if f < 20 else 1.0)
    return 0.896 * ((100 * amp_ms2) ** 3 * F / f) ** 0.1


@pytest.mark.parametrize("f", [0.5, 1.0, 3.0, 5.5, 6.0, 8.0, 12.0, 19.5, 25.0, 40.0])
def test_sperling_of_a_sine_is_the_closed_form(f):
    amp = 0.35
    assert comfort.sperling(sine(amp, f, 10.0), FS) == pytest.approx(sperling_closed_form(amp, f), rel=1e-9)


def test_sperling_leaves_out_components_outside_05_40_hz():
    inside = comfort.sperling(sine(0.3, 2.0, 10.0), FS)
    for f in (0.3, 45.0, 80.0):
        outside = comfort.sperling(sine(0.3, f, 10.0), FS)
        assert outside < 1e-3 * inside, (f, outside)   # round-off only (its 10th root)


def test_sperling_two_sines_combine_by_the_tenth_power():
    a1, f1, a2, f2 = 0.2, 2.0, 0.5, 9.0
    W = comfort.sperling(sine(a1, f1, 10.0) + sine(a2, f2, 10.0, phase=1.1), FS)
    expect = (sperling_closed_form(a1, f1) ** 10 + sperling_closed_form(a2, f2) ** 10) ** 0.1
    assert W == pytest.approx(expect, rel=1e-9)


def test_sperling_of_a_bin_centred_sine_does_not_depend_on_the_record_length():
    values = [comfort.sperling(sine(0.4, 4.0, T), FS) for T in (2.0, 5.0, 12.5, 40.0)]
    assert max(values) / min(values) - 1 < 1e-10


@pytest.mark.parametrize("fn", [comfort.sperling, comfort.iso2631_weighted_rms])
def test_bad_records_are_refused(fn):
    good = sine(0.1, 2.0, 2.0)
    for fs in (0.0, -10.0, math.nan, math.inf, "x"):
        with pytest.raises(ParameterError, match="fs"):
            fn(good, fs)
    for acc in ([], [1.0], good.reshape(2, -1)):
        with pytest.raises(ParameterError, match="acc"):
            fn(acc, FS)
    bad = good.copy()
    bad[7] = np.nan
    with pytest.raises(ParameterError, match="NaN"):
        fn(bad, FS)


# ISO 8041-1:2017 Annex B, Table B.8: design-goal factors of Wk at the one-third-octave band
# centres 10^(n/10) Hz, 4 significant figures, as transcribed in jmrplens/phonometry,
# tests/reference_data/vibration.py (ISO8041_1_ANNEX_B_FACTORS["Wk"]). ISO 2631-1:1997 Table 3
# prints the same function at the nominal centres, to 3 figures (x 1000).
WK_TABLE_B8 = {
    -10: 0.03121, -9: 0.04931, -8: 0.07756, -7: 0.1207, -6: 0.1832, -5: 0.2644, -4: 0.3504,
    -3: 0.4188, -2: 0.4588, -1: 0.4767, 0: 0.4825, 1: 0.4846, 2: 0.4935, 3: 0.5308, 4: 0.6335,
    5: 0.8071, 6: 0.9648, 7: 1.039, 8: 1.054, 9: 1.037, 10: 0.9884, 11: 0.8989, 12: 0.7743,
    13: 0.6373, 14: 0.5103, 15: 0.4031, 16: 0.316, 17: 0.2451, 18: 0.1857, 19: 0.1339,
    20: 0.08873, 21: 0.05311, 22: 0.02922, 23: 0.01528, 24: 0.007795, 25: 0.003935, 26: 0.001978,
}


def test_wk_against_the_standards_table():
    """|Wk| at every band 0.1-400 Hz rounds to the printed 4 significant figures (the print
    rounding, half a unit of the last figure, is the table's own precision)."""
    for n, ref in WK_TABLE_B8.items():
        got = float(comfort.wk_magnitude(10 ** (n / 10)))
        half_unit = 0.5 * 10 ** (math.floor(math.log10(ref)) - 3)
        assert abs(got - ref) <= half_unit * 1.0001, (n, got, ref)


@pytest.mark.parametrize("f", [0.8, 1.0, 2.0, 4.0, 6.3, 8.0, 16.0, 31.5, 63.0])
def test_weighted_rms_of_a_sine_is_wk_times_its_rms(f):
    T = 20.0                                       # f T integer: bin-centred
    acc = sine(0.7, f, T)
    expect = float(comfort.wk_magnitude(f)) * 0.7 / math.sqrt(2)
    assert comfort.iso2631_weighted_rms(acc, FS) == pytest.approx(expect, rel=1e-9)


def test_weighted_rms_of_an_off_bin_sine_within_leakage():
    acc = sine(0.7, 6.37, 10.05)
    expect = float(comfort.wk_magnitude(6.37)) * 0.7 / math.sqrt(2)
    assert comfort.iso2631_weighted_rms(acc, FS) == pytest.approx(expect, rel=5e-3)


def test_spectral_forms_match_records_of_that_spectrum():
    """Gaussian records with a known PSD (complex Gaussian Fourier coefficients): the spectral
    ISO value is their weighted RMS, the spectral Sperling form the mean of their W^10."""
    rng = np.random.default_rng(5)
    T, n = 10.0, 2000
    f = np.fft.rfftfreq(n, 1 / FS)
    S = np.where((f > 0.7) & (f < 35.0), 1e-3 * (1 + f / 5.0) ** -1.5, 0.0)    # (m/s^2)^2/Hz
    W10, aw2 = [], []
    for _ in range(200):
        X = (rng.normal(size=f.size) + 1j * rng.normal(size=f.size)) * np.sqrt(S * (1 / T) / 4)   # E a^2 = 2 S df
        acc = np.fft.irfft(X, n) * n
        W10.append(comfort.sperling(acc, FS) ** 10)
        aw2.append(comfort.iso2631_weighted_rms(acc, FS) ** 2)
    df = 1 / T
    weights = np.full(f.size, df)
    W_spec = comfort.sperling_spectral(f, weights, S, T)
    aw_spec = comfort.iso2631_weighted_rms_spectral(f, weights, S)
    se = np.std(W10, ddof=1) / np.sqrt(len(W10))           # W^10 of a record is a random sum
    assert abs(np.mean(W10) - W_spec**10) < 3 * se, (np.mean(W10), W_spec**10, se)
    assert np.mean(W10) ** 0.1 == pytest.approx(W_spec, rel=5e-3)
    assert math.sqrt(np.mean(aw2)) == pytest.approx(aw_spec, rel=1e-2)
    # the spectral Sperling value of a line is the sine's closed form
    line = comfort.sperling_spectral(f, weights, 0 * S, T, lines=((3.0, 0.2j),))
    assert line == pytest.approx(sperling_closed_form(0.2, 3.0), rel=1e-12)
    with pytest.raises(ParameterError, match="record_length"):
        comfort.sperling_spectral(f, weights, S, 0.0)
