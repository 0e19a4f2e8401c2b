"""MotorSuspension-v0: choose the traction-motor suspension so that motor 1 shakes less.

## Description

One episode is one design evaluation: ``step(action)`` runs one full vehicle-track simulation
(the evaluation service, envs.evaluation) with the suspension parameters the action encodes and
returns ``terminated=True``. The conditions are a Scenario template (``scenario=Scenario(...)``:
any speed, track, slab base, tread, irregularity or measured profile, base vehicle) or the flat
keyword arguments below; the design's variables override the template's parameters.

The mount technology (``mount=``; mbs.physics.mounts) sets what the actions mean; the reward,
the observation and the episode end are the same in every design space:

============  =======================================  =====================================
mount         actions (default box, log-uniform)       what the engines get
============  =======================================  =====================================
"viscous"     Km1, Km2 [1e5, 1e8] N/m;                 the values themselves (the default;
              Cm1, Cm2 [10, 1e5] N s/m  (k = 4)        the paper's hangers, any damping)
"elastomer"   Km1, Km2 [1e5, 1e8] N/m;                 Cm_i = eta_i Km_i / omega_ref, the
              eta1, eta2 [0.05, 0.3] loss factors      rubber's equivalent viscous damping
              (k = 4)                                  at ``mount_reference`` (default the
                                                       motor's pitch frequency on its mounts)
"hydraulic"   the elastomer's four, and Ch1, Ch2       Cm_i = eta_i Km_i / omega_ref + Ch_i
              [10, 1e5] N s/m hydraulic dampers (k=6)
============  =======================================  =====================================

A loss factor outside (0, 1] is refused (ParameterError), in ``bounds`` and in ``evaluate``.
The hydraulic damper's price is the user's: ``damper_cost`` (added to the objective per kN s/m
of Ch1 + Ch2, default 0) and ``damper_limit`` (N s/m; a Ch above it is penalised as a violated
constraint ``damper_Ch1``/``damper_Ch2``), or a narrower box (``bounds={"Ch1": (10, 2e4),
...}``). ``info["design"]`` (the full design: the action's values and the held ones,
``info["fixed"]``), ``info["on_bound"]`` and the action map are in the design space's own
variables; ``info["params"]`` holds the Km, Cm the engine used (with the base vehicle's
differences from Table 1) and ``info["mount"]`` the mapping (reference frequency, the
elastomer's and the damper's share of Cm; ``reference_clamped`` if the design's own frequency
lies outside 3-60 Hz, with a warning).

What kind of problem this is: a one-step (contextual) bandit. An episode is one design
evaluated once, with no state to plan over. A black-box optimiser is the tool for it (CMA-ES,
``studies.design_search``); an RL agent here demonstrates the interface. In the speed-scheduled
study (docs/speed_rl) PPO after 100 000 steps sat in a corner of the box at 1.65-2.22 against
CMA-ES's 1.15-1.39 at every speed. Training an agent anyway, the reward spans orders of
magnitude (2000 uniformly random actions at 250 km/h on the spectral engine: objective median
6.8, 90th percentile 16.8, maximum 249, best 1.18): a log reward
(``gymnasium.wrappers.TransformReward(env, lambda r: -math.log(-r))``) and a smaller initial
action noise (stable-baselines3 ``policy_kwargs=dict(log_std_init=-1)``) are the settings to
try first.

## Action Space

``Box(-1, 1, (k,), float32)``, one entry per action parameter, mapped log-uniformly:
value = lo * (hi / lo) ** ((a + 1) / 2). For the default viscous design space:

===  =========  ===================  ======
Num  Parameter  Default box          Unit
===  =========  ===================  ======
0    Km1        [1e5, 1e8]           N/m
1    Km2        [1e5, 1e8]           N/m
2    Cm1        [10, 1e5]            N s/m
3    Cm2        [10, 1e5]            N s/m
===  =========  ===================  ======

The other design spaces' actions are in the table above. Which parameters are actions and
their bounds are kwargs (``actions=("Km1",)``, ``bounds={"Km1": (2e5, 5e7)}``; an action may
also be another parameter symbol, such as ``"Kpz"``). Every step evaluates a full design of the
design space: the action's values and, for the variables the actions leave out, the base
design of the env's conditions (envs.evaluation.base_design: the base vehicle's Km1, Km2 and
viscous Cm1, Cm2 from Table 1, a preset or the template's ``params``; loss factors 0.1; no
hydraulic damper), held fixed, ``env.fixed`` and ``info["fixed"]`` name them with their values,
and ``info["design"]`` is the full design evaluated. Actions outside the box are clipped and
``info["clipped"]`` says so; NaN or inf raises ``ValueError``.

## Observation Space

``Box(0, [600/350, 1e4, 5], (3,), float32)``, the operating conditions:

===  ===============================================  =====  ======
Num  Observation                                      Min    Max
===  ===============================================  =====  ======
0    speed / 350 km/h                                 0      600/350
1    track quality: RMS (mm) of the profile over the  0      1e4
     run's wavelength band, times irregularity_scale
2    rotor speed / 1000 rad/s                         0      5
===  ===============================================  =====  ======

Track quality over 1-80 m: German low 2.07, German high 3.39, FRA class 6 3.05, FRA class 5
7.57 mm; 0 for none; a measured profile's own RMS over its band. Constant over the env's life,
except in the contextual mode: ``speed_range=(lo, hi)`` (km/h) draws each episode's speed from
the env's RNG on a ``speed_step`` grid (default 10 km/h), and the observation and the reward
are for that speed (the speed-scheduled suspension question; ``info["speed_kmh"]`` names it). In
this mode the irregularity spectrum is the same at every speed, so that the speed is not
confounded with the track quality: the ``irregularity`` given (or the template's), or by default
the paper's class for the lowest speed of the range (German high interference below 250 km/h,
German low from 250 km/h); ``irregularity="by-speed"`` asks for the paper's class at each
episode's own speed instead (it changes at 250 km/h). ``evaluate_over_speeds`` gives a
speed-averaged objective.

## Rewards

``-(objective + penalty + cost)`` in every design space (cost: the hydraulic damper's
``damper_cost`` term, else 0). ``objective={output key: weight}`` (envs.objective): each key's
value divided by its value for the base design (its viscous hangers, whatever the design space)
under the same conditions and irregularity realisation, weighted and summed, so the Table 1
design scores -(sum of weights); ``info["references"]`` holds that and, on the spectral engine,
the objective of the rubber-damped Table 1 (Table 1's stiffness, eta = 0.1), ``info["gains"]``
the design's fractional gain against each. The default is the paper's Section 5,
``{"motor1_z_acc_rms": 1, "motor1_pitch_acc_rms": 1, "motor1_clearance_rms": 1}`` (s1, s2, s3:
motor 1's vertical and pitch acceleration and stator-rotor clearance zm1 - zw1);
``weights=(w1, w2, w3)`` is the older spelling of it. ``constraints={output key: upper limit}``
(a ratio to Table 1 such as 1.1, or an absolute value with a unit such as "5 mm");
``penalty = constraint_penalty * sum of the relative violations (value / limit - 1)`` (default
10). Unknown keys, or keys the conditions do not define, are refused at construction with the
list of valid ones. ``info`` reports ``objective_terms`` (weight, value, Table 1 value,
normalised), ``constraints`` (value, limit, unit, margin = (limit - value) / limit, satisfied),
``penalty``, ``feasible`` and ``on_bound`` ({parameter: "lower" | "upper"} for actions within
``BOUND_TOL`` of the box's edge after clipping; empty for an interior design).

## Starting State

``reset(seed=...)`` seeds the env and draws the irregularity realisation from it (a measured
profile is its own realisation: the drawn seed then plays no role).
``common_random_numbers=True`` keeps the first realisation for every later episode, so that
designs are compared on the same track; ``options={"irregularity_seed": k}`` sets it directly.
``options={"speed_kmh": v, "irregularity": cls}`` sets the episode's context (either or both)
instead of the drawn one, so that a contextual policy can be evaluated at a chosen speed or
track class; the observation then names that context. Refused (ParameterError) outside what a
Scenario takes (0-600 km/h, the spectra of ``mbs simulate --irregularity``).

## Episode End

In every design space after one step: ``terminated=True``; a further ``step`` without
``reset`` warns (Gymnasium's convention: the behaviour is undefined) and evaluates the action on
the same conditions. A failed simulation gives ``truncated=True`` (not terminated), the finite
``failure_penalty`` as reward and the reason in ``info["error"]``.

## Arguments

``gym.make("MotorSuspension-v0", **kwargs)`` or ``MotorSuspensionEnv(**kwargs)``:

======================  ==========================================================================
argument                meaning (default)
======================  ==========================================================================
scenario                an mbs.Scenario as the conditions' template (None: the keywords below);
                        its parameters are the base vehicle, ``params`` overrides them; beside it
                        only the evaluation settings (engine, mount, mount_reference,
                        damper_cost, damper_limit) and ``speed_range`` (which replaces its speed)
engine                  "exudyn" (default), "newmark" or "spectral" (see Engines)
mount                   "viscous" (default), "elastomer", "hydraulic": the design space
mount_reference         elastomer reference frequency: "pitch" (default), "bounce" or Hz
damper_cost             hydraulic: objective per kN s/m of Ch1 + Ch2 (0)
damper_limit            hydraulic: N s/m, each Ch above it penalised (None)
actions, bounds         the action parameters and their (lo, hi) boxes (the design space's own)
objective, weights      {output key: weight} or (w1, w2, w3) (the paper's s1 + s2 + s3)
constraints             {output key: limit} (none); constraint_penalty: weight of a violation (10)
all_metrics             spectral engine: every output (True) or what the objective needs (False)
params                  {symbol: value} base parameter overrides (units of mbs.Parameters)
preset, params_file     the base vehicle from ``mbs params --preset`` / parameter files (no
                        scenario); ``params`` overrides them
speed_range, speed_step contextual mode: (lo, hi) km/h drawn on a grid of speed_step km/h (10)
common_random_numbers   keep the first realisation for every episode (False)
failure_penalty         reward of a failed simulation (-100)
render_mode             None or "rgb_array"
speed_kmh, irregularity,  without ``scenario``: the Scenario fields (mbs.physics.scenario) with the
irregularity_scale,     env's defaults (envs.evaluation.ConditionFields): 250 km/h, the paper's
motor, track, dt,       class for the speed, a 5 s run with dt 5e-4 s, discard min(0.5 s,
duration, discard,      duration / 4), "rigid" car body with 2 modes if flexible, "lumped" rotor;
rotor_speed,            ``wheel_polygons`` e.g. ``((1, 20, 3e-5),)`` (a polygonised wheel as a
newmark_beta, carbody,  design condition), ``motor_rotor="separate"``: the rotors on their
carbody_modes,          bearings with the magnetic pull (docs/motor-rotor.md);
wheel_polygons,         ``mount_model="hysteretic"``: an elastomer or hydraulic design's loss
motor_rotor,            factors reach the engines as rubber, K (1 + i eta) (spectral: exact;
mount_model             newmark: a fitted Maxwell ladder; docs/mounts.md), not as Cm = eta K / omega_ref
======================  ==========================================================================

Example::

    import gymnasium as gym, envs
    from mbs import Scenario
    env = gym.make("MotorSuspension-v0", engine="spectral",
                   scenario=Scenario(speed_kmh=300, track="slab", slab_base="elastic"))
    obs, info = env.reset(seed=0)
    obs, reward, terminated, truncated, info = env.step(env.action_space.sample())

``evaluate(params, ...)`` beside the env gives the same objective to optimisers that do not
speak Gymnasium. By default (``all_metrics=False``, env kwarg and ``evaluate``) the spectral
engine computes only the keys the objective and constraints need (and the three sigmas):
``metrics`` holds those keys, ``info["all_metrics"]`` says so, and an evaluation is about 1.5 x
faster than with ``all_metrics=True``, which computes every output. The time-domain engines
always report every output.

## Engines

``engine="exudyn"`` (default) or ``"newmark"`` simulate one realisation in time: the objective
carries its sampling noise. ``engine="spectral"`` gives the expected value of the linearised
model (mbs.engines.spectral) in milliseconds: noise-free, the irregularity seed plays no role
and ``info["noise_free"]`` is True; duration, dt and discard do not apply.
``info["outside_validity"]`` is True (and ``info["warnings"]`` says why) when the engine ran
outside its validity: the spectral engine with a Gaussian contact-loss probability above 1e-3,
or a time step or track window coarser than the converged range.

## Render

``render_mode="rgb_array"``: ``render()`` gives the side view of the last step's design (each
motor at its static sag on its hangers, enlarged; the drawing of ``mbs animate``), so that
episodes can be recorded (``gymnasium.wrappers.RecordVideo``).

## Vector envs

Episodes are one step long, so use ``gymnasium.vector.AsyncVectorEnv(...,
autoreset_mode=gymnasium.vector.AutoresetMode.SAME_STEP)``: each sub-env is reset inside the
same ``step`` call and the returned observation is already the next episode's, with the
finished episode's info under ``info["final_info"]``.
"""
from __future__ import annotations

