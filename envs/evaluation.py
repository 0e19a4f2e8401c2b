"""The evaluation service: the objective of one motor-suspension design under given conditions.

MotorSuspension-v0 (envs.motor_suspension) wraps it for Gymnasium; the studies and optimisers
that do not speak Gymnasium call it directly.

The conditions of an evaluation are a **Scenario template** (mbs.physics.scenario.Scenario: the
speed, the track and its base, the tread, the irregularity or a measured profile, the base
vehicle's parameters from a preset or files, ...) and the few settings that are not Scenario
fields: the engine and the design space (``mount``, ``mount_reference``, ``damper_cost``,
``damper_limit``; mbs.physics.mounts). A design's variables override the template's parameters
(Scenario.with_params), so that

    evaluate(design, scenario=sc, engine="spectral", all_metrics=True).metrics
        == simulate(sc.replace(params=sc.params.replace(**design)), engine="spectral").metrics()

for a viscous design (Km1, Km2, Cm1, Cm2). ``Conditions`` holds the template and the settings;
``DesignConditions`` is the older, deprecated spelling of the same conditions as flat fields.

The objective is normalised by the template's own design (its viscous hangers, "Table 1"),
evaluated under the same conditions and realisation: its metrics are cached per template,
engine and realisation (one entry for every realisation on an engine that ignores it,
mbs.simulation.SEED_FREE_ENGINES, or with a measured profile).
"""
from __future__ import annotations

import dataclasses
import functools
import math
import warnings
from dataclasses import dataclass, field, fields

import numpy as np

from mbs import Parameters, ParameterError, Scenario, simulate
from mbs.physics import mounts
from mbs import engines as _engines
from mbs.simulation import DEFAULT_ENGINE
from mbs.util.blas import single_thread
from mbs.util.cache import BoundedCache

from .objective import DEFAULT_PENALTY, Objective, available_keys

SIGMA_METRICS = ("motor1_z_acc_rms", "motor1_pitch_acc_rms", "motor1_clearance_rms")
BOUND_TOL = 0.01        # action units: within 0.5 % of the log range of a bound counts as on it
# the evaluation settings that are not Scenario fields (Conditions' fields besides the template)
SETTINGS = ("engine", "mount", "mount_reference", "damper_cost", "damper_limit")
BASELINES_KEPT = 4096   # baselines cached (a new realisation per episode must not grow it forever)


def check_settings(engine: str = DEFAULT_ENGINE, mount: str = "viscous",
                   mount_reference=mounts.DEFAULT_REFERENCE, damper_cost: float = 0.0,
                   damper_limit: float | None = None) -> None:
    """Refuse an evaluation setting outside its range (ParameterError naming it)."""
    _engines.get(engine)     # refuses an unknown name with the registered ones (later ones too)
    mounts.check_mount(mount)
    mounts.check_reference(mount_reference)
    if not (isinstance(damper_cost, (int, float)) and math.isfinite(damper_cost) and damper_cost >= 0):
        raise ParameterError(f"damper_cost must be finite and >= 0 (objective per kN s/m), "
                             f"got {damper_cost!r}")
    if damper_limit is not None and not (isinstance(damper_limit, (int, float))
                                         and 0 < damper_limit < math.inf):
        raise ParameterError(f"damper_limit must be None or a positive number of N s/m, "
                             f"got {damper_limit!r}")
    if mount != "hydraulic" and (damper_cost or damper_limit is not None):
        raise ParameterError(f"damper_cost and damper_limit apply to mount='hydraulic', "
                             f"not to mount={mount!r}")


_SCENARIO_FIELDS = frozenset(f.name for f in fields(Scenario))
_TABLE1_VALUES = Parameters().as_dict()


