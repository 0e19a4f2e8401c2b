"""The rail's receptance of a track window standing still (ballasted or slab), by block solves.

H(f)[i, j] is the rail deflection at window position x_i per unit harmonic force at x_j, from
(K + i w C - w^2 M) u = Z^T F with Z the rail mode shapes at the points. In the window's
block-diagonal basis (``mbs.physics.track_basis``, ``mbs.physics.slab``) the dynamic stiffness is
B(w) - g U U^T with B block diagonal and g = Kw + i w Cw (the ballast shear chain's rank-2 term,
zero on slab track), so by the Woodbury identity

    H = Z B^-1 Z^T + (Z B^-1 U) g (I - g U^T B^-1 U)^-1 (Z B^-1 U)^T

(B is complex symmetric, so U^T B^-1 Z^T = (Z B^-1 U)^T): O(N) per frequency.
"""
from __future__ import annotations

import numpy as np


def receptance_at_rest(window, x, f) -> np.ndarray:
    """H[k, i, j] (m/N): rail deflection at window position x_i (m) per unit harmonic force at
    x_j, at frequency f_k (Hz), for a ``TrackWindow`` or ``SlabWindow`` standing still."""
    b = window.basis
    x = np.atleast_1d(np.asarray(x, dtype=float))
    Z = np.zeros((x.size, b.n))
    Z[:, :window.NM] = window.modes_at(x)          # rail modes come first in both bases
    nb, bm = b.idx.shape
    live = np.arange(bm)[None, :] < b.size[:, None]            # (nb, bm): padding is False
    gather = np.maximum(b.idx, 0)
    Zb = np.where(live[:, None, :], Z[:, gather].transpose(1, 0, 2), 0.0)       # (nb, p, bm)
    Ub = np.where(live[:, :, None], b.U[gather], 0.0)                           # (nb, bm, 2)
    rhs = np.concatenate([Zb.transpose(0, 2, 1), Ub], axis=2).astype(complex)   # (nb, bm, p+2)
    eye = np.broadcast_to(np.eye(bm), (nb, bm, bm))
    pad = eye * ~live[:, :, None]                   # unit diagonal on the padding: solvable
    M = eye * np.where(live, b.mass[gather], 0.0)[:, :, None]
    f = np.atleast_1d(np.asarray(f, dtype=float))
    H = np.empty((f.size, x.size, x.size), dtype=complex)
    npt = x.size
    for k, fk in enumerate(f):
        om = 2.0 * np.pi * fk
        X = np.linalg.solve(b.K_blocks + 1j * om * b.C_blocks - om**2 * M + pad, rhs)
        Hk = np.einsum("bim,bmj->ij", Zb, X[:, :, :npt])
        g = b.kw + 1j * om * b.cw
        if g != 0.0:
            ZY = np.einsum("bim,bmc->ic", Zb, X[:, :, npt:])                  # (p, 2)
            UY = np.einsum("bmc,bmd->cd", Ub, X[:, :, npt:])                  # (2, 2)
            Hk = Hk + ZY @ (g * np.linalg.inv(np.eye(2) - g * UY)) @ ZY.T
        H[k] = Hk
    return H