import functools
import math

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from mbs import Parameters, ParameterError, Scenario, SolverError
from mbs.excitation.irregularity import band_rms, default_class
from mbs.physics import mounts

from .evaluation import (  # noqa: F401  (re-exported: the studies import them from here)
    BASELINES_KEPT, BOUND_TOL, SETTINGS, SIGMA_METRICS, ConditionFields, Conditions,
    DesignConditions, Evaluation, as_conditions, baseline_key, baseline_metrics, conditions_of,
    damper_terms, evaluate, evaluate_over_speeds, make_objective, on_bound, rubber_metrics,
    sigmas_of)
from .objective import DEFAULT_PENALTY

__all__ = ["MotorSuspensionEnv", "register", "track_quality_mm", "ACTION_PARAMS", "DEFAULT_BOUNDS",
           "SPEED_SCALE", "ROTOR_SCALE", "TRACK_QUALITY_MAX_MM",
           # the evaluation service (envs.evaluation), re-exported: the studies import it from here
           "BASELINES_KEPT", "BOUND_TOL", "SETTINGS", "SIGMA_METRICS", "ConditionFields",
           "Conditions", "DesignConditions", "Evaluation", "as_conditions", "baseline_key",
           "baseline_metrics", "conditions_of", "damper_terms", "evaluate", "evaluate_over_speeds",
           "make_objective", "on_bound", "rubber_metrics", "sigmas_of"]