@dataclass(frozen=True, eq=True)
class Conditions:
    """Everything but the design: a Scenario template and the evaluation settings.

    ``template``: any Scenario (its ``params`` are the base vehicle a design is applied to; its
    ``seed`` the default realisation, replaced by ``evaluate``'s ``seed``; a measured profile is
    its own realisation, so the seed then plays no role). ``engine``: "exudyn", "newmark" or
    "spectral". ``mount``: the design space ("viscous", "elastomer", "hydraulic";
    mbs.physics.mounts); ``mount_reference``: the elastomer's reference frequency ("pitch",
    "bounce" or Hz); ``damper_cost``: objective added per kN s/m of Ch1 + Ch2 (hydraulic);
    ``damper_limit``: N s/m, each Ch above it penalised (hydraulic).

    The template's fields read through (``conditions.speed_kmh``); ``params`` is the base
    vehicle's difference from Table 1, ((symbol, value), ...), as DesignConditions had it.
    """
    template: Scenario = field(default_factory=Scenario)
    engine: str = DEFAULT_ENGINE
    mount: str = "viscous"
    mount_reference: str | float = mounts.DEFAULT_REFERENCE
    damper_cost: float = 0.0
    damper_limit: float | None = None

    def __post_init__(self):
        if not isinstance(self.template, Scenario):
            raise ParameterError(f"the conditions' template must be an mbs.Scenario, "
                                 f"got {type(self.template).__name__}")
        check_settings(**self.settings())

    def __hash__(self):
        # every cache here is keyed on the conditions, and a Scenario's hash (its ~100
        # parameters) costs as much as a tenth of a spectral step: hash each conditions once
        h = self.__dict__.get("_hash")
        if h is None:
            h = hash(tuple(getattr(self, f.name) for f in fields(self)))
            object.__setattr__(self, "_hash", h)
        return h

    def __getstate__(self):
        # a string's hash differs between processes (vector envs pickle): never carry it over
        return {k: v for k, v in self.__dict__.items() if k != "_hash"}

    def __getattr__(self, name):
        # only reached for names that are not attributes: the template's fields read through
        if name in _SCENARIO_FIELDS:
            return getattr(self.template, name)
        raise AttributeError(f"{type(self).__name__!s} has no attribute {name!r}")

    def settings(self) -> dict:
        """The evaluation settings (SETTINGS) as keyword arguments."""
        return {k: getattr(self, k) for k in SETTINGS}

    @property
    def params(self) -> tuple:
        """((symbol, value), ...): the template's parameters that differ from Table 1."""
        return _overrides(self.template.params)

    @property
    def seed_free(self) -> bool:
        """True when the realisation plays no role: a seed-free engine or a measured profile."""
        return _engines.get(self.engine).seed_free or self.template.profile is not None

    def table1(self) -> "Conditions":
        """These conditions with the base vehicle's own (viscous) hangers: the reference design
        every objective is normalised by, whatever the design space."""
        return _TABLE1.get(self, lambda: dataclasses.replace(
            self, mount="viscous", mount_reference=mounts.DEFAULT_REFERENCE, damper_cost=0.0,
            damper_limit=None))

    def with_template(self, **changes) -> "Conditions":
        """These conditions on ``template.replace(**changes)`` (kept: a speed-range env asks for
        the same few speeds again and again)."""
        key = (self, tuple(sorted(changes.items())))
        return _REPLACED.get(key, lambda: dataclasses.replace(
            self, template=self.template.replace(**changes)))

    def base_design(self) -> dict:
        """The base vehicle's design in this design space's variables, every one of them
        (mbs.physics.mounts.base_design: the template's Km1, Km2 and viscous Cm1, Cm2; loss
        factors mounts.RUBBER_ETA and no hydraulic damper). ``evaluate(conditions.base_design(),
        conditions=conditions)`` is the base design's evaluation; ``{**conditions.base_design(),
        "Km1": 2e6}`` changes one variable."""
        return mounts.base_design(self.mount, self.template.params)

    def check_rubber(self) -> None:
        """Refuses rubber hangers (template mount_model "hysteretic") over the viscous design
        space when the template gives no loss factor: the rubber would be the viscous model."""
        p = self.template.params
        if (self.mount == "viscous" and self.template.mount_model == "hysteretic"
                and p.eta1 == 0.0 and p.eta2 == 0.0):
            raise ParameterError(
                "mount_model='hysteretic' with mount='viscous': the designs have no loss factor "
                "(eta1 = eta2 = 0 in the template), so the rubber would be the viscous model; use "
                "mount='elastomer' or 'hydraulic', or give the template's eta1, eta2")
        if (self.template.mount_model == "hysteretic" and _engines.get(self.engine).name == "spectral"
                and (self.mount_reference != mounts.DEFAULT_REFERENCE or p.f_Km != 0.0)):
            raise ParameterError(
                f"mount_reference={self.mount_reference!r} / f_Km: the rubber's reference "
                "frequency anchors the causal rubber of the time-domain engines; the spectral "
                "engine's K (1 + i eta) has none and would ignore it (leave it at 'pitch')")

    def mount_parameters(self, design: dict) -> tuple[dict, dict]:
        """(parameter overrides, the mount's record) of a design in this design space's variables
        (all of them: a design that lacks one is refused, ParameterError)."""
        self.check_rubber()
        return mounts.to_parameters(self.mount, design, self.template.params, self.mount_reference,
                                    self.template.mount_model)

    def scenario(self, design: dict, seed: int | None = None) -> Scenario:
        """The template with the design's parameters and the realisation ``seed`` (None: the
        template's own)."""
        overrides = self.mount_parameters(design)[0]
        return self.base_scenario(seed).with_params(self.template.params.replace(**overrides),
                                                    overrides)

    def base_scenario(self, seed: int | None = None) -> Scenario:
        """The template on its own parameters (no design applied) with the realisation ``seed``."""
        seed = self.realisation(seed)
        if seed == self.template.seed:
            return self.template
        return _SEEDED.get((self, seed), lambda: self.template.replace(seed=seed))

    def realisation(self, seed: int | None) -> int:
        """The irregularity seed a run uses: ``seed``, the template's without one, and the
        template's (0) with a measured profile, which no seed changes."""
        if seed is None or self.template.profile is not None:
            return self.template.seed
        return int(seed)


