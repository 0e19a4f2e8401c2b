"""MotorSuspensionControl-v0: control the traction motors' hanger dampers while the train runs.

Each of the four frame-mounted motors hangs on two spring-dampers (Km1/Cm1 at the frame end
beam, Km2/Cm2 at the crossbeam). Here the eight dampers are semi-active (magnetorheological):
every ``control_dt`` the agent sets their coefficients, and the coupled vehicle-track model
(the Newmark engine, ``mbs.engines.newmark_stepper``, dt 0.5 ms, the same track, contact and
irregularity as ``mbs.simulate``) runs on with them. The hanger springs stay passive.

Action space
    ``Box(-1, 1, (8,), float32)``, one entry per damper in the order

    ===  ==================================  ====  ===================================
    idx  damper                              idx   damper
    ===  ==================================  ====  ===================================
    0    motor 1 Cm1 (frame end beam)        4     motor 3 Cm1
    1    motor 1 Cm2 (crossbeam)             5     motor 3 Cm2
    2    motor 2 Cm1                         6     motor 4 Cm1
    3    motor 2 Cm2                         7     motor 4 Cm2
    ===  ==================================  ====  ===================================

    ``actuator="semi-active"`` (default): the commanded coefficient is linear in the action,
    c = c_min + (a + 1) / 2 (c_max - c_min), N s/m; ``env.unwrapped.damping_of(action)`` and
    ``action_of(damping)`` map between them (arrays of the action's shape). The applied
    coefficient follows the command with a first-order lag ``lag_s`` (default 10 ms, the
    response time of an MR damper; 0 allowed); the coefficient applied over each control step
    is the lag's exact mean over it (``lag_update="chunk"``, the default: one rebuild of the
    vehicle's iteration arrays per control step) or over each 0.5 ms Newmark step
    (``lag_update="step"``: four rebuilds, 1.5-2x slower). It stays within [c_min, c_max] and
    the damper only ever dissipates.
    ``actuator="active"``: a force f = a f_max (N) along each hanger (positive pushes the motor
    down, away from the frame), same lag, with the dampers at the passive design's
    coefficients; ``force_of(action)``, ``action_of(force)``. Actions outside the box are
    clipped and ``info["clipped"]`` says so; NaN or inf raises ``ValueError``.

    Defaults (``C_MIN``, ``C_MAX``): the LORD RD-1005-3 MR damper's product bulletin gives a
    peak-to-peak force above 2224 N at 51 mm/s and 1 A, and below 667 N at 200 mm/s and 0 A;
    as secant viscous coefficients that is 2.18e4 N s/m on and 1.67e3 N s/m off. Adding the
    rubber's own 100 N s/m (Table 1's Cm) gives c_min = 1.77e3, c_max = 2.19e4 N s/m. The
    damper is modelled as viscous with a controllable coefficient: the Bingham (yield-force)
    behaviour of a real MR damper is not represented. Table 1's passive 100 N s/m lies below
    c_min: the idle damper adds damping the passive design does not have, and the first
    control steps start from the passive coefficients, which the lag carries into the range
    (below c_min only while rising, for a few ``lag_s``). ``F_MAX`` = 1 kN (an
    illustrative actuator size, about half a motor's weight per hanger; not device data).

Observation space
    ``Box(-inf, inf, (33,), float32)``, SI units, what accelerometers and stroke sensors on the
    bogie measure (``OBSERVATION``); the accelerations are means over the control step (an
    accelerometer behind a boxcar anti-alias filter: times ``control_dt`` each is the velocity
    change over the step), the strokes and stroke velocities samples at its end:

    ======  =====================================================  ======
    idx     observation                                            unit
    ======  =====================================================  ======
    0-3     motor 1-4 vertical acceleration (z down)               m/s²
    4-7     motor 1-4 pitch acceleration                           rad/s²
    8-15    frame vertical acceleration at each hanger (order of   m/s²
            the action)
    16-23   each damper's stroke (elongation from static)          m
    24-31   each damper's stroke velocity                          m/s
    32      speed                                                  km/h
    ======  =====================================================  ======

    ``sensor_noise=(acc, stroke, stroke_vel)`` adds white Gaussian noise of those standard
    deviations (m/s² and rad/s², m, m/s) from the env's RNG; default none.

Reward
    ``-cost`` per step, with, over the step's Newmark steps,
    cost = (w_z J_z / J_z0 + w_b J_b / J_b0 + w_f J_f / J_f0) / (w_z + w_b + w_f) + w_du mean((Δa / 2)²):
    J_z the mean square of the motors' vertical accelerations (mean over the 4 motors), J_b
    of their pitch accelerations, J_f of the frame accelerations at the 8 hangers, Δa the
    change of the action since the previous step (the first step: from the passive design's
    action, clipped). J_z0, J_b0, J_f0 are the means of the same over the passive Table 1
    episode of the same speed, track class, seed and settling (the normalisation episode,
    computed on first use and kept in memory), so that the passive design scores -1 per step
    on average over its episode. ``weights={"motor_z": 1, "motor_pitch": 1, "frame": 0.5,
    "rate": 0.01}`` are the defaults (``DEFAULT_WEIGHTS``).

Episode end
    The episode runs ``settle_s`` (default 0.5 s) under the passive design inside ``reset``,
    then ``episode_s`` (default 2 s) of control steps; it is truncated (``truncated=True``)
    after the last, never terminated. A failed Newmark step raises ``SolverError`` naming the
    time. ``info["contact_loss"]`` is True when a wheel's contact force reached zero during
    the step (the model then has the wheel in flight; the episode goes on).

Reset
    ``reset(seed=s)`` runs on the irregularity realisation of ``Scenario(seed=s)``; without a
    seed the realisation is drawn from the env's RNG. ``options={"speed_kmh": v,
    "irregularity": cls, "track": t}`` sets the episode's conditions (else the env's).
    ``env.unwrapped.scenario`` is the current episode's Scenario (duration settle_s +
    episode_s), ``env.unwrapped.episode_result()`` the whole run from t = 0 (settling included)
    as the project's Result (metrics, PSDs, plots as for any run).

Arguments
    ===============  ===============  ====================================================
    argument         default          meaning
    ===============  ===============  ====================================================
    speed_kmh        250              km/h
    irregularity     None             track class (None: the paper's class for the speed)
    track            "ballasted"      "ballasted", "slab" or "rigid"
    control_dt       0.002            s, a whole number of 0.5 ms steps
    settle_s         0.5              s under the passive design before the first step
    episode_s        2.0              s of control
    actuator         "semi-active"    or "active"
    c_min, c_max     C_MIN, C_MAX     N s/m, the semi-active range
    f_max            F_MAX            N, the active force limit
    lag_s            0.01             s, first-order actuator lag (0: none)
    weights          DEFAULT_WEIGHTS  the cost's weights
    sensor_noise     None             (acc, stroke, stroke_vel) noise std
    params           None             Parameters of the passive design (default Table 1)
    lag_update       "chunk"          the lag's resolution: "chunk" (control step) or "step"
    engine           "newmark"        or "exudyn": the Exudyn engine, each hanger damper an
                                      Exudyn connector whose damping is set every step
                                      (mbs.engines.exudyn.damping_stepper; semi-active only,
                                      exact kinematics, much slower; the normalisation
                                      episode stays the Newmark engine's)
    ===============  ===============  ====================================================

Example
    >>> import gymnasium as gym, envs
    >>> env = gym.make("MotorSuspensionControl-v0", speed_kmh=300, episode_s=1.0)
    >>> obs, info = env.reset(seed=1)
    >>> obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
"""
from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from mbs import Parameters, ParameterError, Scenario
from mbs.engines.newmark_stepper import (LAG_UPDATES, N_DAMPERS, N_SENSORS, SENSORS,
                                        NewmarkStepper)
