"""The contact's user force and Jacobian, and the accelerated Newton update (docs/exudyn.md).

The four Hertz contacts are the only nonlinearity of the coupled model that changes fast: a
compression delta_w = s_w x[wheel_w] - zv_w - sum_k Z[w, k] x[rail_k] (s_w: +1 if the wheel's
Exudyn coordinate points down as the model's z, -1 if up), force P_w = hertz(delta_w) pushing
the wheel up and the rail down. With A = d delta / d x (s_w on the wheels, -Z on the rail modes)
the generalised contact force is -A^T P and its Jacobian (of the residual) A^T diag(k_t) A.

Accelerated update. Exudyn's Newton unknown is a displacement increment d; its iteration matrix
J0 = M + gamma h C + beta h^2 K (residual scaled by beta h^2) is assembled and factorised by
Exudyn from its own items while the contact object returns a zero Jacobian. With y = J0^-1 r
(Exudyn's solve) the increment that zeroes the residual of everything linear plus the exact
contact is

    d = y + beta h^2 X [P(delta') - P(delta)],   X = J0^-1 A^T,  H = A X,

with the new compressions from delta' + beta h^2 H P(delta') = delta - A y + beta h^2 H P(delta)
(four unknowns, contact.solve_compressions). J0's block of everything that is not track is
Exudyn's own numbers (inverted once per run, so items a user adds to the vehicle are included);
its track block is checked to be the track basis' M + gamma h C + beta h^2 K, and X is never
formed on it: H takes the track's flexibility at the wheels from the basis' block structure and
X w is one track solve per step (O(NM); ``track_newton_update``).
"""
from __future__ import annotations

import numba
import numpy as np

from ...physics.rail import rail_modes
from ...physics.contact import contact_work, hertz_force, hertz_stiffness, solve_compressions
from ...physics.track_basis import apply_inverse, rail_flexibility


@numba.njit(cache=True)
def compressions(x, wheel, wsign, rail, zv, Z):
    """delta_w = wsign_w x[wheel_w] - zv_w - sum_k Z[w, k] x[rail_k] (m)."""
    d = np.empty(wheel.shape[0])
    for w in range(wheel.shape[0]):
        acc = wsign[w] * x[wheel[w]] - zv[w]
        for k in range(rail.shape[0]):
            acc -= Z[w, k] * x[rail[k]]
        d[w] = acc
    return d


@numba.njit(cache=True)
def contact_force(q, wheel, wsign, rail, zv, Z, G):
    """Generalised contact force -A^T P over the contact object's coordinates (N)."""
    f = np.zeros(q.shape[0])
    d = compressions(q, wheel, wsign, rail, zv, Z)
    for w in range(wheel.shape[0]):
        P = hertz_force(d[w], G)
        f[wheel[w]] -= wsign[w] * P
        for k in range(rail.shape[0]):
            f[rail[k]] += Z[w, k] * P
    return f


@numba.njit(cache=True)
def contact_jacobian(q, wheel, wsign, rail, zv, Z, G, factor):
    """factor * A^T diag(k_t) A over the contact object's coordinates (Exudyn's sign: the
    Jacobian of the residual, i.e. minus d f / d q)."""
    n = q.shape[0]
    J = np.zeros((n, n))
    d = compressions(q, wheel, wsign, rail, zv, Z)
    a = np.zeros(n)
    for w in range(wheel.shape[0]):
        kt = factor * hertz_stiffness(d[w], G)
        if kt == 0.0:
            continue
        a[:] = 0.0
        a[wheel[w]] = wsign[w]
        for k in range(rail.shape[0]):
            a[rail[k]] = -Z[w, k]
        for i in range(n):
            if a[i] != 0.0:
                ai = kt * a[i]
                for j in range(n):
                    J[i, j] += ai * a[j]
    return J


