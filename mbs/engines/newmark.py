"""In-house Newmark-beta engine (numpy/scipy/numba), independent of Exudyn.

Each step solves the coupled vehicle-track system at t_{n+1} implicitly, contact included. The
linear part is condensed exactly: with the constant Newmark iteration matrices of the vehicle and
of the track window, the state at t_{n+1} is an affine function of the four contact forces,

    q_v = x_v - Kv_eff^-1 W^T P,     q_t = x_t + Kt_eff^-1 Phi^T P,

so the compressions obey delta = delta_lin - H P with the 4x4 contact flexibility
H = W Kv_eff^-1 W^T + Phi Kt_eff^-1 Phi^T. The four Hertz equations are then solved by a damped
Newton iteration on delta to machine precision: this is the exact implicit solution of the full
nonlinear step (no lagging, no linearisation), at the cost of a 4x4 solve per iteration.
The rail mode shapes under each wheel change every step and are evaluated in the loop.
"""
from __future__ import annotations

import numba
import numpy as np
import scipy.linalg

from ..contact import hertz_force, hertz_stiffness
from ..errors import SolverError
from ..model import CoupledModel
from ..progress import progress_bar
from ..track import rail_modes, shift_window

CHUNK = 2000  # steps between progress updates


@numba.njit(cache=True)
def _solve_contact(dlin, H, G, P, tol, max_iter):
    """Solve delta + H hertz(delta) = dlin for delta; P (in: guess, out: forces). Returns iterations."""
    n = dlin.shape[0]
    delta = dlin - H @ P
    g = np.empty(n)
    phi = np.empty(n)
    dphi = np.empty(n)
    for it in range(max_iter):
        for i in range(n):
            phi[i] = hertz_force(delta[i], G)
            dphi[i] = hertz_stiffness(delta[i], G)
        g[:] = delta + H @ phi - dlin
        gnorm = np.max(np.abs(g))
        if gnorm <= tol:
            P[:] = phi
            return it
        J = np.eye(n) + H * dphi[None, :]
        step = np.linalg.solve(J, -g)
        lam = 1.0
        for _ in range(40):  # backtracking keeps the iteration monotone across loss of contact
            trial = delta + lam * step
            for i in range(n):
                phi[i] = hertz_force(trial[i], G)
            if np.max(np.abs(trial + H @ phi - dlin)) < gnorm or lam < 1e-9:
                break
            lam *= 0.5
        delta = trial
    return -1


@numba.njit(cache=True)
def _march(n0, n1, c, t, zv, xi, shifts,
           Kv_inv, Mv, Cv, fg, fu, unb, omega, W, Gv, Hv,
           NM, N, L, mode_scale, Kt_inv, Kt_inv_rail, R_rail, Mt, Ct, S,
           has_contact, G, tol,
           qv, vv, av, qt, vt, at, P,
           out_q, out_v, out_a, out_P, out_zr):
    """Advance from step n0 to n1. Returns n1 on success, else the step that failed."""
    a0, a1, a2, a3, a4, a5, dt, gamma = c[0], c[1], c[2], c[3], c[4], c[5], c[6], c[7]
    nt = qt.shape[0]
    Z = np.zeros((4, NM))
    for n in range(n0, n1):
        for _ in range(shifts[n + 1] - shifts[n]):
            for vec in (qt, vt, at):
                shift_window(vec, S, NM, N)
        tn = t[n + 1]
        rhs = fg + unb * np.cos(omega * tn) * fu + Mv @ (a0 * qv + a2 * vv + a3 * av) \
            + Cv @ (a1 * qv + a4 * vv + a5 * av)
        xv = Kv_inv @ rhs
        if nt > 0:
            rhs_t = Mt * (a0 * qt + a2 * vt + a3 * at) + Ct @ (a1 * qt + a4 * vt + a5 * at)
            xt = Kt_inv @ rhs_t
        else:
            xt = np.zeros(0)
        if has_contact:
            rail_modes(xi[n + 1], L, mode_scale, Z)
            H = Hv.copy()
            if NM > 0:
                H += Z @ (R_rail @ Z.T)
            dlin = W @ xv - zv[n + 1]
            if NM > 0:
                dlin -= Z @ xt[:NM]
            if _solve_contact(dlin, H, G, P, tol, 60) < 0:
                return n
            xv = xv - Gv @ P
            if NM > 0:
                xt = xt + Kt_inv_rail @ (Z.T @ P)
        an = a0 * (xv - qv) - a2 * vv - a3 * av
        vv[:] = vv + dt * ((1.0 - gamma) * av + gamma * an)
        av[:] = an
        qv[:] = xv
        if nt > 0:
            an_t = a0 * (xt - qt) - a2 * vt - a3 * at
            vt[:] = vt + dt * ((1.0 - gamma) * at + gamma * an_t)
            at[:] = an_t
            qt[:] = xt
        if not np.all(np.isfinite(qv)):
            return n
        out_q[n + 1] = qv
        out_v[n + 1] = vv
        out_a[n + 1] = av
        out_P[n + 1] = P
        if NM > 0:
            out_zr[n + 1] = Z @ qt[:NM]
    return n1


