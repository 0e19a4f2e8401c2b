"""Classical controllers of the hanger dampers for MotorSuspensionControl-v0 (semi-active).

Each is an object with ``reset(env)`` (env: the unwrapped MotorSuspensionControlEnv, read for
its geometry, control step and damper range) and ``__call__(obs) -> action``; ``run_episode``
runs one on an episode. Sign conventions are the model's: z positive down; a damper's stroke s
is its elongation, frame point minus motor point, so its force on the motor is +c ds/dt and
on the frame -c ds/dt.

* ``Constant(c)``: every damper held at c (N s/m): the passive designs (Table 1's 100 N s/m
  needs ``c_min`` at or below it; the MR damper switched off is ``Constant(env.c_min)``).
* ``Skyhook("on-off" | "continuous")``: the force -c_sky v_m a damper between the motor and
  the sky would give, v_m the absolute velocity of the motor's hanger point; on-off: c_max
  when the damper can push that way (v_m ds/dt < 0), else c_min; continuous: the
  coefficient that gives -c_sky v_m, clipped to [c_min, c_max] (c_min when it cannot).
* ``Groundhook``: the same for the frame point's velocity v_f (the "ground" of the motor):
  on when v_f ds/dt > 0.
* ``Hybrid(alpha)``: c = c_min + (c_max - c_min) (alpha [skyhook on] + (1 - alpha)
  [groundhook on]).
* ``ClippedLQR(rho)``: an LQR force law per motor on the env's own cost, clipped to what the
  semi-active damper can give; its design model is cut from the linear vehicle
  (``envs.motor_lqr``).

The absolute velocities come from the observed accelerations (motor bounce and pitch, frame
at the hanger) integrated with a leak of time constant ``leak_s`` (default 0.5 s: a high-pass
at 0.3 Hz, which removes the integrator's drift and the unknown initial velocity; the motor's
modes lie above 10 Hz).
"""
from __future__ import annotations

import math

import numpy as np

from mbs.engines.newmark_stepper import HANGERS, N_DAMPERS
from mbs.physics.vehicle import connectors

from .motor_lqr import lqr_gains, motor_models


def hanger_offsets(params) -> np.ndarray:
    """(8,) each damper's motor point ahead of its motor's centre (m), HANGERS order: the motor
    end of the vehicle's hanger connectors (the end beam hanger's at s L1, the crossbeam one's
    at -s L2; s = +1 motors 1, 3; -1 motors 2, 4)."""
    ends = {(c.kind, c.index): c.ends[1] for c in connectors(params)}
    return np.array([ends[(h, i)][1] for i, h in HANGERS])


class Controller:
    """Base: keeps the env's damper range and the leaky integrators of the velocities."""
    name = "controller"

    def reset(self, env) -> None:
        self.env = env
        self.c_min, self.c_max = env.c_min, env.c_max
        self.h = env.control_dt
        self.x = hanger_offsets(env.params)
        self.motor = np.repeat(np.arange(4), 2)        # the motor of each damper
        self.v_m = np.zeros(N_DAMPERS)
        self.v_f = np.zeros(N_DAMPERS)
        self.leak = math.exp(-self.h / getattr(self, "leak_s", 0.5))

    def velocities(self, obs):
        """(v_m, v_f, ds/dt): the motor's and the frame's hanger-point velocities (integrated)
        and the stroke velocities (observed), m/s."""
        obs = np.asarray(obs, dtype=float)
        a_m = obs[0:4][self.motor] - self.x * obs[4:8][self.motor]   # a point moves z - x beta
        a_f = obs[8:16]
        self.v_m = self.leak * self.v_m + self.h * a_m
        self.v_f = self.leak * self.v_f + self.h * a_f
        return self.v_m, self.v_f, obs[24:32]

    def action(self, c) -> np.ndarray:
        return np.clip(self.env.action_of(c), -1.0, 1.0).astype(np.float32)

    def __call__(self, obs) -> np.ndarray:
        raise NotImplementedError


class Constant(Controller):
    def __init__(self, c: float | None = None, name: str | None = None):
        self.c = c
        self.name = name or (f"constant {c:g} N s/m" if c is not None else "c_min")

    def __call__(self, obs):
        c = self.c if self.c is not None else self.c_min
        return self.env.action_of(np.full(N_DAMPERS, c)).astype(np.float32)


