"""The modal rail: a simply supported beam of length L in the sine modes
Z_k(x) = sqrt(2 / (mr L)) sin(k pi x / L). Its mode shapes, shared by the track window
(``mbs.physics.track``), its block-diagonal basis (``mbs.physics.track_basis``) and the engines,
and its modal mass, stiffness and damping (``rail_modal``), shared by the ballasted and slab windows.

Two beam theories (``Scenario(rail=...)``, docs/rail.md):

* ``"euler-bernoulli"`` (default): modal mass 1, modal stiffness E Iy / mr a_k^4, a_k = k pi / L.
* ``"timoshenko"``: shear (kappa_r Gr Ar) and rotary inertia (rho Iy = mr Iy / Ar per metre). On
  simple supports w = W sin(a x), psi = Psi cos(a x) is exact, and each wavenumber a has two
  branches, from det(K2 - w^2 M2) = 0 with
  M2 = diag(mr, rho Iy), K2 = [[kGA a^2, -kGA a], [-kGA a, kGA + E Iy a^2]]
  (ODEs of mr w'' .. = kGA (w'' - psi')', rho Iy psi'' .. = E Iy psi'' + kGA (w' - psi)).
  Stated reduction: the model keeps the lower (bending) branch of each sine mode, one coordinate
  per mode as for Euler-Bernoulli, with its exact frequency w_1(a) and its exact modal mass
  m_k = 1 + (rho Iy / mr) r_k^2 (r_k = Psi / W of the branch, the rotation following the
  deflection in that ratio); the upper (thickness-shear) branch, which cuts on at
  sqrt(kGA / rho Iy) / 2 pi = 5.0 kHz for the 60 kg/m rail, is dropped. Below its cut-on the
  dropped branch adds only a quasi-static flexibility (docs/rail.md quantifies it).

Rail damping (both theories): a loss factor eta_r as modal viscous damping c_k = eta_r m_k w_k,
which equals the hysteretic eta_r K_k at the mode's own frequency (eta_r = 0: the undamped rail).
"""
from __future__ import annotations

import numba
import numpy as np

from ..util.checks import choice
from ..util.errors import ParameterError

RAIL_OPTIONS = ("euler-bernoulli", "timoshenko")
DEFAULT_RAIL = "euler-bernoulli"
# The parameters the rail's modes depend on beyond E, Iy, mr (appended to the windows' symbols).
RAIL_SYMBOLS = ("Gr", "kappa_r", "Ar", "eta_r")


# Upper end (Hz) of the Euler-Bernoulli rail's band: above it its point receptance over a support
# or at mid-span differs from the Timoshenko rail's by more than 1 dB on the default ballasted or
# slab track (first at 498 Hz, ballasted, mid-span; measured with ``mbs receptance``, docs/rail.md;
# tests/test_rail.py checks the edge).
EB_RAIL_BAND_HZ = 500.0


def eb_rail_warning(rail: str, f_max: float, what: str) -> list[str]:
    """The warning (a one-line list, or empty) for an Euler-Bernoulli rail used up to f_max (Hz)."""
    if rail != "euler-bernoulli" or f_max <= EB_RAIL_BAND_HZ:
        return []
    reach = "has no upper frequency" if f_max == float("inf") else f"reaches {f_max:.0f} Hz"
    return [f"{what} {reach}, above the Euler-Bernoulli rail's band ({EB_RAIL_BAND_HZ:.0f} Hz: "
            "beyond it shear and rotary inertia change the rail's receptance by more than 1 dB and "
            "lower the pinned-pinned resonance by about 25 %); use rail='timoshenko' "
            "(--rail timoshenko)"]


def timoshenko_branches(p, a) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The simply supported Timoshenko beam's two branches at wavenumbers a (1/m):
    (w_1^2, w_2^2, r_1) with w_1 < w_2 (rad^2/s^2) and r_1 = Psi / W of the lower branch (1/m)."""
    a = np.asarray(a, dtype=float)
    if not p.kappa_r > 0.0:
        raise ParameterError(f"kappa_r (rail shear coefficient) must be > 0 for the Timoshenko "
                             f"rail, got {p.kappa_r}")
    kGA = p.kappa_r * p.Gr * p.Ar
    EI = p.E * p.Iy
    rI = p.mr * p.Iy / p.Ar                     # rotary inertia per metre, rho Iy (kg m)
    # mr rI w^4 - (mr (kGA + EI a^2) + rI kGA a^2) w^2 + kGA EI a^4 = 0
    qa = p.mr * rI
    qb = p.mr * (kGA + EI * a**2) + rI * kGA * a**2
    qc = kGA * EI * a**4
    root = np.sqrt(qb**2 - 4.0 * qa * qc)
    w1 = 2.0 * qc / (qb + root)                 # the small root without cancellation
    w2 = (qb + root) / (2.0 * qa)
    r1 = (kGA * a**2 - p.mr * w1) / (kGA * a)
    return w1, w2, r1


def rail_modal(p, rail: str, NM: int, L: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Modal mass (-), stiffness (1/s^2) and damping (1/s) of the rail's NM sine modes over the
    window L (m), in the coordinates q_k of Z_k = sqrt(2 / (mr L)) sin(k pi x / L) (so that
    Euler-Bernoulli's modal mass is 1); ``p`` the Parameters, ``rail`` one of RAIL_OPTIONS."""
    choice("rail", rail, RAIL_OPTIONS)
    a = np.arange(1, int(NM) + 1) * np.pi / L
    if rail == "euler-bernoulli":
        mass = np.ones(a.size)
        omega2 = p.E * p.Iy / p.mr * a**4
    else:
        omega2, _, r1 = timoshenko_branches(p, a)
        mass = 1.0 + p.Iy / p.Ar * r1**2        # (rho Iy / mr) r^2, rho Iy / mr = Iy / Ar
    stiffness = mass * omega2
    damping = p.eta_r * mass * np.sqrt(omega2)
    return mass, stiffness, damping


