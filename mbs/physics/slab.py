"""Slab track as a window that travels with the vehicle: the modal rail on discrete fasteners on a
continuous slab beam on a CA-mortar layer, on a rigid base or on an elastic base beam on the subgrade.

Per rail (``mbs.physics.parameters``, CRTS II defaults; ``docs/slab.md``):

* rail: the modal rail of ``mbs.physics.rail`` (E Iy, mr), simply supported over the window L = N lfs,
  modes Z_k(x) = sqrt(2 / (mr L)) sin(k pi x / L), k = 1..NM; an Euler beam, or a Timoshenko beam
  (``rail="timoshenko"``), its modal mass, stiffness and damping from ``rail_modal``;
* fastener i at x_i = (i + 1/2) lfs: spring Kfs and damper Cfs between rail and slab;
* slab: an Euler-Bernoulli beam (EIs, ms) over the same window, modes
  Y_p(x) = sqrt(2 / (ms L)) sin(p pi x / L), p = 1..NS;
* CA mortar: a continuous Winkler layer Kca (N/m^2), Cca (N s/m^2) under the slab, on
* the base: rigid (default), or (``base=True``) a base beam (EIb, mb) in NS modes
  B_p = sqrt(2 / (mb L)) sin(p pi x / L) on a continuous subgrade Ksg, Csg.

Coordinates: [q_1..q_NM (rail), s_1..s_NS (slab), (b_1..b_NS (base))], modal, z down, measured
from the unloaded track. Mass matrix identity (every layer mass-normalised), except the
Timoshenko rail's modal masses (``mbs.physics.rail.rail_modal``).

Structure. The continuous layers are diagonal in the sine modes (slab mode p meets base mode p
only). The fasteners are discrete: at the fasteners, rail mode k reads (-1)^m times DST-II column
j(k) (k = 2N m + r, j = r or 2N - r, ``mbs.physics.track_basis.block_of_mode``), and so does slab mode p,
so the fastener sum sum_i Z_k(x_i) Y_p(x_i) vanishes unless j(k) = j(p): rail mode k couples
only to the slab modes of its own aliasing class (and, through the CA, to their base modes). The
window's matrices are therefore already block diagonal in these modal coordinates: block j holds
the rail modes, slab modes and base modes of class j (3 + 2 for NM = 3N, NS = 2N on a rigid base),
modes of class 0 (multiples of 2N, which see no fastener) are blocks of their own. Within a block
the rail modes couple to the rest through the one fastener, the rank-1 form the ballasted basis
has, so the same compiled kernels and inverses (``mbs.physics.track_basis``) integrate it, with no rank-2
term. The window moves by one fastener spacing as the ballasted one moves by a sleeper spacing:
every layer's modal field is projected onto the moved window's modes by the same closed-form S.
"""
from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from ..util.errors import ParameterError
from .parameters import Parameters
from .rail import DEFAULT_RAIL, RAIL_SYMBOLS, ModalRailWindow, rail_modal, rail_modes, rail_modes_at_sleepers
from .track import _shift_matrix
from .track_basis import TrackBasis, block_of_mode, dst2_matrix, shift_structured, shift_work

SLAB_BASES = ("rigid", "elastic")
DEFAULT_SLAB_MODES_PER_BAY = 2     # convergence: docs/slab.md
# fastener bays of the default window: the shortest whose receptance at the wheels is within
# 1 % of a long track's over 0-500 Hz with margin (docs/slab.md, "The window's length"); the
# window's simply supported ends reflect the waves in the rail and, on the elastic base, in the
# base beam on the subgrade, which a short window turns into resonances of its own
DEFAULT_SLAB_BAYS = {"rigid": 120, "elastic": 180}


