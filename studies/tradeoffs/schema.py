"""The typed results of the trade-off study: what ``results.json`` holds, one dataclass per part.

The JSON layout is the one the study has always written (docs/tradeoffs/results.json of earlier
runs reads back unchanged), so there is no version key: ``Results.from_dict(json.load(f))``
checks every field against its declared type and names the first one that is missing, unknown
or of the wrong type (``SchemaError``), and ``to_dict()`` writes the same keys in the same order.

Units: metrics are in the units of ``mbs.analysis`` (accelerations m/s², rad/s²; forces and
DELs N; travels, sags and clearances m). "normalised" values are ratios to the Table 1 design in
the same scenario [-]; speeds km/h; stiffnesses N/m; dampings N s/m; loss factors [-];
frequencies Hz. Maps keyed by a metric, a design variable, a speed (``str(int(km/h))``) or a
mount technology stay dicts: their keys are data, not fields.
"""
from __future__ import annotations

import dataclasses
import json
import types
import typing
from dataclasses import dataclass, field
from typing import Any, Optional, Union

Metrics = dict[str, float]          # {metric: value in its unit (mbs.analysis)}
Design = dict[str, float]           # {design variable: value}: Km N/m, Cm/Ch N s/m, eta [-]


class SchemaError(ValueError):
    """A results file that does not match the schema; the message names the field."""


# --- the codec: every dataclass below converts by its field types ---------------------------
def _key(f: dataclasses.Field) -> str:
    return f.metadata.get("key", f.name)