ACTION_PARAMS = mounts.VARIABLES["viscous"]
# every design variable's box (the viscous ones, the loss factors, the hydraulic dampers)
DEFAULT_BOUNDS = dict(mounts.BOUNDS)
SPEED_SCALE, ROTOR_SCALE = 350.0, 1000.0
# The roughest profile the scenario admits: FRA class 1 over the widest band (0.1-1024 m) has
# 70 mm RMS, times the largest irregularity_scale (100); the observation bound sits above it.
TRACK_QUALITY_MAX_MM = 1e4
MAX_SPEED_KMH = 600.0           # Scenario's range of speed_kmh


@functools.lru_cache(maxsize=64)
def _band_rms_mm(spectrum: str, wavelengths: tuple) -> float:
    return 0.0 if spectrum == "none" else 1e3 * band_rms(spectrum, wavelengths)


def track_quality_mm(sc: Scenario) -> float:
    """The observation's track quality: RMS (mm) of the scenario's profile (random, or the
    measured one as placed) over its band, times its irregularity_scale."""
    if sc.profile is not None:
        return sc.irregularity_scale * 1e3 * sc.placed_profile().band_rms(sc.wavelengths)
    return sc.irregularity_scale * _band_rms_mm(sc.spectrum, tuple(sc.wavelengths))


