"""Vertical track irregularity: German and US FRA spectra and random profile samples.

Every spectrum has one form (one-sided, m^2/(rad/m), Omega in rad/m)::

    S_v(Omega) = k A_v Omega_c^2 / ((Omega^2 + Omega_r^2) (Omega^2 + Omega_c^2))

* German low/high interference (Table 2 of the paper): k = 1, A_v in m^2 rad/m,
  Omega_r = 0.0206 rad/m.
* US FRA vertical profile, track classes 1 (worst) to 6 (best): Omega_r = 0, k = 0.25,
  Omega_c = 0.8245 rad/m and A_v = 1.2107, 1.0181, 0.6816, 0.5376, 0.2095, 0.0339 cm^2 rad/m.
  Source: the FRA track geometry study, Hamid, Rasmussen, Baluja & Yang, "Analytical
  descriptions of track geometry variations", DOT/FRA/ORD-83/03.1 (ENSCO, 1983), as tabulated in
  the vehicle-track dynamics literature (e.g. Zhai, "Vehicle-Track Coupled Dynamics", Springer
  2020, Ch. 3; Zhang, Wu & Zhai, J. Sound Vib. 2001). The same class 5 value, written in SI as
  A_v = 2.095e-5 m^2 rad/m with Omega_c = 0.8242 rad/m, is the default of the open-source STEM
  code (Deltares, rail irregularity generator). A_v in cm^2 rad/m is converted with
  1 cm^2 = 1e-4 m^2, so S_v comes out in m^2/(rad/m) like the German spectra. Class 6 is the best
  track (smallest A_v); the FRA form has no low-frequency cut-off (Omega_r = 0), so its variance
  is only finite over a band (the scenario's wavelength band always applies).
* Chinese high-speed ballastless track, vertical profile (``cn-hsr``), TB/T 3352-2014
  ("PSD of ballastless track irregularities of high-speed railway"): a piecewise power law
  S(f) = A_i / f^n_i in mm^2/(1/m), f in 1/m, with breaks at f = 0.0187, 0.0474, 0.1533 1/m,
  A = 1.0544e-5, 3.5588e-3, 1.9784e-2, 3.9488e-4 and n = 3.3891, 1.9271, 1.3643, 3.4516,
  defined for wavelengths 2-200 m (f = 0.005-0.5 1/m). The standard's text was not available;
  the constants are those of three independent public codes that implement it (a MATLAB
  function ``PowerSpectrum_ChineseHighSpeed`` and two Python modules, one of which states the
  0.005-0.5 1/m band), which agree to every digit. As S_v(Omega) (m^2/(rad/m)):
  S_v = 1e-6 S(Omega / 2 pi) / (2 pi). The segments join within 0.4 %; its RMS over 2-200 m is
  1.22 mm. A run's default band is this validity band, and a band outside it is refused.

Samples are made by the spectral representation method (harmonic superposition with random
phases, Shinozuka & Deodatis): z(x) = sum_j a_j cos(Omega_j x + phi_j) with
a_j = sqrt(2 S_v(Omega_j) dOmega) for a one-sided S_v, Omega_j = j dOmega inside the wavelength
band, phi_j uniform on [0, 2 pi) from the seed. The sum is evaluated on a grid by an inverse real
FFT. The grid always starts at x = PROFILE_START and its length is 4096 m times a power of two, so
the realisation for a seed does not depend on the run length (a shorter run sees a prefix of a
longer one's profile). Wheels read the profile by cubic Hermite interpolation between the grid
points with the exact slopes of the harmonic sum (a second inverse FFT, of i Omega_j c_j): its
error is at most that of a cubic spline through the same points (both about 5e-8 of the RMS for
the default 1 m shortest wavelength, 2e-5 at the shortest allowed, 4 DX = 0.1 m), without a
banded solve or scipy's start-up cost. A profile without known slopes (``dz=None``) uses
fourth-order central differences of z.
"""
from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from ..util.errors import ParameterError

@dataclass(frozen=True)
class Spectrum:
    """Parameters of the common spectrum form (module docstring), SI: A_v m^2 rad/m, rad/m."""
    A_v: float
    Omega_c: float
    Omega_r: float = 0.0
    k: float = 1.0
    validity = None          # wavelength band (m) the spectrum is defined for; None: any band

    def psd(self, omega) -> np.ndarray:
        w2 = np.asarray(omega, dtype=float) ** 2
        return self.k * self.A_v * self.Omega_c**2 / ((w2 + self.Omega_r**2) * (w2 + self.Omega_c**2))


