"""Damage-equivalent loads (DEL) of a force record or a force spectrum: the fatigue of the motor
hanger brackets. Definitions, slopes and the Dirlik/rainflow comparison: docs/indices.md.

With Basquin's S-N curve N(S) = a S^-m and Palmer-Miner's rule, a load history of cycles
(ranges S_i, counts n_i) does the damage of n_eq cycles of the constant range

    DEL = (sum_i n_i S_i^m / n_eq)^(1/m)            (N, the unit of the force).

Convention here: n_eq = 1 cycle per second of the record (DEL is then a rate-like quantity that
does not depend on the record's length, so runs of different lengths compare directly).

* ``del_rainflow``: the cycles from rainflow counting (ASTM E1049-85, section 5.4.4) by the
  ``rainflow`` package; residual half cycles are counted as halves (n = 0.5).
* ``del_spectral``: the expected DEL of a stationary Gaussian load with a one-sided PSD, from
  Dirlik's (1985) empirical probability density of the rainflow ranges, whose moments are closed
  form: with Z = S / (2 sqrt(m0)),

      p(Z) = D1/Q e^(-Z/Q) + D2 Z/R^2 e^(-Z^2/(2R^2)) + D3 Z e^(-Z^2/2),
      E[Z^m] = D1 Q^m Gamma(1+m) + (D2 R^m + D3) 2^(m/2) Gamma(1+m/2),

  and the expected number of cycles per second the rate of peaks nu_p = sqrt(m4/m2), where
  m_k = integral f^k G(f) df (f in Hz).

Wöhler exponent m (the slope of the S-N curve): default 5, also m = 3. For welded steel details
under direct stress ranges EN 1993-1-9:2005 (Fig. 7.1) and the IIW recommendations (Hobbacher
2016) use m = 3 above the constant-amplitude fatigue limit (N <= 5e6 in EN 1993-1-9) and m = 5
between 5e6 and 1e8 cycles; EN 1993-1-9 uses m = 5 for shear stress ranges (Fig. 7.2). A hanger
bracket sees ~1e9 load cycles in its life, mostly small ones, so m = 5 is the default here and
m = 3 the conservative alternative. A single slope ignores the knee and the cut-off: the DEL is a
comparison of designs, not a life prediction.
"""
from __future__ import annotations

import math

import numpy as np

from ..util.errors import ParameterError

DEFAULT_M = 5.0
WOHLER_EXPONENTS = (5.0, 3.0)       # reported: the default and the conservative slope
_NARROWBAND = 1.0 - 1e-6            # irregularity factor above which Dirlik's D1 term is 0/0
_UNIT_GRID = np.linspace(0.0, 1.0, 401)     # quadrature of the shifted moment: < 0.1 % of the DEL


def _check_m(m) -> float:
    try:
        m = float(m)
    except (TypeError, ValueError):
        raise ParameterError(f"Wöhler exponent m must be a number in [1, 20], got {m!r}") from None
    if not 1.0 <= m <= 20.0:
        raise ParameterError(f"Wöhler exponent m must be a number in [1, 20], got {m!r}")
    return m


def _check_positive(name: str, value) -> float:
    try:
        value = float(value)
    except (TypeError, ValueError):
        raise ParameterError(f"{name} must be a positive finite number, got {value!r}") from None
    if not (math.isfinite(value) and value > 0):
        raise ParameterError(f"{name} must be a positive finite number, got {value!r}")
    return value


def rainflow_cycles(x) -> tuple[np.ndarray, np.ndarray]:
    """(ranges, counts) of a record by ASTM E1049-85 rainflow counting (``rainflow`` package);
    counts are 1 for full cycles and 0.5 for the residual half cycles."""
    import rainflow      # here: a spectral or env evaluation needs no counting
    x = np.asarray(x, dtype=float).ravel()
    if not np.all(np.isfinite(x)):
        raise ParameterError("del_rainflow: the record contains NaN or inf")
    if x.size < 3:
        return np.zeros(0), np.zeros(0)
    cyc = [(r, c) for r, _, c, _, _ in rainflow.extract_cycles(x)]
    if not cyc:
        return np.zeros(0), np.zeros(0)
    arr = np.array(cyc, dtype=float)
    return arr[:, 0], arr[:, 1]


def del_from_cycles(ranges, counts, m: float, n_eq: float) -> float:
    """(sum n_i S_i^m / n_eq)^(1/m) of counted cycles (N)."""
    m, n_eq = _check_m(m), _check_positive("n_eq", n_eq)
    ranges, counts = np.asarray(ranges, dtype=float), np.asarray(counts, dtype=float)
    if not ranges.size:
        return 0.0
    return float((np.sum(counts * ranges ** m) / n_eq) ** (1.0 / m))


