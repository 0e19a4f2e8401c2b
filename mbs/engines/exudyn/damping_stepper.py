"""The Exudyn engine stepped in chunks with the hanger dampers' coefficients as inputs.

``ExudynDampingStepper(scenario)`` offers what MotorSuspensionControl-v0 uses of
``NewmarkStepper`` (reset, advance, the histories, result) on the Exudyn engine: native items,
exact kinematics, each hanger damper its own ``ObjectConnectorCartesianSpringDamper`` whose
damping ``mbs.SetObjectParameter`` sets before every step to the coefficient applied over it
(the same first-order lag as the Newmark stepper, ``newmark_stepper._lag_block``). Exudyn's
solve is one blocking call, so it runs in a worker thread whose pre-step function waits for
the next chunk's coefficients: ``advance`` hands them over and waits until the chunk's last
step is done. The sensors and mean squares come from the recorded histories through the
Newmark stepper's own ``_chunk_outputs``. Semi-active only (no active forces); a reset builds
a new Exudyn system and stops the previous solve.
"""
from __future__ import annotations

import math
import queue
import threading
import weakref

import numpy as np

from ...util.errors import ParameterError, SolverError
from ..newmark_stepper import (HANGERS, N_DAMPERS, N_SENSORS, Chunk, NewmarkStepper, StepperState,
                               _chunk_outputs, _lag_block)

_STOP = "stop"


class _SolveControl:
    """What the solver thread shares with its stepper: the two queues, the step granted and the
    solve's error. The thread holds this, not the stepper, so that a stepper nobody holds is
    collected and its finalizer stops the solve (a thread waiting on its stepper would keep it,
    and the Exudyn system, alive for ever)."""

    def __init__(self):
        self.cmd, self.done = queue.Queue(), queue.Queue()
        self.granted = 0
        self.error = None


def _stop_solve(ctl: _SolveControl, thread: threading.Thread, system) -> None:
    """Stop a solver thread and release its Exudyn system (once; also as a finalizer)."""
    if thread.is_alive():
        ctl.cmd.put(_STOP)
        thread.join()
    system.release()