@dataclass(frozen=True)
class PowerLawSpectrum:
    """S(f) = A_i / f^n_i on segments split at ``breaks`` (f in 1/m, S in mm^2/(1/m), as the
    Chinese standards write it), defined over the wavelength band ``validity`` (m)."""
    breaks: tuple
    A: tuple
    n: tuple
    validity: tuple

    def psd(self, omega) -> np.ndarray:
        """One-sided S_v (m^2/(rad/m)) at omega (rad/m): S_v(Omega) = 1e-6 S(Omega / 2 pi) / 2 pi."""
        f = np.asarray(omega, dtype=float) / (2 * np.pi)
        seg = np.searchsorted(np.asarray(self.breaks), f, side="right")
        A, n = np.asarray(self.A)[seg], np.asarray(self.n)[seg]
        with np.errstate(divide="ignore"):
            return 1e-6 * A / f**n / (2 * np.pi)


CM2 = 1e-4   # m^2 per cm^2
FRA_A_V = (1.2107, 1.0181, 0.6816, 0.5376, 0.2095, 0.0339)   # cm^2 rad/m, classes 1..6
SPECTRA = {
    "german-low": Spectrum(4.032e-7, 0.8246, 0.0206),
    "german-high": Spectrum(1.080e-6, 0.8246, 0.0206),
    **{f"fra-{c}": Spectrum(a * CM2, 0.8245, 0.0, 0.25) for c, a in enumerate(FRA_A_V, 1)},
    "cn-hsr": PowerLawSpectrum(breaks=(0.0187, 0.0474, 0.1533),
                               A=(1.0544e-5, 3.5588e-3, 1.9784e-2, 3.9488e-4),
                               n=(3.3891, 1.9271, 1.3643, 3.4516), validity=(2.0, 200.0)),
}
DEFAULT_BAND = (1.0, 80.0)     # m, the band of the paper's German spectra
IRREGULARITY_OPTIONS = (*SPECTRA, "none")
PROFILE_START = -50.0   # m; the vehicle's last wheel starts at -2 (Lc + Lt)
BASE_LENGTH = 4096.0    # m
DX = 0.025              # m, grid step of the sampled profile


def default_class(speed_kmh: float) -> str:
    """The paper's choice: low interference at 250 km/h and above, high interference below."""
    return "german-low" if speed_kmh >= 250.0 else "german-high"


def psd(spectrum: str, omega) -> np.ndarray:
    """One-sided PSD S_v (m^2/(rad/m)) at spatial frequencies omega (rad/m)."""
    if spectrum not in SPECTRA:
        raise ParameterError(f"spectrum must be one of {tuple(SPECTRA)}, got {spectrum!r}")
    return SPECTRA[spectrum].psd(omega)


def default_band(spectrum: str) -> tuple:
    """The wavelength band (m) a run uses unless told: the spectrum's validity band if it has
    one (cn-hsr: 2-200 m), else 1-80 m."""
    sp = SPECTRA.get(spectrum)
    return tuple(sp.validity) if sp is not None and sp.validity is not None else DEFAULT_BAND


def check_spectrum_band(spectrum: str, wavelengths) -> None:
    """Refuse a band outside the spectrum's validity band (the spectrum is not defined there)."""
    sp = SPECTRA.get(spectrum)
    if sp is None or sp.validity is None:
        return
    lo, hi = wavelengths
    vlo, vhi = sp.validity
    if lo < vlo * (1 - 1e-9) or hi > vhi * (1 + 1e-9):
        raise ParameterError(
            f"wavelengths ({lo:g}, {hi:g}) m: the {spectrum} spectrum is defined for wavelengths "
            f"{vlo:g}-{vhi:g} m only; give a band inside it (default: all of it)")


def band_rms(spectrum: str, wavelengths=(1.0, 80.0)) -> float:
    """RMS (m) of the profile over a wavelength band (m), by quadrature of the PSD."""
    from scipy.integrate import quad
    lo, hi = 2 * np.pi / wavelengths[1], 2 * np.pi / wavelengths[0]
    breaks = [2 * np.pi * f for f in getattr(SPECTRA.get(spectrum), "breaks", ()) if lo < 2 * np.pi * f < hi]
    return float(np.sqrt(quad(lambda w: psd(spectrum, w), lo, hi, limit=200, points=breaks or None)[0]))


def central_slopes(z: np.ndarray, dx: float) -> np.ndarray:
    """dz/dx on a regular grid: fourth-order central differences, second order at the ends."""
    d = np.gradient(z, dx, edge_order=2)
    d[2:-2] = (z[:-4] - 8.0 * z[1:-3] + 8.0 * z[3:-1] - z[4:]) / (12.0 * dx)
    return d