def _encode(value: Any) -> Any:
    if dataclasses.is_dataclass(value):
        return value.to_dict()
    if isinstance(value, dict):
        return {k: _encode(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_encode(v) for v in value]
    if hasattr(value, "item"):          # a numpy scalar that slipped in: JSON has no such type
        return value.item()
    return value


def _fail(where: str, what: str):
    raise SchemaError(f"results: {where}: {what}")


def _decode(tp: Any, value: Any, where: str) -> Any:
    origin, args = typing.get_origin(tp), typing.get_args(tp)
    if origin in (Union, types.UnionType):
        if value is None and type(None) in args:
            return None
        for arg in (a for a in args if a is not type(None)):
            try:
                return _decode(arg, value, where)
            except SchemaError:
                continue
        _fail(where, f"expected {tp}, got {type(value).__name__} {value!r:.60}")
    if isinstance(tp, type) and dataclasses.is_dataclass(tp):
        return tp.from_dict(value, where)
    if origin is dict:
        if not isinstance(value, dict):
            _fail(where, f"expected a mapping, got {type(value).__name__}")
        return {k: _decode(args[1], v, f"{where}[{k!r}]") for k, v in value.items()}
    if origin in (list, tuple):
        if not isinstance(value, (list, tuple)):
            _fail(where, f"expected a list, got {type(value).__name__}")
        if origin is tuple and not (len(args) == 2 and args[1] is Ellipsis):
            if len(value) != len(args):
                _fail(where, f"expected {len(args)} items, got {len(value)}")
            return tuple(_decode(a, v, f"{where}[{i}]") for i, (a, v) in enumerate(zip(args, value)))
        items = [_decode(args[0], v, f"{where}[{i}]") for i, v in enumerate(value)]
        return tuple(items) if origin is tuple else items
    if tp is float:
        # an integer is a float that JSON wrote without a point; a bool is not a number here
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            return float(value)
    elif tp is int:
        if isinstance(value, int) and not isinstance(value, bool):
            return value
    elif tp in (bool, str):
        if isinstance(value, tp):
            return value
    else:
        raise TypeError(f"schema type {tp!r} at {where} has no decoder")
    _fail(where, f"expected {tp.__name__}, got {type(value).__name__} {value!r:.60}")


class Record:
    """A dataclass that converts to and from its JSON object: fields in declaration order,
    the JSON key the field's name (or its ``metadata["key"]``), a None optional field left out."""

    def to_dict(self) -> dict:
        out = {}
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            if v is None and f.default is None:
                continue
            out[_key(f)] = _encode(v)
        return out

    @classmethod
    def from_dict(cls, data: Any, where: str = "") -> "Record":
        """The record of ``data`` (parsed JSON); SchemaError naming the field (``where`` is the
        path to it, for the message) if a field is missing, unknown or of the wrong type."""
        name = where or cls.__name__
        if not isinstance(data, dict):
            _fail(name, f"expected an object ({cls.__name__}), got {type(data).__name__}")
        hints = typing.get_type_hints(cls)
        fields = dataclasses.fields(cls)
        unknown = set(data) - {_key(f) for f in fields}
        if unknown:
            _fail(name, f"unknown field(s) {sorted(unknown)} for {cls.__name__}")
        kw = {}
        for f in fields:
            k = _key(f)
            path = f"{where}.{k}" if where else k
            if k not in data:
                if f.default is not dataclasses.MISSING or f.default_factory is not dataclasses.MISSING:
                    continue
                _fail(path, f"missing field {k!r} of {cls.__name__}")
            kw[f.name] = _decode(hints[f.name], data[k], path)
        return cls(**kw)


# --- the parts ----------------------------------------------------------------------------------
class ResultsFile(Record):
    """A record that is a whole results.json: its text and its reading back."""

    def dumps(self) -> str:
        return json.dumps(self.to_dict(), indent=1)

    def save(self, path: str) -> None:
        """Writes ``dumps()`` to ``path`` atomically (a reader never sees half a file)."""
        from mbs.util.fileio import atomic_write
        with atomic_write(path, "w") as f:
            f.write(self.dumps())

    @classmethod
    def load(cls, path: str):
        """The results of a results.json; SchemaError naming the file and the field."""
        with open(path) as f:
            data = json.load(f)
        try:
            return cls.from_dict(data)
        except SchemaError as e:
            raise SchemaError(f"{path}: {e}") from None


@dataclass
class Config(Record):
    """The run's sizes (``--quick`` or the full run)."""
    quick: bool
    pop: int                        # NSGA-II population (Pareto front)
    gens: int                       # NSGA-II generations
    cma: int                        # CMA-ES evaluations per nominal optimum
    grid: int                       # landscape points per axis (Km1 x Km2)
    sens: int                       # points per one-at-a-time sensitivity
    robust_per_combo: int           # scenarios per speed x spectrum in the robust set
    robust_budget: int              # robust CMA-ES evaluations per start (4 variables; scaled)
    robust_starts: int              # robust searches (best starts) for 4-variable spaces
    robust_starts_hydraulic: int    # robust searches for the 6-variable hydraulic space
    check_per_combo: int            # scenarios per speed x spectrum in the check set
    seeds: tuple[int, ...]          # time-domain irregularity seeds
    td_speeds: tuple[float, ...]    # time-domain speeds, km/h
    td_duration: float              # time-domain run length, s
    td_discard: float               # time-domain start-up discarded, s
    engines: tuple[str, ...]        # time-domain engines (the first runs every speed)
    damper_cost: float              # motor objective per kN s/m of Ch1 + Ch2 [-]
    hyst_n: int                     # frequencies of the hysteretic check


@dataclass
class MountRecord(Record):
    """mbs.physics.mounts.to_parameters' record of a design (the viscous one: technology only)."""
    technology: str
    mount_model: Optional[str] = None       # "hysteretic": the rubber reached the engines as eta1, eta2
    reference: Optional[str] = None         # the mode whose frequency maps eta to Cm
    reference_hz: Optional[float] = None    # that frequency, Hz
    reference_clamped: Optional[bool] = None
    eta1: Optional[float] = None            # loss factors [-]
    eta2: Optional[float] = None
    Cm1_elastomer: Optional[float] = None   # the rubber's equivalent damping, N s/m
    Cm2_elastomer: Optional[float] = None
    Cm1: Optional[float] = None             # total damping (rubber + damper), N s/m
    Cm2: Optional[float] = None
    Ch1: Optional[float] = None             # hydraulic damper, N s/m
    Ch2: Optional[float] = None


@dataclass
class DesignResult(Record):
    """One design of a space under one scenario (common.describe)."""
    design: Design                  # the space's variables
    physical: Design                # the Km1, Km2 [N/m], Cm1, Cm2 [N s/m] it means
    mount: MountRecord
    total: float                    # objective + penalty + cost [-]
    objective: float                # motor objective (s1 + s2 + s3) / 3, normalised [-]
    penalty: float                  # constraint penalty [-]
    cost: float                     # hydraulic damper cost [-]
    feasible: bool
    margins: dict[str, float]       # {constraint: 1 - value / limit} [-]; < 0 violated
    on_bound: dict[str, str]        # {variable: "lower" | "upper"}
    metrics: Metrics


@dataclass
class Baselines(Record):
    table1: DesignResult            # the paper's Table 1 (viscous)
    rubber: DesignResult            # Table 1's stiffness as rubber, eta = 0.1


@dataclass
class DenHartogCheck(Record):
    """Den Hartog's tuning evaluated at one speed."""
    F: list[float]                  # [motor, frame, DEL, wheel], normalised [-]
    feasible: bool
    metrics: Metrics


@dataclass
class ParetoFront(Record):
    values: list[list[float]]       # (n, 4) Km1, Km2 [N/m], Cm1, Cm2 [N s/m]
    F: list[list[float]]            # (n, 4) motor, frame, DEL, wheel, normalised [-]


@dataclass
class SpeedResults(Record):
    """The nominal studies at one speed (the default spectrum)."""
    table1: Metrics                 # Table 1's metrics (the normalisation)
    baselines: Baselines
    recommended: dict[str, DesignResult]    # {mount: the constrained optimum}
    motor_only: DesignResult        # the viscous optimum of the motor objective alone
    den_hartog: dict[str, DenHartogCheck]   # {"bounce" | "pitch": check}
    motor_only_objectives: list[float]      # [motor, frame, DEL, wheel] of motor_only [-]
    pareto: ParetoFront
    evaluations: int                # spectral evaluations at this speed


@dataclass
class DenHartogTuning(Record):
    """Den Hartog's absorber against the frame's bounce or pitch (viscous.den_hartog)."""
    frame_hz: float
    frame_damping_ratio: float      # [-]
    mass_ratio: float               # [-]
    absorber_hz: float
    absorber_damping_ratio: float   # [-]
    design: Design                  # Km1, Km2, Cm1, Cm2
    static_sag_mm: float            # mm
    on_bound_or_outside: dict[str, str]     # {variable: "below" | "inside" | "above"}


@dataclass
class Sensitivity(Record):
    """One variable varied about Table 1 (250 km/h); every list over ``values``."""
    values: list[float]             # the variable's values (N/m or N s/m)
    motor: list[float]              # normalised [-]
    frame: list[float]
    del_: list[float] = field(metadata={"key": "del"})     # hanger DEL, normalised [-]
    wheel: list[float]
    sigmas: list[list[float]]       # s1, s2, s3 normalised [-]


@dataclass
class RobustScenario(Record):
    """One scenario of the robust set."""
    speed: float                    # km/h
    spectrum: str                   # irregularity spectrum
    params: tuple[tuple[str, float], ...]   # the perturbed parameters (name, value), sorted
    factors: dict[str, float]       # {parameter: factor on Table 1} [-]


@dataclass
class Spread(Record):
    """A design's totals (objective + penalty + cost, normalised [-]) over a scenario set."""
    mean: float
    std: float
    worst: float
    best: float
    robust: float                   # mean + ROBUST_K std
    objective_mean: float           # the objective alone
    feasible_fraction: float        # of the scenarios [-]
    totals: list[float]             # per scenario


@dataclass
class StartSpread(Record):
    design: Design
    all: Spread                     # over the robust set
    check: Spread                   # over the check set


@dataclass
class NominalSpread(StartSpread):
    own_speed: Spread               # over the robust set's scenarios at the design's speed


@dataclass
class SearchStart(Record):
    label: str
    design: Design
    robust: float                   # its mean + 2 std over the set [-]


@dataclass
class SearchRun(Record):
    start: str                      # the start's label
    start_robust: float             # [-]
    robust: float                   # the run's best [-]
    design: Design


@dataclass
class RobustSearch(Record):
    """The multistart CMA-ES of a space's robust optimum."""
    starts: list[SearchStart]
    runs: list[SearchRun]
    from_start: str                 # the label of the start whose run gave the optimum
    budget_per_start: int           # evaluations
    evaluations: int                # in all (starts included)


@dataclass
class RobustSpace(Record):
    """One design space over the scenario set."""
    robust_design: Design
    robust_physical: Design         # Km1, Km2, Cm1, Cm2 on Table 1's vehicle
    robust_mount: MountRecord
    robust_on_bound: dict[str, str]
    robust_search: RobustSearch
    start_spreads: dict[str, StartSpread]   # {start label: spread} of the other spaces' optima
    robust_spread: Spread
    robust_check: Spread
    table1: Spread
    table1_check: Spread
    rubber: Spread
    rubber_check: Spread
    nominal: dict[str, NominalSpread]       # {speed: the nominal optimum's spreads}
    robust_own_speed: dict[str, Spread]     # {speed: the robust optimum at that speed's scenarios}
    robust_nominal: dict[str, DesignResult]  # {speed: the robust optimum at the nominal point}


@dataclass
class RobustResults(Record):
    scenarios: list[RobustScenario]
    check_scenarios: list[RobustScenario]
    k: float                        # robust objective = mean + k std
    spread: float                   # +- share on the perturbed parameters [-]
    perturbed: tuple[str, ...]
    spectra: tuple[str, ...]
    per_space: dict[str, RobustSpace]


@dataclass
class HystereticGap(Record):
    """The elastomer as hysteretic against its equivalent viscous damping (hysteretic.py)."""
    label: str
    design: Design                  # Km1, Km2, eta1, eta2
    speed: float                    # km/h
    rms_ratio: dict[str, float]     # {signal: RMS hysteretic / equivalent viscous} [-]
    reference_hz: float             # the mapping frequency, Hz


@dataclass
class TimeDomainRun(Record):
    """One time-domain run: random profile (seed, duration, discard set) or a shock case."""
    kind: str                       # "random" or an mbs.shock case
    speed: float                    # km/h
    label: str                      # the design's label
    design: Design                  # Km, Cm overrides ({} for Table 1)
    engine: str
    seed: Optional[int] = None
    duration: Optional[float] = None    # s
    discard: Optional[float] = None     # s
    metrics: Metrics = field(kw_only=True)      # required: after the optional fields in the JSON


@dataclass
class WallTimes(Record):
    nominal: float                  # s
    spectral: float                 # s
    total: Optional[float] = None   # s; absent in the checkpoint before the time domain


@dataclass
class Results(ResultsFile):
    """Everything results.json holds."""
    quick: bool
    note: str
    config: Config
    constraints: dict[str, Union[float, str]]   # {metric: ratio to Table 1 | "5 mm"}
    motor_objective: dict[str, float]           # {metric: weight}
    penalty: float
    damper_cost_per_kNs_per_m: float
    mount_reference: str
    speeds: dict[str, SpeedResults]             # {str(int(km/h)): results}
    machine: str
    den_hartog: dict[str, DenHartogTuning]      # {"bounce" | "pitch": tuning}
    sensitivity_250: dict[str, Sensitivity]     # {variable: sweep}
    robust: RobustResults
    hysteretic: list[HystereticGap]
    wall_s: WallTimes
    time_domain: list[TimeDomainRun]


# --- the elastomer and hydraulic optima with hysteretic rubber (studies.tradeoffs.rubber) ----
@dataclass
class RubberSpeed(Record):
    """One speed: per mount model ("viscous": the stand-in Cm = eta K / omega_ref, "hysteretic":
    K (1 + i eta)) the baselines under it; per design space the constrained optimum searched
    under each model, each evaluated under both."""
    table1: dict[str, Metrics]                  # {model: Table 1's metrics (the normalisation)}
    rubber: dict[str, DesignResult]             # {model: the rubber-damped Table 1 under it}
    optima: dict[str, dict[str, dict[str, DesignResult]]]  # {space: {searched under: {evaluated under: it}}}
    evaluations: dict[str, int]                 # {model: spectral evaluations at this speed}


@dataclass
class PublishedCheck(Record):
    """The viscous searches rerun here against the study's published results.json."""
    path: str
    note: str
    max_design_rel: Optional[float] = None      # largest relative difference of a design variable [-]
    max_objective_abs: Optional[float] = None   # largest difference of the objective [-]


@dataclass
class RubberResults(ResultsFile):
    """Everything the rerun's results.json holds."""
    quick: bool
    note: str
    models: tuple[str, ...]                     # the mount models compared
    hysteretic: str                             # the spectral engine's rubber ("exact": K (1 + i eta))
    spaces: tuple[str, ...]
    speeds: dict[str, RubberSpeed]              # {str(int(km/h)): results}
    study_speeds: tuple[float, ...]             # the trade-off study's speeds, km/h
    reductions: list[str]                       # what was run short of the study, and why ([] none)
    budget: int                                 # CMA-ES evaluations per optimum
    seed: int
    constraints: dict[str, Union[float, str]]
    motor_objective: dict[str, float]
    penalty: float
    damper_cost_per_kNs_per_m: float
    mount_reference: str
    published: PublishedCheck
    machine: str                                # cores and load when the run started
    machine_end: str                            # ... and when it ended
    wall_s: float                               # s
