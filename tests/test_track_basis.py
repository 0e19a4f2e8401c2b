"""The track window's block-diagonal basis (mbs.physics.track_basis) against the physical window.

Everything is checked against dense matrices built from ``mbs.physics.track.build_track`` and dense
numpy solves, not against the basis' own algebra.
"""
import numpy as np
import pytest

from mbs import Parameters
from mbs.physics.track import build_track
from mbs.physics.track_basis import (apply_inverse, apply_inverse_rail, block_of_mode, dst2_matrix,
                             newmark_predict, rail_flexibility, shift_structured, shift_work)

SIZES = [(60, 180), (40, 100), (80, 240), (7, 30), (60, 1), (20, 47)]
DT, BETA, GAMMA = 5e-4, 0.25, 0.5
A0, A1 = 1 / (BETA * DT**2), GAMMA / (BETA * DT)


def transform(trk):
    """T = diag(I, Psi, Psi), physical = T structured, built from the DST-II definition."""
    NM, N = trk.NM, trk.N
    Psi = dst2_matrix(N)
    T = np.zeros((trk.n, trk.n))
    T[:NM, :NM] = np.eye(NM)
    T[NM:NM + N, NM:NM + N] = Psi
    T[NM + N:, NM + N:] = Psi
    return T


@pytest.fixture(scope="module", params=SIZES, ids=[f"N{n}-NM{m}" for n, m in SIZES])
def track(request):
    return build_track(Parameters(), *request.param)


def test_basis_is_orthonormal(track):
    Psi = dst2_matrix(track.N)
    assert np.allclose(Psi.T @ Psi, np.eye(track.N), atol=1e-13)
    u = np.random.default_rng(0).standard_normal(track.n)
    b = track.basis
    assert np.allclose(b.to_physical(b.to_structured(u)), u, atol=1e-13)
    assert np.allclose(b.unpack(b.pack(u)), u)


def test_transformed_matrices_reproduce_the_physical_ones(track):
    """T^T K T = K_blocks - Kw U U^T (likewise C), T^T M T = diag(mass): the block structure
    holds exactly, to roundoff, for every N / NM."""
    b, T = track.basis, transform(track)
    for phys, structured in ((track.K, b.K()), (track.C, b.C()), (track.M, np.diag(b.mass))):
        err = np.abs(T.T @ phys @ T - structured).max() / np.abs(phys).max()
        assert err < 1e-13, err


def test_block_sizes_follow_the_aliasing(track):
    """Rail modes k, 2N - k, 2N + k share DST state k; modes at multiples of 2N couple to no
    sleeper. For NM = 3N: N + 1 blocks of at most 5 unknowns (61 for N = 60)."""
    N, NM, b = track.N, track.NM, track.basis
    j, _ = block_of_mode(np.arange(1, NM + 1), N)
    per_state = np.bincount(j[j > 0], minlength=N + 1)[1:]
    assert b.idx.shape[0] == N + np.sum(j == 0)
    assert b.size.max() == 2 + per_state.max()
    nnz = len(b.block_entries(b.K_blocks)[0])
    assert nnz <= np.sum(b.size ** 2)
    if NM == 3 * N:      # e.g. 1134 non-zeros against (NM + N)^2 = 57600 for N = 60
        assert b.idx.shape[0] == N + 1 and b.size.max() == 5
        assert nnz < 0.03 * (NM + N) ** 2


def test_inverse_and_predictor_match_dense_solves(track):
    b = track.basis
    inv = b.inverse(A0, A1)
    A = b.K() + A0 * np.diag(b.mass) + A1 * b.C()
    rng = np.random.default_rng(1)
    r = rng.standard_normal(track.n)
    out = np.empty(b.n_work)
    apply_inverse(inv, b.pack(r), out)
    assert np.allclose(b.unpack(out), np.linalg.solve(A, r), rtol=1e-10, atol=0)
    q, v, a = (rng.standard_normal(track.n) for _ in range(3))
    p0c, p1c = np.array([A0, 2.0, 3.0]), np.array([A1, 4.0, 5.0])
    newmark_predict(inv, p0c, p1c, *(b.pack(x) for x in (q, v, a)), np.zeros((2, b.n_work)), out)
    ref = np.linalg.solve(A, np.diag(b.mass) @ (p0c @ [q, v, a]) + b.C() @ (p1c @ [q, v, a]))
    assert np.abs(b.unpack(out) - ref).max() < 1e-11 * np.abs(ref).max()


def test_wheel_flexibility_matches_dense(track):
    """Z A^-1 Z^T (Sherman-Morrison per block + Woodbury) and A^-1 Z^T against a dense solve."""
    b = track.basis
    inv = b.inverse(A0, A1)
    x_wheels = np.array([0.37, 0.5, 0.9, 0.95]) * track.L
    Z = track.modes_at(x_wheels)
    A = b.K() + A0 * np.diag(b.mass) + A1 * b.C()
    F = np.zeros((track.n, 4))
    F[:track.NM] = Z.T
    X_ref = np.linalg.solve(A, F)
    X = np.empty((track.n, 4))
    apply_inverse_rail(inv, Z, X)
    assert np.abs(X - X_ref).max() < 1e-11 * np.abs(X_ref).max()
    Zw = np.zeros((4, b.n_work))
    Zw[:, inv.rail_pos] = Z
    H = np.empty((4, 4))
    rail_flexibility(inv, Zw, np.empty((4, b.idx.shape[0])), H, np.empty((4, 2)))
    H_ref = Z @ X_ref[:track.NM]
    assert np.abs(H - H_ref).max() < 1e-11 * np.abs(H_ref).max()


def test_shift_matches_the_physical_shift(track):
    """Moving the window by ls: sleeper and ballast states one place back (a bay at rest enters
    at the front), rail modes projected with S. The same map in the structured basis, in the
    compact and in the work layout."""
    NM, N, b = track.NM, track.N, track.basis
    rng = np.random.default_rng(2)
    u = rng.standard_normal((3, track.n))
    ref = u.copy()
    ref[:, :NM] = u[:, :NM] @ track.S.T
    for o in (NM, NM + N):
        ref[:, o:o + N - 1] = u[:, o + 1:o + N]
        ref[:, o + N - 1] = 0.0
    assert np.allclose(track.shift(u[0]), ref[0], atol=1e-12)
    inv = b.inverse(A0, A1)
    w = [b.pack(b.to_structured(x)) for x in u]
    shift_structured(inv.rail_pos, inv.s_pos, inv.b_pos, b.S_rail, b.S_dst, *w,
                     shift_work(b.S_rail, b.S_dst))
    for x, r in zip(w, ref):
        assert np.allclose(b.to_physical(b.unpack(x)), r, atol=1e-12)
