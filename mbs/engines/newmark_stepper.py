"""The Newmark engine stepped in chunks, with the eight hanger dampers' coefficients as inputs.

``NewmarkStepper(scenario)`` builds the coupled model once; ``advance(n_steps, c_dampers)`` then
marches ``n_steps`` Newmark steps (``scenario.dt`` each) of ``mbs.engines.newmark`` with the
dampers Cm1, Cm2 of every motor (``HANGERS``: motor1 km1, motor1 km2, motor2 km1, ...) set to
``c_dampers`` (N s/m) instead of the scenario's, and returns the sensors (``SENSORS``): the
accelerations averaged over the chunk (a boxcar anti-alias filter: sampled at the control rate
the motor's accelerations alias, their content reaching far above 250 Hz; the average times the
chunk's duration is the velocity change), the strokes and stroke velocities at its end.
The damping stays implicit: a coefficient change rebuilds the vehicle's Newmark iteration arrays
(Kv_eff^-1 M, Kv_eff^-1 C, ...; the 18 x 18 vehicle part only, the track's inverse is untouched)
and the step is the engine's own kernel ``_march``, so a constant coefficient equal to the
scenario's reproduces ``newmark.solve`` (to rounding: C is re-summed from its connectors).

An actuator lag ``lag_s`` > 0 makes each coefficient follow its command as a first-order system
(exact decay of the lag state); the coefficient applied over each Newmark step (or, with
``lag_update="chunk"``, over the whole call) is the lagged response's mean over that interval.
``force`` (N, per hanger) adds an active force along each hanger with the same lag (positive:
it lengthens the hanger, i.e. pushes the motor down, z positive down).

The state lives in flat arrays (the vehicle's q, v, a, the track's work-layout state, the
contact forces, the lagged coefficients and forces) and the whole chunk is one compiled call
(``_advance``), so that a kernel over N vehicles can loop over stacked copies of the same
arrays. The histories of the whole run are kept (``result()`` gives the project's Result).
"""
from __future__ import annotations

import math
import time

import numba
import numpy as np

from ..analysis.results import Result, make_result
from ..physics.scenario import Scenario, build
from ..physics.track_basis import FAST, STEP_KERNEL
from ..physics.vehicle import WHEEL_FRAME, frame_point_weights, hanger_frame_points
from ..util.blas import single_thread
from ..util.errors import ParameterError, SolverError
from . import newmark
from .newmark import _matvec

HANGERS = tuple((i, h) for i in range(1, 5) for h in ("km1", "km2"))   # damper order
N_DAMPERS = len(HANGERS)
LAG_UPDATES = ("step", "chunk")
# the sensor vector of ``advance``: name, unit; blocks of 4 (motors) or 8 (hangers)
SENSORS = (tuple((f"motor{i}_z_acc", "m/s2") for i in range(1, 5))
           + tuple((f"motor{i}_pitch_acc", "rad/s2") for i in range(1, 5))
           + tuple((f"frame{WHEEL_FRAME[i - 1]}_motor{i}_{h}_z_acc", "m/s2") for i, h in HANGERS)
           + tuple((f"motor{i}_{h}_stroke", "m") for i, h in HANGERS)
           + tuple((f"motor{i}_{h}_stroke_vel", "m/s") for i, h in HANGERS))
N_SENSORS = len(SENSORS)
# per-chunk mean squares returned in ``Chunk.mean_square``: motor bounce acc (mean over the
# 4 motors), motor pitch acc, frame acc at the 8 hanger points, over the chunk's Newmark steps
MEAN_SQUARES = ("motor_z_acc", "motor_pitch_acc", "frame_hanger_acc")


