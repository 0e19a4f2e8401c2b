"""N vehicles of the Newmark stepper advanced in one compiled call.

``NewmarkBatch(template, n)`` keeps the states of ``n`` vehicles of one model family (the same
vehicle, track window, dt and run length as the ``template`` NewmarkStepper; seed, speed and
irregularity class may differ) stacked in arrays with a leading axis of length ``n``.
``load(i, stepper)`` copies a NewmarkStepper's current state (typically after a reset and the
settling) and its scenario's excitation into slot i; ``advance(n_steps, c_dampers, lag_s,
force, lag_update)`` then marches every slot ``n_steps`` Newmark steps with (n, 8) damper
coefficients in one call of ``_advance_batch``, a loop over the slots of the single stepper's
own kernel ``newmark_stepper._advance`` on views of the stacked arrays: a slot's arithmetic is
the single stepper's, step for step. The vehicle's matrices and the track's inverse are shared
(they do not depend on the seed, the speed or the irregularity).
"""
from __future__ import annotations

import math

import numba
import numpy as np

from ..physics.track_basis import STEP_KERNEL
from ..util.errors import ParameterError, SolverError
from .newmark_stepper import LAG_UPDATES, N_DAMPERS, N_SENSORS, NewmarkStepper, _advance


@numba.njit(**STEP_KERNEL)
def _advance_batch(n0, n_steps, hold, c_cmd, u_cmd, decay, mean_w, c_state, u_state, c_app, u_app,
                c_ref, dc, ref, active, stale,
                KaM, C0, Wh, a1, M, fg, fu, Fw, S, q_ref,
                Av, Bv, gv, uv, Gv, Hv, Kinv, C, wb, f_load,
                c, t, zv, xi, shifts, unb, omega, wheel, L, mode_scale, inv, S_rail, S_dst,
                has_contact, G, tol, qv, vv, av, qt, vt, at, P,
                out_q, out_v, out_a, out_P, out_zr, out_c, out_u, sensors, msq, done, run,
                ws_t, ws_e, ws_v, ws_4, ws_3, no_w, no_r, no_b, no_1, no_f):
    for i in range(n0.shape[0]):
        if not run[i]:
            done[i] = n0[i]
            continue
        done[i] = _advance(n0[i], n_steps, hold[i], c_cmd[i], u_cmd[i], decay, mean_w,
                           c_state[i], u_state[i], c_app[i], u_app[i], c_ref, dc[i], ref,
                           active, stale[i], KaM, C0, Wh, a1, M, fg, fu, Fw, S, q_ref[i],
                           Av[i], Bv[i], gv[i], uv[i], Gv[i], Hv[i], Kinv[i], C[i], wb[i],
                           f_load[i],
                           c, t, zv[i], xi[i], shifts[i], unb[i], omega[i], wheel, L,
                           mode_scale, inv, S_rail, S_dst, has_contact, G, tol,
                           qv[i], vv[i], av[i], qt[i], vt[i], at[i], P[i],
                           out_q[i], out_v[i], out_a[i], out_P[i], out_zr[i], out_c[i],
                           out_u[i], sensors[i], msq[i], ws_t[0], ws_e[0], ws_v[0], ws_4[0],
                           ws_3[0], no_w, no_r, no_b, no_1, no_f)


# the same loop over threads (a function of its own: numba caches one kernel per function)
@numba.njit(parallel=True, **STEP_KERNEL)
def _advance_batch_parallel(n0, n_steps, hold, c_cmd, u_cmd, decay, mean_w, c_state, u_state, c_app, u_app,
                c_ref, dc, ref, active, stale,
                KaM, C0, Wh, a1, M, fg, fu, Fw, S, q_ref,
                Av, Bv, gv, uv, Gv, Hv, Kinv, C, wb, f_load,
                c, t, zv, xi, shifts, unb, omega, wheel, L, mode_scale, inv, S_rail, S_dst,
                has_contact, G, tol, qv, vv, av, qt, vt, at, P,
                out_q, out_v, out_a, out_P, out_zr, out_c, out_u, sensors, msq, done, run,
                ws_t, ws_e, ws_v, ws_4, ws_3, no_w, no_r, no_b, no_1, no_f):
    for i in numba.prange(n0.shape[0]):
        if not run[i]:
            done[i] = n0[i]
            continue
        done[i] = _advance(n0[i], n_steps, hold[i], c_cmd[i], u_cmd[i], decay, mean_w,
                           c_state[i], u_state[i], c_app[i], u_app[i], c_ref, dc[i], ref,
                           active, stale[i], KaM, C0, Wh, a1, M, fg, fu, Fw, S, q_ref[i],
                           Av[i], Bv[i], gv[i], uv[i], Gv[i], Hv[i], Kinv[i], C[i], wb[i],
                           f_load[i],
                           c, t, zv[i], xi[i], shifts[i], unb[i], omega[i], wheel, L,
                           mode_scale, inv, S_rail, S_dst, has_contact, G, tol,
                           qv[i], vv[i], av[i], qt[i], vt[i], at[i], P[i],
                           out_q[i], out_v[i], out_a[i], out_P[i], out_zr[i], out_c[i],
                           out_u[i], sensors[i], msq[i], ws_t[i], ws_e[i], ws_v[i], ws_4[i],
                           ws_3[i], no_w, no_r, no_b, no_1, no_f)


