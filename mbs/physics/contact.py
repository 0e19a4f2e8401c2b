"""Nonlinear Hertz wheel-rail contact, P = (delta/G)^1.5 with loss of contact.

delta (m) is the contact compression z_w - z_r - z_v (z positive down), G (m/N^(2/3)) the
contact constant of the tread (Zhai): worn G = 3.86e-8 R^-0.115, conical G = 4.57e-8 R^-0.149,
with R the wheel radius in metres.

The scalar functions are numba-compiled so that both engines, Python or compiled, call the same law.
"""
from __future__ import annotations

import numba
import numpy as np

from ..util.errors import ParameterError

TREADS = ("worn", "conical")


def contact_constant(R: float, tread: str = "worn") -> float:
    """G (m/N^(2/3)) for wheel radius R (m)."""
    if tread == "worn":
        return 3.86e-8 * R ** -0.115
    if tread == "conical":
        return 4.57e-8 * R ** -0.149
    raise ParameterError(f"tread must be one of {TREADS}, got {tread!r}")


@numba.njit(cache=True, inline="always")
def hertz_force(delta: float, G: float) -> float:
    """Contact force (N) for compression delta (m); zero when the wheel lifts off."""
    if delta <= 0.0:
        return 0.0
    x = delta / G
    return x * np.sqrt(x)          # x^1.5 without pow(), which costs several times more


@numba.njit(cache=True, inline="always")
def hertz_stiffness(delta: float, G: float) -> float:
    """dP/d(delta) (N/m); zero without contact."""
    if delta <= 0.0:
        return 0.0
    return 1.5 * np.sqrt(delta / G) / G


def static_compression(P0: float, G: float) -> float:
    """delta (m) at which the contact carries P0 (N)."""
    return G * P0 ** (2.0 / 3.0)


def linearised_stiffness(P0: float, G: float) -> float:
    """Tangent contact stiffness (N/m) at the static load P0: 1.5 P0^(1/3) / G."""
    return hertz_stiffness(static_compression(P0, G), G)


@numba.njit(cache=True)
def hertz_forces(delta: np.ndarray, G: float) -> np.ndarray:
    """Elementwise hertz_force over an array of compressions."""
    out = np.empty_like(delta)
    for i in range(delta.size):
        out[i] = hertz_force(delta[i], G)
    return out


@numba.njit(cache=True)
def hertz_stiffnesses(delta: np.ndarray, G: float) -> np.ndarray:
    """Elementwise hertz_stiffness over an array of compressions."""
    out = np.empty_like(delta)
    for i in range(delta.size):
        out[i] = hertz_stiffness(delta[i], G)
    return out


@numba.njit(cache=True)
def solve_small(J, b, x):
    """x = J^-1 b for a small dense J (Gaussian elimination with partial pivoting, in place on J
    and b: LAPACK through numba costs more in call overhead than the 4x4 arithmetic)."""
    n = b.shape[0]
    for col in range(n):
        piv = col
        for r in range(col + 1, n):
            if abs(J[r, col]) > abs(J[piv, col]):
                piv = r
        if piv != col:
            for c in range(n):
                J[col, c], J[piv, c] = J[piv, c], J[col, c]
            b[col], b[piv] = b[piv], b[col]
        for r in range(col + 1, n):
            f = J[r, col] / J[col, col]
            for c in range(col, n):
                J[r, c] -= f * J[col, c]
            b[r] -= f * b[col]
    for r in range(n - 1, -1, -1):
        acc = b[r]
        for c in range(r + 1, n):
            acc -= J[r, c] * x[c]
        x[r] = acc / J[r, r]


@numba.njit(cache=True)
def _residual(delta, H, phi, dlin, g):
    """g = delta + H phi - dlin; returns max |g|."""
    n = delta.shape[0]
    gmax = 0.0
    for i in range(n):
        acc = delta[i] - dlin[i]
        for j in range(n):
            acc += H[i, j] * phi[j]
        g[i] = acc
        gmax = max(gmax, abs(acc))
    return gmax


@numba.njit(cache=True)
def contact_work(n):
    """solve_compressions' scratch for n contacts."""
    return np.empty((6 + n, n))


@numba.njit(cache=True)
def solve_compressions(dlin, H, G, P, tol, max_iter, work):
    """Solve delta + H hertz(delta) = dlin for the compressions delta (m), H (m/N) a contact
    flexibility: the implicit contact of one time step once the linear part is condensed onto
    the contacts (both engines). P: in, the guess; out, the forces (N). Returns the Newton
    iterations used, or -1 if |residual| did not fall below tol (m) in max_iter. work: scratch
    (6 + n, n) for n contacts (``contact_work``), so that it allocates nothing."""
    n = dlin.shape[0]
    delta, g, phi, dphi, step, trial = work[0], work[1], work[2], work[3], work[4], work[5]
    J = work[6:6 + n]
    for i in range(n):
        delta[i] = dlin[i]
        for j in range(n):
            delta[i] -= H[i, j] * P[j]
    for it in range(max_iter):
        for i in range(n):
            phi[i] = hertz_force(delta[i], G)
            dphi[i] = hertz_stiffness(delta[i], G)
        gnorm = _residual(delta, H, phi, dlin, g)
        if gnorm <= tol:
            for i in range(n):
                P[i] = phi[i]
            return it
        for i in range(n):
            for j in range(n):
                J[i, j] = H[i, j] * dphi[j] + (1.0 if i == j else 0.0)
            g[i] = -g[i]
        solve_small(J, g, step)
        lam = 1.0
        for _ in range(40):  # backtracking keeps the iteration monotone across loss of contact
            for i in range(n):
                trial[i] = delta[i] + lam * step[i]
                phi[i] = hertz_force(trial[i], G)
            if _residual(trial, H, phi, dlin, g) < gnorm or lam < 1e-9:
                break
            lam *= 0.5
        for i in range(n):
            delta[i] = trial[i]
    return -1
