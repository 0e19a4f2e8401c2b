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

import time

import numba
import numpy as np

from ..physics.contact import solve_compressions
from ..util.errors import SolverError
from ..physics.scenario import CoupledModel, build
from .protocol import EngineBase, wants_progress
from ..util.progress import progress_bar
from ..physics.track import rail_modes
from ..physics.track_basis import (FAST, STEP_KERNEL, TrackInverse, apply_inverse,
                                   newmark_predict, rail_flexibility, shift_structured)

CHUNK = 2000  # steps between progress updates


@numba.njit(cache=True, fastmath=FAST)
def newmark_update(x, q, v, a, c):
    """The Newmark state update to the solved coordinates x at t_{n+1}, in place on q, v, a
    (c: newmark_constants)."""
    a0, a2, a3, dt, gamma = c[0], c[2], c[3], c[6], c[7]
    for i in range(q.shape[0]):
        an = a0 * (x[i] - q[i]) - a2 * v[i] - a3 * a[i]
        v[i] += dt * ((1.0 - gamma) * a[i] + gamma * an)
        a[i] = an
        q[i] = x[i]


@numba.njit(cache=True, fastmath=FAST)
def _matvec(A, x, out):
    for i in range(A.shape[0]):
        acc = 0.0
        for j in range(A.shape[1]):
            acc += A[i, j] * x[j]
        out[i] = acc


def workspace(nv: int, nt: int, n_tau: int) -> tuple:
    """The march's scratch arrays for nv vehicle and nt track coordinates, as five arrays: a
    caller keeps one and passes it to every _march call instead of allocating per call."""
    return (np.zeros((9, nt)), np.zeros((4, n_tau)), np.zeros((3, nv)), np.zeros((24, 4)),
            np.zeros((2, 3)))


