"""The track window in its block-diagonal basis (part of the model, shared by every engine).

The physical window (``mbs.physics.track``) couples all NM rail modes with all N sleepers through the
rail pads, a dense (NM + N)^2 block. Two exact changes of basis take it apart:

* Sleepers and ballast blocks in the orthonormal discrete sine basis (DST-II),
  zs = Psi s_hat, zb = Psi b_hat with Psi[i, j-1] = sin(pi j (2i + 1) / (2N)) / n_j
  (n_j = sqrt(N / 2), and sqrt(N) for j = N). The sleepers sit at x_i = (i + 1/2) ls of a window
  of length L = N ls, so rail mode k samples sin(pi k (2i + 1) / (2N)) there: with k = 2N m + r it
  is (-1)^m times DST column j = r (r <= N) or j = 2N - r (r > N), and nothing for r = 0
  (aliasing). Rail mode k therefore couples to sleeper state j(k) only.
* The ballast shear chain with fixed outer neighbours is the Dirichlet second difference; the
  DST-II vectors diagonalise the second difference whose end blocks see their mirror images,
  eigenvalues 4 sin^2(pi j / (2N)). The two differ by e_0 e_0^T + e_{N-1} e_{N-1}^T, so in the
  new basis the shear chain is diagonal minus a rank-2 term U U^T (U = Psi's first and last rows
  placed on the ballast coordinates).

The structured coordinates are u_hat = [q (rail modes, unchanged), s_hat, b_hat], u = T u_hat
with T = diag(I, Psi, Psi) orthogonal. There K, C = (block diagonal) - (Kw, Cw) U U^T and M stays
diagonal. Block j in 1..N holds the rail modes with j(k) = j, s_hat_j and b_hat_j (5 unknowns for
NM = 3N); each rail mode with r = 0 is a block of its own. Any Newmark iteration matrix
K + a0 M + a1 C is then block diagonal minus g U U^T, inverted exactly by the Woodbury identity.
The window shift is a fixed linear map in either basis (``shift_structured``).
"""
from __future__ import annotations

import collections
import functools
from dataclasses import dataclass

import numba
import numpy as np

from .rail import rail_modal, rail_modes_at_sleepers

# The inverse of one iteration matrix A = K + a0 M + a1 C = B - g U U^T (B block diagonal), in the
# work layout of the compiled kernels (see TrackBasis.inverse for each field).
TrackInverse = collections.namedtuple(
    "TrackInverse", "slot rail_pos s_pos b_pos Binv BinvM BinvC Ut Yt Wm UY cw "
                    "d_inv pad_c tau")


def block_of_mode(k: np.ndarray, N: int) -> tuple[np.ndarray, np.ndarray]:
    """DST index j(k) in 0..N (0: no sleeper coupling) and sign (-1)^m for rail modes k >= 1."""
    k = np.asarray(k)
    m, r = np.divmod(k, 2 * N)
    j = np.where(r <= N, r, 2 * N - r)
    return j, np.where(m % 2 == 0, 1.0, -1.0)


def dst2_matrix(N: int) -> np.ndarray:
    """Orthonormal DST-II basis, Psi[i, j - 1] = sin(pi j (2i + 1) / (2N)) / n_j."""
    j = np.arange(1, N + 1)
    Psi = np.sin(np.pi * np.outer(2 * np.arange(N) + 1, j) / (2 * N))
    norm = np.full(N, np.sqrt(N / 2.0))
    norm[-1] = np.sqrt(N)
    return Psi / norm