# --- the constructor's argument checks, one each ----------------------------------------------
def _render_mode(render_mode, modes) -> str | None:
    if render_mode is not None and render_mode not in modes:
        raise ParameterError(f"render_mode must be None or one of {modes}, got {render_mode!r}")
    return render_mode


def _action_names(actions, mount: str) -> tuple:
    """The action parameters: the design space's own variables by default, else any of them and
    any other parameter symbol (not the Cm that an elastomer's loss factor sets)."""
    own = mounts.VARIABLES[mount]
    names = tuple(own if actions is None else actions)
    allowed = list(own) + [s for s in Parameters.symbols() if s not in own
                           and (mount == "viscous" or s not in ("Cm1", "Cm2"))]
    if not names or any(a not in allowed for a in names):
        raise ParameterError(f"actions of mount={mount!r} must be its variables {own} or other "
                             f"parameter symbols, got {list(names)!r}")
    if len(set(names)) != len(names):
        raise ParameterError(f"actions must name each parameter once, got {list(names)!r}")
    return names


def _action_bounds(actions: tuple, bounds: dict | None) -> dict:
    """{action: (lo, hi)}: DEFAULT_BOUNDS with ``bounds`` over them, each 0 < lo < hi < inf."""
    merged = {**DEFAULT_BOUNDS, **(bounds or {})}
    missing = [a for a in actions if a not in merged]
    if missing:
        raise ParameterError(f"bounds needed for action parameter(s) {missing}, e.g. bounds={{'{missing[0]}': (lo, hi)}}")
    return {a: _box(a, merged[a]) for a in actions}


