"""The design objective and constraints of MotorSuspension-v0 and ``envs.evaluate``.

Objective: ``{output key: weight}``; each term is the key's value for the design divided by its
value for the Table 1 design under the same conditions (and irregularity realisation), so the
Table 1 design scores the sum of the weights. Lower is better.

Constraints: ``{output key: upper limit}``. A limit is

* a number, or a string ending in ``x`` (``1.1``, ``"1.1x"``): a ratio to the Table 1 value;
* a string with a unit (``"5 mm"``, ``"3 kN"``, ``"2.5 m/s2"``): an absolute limit, in a unit of
  the key's quantity (m, mm; N, kN; m/s2; rad/s2; "-" for indices without a unit), as the
  output catalogue (mbs.analysis.outputs) declares the key's unit.

The penalty of a design is ``penalty * sum(max(0, value / limit - 1))`` over the constraints (the
relative violation; ``penalty`` default 10: a 10 % excess costs 1, a third of the Table 1 design's
default objective), added to the objective. ``margins`` gives each constraint's value, limit and
relative margin (limit - value) / limit (negative: violated).

Keys are checked against the outputs the engine reports for the conditions (``available_keys``):
an unknown key, or one the motor option does not define (None, e.g. the hangers of the lumped
motor), is refused with the list of valid keys.
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass

import numpy as np

from mbs import ParameterError
from mbs.analysis import outputs

DEFAULT_OBJECTIVE = {"motor1_z_acc_rms": 1.0, "motor1_pitch_acc_rms": 1.0, "motor1_clearance_rms": 1.0}
DEFAULT_PENALTY = 10.0

def key_unit(key: str) -> str | None:
    """The SI unit of an output key ('m', 'N', 'm/s2', 'rad/s2', '-' ...), from the output
    catalogue (mbs.analysis.outputs); None for a key it does not declare."""
    return outputs.unit_of(key)


def _parse_limit(key: str, spec) -> tuple[str, float]:
    """('ratio', r) or ('absolute', value in SI) of a constraint's limit."""
    if isinstance(spec, (int, float, np.integer, np.floating)) and not isinstance(spec, bool):
        kind, value = "ratio", float(spec)
    elif isinstance(spec, str):
        text = spec.strip()
        mt = re.fullmatch(r"([-+0-9.eE]+)\s*[x×]", text)
        ma = re.fullmatch(r"([-+0-9.eE]+)\s*(\S*)", text)
        if mt:
            kind, value = "ratio", float(mt.group(1))
        elif ma:
            unit = key_unit(key)
            if unit is None:
                raise ParameterError(f"constraint on {key!r}: unknown output key; the output "
                                     "catalogue (mbs.analysis.outputs) declares no such metric")
            factors = outputs.UNITS.get(unit, {unit: 1.0})
            if ma.group(2) not in factors:
                raise ParameterError(
                    f"constraint on {key!r}: unit {ma.group(2)!r} is not a unit of its quantity; "
                    f"use one of {[u for u in factors if u]} or a ratio to Table 1 such as 1.1 or '1.1x'")
            try:
                kind, value = "absolute", float(ma.group(1)) * factors[ma.group(2)]
            except ValueError:
                raise ParameterError(f"constraint on {key!r}: cannot read the number in {spec!r}") from None
        else:
            raise ParameterError(f"constraint on {key!r}: cannot read {spec!r}; give a ratio to Table 1 "
                                 f"(1.1 or '1.1x') or a value with a unit ('5 mm')")
    else:
        raise ParameterError(f"constraint on {key!r} must be a number (ratio to Table 1) or a string "
                             f"with a unit, got {spec!r}")
    if not (math.isfinite(value) and value > 0):
        raise ParameterError(f"constraint on {key!r}: the limit must be positive and finite, got {spec!r}")
    return kind, value