@numba.njit(cache=True, fastmath=FAST)
def _spd_inverse(A, out, L) -> bool:
    """out = A^-1 for a symmetric positive definite A by its Cholesky factor (L: scratch of A's
    shape), without allocating: about half the time of LAPACK's inverse at the vehicle's size
    (18 x 18). A is left intact. False (out undefined) if A is not positive definite."""
    n = A.shape[0]
    for j in range(n):
        s = A[j, j]
        for k in range(j):
            s -= L[j, k] * L[j, k]
        if not s > 0.0:
            return False
        d = np.sqrt(s)
        L[j, j] = d
        for i in range(j + 1, n):
            s = A[i, j]
            for k in range(j):
                s -= L[i, k] * L[j, k]
            L[i, j] = s / d
    # L^-1 (lower) column by column into out, then A^-1 = L^-T L^-1 (symmetric) back into L
    for j in range(n):
        for i in range(j):
            out[i, j] = 0.0
        out[j, j] = 1.0 / L[j, j]
        for i in range(j + 1, n):
            s = 0.0
            for k in range(j, i):
                s -= L[i, k] * out[k, j]
            out[i, j] = s / L[i, i]
    for i in range(n):
        for j in range(i, n):
            s = 0.0
            for k in range(j, n):
                s += out[k, i] * out[k, j]
            L[i, j] = s
    for i in range(n):
        for j in range(i, n):
            out[i, j] = L[i, j]
            out[j, i] = L[i, j]
    return True


@numba.njit(cache=True, fastmath=FAST)
def _woodbury_inverse(K0inv, Y, P, d, out, wb) -> bool:
    """out = (K0 + Wh^T diag(d) Wh)^-1 from K0inv = K0^-1, Y = K0inv Wh^T (nv, m) and
    P = Wh Y (m, m), by the Woodbury identity: K0inv - Y (I + D P)^-1 D Y^T, D = diag(d).
    d may hold zeros and negative entries (D is never inverted): only the m x m system
    (I + D P) X = D is solved, by Gauss elimination with partial pivoting. wb (nv + 2 m, m):
    scratch. About half the time of refactorising at the vehicle's size (m = 8 hangers,
    nv = 18). False (out undefined) if I + D P is singular or the result is not finite."""
    m = P.shape[0]
    nv = K0inv.shape[0]
    Z, T, X = wb[:nv], wb[nv:nv + m], wb[nv + m:nv + 2 * m]
    for i in range(m):
        for j in range(m):
            T[i, j] = d[i] * P[i, j]
            X[i, j] = 0.0
        T[i, i] += 1.0
        X[i, i] = d[i]
    for k in range(m):
        p = k
        for i in range(k + 1, m):
            if abs(T[i, k]) > abs(T[p, k]):
                p = i
        if not abs(T[p, k]) > 0.0:
            return False
        if p != k:
            for j in range(m):
                T[k, j], T[p, j] = T[p, j], T[k, j]
                X[k, j], X[p, j] = X[p, j], X[k, j]
        inv_p = 1.0 / T[k, k]
        for i in range(k + 1, m):
            f = T[i, k] * inv_p
            if f != 0.0:
                for j in range(k, m):
                    T[i, j] -= f * T[k, j]
                for j in range(m):
                    X[i, j] -= f * X[k, j]
    for k in range(m - 1, -1, -1):
        for j in range(m):
            s = X[k, j]
            for i in range(k + 1, m):
                s -= T[k, i] * X[i, j]
            X[k, j] = s / T[k, k]
    # Z = Y X, then out = K0inv - Z Y^T (symmetric: the upper triangle, mirrored)
    for i in range(nv):
        for j in range(m):
            Z[i, j] = 0.0
        for k in range(m):
            yik = Y[i, k]
            for j in range(m):
                Z[i, j] += yik * X[k, j]
    ok = True
    for i in range(nv):
        for j in range(i, nv):
            s = K0inv[i, j]
            for k in range(m):
                s -= Z[i, k] * Y[j, k]
            out[i, j] = s
            out[j, i] = s
            if not abs(s) < np.inf:
                ok = False
    return ok