# per-slot arrays: the stepper attribute each is copied from, with its shape past the slot axis
_STATE = ("qv", "vv", "av", "qt", "vt", "at", "P", "c_state", "u_state", "c_app", "u_app",
          "_Av", "_Bv", "_gv", "_uv", "_Gv", "_Hv", "_Kinv", "_C", "_wb", "_f_load")
_HISTORY = ("out_q", "out_v", "out_a", "out_P", "out_zr", "out_c", "out_u")


class NewmarkBatch:
    """``n`` vehicles of ``template``'s model family stepped together (see the module)."""

    def __init__(self, template: NewmarkStepper, n: int, threads: int = 1):
        if not (isinstance(n, (int, np.integer)) and n >= 1):
            raise ParameterError(f"n (the number of vehicles) must be an integer >= 1, got {n!r}")
        if not (isinstance(threads, (int, np.integer)) and threads >= 1):
            raise ParameterError(f"threads must be an integer >= 1, got {threads!r}")
        self.n, self.threads = int(n), int(threads)
        self.template = tp = template
        self.dt, self.n_total = tp.dt, tp.n_total
        self.scenario_family = _family(tp.scenario)
        m = tp.model
        self._state = {k: np.zeros((n,) + np.shape(getattr(tp, k))) for k in _STATE}
        self._hist = {k: np.zeros((n,) + getattr(tp, k).shape) for k in _HISTORY}
        self.zv = np.zeros((n,) + m.zv.shape)
        self.xi = np.zeros((n,) + m.xi.shape)
        self.shifts = np.zeros((n,) + m.shifts.shape, dtype=np.int64)
        self.unb = np.zeros(n)
        self.omega = np.zeros(n)
        self.q_ref = np.zeros((n, len(m.q_ref)))
        self.steps = np.zeros(n, dtype=np.int64)          # each slot's step reached
        self.stale = np.ones((n, 1), dtype=np.bool_)
        self.dc = np.zeros((n, N_DAMPERS))
        self.hold = np.zeros(n, dtype=np.int64)
        self.sensors = np.zeros((n, N_SENSORS))
        self.msq = np.zeros((n, 4))
        self._done = np.zeros(n, dtype=np.int64)
        # the march's scratch arrays: one per slot for the threads, which run slots at once;
        # the serial loop reuses one, which stays in cache
        self._ws = tuple(np.zeros((n if self.threads > 1 else 1,) + w.shape) for w in tp._ws)
        self._u0 = np.zeros((n, N_DAMPERS))
        self.loaded = np.zeros(n, dtype=bool)
        self._entry = None

    def load(self, i: int, stepper: NewmarkStepper) -> None:
        """Copy ``stepper``'s current state (and its run so far) into slot i."""
        if _family(stepper.scenario) != self.scenario_family:
            raise ParameterError(
                "NewmarkBatch.load: the stepper's scenario must differ from the template's only "
                f"in seed, speed_kmh, irregularity or rotor_speed; got {stepper.scenario}")
        m = stepper.model
        for k in _STATE:
            self._state[k][i] = getattr(stepper, k)
        k1 = stepper.n + 1
        for k in _HISTORY:
            self._hist[k][i, :k1] = getattr(stepper, k)[:k1]
        self.zv[i], self.xi[i], self.shifts[i] = m.zv, m.xi, m.shifts
        self.unb[i], self.omega[i], self.q_ref[i] = m.unbalance, stepper.scenario.omega, m.q_ref
        self.stale[i] = stepper._stale
        self.steps[i] = stepper.n
        self.loaded[i] = True

    @property
    def c_state(self) -> np.ndarray:
        """(n, 8) the lag states of the dampers' coefficients, N s/m."""
        return self._state["c_state"]

    @property
    def u_state(self) -> np.ndarray:
        return self._state["u_state"]

    def history(self, name: str, i: int) -> np.ndarray:
        """Slot i's history ``name`` (one of the stepper's out_q, out_v, out_a, out_P, out_zr,
        out_c, out_u) from t = 0 to its step reached."""
        return self._hist[name][i, :self.steps[i] + 1]

    def advance(self, n_steps: int, c_dampers, lag_s: float = 0.0, force=None,
                lag_update: str = "step", run=None):
        """March every slot ``n_steps`` steps with damper commands ``c_dampers`` (n, 8) N s/m
        (and active forces ``force`` (n, 8) N if given), as NewmarkStepper.advance does for
        one; ``run`` (n,) bool, if given, advances only those slots (the others keep their
        state and outputs). Returns (sensors (n, N_SENSORS), mean_square (n, 3), min_contact_force (n,))."""
        if not self.loaded.all():
            raise RuntimeError(f"slots {np.flatnonzero(~self.loaded).tolist()} were never loaded")
        c_cmd = np.ascontiguousarray(c_dampers, dtype=float).reshape(self.n, N_DAMPERS)
        run = (np.ones(self.n, dtype=np.bool_) if run is None
               else np.ascontiguousarray(run, dtype=np.bool_).reshape(self.n))
        left = self.n_total - int(self.steps[run].max()) if run.any() else self.n_total
        if not 1 <= n_steps <= left:
            raise ParameterError(f"n_steps must be in [1, {left}] (the steps left), got {n_steps}")
        if not (c_cmd.min() >= 0.0 and c_cmd.max() < math.inf):
            raise ParameterError("c_dampers must be finite and >= 0 N s/m")
        if not 0.0 <= lag_s < math.inf:
            raise ParameterError(f"lag_s must be finite and >= 0 s, got {lag_s}")
        if lag_update not in LAG_UPDATES:
            raise ParameterError(f"lag_update must be one of {LAG_UPDATES}, got {lag_update!r}")
        active = force is not None
        u_cmd = (self._u0 if not active
                 else np.ascontiguousarray(force, dtype=float).reshape(self.n, N_DAMPERS))
        hold = 1 if lag_update == "step" else n_steps
        if lag_s > 0:
            decay = math.exp(-hold * self.dt / lag_s)
            mean_w = lag_s / (hold * self.dt) * (1.0 - decay)
        else:
            decay = mean_w = 0.0
        s = self._state
        # as NewmarkStepper.advance: a slot whose commands equal its lag states runs in one block
        still = ((c_cmd == s["c_state"]).all(axis=1) & (u_cmd == s["u_state"]).all(axis=1))
        self.hold[:] = np.where(still | (lag_s == 0), n_steps, hold)
        tp, m, h = self.template, self.template.model, self._hist
        args = (self.steps, n_steps, self.hold, c_cmd, u_cmd, decay, mean_w, s["c_state"],
                s["u_state"], s["c_app"], s["u_app"], tp.c_passive, self.dc, tp._ref, active,
                self.stale, tp.KaM, tp.C0, tp.Wh, tp.a1, tp.M, tp.fg, tp.fu, tp.Fw, tp.S,
                self.q_ref, s["_Av"], s["_Bv"], s["_gv"], s["_uv"], s["_Gv"], s["_Hv"],
                s["_Kinv"], s["_C"], s["_wb"], s["_f_load"], tp.c, m.t, self.zv, self.xi,
                self.shifts, self.unb, self.omega, tp.wheel, *tp._track_args, m.has_contact, m.G,
                tp.tol,
                s["qv"], s["vv"], s["av"], s["qt"], s["vt"], s["at"], s["P"],
                h["out_q"], h["out_v"], h["out_a"], h["out_P"], h["out_zr"], h["out_c"],
                h["out_u"], self.sensors, self.msq, self._done, run, *self._ws, *tp._no_ladder)
        self._call(args)
        target = self.steps + n_steps * run
        bad = np.flatnonzero(self._done != target)
        if bad.size:
            i = int(bad[0])
            self.steps[:] = np.where(self._done == target, target, self._done)
            raise SolverError(f"Newmark step failed in vehicle {i} (contact iteration did not "
                              "converge or the state became non-finite)",
                              float(self._done[i] * self.dt))
        self.steps[:] = target
        return self.sensors, self.msq[:, :3], self.msq[:, 3]

    def _call(self, args):
        """As NewmarkStepper._call: the compiled entry point, past numba's dispatcher."""
        kernel = _advance_batch_parallel if self.threads > 1 else _advance_batch
        if self.threads > 1:
            numba.set_num_threads(min(self.threads, numba.config.NUMBA_NUM_THREADS))
        if self._entry is None:
            kernel(*args)
            sig = tuple(kernel.typeof_pyval(a) for a in args)
            cres = kernel.overloads.get(sig)
            if cres is not None:
                self._entry = cres.entry_point
            return
        self._entry(*args)


def _family(sc):
    """What slots of one batch must share: the scenario without its seed, speed and class."""
    return sc.replace(seed=0, speed_kmh=250.0, irregularity="cn-hsr", rotor_speed=None)