def del_rainflow(x, m: float = DEFAULT_M, n_eq: float = 1.0) -> float:
    """Damage-equivalent load (unit of x, N for a force) of the record x: rainflow ranges
    (ASTM E1049, half cycles as halves), Wöhler exponent m, n_eq equivalent cycles (the
    project's convention: n_eq = the record's length in s, 1 cycle per second)."""
    return del_from_cycles(*rainflow_cycles(x), m, n_eq)


def spectral_moments(f_hz, psd, orders=(0, 1, 2, 4)) -> tuple:
    """m_k = integral f^k G(f) df (trapezoidal rule) of a one-sided PSD G (unit^2/Hz) on f (Hz)."""
    f = np.asarray(f_hz, dtype=float)
    G = np.asarray(psd, dtype=float)
    if f.shape != G.shape or f.ndim != 1 or f.size < 2:
        raise ParameterError(f"del_spectral: f_hz and psd must be 1-D arrays of equal length >= 2, "
                             f"got shapes {f.shape} and {G.shape}")
    if not (np.all(np.isfinite(f)) and np.all(np.isfinite(G))) or np.any(G < 0) or np.any(np.diff(f) <= 0):
        raise ParameterError("del_spectral: f_hz must increase, psd be finite and non-negative")
    return tuple(float(np.trapezoid(f ** k * G, f)) for k in orders)


def _dirlik_coefficients(m0, m1, m2, m4):
    """Dirlik's D1, D2, D3, Q, R and the irregularity factor gamma (arrays)."""
    xm = m1 / m0 * np.sqrt(m2 / m4)
    gamma = m2 / np.sqrt(m0 * m4)                      # irregularity factor, in (0, 1]
    D1 = 2.0 * (xm - gamma ** 2) / (1.0 + gamma ** 2)
    R = (gamma - xm - D1 ** 2) / (1.0 - gamma - D1 + D1 ** 2)
    D2 = (1.0 - gamma - D1 + D1 ** 2) / (1.0 - R)
    D3 = 1.0 - D1 - D2
    Q = 1.25 * (gamma - D3 - D2 * R) / D1
    return D1, D2, D3, Q, R, gamma


def _dirlik_density(m0, m1, m2, m4):
    """(D1, D2, D3, Q, R, valid) with a narrow band (gamma -> 1, where D1 and Q are 0/0)
    replaced by Rayleigh's density (D3 = 1), and valid = m0 > 0."""
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        D1, D2, D3, Q, R, gamma = _dirlik_coefficients(m0, m1, m2, m4)
    narrow = ~(gamma < _NARROWBAND)
    D1, D2, D3 = (np.where(narrow, a, b) for a, b in ((0.0, D1), (0.0, D2), (1.0, D3)))
    return D1, D2, D3, np.where(narrow, 1.0, Q), np.where(narrow, 1.0, R), m0 > 0


def _range_moments(m0, m1, m2, m4, exponents, shift=None) -> list:
    """E[(S + shift)^m] of the rainflow range S by Dirlik's density, for each m of ``exponents``
    (one density, one quadrature grid), from the spectral moments (arrays broadcast; Hz-based
    moments, any unit of the load). Closed form for no shift, else a quadrature over the
    density; a zero spectrum gives shift^m."""
    D1, D2, D3, Q, R, valid = _dirlik_density(m0, m1, m2, m4)
    scale = 2.0 * np.sqrt(m0)
    out = []
    if shift is None or not np.any(shift):
        for m in exponents:
            g1, g2 = math.gamma(1.0 + m), 2.0 ** (m / 2) * math.gamma(1.0 + m / 2)
            with np.errstate(over="ignore", invalid="ignore"):
                ez = D1 * Q ** m * g1 + (D2 * R ** m + D3) * g2
            out.append(np.where(valid, scale ** m * ez, 0.0))
        return out
    # quadrature in Z = S / (2 sqrt(m0)) up to where every term's tail is negligible
    zmax = np.maximum(np.maximum(60.0 * Q, 12.0 * np.maximum(R, 1.0)), 12.0)[..., None]
    z = _UNIT_GRID * zmax
    Qe, Re = Q[..., None], R[..., None]
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        p = (D1[..., None] / Qe * np.exp(-z / Qe) + D2[..., None] * z / Re ** 2 * np.exp(-z ** 2 / (2 * Re ** 2))
             + D3[..., None] * z * np.exp(-z ** 2 / 2))
        base = np.where(valid[..., None], scale[..., None] * z, 0.0) + shift[..., None]
    dz = np.diff(z, axis=-1)
    for m in exponents:
        y = p * base ** m
        integral = np.sum(0.5 * (y[..., 1:] + y[..., :-1]) * dz, axis=-1)
        out.append(np.where(valid, integral, shift ** m))
    return out