def _box(name: str, given) -> tuple[float, float]:
    try:
        lo, hi = (float(v) for v in given)
    except (TypeError, ValueError):
        raise ParameterError(f"bounds for {name} must be (lo, hi), got {given!r}") from None
    if not (0 < lo < hi and math.isfinite(hi)):
        raise ParameterError(f"bounds for {name} must satisfy 0 < lo < hi < inf, got ({lo}, {hi})")
    if name.startswith("eta"):
        mounts.check_loss_factor(f"bounds for {name}", [lo, hi])
    return lo, hi


def _speed_grid(speed_range, speed_step: float, speed_given: bool) -> np.ndarray | None:
    """The contextual mode's speeds (km/h), a grid so that the spectral engine's per-speed track
    receptance is built once each; None without ``speed_range``."""
    if speed_range is None:
        return None
    if speed_given:
        raise ParameterError("give speed_kmh or speed_range, not both")
    try:
        lo, hi = (float(v) for v in speed_range)
    except (TypeError, ValueError):
        raise ParameterError(f"speed_range must be (lo, hi) in km/h, got {speed_range!r}") from None
    if not (math.isfinite(speed_step) and speed_step > 0):
        raise ParameterError(f"speed_step must be a positive number of km/h, got {speed_step!r}")
    if not (0.0 <= lo < hi <= MAX_SPEED_KMH):
        raise ParameterError(f"speed_range must satisfy 0 <= lo < hi <= 600 km/h, got ({lo}, {hi})")
    return np.arange(lo, hi + 1e-9 * hi, speed_step)


def _contextual_changes(speeds: np.ndarray | None, irregularity, measured: bool) -> dict:
    """The contextual mode's Scenario fields: the grid's first speed and one spectrum for all
    speeds unless asked (module docstring; a measured profile is its own)."""
    if speeds is None:
        return {}
    lo = float(speeds[0])
    if measured:
        return {"speed_kmh": lo}
    return {"speed_kmh": lo, "irregularity": (default_class(lo) if irregularity is None else
                                              None if irregularity == "by-speed" else irregularity)}


def _preset_overrides(preset, params_file, params: dict | None) -> dict | None:
    """The base vehicle from a preset and parameter files (mbs.physics.paramfiles) as overrides
    of Table 1; ``params`` overrides them, the actions override all."""
    if preset is None and params_file is None:
        return params
    from mbs.physics.paramfiles import load
    files = ([params_file] if isinstance(params_file, (str, bytes)) or hasattr(params_file, "__fspath__")
             else list(params_file or ()))
    loaded = load(preset, files)
    table1 = Parameters().as_dict()
    return {**{k: v for k, v in loaded.params.as_dict().items() if v != table1[k]}, **(params or {})}