@dataclass(frozen=True)
class TrackBasis:
    """Block-diagonal form of one track window; see the module docstring. SI units."""
    N: int
    NM: int
    Psi: np.ndarray          # (N, N) DST-II basis of sleeper and ballast states
    mass: np.ndarray         # (n,) diagonal mass matrix in structured coordinates (kg; modal
                             # masses for the modes: 1 for the Euler rail, mbs.physics.rail.rail_modal)
    idx: np.ndarray          # (nb, bmax) structured coordinates of each block, -1 padded
    size: np.ndarray         # (nb,) block sizes
    nrail: np.ndarray        # (nb,) rail modes in each block (they come first in idx)
    pad_weight: np.ndarray   # (NM,) a_k: rail mode k's shape at the sleepers = a_k Psi[:, j(k)]
    pad_k: float             # rail pad stiffness Kp (N/m) and damping Cp (N s/m)
    pad_c: float
    K_blocks: np.ndarray     # (nb, bmax, bmax) N/m
    C_blocks: np.ndarray     # (nb, bmax, bmax) N s/m
    U: np.ndarray            # (n, 2) rank-2 directions (on b_hat)
    kw: float                # K = K_blocks - kw U U^T
    cw: float                # C = C_blocks - cw U U^T
    S_rail: np.ndarray       # (NM, NM) rail modal projection for a shift by ls

    @property
    def n(self) -> int:
        return self.NM + 2 * self.N

    @property
    def groups(self) -> tuple:
        """Sizes of the structured coordinates' three groups, in order: rail modes, then the two
        groups the window shift maps by S_dst each (here s_hat and b_hat). Engines that hold the
        groups as separate nodes use these sizes (a group may be empty in other windows)."""
        return (self.NM, self.N, self.N)

    GROUP_NAMES = ("rail_modes", "sleepers_dst", "ballast_dst")   # names of the three groups

    @property
    def group_positions(self) -> tuple:
        """Positions of the second and third group in the structured vector."""
        NM, g1, g2 = self.groups
        return np.arange(NM, NM + g1), np.arange(NM + g1, NM + g1 + g2)

    @functools.cached_property
    def slot(self) -> np.ndarray:
        """(n,) position of each structured coordinate in the kernels' work layout.

        The compiled kernels keep track vectors slot-major, as (bmax, nb) arrays flattened:
        entry i of block b at i * nb + b, zero in the padding. Every block operation is then a
        loop over the blocks innermost, contiguous in memory, which the compiler vectorises.
        """
        nb, bmax = self.idx.shape
        out = np.empty(self.n, dtype=np.int64)
        for b in range(nb):
            out[self.idx[b, :self.size[b]]] = np.arange(self.size[b]) * nb + b
        return out

    @property
    def n_work(self) -> int:
        """Length of a track vector in the work layout (bmax * nb)."""
        return self.idx.size

    def pack(self, u_hat: np.ndarray) -> np.ndarray:
        """Structured vector(s) (..., n) -> work layout (..., bmax * nb)."""
        u_hat = np.asarray(u_hat, dtype=float)
        out = np.zeros(u_hat.shape[:-1] + (self.n_work,))
        out[..., self.slot] = u_hat
        return out

    def unpack(self, w: np.ndarray) -> np.ndarray:
        """Work layout (..., bmax * nb) -> structured vector(s) (..., n)."""
        return np.asarray(w)[..., self.slot]

    def soa(self, blocks: np.ndarray) -> np.ndarray:
        """Padded blocks (nb, bmax, bmax) -> work layout (bmax, bmax, nb)."""
        return np.ascontiguousarray(np.transpose(blocks, (1, 2, 0)))

    @functools.cached_property
    def S_dst(self) -> np.ndarray:
        """(N, N) shift of sleeper / ballast states by one place in the DST basis, Psi^T Sh Psi."""
        return np.ascontiguousarray(self.Psi[:-1].T @ self.Psi[1:])

    # --- changes of basis ---------------------------------------------------------------
    def to_structured(self, u: np.ndarray) -> np.ndarray:
        """u_hat = T^T u for physical track vectors u (..., n)."""
        u = np.asarray(u, dtype=float)
        NM, N = self.NM, self.N
        return np.concatenate([u[..., :NM], u[..., NM:NM + N] @ self.Psi,
                               u[..., NM + N:] @ self.Psi], axis=-1)

    def to_physical(self, u_hat: np.ndarray) -> np.ndarray:
        """u = T u_hat."""
        u_hat = np.asarray(u_hat, dtype=float)
        NM, N = self.NM, self.N
        return np.concatenate([u_hat[..., :NM], u_hat[..., NM:NM + N] @ self.Psi.T,
                               u_hat[..., NM + N:] @ self.Psi.T], axis=-1)

    # --- matrices -------------------------------------------------------------------------
    def dense(self, blocks: np.ndarray) -> np.ndarray:
        """The (n, n) block-diagonal matrix of padded ``blocks`` (for checks and set-up)."""
        A = np.zeros((self.n, self.n))
        for b in range(self.idx.shape[0]):
            ix = self.idx[b, :self.size[b]]
            A[np.ix_(ix, ix)] = blocks[b, :self.size[b], :self.size[b]]
        return A

    def block_entries(self, blocks: np.ndarray):
        """(rows, cols, values) of the non-zero entries of a padded block matrix."""
        nb, bmax = self.idx.shape
        r = np.repeat(self.idx, bmax, axis=1).reshape(nb, bmax, bmax)
        c = np.tile(self.idx, (1, bmax)).reshape(nb, bmax, bmax)
        keep = (r >= 0) & (c >= 0) & (blocks != 0.0)
        return r[keep], c[keep], blocks[keep]

    def rank2(self) -> np.ndarray:
        """U U^T on the third group (b_hat), the only coordinates U touches."""
        Ub = self.U[self.NM + self.groups[1]:]
        return Ub @ Ub.T

    def K(self) -> np.ndarray:
        return self.dense(self.K_blocks) - self.kw * self.U @ self.U.T

    def C(self) -> np.ndarray:
        return self.dense(self.C_blocks) - self.cw * self.U @ self.U.T

    @functools.cached_property
    def _inverses(self) -> dict:
        return {}

    def inverse(self, a0: float, a1: float) -> TrackInverse:
        """The TrackInverse of K + a0 M + a1 C (built once per (a0, a1); see _inverse)."""
        key = (float(a0), float(a1))
        if key not in self._inverses:
            self._inverses[key] = self._inverse(*key)
        return self._inverses[key]

    def _inverse(self, a0: float, a1: float) -> TrackInverse:
        """Exact inverse of A = K + a0 M + a1 C = B - g U U^T, g = kw + a1 cw, in the form the
        kernels use:

        * Binv (padded blocks) = B^-1; BinvM = B^-1 M and BinvC = B^-1 C_blocks per block;
        * Woodbury: A^-1 r = B^-1 r + Y Wm U^T B^-1 r with Y = B^-1 U and Wm = g (I - g U^T Y)^-1
          (U^T B^-1 = Y^T, B being symmetric); UY = U^T Y; cw for the damping's rank-2 part;
          Ut, Yt (2, n_work) are U^T and Y^T in the work layout (see ``slot``);
        * the blocks in the work layout (bmax, bmax, nb); slot, rail_pos, s_pos, b_pos the work
          positions of all coordinates, of the rail modes, of s_hat and of b_hat;
        * within a block the rail modes couple only through its one rail pad, so the rail-rail
          part of Binv is diag(d_inv) - tau c c^T with c = d_inv a (Sherman-Morrison; d_inv the
          inverse of the modes' own diagonal terms, a the pad weights; d_inv and pad_c = c in the
          work layout, zero off the rail modes; tau (nb,)); tau is read off the block inverse
          itself and the form checked.
        """
        bmax = self.idx.shape[1]
        diag = (slice(None), range(bmax), range(bmax))
        mass = np.where(self.idx >= 0, self.mass[np.maximum(self.idx, 0)], 0.0)
        B = self.K_blocks + a1 * self.C_blocks
        B[diag] += a0 * mass
        pad = self.idx < 0
        B[diag] += pad                        # identity on the padding keeps B invertible
        Binv = np.linalg.inv(B)
        Binv[diag] -= pad
        BinvM = Binv * mass[:, None, :]
        BinvC = Binv @ self.C_blocks
        Y = np.zeros_like(self.U)
        for col in range(2):
            block_apply(self.idx, self.size, Binv, self.U[:, col], Y[:, col])
        g = self.kw + a1 * self.cw
        UY = self.U.T @ Y
        Wm = g * np.linalg.inv(np.eye(2) - g * UY)

        NM = self.NM
        d_inv = np.zeros(NM)
        pad_c = np.zeros(NM)
        tau = np.zeros(self.idx.shape[0])
        for b in range(self.idx.shape[0]):
            nr = self.nrail[b]
            if nr == 0:
                continue
            r = self.idx[b, :nr]
            own = (self.K_blocks[b, range(nr), range(nr)] - self.pad_k * self.pad_weight[r] ** 2
                   + a1 * (self.C_blocks[b, range(nr), range(nr)]
                           - self.pad_c * self.pad_weight[r] ** 2) + a0 * self.mass[r])
            d = 1.0 / own
            c = d * self.pad_weight[r]
            d_inv[r], pad_c[r] = d, c
            R1 = np.diag(d) - Binv[b, :nr, :nr]
            cc = c @ c
            tau[b] = c @ R1 @ c / cc**2 if cc > 0 else 0.0
            if np.abs(R1 - tau[b] * np.outer(c, c)).max() > 1e-9 * np.abs(Binv[b, :nr, :nr]).max():
                raise AssertionError(f"block {b}: rail modes couple other than through one pad")
        slot = self.slot
        g1 = self.groups[1]
        return TrackInverse(slot, slot[:NM], slot[NM:NM + g1], slot[NM + g1:],
                            self.soa(Binv), self.soa(BinvM), self.soa(BinvC),
                            self.pack(self.U.T), self.pack(Y.T), Wm, UY, self.cw,
                            self.pack(np.concatenate([d_inv, np.zeros(self.n - NM)])),
                            self.pack(np.concatenate([pad_c, np.zeros(self.n - NM)])), tau)