@numba.njit(cache=True)
def _contact_increment(y, q, H, Z, wheel, wsign, rail, zv, G, scale, tol, P, w):
    """The contact part of Exudyn's Newton increment made exact for the step's contact: the
    full increment is y + X w (X = J0^-1 A^T, H = A X; w (4,) written here).

    w = scale (P - P0) with the new forces P from the 4-unknown iteration on the compressions.
    If that iteration fails, or accepts its starting guess (a contact change below its
    tolerance: a residual at roundoff level, the vehicle at rest), w = -(I + D H)^-1 D A y with
    D = scale diag(k_t(delta(q))), the full-Newton increment with the current contact tangents
    (Woodbury): the starting guess ignores the contact's reaction to its own change and made
    Exudyn's loop diverge at zero speed (docs/exudyn.md, "Zero speed"). Returns the contact
    iterations (-1: failed, 0: small change)."""
    n = wheel.shape[0]
    d = compressions(q, wheel, wsign, rail, zv, Z)
    Ay = compressions(y, wheel, wsign, rail, np.zeros(n), Z)
    P0 = np.empty(n)
    for i in range(n):
        P0[i] = hertz_force(d[i], G)
    Hs = scale * H
    rhs = d - Ay + Hs @ P0
    P[:] = P0
    it = solve_compressions(rhs, Hs, G, P, tol, 60, contact_work(n))
    if it > 0:
        for i in range(n):
            w[i] = scale * (P[i] - P0[i])
        return it
    S = np.eye(n)
    b = np.empty(n)
    for i in range(n):
        Di = scale * hertz_stiffness(d[i], G)
        b[i] = Di * Ay[i]
        for j in range(n):
            S[i, j] += Di * H[i, j]
    c = np.linalg.solve(S, b)
    for i in range(n):
        w[i] = -c[i]
    return it


@numba.njit(cache=True)
def apply_increment(step, q, v, a, g_prime, b_prime):
    """q -= step, v -= g' step, a -= b' step (Newmark's increments for a displacement step)."""
    for i in range(q.shape[0]):
        q[i] -= step[i]
        v[i] -= g_prime * step[i]
        a[i] -= b_prime * step[i]


@numba.njit(cache=True)
def newton_update(y, q, v, a, X, H, Z, wheel, wsign, rail, zv, G, scale, g_prime, b_prime, tol, P):
    """Exudyn's Newton increment d = y + X w made exact for the step's contact
    (_contact_increment), applied to q, v, a in place, for a dense X = J0^-1 A^T and H = A X
    (a rigid track: X lives on the vehicle alone). Returns the contact iterations."""
    w = np.empty(wheel.shape[0])
    it = _contact_increment(y, q, H, Z, wheel, wsign, rail, zv, G, scale, tol, P, w)
    apply_increment(y + X @ w, q, v, a, g_prime, b_prime)
    return it


@numba.njit(cache=True)
def track_newton_update(y, q, v, a, Xv, Hv, inv, Z, Zw, E, Hr, trk_ltg, inv_scale, wheel, wsign,
                        rail, zv, G, scale, g_prime, b_prime, tol, P, r_work, col, f_out):
    """``newton_update`` on a track window, with X = J0^-1 A^T never formed: J0 is diag(J0_v,
    beta h^2 A_t) (checked when Xv was made), so X = Xv - (1 / beta h^2) A_t^-1 Z^T on the track,
    Xv = J0_v^-1 A_v^T (the vehicle part, fixed per run) and

        H = A X = Hv + (1 / beta h^2) Z A_t^-1 Z^T,    Hv = A_v Xv,

    the track's flexibility at the wheels from its block structure (rail_flexibility), and the
    increment's track part X w = -(1 / beta h^2) A_t^-1 (Z^T w): one track solve per step
    instead of four. Z (4, NM): the rail modes under the wheels; Zw (4, n_work) zero off the
    rail modes, filled here; E, Hr, r_work, col: work arrays. Then the contact force at the new
    state into f_out (``contact_force_global``). Returns the contact iterations."""
    n = wheel.shape[0]
    NM = Z.shape[1]
    for w in range(n):
        for k in range(NM):
            Zw[w, inv.rail_pos[k]] = Z[w, k]
    rail_flexibility(inv, Zw, E, Hr, np.empty((4, 2)))
    H = np.empty((n, n))
    for i in range(n):
        for j in range(n):
            H[i, j] = Hv[i, j] + inv_scale * Hr[i, j]
    w = np.empty(n)
    it = _contact_increment(y, q, H, Z, wheel, wsign, rail, zv, G, scale, tol, P, w)
    step = y + Xv @ w
    for i in range(r_work.shape[0]):
        acc = 0.0
        for j in range(n):
            acc += Zw[j, i] * w[j]
        r_work[i] = acc
    apply_inverse(inv, r_work, col)
    for i in range(trk_ltg.shape[0]):
        step[trk_ltg[i]] -= inv_scale * col[inv.slot[i]]
    apply_increment(step, q, v, a, g_prime, b_prime)
    contact_force_global(q, wheel, wsign, rail, zv, Z, G, f_out)
    return it