@functools.lru_cache(maxsize=64)
def _overrides(params: Parameters) -> tuple:
    return tuple((k, v) for k, v in params.as_dict().items() if v != _TABLE1_VALUES[k])


_TABLE1 = BoundedCache(256)
_REPLACED = BoundedCache(256)
_SEEDED = BoundedCache(256)     # Scenarios are frozen: a design's scenario is a copy of one


@dataclass(frozen=True)
class ConditionFields:
    """The conditions as flat fields (the env's keyword arguments): Scenario fields with the
    env's defaults (a 5 s run, ``discard=None``: min(0.5 s, duration / 4)), the base parameter
    overrides ``params`` (("Kpz", 3e5), ...) over Table 1, and the evaluation settings.
    ``conditions()`` gives the Conditions they describe (built, and so checked, at once)."""
    speed_kmh: float = 250.0
    irregularity: str | None = None
    motor: str = "elastic"
    track: str = "ballasted"
    engine: str = DEFAULT_ENGINE
    dt: float = 5e-4
    duration: float = 5.0
    discard: float | None = None      # s; default min(0.5, duration / 4)
    rotor_speed: float | None = None
    params: tuple = ()                  # base parameter overrides, (("Kpz", 3e5), ...)
    newmark_beta: float = 0.25
    irregularity_scale: float = 1.0
    carbody: str = "rigid"
    carbody_modes: int = 2
    wheel_polygons: tuple = ()          # ((wheelset, order, amplitude m[, phase]), ...)
    motor_rotor: str = "lumped"         # "separate": rotor bodies on their bearings (docs/motor-rotor.md)
    mount_model: str = "viscous"        # "hysteretic": rubber hangers K (1 + i eta) (mbs.physics.rubber)
    # the design space (mbs.physics.mounts): what the design's variables mean
    mount: str = "viscous"              # "viscous" | "elastomer" | "hydraulic"
    mount_reference: str | float = mounts.DEFAULT_REFERENCE   # omega_ref: "pitch", "bounce" or Hz
    damper_cost: float = 0.0            # hydraulic: objective added per kN s/m of Ch1 + Ch2
    damper_limit: float | None = None   # hydraulic: N s/m, each Ch above it is penalised

    def __post_init__(self):
        settings = {k: getattr(self, k) for k in SETTINGS}
        check_settings(**settings)      # the settings first, then the Scenario's own checks
        scenario = {f.name: getattr(self, f.name) for f in fields(self)
                    if f.name in _SCENARIO_FIELDS and f.name != "params"}
        scenario.update(params=Parameters().replace(**dict(self.params)),
                        discard=min(0.5, 0.25 * self.duration) if self.discard is None else self.discard,
                        wheel_polygons=tuple(tuple(q) for q in self.wheel_polygons))
        object.__setattr__(self, "_conditions", Conditions(Scenario(**scenario), **settings))

    def conditions(self) -> Conditions:
        return self._conditions

    def table1(self) -> Conditions:
        return self._conditions.table1()

    def base_design(self) -> dict:
        return self._conditions.base_design()

    def mount_parameters(self, design: dict) -> tuple[dict, dict]:
        return self._conditions.mount_parameters(design)

    def scenario(self, design: dict, seed: int | None = None) -> Scenario:
        return self._conditions.scenario(design, seed)

    def base_scenario(self, seed: int | None = None) -> Scenario:
        """The scenario of these conditions on their base parameters (no design applied)."""
        return self._conditions.base_scenario(seed)