@numba.njit(cache=True, inline="always")
def _sine_pair(x, L):
    """(2 cos th, sin th), th = pi x / L, for a position x (m) in [0, L]; (0, 0) outside, which
    keeps that wheel's row of mode shapes zero."""
    if 0.0 <= x <= L:
        th = np.pi * x / L
        return 2.0 * np.cos(th), np.sin(th)
    return 0.0, 0.0


@numba.njit(cache=True)
def rail_modes(xi, L, scale, Z, pos):
    """Z[w, pos[k]] = scale sin((k + 1) pi xi[w] / L) for the modes k < len(pos), by the
    Chebyshev recurrence; zero outside [0, L]. ``pos`` places the modes in Z's rows (arange for
    their own order, or a track basis' work layout, whose other entries are left alone).

    Compiled, because both engines evaluate it under every wheel at every step. The wheels run
    four at a time with their recurrences in registers (s: sin k th, p: sin (k - 1) th), so that
    four independent chains overlap in the CPU; it allocates nothing, so that it can run in a
    kernel without numba's runtime.
    """
    m = xi.shape[0]
    for w0 in range(0, m, 4):
        c0, s0 = _sine_pair(xi[w0], L)
        c1, s1 = _sine_pair(xi[w0 + 1], L) if w0 + 1 < m else (0.0, 0.0)
        c2, s2 = _sine_pair(xi[w0 + 2], L) if w0 + 2 < m else (0.0, 0.0)
        c3, s3 = _sine_pair(xi[w0 + 3], L) if w0 + 3 < m else (0.0, 0.0)
        p0 = p1 = p2 = p3 = 0.0
        n_w = min(4, m - w0)
        for k in range(pos.shape[0]):
            p = pos[k]
            Z[w0, p] = scale * s0
            if n_w > 1:
                Z[w0 + 1, p] = scale * s1
            if n_w > 2:
                Z[w0 + 2, p] = scale * s2
            if n_w > 3:
                Z[w0 + 3, p] = scale * s3
            s0, p0 = c0 * s0 - p0, s0
            s1, p1 = c1 * s1 - p1, s1
            s2, p2 = c2 * s2 - p2, s2
            s3, p3 = c3 * s3 - p3, s3


def rail_modes_at_sleepers(N: int, NM: int, ls: float, mr: float) -> np.ndarray:
    """(N, NM) mass-normalised rail mode shapes at the sleeper positions x_i = (i + 1/2) ls."""
    L = N * ls
    x_sl = (np.arange(N) + 0.5) * ls
    return np.sqrt(2.0 / (mr * L)) * np.sin(np.pi * np.outer(x_sl, np.arange(1, NM + 1)) / L)


class ModalRailWindow:
    """What every track window with the modal rail shares (mixed into ``mbs.physics.track.TrackWindow``
    and ``mbs.physics.slab.SlabWindow``): the window length, the mode amplitude and the rail's deflection.
    Needs the fields N (bays), ls (bay length, m), NM (rail modes) and mr (rail mass, kg/m)."""

    @property
    def L(self) -> float:
        """Window length (m)."""
        return self.N * self.ls

    @property
    def mode_scale(self) -> float:
        """sqrt(2 / (mr L)), the amplitude of the mass-normalised modes."""
        return float(np.sqrt(2.0 / (self.mr * self.L)))

    def modes_at(self, x) -> np.ndarray:
        """Rail mode shapes (len(x), NM) at window positions x (m); zero outside the window."""
        x = np.atleast_1d(np.asarray(x, dtype=float))
        Z = np.empty((x.size, self.NM))
        rail_modes(x, self.L, self.mode_scale, Z, np.arange(self.NM))
        return Z

    def receptance_at_rest(self, x, f) -> np.ndarray:
        """Rail receptance (m/N) of the window standing still, H[k, i, j]: the rail deflection at
        x_i (m) per unit harmonic force at x_j at frequency f_k (Hz)
        (``mbs.physics.track_receptance``)."""
        from .track_receptance import receptance_at_rest
        return receptance_at_rest(self, x, f)

    def rail_deflection(self, q: np.ndarray, x) -> np.ndarray:
        """Rail deflection (m) at window positions x for the window state q (rail modes first)."""
        return self.modes_at(x) @ q[: self.NM]
