"""Ride comfort indices of a vertical acceleration: the Sperling index (GB 5599 / UIC 513 form)
and the ISO 2631-1 Wk frequency-weighted RMS. Definitions, sources and limits: docs/indices.md.

Both are evaluated on a record (``acc`` in m/s^2 sampled at ``fs`` Hz) from its discrete Fourier
transform, the record taken as one period (rectangular window, no filter start transient), and
in spectral form from a one-sided PSD (for the spectral engine).

Sperling. For a harmonic of amplitude a (cm/s^2) at f Hz, W = 0.896 (a^3 F(f) / f)^(1/10), with
the vertical correction F(f) = 0.325 f^2 (0.5-5.9 Hz), 400 / f^2 (5.9-20 Hz), 1 (20-40 Hz); a
record's Fourier components combine as W = (sum W_i^10)^(1/10). Components outside GB 5599's
band 0.5-40 Hz are left out: F is not defined there, and below 0.5 Hz lie the quasi-static
motions (curving, gradients, the start transient's drift) the index is not meant to rate.

ISO 2631-1 Wk (vertical, seated, health and comfort): the product of the band-limiting high-pass
(f1 = 0.4 Hz) and low-pass (f2 = 100 Hz) 2nd-order Butterworth filters (Q = 1/sqrt 2), the a-v
transition (f3 = f4 = 12.5 Hz, Q4 = 0.63) and the upward step (f5 = 2.37 Hz, Q5 = 0.91,
f6 = 3.35 Hz, Q6 = 0.91), gain K = 1 (ISO 2631-1:1997 Annex A, the exact values of ISO 8041).
"""
from __future__ import annotations

import math

import numpy as np

from ..util.errors import ParameterError

# --- ISO 2631-1 Wk -------------------------------------------------------------------------
WK_F1, WK_F2 = 0.4, 100.0                  # Hz, band limits
WK_Q12 = 1.0 / math.sqrt(2.0)
WK_F3, WK_F4, WK_Q4 = 12.5, 12.5, 0.63     # a-v transition
WK_F5, WK_Q5, WK_F6, WK_Q6 = 2.37, 0.91, 3.35, 0.91   # upward step
WK_K = 1.0

# --- Sperling (GB 5599) ----------------------------------------------------------------------
SPERLING_BAND = (0.5, 40.0)                # Hz
SPERLING_CONSTANT = 0.896
RAYLEIGH_CUBE = 0.75 * math.sqrt(math.pi)  # E[a^3] / E[a^2]^(3/2) of a Rayleigh amplitude


def wk_transfer(f) -> np.ndarray:
    """Complex Wk(i 2 pi f) of ISO 2631-1 (dimensionless) at frequencies f (Hz, >= 0)."""
    f = np.asarray(f, dtype=float)
    s = 2j * np.pi * f
    w1, w2, w3, w4, w5, w6 = (2 * np.pi * x for x in (WK_F1, WK_F2, WK_F3, WK_F4, WK_F5, WK_F6))
    with np.errstate(divide="ignore", invalid="ignore"):
        high = s**2 / (s**2 + s * w1 / WK_Q12 + w1**2)
        low = w2**2 / (s**2 + s * w2 / WK_Q12 + w2**2)
        transition = (1 + s / w3) / (1 + s / (WK_Q4 * w4) + (s / w4) ** 2)
        step = ((1 + s / (WK_Q5 * w5) + (s / w5) ** 2) / (1 + s / (WK_Q6 * w6) + (s / w6) ** 2)
                * (w5 / w6) ** 2)
    return WK_K * high * low * transition * step


def wk_magnitude(f) -> np.ndarray:
    """|Wk(f)|, the weighting factor ISO 2631-1 Table 3 tabulates."""
    return np.abs(wk_transfer(f))


def sperling_correction(f) -> np.ndarray:
    """Vertical frequency correction F(f) of the Sperling index; 0 outside 0.5-40 Hz."""
    f = np.asarray(f, dtype=float)
    lo, hi = SPERLING_BAND
    with np.errstate(divide="ignore"):
        F = np.where(f < 5.9, 0.325 * f**2, np.where(f < 20.0, 400.0 / np.maximum(f, 1e-300) ** 2, 1.0))
    return np.where((f >= lo) & (f <= hi), F, 0.0)


def _check_record(acc, fs) -> np.ndarray:
    try:
        fs = float(fs)
    except (TypeError, ValueError):
        raise ParameterError(f"sampling rate fs must be a number, got {fs!r}") from None
    if not math.isfinite(fs) or fs <= 0:
        raise ParameterError(f"sampling rate fs must be in (0, inf) Hz, got {fs}")
    acc = np.asarray(acc, dtype=float)
    if acc.ndim != 1 or acc.size < 2:
        raise ParameterError(f"acc must be a 1-D record of at least 2 samples, got shape {acc.shape}")
    if not np.all(np.isfinite(acc)):
        raise ParameterError("acc must be finite (it holds NaN or inf)")
    return acc