@numba.njit(cache=True, fastmath=FAST)
def _rebuild(KaM, C0, Wh, c, a1, M, f_load, fu, wheel, ref, Av, Bv, gv, uv, Gv, Hv, Kinv, C,
             wb):
    """The vehicle's Newmark iteration arrays for hanger damping c (8,): C = C0 + Wh^T diag(c) Wh
    (C0: the scenario's C, c: the change from the scenario's coefficients, so that c = 0 gives
    its C bit for bit),
    Kinv = (K + a0 M + a1 C)^-1, Av = Kinv M, Bv = Kinv C, gv = Kinv f_load, uv = Kinv fu,
    Gv = Kinv W^T, Hv = W Gv (W picks the wheel coordinates ``wheel``). In place. Kinv is the
    scenario's inverse ref[2] updated for the rank-8 change a1 Wh^T diag(c) Wh (Woodbury, with
    ref[7] = ref[2] Wh^T, ref[8] = Wh ref[7]; wb: its scratch): about half the time of
    refactorising, and as exact over the env's range (c_min..c_max: Kinv, Av, Bv within 1e-15
    of a fresh inverse's, relative to their largest entry, as the Cholesky's); far outside it
    (0 and 1e7 N s/m mixed) within 1e-14 (Bv 4e-13), where I + D P's condition grows. Falls
    back to a Cholesky refactorisation if that 8 x 8 system is singular. Returns False if that
    fails too (K + a0 M + a1 C not numerically positive definite: the caller reports the step
    as failed; it runs without numba's runtime, so there is no LAPACK fallback)."""
    nv = KaM.shape[0]
    for i in range(nv):
        for j in range(nv):
            C[i, j] = C0[i, j]
    # each hanger row has a few non-zero entries (the motor's and the frame's coordinates)
    for h in range(Wh.shape[0]):
        for i in range(nv):
            wi = Wh[h, i]
            if wi != 0.0:
                for j in range(nv):
                    if Wh[h, j] != 0.0:
                        C[i, j] += c[h] * wi * Wh[h, j]
    d = gv                                   # scratch until gv is computed below
    for h in range(Wh.shape[0]):
        d[h] = a1 * c[h]
    if not _woodbury_inverse(ref[2], ref[7], ref[8], d[:Wh.shape[0]], Kinv, wb):
        A = Av                               # Av, Bv: scratch until they are computed below
        for i in range(nv):
            for j in range(nv):
                A[i, j] = KaM[i, j] + a1 * C[i, j]
        if not _spd_inverse(A, Kinv, Bv):
            return False                     # K + a0 M + a1 C is not numerically SPD
    # M is diagonal (masses and inertias, checked at construction); C is sparse
    for i in range(nv):
        for j in range(nv):
            Av[i, j] = Kinv[i, j] * M[j, j]
            Bv[i, j] = 0.0
    for k in range(nv):
        for j in range(nv):
            ckj = C[k, j]
            if ckj != 0.0:
                for i in range(nv):
                    Bv[i, j] += Kinv[i, k] * ckj
    for i in range(nv):
        g = 0.0
        u = 0.0
        for j in range(nv):
            g += Kinv[i, j] * f_load[j]
            u += Kinv[i, j] * fu[j]
        gv[i] = g
        uv[i] = u
    for w in range(wheel.shape[0]):
        for i in range(nv):
            Gv[i, w] = Kinv[i, wheel[w]]
    for w in range(wheel.shape[0]):
        for v in range(wheel.shape[0]):
            Hv[w, v] = Gv[wheel[w], v]
    return True