def _env_conditions(scenario, params, preset, params_file, speeds, kwargs: dict) -> Conditions:
    """The env's conditions: the ``scenario`` template (``params`` over its parameters) or the
    flat keywords (ConditionFields), with the contextual mode's first speed and spectrum."""
    if scenario is None:
        changes = _contextual_changes(speeds, kwargs.get("irregularity"), False)
        overrides = _preset_overrides(preset, params_file, params)
        return ConditionFields(params=tuple(sorted((overrides or {}).items())),
                               **{**kwargs, **changes}).conditions()
    if preset is not None or params_file is not None:
        raise ParameterError("preset and params_file set the base vehicle of the keyword "
                             "conditions; with scenario= give its params instead "
                             "(Scenario(params=mbs.physics.paramfiles.load(preset, files).params))")
    if not isinstance(scenario, Scenario):
        raise ParameterError(f"scenario must be an mbs.Scenario, got {type(scenario).__name__}")
    changes = _contextual_changes(speeds, scenario.irregularity, scenario.profile is not None)
    if params:
        changes["params"] = scenario.params.replace(**params)
    return conditions_of(scenario=scenario.replace(**changes) if changes else scenario, **kwargs)


RESET_OPTIONS = ("speed_kmh", "irregularity", "irregularity_seed")


def _reset_options(options) -> dict:
    """reset()'s options: None or a dict of RESET_OPTIONS keys; anything else is refused (an
    option the env would ignore)."""
    if options is None:
        return {}
    if not isinstance(options, dict):
        raise ParameterError(f"reset(options=...) must be a dict with keys among "
                             f"{', '.join(RESET_OPTIONS)}, got {type(options).__name__}")
    unknown = [k for k in options if k not in RESET_OPTIONS]
    if unknown:
        raise ParameterError(f"reset(options=...): unknown key{'s' * (len(unknown) > 1)} "
                             f"{', '.join(map(repr, unknown))}; the env reads "
                             f"{', '.join(RESET_OPTIONS)}")
    return options


def _reset_context(options: dict) -> dict:
    """The episode's context chosen at reset (``speed_kmh``, ``irregularity``; the Scenario
    checks their ranges)."""
    context = {k: options[k] for k in ("speed_kmh", "irregularity") if k in options}
    if "speed_kmh" in context:
        v = context["speed_kmh"]
        if isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating)):
            raise ParameterError(f"options['speed_kmh'] must be a number in [0, 600] km/h, "
                                 f"got {v!r}")
        context["speed_kmh"] = float(v)
    return context


def _seed_option(k) -> int:
    if isinstance(k, bool) or not isinstance(k, (int, np.integer)) or k < 0:
        raise ParameterError(f"options['irregularity_seed'] must be a non-negative "
                             f"integer, got {k!r}")
    return int(k)