class ExudynDampingStepper(StepperState):
    ENGINE = "exudyn"

    def __init__(self, scenario, model=None):
        # the geometry, passive coefficients and built model: those of the Newmark stepper
        self._geo = NewmarkStepper(scenario, model)
        g = self._geo
        self.scenario, self.model, self.dt, self.n_total = g.scenario, g.model, g.dt, g.n_total
        self.c_passive, self.Wh = g.c_passive, g.Wh
        self._zero8 = np.zeros(N_DAMPERS)
        self.out_c = np.empty((self.n_total + 1, N_DAMPERS))
        self.out_u = np.zeros((self.n_total + 1, N_DAMPERS))
        self._sensors, self._msq = np.empty(N_SENSORS), np.empty(4)
        self._system = self._thread = self._finalizer = None
        self.reset()

    # --- the solver thread -------------------------------------------------------------------
    def _stop(self):
        if self._finalizer is not None:
            self._finalizer()              # runs _stop_solve once
        self._system = self._thread = self._finalizer = None

    def reset(self) -> np.ndarray:
        from .system import ExudynSystem
        self._stop()
        self.system = sysm = self._system = ExudynSystem(self.model, "exact")
        names = [f"motor{i}_K{h[1:]}" for i, h in HANGERS]
        objects = [sysm.items[n] for n in names]
        sysm.declare_varied(names, "damping", "the semi-active damper coefficients")
        self.n = 0
        self.c_state = self.c_passive.copy()
        self.c_app = self.c_passive.copy()
        self.u_state = np.zeros(N_DAMPERS)
        self.out_c[0] = self.c_passive
        self._ctl = ctl = _SolveControl()
        inner, step_of, out_c = sysm._pre_step, sysm.build.step_of, self.out_c
        last = {"c": self.c_passive.copy()}

        def pre_step(mbs_, t):
            k = step_of(t)
            if k > ctl.granted:
                ctl.done.put(k - 1)          # the chunk before this step is done
                cmd = ctl.cmd.get()
                if cmd == _STOP:
                    sysm._interrupt = True
                    return inner(mbs_, t)      # False: the solve stops
                ctl.granted = cmd
            c = out_c[k]
            for h in range(N_DAMPERS):
                if c[h] != last["c"][h]:
                    mbs_.SetObjectParameter(objects[h], "damping", [0.0, float(c[h]), 0.0])
                    last["c"][h] = c[h]
            return inner(mbs_, t)

        sysm.mbs.SetPreStepUserFunction(pre_step)
        # the engine's run re-installs its own pre-step function when it ends; during the run
        # the one installed now is used (newton="exudyn" keeps the pre-step function)
        sysm._pre_step = pre_step

        def run():
            try:
                sysm.solve(newton="exudyn", progress=False)
            except KeyboardInterrupt:
                pass
            except Exception as exc:       # handed to the caller of advance
                ctl.error = exc
            finally:
                ctl.done.put(None)

        self._thread = threading.Thread(target=run, daemon=True, name="exudyn-damping")
        self._thread.start()
        self._finalizer = weakref.finalize(self, _stop_solve, ctl, self._thread, sysm)
        got = ctl.done.get()              # the solver reached the first step's pre-step
        if got is None:
            raise SolverError(f"Exudyn solve failed at start: {ctl.error}", 0.0)
        sysm._hist["a"][0] = self.model.initial_vehicle_acceleration()
        self._geo.reset()
        return self._geo.sensors_now()

    def sensors_now(self) -> np.ndarray:
        if self.n == 0:
            return self._geo.sensors_now()
        raise NotImplementedError("sensors_now after the first chunk: use advance's sensors")

    def advance(self, n_steps: int, c_dampers, lag_s: float = 0.0, force=None,
                lag_update: str = "step") -> Chunk:
        """As NewmarkStepper.advance (semi-active: ``force`` must be None)."""
        if force is not None:
            raise ParameterError("the Exudyn damping stepper has no active hanger forces")
        c_cmd = np.ascontiguousarray(c_dampers, dtype=float).reshape(N_DAMPERS)
        if not 1 <= n_steps <= self.steps_left:
            raise ParameterError(f"n_steps must be in [1, {self.steps_left}], got {n_steps}")
        if not (c_cmd.min() >= 0.0 and c_cmd.max() < math.inf):
            raise ParameterError(f"c_dampers must be finite and >= 0 N s/m, got {c_cmd}")
        return self._step_chunk(n_steps, c_cmd, lag_s, self._zero8, False, lag_update == "step")

    def _step_chunk(self, n_steps, c_cmd, lag_s, u_cmd, active, per_step) -> Chunk:
        if active:
            raise ParameterError("the Exudyn damping stepper has no active hanger forces")
        hold = 1 if per_step else n_steps
        if lag_s > 0:
            decay = math.exp(-hold * self.dt / lag_s)
            mean_w = lag_s / (hold * self.dt) * (1.0 - decay)
        else:
            decay = mean_w = 0.0
        if lag_s == 0 or (c_cmd == self.c_state).all():
            hold = n_steps
        n0, end = self.n, self.n + n_steps
        n = n0
        while n < end:                      # the applied coefficient of every step
            n1 = min(end, n + hold)
            _lag_block(c_cmd, self.c_state, self.c_app, decay, mean_w)
            self.out_c[n + 1:n1 + 1] = self.c_app
            n = n1
        self._ctl.cmd.put(end)
        got = self._ctl.done.get()
        if got is None and not (end == self.n_total and self._ctl.error is None):
            raise SolverError(f"Exudyn solve failed: {self._ctl.error}", n0 * self.dt)
        self.n = end
        h = self.system._hist
        _chunk_outputs(n0, end, h["a"], h["P"], h["q"][end], h["v"][end], self.model.q_ref,
                       self._geo.S, self._geo.Fw, self.Wh, self._sensors, self._msq)
        return Chunk(self._sensors.copy(), self._msq[:3].copy(), float(self._msq[3]), end,
                     end * self.dt)

    def histories(self):
        h, k = self.system._hist, self.n + 1
        return h["q"][:k], h["v"][:k], h["a"][:k], h["P"][:k], h["zr"][:k]

    def close(self) -> None:
        self._stop()