def newmark_constants(dt: float, beta: float, gamma: float) -> np.ndarray:
    return np.array([1 / (beta * dt**2), gamma / (beta * dt), 1 / (beta * dt),
                     1 / (2 * beta) - 1, gamma / beta - 1, dt * (gamma / (2 * beta) - 1), dt, gamma])


def solve(model: CoupledModel, progress: bool = True):
    """Integrate the coupled model. Returns (q, qd, qdd, P, zr) per step in vehicle coordinates."""
    sc, veh, trk = model.scenario, model.vehicle, model.track
    c = newmark_constants(sc.dt, sc.newmark_beta, sc.newmark_gamma)
    a0, a1 = c[0], c[1]
    n = sc.steps
    nv = veh.n
    Kv_inv = scipy.linalg.inv(veh.K + a0 * veh.M + a1 * veh.C)
    W = np.ascontiguousarray(veh.wheel)
    Gv = Kv_inv @ W.T
    Hv = W @ Gv
    if trk is not None:
        Mt = np.diag(trk.M).copy()
        if not np.allclose(trk.M, np.diag(Mt)):
            raise ValueError("the Newmark engine expects a diagonal track mass matrix")
        Kt_inv = scipy.linalg.inv(trk.K + a0 * trk.M + a1 * trk.C)
        NM, N, L, scale = trk.NM, trk.N, trk.L, trk.mode_scale
        Ct, S = trk.C, trk.S
    else:
        Mt = np.zeros(0)
        Kt_inv = np.zeros((0, 0))
        NM, N, L, scale = 0, 0, 1.0, 0.0
        Ct, S = np.zeros((0, 0)), np.zeros((0, 0))
    Kt_inv_rail = np.ascontiguousarray(Kt_inv[:, :NM])
    R_rail = np.ascontiguousarray(Kt_inv[:NM, :NM])

    # initial state: static equilibrium, at rest; accelerations from the equations of motion
    qv, vv = model.q0.copy(), np.zeros(nv)
    qt, vt = model.u0.copy(), np.zeros(trk.n if trk else 0)
    P = model.P_init.copy()
    av = model.initial_vehicle_acceleration()
    if trk is not None:
        f_t = np.zeros(trk.n)
        f_t[:NM] = model.rail_modes(0).T @ P
        at = (f_t - trk.K @ qt) / Mt
    else:
        at = np.zeros(0)

    out_q = np.empty((n + 1, nv)); out_v = np.empty((n + 1, nv)); out_a = np.empty((n + 1, nv))
    out_P = np.empty((n + 1, 4)); out_zr = np.zeros((n + 1, 4))
    out_q[0], out_v[0], out_a[0], out_P[0] = qv, vv, av, P
    if trk is not None:
        out_zr[0] = model.rail_modes(0) @ qt[:NM]
    tol = 1e-9 * model.G * model.P0 ** (2 / 3)
    fu = veh.f_unbalance.astype(float)
    with progress_bar(n, "newmark", progress) as bar:
        for n0 in range(0, n, CHUNK):
            n1 = min(n, n0 + CHUNK)
            done = _march(n0, n1, c, model.t, model.zv, model.xi, model.shifts,
                          Kv_inv, veh.M, veh.C, veh.f_gravity, fu, model.unbalance,
                          sc.omega, W, Gv, Hv, NM, N, L, scale, Kt_inv, Kt_inv_rail, R_rail, Mt, Ct, S,
                          model.has_contact, model.G, tol, qv, vv, av, qt, vt, at, P,
                          out_q, out_v, out_a, out_P, out_zr)
            if done != n1:
                raise SolverError(
                    "Newmark step failed (contact iteration did not converge or the state became "
                    "non-finite; try a smaller dt or check the parameters)", float(model.t[done]))
            bar.update(n1 - n0)
    return out_q, out_v, out_a, out_P, out_zr