def build_basis(track) -> TrackBasis:
    """The block-diagonal basis of a ``mbs.physics.track.TrackWindow`` (exact; checked as it is built)."""
    N, NM, p = track.N, track.NM, track.params
    Psi = dst2_matrix(N)
    k = np.arange(1, NM + 1)
    j_of, _ = block_of_mode(k, N)
    # coupling of rail mode k to DST state j(k): phi[:, k] = a_k Psi[:, j(k)]
    coupling = rail_modes_at_sleepers(N, NM, track.ls, track.mr).T @ Psi       # (NM, N)
    a = np.where(j_of > 0, coupling[np.arange(NM), np.maximum(j_of, 1) - 1], 0.0)
    leak = coupling.copy()
    leak[j_of > 0, j_of[j_of > 0] - 1] = 0.0
    if np.abs(leak).max(initial=0.0) > 1e-9 * np.abs(coupling).max():
        raise AssertionError("rail modes couple to more than one DST sleeper state")

    members = [[] for _ in range(N + 1)]
    for kk, j in zip(range(NM), j_of):
        members[j].append(kk)
    blocks = [m + [NM + j - 1, NM + N + j - 1] for j, m in enumerate(members) if j > 0]
    blocks += [[kk] for kk in members[0]]
    bmax = max(len(b) for b in blocks)
    nb = len(blocks)
    idx = np.full((nb, bmax), -1, dtype=np.int64)
    size = np.array([len(b) for b in blocks], dtype=np.int64)
    nrail = np.array([sum(1 for i in b if i < NM) for b in blocks], dtype=np.int64)
    for b, ix in enumerate(blocks):
        idx[b, :len(ix)] = ix

    L = N * track.ls
    rail_mass, rail_k, rail_c = rail_modal(p, track.rail, NM, L)
    lam = 4.0 * np.sin(np.pi * np.arange(1, N + 1) / (2 * N)) ** 2

    def blocks_of(pad, ballast, subgrade, shear, rail_diag):
        A = np.zeros((nb, bmax, bmax))
        for b, ix in enumerate(blocks):
            if ix[-1] < NM:                              # a mode without sleeper coupling
                A[b, 0, 0] = rail_diag[ix[0]]
                continue
            r = ix[:-2]
            j = ix[-2] - NM
            nr = len(r)
            ar = a[r]
            A[b, :nr, :nr] = np.diag(rail_diag[r]) + pad * np.outer(ar, ar)
            A[b, :nr, nr] = A[b, nr, :nr] = -pad * ar
            A[b, nr, nr] = pad + ballast
            A[b, nr, nr + 1] = A[b, nr + 1, nr] = -ballast
            A[b, nr + 1, nr + 1] = ballast + subgrade + shear * lam[j]
        return A

    U = np.zeros((NM + 2 * N, 2))
    U[NM + N:, 0] = Psi[0]
    U[NM + N:, 1] = Psi[-1]
    mass = np.concatenate([rail_mass, np.full(N, p.Ms), np.full(N, p.Mb)])
    return TrackBasis(N=N, NM=NM, Psi=Psi, mass=mass, idx=idx, size=size, nrail=nrail,
                      pad_weight=a, pad_k=p.Kp, pad_c=p.Cp,
                      K_blocks=blocks_of(p.Kp, p.Kb, p.Kf, p.Kw, rail_k),
                      C_blocks=blocks_of(p.Cp, p.Cb, p.Cf, p.Cw, rail_c),
                      U=U, kw=p.Kw, cw=p.Cw, S_rail=track.S)