@dataclass(frozen=True)
class Objective:
    """Parsed objective weights and constraints (see the module docstring)."""
    weights: tuple          # ((key, weight), ...)
    constraints: tuple      # ((key, kind 'ratio'|'absolute', value), ...)
    penalty: float = DEFAULT_PENALTY

    @classmethod
    def parse(cls, objective=None, constraints=None, penalty: float = DEFAULT_PENALTY,
              valid_keys=None) -> "Objective":
        objective = DEFAULT_OBJECTIVE if objective is None else objective
        constraints = constraints or {}
        if not isinstance(objective, dict) or not objective:
            raise ParameterError(f"objective must be a non-empty dict {{output key: weight}}, got {objective!r}")
        if not isinstance(constraints, dict):
            raise ParameterError(f"constraints must be a dict {{output key: limit}}, got {constraints!r}")
        if valid_keys is not None:
            valid = set(valid_keys)
            for what, keys in (("objective", objective), ("constraints", constraints)):
                bad = [k for k in keys if k not in valid]
                if bad:
                    raise ParameterError(f"{what}: unknown or undefined output key(s) {bad}; valid keys "
                                         f"for these conditions: {', '.join(sorted(valid))}")
        weights = []
        for key, w in objective.items():
            try:
                w = float(w)
            except (TypeError, ValueError):
                w = math.nan
            if not (math.isfinite(w) and w >= 0):
                raise ParameterError(f"objective weight of {key!r} must be finite and >= 0, got {objective[key]!r}")
            weights.append((key, w))
        if not sum(w for _, w in weights) > 0:
            raise ParameterError("objective: at least one weight must be positive")
        if not (math.isfinite(penalty) and penalty >= 0):
            raise ParameterError(f"constraint_penalty must be finite and >= 0, got {penalty!r}")
        cons = tuple((key, *_parse_limit(key, spec)) for key, spec in constraints.items())
        return cls(tuple(weights), cons, float(penalty))

    @property
    def keys(self) -> list[str]:
        """Every output key the objective and the constraints need."""
        return list(dict.fromkeys([k for k, _ in self.weights] + [k for k, *_ in self.constraints]))

    def terms(self, metrics: dict, baseline: dict) -> dict:
        """{key: {weight, value, table1, normalised}} of the objective."""
        out = {}
        for key, w in self.weights:
            b = baseline[key]
            if not (b is not None and b > 0):
                raise ParameterError(f"objective term {key!r} cannot be normalised: its Table 1 value is {b!r}")
            out[key] = {"weight": w, "value": float(metrics[key]), "table1": float(b),
                        "normalised": float(metrics[key]) / float(b)}
        return out

    def margins(self, metrics: dict, baseline: dict) -> dict:
        """{key: {value, limit (SI), unit, kind, margin, satisfied}} of the constraints."""
        out = {}
        for key, kind, v in self.constraints:
            if kind == "ratio":
                b = baseline[key]
                if not (b is not None and b > 0):
                    raise ParameterError(f"constraint {key!r} is a ratio to Table 1, whose value is {b!r}")
                limit = v * float(b)
            else:
                limit = v
            value = float(metrics[key])
            out[key] = {"value": value, "limit": limit, "unit": key_unit(key), "kind": kind,
                        "margin": (limit - value) / limit, "satisfied": value <= limit}
        return out

    def score(self, metrics: dict, baseline: dict):
        """(objective, penalty, terms, margins)."""
        terms = self.terms(metrics, baseline)
        margins = self.margins(metrics, baseline)
        objective = sum(t["weight"] * t["normalised"] for t in terms.values())
        # -margin = value / limit - 1, the relative violation
        penalty = self.penalty * sum(max(0.0, -c["margin"]) for c in margins.values())
        return float(objective), float(penalty), terms, margins


def score_arrays(obj: Objective, metrics: dict, baseline: dict) -> dict:
    """Objective.score over many designs at once: ``metrics`` {key: (n,) array} (e.g. from
    mbs.engines.spectral.evaluate_batch), ``baseline`` the Table 1 metrics. Returns {"objective",
    "penalty", "total", "feasible": (n,) arrays, "margins": {key: (n,) relative margins}}."""
    objective = sum(w * np.asarray(metrics[k], dtype=float) / float(baseline[k]) for k, w in obj.weights)
    margins = {}
    for key, kind, v in obj.constraints:
        limit = v * float(baseline[key]) if kind == "ratio" else v
        margins[key] = (limit - np.asarray(metrics[key], dtype=float)) / limit
    viol = sum((np.maximum(0.0, -m) for m in margins.values()), np.zeros_like(objective))
    feasible = np.all([m >= 0 for m in margins.values()], axis=0) if margins else np.ones_like(objective, bool)
    return {"objective": objective, "penalty": obj.penalty * viol, "total": objective + obj.penalty * viol,
            "feasible": feasible, "margins": margins}


def available_keys(conditions) -> list[str]:
    """The output keys an engine reports for ``conditions`` (envs.motor_suspension
    DesignConditions), without None values: for the spectral engine those of its Table 1 result
    (milliseconds); for a time-domain engine those of a Result of zero histories of the same
    scenario (no simulation)."""
    sc = conditions.base_scenario(0)
    if conditions.engine == "spectral":
        from mbs import simulate
        m = simulate(sc, engine="spectral", progress=False).metrics()
    else:
        from mbs.analysis.results import Result
        from mbs.physics.vehicle import coords
        full = coords(sc.bending_modes, sc.motor_rotor)
        zero = np.zeros((8, len(full)))
        has_wheels = sc.motor != "isolated"
        w = np.zeros((8, 4)) if has_wheels else None
        m = Result(inputs=sc.inputs(), engine=conditions.engine, t=np.arange(8) * sc.dt, x=zero,
                   v=zero, a=zero, P=None if w is None else w + 1.0, zr=w, zv=w,
                   static_wheel_load=1.0 if has_wheels else None,
                   coords=full).metrics()
    return [k for k, v in m.items() if v is not None and not isinstance(v, bool)]