@dataclass(frozen=True)
class SlabWindow(ModalRailWindow):
    """The slab track window; the same interface as ``mbs.physics.track.TrackWindow``. SI units."""
    N: int                  # fastener bays in the window
    NM: int                 # rail modes
    NS: int                 # slab modes (and base modes with an elastic base)
    ls: float               # fastener spacing lfs (m): the window's shift
    mr: float               # rail mass per length (kg/m)
    base: bool              # elastic base beam on the subgrade (else a rigid base)
    M: np.ndarray           # (n, n)
    C: np.ndarray
    K: np.ndarray
    S: np.ndarray           # (NM, NM) rail modal projection for a shift by lfs
    S_slab: np.ndarray      # (NS, NS) the same for the slab and base modes
    params: Parameters
    rail: str = DEFAULT_RAIL  # beam theory of the rail (mbs.physics.rail.RAIL_OPTIONS)

    @functools.cached_property
    def basis(self) -> "SlabBasis":
        """The window's block-diagonal form (what the engines integrate)."""
        return build_slab_basis(self)

    @property
    def n(self) -> int:
        return self.NM + self.NS * (2 if self.base else 1)

    @property
    def slab(self) -> slice:
        return slice(self.NM, self.NM + self.NS)

    @property
    def base_modes(self) -> slice:
        return slice(self.NM + self.NS, self.n)

    def slab_modes_at(self, x) -> np.ndarray:
        """Slab mode shapes (len(x), NS) at window positions x (m)."""
        x = np.atleast_1d(np.asarray(x, dtype=float))
        Y = np.empty((x.size, self.NS))
        rail_modes(x, self.L, float(np.sqrt(2.0 / (self.params.ms * self.L))), Y,
                   np.arange(self.NS))
        return Y

    def slab_deflection(self, q: np.ndarray, x) -> np.ndarray:
        """Slab deflection (m) at window positions x for the window state q."""
        return self.slab_modes_at(x) @ q[self.slab]

    def receptance_at_rest(self, x, f) -> np.ndarray:
        """Rail receptance (m/N) of the window standing still, H[k, i, j]: the rail deflection at
        x_i (m) per unit harmonic force at x_j at frequency f_k (Hz), by block solves of
        K + i w C - w^2 M (``mbs.physics.track_receptance``; O(N) per frequency)."""
        from .track_receptance import receptance_at_rest
        return receptance_at_rest(self, x, f)

    def shift(self, state: np.ndarray) -> np.ndarray:
        """The window state (coordinates, velocities or accelerations) after moving by lfs."""
        b = self.basis
        u = np.array(state, dtype=float)
        zero = np.zeros_like(u)
        s_pos, b_pos = b.group_positions
        shift_structured(np.arange(self.NM), s_pos, b_pos, b.S_rail, b.S_dst, u, zero,
                         zero.copy(), shift_work(b.S_rail, b.S_dst))
        return u


# The parameters a slab window depends on.
SLAB_SYMBOLS = ("E", "Iy", "mr", "lfs", "Kfs", "Cfs", "EIs", "ms", "Kca", "Cca",
                "EIb", "mb", "Ksg", "Csg") + RAIL_SYMBOLS


def slab_window(p: Parameters, n_bays: int, n_modes: int, n_slab_modes: int,
                base: str = "rigid", rail: str = DEFAULT_RAIL) -> SlabWindow:
    """The window for these slab track parameters, shared between runs (with its basis)."""
    key = tuple(getattr(p, s) for s in SLAB_SYMBOLS)
    return _cached(key, int(n_bays), int(n_modes), int(n_slab_modes), base, rail)


@functools.lru_cache(maxsize=16)
def _cached(key: tuple, N: int, NM: int, NS: int, base: str, rail: str) -> SlabWindow:
    return build_slab(Parameters().replace(**dict(zip(SLAB_SYMBOLS, key))), N, NM, NS, base,
                      rail)


def build_slab(p: Parameters, n_bays: int, n_modes: int, n_slab_modes: int,
               base: str = "rigid", rail: str = DEFAULT_RAIL) -> SlabWindow:
    N, NM, NS = int(n_bays), int(n_modes), int(n_slab_modes)
    if N < 2:
        raise ParameterError(f"n_sleepers (fastener bays of the slab window) must be at least 2, got {N}")
    if NM < 1:
        raise ParameterError(f"n_modes must be at least 1, got {NM}")
    if NS < 1:
        raise ParameterError(f"slab_modes must be at least 1, got {NS}")
    if base not in SLAB_BASES:
        raise ParameterError(f"slab_base must be one of {SLAB_BASES}, got {base!r}")
    elastic = base == "elastic"
    L = N * p.lfs
    phi = rail_modes_at_sleepers(N, NM, p.lfs, p.mr)          # (N, NM) rail at the fasteners
    psi = rail_modes_at_sleepers(N, NS, p.lfs, p.ms)          # (N, NS) slab at the fasteners
    kp = np.arange(1, NS + 1) * np.pi / L
    n = NM + NS * (2 if elastic else 1)
    r, s, b = slice(0, NM), slice(NM, NM + NS), slice(NM + NS, n)

    def assemble(fastener, rail_diag, slab_diag, ca, base_diag):
        A = np.zeros((n, n))
        A[r, r] = np.diag(rail_diag) + fastener * phi.T @ phi
        A[r, s] = -fastener * phi.T @ psi
        A[s, r] = A[r, s].T
        A[s, s] = np.diag(slab_diag) + fastener * psi.T @ psi
        if elastic:
            A[s, b] = A[b, s] = -ca / np.sqrt(p.ms * p.mb) * np.eye(NS)
            A[b, b] = np.diag(base_diag)
        return A

    rail_mass, rail_k, rail_c = rail_modal(p, rail, NM, L)
    K = assemble(p.Kfs, rail_k, p.EIs / p.ms * kp**4 + p.Kca / p.ms, p.Kca,
                 p.EIb / p.mb * kp**4 + (p.Kca + p.Ksg) / p.mb)
    C = assemble(p.Cfs, rail_c, np.full(NS, p.Cca / p.ms), p.Cca,
                 np.full(NS, (p.Cca + p.Csg) / p.mb))
    S = _shift_matrix(max(NM, NS), L, p.lfs)
    M = np.diag(np.concatenate([rail_mass, np.ones(n - NM)]))
    return SlabWindow(N=N, NM=NM, NS=NS, ls=p.lfs, mr=p.mr, base=elastic, M=M, C=C, K=K,
                      S=np.ascontiguousarray(S[:NM, :NM]),
                      S_slab=np.ascontiguousarray(S[:NS, :NS]), params=p, rail=rail)