from mbs.util.blas import single_thread
from mbs.util.cache import BoundedCache
from mbs.util.checks import choice, in_range

RD1005_ON = 2224.0 / 2 / 0.051      # N s/m: half the peak-to-peak force over the velocity
RD1005_OFF = 667.0 / 2 / 0.200
C_MIN = 100.0 + RD1005_OFF          # the rubber (Table 1 Cm) and the idle damper
C_MAX = 100.0 + RD1005_ON
F_MAX = 1000.0
ACTUATORS = ("semi-active", "active")
ENGINES = ("newmark", "exudyn")
DEFAULT_WEIGHTS = {"motor_z": 1.0, "motor_pitch": 1.0, "frame": 0.5, "rate": 0.01}
OBSERVATION = tuple(name for name, _ in SENSORS) + ("speed_kmh",)
N_OBS = N_SENSORS + 1
ENGINE_DT = 5e-4

# normalisation episodes (J_z0, J_b0, J_f0), in memory, shared by the envs of a process
_NORMS = BoundedCache(256)


def motion_weights(weights: dict) -> np.ndarray:
    """The cost's weights of the three normalised mean squares (motor_z, motor_pitch, frame),
    divided by their sum: passive Table 1's motion cost is then 1 per step on average."""
    w = np.array([weights["motor_z"], weights["motor_pitch"], weights["frame"]])
    return w / w.sum()