def _amplitudes(acc: np.ndarray, fs: float):
    """(f Hz, amplitude of each Fourier component of the record taken as one period)."""
    n = acc.size
    X = np.fft.rfft(acc)
    a = 2.0 * np.abs(X) / n
    a[0] /= 2.0
    if n % 2 == 0:
        a[-1] /= 2.0
    return np.fft.rfftfreq(n, 1.0 / fs), a


def sperling(acc, fs) -> float:
    """Sperling ride index W (vertical) of an acceleration record ``acc`` (m/s^2) sampled at
    ``fs`` Hz: the Fourier components in 0.5-40 Hz, W = (sum 0.896^10 a_i^3 F(f_i) / f_i)^(1/10)
    with a_i in cm/s^2. A zero record gives 0."""
    return ride_indices(acc, fs)[0]


def iso2631_weighted_rms(acc, fs) -> float:
    """ISO 2631-1 Wk frequency-weighted RMS a_w (m/s^2) of a vertical acceleration record:
    sqrt(sum |Wk(f_k)|^2 a_k^2 / 2) over the record's Fourier components (Parseval; the record
    taken as one period, so no filter start transient; the mean has weight 0)."""
    return ride_indices(acc, fs)[1]


def ride_indices(acc, fs) -> tuple[float, float]:
    """(Sperling W, ISO 2631-1 a_w in m/s^2) of one record, from one Fourier transform."""
    acc = _check_record(acc, fs)
    f, a = _amplitudes(acc, float(fs))
    F = sperling_correction(f)
    keep = F > 0
    W = float(SPERLING_CONSTANT * np.sum((100.0 * a[keep]) ** 3 * F[keep] / f[keep]) ** 0.1)
    power = a**2 / 2.0
    power[0] = a[0] ** 2
    if acc.size % 2 == 0:
        power[-1] = a[-1] ** 2
    return W, float(math.sqrt(np.sum(wk_magnitude(f) ** 2 * power)))


# --- spectral forms --------------------------------------------------------------------------
def iso2631_weighted_rms_spectral(f, weights, S, lines=(), wk2=None) -> float:
    """a_w from a one-sided PSD: sqrt(integral |Wk|^2 S df + sum |Wk(f_r)|^2 |A_r|^2 / 2), with the
    integral a quadrature (nodes f Hz, weights Hz, S in (m/s^2)^2/Hz) and harmonic lines
    (f_r Hz, complex amplitude A_r m/s^2). ``wk2``: |Wk(f)|^2 at the nodes if already known."""
    f = np.asarray(f, dtype=float)
    if wk2 is None:
        wk2 = wk_magnitude(f) ** 2
    var = float(np.dot(np.asarray(weights) * wk2, np.asarray(S)))
    for fr, A in lines:
        var += float(wk_magnitude(fr)) ** 2 * abs(A) ** 2 / 2.0
    return math.sqrt(var)


def sperling_spectral(f, weights, S, record_length: float, lines=(), F=None) -> float:
    """Expected-value form of the Sperling index of a Gaussian record of ``record_length`` s
    with one-sided PSD S ((m/s^2)^2/Hz at quadrature nodes f Hz with weights Hz) plus harmonic
    lines (f_r Hz, complex amplitude A_r m/s^2): (E[W^10])^(1/10).

    A record of length T has Fourier components every df = 1/T whose amplitudes are Rayleigh
    distributed with E[a^2] = 2 S df, so E[a^3] = (3 sqrt(pi)/4) (2 S df)^(3/2) and
    E[W^10] = 0.896^10 [(3 sqrt(pi)/4) (2 df)^(3/2) / df  integral S^(3/2) F / f df + sum A^3 F / f].
    Unlike an RMS, the index of a random record depends on its length, as T^(-1/20).
    ``F``: the correction F(f) at the nodes if already known."""
    if not (isinstance(record_length, (int, float)) and math.isfinite(record_length)
            and record_length > 0):
        raise ParameterError(f"record_length must be in (0, inf) s, got {record_length!r}")
    f = np.asarray(f, dtype=float)
    if F is None:
        F = sperling_correction(f)
    keep = F > 0
    df = 1.0 / record_length
    S_cm = 1e4 * np.asarray(S, dtype=float)[keep]           # (cm/s^2)^2/Hz
    integral = np.sum(np.asarray(weights)[keep] * np.maximum(S_cm, 0.0) ** 1.5 * F[keep] / f[keep])
    total = RAYLEIGH_CUBE * (2.0 * df) ** 1.5 / df * integral
    for fr, A in lines:
        Fr = float(sperling_correction(fr))
        if Fr > 0:
            total += (100.0 * abs(A)) ** 3 * Fr / fr
    return float(SPERLING_CONSTANT * total ** 0.1)