@numba.njit(**STEP_KERNEL)
def _march(n0, n1, c, t, zv, xi, shifts,
           Av, Bv, gv, uv, unb, omega, wheel, Gv, Hv,
           L, mode_scale, inv, S_rail, S_dst,
           has_contact, G, tol,
           qv, vv, av, qt, vt, at, P,
           out_q, out_v, out_a, out_P, out_zr,
           Wh, Rv, Eb, gb, soft, e0, fb, eh, out_F, wt, E, wv, w4, w3):
    """Advance from step n0 to n1. Returns n1 on success, else the step that failed.

    Vehicle: x_v = Kv_eff^-1 (f(t) + M (..) + C (..)) with Av = Kv_eff^-1 M, Bv = Kv_eff^-1 C,
    gv = Kv_eff^-1 f_g, uv = Kv_eff^-1 f_u precomputed; wheel w's bounce is coordinate wheel[w].
    Track: the state (qt, vt, at) is in the block-diagonal basis (mbs.physics.track_basis), in the
    kernels' work layout, where the predictor, the flexibility at the wheels and the response to
    the wheel loads cost O(NM).
    Rubber hangers (mount_model "hysteretic", _Ladders): hanger h's elongation Wh[h] . q, its
    Maxwell branch forces fb[h] (internal variables) advanced exactly for an elongation linear
    over the step, f <- Eb f + gb (e_{n+1} - e_n); their known part enters the right-hand side
    through Rv = Kv_eff^-1 Wh^T, the tangent gb is in Kv_eff. out_F: each hanger's force beyond
    k (w . x) + c (w . v), sum fb - soft (e - e0).
    Scratch arrays (``workspace``, kept by the caller between calls): wt (9, nt), E (4, n_tau),
    wv (3, nv), w4 (24, 4), w3 (2, 3); with them the march allocates nothing.
    """
    a0, a1, a2, a3, a4, a5 = c[0], c[1], c[2], c[3], c[4], c[5]
    Z, xt, xc, work, f_rail = wt[0:4], wt[4], wt[5], wt[6:8], wt[8]   # Z: rail modes at the wheels
    xv, pv, tmp = wv[0], wv[1], wv[2]
    H, Hr, dlin, zr = w4[0:4], w4[4:8], w4[8], w4[9]
    w_contact, zy = w4[10:20], w4[20:24, :2]    # solve_compressions' and rail_flexibility's
    shift_tmp = wt[6:9]             # free at a step's start, before the predictor uses work
    p0c, p1c = w3[0], w3[1]
    p0c[0], p0c[1], p0c[2] = a0, a2, a3
    p1c[0], p1c[1], p1c[2] = a1, a4, a5
    nv = qv.shape[0]
    nt = qt.shape[0]
    nh = Wh.shape[0]
    NM = S_rail.shape[0]
    xc[:] = 0.0         # the track's response to the wheel loads: none without contact
    for n in range(n0, n1):
        for _ in range(shifts[n + 1] - shifts[n]):
            shift_structured(inv.rail_pos, inv.s_pos, inv.b_pos, S_rail, S_dst, qt, vt, at,
                             shift_tmp)
        f = unb * np.cos(omega * t[n + 1])
        for i in range(nv):
            pv[i] = a0 * qv[i] + a2 * vv[i] + a3 * av[i]
        _matvec(Av, pv, xv)
        for i in range(nv):
            pv[i] = a1 * qv[i] + a4 * vv[i] + a5 * av[i]
        _matvec(Bv, pv, tmp)
        for i in range(nv):
            xv[i] += tmp[i] + gv[i] + f * uv[i]
        for h in range(nh):
            r = 0.0
            for j in range(Eb.shape[1]):
                r += Eb[h, j] * fb[h, j] - gb[h, j] * eh[h]
            for i in range(nv):
                xv[i] -= Rv[i, h] * r
        if nt > 0:
            newmark_predict(inv, p0c, p1c, qt, vt, at, work, xt)
        if has_contact:
            for w in range(4):
                dlin[w] = xv[wheel[w]] - zv[n + 1, w]
                for v in range(4):
                    H[w, v] = Hv[w, v]
            if NM > 0:
                rail_modes(xi[n + 1], L, mode_scale, Z, inv.rail_pos)
                rail_flexibility(inv, Z, E, Hr, zy)
                for w in range(4):
                    acc = 0.0
                    for i in range(nt):
                        acc += Z[w, i] * xt[i]
                    zr[w] = acc
                    dlin[w] -= acc
                    for v in range(4):
                        H[w, v] += Hr[w, v]
            if solve_compressions(dlin, H, G, P, tol, 60, w_contact) < 0:
                return n
            for i in range(nv):
                for w in range(4):
                    xv[i] -= Gv[i, w] * P[w]
            if NM > 0:
                # the wheel loads on the rail modes, Z^T P, and the track's response to them
                for i in range(nt):
                    f_rail[i] = Z[0, i] * P[0] + Z[1, i] * P[1] + Z[2, i] * P[2] + Z[3, i] * P[3]
                apply_inverse(inv, f_rail, xc)
                for w in range(4):
                    for v in range(4):
                        zr[w] += Hr[w, v] * P[v]
        for h in range(nh):
            e = 0.0
            for i in range(nv):
                e += Wh[h, i] * xv[i]
            acc = 0.0
            for j in range(Eb.shape[1]):
                fb[h, j] = Eb[h, j] * fb[h, j] + gb[h, j] * (e - eh[h])
                acc += fb[h, j]
            eh[h] = e
            out_F[n + 1, h] = acc - soft[h] * (e - e0[h])
        newmark_update(xv, qv, vv, av, c)
        for i in range(nt):
            xt[i] += xc[i]
        newmark_update(xt, qt, vt, at, c)
        for i in range(nv):
            if not np.isfinite(qv[i]):
                return n
        for i in range(nv):
            out_q[n + 1, i] = qv[i]
            out_v[n + 1, i] = vv[i]
            out_a[n + 1, i] = av[i]
        for w in range(4):
            out_P[n + 1, w] = P[w]
            if NM > 0:
                out_zr[n + 1, w] = zr[w]
    return n1