def dirlik_del_rates(m0, m1, m2, m4, exponents=WOHLER_EXPONENTS, sine_amplitude=0.0, sine_hz=0.0) -> list:
    """DEL (unit of the load) with 1 equivalent cycle per second, (nu_p E[S^m])^(1/m) with
    nu_p = sqrt(m4/m2) peaks per second, for each Wöhler exponent of ``exponents``, of a
    Gaussian load with moments m0..m4 plus a sine of amplitude ``sine_amplitude`` at
    ``sine_hz`` (the rotor unbalance; arrays broadcast).

    With a sine, the smaller of two estimates, each an overestimate where the other holds
    (docs/indices.md): (a) the sine as part of the Gaussian spectrum (variance a^2/2 at its
    frequency in the moments): right for a weak sine, too large by Gamma(1 + m/2)^(1/m) (+27 %
    at m = 5) for a dominant one, whose ranges are 2a, not Rayleigh; (b) the sine riding on the
    noise: its cycles of range 2a at the rate it has beyond the noise's peaks, and every noise
    cycle enlarged by the full 2a, nu_p E[(S + 2a)^m] + (f - nu_p)^+ (2a)^m: exact for a
    dominant sine, an upper bound on the sine's share of the large cycles otherwise."""
    exponents = [_check_m(m) for m in exponents]
    m0, m1, m2, m4 = (np.asarray(v, dtype=float) for v in (m0, m1, m2, m4))
    a = np.abs(np.asarray(sine_amplitude, dtype=float))
    f = np.asarray(sine_hz, dtype=float)

    def peaks(m2, m4):
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(m2 > 0, np.sqrt(m4 / np.where(m2 > 0, m2, 1.0)), 0.0)

    if not np.any(a > 0):
        nu = peaks(m2, m4)
        return [(nu * e) ** (1.0 / m) for m, e in zip(exponents, _range_moments(m0, m1, m2, m4, exponents))]
    var = 0.5 * a ** 2
    g = (m0 + var, m1 + var * f, m2 + var * f ** 2, m4 + var * f ** 4)
    nu_a, nu_b = peaks(g[2], g[3]), peaks(m2, m4)
    e_a = _range_moments(*g, exponents)
    e_b = _range_moments(m0, m1, m2, m4, exponents, np.broadcast_to(2.0 * a, np.shape(m0)))
    out = []
    for m, ea, eb in zip(exponents, e_a, e_b):
        riding = nu_b * eb + np.maximum(f - nu_b, 0.0) * (2.0 * a) ** m
        out.append(np.minimum(nu_a * ea, riding) ** (1.0 / m))
    return out


def dirlik_del_rate(m0, m1, m2, m4, m: float, sine_amplitude=0.0, sine_hz=0.0):
    """dirlik_del_rates for one Wöhler exponent m."""
    return dirlik_del_rates(m0, m1, m2, m4, (m,), sine_amplitude, sine_hz)[0]


def equivalent_sine(lines) -> tuple:
    """(amplitude, f Hz) of one sine standing for harmonic lines ((f Hz, amplitude), ...): the
    same variance, at the variance-weighted RMS frequency (exact for a single line)."""
    amps = [np.abs(np.asarray(a)).astype(float) for _, a in lines]
    if not amps:
        return 0.0, 0.0
    var = sum(x ** 2 for x in amps)
    f2 = sum(x ** 2 * float(fl) ** 2 for (fl, _), x in zip(lines, amps))
    with np.errstate(divide="ignore", invalid="ignore"):
        f_eq = np.where(var > 0, np.sqrt(f2 / np.where(var > 0, var, 1.0)), 0.0)
    return np.sqrt(var), f_eq


def del_spectral(f_hz, psd, m: float = DEFAULT_M, duration: float = 1.0, n_eq: float = 1.0,
                 lines=()) -> float:
    """Expected damage-equivalent load (unit of the load, N for a force) of a stationary
    Gaussian load with one-sided PSD ``psd`` (unit^2/Hz) on ``f_hz`` (Hz) over ``duration`` s,
    n_eq equivalent cycles, by Dirlik's method. ``lines`` ((f Hz, amplitude), ...) are harmonic
    components (the rotor unbalance), taken as one equivalent sine (``equivalent_sine``,
    ``dirlik_del_rate``)."""
    m = _check_m(m)
    duration, n_eq = _check_positive("duration", duration), _check_positive("n_eq", n_eq)
    mom = spectral_moments(f_hz, psd)
    a, f = equivalent_sine(list(lines))
    rate = float(dirlik_del_rate(*mom, m, a, f))
    return rate * (duration / n_eq) ** (1.0 / m)
