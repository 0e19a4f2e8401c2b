"""Ballasted track as a window that travels with the vehicle (modal rail, sleepers, ballast).

The rail is a simply supported Euler beam of length L = N * ls in NM mass-normalised modes
Z_k(x) = sqrt(2 / (mr L)) sin(k pi x / L) (x from the window's rear end), so its modal mass is 1
and its modal stiffness E Iy / mr (k pi / L)^4 (Eq. 19). Sleeper i (half sleeper, mass Ms) sits at
x_i = (i + 1/2) ls under rail pad Kp/Cp; below it ballast block i (Mb) on ballast Kb/Cb, subgrade
Kf/Cf, and shear springs Kw/Cw to the neighbouring blocks (Eqs. 20-21, with the blocks beyond
the window ends taken as fixed, as Eq. 21 reads for i = 1 and i = N).

Coordinates of the window: [q_1..q_NM, zs_1..zs_N, zb_1..zb_N], z positive down, measured from
the unloaded track (the track's own weight is a constant preload that changes no force).

Why a window: a track as long as the run would make the cost per step grow with distance. The
window is translation-invariant, so when the vehicle has advanced one sleeper spacing the window
is moved forward by ls: sleeper and ballast states move one place back (the rearmost bay is
dropped, a bay at rest enters at the front) and the rail's deflection field is projected onto the
modes of the moved window, q' = S q, with S computed exactly below. The matrices never change.
"""
from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np

from .assembly import stamp
from .errors import ParameterError
from .parameters import Parameters

TRACK_OPTIONS = ("ballasted", "rigid")


@dataclass(frozen=True)
class TrackWindow:
    N: int                  # sleepers in the window
    NM: int                 # rail modes
    ls: float               # sleeper spacing (m)
    mr: float               # rail mass per length (kg/m)
    M: np.ndarray           # (n, n) mass matrix
    C: np.ndarray
    K: np.ndarray
    S: np.ndarray           # (NM, NM) rail modal projection for a shift by ls

    @property
    def L(self) -> float:
        return self.N * self.ls

    @property
    def n(self) -> int:
        return self.NM + 2 * self.N

    @property
    def sleepers(self) -> slice:
        return slice(self.NM, self.NM + self.N)

    @property
    def ballast(self) -> slice:
        return slice(self.NM + self.N, self.NM + 2 * self.N)

    @property
    def mode_scale(self) -> float:
        """sqrt(2 / (mr L)), the amplitude of the mass-normalised modes."""
        return float(np.sqrt(2.0 / (self.mr * self.L)))

    def modes_at(self, x) -> np.ndarray:
        """Mode shapes (len(x), NM) at window positions x (m); zero outside the window."""
        x = np.atleast_1d(np.asarray(x, dtype=float))
        Z = np.empty((x.size, self.NM))
        rail_modes(x, self.L, self.mode_scale, Z)
        return Z

    def rail_deflection(self, q: np.ndarray, x) -> np.ndarray:
        """Rail deflection (m) at window positions x for modal coordinates q."""
        return self.modes_at(x) @ q[: self.NM]

    def shift(self, state: np.ndarray) -> np.ndarray:
        """The track state (coordinates, velocities or accelerations) after moving forward by ls."""
        out = np.array(state, dtype=float)
        shift_window(out, self.S, self.NM, self.N)
        return out


@numba.njit(cache=True)
def rail_modes(xi, L, scale, Z):
    """Z[w, k] = scale sin((k + 1) pi xi[w] / L) by the Chebyshev recurrence; zero outside [0, L].

    Compiled, because both engines evaluate it under every wheel at every step.
    """
    for w in range(xi.shape[0]):
        if xi[w] < 0.0 or xi[w] > L:
            Z[w, :] = 0.0
            continue
        th = np.pi * xi[w] / L
        c2 = 2.0 * np.cos(th)
        s_prev, s = 0.0, np.sin(th)
        for k in range(Z.shape[1]):
            Z[w, k] = scale * s
            s, s_prev = c2 * s - s_prev, s