class DesignConditions(ConditionFields):
    """Deprecated: the conditions as flat fields; use ``Conditions(Scenario(...), engine=...)``
    or ``evaluate(design, scenario=Scenario(...), engine=...)``, which take any Scenario (a slab
    base, a tread, a preset's parameters, a measured profile). Still works: ``conditions()``
    gives the Conditions, and every function here takes either."""

    def __post_init__(self):
        warnings.warn("envs.DesignConditions is deprecated: use envs.Conditions(Scenario(...), "
                      "engine=...) or evaluate(design, scenario=Scenario(...), engine=...)",
                      DeprecationWarning, stacklevel=3)
        super().__post_init__()


def as_conditions(conditions) -> Conditions:
    """A Conditions from a Conditions or the flat fields (DesignConditions)."""
    if isinstance(conditions, ConditionFields):
        return conditions.conditions()
    if isinstance(conditions, Conditions):
        return conditions
    raise ParameterError(f"conditions must be an envs.Conditions (or DesignConditions), "
                         f"got {type(conditions).__name__}")


def conditions_of(conditions=None, scenario: Scenario | None = None, **kwargs) -> Conditions:
    """The conditions of a call: ``conditions`` as given; else ``scenario`` as the template with
    the settings in ``kwargs`` (SETTINGS only: the other fields belong on the Scenario); else
    the flat fields ``kwargs`` (ConditionFields)."""
    if conditions is not None:
        if scenario is not None:
            raise ParameterError("give conditions= or scenario=, not both")
        return as_conditions(conditions)
    if scenario is not None:
        other = [k for k in kwargs if k not in SETTINGS]
        if other:
            raise ParameterError(f"{', '.join(other)}: with scenario= set them on the Scenario "
                                 f"(scenario.replace(...)); beside it only {', '.join(SETTINGS)} "
                                 f"are taken")
        return Conditions(scenario, **kwargs)
    return ConditionFields(**kwargs).conditions()


def base_design(conditions=None, scenario: Scenario | None = None, **condition_kwargs) -> dict:
    """The base vehicle's design in the conditions' design space, every variable of it
    (Conditions.base_design); the conditions as ``evaluate`` takes them. ``evaluate`` refuses a
    design that lacks a variable of its space, so the base design is asked for by name::

        cond = Conditions(Scenario(), engine="spectral", mount="elastomer")
        evaluate(base_design(cond), conditions=cond)              # Table 1's stiffness, eta 0.1
        evaluate({**base_design(cond), "eta2": 0.2}, conditions=cond)
    """
    return conditions_of(conditions, scenario, **condition_kwargs).base_design()


@dataclass
class Evaluation:
    """The objective of one design: sigmas (the paper's three normalised RMS), objective (the
    weighted normalised terms), the constraints' penalty, total = objective + penalty, the
    metrics (all, or those asked for), the Table 1 baseline's."""
    design: dict
    sigmas: tuple
    objective: float
    metrics: dict
    baseline: dict
    seed: int
    inputs: dict = field(default_factory=dict)
    warnings: tuple = ()        # the engine used outside its validity or converged range
    penalty: float = 0.0
    terms: dict = field(default_factory=dict)
    constraints: dict = field(default_factory=dict)
    cost: float = 0.0           # hydraulic: the damper's cost term (damper_cost)
    references: dict = field(default_factory=dict)   # objective of the reference designs: table1, rubber

    @property
    def total(self) -> float:
        return self.objective + self.penalty + self.cost

    @property
    def gains(self) -> dict:
        """{reference design: 1 - objective / its objective}: the fractional gain of the design's
        objective (without penalty and cost) against Table 1 and the rubber-damped Table 1."""
        return {k: 1.0 - self.objective / v for k, v in self.references.items() if v}

    @property
    def feasible(self) -> bool:
        return all(c["satisfied"] for c in self.constraints.values())


_BASELINES = BoundedCache(BASELINES_KEPT)
_RUBBER = BoundedCache(BASELINES_KEPT)
_FAST_BASELINES = BoundedCache(BASELINES_KEPT)