@numba.njit(**STEP_KERNEL)
def _advance(n0, n_steps, hold, c_cmd, u_cmd, decay, mean_w, c_state, u_state, c_app, u_app,
             c_ref, dc, ref, active, stale,
             KaM, C0, Wh, a1, M, fg, fu, Fw, S, q_ref,
             Av, Bv, gv, uv, Gv, Hv, Kinv, C, wb, f_load,
             c, t, zv, xi, shifts, unb, omega, wheel, L, mode_scale, inv, S_rail, S_dst,
             has_contact, G, tol, qv, vv, av, qt, vt, at, P,
             out_q, out_v, out_a, out_P, out_zr, out_c, out_u, sensors, msq,
             ws_t, ws_e, ws_v, ws_4, ws_3, no_w, no_r, no_b, no_1, no_f):
    """March n_steps Newmark steps from step n0 with the hanger dampers commanded to c_cmd (8,)
    and the active forces to u_cmd (8,) (used if ``active``). The lag: per block of ``hold``
    steps the lag states c_state, u_state decay towards the command by ``decay`` = exp(-hold
    dt / lag) (0: no lag), and the values applied over the block (c_app, u_app) are the lagged
    response's mean over it, command + (state at the block's start - command) * ``mean_w``
    (mean_w = lag / (hold dt) (1 - decay)). ``stale`` (1,) says the iteration arrays do not
    match c_app. Fills ``sensors`` (the SENSORS vector at the last step) and ``msq``
    (MEAN_SQUARES over the steps; msq[3]: the smallest contact force seen). Returns the step
    reached (n0 + n_steps on success). wb: the rebuild's scratch (_rebuild). ws_*: the
    march's scratch arrays (newmark.workspace), kept by the caller; no_*: the (empty)
    rubber-ladder arrays of the march, as the stepper's hangers are viscous (mount_model
    "viscous")."""
    nh = c_state.shape[0]
    nv = qv.shape[0]
    end = n0 + n_steps
    n = n0
    while n < end:
        n1 = min(end, n + hold)
        changed = _lag_block(c_cmd, c_state, c_app, decay, mean_w) or stale[0]
        if active:
            _lag_block(u_cmd, u_state, u_app, decay, mean_w)
        if active:
            for i in range(nv):
                acc = fg[i]
                for h in range(nh):
                    acc -= Wh[h, i] * u_app[h]     # the force lengthening hanger h: -Wh^T u
                f_load[i] = acc
        if changed:
            at_ref = True
            for h in range(nh):
                dc[h] = c_app[h] - c_ref[h]
                if dc[h] != 0.0:
                    at_ref = False
            if at_ref:
                # the scenario's own coefficients: newmark.solve's arrays, bit for bit
                for i in range(nv):
                    for j in range(nv):
                        Av[i, j] = ref[0][i, j]
                        Bv[i, j] = ref[1][i, j]
                        Kinv[i, j] = ref[2][i, j]
                    for w in range(Gv.shape[1]):
                        Gv[i, w] = ref[3][i, w]
                    gv[i] = ref[5][i, 0]
                    uv[i] = ref[6][i, 0]
                for w in range(Hv.shape[0]):
                    for v in range(Hv.shape[1]):
                        Hv[w, v] = ref[4][w, v]
                if active:
                    _matvec(Kinv, f_load, gv)
            else:
                if not _rebuild(KaM, C0, Wh, dc, a1, M, f_load, fu, wheel, ref, Av, Bv, gv, uv,
                                Gv, Hv, Kinv, C, wb):
                    return n
            stale[0] = False
        elif active:
            _matvec(Kinv, f_load, gv)
        done = newmark._march(n, n1, c, t, zv, xi, shifts, Av, Bv, gv, uv, unb, omega,
                              wheel, Gv, Hv, L, mode_scale, inv, S_rail, S_dst, has_contact, G,
                              tol, qv, vv, av, qt, vt, at, P, out_q, out_v, out_a, out_P, out_zr,
                              no_w, no_r, no_b, no_b, no_1, no_1, no_b, no_1, no_f,
                              ws_t, ws_e, ws_v, ws_4, ws_3)
        if done != n1:
            return done
        for k in range(n + 1, n1 + 1):
            for h in range(nh):
                out_c[k, h] = c_app[h]
                out_u[k, h] = u_app[h]
        n = n1
    _chunk_outputs(n0, end, out_a, out_P, qv, vv, q_ref, S, Fw, Wh, sensors, msq)
    return end


@numba.njit(cache=True, fastmath=FAST)
def _lag_block(cmd, state, applied, decay, mean_w):
    """One block of the first-order lag, in place: ``applied`` = the lagged response's mean
    over the block, command + (state at its start - command) mean_w; ``state`` decays towards
    the command by ``decay``. Returns whether ``applied`` changed."""
    changed = False
    for h in range(cmd.shape[0]):
        new = cmd[h] + (state[h] - cmd[h]) * mean_w
        if new != applied[h]:
            changed = True
        applied[h] = new
        state[h] = cmd[h] + (state[h] - cmd[h]) * decay
    return changed