@dataclass(frozen=True)
class SlabBasis(TrackBasis):
    """The slab window's blocks in the fields of ``TrackBasis``, so the same kernels run it.

    Structured coordinates = the window's own (no change of basis). Groups: rail modes, slab
    modes, base modes (empty on a rigid base); the window shift maps the rail group by S_rail and
    the slab and base groups each by S_slab (``S_dst``). No rank-2 term (kw = cw = 0, U = 0).
    """
    S_slab: np.ndarray = None
    NB: int = 0              # base modes (0: rigid base)

    @property
    def n(self) -> int:
        return self.NM + self.N + self.NB

    GROUP_NAMES = ("rail_modes", "slab_modes", "base_modes")

    @property
    def groups(self) -> tuple:
        return (self.NM, self.N, self.NB)

    @property
    def S_dst(self) -> np.ndarray:
        return self.S_slab

    def to_structured(self, u: np.ndarray) -> np.ndarray:
        return np.array(u, dtype=float)

    def to_physical(self, u_hat: np.ndarray) -> np.ndarray:
        return np.array(u_hat, dtype=float)


def mode_classes(NM: int, NS: int, N: int, base: bool) -> list[list[int]]:
    """Index sets of the window's blocks: per aliasing class j = 1..N the rail, slab (and base)
    modes of class j in that order; every class-0 rail mode alone, every class-0 slab mode with its
    base mode."""
    jr, _ = block_of_mode(np.arange(1, NM + 1), N)
    js, _ = block_of_mode(np.arange(1, NS + 1), N)
    blocks = []
    for j in range(1, N + 1):
        ix = list(np.flatnonzero(jr == j)) + list(NM + np.flatnonzero(js == j))
        if base:
            ix += list(NM + NS + np.flatnonzero(js == j))
        if ix:
            blocks.append(ix)
    blocks += [[kk] for kk in np.flatnonzero(jr == 0)]
    blocks += [[NM + pp] + ([NM + NS + pp] if base else []) for pp in np.flatnonzero(js == 0)]
    return [[int(i) for i in ix] for ix in blocks]


def build_slab_basis(w: SlabWindow) -> SlabBasis:
    """Blocks read off the window's matrices; everything outside them is checked to be zero."""
    N, NM, NS, p = w.N, w.NM, w.NS, w.params
    blocks = mode_classes(NM, NS, N, w.base)
    nb, bmax = len(blocks), max(len(b) for b in blocks)
    idx = np.full((nb, bmax), -1, dtype=np.int64)
    size = np.array([len(b) for b in blocks], dtype=np.int64)
    nrail = np.array([sum(1 for i in b if i < NM) for b in blocks], dtype=np.int64)
    Kb, Cb = np.zeros((nb, bmax, bmax)), np.zeros((nb, bmax, bmax))
    inside = np.zeros((w.n, w.n), dtype=bool)
    for bi, ix in enumerate(blocks):
        idx[bi, :len(ix)] = ix
        Kb[bi, :len(ix), :len(ix)] = w.K[np.ix_(ix, ix)]
        Cb[bi, :len(ix), :len(ix)] = w.C[np.ix_(ix, ix)]
        inside[np.ix_(ix, ix)] = True
    for A in (w.K, w.C):
        if np.abs(A[~inside]).max(initial=0.0) > 1e-9 * np.abs(A).max():
            raise AssertionError("slab window couples modes outside their aliasing class")
    # rail mode k at the fasteners = a_k * (the class's DST-II column): its fastener weight
    Psi = dst2_matrix(N)
    jr, _ = block_of_mode(np.arange(1, NM + 1), N)
    coupling = rail_modes_at_sleepers(N, NM, w.ls, w.mr).T @ Psi
    a = np.where(jr > 0, coupling[np.arange(NM), np.maximum(jr, 1) - 1], 0.0)
    return SlabBasis(N=NS, NM=NM, Psi=np.eye(NS), mass=np.diag(w.M).copy(), idx=idx, size=size,
                     nrail=nrail, pad_weight=a, pad_k=p.Kfs, pad_c=p.Cfs, K_blocks=Kb,
                     C_blocks=Cb, U=np.zeros((w.n, 2)), kw=0.0, cw=0.0, S_rail=w.S,
                     S_slab=w.S_slab, NB=NS if w.base else 0)