def baseline_key(conditions, seed: int | None) -> tuple:
    """The Table 1 baseline's cache key: the template with the engine (``table1()``) and the
    realisation, or no realisation where it plays no role (Conditions.seed_free: the spectral
    engine, a measured profile), whose baseline a new seed per episode would otherwise compute
    again every episode."""
    cond = as_conditions(conditions).table1()
    return cond, (None if cond.seed_free else cond.realisation(seed))


def baseline_metrics(conditions, seed: int | None) -> dict:
    """Metrics of the Table 1 design (cached per ``baseline_key``, the most recent
    BASELINES_KEPT of them)."""
    cond = as_conditions(conditions).table1()
    return _BASELINES.get(baseline_key(cond, seed),
                          lambda: simulate(cond.base_scenario(seed), engine=cond.engine,
                                           progress=False).metrics())


def rubber_metrics(conditions, seed: int | None, keys: tuple | None = None) -> dict:
    """Metrics of the rubber-damped Table 1 design (the base stiffness with the loss factor
    mounts.RUBBER_ETA on both hangers, mapped as every elastomer design is), cached as
    baseline_metrics; ``keys`` on the spectral engine: only those (the batch path)."""
    given = as_conditions(conditions)
    cond = dataclasses.replace(given.table1(), mount="elastomer",
                               mount_reference=given.mount_reference)
    design = mounts.rubber_baseline(cond.template.params)

    def compute():
        sc = cond.scenario(design, seed)
        if keys is not None and cond.engine == "spectral":
            fast = _fast_spectral_metrics(sc, keys)
            if fast is not None:
                return fast[0]
        return simulate(sc, engine=cond.engine, progress=False).metrics()
    return _RUBBER.get((baseline_key(cond, seed), cond.mount_reference, keys), compute)


def _fast_baseline(conditions: Conditions, seed: int | None, keys: tuple) -> dict:
    """``keys`` of the Table 1 design by the spectral batch path (cached as baseline_metrics)."""
    cond = conditions.table1()
    return _FAST_BASELINES.get((baseline_key(cond, seed), keys),
                               lambda: _fast_spectral_metrics(cond.base_scenario(seed), keys)[0])


def sigmas_of(metrics: dict, baseline: dict) -> tuple:
    return tuple(metrics[k] / baseline[k] for k in SIGMA_METRICS)


@functools.lru_cache(maxsize=64)
def _valid_keys(conditions: Conditions) -> frozenset:
    return frozenset(available_keys(conditions))


def make_objective(objective=None, constraints=None, constraint_penalty: float = DEFAULT_PENALTY,
                   weights=None, conditions=None) -> Objective:
    """An Objective from its dicts (envs.objective), keys checked against what ``conditions``
    define; ``weights=(w1, w2, w3)`` is the older spelling of an objective on SIGMA_METRICS."""
    if isinstance(objective, Objective):
        return objective
    if weights is not None:
        if objective is not None:
            raise ParameterError("give objective= or weights=, not both")
        w = tuple(weights)
        if len(w) != 3:
            raise ParameterError(f"weights must be three finite non-negative numbers, got {weights!r}")
        objective = dict(zip(SIGMA_METRICS, w))
    valid = None if conditions is None else _valid_keys(as_conditions(conditions))
    return Objective.parse(objective, constraints, constraint_penalty, valid)


def _fast_spectral_metrics(sc: Scenario, keys):
    """(only ``keys`` of a spectral evaluation (mbs.engines.spectral.evaluate_batch), its
    warnings), or None where the batch path does not give them (comfort indices). The warnings
    are the spectral engine's own (contact-loss probability, discretisation), as in solve()."""
    from mbs.physics.discretisation import discretisation_warnings
    from mbs.physics.parameters import plausibility_warnings
    from mbs.engines import spectral
    from mbs.engines.spectral.api import contact_loss_probability, validity_warnings
    if any(k.endswith(("_sperling_z", "_iso2631_z")) or k == "static_wheel_load" for k in keys):
        return None
    wheels = [f"wheel{i}_force_std" for i in range(1, 5)] if sc.motor != "isolated" else []
    values = np.array([[getattr(sc.params, s) for s in spectral.LINEAR_SYMBOLS]])
    out = spectral.evaluate_batch(sc, values, spectral.LINEAR_SYMBOLS,
                                  keys=list(dict.fromkeys(list(keys) + wheels)))
    if out.errors:
        raise ParameterError(out.errors[0][1])
    m = {k: float(v[0]) for k, v in out.items()}
    warnings_ = []
    if wheels:
        P0 = sc.params.wheel_load(sc.motor_rotor == "separate")
        loss = contact_loss_probability(P0, [m[k] for k in wheels])    # one call for the four
        warnings_ = validity_warnings({"static_wheel_load": P0, **{k: m[k] for k in wheels},
                                       **{f"wheel{i}_contact_loss_probability": float(loss[i - 1])
                                          for i in range(1, 5)}})
    return m, (list(warnings_) + list(discretisation_warnings(sc, "spectral"))
               + plausibility_warnings(sc.params))