@numba.njit(cache=True, fastmath=FAST)
def _chunk_outputs(n0, end, out_a, out_P, qv, vv, q_ref, S, Fw, Wh, sensors, msq):
    """The chunk of steps n0 + 1 .. end: ``msq`` (MEAN_SQUARES over its steps, msq[3] the
    smallest contact force) and ``sensors`` (SENSORS) from the histories and the state at its
    end (qv, vv)."""
    nh = Wh.shape[0]
    nv = qv.shape[0]
    nm = S.shape[0]
    n_steps = end - n0
    for k in range(3):
        msq[k] = 0.0
    msq[3] = np.inf
    for k in range(2 * nm + nh):
        sensors[k] = 0.0
    # one pass over the step ends n0 .. end, each frame acceleration Fw a computed once: the
    # mean squares over the steps n0 + 1 .. end; the sensors' accelerations as means over
    # the chunk (the trapezoidal mean of the step ends: times the chunk's duration it is the
    # velocity change, gamma = 1/2), a boxcar anti-alias filter
    for k in range(n0, end + 1):
        a = out_a[k]
        w = (0.5 if k == n0 or k == end else 1.0) / n_steps
        inner = k > n0
        for m in range(nm):
            az = a[S[m, 0]]
            ab = a[S[m, 1]]
            sensors[m] += w * az
            sensors[nm + m] += w * ab
            if inner:
                msq[0] += az * az / nm
                msq[1] += ab * ab / nm
        for h in range(nh):
            fa = 0.0
            for i in range(nv):
                fa += Fw[h, i] * a[i]
            sensors[2 * nm + h] += w * fa
            if inner:
                msq[2] += fa * fa / nh
        if inner:
            for wh in range(4):
                msq[3] = min(msq[3], out_P[k, wh])
    for k in range(3):
        msq[k] /= n_steps
    # strokes and stroke velocities at the last step
    for h in range(nh):
        st = 0.0
        sv = 0.0
        for i in range(nv):
            st += Wh[h, i] * (qv[i] - q_ref[i])
            sv += Wh[h, i] * vv[i]
        sensors[2 * nm + nh + h] = st
        sensors[2 * nm + 2 * nh + h] = sv


class Chunk:
    """What ``advance`` returns: ``sensors`` (N_SENSORS,) of the chunk (SENSORS: accelerations
    averaged over it, strokes at its last step),
    ``mean_square`` (3,) of MEAN_SQUARES over its steps, ``min_contact_force`` (N, the smallest
    of the four wheels' over the chunk: 0 means contact loss), ``step`` reached, ``t`` (s)."""
    __slots__ = ("sensors", "mean_square", "min_contact_force", "step", "t")

    def __init__(self, sensors, mean_square, min_contact_force, step, t):
        self.sensors, self.mean_square = sensors, mean_square
        self.min_contact_force, self.step, self.t = min_contact_force, step, t


class StepperState:
    """What a stepper's state says of itself (NewmarkStepper and the Exudyn damping stepper):
    step ``n`` of ``n_total`` at ``dt``, the applied coefficients ``out_c`` and forces ``out_u``."""

    @property
    def t(self) -> float:
        return self.n * self.dt

    @property
    def steps_left(self) -> int:
        return self.n_total - self.n

    def damping_history(self) -> np.ndarray:
        """(steps + 1, 8) the hanger dampers' coefficients (N s/m) applied over the step ending at each
        step (row 0: the initial ones), so far."""
        return self.out_c[:self.n + 1]

    def force_history(self) -> np.ndarray:
        """(steps + 1, 8) the active hanger forces (lagged), N, per step so far."""
        return self.out_u[:self.n + 1]

    def result(self, start: float | None = None) -> Result:
        """The Result of the run so far (engine ``ENGINE``), as ``simulate`` gives it: from t = 0
        to the step reached; the whole run when it is complete. It holds copies of the
        histories, which the next episode after a reset overwrites."""
        import copy
        model = self.model
        if self.n < self.n_total:
            k = self.n + 1
            model = copy.copy(model)
            model.t, model.zv = model.t[:k], model.zv[:k]
            model.scenario = self.scenario.replace(duration=self.n * self.dt)
        return make_result(model, self.ENGINE, *[x.copy() for x in self.histories()],
                           start if start is not None else time.perf_counter())


