"""The modal rail: a simply supported Euler beam of length L in mass-normalised sine modes
Z_k(x) = sqrt(2 / (mr L)) sin(k pi x / L). Its mode shapes, shared by the track window
(``mbs.physics.track``), its block-diagonal basis (``mbs.physics.track_basis``) and the engines."""
from __future__ import annotations

import numba
import numpy as np


@numba.njit(cache=True)
def rail_modes(xi, L, scale, Z, pos):
    """Z[w, pos[k]] = scale sin((k + 1) pi xi[w] / L) for the modes k < len(pos), by the
    Chebyshev recurrence; zero outside [0, L]. ``pos`` places the modes in Z's rows (arange for
    their own order, or a track basis' work layout, whose other entries are left alone).

    Compiled, because both engines evaluate it under every wheel at every step; the wheels'
    recurrences run interleaved (the loop over modes is outermost) so they overlap in the CPU.
    """
    m = xi.shape[0]
    c2 = np.zeros(m)
    s = np.zeros(m)
    s_prev = np.zeros(m)
    for w in range(m):
        if 0.0 <= xi[w] <= L:            # outside the window s = s_prev = 0 keeps the row zero
            th = np.pi * xi[w] / L
            c2[w] = 2.0 * np.cos(th)
            s[w] = np.sin(th)
    for k in range(pos.shape[0]):
        p = pos[k]
        for w in range(m):
            Z[w, p] = scale * s[w]
            s_next = c2[w] * s[w] - s_prev[w]
            s_prev[w] = s[w]
            s[w] = s_next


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

    def rail_deflection(self, q: np.ndarray, x) -> np.ndarray:
        """Rail deflection (m) at window positions x for the window state q (rail modes first)."""
        return self.modes_at(x) @ q[: self.NM]