def damper_terms(cond, record: dict, penalty_weight: float) -> tuple[float, float, dict]:
    """(cost, penalty, margins) of a hydraulic design's dampers Ch1, Ch2: cost = damper_cost x
    (Ch1 + Ch2) in kN s/m; with a damper_limit each Ch above it adds penalty_weight x (Ch / limit
    - 1), as an output constraint does, and is reported as constraint ``damper_Ch1`` / ``_Ch2``."""
    if cond.mount != "hydraulic":
        return 0.0, 0.0, {}
    cost = cond.damper_cost * (record["Ch1"] + record["Ch2"]) / 1e3
    margins, penalty = {}, 0.0
    if cond.damper_limit is not None:
        for k in ("Ch1", "Ch2"):
            lim, val = float(cond.damper_limit), float(record[k])
            margins[f"damper_{k}"] = {"value": val, "limit": lim, "unit": "N s/m", "kind": "absolute",
                                      "margin": (lim - val) / lim, "satisfied": val <= lim}
            penalty += penalty_weight * max(0.0, val / lim - 1.0)
    return float(cost), float(penalty), margins


def _design_metrics(cond: Conditions, sc: Scenario, seed, obj: Objective, all_metrics: bool):
    """(metrics, warnings, baseline, keys) of the design's scenario ``sc``: every output, or on
    the spectral engine without ``all_metrics`` only SIGMA_METRICS and the objective's keys (the
    batch path; ``keys`` names them, else None), with the baseline's values of the same keys by
    the same path, so that Table 1 scores exactly its weights and sits exactly on a limit of
    1 x Table 1."""
    base = baseline_metrics(cond, seed)
    if not all_metrics and cond.engine == "spectral":
        keys = tuple(dict.fromkeys(list(SIGMA_METRICS) + obj.keys))
        fast = _fast_spectral_metrics(sc, keys)
        if fast is not None:
            return fast[0], fast[1], {**base, **_fast_baseline(cond, seed, keys)}, keys
    res = simulate(sc, engine=cond.engine, progress=False)
    return res.metrics(), getattr(res, "warnings", ()), base, None