def step_cost(mean_square, norm, w_motion, w_rate, a, prev):
    """(motion, rate, cost) of a control step: motion = w_motion . (mean_square / norm), the
    normalised mean squares of motor bounce and pitch acceleration and frame acceleration
    weighted by ``motion_weights``; rate = |(a - prev) / 2|^2 / 8, the action's change on
    [-1, 1] per damper; cost = motion + w_rate rate. One vehicle ((3,), (8,) arrays: scalars
    out) or a batch ((n, 3), (n, 8): (n,) out)."""
    motion = (mean_square / norm) @ w_motion
    d = a - prev
    rate = (d * d).sum(axis=-1) / (4.0 * N_DAMPERS)
    return motion, rate, motion + w_rate * rate


def passive_norm(stepper: NewmarkStepper, settle_steps: int) -> np.ndarray:
    """(J_z0, J_b0, J_f0): the mean squares of the passive design's run over the stepper's
    scenario after ``settle_steps`` (the normalisation episode); leaves the stepper at t = 0."""
    key = (stepper.scenario, settle_steps)
    def run():
        stepper.reset()
        stepper.advance(settle_steps, stepper.c_passive)
        chunk = stepper.advance(stepper.steps_left, stepper.c_passive)
        stepper.reset()
        return chunk.mean_square
    return _NORMS.get(key, run)


