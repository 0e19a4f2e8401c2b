"""Ballasted track as a window that travels with the vehicle (modal rail, sleepers, ballast).

The rail is a simply supported beam of length L = N * ls in NM modes
Z_k(x) = sqrt(2 / (mr L)) sin(k pi x / L) (x from the window's rear end): as an Euler beam its
modal mass is 1 and its modal stiffness E Iy / mr (k pi / L)^4 (Eq. 19); as a Timoshenko beam
(``rail="timoshenko"``) mass, stiffness and the optional rail damping are those of
``mbs.physics.rail.rail_modal``. Sleeper i (half sleeper, mass Ms) sits at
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

The engines integrate the window in an exactly equivalent block-diagonal basis
(``mbs.physics.track_basis``, ``TrackWindow.basis``), where a time step costs O(NM) instead of O(NM^2).
"""
from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from ..util.errors import ParameterError
from .parameters import Parameters
from .rail import (DEFAULT_RAIL, RAIL_SYMBOLS, ModalRailWindow, rail_modal,  # noqa: F401
                   rail_modes, rail_modes_at_sleepers)                      # (re-exported)
from .track_basis import TrackBasis, build_basis, shift_structured, shift_work

TRACK_OPTIONS = ("ballasted", "slab", "rigid")   # slab: mbs.physics.slab


@dataclass(frozen=True)
class TrackWindow(ModalRailWindow):
    N: int                  # sleepers in the window
    NM: int                 # rail modes
    ls: float               # sleeper spacing (m)
    mr: float               # rail mass per length (kg/m)
    M: np.ndarray           # (n, n) mass matrix
    C: np.ndarray
    K: np.ndarray
    S: np.ndarray           # (NM, NM) rail modal projection for a shift by ls
    params: Parameters      # the track's are used (TRACK_SYMBOLS)
    rail: str = DEFAULT_RAIL  # beam theory of the rail (mbs.physics.rail.RAIL_OPTIONS)

    @functools.cached_property
    def basis(self) -> TrackBasis:
        """The same window in its block-diagonal basis (what the engines integrate)."""
        return build_basis(self)

    @property
    def n(self) -> int:
        return self.NM + 2 * self.N

    @property
    def sleepers(self) -> slice:
        return slice(self.NM, self.NM + self.N)

    @property
    def ballast(self) -> slice:
        return slice(self.NM + self.N, self.NM + 2 * self.N)

    def shift(self, state: np.ndarray) -> np.ndarray:
        """The physical track state (coordinates, velocities or accelerations) after moving by ls."""
        b = self.basis
        u = b.to_structured(state)
        zero = np.zeros_like(u)
        NM, N = self.NM, self.N
        pos = np.arange(self.n)
        shift_structured(pos[:NM], pos[NM:NM + N], pos[NM + N:], b.S_rail, b.S_dst,
                         u, zero, zero.copy(), shift_work(b.S_rail, b.S_dst))
        return b.to_physical(u)


# The parameters a track window depends on (the vehicle's play no role).
TRACK_SYMBOLS = ("E", "Iy", "mr", "ls", "Ms", "Mb", "Kp", "Cp", "Kb", "Cb", "Kw", "Cw", "Kf",
                 "Cf") + RAIL_SYMBOLS


def track_window(p: Parameters, n_sleepers: int, n_modes: int,
                 rail: str = DEFAULT_RAIL) -> TrackWindow:
    """The window for these track parameters, shared between runs (with its basis and
    inverses): a design search changes the vehicle, not the track."""
    key = tuple(getattr(p, s) for s in TRACK_SYMBOLS)
    return _cached_window(key, int(n_sleepers), int(n_modes), rail)


@functools.lru_cache(maxsize=16)
def _cached_window(key: tuple, N: int, NM: int, rail: str) -> TrackWindow:
    return build_track(Parameters().replace(**dict(zip(TRACK_SYMBOLS, key))), N, NM, rail)


def build_track(p: Parameters, n_sleepers: int, n_modes: int,
                rail: str = DEFAULT_RAIL) -> TrackWindow:
    N, NM = int(n_sleepers), int(n_modes)
    if N < 2:
        raise ParameterError(f"n_sleepers must be at least 2, got {N}")
    if NM < 1:
        raise ParameterError(f"n_modes must be at least 1, got {NM}")
    L = N * p.ls
    n = NM + 2 * N
    rail_mass, rail_k, rail_c = rail_modal(p, rail, NM, L)
    r, sl, bal = slice(0, NM), slice(NM, NM + N), slice(NM + N, n)
    M = np.diag(np.concatenate([rail_mass, np.full(N, p.Ms), np.full(N, p.Mb)]))
    phi = rail_modes_at_sleepers(N, NM, p.ls, p.mr)
    # The ballast shear chain with the end blocks' outer neighbours held fixed (Eq. 21 with
    # z_b0 = z_b(N+1) = 0): the Dirichlet second-difference matrix.
    chain = 2.0 * np.eye(N) - np.eye(N, k=1) - np.eye(N, k=-1)
    eye = np.eye(N)

    def assemble(pad, ballast, subgrade, shear, rail_diag):
        A = np.zeros((n, n))
        A[r, r] = np.diag(rail_diag) + pad * phi.T @ phi      # rail pads on the modes
        A[r, sl] = -pad * phi.T
        A[sl, r] = -pad * phi
        A[sl, sl] = (pad + ballast) * eye
        A[sl, bal] = A[bal, sl] = -ballast * eye
        A[bal, bal] = (ballast + subgrade) * eye + shear * chain
        return A

    K = assemble(p.Kp, p.Kb, p.Kf, p.Kw, rail_k)
    C = assemble(p.Cp, p.Cb, p.Cf, p.Cw, rail_c)
    return TrackWindow(N=N, NM=NM, ls=p.ls, mr=p.mr, M=M, C=C, K=K,
                       S=_shift_matrix(NM, L, p.ls), params=p, rail=rail)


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