@numba.njit(cache=True)
def shift_window(vec, S, NM, N):
    """Move a track state vector forward by one sleeper spacing, in place.

    Rail modes are projected (q' = S q); sleeper and ballast states move one place back, the bay
    entering at the front is at rest. Compiled so the Newmark kernel can call it too.
    """
    vec[:NM] = S @ vec[:NM]
    for blk in (NM, NM + N):
        for i in range(N - 1):
            vec[blk + i] = vec[blk + i + 1]
        vec[blk + N - 1] = 0.0


def build_track(p: Parameters, n_sleepers: int, n_modes: int) -> TrackWindow:
    N, NM = int(n_sleepers), int(n_modes)
    if N < 2:
        raise ParameterError(f"n_sleepers must be at least 2, got {N}")
    if NM < 1:
        raise ParameterError(f"n_modes must be at least 1, got {NM}")
    L = N * p.ls
    n = NM + 2 * N
    M = np.zeros((n, n))
    K = np.zeros((n, n))
    C = np.zeros((n, n))
    k = np.arange(1, NM + 1)
    M[:NM, :NM] = np.eye(NM)
    K[:NM, :NM] = np.diag(p.E * p.Iy / p.mr * (k * np.pi / L) ** 4)
    s0, b0 = NM, NM + N
    M[range(s0, s0 + N), range(s0, s0 + N)] = p.Ms
    M[range(b0, b0 + N), range(b0, b0 + N)] = p.Mb
    x_sl = (np.arange(N) + 0.5) * p.ls
    phi = np.sqrt(2.0 / (p.mr * L)) * np.sin(np.pi * np.outer(x_sl, k) / L)
    rail = list(range(NM))
    for i in range(N):
        stamp(K, C, rail + [s0 + i], np.append(phi[i], -1.0), p.Kp, p.Cp)   # rail pad
        stamp(K, C, [s0 + i, b0 + i], [1.0, -1.0], p.Kb, p.Cb)             # ballast
        stamp(K, C, [b0 + i], [1.0], p.Kf, p.Cf)                           # subgrade
        if i + 1 < N:
            stamp(K, C, [b0 + i, b0 + i + 1], [1.0, -1.0], p.Kw, p.Cw)     # ballast shear
    # the end blocks' outer neighbours are held fixed (Eq. 21 with z_b0 = z_b(N+1) = 0)
    stamp(K, C, [b0], [1.0], p.Kw, p.Cw)
    stamp(K, C, [b0 + N - 1], [1.0], p.Kw, p.Cw)
    return TrackWindow(N=N, NM=NM, ls=p.ls, mr=p.mr, M=M, C=C, K=K,
                       S=_shift_matrix(NM, L, p.ls))


def _shift_matrix(NM: int, L: float, d: float) -> np.ndarray:
    """S[k, h] = mr * integral_0^{L-d} Z_k(u) Z_h(u + d) du (the mr cancels the normalisation).

    With a = k pi / L, b = h pi / L: (2/L) int sin(a u) sin(b u + b d) du
    = (1/L) int [cos((a-b) u - b d) - cos((a+b) u + b d)] du over [0, U], U = L - d.
    """
    k = np.arange(1, NM + 1)[:, None] * np.pi / L
    h = np.arange(1, NM + 1)[None, :] * np.pi / L
    U = L - d

    def int_cos(c, phase):
        # integral_0^U cos(c u + phase) du, with the c -> 0 limit
        c_safe = np.where(np.abs(c) < 1e-12, 1.0, c)
        general = (np.sin(c_safe * U + phase) - np.sin(phase)) / c_safe
        return np.where(np.abs(c) < 1e-12, U * np.cos(phase), general)

    return (int_cos(k - h, -h * d) - int_cos(k + h, h * d)) / L