def evaluate(design: dict, seed: int | None = None, weights=None, conditions=None, objective=None,
             constraints=None, constraint_penalty: float = DEFAULT_PENALTY,
             all_metrics: bool = False, rubber: bool | None = None,
             scenario: Scenario | None = None, **condition_kwargs) -> Evaluation:
    """Objective (lower is better) of a design in the conditions' design space
    (``mount``: {"Km1", "Km2", "Cm1", "Cm2"} viscous, {"Km1", "Km2", "eta1", "eta2"}
    elastomer, + {"Ch1", "Ch2"} hydraulic; mbs.physics.mounts), every variable of it given (a
    design that lacks one is refused; ``base_design(conditions)`` is the base vehicle's, to
    evaluate or to change a variable of; other parameter symbols may be added): by default the paper's
    s1 + s2 + s3 (``weights`` scale them), or ``objective={key: weight}`` with ``constraints``
    (envs.objective; an Objective from ``make_objective`` skips the parsing). ``all_metrics``:
    every output in ``metrics`` (True), or, on the spectral engine, only what the objective and
    constraints need (False, the default; the time-domain engines give every output anyway).

    The conditions: ``scenario=Scenario(...)`` (any Scenario: its parameters are the base
    vehicle the design overrides) with the settings ``engine``, ``mount``, ``mount_reference``,
    ``damper_cost``, ``damper_limit`` as keywords; or ``conditions=Conditions(...)``; or the env's
    flat keywords (``speed_kmh=...``, ``params=(("Kpz", 3e5),)``; ConditionFields).

    The objective is normalised by the base design (its viscous hangers, whatever the design
    space); ``references`` holds the objective of Table 1 (the sum of the weights) and, with
    ``rubber`` (default: on the spectral engine only, where it costs one cached evaluation), of
    the rubber-damped Table 1 (the same stiffness, eta = 0.1); ``gains`` compares against both.
    ``inputs["params"]`` holds the Km1, Km2, Cm1, Cm2 the engine used, ``inputs["mount"]`` the
    design space's record (loss factors, reference frequency, the elastomer's and the damper's
    share of Cm). A hydraulic design's damper cost and limit enter ``cost`` and ``penalty``;
    ``total`` = objective + penalty + cost.

    ``seed`` is the irregularity realisation itself (None: the template's own, 0 by default),
    which the env reports as ``info["irregularity_seed"]``: it is not the seed given to
    ``env.reset`` (the env draws its realisation from that). To reproduce an env step, pass
    ``seed=info["irregularity_seed"]``. Raises ParameterError for an invalid design or key and
    SolverError if the simulation fails.
    """
    cond = conditions_of(conditions, scenario, **condition_kwargs)
    seed = cond.realisation(seed)
    obj = make_objective(objective, constraints, constraint_penalty, weights, cond)
    record = cond.mount_parameters(design)[1]       # refuses a design outside its space first
    rubber = cond.engine == "spectral" if rubber is None else bool(rubber)
    with single_thread():          # metrics too: see mbs.util.blas
        sc = cond.scenario(design, seed)
        m, warns, base, keys = _design_metrics(cond, sc, seed, obj, all_metrics)
        references = {"table1": float(sum(w for _, w in obj.weights))}
        if rubber:
            references["rubber"] = obj.score(rubber_metrics(cond, seed, keys), base)[0]
    missing = [k for k in obj.keys if m.get(k) is None]
    if missing:
        raise ParameterError(f"the design's result has no value for {missing} (not defined for these "
                             f"conditions); valid keys: {', '.join(sorted(_valid_keys(cond)))}")
    value, penalty, terms, margins = obj.score(m, base)
    cost, d_penalty, d_margins = damper_terms(cond, record, obj.penalty)
    if record.get("reference_clamped"):
        lo, hi = mounts.REFERENCE_RANGE_HZ
        warns = list(warns) + [
            f"the mount's reference frequency lies outside {lo:g}-{hi:g} Hz; its elastomer damping "
            f"is mapped at {record['reference_hz']:.3g} Hz (mbs.physics.mounts)"]
    inputs = {**sc.inputs(), "mount": record}
    return Evaluation(dict(design), sigmas_of(m, base), value, m, base, seed, inputs, tuple(warns),
                      penalty=penalty + d_penalty, terms=terms, constraints={**margins, **d_margins},
                      cost=cost, references=references)


def on_bound(design: dict, bounds: dict, tol: float = BOUND_TOL) -> dict:
    """{parameter: "lower" | "upper"} for the design values within ``tol`` (in action units,
    the log-uniform map of the env) of a bound of ``bounds`` {name: (lo, hi)}."""
    out = {}
    for name, (lo, hi) in bounds.items():
        if name not in design:
            continue
        a = 2.0 * math.log(design[name] / lo) / math.log(hi / lo) - 1.0
        if a <= -1.0 + tol:
            out[name] = "lower"
        elif a >= 1.0 - tol:
            out[name] = "upper"
    return out


def evaluate_over_speeds(design: dict, speeds, seed: int | None = None, weights=None,
                         conditions=None, objective=None, constraints=None,
                         constraint_penalty: float = DEFAULT_PENALTY,
                         scenario: Scenario | None = None, **condition_kwargs):
    """Speed-averaged objective for robust design: the mean of ``evaluate`` (objective plus
    penalty) over ``speeds`` (km/h), each normalised by the Table 1 design at its own speed.
    The conditions as ``evaluate`` takes them; each speed replaces the template's.
    Returns (mean objective, [Evaluation per speed])."""
    base = conditions_of(conditions, scenario, **condition_kwargs)
    speeds = [float(v) for v in speeds]
    if not speeds:
        raise ParameterError("speeds must name at least one speed (km/h)")
    evals = [evaluate(design, seed, weights, base.with_template(speed_kmh=v), objective,
                      constraints, constraint_penalty) for v in speeds]
    return float(np.mean([e.total for e in evals])), evals