# --- compiled kernels (both engines call them inside their time loops) ------------------------
# Reassociation lets LLVM vectorise the sums; no flag that assumes finite values (the engines
# test their states for NaN and inf).
FAST = {"reassoc", "contract"}
# The time-stepping kernels (newmark._march, the stepper's _advance, the batch's loops) run
# without numba's runtime: they allocate nothing (their callers pass every scratch array, as
# the kernels below take theirs), and numba then emits none of the atomic reference counting
# it wraps around each array argument, view and call otherwise, 13 % of a Newmark step and
# most of the fixed cost of a short chunk (docs/control.md, "Speed"). numba's `_nrt` option:
# an allocation in a kernel, or in a function first compiled from it, does not compile; a
# function already compiled for another caller is linked as it is, which only the allocation
# count of tests/test_control_env.py sees.
STEP_KERNEL = dict(cache=True, fastmath=FAST, _nrt=False)

@numba.njit(cache=True, fastmath=FAST)
def block_apply(idx, size, A, x, out):
    """out = A x for a block-diagonal A in padded blocks (nb, bmax, bmax), compact coordinates
    (set-up and checks; the time loops use the work layout)."""
    for b in range(idx.shape[0]):
        m = size[b]
        for i in range(m):
            acc = 0.0
            for j in range(m):
                acc += A[b, i, j] * x[idx[b, j]]
            out[idx[b, i]] = acc