@numba.njit(cache=True)
def predict(q, v, a, h, beta, gamma, wheel, wsign, rail, zv, Z, G, f_out):
    """Exudyn's state at the start of a step's Newton loop made the Newmark predictor (q, v
    from the start of the step with zero accelerations; in place), and the contact force there
    into f_out (for wheel non-empty)."""
    ca = h * h * (0.5 - beta)
    cv = h * (1.0 - gamma)
    for i in range(q.shape[0]):
        q[i] += h * v[i] + ca * a[i]
        v[i] += cv * a[i]
        a[i] = 0.0
    if wheel.shape[0] > 0:
        contact_force_global(q, wheel, wsign, rail, zv, Z, G, f_out)


@numba.njit(cache=True)
def load_contact(xi, zv, wheel_z0, L, scale, order, Z, zv_out):
    """A step's contact data in place: Z[w, order[k]] the rail modes under the wheels at window
    positions xi (m), zv_out = zv - wheel_z0 (the irregularity minus the wheels' static
    heights, m). One call per step instead of four numpy operations."""
    rail_modes(xi, L, scale, Z, order)
    for w in range(zv.shape[0]):
        zv_out[w] = zv[w] - wheel_z0[w]


@numba.njit(cache=True)
def record(k, x, v, a, ltg, sign, offset, out_q, out_v, out_a, wheel, wsign, rail, zv, Z, G,
           out_P, out_zr):
    """The histories' row k from Exudyn's state vectors (x, v, a: all ODE2 coordinates):
    vehicle coordinates in the model's convention (sign * Exudyn + offset), and, with a contact
    (``wheel`` non-empty), the wheel-rail forces (N) and the rail deflections under the wheels
    (m, Z x[rail]). One call per step instead of a dozen numpy operations."""
    for i in range(ltg.shape[0]):
        g = ltg[i]
        out_q[k, i] = sign[i] * x[g] + offset[i]
        out_v[k, i] = sign[i] * v[g]
        out_a[k, i] = sign[i] * a[g]
    if wheel.shape[0] == 0:
        return
    d = compressions(x, wheel, wsign, rail, zv, Z)
    for w in range(wheel.shape[0]):
        out_P[k, w] = hertz_force(d[w], G)
        acc = 0.0
        for j in range(rail.shape[0]):
            acc += Z[w, j] * x[rail[j]]
        out_zr[k, w] = acc


@numba.njit(cache=True)
def contact_force_global(x, wheel, wsign, rail, zv, Z, G, out):
    """``contact_force`` from the global coordinate vector x (rail modes at ``rail``, wheels at
    ``wheel``) into ``out``, ordered as the contact object's coordinates [rail modes, wheels]:
    the same operations in the same order, so the same numbers."""
    NM = rail.shape[0]
    out[:] = 0.0
    d = compressions(x, wheel, wsign, rail, zv, Z)
    for w in range(wheel.shape[0]):
        P = hertz_force(d[w], G)
        out[NM + w] -= wsign[w] * P
        for k in range(NM):
            out[k] += Z[w, k] * P