class NewmarkStepper(StepperState):
    """The Newmark engine for one Scenario, advanced in chunks with the hanger dampers'
    coefficients (and optionally active hanger forces) as inputs. ``scenario.duration`` fixes
    the run's length (the excitation is precomputed); ``scenario.motor`` must be "elastic"
    (the lumped motor has no hangers).

        st = NewmarkStepper(Scenario(duration=2.5, seed=3))
        st.reset()
        chunk = st.advance(4, np.full(8, 2e3))        # 2 ms with every damper at 2 kN s/m
        res = st.result()                            # the Result from t = 0 to the step reached
    """

    ENGINE = "newmark"

    def __init__(self, scenario: Scenario, model=None):
        if scenario.motor != "elastic":
            raise ParameterError(f"the stepper needs the hanger dampers: motor must be 'elastic', "
                                 f"got {scenario.motor!r}")
        if scenario.mount_model != "viscous":
            raise ParameterError("the stepper's dampers take the place of viscous hangers: "
                                 "mount_model must be 'viscous' (a hysteretic hanger's ladder "
                                 f"state is not stepped), got {scenario.mount_model!r}")
        self.scenario = sc = scenario
        if model is None:
            # as simulate() builds it: BLAS on one thread gives the same rounding
            with single_thread():
                model = build(scenario)
        self.model = model
        veh, trk = model.vehicle, model.track
        self.dt = sc.dt
        self.c = newmark.newmark_constants(sc.dt, sc.newmark_beta, sc.newmark_gamma)
        a0, a1 = self.c[0], self.c[1]
        nv = veh.n
        cons = {(con.kind, con.index): con for con in veh.connectors}
        hangers = [cons[(h, i)] for i, h in HANGERS]
        self.Wh = np.ascontiguousarray([con.w for con in hangers])        # (8, nv) elongations
        self.c_passive = np.array([con.c for con in hangers])             # N s/m
        self.C0 = np.ascontiguousarray(veh.C)          # with the scenario's dampers c_passive
        self.KaM = np.ascontiguousarray(veh.K + a0 * veh.M)
        self.a1 = a1
        self.M = np.ascontiguousarray(veh.M)
        if np.count_nonzero(self.M - np.diag(np.diag(self.M))):
            raise ValueError("the stepper expects a diagonal vehicle mass matrix")
        self.fg = np.ascontiguousarray(veh.f_gravity, dtype=float)
        self.fu = np.ascontiguousarray(veh.f_unbalance, dtype=float)
        W = veh.wheel
        # newmark.solve's arrays for the scenario's own dampers, computed as it does (numpy):
        # the rebuilt ones differ by rounding, which the accelerations (a0 (x - q) with
        # q ~ 0.6 m of static sag) turn into ~1e-9 m/s2 of noise
        Kv_inv = np.linalg.inv(veh.K + a0 * veh.M + a1 * veh.C)
        Gv = Kv_inv @ np.ascontiguousarray(W).T
        # (the last two: Y = Kv_inv Wh^T and Wh Y, the rebuild's Woodbury update from them)
        Y = np.ascontiguousarray(Kv_inv @ self.Wh.T)
        self._ref = (np.ascontiguousarray(Kv_inv @ veh.M), np.ascontiguousarray(Kv_inv @ veh.C),
                     Kv_inv, np.ascontiguousarray(Gv), np.ascontiguousarray(W @ Gv),
                     (Kv_inv @ veh.f_gravity)[:, None],
                     (Kv_inv @ veh.f_unbalance.astype(float))[:, None],
                     Y, np.ascontiguousarray(self.Wh @ Y))
        self.wheel = np.array([int(np.argmax(row)) for row in W], dtype=np.int64)
        if model.has_contact and not np.array_equal(W, np.eye(nv)[self.wheel]):
            raise ValueError("the Newmark engine expects each contact on one wheelset coordinate")
        names = veh.names
        # T maps q to the full coordinates; elastic: T = I, so q indexes the full coordinates
        self.S = np.array([[names.index(f"zm{i}"), names.index(f"bm{i}")] for i in range(1, 5)],
                          dtype=np.int64)
        p = sc.params
        points = hanger_frame_points(p)
        self.Fw = np.ascontiguousarray(
            [frame_point_weights(*points[f"frame{WHEEL_FRAME[i - 1]}_motor{i}_{h}"], veh.coords) @ veh.T
             for i, h in HANGERS])
        if trk is not None:
            b = trk.basis
            self._inv = b.inverse(a0, a1)
            self._track_args = (trk.L, trk.mode_scale, self._inv, b.S_rail, b.S_dst)
        else:
            self._inv = newmark._empty_inverse()
            self._track_args = (1.0, 0.0, self._inv, np.zeros((0, 0)), np.zeros((0, 0)))
        self.tol = 1e-9 * model.G * model.P0 ** (2 / 3)
        n = sc.steps
        self.n_total = n
        self.out_q = np.empty((n + 1, nv)); self.out_v = np.empty((n + 1, nv))
        self.out_a = np.empty((n + 1, nv)); self.out_P = np.empty((n + 1, 4))
        self.out_zr = np.zeros((n + 1, 4))
        self.out_c = np.empty((n + 1, N_DAMPERS)); self.out_u = np.zeros((n + 1, N_DAMPERS))
        # vehicle iteration arrays, rebuilt in place on a damping change
        self._Av = np.empty((nv, nv)); self._Bv = np.empty((nv, nv)); self._Kinv = np.empty((nv, nv))
        self._C = np.empty((nv, nv)); self._gv = np.empty(nv); self._uv = np.empty(nv)
        self._wb = np.empty((nv + 2 * N_DAMPERS, N_DAMPERS))     # the rebuild's scratch
        self._Gv = np.empty((nv, 4)); self._Hv = np.empty((4, 4)); self._f_load = self.fg.copy()
        self._sensors = np.empty(N_SENSORS); self._msq = np.empty(4)
        self._zero8 = np.zeros(N_DAMPERS); self._dc = np.zeros(N_DAMPERS)
        nt = trk.basis.n_work if trk is not None else 0
        self._ws = newmark.workspace(nv, nt, self._inv.tau.shape[0])
        self._no_ladder = (np.zeros((0, nv)), np.zeros((nv, 0)), np.zeros((0, 0)), np.zeros(0),
                           np.zeros((n + 1, 0)))
        self._entry = None
        self._lag_weights = {}
        self.reset()

    def reset(self) -> np.ndarray:
        """Back to t = 0 (static equilibrium at rest, the scenario's dampers); returns the sensors."""
        model, trk = self.model, self.model.track
        self.qv, self.vv = model.q0.copy(), np.zeros(self.model.vehicle.n)
        self.av = model.initial_vehicle_acceleration()
        self.P = model.P_init.copy()
        if trk is not None:
            b = trk.basis
            self.qt = b.pack(b.to_structured(model.u0))
            f_t = np.zeros(trk.n)
            f_t[:trk.NM] = model.rail_modes(0).T @ model.P_init
            self.at = b.pack(b.to_structured((f_t - trk.K @ model.u0) / np.diag(trk.M)))
        else:
            self.qt, self.at = np.zeros(0), np.zeros(0)
        self.vt = np.zeros_like(self.qt)
        self.c_state = self.c_passive.copy()      # the lag's states
        self.u_state = np.zeros(N_DAMPERS)
        self.c_app = self.c_passive.copy()        # the values applied over the last block
        self.u_app = np.zeros(N_DAMPERS)
        self._stale = np.array([True])
        self._f_load[:] = self.fg
        self.n = 0
        self.out_q[0], self.out_v[0], self.out_a[0], self.out_P[0] = self.qv, self.vv, self.av, self.P
        self.out_c[0], self.out_u[0] = self.c_state, self.u_state
        self._static_args()
        if trk is not None:
            self.out_zr[0] = model.rail_modes(0) @ model.u0[:trk.NM]
        return self.sensors_now()

    def sensors_now(self) -> np.ndarray:
        """The SENSORS vector of the current state."""
        s = np.empty(N_SENSORS)
        nm = 4
        s[:nm] = self.av[self.S[:, 0]]
        s[nm:2 * nm] = self.av[self.S[:, 1]]
        s[8:16] = self.Fw @ self.av
        s[16:24] = self.Wh @ (self.qv - self.model.q_ref)
        s[24:32] = self.Wh @ self.vv
        return s

    def advance(self, n_steps: int, c_dampers, lag_s: float = 0.0, force=None,
                lag_update: str = "step") -> Chunk:
        """March ``n_steps`` Newmark steps with the hanger dampers commanded to ``c_dampers``
        (N s/m, shape (8,) in HANGERS order, or (4, 2) per motor [Cm1, Cm2]), lagged by
        ``lag_s`` (s, first order; 0: applied at once) and, if ``force`` (N, same shape) is
        given, active hanger forces with the same lag. ``lag_update="step"`` updates the
        lagged values every Newmark step, ``"chunk"`` once per call (held at the lag's mean
        over the chunk: one kernel call, faster). Raises SolverError naming the time reached
        if a step fails."""
        c_cmd = np.ascontiguousarray(c_dampers, dtype=float).reshape(N_DAMPERS)
        if not 1 <= n_steps <= self.steps_left:
            raise ParameterError(f"n_steps must be in [1, {self.steps_left}] (the steps left of "
                                 f"the {self.scenario.duration:g} s run), got {n_steps}")
        if not (c_cmd.min() >= 0.0 and c_cmd.max() < math.inf):     # NaN fails both
            raise ParameterError(f"c_dampers must be finite and >= 0 N s/m, got {c_cmd}")
        if not 0.0 <= lag_s < math.inf:
            raise ParameterError(f"lag_s must be finite and >= 0 s, got {lag_s}")
        active = force is not None
        u_cmd = (self._zero8 if not active
                 else np.ascontiguousarray(force, dtype=float).reshape(N_DAMPERS))
        if lag_update not in LAG_UPDATES:
            raise ParameterError(f"lag_update must be one of {LAG_UPDATES}, got {lag_update!r}")
        return self._step_chunk(n_steps, c_cmd, lag_s, u_cmd, active, lag_update == "step")

    def _step_chunk(self, n_steps, c_cmd, lag_s, u_cmd, active, per_step) -> Chunk:
        """advance() past its argument checks (c_cmd, u_cmd: float (8,) arrays; the callers
        have checked them): the env's step calls it directly."""
        hold = 1 if per_step else n_steps
        key = (lag_s, hold)
        lag = self._lag_weights.get(key)
        if lag is None:
            if lag_s > 0:
                decay = math.exp(-hold * self.dt / lag_s)
                lag = (decay, lag_s / (hold * self.dt) * (1.0 - decay))
            else:
                lag = (0.0, 0.0)
            self._lag_weights[key] = lag
        if lag_s == 0 or ((c_cmd == self.c_state).all() and (u_cmd == self.u_state).all()):
            hold = n_steps          # nothing moves within the chunk: one kernel call
        # the arguments that stay put between resets are prebuilt (_static_args)
        args = ((self.n, n_steps, hold, c_cmd, u_cmd) + lag + self._args_mid + (active,)
                + self._args_tail)
        done = self._call(args)
        if done != self.n + n_steps:
            self.n = done
            raise SolverError(
                "Newmark step failed (contact iteration did not converge or the state became "
                "non-finite; try a smaller dt or check the damping)", float(self.model.t[done]))
        self.n = done
        return Chunk(self._sensors.copy(), self._msq[:3].copy(), float(self._msq[3]), done,
                     done * self.dt)

    def _static_args(self) -> None:
        """The kernel's arguments that only a reset changes (the state arrays are replaced
        there), as two tuples around ``active``."""
        m = self.model
        self._args_mid = (self.c_state, self.u_state, self.c_app, self.u_app, self.c_passive,
                          self._dc, self._ref)
        self._args_tail = (self._stale, self.KaM, self.C0, self.Wh, self.a1,
                           self.M, self.fg, self.fu, self.Fw, self.S, m.q_ref,
                           self._Av, self._Bv, self._gv, self._uv, self._Gv, self._Hv, self._Kinv,
                           self._C, self._wb, self._f_load,
                           self.c, m.t, m.zv, m.xi, m.shifts, m.unbalance, self.scenario.omega,
                           self.wheel, *self._track_args, m.has_contact, m.G, self.tol,
                           self.qv, self.vv, self.av, self.qt, self.vt, self.at, self.P,
                           self.out_q, self.out_v, self.out_a, self.out_P, self.out_zr,
                           self.out_c, self.out_u, self._sensors, self._msq, *self._ws,
                           *self._no_ladder)

    def _call(self, args):
        """_advance(*args). The first call goes through numba's dispatcher (compiling or loading
        the kernel); later ones call the compiled entry point of the same argument types
        directly, which skips the dispatcher's type resolution of the ~70 arguments (the
        track's inverse alone, a named tuple of 15 arrays, costs ~5 us a call)."""
        if self._entry is None:
            done = _advance(*args)
            sig = tuple(_advance.typeof_pyval(a) for a in args)
            cres = _advance.overloads.get(sig)
            if cres is not None:
                self._entry = cres.entry_point
            return done
        return self._entry(*args)

    def histories(self):
        """(q, qd, qdd, P, zr) from t = 0 to the step reached, as ``newmark.solve`` returns them."""
        k = self.n + 1
        return (self.out_q[:k], self.out_v[:k], self.out_a[:k], self.out_P[:k], self.out_zr[:k])