def _empty_inverse() -> TrackInverse:
    """A TrackInverse of size zero (rigid track), so the kernel has one signature."""
    i0, f0, f2 = np.zeros(0, dtype=np.int64), np.zeros(0), np.zeros((2, 0))
    blocks = np.zeros((1, 1, 0))
    return TrackInverse(i0, i0, i0, i0, blocks, blocks, blocks, f2, f2, np.zeros((2, 2)),
                        np.zeros((2, 2)), 0.0, f0, f0, f0)


class _Ladders:
    """The rubber hangers of a model (mount_model "hysteretic"; none otherwise): each hanger
    connector (Km_i, eta_i) as its fitted Maxwell ladder anchored at the rubber's reference
    frequency (mbs.physics.rubber.hanger_ladder, mounts.rubber_reference_hz), an elastic spring
    a0 Km_i and branches a_j Km_i, tau_j. The vehicle's K holds Km_i: K_el takes (1 - a0) Km_i
    off, and the constant force (K_el - K) q0 keeps the initial static equilibrium q0 (the
    branches carry no static load). Per step of h, branch j's exact recursion for an elongation
    linear over the step: f_{n+1} = E f_n + g (e_{n+1} - e_n), E = exp(-h / tau), g = a K tau
    (1 - E) / h: |E| < 1, unconditionally stable, and g is its tangent d f_{n+1} / d e_{n+1}."""

    def __init__(self, model: CoupledModel, h: float):
        from ..physics import mounts, rubber
        sc, veh = model.scenario, model.vehicle
        nv = veh.n
        hangers = ([con for con in veh.connectors if con.kind in ("km1", "km2")]
                   if sc.mount_model == "hysteretic" else [])
        self.names = [f"motor{con.index}_{con.kind}_force" for con in hangers]
        f_ref = float(mounts.rubber_reference_hz(sc.params)) if hangers else 0.0
        ladders = [rubber.hanger_ladder(getattr(sc.params, "eta1" if con.kind == "km1" else "eta2"), f_ref)
                   for con in hangers]
        nb = max((len(lad.a) for lad in ladders), default=0)
        self.Wh = np.zeros((len(hangers), nv))
        self.Eb = np.zeros((len(hangers), nb))
        self.gb = np.zeros((len(hangers), nb))
        self.soft = np.zeros(len(hangers))
        self.K_change = np.zeros((nv, nv))      # K_el - K
        for row, (con, lad) in enumerate(zip(hangers, ladders)):
            self.Wh[row] = con.w
            tau = np.asarray(lad.tau)
            E = np.exp(-h / tau)
            self.Eb[row, :tau.size] = E
            self.gb[row, :tau.size] = np.asarray(lad.a) * con.k * tau * (1.0 - E) / h
            self.soft[row] = (1.0 - lad.a0) * con.k
            self.K_change -= self.soft[row] * np.outer(con.w, con.w)
        self.tangent = self.Wh.T @ (self.gb.sum(axis=1)[:, None] * self.Wh)
        self.e0 = self.Wh @ model.q0
        self.f_static = self.K_change @ model.q0

    def __len__(self) -> int:
        return self.Wh.shape[0]


def newmark_constants(dt: float, beta: float, gamma: float) -> np.ndarray:
    return np.array([1 / (beta * dt**2), gamma / (beta * dt), 1 / (beta * dt),
                     1 / (2 * beta) - 1, gamma / beta - 1, dt * (gamma / (2 * beta) - 1), dt, gamma])