class MotorSuspensionControlEnv(gym.Env):
    metadata = {"render_modes": []}

    def __init__(self, speed_kmh: float = 250.0, irregularity: str | None = None,
                 track: str = "ballasted", control_dt: float = 0.002, settle_s: float = 0.5,
                 episode_s: float = 2.0, actuator: str = "semi-active", c_min: float = C_MIN,
                 c_max: float = C_MAX, f_max: float = F_MAX, lag_s: float = 0.01,
                 weights: dict | None = None, sensor_noise=None, params: Parameters | None = None,
                 lag_update: str = "chunk", engine: str = "newmark"):
        choice("actuator", actuator, ACTUATORS)
        choice("engine", engine, ENGINES)
        if engine == "exudyn" and actuator != "semi-active":
            raise ParameterError("engine='exudyn' has the semi-active actuator only")
        self.engine = engine
        self.actuator = actuator
        self.substeps = int(round(control_dt / ENGINE_DT))
        if self.substeps < 1 or abs(self.substeps * ENGINE_DT - control_dt) > 1e-12:
            raise ParameterError(f"control_dt must be a whole number (>= 1) of the engine's "
                                 f"{ENGINE_DT * 1e3:g} ms steps, got {control_dt!r} s")
        self.control_dt = control_dt
        in_range("settle_s", settle_s, 0.0, 60.0)
        in_range("episode_s", episode_s, 0.0, 600.0, lo_open=True)
        self.settle_steps = int(round(settle_s / ENGINE_DT))
        self.n_control = int(round(episode_s / control_dt))
        if self.n_control < 1:
            raise ParameterError(f"episode_s must hold at least one control step of {control_dt} s")
        self.settle_s, self.episode_s = settle_s, self.n_control * control_dt
        self.c_min = in_range("c_min", c_min, 0.0, 1e7)
        self.c_max = in_range("c_max", c_max, 0.0, 1e7)
        if not self.c_max > self.c_min:
            raise ParameterError(f"c_max ({c_max}) must exceed c_min ({c_min}) N s/m")
        self.f_max = in_range("f_max", f_max, 0.0, 1e6, lo_open=True)
        self.lag_s = in_range("lag_s", lag_s, 0.0, 10.0)
        choice("lag_update", lag_update, LAG_UPDATES)
        self.lag_update = lag_update
        w = dict(DEFAULT_WEIGHTS)
        for k, v in (weights or {}).items():
            if k not in DEFAULT_WEIGHTS:
                raise ParameterError(f"weights: unknown key {k!r}; keys: {tuple(DEFAULT_WEIGHTS)}")
            w[k] = in_range(f"weights[{k!r}]", v, 0.0, 1e6)
        if w["motor_z"] + w["motor_pitch"] + w["frame"] <= 0:
            raise ParameterError("weights: motor_z, motor_pitch and frame must not all be 0")
        self.weights = w
        self._w_motion = motion_weights(w)
        if sensor_noise is not None:
            sensor_noise = tuple(float(in_range(f"sensor_noise[{i}]", s, 0.0, 1e6))
                                 for i, s in enumerate(sensor_noise))
            if len(sensor_noise) != 3:
                raise ParameterError("sensor_noise must be (acc, stroke, stroke_vel) standard "
                                     "deviations")
        self.sensor_noise = sensor_noise
        self.params = params if params is not None else Parameters()
        self.conditions = {"speed_kmh": speed_kmh, "irregularity": irregularity, "track": track}
        self.scenario_for(**self.conditions, seed=0)     # refuses bad conditions now
        self.action_space = spaces.Box(-1.0, 1.0, (N_DAMPERS,), np.float32)
        self.observation_space = spaces.Box(-np.inf, np.inf, (N_OBS,), np.float32)
        self.stepper: NewmarkStepper | None = None
        self._steppers = BoundedCache(2)     # this env's built models (a reset to the same
        #                                      scenario, as check_env does, reuses one)
        self.scenario: Scenario | None = None
        self._k = 0

    # --- action maps -----------------------------------------------------------------------
    def damping_of(self, action) -> np.ndarray:
        """Damper coefficients (N s/m) of normalised semi-active actions (any shape)."""
        if self.actuator != "semi-active":
            raise ParameterError("damping_of: the actuator is active; use force_of")
        a = np.asarray(action, dtype=float)
        return self.c_min + (a + 1.0) / 2.0 * (self.c_max - self.c_min)

    def force_of(self, action) -> np.ndarray:
        """Active hanger forces (N) of normalised actions (any shape)."""
        if self.actuator != "active":
            raise ParameterError("force_of: the actuator is semi-active; use damping_of")
        return np.asarray(action, dtype=float) * self.f_max

    def action_of(self, value) -> np.ndarray:
        """The normalised action of damper coefficients (N s/m; semi-active) or forces (N;
        active), unclipped: a value outside the actuator's range maps outside [-1, 1]."""
        v = np.asarray(value, dtype=float)
        if self.actuator == "semi-active":
            return 2.0 * (v - self.c_min) / (self.c_max - self.c_min) - 1.0
        return v / self.f_max

    # --- episodes --------------------------------------------------------------------------
    def scenario_for(self, speed_kmh, irregularity, track, seed) -> Scenario:
        return Scenario(params=self.params, speed_kmh=speed_kmh, irregularity=irregularity,
                        track=track, seed=int(seed), dt=ENGINE_DT,
                        duration=(self.settle_steps + self.n_control * self.substeps) * ENGINE_DT)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        cond = dict(self.conditions)
        for k, v in (options or {}).items():
            if k not in cond:
                raise ParameterError(f"reset options: unknown key {k!r}; keys: {tuple(cond)}")
            cond[k] = v
        s = seed if seed is not None else int(self.np_random.integers(2 ** 31 - 1))
        self.scenario = sc = self.scenario_for(**cond, seed=s)
        with single_thread():
            self.stepper = st = self._steppers.get(sc, lambda: _stepper(self.engine, sc))
            # the normalisation episode: the Newmark engine's (the Exudyn stepper holds one)
            self._norm = passive_norm(getattr(st, "_geo", st), self.settle_steps)
            st.reset()
            if self.settle_steps:
                chunk = st.advance(self.settle_steps, st.c_passive)
                sensors = chunk.sensors
            else:
                sensors = st.sensors_now()
        if self.actuator == "semi-active":
            self._prev = np.clip(self.action_of(st.c_passive), -1.0, 1.0)
        else:
            self._prev = np.zeros(N_DAMPERS)
        self._k = 0
        return self._observe(sensors), {"t": st.t, "speed_kmh": sc.speed_kmh,
                                        "irregularity": sc.spectrum, "seed": sc.seed}

    def step(self, action):
        if self.stepper is None:
            raise RuntimeError("call reset() before step()")
        if self._k >= self.n_control:
            raise RuntimeError("the episode is over (truncated); call reset()")
        a = np.asarray(action, dtype=float).reshape(N_DAMPERS)
        lo, hi = a.min(), a.max()
        if not (-math.inf < lo and hi < math.inf):          # NaN fails too
            raise ValueError(f"action must be finite, got {a}")
        clipped = bool(lo < -1.0 or hi > 1.0)
        if clipped:
            a = np.clip(a, -1.0, 1.0)
        st = self.stepper
        # no single_thread() here (threadpoolctl costs ~0.25 ms a call): the step is one
        # compiled kernel whose 18 x 18 LAPACK calls run on one thread at that size
        # the stepper's advance past its checks: the action is checked and clipped above
        per_step = self.lag_update == "step"
        if self.actuator == "semi-active":
            c = self.c_min + (a + 1.0) * (0.5 * (self.c_max - self.c_min))   # damping_of
            chunk = st._step_chunk(self.substeps, c, self.lag_s, st._zero8, False, per_step)
        else:
            chunk = st._step_chunk(self.substeps, st.c_passive, self.lag_s, a * self.f_max, True,
                                per_step)
        motion, rate, cost = step_cost(chunk.mean_square, self._norm, self._w_motion,
                                       self.weights["rate"], a, self._prev)
        self._prev = a
        self._k += 1
        truncated = self._k >= self.n_control
        info = {"t": chunk.t, "cost_motion": float(motion), "cost_rate": float(rate),
                "contact_loss": chunk.min_contact_force <= 0.0, "clipped": clipped,
                "damping": st.c_state.copy()}
        if self.actuator == "active":
            info["force"] = st.u_state.copy()
        return self._observe(chunk.sensors), -float(cost), False, truncated, info

    def _observe(self, sensors) -> np.ndarray:
        obs = np.empty(N_OBS, dtype=np.float32)
        if self.sensor_noise is not None:
            acc, stroke, vel = self.sensor_noise
            std = np.concatenate([np.full(16, acc), np.full(8, stroke), np.full(8, vel)])
            sensors = sensors + std * self.np_random.standard_normal(N_SENSORS)
        obs[:N_SENSORS] = sensors
        obs[N_SENSORS] = self.scenario.speed_kmh
        return obs

    def episode_result(self):
        """The run from t = 0 (settling included) to now, as the project's Result."""
        if self.stepper is None:
            raise RuntimeError("call reset() first")
        return self.stepper.result()

    @property
    def normalisation(self) -> dict:
        """The normalisation episode's mean squares (J_z0 m²/s⁴, J_b0 rad²/s⁴, J_f0 m²/s⁴)."""
        return dict(zip(("motor_z", "motor_pitch", "frame"), map(float, self._norm)))


def _stepper(engine: str, sc: Scenario):
    if engine == "exudyn":
        from mbs.engines.exudyn.damping_stepper import ExudynDampingStepper
        return ExudynDampingStepper(sc)
    return NewmarkStepper(sc)


def register() -> None:
    if "MotorSuspensionControl-v0" not in gym.registry:
        gym.register(id="MotorSuspensionControl-v0",
                     entry_point="envs.motor_suspension_control:MotorSuspensionControlEnv",
                     vector_entry_point="envs.motor_suspension_control_vec:make_vec_env")