@dataclass(frozen=True)
class Profile:
    """A sampled profile z(x) (m, positive down = rail lower) on a regular grid, with its slopes
    dz/dx at the grid points (``None``: estimated by ``central_slopes``)."""
    spectrum: str
    seed: int
    wavelengths: tuple
    x: np.ndarray
    z: np.ndarray
    dz: np.ndarray | None = None

    def __call__(self, s) -> np.ndarray:
        """Irregularity (m) at global track positions s (m): cubic Hermite interpolation
        (module docstring)."""
        s = np.asarray(s, dtype=float)
        if s.size and (s.min() < self.x[0] or s.max() > self.x[-1]):
            raise ParameterError(
                f"track position outside the sampled profile [{self.x[0]:.1f}, {self.x[-1]:.1f}] m")
        if not s.size:
            return np.zeros_like(s)
        dx = self.x[1] - self.x[0]
        dz = self.dz if self.dz is not None else central_slopes(self.z, dx)
        u = (s - self.x[0]) / dx
        i = np.minimum(u.astype(np.intp), self.x.size - 2)
        t = u - i
        t2 = t * t
        t3 = t2 * t
        return ((2 * t3 - 3 * t2 + 1) * self.z[i] + (t3 - 2 * t2 + t) * dx * dz[i]
                + (3 * t2 - 2 * t3) * self.z[i + 1] + (t3 - t2) * dx * dz[i + 1])


def check_band(wavelengths) -> tuple[float, float]:
    try:
        lo, hi = (float(w) for w in wavelengths)
    except (TypeError, ValueError):
        raise ParameterError(f"wavelengths must be two numbers (min, max) in m, got {wavelengths!r}")
    if not (np.isfinite(lo) and np.isfinite(hi)) or not (4 * DX <= lo < hi <= BASE_LENGTH / 4):
        raise ParameterError(
            f"wavelength band must satisfy {4 * DX} <= min < max <= {BASE_LENGTH / 4} m, got ({lo}, {hi})")
    return lo, hi


def sample(spectrum: str, length: float, seed: int = 0, wavelengths=(1.0, 80.0)) -> Profile:
    """A random profile covering [PROFILE_START, PROFILE_START + length'] with length' >= length.

    The profile depends on the length only through the grid length (4096 m times a power of
    two), so runs of different durations share it; the last few profiles are kept (design
    searches evaluate many designs on one realisation).
    """
    lo, hi = check_band(wavelengths)
    if spectrum not in SPECTRA:
        raise ParameterError(f"spectrum must be one of {tuple(SPECTRA)}, got {spectrum!r}")
    check_spectrum_band(spectrum, (lo, hi))
    if not np.isfinite(length) or length <= 0:
        raise ParameterError(f"profile length must be positive and finite, got {length}")
    total = BASE_LENGTH
    while total < length:
        total *= 2
    return _sample(spectrum, total, int(seed), lo, hi)


def lines(spectrum: str, length: float, seed: int = 0, wavelengths=(1.0, 80.0)):
    """The spectral lines of the profile ``sample`` gives: (Omega_j rad/m, c_j complex m) with
    z(x) = sum_j Re(c_j exp(i Omega_j (x - PROFILE_START))); c_j = 0 outside the band."""
    lo, hi = check_band(wavelengths)
    total = BASE_LENGTH
    while total < length:
        total *= 2
    return _lines(spectrum, total, int(seed), lo, hi)


def _lines(spectrum: str, total: float, seed: int, lo: float, hi: float):
    n = int(round(total / DX))
    d_omega = 2 * np.pi / total
    j = np.arange(n // 2 + 1)
    omega = j * d_omega
    band = (omega >= 2 * np.pi / hi) & (omega <= 2 * np.pi / lo)
    amp = np.zeros(j.size)
    amp[band] = np.sqrt(2.0 * psd(spectrum, omega[band]) * d_omega)   # FRA: S(0) is infinite
    phases = np.random.default_rng(seed).uniform(0.0, 2 * np.pi, size=j.size)
    return omega, amp * np.exp(1j * phases)


@functools.lru_cache(maxsize=8)
def _sample(spectrum: str, total: float, seed: int, lo: float, hi: float) -> Profile:
    n = int(round(total / DX))
    omega, c = _lines(spectrum, total, seed, lo, hi)
    z = np.fft.irfft(0.5 * n * c, n)
    dz = np.fft.irfft(0.5 * n * 1j * omega * c, n)     # the exact slopes of the same sum
    x = PROFILE_START + np.arange(n) * DX
    for a in (x, z, dz):
        a.flags.writeable = False     # shared through the cache
    return Profile(spectrum, seed, (lo, hi), x, z, dz)