@numba.njit(cache=True, fastmath=FAST)
def _blocks_times(A, x, out, accumulate):
    """out (+)= A x in the work layout: A (bmax, bmax, nb), x and out flat (bmax * nb)."""
    bmax, nb = A.shape[1], A.shape[2]
    if not accumulate:
        out[:] = 0.0
    for i in range(bmax):
        for j in range(bmax):
            for b in range(nb):
                out[i * nb + b] += A[i, j, b] * x[j * nb + b]


@numba.njit(cache=True, fastmath=FAST)
def _woodbury(inv, out):
    """out (= B^-1 r on entry) += Y Wm U^T out: then out = A^-1 r."""
    U, Y, Wm = inv.Ut, inv.Yt, inv.Wm
    s0 = 0.0
    s1 = 0.0
    for i in range(out.shape[0]):
        s0 += U[0, i] * out[i]
        s1 += U[1, i] * out[i]
    c0 = Wm[0, 0] * s0 + Wm[0, 1] * s1
    c1 = Wm[1, 0] * s0 + Wm[1, 1] * s1
    for i in range(out.shape[0]):
        out[i] += Y[0, i] * c0 + Y[1, i] * c1


@numba.njit(cache=True, fastmath=FAST)
def apply_inverse(inv, r, out):
    """out = A^-1 r in the work layout (block solve, then the rank-2 Woodbury term)."""
    _blocks_times(inv.Binv, r, out, False)
    _woodbury(inv, out)