class Skyhook(Controller):
    def __init__(self, mode: str = "on-off", c_sky: float | None = None, leak_s: float = 0.5):
        if mode not in ("on-off", "continuous"):
            raise ValueError(f"mode must be 'on-off' or 'continuous', got {mode!r}")
        self.mode, self.c_sky, self.leak_s = mode, c_sky, leak_s
        self.name = f"skyhook {mode}"

    def __call__(self, obs):
        v_m, _, sd = self.velocities(obs)
        can = v_m * sd < 0
        if self.mode == "on-off":
            c = np.where(can, self.c_max, self.c_min)
        else:
            c_sky = self.c_sky if self.c_sky is not None else self.c_max
            with np.errstate(divide="ignore", invalid="ignore"):
                want = np.where(can, -c_sky * v_m / np.where(sd == 0, np.inf, sd), self.c_min)
            c = np.clip(want, self.c_min, self.c_max)
        return self.action(c)


class Groundhook(Controller):
    name = "groundhook on-off"

    def __init__(self, leak_s: float = 0.5):
        self.leak_s = leak_s

    def __call__(self, obs):
        _, v_f, sd = self.velocities(obs)
        return self.action(np.where(v_f * sd > 0, self.c_max, self.c_min))


class Hybrid(Controller):
    def __init__(self, alpha: float = 0.5, leak_s: float = 0.5):
        if not 0.0 <= alpha <= 1.0:
            raise ValueError(f"alpha must be in [0, 1], got {alpha}")
        self.alpha, self.leak_s = alpha, leak_s
        self.name = f"hybrid alpha={alpha:g}"

    def __call__(self, obs):
        v_m, v_f, sd = self.velocities(obs)
        on = self.alpha * (v_m * sd < 0) + (1 - self.alpha) * (v_f * sd > 0)
        return self.action(self.c_min + (self.c_max - self.c_min) * on)


def run_episode(env, controller, seed: int, options: dict | None = None) -> dict:
    """One episode of ``controller`` on ``env`` (a MotorSuspensionControl-v0, wrapped or not):
    {"cost": mean cost per step (the ratio to the passive Table 1 episode), "cost_motion":
    without the action-rate term, "contact_loss": steps with a wheel off, "steps"}."""
    u = env.unwrapped
    obs, _ = env.reset(seed=seed, options=options)
    controller.reset(u)
    costs, motion, lost, done = [], [], 0, False
    while not done:
        obs, r, term, trunc, info = env.step(controller(obs))
        costs.append(-r)
        motion.append(info["cost_motion"])
        lost += bool(info["contact_loss"])
        done = term or trunc
    return {"cost": float(np.mean(costs)), "cost_motion": float(np.mean(motion)),
            "contact_loss": lost, "steps": len(costs)}


class ClippedLQR(Controller):
    """Clipped-optimal control: an LQR force law per motor, realised by the semi-active damper
    where it can (c = u / (ds/dt) clipped to [c_min, c_max] when u ds/dt > 0, else c_min).

    The design model is each motor's equations cut from the linear vehicle of the episode's
    parameters (``envs.motor_lqr``): states x = (s1, s2, zm_dot, bm_dot) (the strokes, the
    motor's absolute bounce and pitch velocities), inputs u = the two hanger damper forces,
    the rest of the vehicle a disturbance. The cost is the env's: the motor's bounce and pitch
    accelerations, each weighted as in the env and over its passive Table 1 mean square
    (``env.normalisation``), plus ``rho`` u^2 / (Mm g)^2 per force. The strokes are observed;
    the velocities are the integrated accelerations of ``Controller``, the motor's from its two
    hanger points'.
    """

    def __init__(self, rho: float = 1e-3, leak_s: float = 0.5):
        self.rho, self.leak_s = rho, leak_s
        self.name = f"clipped LQR rho={rho:g}"

    def reset(self, env) -> None:
        super().reset(env)
        sc = env.scenario
        models = motor_models(env.params, sc.bending_modes, sc.motor_rotor)
        self.gains = lqr_gains(models, env.normalisation, env.weights, self.rho)   # (4, 2, 4)
        # u = -(g_s s + g_v v_points) over the 8 dampers: the strokes' and the hanger points'
        # velocities' gains, block diagonal per motor
        self.g_s = np.zeros((N_DAMPERS, N_DAMPERS))
        self.g_v = np.zeros((N_DAMPERS, N_DAMPERS))
        for i, (mod, g) in enumerate(zip(models, self.gains)):
            b = slice(2 * i, 2 * i + 2)
            self.g_s[b, b] = g[:, :2]
            self.g_v[b, b] = g[:, 2:] @ mod.from_points

    def __call__(self, obs):
        obs = np.asarray(obs, dtype=float)
        v_m, _, sd = self.velocities(obs)
        u = -(self.g_s @ obs[16:24] + self.g_v @ v_m)
        can = u * sd > 0
        with np.errstate(divide="ignore", invalid="ignore"):
            c = np.where(can, np.clip(u / np.where(can, sd, 1.0), self.c_min, self.c_max),
                         self.c_min)
        return self.action(c)