def solve(model: CoupledModel, progress: bool = True):
    """Integrate the coupled model. Returns (q, qd, qdd, P, zr) per step in vehicle coordinates
    and {hanger force signal: its rubber ladder's force beyond k (w . x) + c (w . v)} (empty
    unless mount_model "hysteretic")."""
    sc, veh, trk = model.scenario, model.vehicle, model.track
    c = newmark_constants(sc.dt, sc.newmark_beta, sc.newmark_gamma)
    a0, a1 = c[0], c[1]
    n = sc.steps
    nv = veh.n
    lad = _Ladders(model, sc.dt)
    Kv_inv = np.linalg.inv(veh.K + lad.K_change + lad.tangent + a0 * veh.M + a1 * veh.C)
    W = np.ascontiguousarray(veh.wheel)
    wheel = np.array([int(np.argmax(row)) for row in W], dtype=np.int64)
    if model.has_contact and not np.array_equal(W, np.eye(nv)[wheel]):
        raise ValueError("the Newmark engine expects each contact on one wheelset coordinate")
    Gv = np.ascontiguousarray(Kv_inv @ W.T)
    Hv = W @ Gv
    vehicle_args = (Kv_inv @ veh.M, Kv_inv @ veh.C, Kv_inv @ (veh.f_gravity + lad.f_static),
                    Kv_inv @ veh.f_unbalance.astype(float))
    if trk is not None:
        b = trk.basis
        inv = b.inverse(a0, a1)
        track_args = (trk.L, trk.mode_scale, inv, b.S_rail, b.S_dst)
        qt = b.pack(b.to_structured(model.u0))
        # initial accelerations from the equations of motion (M is diagonal in both bases)
        f_t = np.zeros(trk.n)
        f_t[:trk.NM] = model.rail_modes(0).T @ model.P_init
        at = b.pack(b.to_structured((f_t - trk.K @ model.u0) / np.diag(trk.M)))
    else:
        inv = _empty_inverse()
        track_args = (1.0, 0.0, inv, np.zeros((0, 0)), np.zeros((0, 0)))
        qt, at = np.zeros(0), np.zeros(0)
    vt = np.zeros_like(qt)

    # initial state: static equilibrium, at rest; accelerations from the equations of motion
    qv, vv = model.q0.copy(), np.zeros(nv)
    P = model.P_init.copy()
    av = model.initial_vehicle_acceleration()

    out_q = np.empty((n + 1, nv)); out_v = np.empty((n + 1, nv)); out_a = np.empty((n + 1, nv))
    out_P = np.empty((n + 1, 4)); out_zr = np.zeros((n + 1, 4))
    out_q[0], out_v[0], out_a[0], out_P[0] = qv, vv, av, P
    if trk is not None:
        out_zr[0] = model.rail_modes(0) @ model.u0[:trk.NM]
    out_F = np.zeros((n + 1, len(lad)))
    ladder_args = (np.ascontiguousarray(lad.Wh), np.ascontiguousarray(Kv_inv @ lad.Wh.T), lad.Eb,
                   lad.gb, lad.soft, lad.e0, np.zeros_like(lad.Eb), lad.e0.copy(), out_F)
    tol = 1e-9 * model.G * model.P0 ** (2 / 3)
    ws = workspace(nv, qt.shape[0], inv.tau.shape[0])
    with progress_bar(n, "newmark", progress) as bar:
        for n0 in range(0, n, CHUNK):
            n1 = min(n, n0 + CHUNK)
            done = _march(n0, n1, c, model.t, model.zv, model.xi, model.shifts,
                          *vehicle_args, model.unbalance, sc.omega, wheel, Gv, Hv, *track_args,
                          model.has_contact, model.G, tol, qv, vv, av, qt, vt, at, P,
                          out_q, out_v, out_a, out_P, out_zr, *ladder_args, *ws)
            if done != n1:
                raise SolverError(
                    "Newmark step failed (contact iteration did not converge or the state became "
                    "non-finite; try a smaller dt or check the parameters)", float(model.t[done]))
            bar.update(n1 - n0)
    forces = {name: out_F[:, h] for h, name in enumerate(lad.names)}
    return out_q, out_v, out_a, out_P, out_zr, forces


class NewmarkEngine(EngineBase):
    """The registry's Newmark engine (mbs.engines.protocol.Engine): no run options."""
    name = "newmark"

    def run(self, scenario, progress: bool | None = None):
        """The Result of ``scenario`` (histories in SI units; wall time from the model's build)."""
        from ..analysis.results import make_result
        start = time.perf_counter()
        model = build(scenario)
        *histories, forces = solve(model, progress=wants_progress(progress, scenario))
        return make_result(model, self.name, *histories, start, force_corrections=forces)


ENGINE = NewmarkEngine()