@numba.njit(cache=True, fastmath=FAST)
def solve_rail_load(inv, f, r, out):
    """out = A^-1 r (work layout) for a load f (NM,) on the rail modes, in their own order;
    r is a work array of the work layout's length."""
    r[:] = 0.0
    for k in range(f.shape[0]):
        r[inv.rail_pos[k]] = f[k]
    apply_inverse(inv, r, out)


@numba.njit(cache=True)
def apply_inverse_rail(inv, loads, out):
    """out[:, w] = A^-1 (loads[w] on the rail modes), structured coordinates, for (m, NM) loads:
    the track's response to unit wheel loads when loads[w] are the mode shapes under wheel w."""
    n_work = inv.Ut.shape[1]
    r = np.empty(n_work)
    col = np.empty(n_work)
    for w in range(loads.shape[0]):
        solve_rail_load(inv, loads[w], r, col)
        for i in range(out.shape[0]):
            out[i, w] = col[inv.slot[i]]


@numba.njit(cache=True, fastmath=FAST)
def newmark_predict(inv, p0c, p1c, qt, vt, at, work, out):
    """out = A^-1 (M p0 + C p1), p0 = p0c . (q, v, a), p1 = p1c . (q, v, a), in the work layout:
    the track's Newmark predictor. work: (2, n_work).

    With C = C_blocks - cw U U^T, s = U^T p1 and x = BinvM p0 + BinvC p1 (per block):
    A^-1 (M p0 + C p1) = x + Y [Wm (U^T x - cw UY s) - cw s].
    """
    U, Y, Wm, UY, cw = inv.Ut, inv.Yt, inv.Wm, inv.UY, inv.cw
    p0 = work[0]
    p1 = work[1]
    s0 = 0.0
    s1 = 0.0
    for i in range(qt.shape[0]):
        p0[i] = p0c[0] * qt[i] + p0c[1] * vt[i] + p0c[2] * at[i]
        p1[i] = p1c[0] * qt[i] + p1c[1] * vt[i] + p1c[2] * at[i]
        s0 += U[0, i] * p1[i]
        s1 += U[1, i] * p1[i]
    _blocks_times(inv.BinvM, p0, out, False)
    _blocks_times(inv.BinvC, p1, out, True)
    x0 = 0.0
    x1 = 0.0
    for i in range(out.shape[0]):
        x0 += U[0, i] * out[i]
        x1 += U[1, i] * out[i]
    x0 -= cw * (UY[0, 0] * s0 + UY[0, 1] * s1)
    x1 -= cw * (UY[1, 0] * s0 + UY[1, 1] * s1)
    c0 = Wm[0, 0] * x0 + Wm[0, 1] * x1 - cw * s0
    c1 = Wm[1, 0] * x0 + Wm[1, 1] * x1 - cw * s1
    for i in range(out.shape[0]):
        out[i] += Y[0, i] * c0 + Y[1, i] * c1