class MotorSuspensionEnv(gym.Env):
    __doc__ = __doc__
    metadata = {"render_modes": ["rgb_array"], "render_fps": 2}

    def __init__(self, actions=None, bounds: dict | None = None, weights=None,
                 common_random_numbers: bool = False, failure_penalty: float = -100.0,
                 params: dict | None = None, speed_range=None, speed_step: float = 10.0,
                 objective: dict | None = None, constraints: dict | None = None,
                 constraint_penalty: float = DEFAULT_PENALTY, all_metrics: bool = False,
                 preset: str | None = None, params_file=None, render_mode: str | None = None,
                 scenario: Scenario | None = None, **condition_kwargs):
        super().__init__()
        self.render_mode = _render_mode(render_mode, self.metadata["render_modes"])
        self._last_render = None            # (design, objective) of the last step
        mount = mounts.check_mount(condition_kwargs.get("mount", "viscous"))
        self.actions = _action_names(actions, mount)
        self.bounds = _action_bounds(self.actions, bounds)
        if not math.isfinite(failure_penalty):
            raise ParameterError("failure_penalty must be finite")
        self.failure_penalty = float(failure_penalty)
        self.common_random_numbers = bool(common_random_numbers)
        self.speeds = _speed_grid(speed_range, speed_step, "speed_kmh" in condition_kwargs)
        self._speed_range = None if self.speeds is None else tuple(float(v) for v in speed_range)
        self.conditions = _env_conditions(scenario, params, preset, params_file, self.speeds,
                                          condition_kwargs)
        self.conditions.check_rubber()
        for speed in (self.speeds if self.speeds is not None else ()):
            self.conditions.with_template(speed_kmh=float(speed))   # checks each speed now
        # the design space's variables no action sets: the base design's, held in every step
        # (the conditions' parameters are the same in every episode; only the speed changes)
        self.fixed = {k: v for k, v in self.conditions.base_design().items() if k not in self.actions}
        self.objective = make_objective(objective, constraints, constraint_penalty, weights,
                                        self.conditions)
        self.all_metrics = bool(all_metrics)
        self.action_space = spaces.Box(-1.0, 1.0, (len(self.actions),), dtype=np.float32)
        self.observation_space = spaces.Box(
            np.zeros(3, dtype=np.float32),
            np.array([MAX_SPEED_KMH / SPEED_SCALE, TRACK_QUALITY_MAX_MM, 5000.0 / ROTOR_SCALE],
                     dtype=np.float32),
            dtype=np.float32)
        self._set_episode_conditions(self.conditions)
        self._irregularity_seed = None
        self._episode_over = False

    def _set_episode_conditions(self, cond: Conditions) -> None:
        sc = cond.template
        self._episode = cond
        self._obs = np.array([sc.speed_kmh / SPEED_SCALE, track_quality_mm(sc),
                              sc.omega / ROTOR_SCALE], dtype=np.float32)

    # --- mapping ---------------------------------------------------------------------------
    def design_of(self, action) -> tuple[dict, bool]:
        """(the full design an action encodes, whether it was clipped): the action parameters'
        values (log-uniform map) and the held ones (``self.fixed``)."""
        raw = np.asarray(action)
        if raw.dtype.kind not in "biuf":        # complex (its imaginary part would be dropped), text
            raise ValueError(f"action must be real numbers, got dtype {raw.dtype}")
        # a vector, as a row or column if need be; a (2, 2) array is no action of 4 parameters
        if raw.size != len(self.actions) or sum(d != 1 for d in raw.shape) > 1:
            raise ValueError(f"action must have shape ({len(self.actions)},), got {raw.shape}")
        a = raw.astype(float).reshape(-1)
        if not np.all(np.isfinite(a)):
            raise ValueError(f"action contains NaN or inf: {a.tolist()}")
        clipped = bool(np.any(a < -1.0) or np.any(a > 1.0))
        a = np.clip(a, -1.0, 1.0)
        design = {}
        for name, x in zip(self.actions, a):
            lo, hi = self.bounds[name]
            design[name] = float(lo * (hi / lo) ** ((x + 1.0) / 2.0))
        return {**design, **self.fixed}, clipped

    def action_of(self, design: dict) -> np.ndarray:
        """Inverse map: the action that encodes a design (values outside the bounds exceed +-1)."""
        out = []
        for name in self.actions:
            lo, hi = self.bounds[name]
            out.append(2.0 * math.log(design[name] / lo) / math.log(hi / lo) - 1.0)
        return np.array(out, dtype=np.float32)

    # --- Gymnasium API -------------------------------------------------------------------------
    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        options = _reset_options(options)
        # each episode starts from the env's own conditions: an option not given now is not
        # carried over from an earlier reset
        base = self.conditions
        if self.speeds is not None:
            speed = float(self.np_random.choice(self.speeds))
            base = self.conditions.with_template(speed_kmh=speed)
        context = _reset_context(options)
        if context:
            if self.speeds is not None and "speed_kmh" in context:
                lo, hi = self._speed_range
                if not lo <= context["speed_kmh"] <= hi:
                    raise ParameterError(f"options['speed_kmh'] = {context['speed_kmh']:g} km/h "
                                         f"lies outside the env's speed_range [{lo:g}, {hi:g}]")
            # the Scenario's own checks, one clear line each
            base = base.with_template(**context)
        self._set_episode_conditions(base)
        if "irregularity_seed" in options:
            self._irregularity_seed = _seed_option(options["irregularity_seed"])
        elif not (self.common_random_numbers and self._irregularity_seed is not None):
            self._irregularity_seed = int(self.np_random.integers(0, 2**31 - 1))
        self._episode_over = False
        return self._obs.copy(), {"irregularity_seed": self._irregularity_seed}

    def step(self, action):
        if self._irregularity_seed is None:
            raise RuntimeError("call reset() before step()")
        design, clipped = self.design_of(action)      # a refused action leaves the episode open
        if self._episode_over:
            gym.logger.warn("step() called after the episode ended (terminated or truncated); "
                            "call reset() first. Evaluating the action on the same conditions "
                            "and irregularity realisation.")
        self._episode_over = True
        self._last_render = (design, None)
        info = {"design": design, "fixed": dict(self.fixed), "clipped": clipped,
                "irregularity_seed": self._irregularity_seed,
                "speed_kmh": self._episode.speed_kmh}
        try:
            ev = evaluate(design, self._irregularity_seed, conditions=self._episode,
                          objective=self.objective, all_metrics=self.all_metrics)
        except (SolverError, ParameterError, FloatingPointError, np.linalg.LinAlgError) as exc:
            info["error"] = f"{type(exc).__name__}: {exc}"
            return self._obs.copy(), self.failure_penalty, False, True, info
        every = self.all_metrics or self._episode.engine != "spectral"
        # a slim info by default (what vector envs send between processes): the reference
        # values of the outputs it holds, not of every output
        baseline = dict(ev.baseline) if every else {k: ev.baseline[k] for k in ev.metrics
                                                   if k in ev.baseline}
        info.update(noise_free=self._episode.engine == "spectral",
                    sigmas=ev.sigmas, objective=ev.objective, metrics=ev.metrics,
                    all_metrics=every, baseline=baseline,
                    params={**dict(self._episode.params), **self._episode.mount_parameters(design)[0]},
                    mount=ev.inputs["mount"], references=ev.references, gains=ev.gains, cost=ev.cost,
                    objective_terms=ev.terms, constraints=ev.constraints, penalty=ev.penalty,
                    feasible=ev.feasible, on_bound=on_bound(design, self.bounds),
                    outside_validity=bool(ev.warnings), warnings=list(ev.warnings))
        self._last_render = (design, ev.total)
        return self._obs.copy(), -ev.total, True, False, info

    def render(self):
        """``render_mode="rgb_array"``: the side view of the last step's design (the drawing of
        ``mbs animate``), each motor at its static sag on its hangers Km1, Km2 relative to its
        frame, drawn enlarged (the factor in the title), with the design and its objective. An
        (H, W, 3) uint8 array; None in any other mode."""
        if self.render_mode != "rgb_array":
            return None
        from mbs.analysis.animate import SideView, _nice
        from mbs.analysis.motor_health import static_sag
        from mbs.physics.vehicle import WHEEL_SIDE, body_positions
        design, total = self._last_render or (self._episode.base_design(), None)
        p = self._episode.template.params.replace(**self._episode.mount_parameters(design)[0])
        sag = static_sag(p)
        names = list(body_positions(p))
        z = dict.fromkeys(names, 0.0)
        pitch = dict.fromkeys(names, 0.0)
        for i in range(1, 5):                    # z - x beta at the two hanger points
            s1, s2, side = sag[f"motor{i}_km1_static_sag"], sag[f"motor{i}_km2_static_sag"], WHEEL_SIDE[i - 1]
            pitch[f"motor{i}"] = (s2 - s1) / (side * (p.L1 + p.L2))
            z[f"motor{i}"] = s1 + side * p.L1 * pitch[f"motor{i}"]
        largest = max(max(abs(v) for v in z.values()), 1e-9)
        F = _nice(0.25 / largest)
        what = (", ".join(f"{k} {v:.3g}" for k, v in design.items()) if self._last_render
                else "the base design")
        view = SideView(p, names)
        try:
            view.draw(z, pitch, F, None, f"{what}; objective "
                      + (f"{total:.4g}" if total is not None else "-")
                      + f"; motor static sag on its hangers x {F:g}")
            return view.rgb()
        finally:
            view.close()


def register() -> None:
    if "MotorSuspension-v0" not in gym.registry:
        gym.register(id="MotorSuspension-v0", entry_point="envs.motor_suspension:MotorSuspensionEnv")