@numba.njit(cache=True, fastmath=FAST)
def rail_flexibility(inv, Z, E, Hr, zy):
    """Hr = Z A^-1 Z^T: the track's (4, 4) flexibility at the four wheels, Z (4, n_work) the
    rail mode shapes under them in the work layout (zero off the rail modes); E (4, nb) and zy
    (4, 2) work.

    With the blocks' rail-rail inverses diag(d_inv) - tau c c^T and the Woodbury term:
    Hr = Z diag(d_inv) Z^T - sum_b tau_b e_b e_b^T + (Z Y) Wm (Z Y)^T, e_b = sum_{k in b} c_k Z[:, k].
    """
    nb = inv.tau.shape[0]
    n = Z.shape[1]
    Y, Wm, d_inv, c, tau = inv.Yt, inv.Wm, inv.d_inv, inv.pad_c, inv.tau
    for w in range(4):
        for v in range(w, 4):
            acc = 0.0
            for i in range(n):
                acc += Z[w, i] * d_inv[i] * Z[v, i]
            Hr[w, v] = acc
        y0 = 0.0
        y1 = 0.0
        for i in range(n):
            y0 += Z[w, i] * Y[0, i]
            y1 += Z[w, i] * Y[1, i]
        zy[w, 0] = y0
        zy[w, 1] = y1
        E[w, :] = 0.0
        for s in range(n // nb):               # rail modes sit in the first slots of a block
            for b in range(nb):
                E[w, b] += c[s * nb + b] * Z[w, s * nb + b]
    for w in range(4):
        for v in range(w, 4):
            acc = 0.0
            for b in range(nb):
                acc += tau[b] * E[w, b] * E[v, b]
            Hr[w, v] += (zy[w, 0] * (Wm[0, 0] * zy[v, 0] + Wm[0, 1] * zy[v, 1])
                         + zy[w, 1] * (Wm[1, 0] * zy[v, 0] + Wm[1, 1] * zy[v, 1])) - acc
            Hr[v, w] = Hr[w, v]


@numba.njit(cache=True, fastmath=FAST)
def _project3(A, pos, q, v, a, tmp):
    """x[pos] = A @ x[pos] for x = q, v, a in one pass over A (A at least len(pos) square; an
    empty pos is a group that does not exist in this window)."""
    m = pos.shape[0]
    for i in range(m):
        tmp[0, i] = q[pos[i]]
        tmp[1, i] = v[pos[i]]
        tmp[2, i] = a[pos[i]]
    for i in range(m):
        aq = 0.0
        av = 0.0
        aa = 0.0
        for j in range(m):
            aq += A[i, j] * tmp[0, j]
            av += A[i, j] * tmp[1, j]
            aa += A[i, j] * tmp[2, j]
        q[pos[i]] = aq
        v[pos[i]] = av
        a[pos[i]] = aa


@numba.njit(cache=True)
def shift_work(S_rail, S_dst):
    """shift_structured's scratch for a basis' S_rail and S_dst."""
    return np.empty((3, max(S_rail.shape[0], S_dst.shape[0])))


@numba.njit(cache=True)
def shift_structured(rail_pos, s_pos, b_pos, S_rail, S_dst, q, v, a, tmp):
    """Move a track state (coordinates, velocities, accelerations) forward by one sleeper spacing,
    in place; rail_pos, s_pos, b_pos locate the rail modes, s_hat and b_hat in the vectors.

    Rail modes are projected (q' = S q); the sleeper and ballast states, which in physical
    coordinates move one place back with a bay at rest entering at the front, map by
    Psi^T Sh Psi in the DST basis. tmp: scratch (3, >= max(len(S_rail), len(S_dst))), so that
    it allocates nothing (the track's n_work columns are enough).
    """
    _project3(S_rail, rail_pos, q, v, a, tmp)
    _project3(S_dst, s_pos, q, v, a, tmp)
    _project3(S_dst, b_pos, q, v, a, tmp)
