"""The output catalogue: every signal and metric the engines report, declared once.

As ``Parameters`` declares the inputs, this module declares the outputs: each entry is a key
pattern with its SI unit, quantity, body, what it is computed from and which kinds of engine
give it. The Result and the spectral engine's output rows (``linear_signals``), the summary
table's unit conversions, the plots' axis labels, the JSON's ``units`` and the objective's unit
checks (``unit_of``, ``UNITS``) all read it.

Patterns use placeholders: ``{i}`` a motor, wheelset or wheel (1-4), ``{j}`` a bogie frame
(1-2), ``{k}`` a car body bending mode (1, 2, ...), ``{hanger}`` ``km1`` or ``km2``,
``{bearing}`` ``outer`` or ``inner``; ``{d}`` in a kinematic signal is ``disp``, ``vel`` or
``acc`` (the unit follows: m, m/s, m/s2 or rad, rad/s, rad/s2).

Engine kinds: ``time`` (histories: newmark, exudyn and any registered time-domain engine) and
``spectral`` (expected values of the linearised model). A metric a configuration does not have
(the hangers of the lumped motor, the wheels of the isolated motors) is None, not missing.

Adding a metric is one ``register_metric(Metric(...))``: its ``compute(result)`` returns
``{key: value}``; it then appears in every Result's metrics, the JSON's units, the objective's
keys and (with ``summary=``) the summary table. docs/architecture.md has the recipe.
"""
from __future__ import annotations

import functools
import re
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from . import rotor_health
from ..physics.parameters import GRAVITY, Parameters
from ..physics.vehicle import (COORDS, body_of, carbody_point_weights,
                               floor_points, frame_point_weights, hanger_frame_points)
from ..util.errors import ParameterError

TIME, SPECTRAL = "time", "spectral"
BOTH = frozenset({TIME, SPECTRAL})
TIME_ONLY = frozenset({TIME})
SPECTRAL_ONLY = frozenset({SPECTRAL})

# SI unit -> {unit a user may write: factor to SI}; the first is the SI unit itself
UNITS = {
    "m": {"m": 1.0, "mm": 1e-3},
    "m/s": {"m/s": 1.0, "mm/s": 1e-3},
    "m/s2": {"m/s2": 1.0, "m/s^2": 1.0, "m/s²": 1.0, "mm/s2": 1e-3, "mm/s^2": 1e-3,
             "mm/s²": 1e-3, "g": GRAVITY},
    "rad": {"rad": 1.0, "mrad": 1e-3},
    "rad/s": {"rad/s": 1.0},
    "rad/s2": {"rad/s2": 1.0, "rad/s^2": 1.0, "rad/s²": 1.0},
    "N": {"N": 1.0, "kN": 1e3},
    "s": {"s": 1.0, "ms": 1e-3},
    "-": {"-": 1.0, "": 1.0},
}
# how a unit is printed on an axis or in a table
DISPLAY = {"m/s2": "m/s²", "rad/s2": "rad/s²", "mm/s2": "mm/s²"}

_PLACEHOLDERS = {"i": "[1-4]", "j": "[12]", "k": "[1-9][0-9]*", "hanger": "km[12]",
                 "bearing": "outer|inner", "d": "disp|vel|acc"}
_KINEMATIC = {"disp": "", "vel": "/s", "acc": "/s2"}


def factor(si_unit: str, unit: str) -> float:
    """Factor from ``unit`` to ``si_unit`` (e.g. factor('m', 'mm') = 1e-3); a unit of another
    quantity is refused naming the allowed ones."""
    factors = UNITS.get(si_unit, {si_unit: 1.0})
    if unit not in factors:
        raise ParameterError(f"unit {unit!r} is not a unit of {si_unit!r}; use one of "
                             f"{[u for u in factors if u]}")
    return factors[unit]


def display(unit: str) -> str:
    """The unit as printed: 'm/s2' -> 'm/s²'."""
    return DISPLAY.get(unit, unit)


@dataclass(frozen=True)
class Output:
    """One catalogue entry: a signal (a history) or a metric (a number of a run)."""
    pattern: str            # key with placeholders, e.g. "motor{i}_z_acc_rms"
    unit: str               # SI unit, a key of UNITS ("{d}" kinematic signals: see unit_of)
    quantity: str           # in words: "vertical acceleration", "force", "index", ...
    body: str               # "motor", "carbody", "frame", "wheel", "rotor", "rail", "track"
    source: str             # what it is computed from
    engines: frozenset = BOTH
    kind: str = "metric"    # "signal" or "metric"

    @property
    def regex(self) -> re.Pattern:
        return _compile(self.pattern)

    def matches(self, key: str) -> bool:
        return self.regex.fullmatch(key) is not None


@dataclass(frozen=True)
class Metric(Output):
    """A metric; ``compute(result) -> {key: value}`` for one registered by ``register_metric``
    (None for the built-in ones, which the Result and the spectral engine compute themselves);
    ``summary``: (section title, row label, display unit) to show it in the summary table."""
    compute: Callable | None = field(default=None, compare=False)
    summary: tuple | None = None


def _compile(pattern: str) -> re.Pattern:
    out, pos = [], 0
    for m in re.finditer(r"\{(\w+)\}", pattern):
        out.append(re.escape(pattern[pos:m.start()]))
        out.append(f"(?P<{m.group(1)}>{_PLACEHOLDERS[m.group(1)]})")
        pos = m.end()
    out.append(re.escape(pattern[pos:]))
    return re.compile("".join(out))


def _example(pattern: str) -> str:
    """A concrete key of a pattern (each placeholder's first value)."""
    first = {"i": "1", "j": "1", "k": "1", "hanger": "km1", "bearing": "outer", "d": "acc"}
    return re.sub(r"\{(\w+)\}", lambda m: first[m.group(1)], pattern)


def _signal(pattern, unit, quantity, body, source, engines=TIME_ONLY) -> Output:
    return Output(pattern, unit, quantity, body, source, engines, kind="signal")


def _metric(pattern, unit, quantity, body, source, engines=BOTH) -> Metric:
    return Metric(pattern, unit, quantity, body, source, engines)


# --- signals ---------------------------------------------------------------------------------
_COORD = "the body's coordinate (from the static equilibrium; accelerations absolute)"
SIGNALS: list[Output] = [
    _signal("t", "s", "time", "-", "the integrator's time grid"),
    _signal("carbody_z_{d}", "m", "vertical motion", "carbody",
            "the car body's coordinate zc; flexible: the floor at its centre, zc + sum phi_k(0) qc_k"),
    _signal("carbody_pitch_{d}", "rad", "pitch motion", "carbody", _COORD),
    _signal("carbody_bending{k}_{d}", "m", "bending modal coordinate", "carbody",
            "the car body's bending coordinate qc_k (unit-mean-square mode shape)"),
    _signal("frame{j}_z_{d}", "m", "vertical motion", "frame", _COORD),
    _signal("frame{j}_pitch_{d}", "rad", "pitch motion", "frame", _COORD),
    _signal("wheelset{i}_z_{d}", "m", "vertical motion", "wheelset", _COORD),
    _signal("motor{i}_z_{d}", "m", "vertical motion", "motor", _COORD),
    _signal("motor{i}_pitch_{d}", "rad", "pitch motion", "motor", _COORD),
    _signal("rotor{i}_z_{d}", "m", "vertical motion", "rotor", _COORD),
    _signal("rotor{i}_pitch_{d}", "rad", "pitch motion", "rotor", _COORD),
    _signal("motor{i}_clearance", "m", "stator-rotor displacement", "motor", "zm - zw"),
    _signal("carbody_bogie{j}_z_{d}", "m", "vertical motion", "carbody",
            "the car body floor above bogie j (x = +-Lc), carbody_point_weights"),
    _signal("frame{j}_motor{i}_{hanger}_z_{d}", "m", "vertical motion", "frame",
            "the frame where hanger Km1/Km2 of motor i attaches, frame_point_weights"),
    _signal("motor{i}_{hanger}_force", "N", "force", "motor",
            "the hanger's k (w.x) + c (w.v), about the static preload"),
    _signal("motor{i}_bearing_force", "N", "force", "motor",
            "the bearing Kmb's k (w.x) + c (w.v), about the static preload"),
    _signal("motor{i}_{hanger}_travel", "m", "mount travel", "motor",
            "the relative displacement across the hanger, w.x"),
    _signal("motor{i}_eccentricity_{bearing}", "m", "eccentricity", "rotor",
            "the rotor's displacement relative to its stator at the bearing plane"),
    _signal("motor{i}_bearing_{bearing}_force", "N", "force", "rotor",
            "the rotor bearing's k (w.x) + c (w.v)"),
    _signal("motor{i}_coupling_force", "N", "force", "rotor", "the drive coupling's k (w.x) + c (w.v)"),
    _signal("motor{i}_ump_force", "N", "force", "rotor", "the unbalanced magnetic pull, -k_ump e"),
    _signal("wheel{i}_force", "N", "wheel-rail force", "wheel", "the Hertz contact law"),
    _signal("rail{i}_deflection", "m", "rail deflection", "rail",
            "the rail under wheel i, from the unloaded rail"),
    _signal("irregularity{i}", "m", "track irregularity", "track", "the profile under wheel i"),
]

# the signals of the spectral engine (its output rows; forces and travel from the connectors)
SPECTRAL_SIGNALS = ("motor{i}_z_acc", "motor{i}_pitch_acc", "motor{i}_clearance", "carbody_z_acc",
                    "carbody_pitch_acc", "frame{j}_z_acc", "frame{j}_pitch_acc",
                    "carbody_bogie{j}_z_acc", "frame{j}_motor{i}_{hanger}_z_acc",
                    "rotor{i}_z_acc", "rotor{i}_pitch_acc", "motor{i}_eccentricity_{bearing}")
_SPECTRAL_RE = [_compile(p) for p in SPECTRAL_SIGNALS]


# --- metrics ---------------------------------------------------------------------------------
_W = "over the statistics window (t >= discard)"
_STATS = {"rms": f"RMS {_W}; spectral: the expected RMS", "max": f"max |.| {_W}",
          "min": f"smallest value {_W}", "std": f"standard deviation {_W}; spectral: the expected one"}
_DELS = {"del": "Wöhler exponent 5", "del_m3": "Wöhler exponent 3"}


def _of_signal(signal: str) -> tuple:
    """(unit, quantity, body) of a signal pattern, from its SIGNALS entry: a statistic of a
    signal has the signal's unit."""
    key = _example(signal)
    for e in SIGNALS:
        m = e.regex.fullmatch(key)
        if m:
            d = m.groupdict().get("d")
            return (e.unit + _KINEMATIC[d] if d else e.unit), e.quantity, e.body
    raise AssertionError(f"no signal {signal!r} in the catalogue")


def _stats(signal: str, **engines) -> list[Metric]:
    """The statistics ``{signal}_{stat}`` of a signal, each for the engines given:
    ``_stats("motor{i}_z_acc", rms=BOTH, max=TIME_ONLY)``."""
    unit, quantity, body = _of_signal(signal)
    return [Metric(f"{signal}_{stat}", unit, quantity, body, _STATS[stat], kinds)
            for stat, kinds in engines.items()]


def _dels(force: str, engines: frozenset, how: str) -> list[Metric]:
    """The damage-equivalent loads ``{force}_del`` (m = 5) and ``_del_m3`` (m = 3), 1 cycle/s."""
    return [Metric(f"{force}_{suffix}", "N", "damage-equivalent load", _of_signal(force)[2],
                   f"{exponent}, 1 cycle/s: {how}", engines) for suffix, exponent in _DELS.items()]


_COMFORT = "mbs.analysis.comfort, at the car body centre and the floor above the bogies"
METRICS: list[Metric] = [
    *_stats("motor{i}_z_acc", rms=BOTH, max=TIME_ONLY),
    *_stats("motor{i}_pitch_acc", rms=BOTH, max=TIME_ONLY),
    *_stats("motor{i}_clearance", rms=BOTH),
    *_stats("carbody_z_acc", rms=BOTH, max=TIME_ONLY),
    *_stats("carbody_pitch_acc", rms=BOTH),
    *_stats("carbody_bogie{j}_z_acc", rms=BOTH, max=TIME_ONLY),
    _metric("carbody_sperling_z", "-", "Sperling index", "carbody", _COMFORT),
    _metric("carbody_bogie{j}_sperling_z", "-", "Sperling index", "carbody", _COMFORT),
    _metric("carbody_iso2631_z", "m/s2", "ISO 2631-1 Wk weighted RMS", "carbody", _COMFORT),
    _metric("carbody_bogie{j}_iso2631_z", "m/s2", "ISO 2631-1 Wk weighted RMS", "carbody", _COMFORT),
    *_stats("frame{j}_z_acc", rms=BOTH),
    *_stats("frame{j}_pitch_acc", rms=BOTH),
    *_stats("wheel{i}_force", max=TIME_ONLY, min=TIME_ONLY, std=BOTH),
    _metric("static_wheel_load", "N", "wheel-rail force", "wheel", "the static load P0"),
    _metric("contact_loss_steps", "-", "count", "wheel", f"steps with a wheel off the rail {_W}",
            TIME_ONLY),
    _metric("wheel{i}_unloading_max", "-", "wheel unloading ratio", "wheel",
            "(P0 - P)/P0 max, mbs.analysis.safety", TIME_ONLY),
    _metric("wheel{i}_contact_loss_probability", "-", "probability", "wheel",
            "Phi(-P0/sigma) of the Gaussian wheel force", SPECTRAL_ONLY),
    _metric("motor{i}_air_gap_ratio_max", "-", "air-gap ratio", "motor",
            "max |gap| / g0, mbs.analysis.motor_health", TIME_ONLY),
    *_stats("motor{i}_{hanger}_force", max=TIME_ONLY, std=BOTH),
    *_stats("motor{i}_bearing_force", max=TIME_ONLY, std=BOTH),
    *_stats("frame{j}_motor{i}_{hanger}_z_acc", rms=BOTH, max=TIME_ONLY),
    *_dels("motor{i}_{hanger}_force", BOTH, "rainflow (time), Dirlik (spectral)"),
    *_stats("motor{i}_{hanger}_travel", rms=BOTH, max=TIME_ONLY),
    _metric("motor{i}_{hanger}_static_sag", "m", "mount travel", "motor",
            "the hanger's elongation under the motor's weight, F/K"),
    # separate rotors (docs/motor-rotor.md)
    *_stats("rotor{i}_z_acc", rms=BOTH, max=TIME_ONLY),
    *_stats("rotor{i}_pitch_acc", rms=SPECTRAL_ONLY),
    *_stats("motor{i}_eccentricity_{bearing}", max=TIME_ONLY, rms=SPECTRAL_ONLY),
    _metric("motor{i}_eccentricity_ratio_max", "-", "air-gap ratio", "rotor",
            "max |e| / g0 over both bearing planes", TIME_ONLY),
    _metric("motor{i}_air_gap_min", "m", "air gap", "rotor", "g0 - max |e|", TIME_ONLY),
    *_stats("motor{i}_bearing_{bearing}_force", rms=TIME_ONLY, max=TIME_ONLY, std=SPECTRAL_ONLY),
    *_dels("motor{i}_bearing_{bearing}_force", BOTH, "rainflow (time, steady state), Dirlik (spectral)"),
    _metric("motor{i}_bearing_{bearing}_equivalent_load", "N", "bearing equivalent load", "rotor",
            "ISO 281 P_eq = (mean |F_static + F|^(10/3))^(3/10)", TIME_ONLY),
    _metric("motor{i}_bearing_P_eq", "N", "bearing equivalent load", "rotor",
            "the larger of the motor's two bearings' ISO 281 P_eq", TIME_ONLY),
    *_stats("motor{i}_coupling_force", rms=TIME_ONLY, max=TIME_ONLY, std=SPECTRAL_ONLY),
    *_stats("motor{i}_ump_force", rms=TIME_ONLY, max=TIME_ONLY, std=SPECTRAL_ONLY),
    _metric("rotor_steady_state_from", "s", "time", "rotor",
            "start of the window of the rotors' maxima, DELs, P_eq and rub/stability checks: "
            "max(discard, the start-up transient's 1 % settling time), rotor_health", TIME_ONLY),
    _metric("rotor_critical_eccentricity_ratio", "-", "air-gap ratio", "rotor",
            "e/g0 where the nonlinear pull's tangent stiffness reaches 2 Kbr, rotor_health",
            TIME_ONLY),
]

_REGISTERED: list[Metric] = []


def register_metric(metric: Metric) -> Metric:
    """Add a metric: ``metric.compute(result) -> {key: value}`` (result: a Result or, if its
    engines include "spectral", a SpectralResult) is called by every ``metrics()``; its unit is
    known to the JSON and the objective, and ``metric.summary`` places it in the summary table.
    A pattern that an existing entry already matches is refused."""
    if not callable(metric.compute):
        raise ParameterError(f"register_metric: {metric.pattern!r} needs compute(result) -> "
                             "{key: value}")
    if metric.unit not in UNITS:
        raise ParameterError(f"register_metric: unit {metric.unit!r} of {metric.pattern!r} is not "
                             f"one of {list(UNITS)}")
    example = _example(metric.pattern)
    clash = [e.pattern for e in entries() if e.matches(example)]
    if clash:
        raise ParameterError(f"register_metric: {metric.pattern!r} is already declared as {clash[0]!r}")
    _REGISTERED.append(metric)
    _find.cache_clear()
    return metric


def unregister_metric(pattern: str) -> None:
    """Remove a metric added by ``register_metric`` (tests, notebooks)."""
    _REGISTERED[:] = [m for m in _REGISTERED if m.pattern != pattern]
    _find.cache_clear()


def registered_metrics() -> tuple:
    return tuple(_REGISTERED)


def entries() -> list[Output]:
    """Every signal and metric, built-in and registered."""
    return SIGNALS + METRICS + _REGISTERED


@functools.lru_cache(maxsize=4096)
def _find(key: str):
    for e in entries():
        m = e.regex.fullmatch(key)
        if m:
            return e, m.groupdict().get("d")
    return None, None


def lookup(key: str) -> Output | None:
    """The catalogue entry of a signal or metric key (None if the catalogue has none)."""
    return _find(key)[0]


def unit_of(key: str) -> str | None:
    """The SI unit of a signal or metric key ('motor1_eccentricity_outer_max' -> 'm'); None for
    a key the catalogue does not declare."""
    entry, d = _find(key)
    if entry is None:
        return None
    return entry.unit + _KINEMATIC[d] if d and entry.unit in ("m", "rad") else entry.unit


def units(keys) -> dict:
    """{key: SI unit} of the keys the catalogue declares (the JSON's ``units``)."""
    return {k: u for k in keys if (u := unit_of(k)) is not None}


def spectral_key(signal: str) -> str:
    """The metric key of the spectral engine's statistic of ``signal``: forces by their
    standard deviation about the static load ('_std'), everything else by its RMS."""
    return f"{signal}_std" if signal.endswith("_force") else f"{signal}_rms"


def has_dels(force: str, engine_kind: str) -> bool:
    """True if the catalogue declares the damage-equivalent loads ``{force}_del`` and
    ``_del_m3`` for engines of kind ``engine_kind``: the hanger forces and, with a separate
    rotor, its bearing forces (the spectral engine computes them for exactly these)."""
    entry = lookup(force + "_del")
    return entry is not None and entry.quantity == "damage-equivalent load" and engine_kind in entry.engines


def is_spectral_signal(name: str) -> bool:
    return any(r.fullmatch(name) for r in _SPECTRAL_RE)


# --- the signals that are fixed combinations of the coordinates ------------------------------
ORDER = {"disp": 0, "vel": 1, "acc": 2}


def coordinate_signal_name(coord: str) -> str:
    """'zm1' -> 'motor1_z', 'bt2' -> 'frame2_pitch', 'zc' -> 'carbody_z', 'qc1' ->
    'carbody_bending1' (car body bending coordinate 1)."""
    if coord[0] == "q":
        return f"{body_of(coord)}_bending{coord[2:]}"
    dof = "z" if coord[0] == "z" else "pitch"
    return f"{body_of(coord)}_{dof}"


def linear_signals(p: Parameters, coords: tuple = COORDS) -> dict:
    """{signal name: (w over ``coords``, derivative order 0/1/2)}: every signal that is a fixed
    combination w . x (or w . v, w . a) of the vehicle coordinates, in the order files list
    them; the Result evaluates them on its histories, the spectral engine takes the subset
    ``is_spectral_signal`` as its output rows."""
    n = len(coords)
    eye = np.eye(n)
    rows = {}
    for i, c in enumerate(coords):
        base = coordinate_signal_name(c)
        for d, order in ORDER.items():
            rows[f"{base}_{d}"] = (eye[i], order)
    if n > len(COORDS):                       # flexible car body: the floor at its centre
        w0 = carbody_point_weights(p, 0.0, coords)
        for d, order in ORDER.items():
            rows[f"carbody_z_{d}"] = (w0, order)
    for i in range(1, 5):
        rows[f"motor{i}_clearance"] = (eye[coords.index(f"zm{i}")] - eye[coords.index(f"zw{i}")], 0)
    for point, x in floor_points(p).items():
        w = carbody_point_weights(p, x, coords)
        for d, order in ORDER.items():
            rows[f"{point}_z_{d}"] = (w, order)
    for point, (j, x) in hanger_frame_points(p).items():
        w = frame_point_weights(j, x, coords)
        for d, order in ORDER.items():
            rows[f"{point}_z_{d}"] = (w, order)
    for name, w in rotor_health.eccentricity_weights(p, coords).items():
        rows[name] = (w, 0)
    return rows


def evaluate_linear(w: np.ndarray, histories) -> np.ndarray:
    """w . x over histories (n, len(w)): a single coordinate as its column (exactly that
    column), a combination as the product."""
    nz = np.flatnonzero(w)
    if nz.size == 1 and w[nz[0]] == 1.0:
        return histories[:, nz[0]]
    return histories @ w


def extra_metrics(result, engine_kind: str) -> dict:
    """The registered metrics of ``result`` for an engine of kind ``engine_kind`` ("time" or
    "spectral"); a compute that returns a key its pattern does not match is refused."""
    out = {}
    for metric in _REGISTERED:
        if engine_kind not in metric.engines:
            continue
        values = metric.compute(result)
        bad = [k for k in values if not metric.matches(k)]
        if bad:
            raise ParameterError(f"metric {metric.pattern!r}: compute returned keys {bad} that the "
                                 "pattern does not match")
        out.update(values)
    return out


def catalogue_table(kind: str | None = None) -> list[dict]:
    """The catalogue as rows (pattern, kind, unit, quantity, body, source, engines): for docs
    and for ``mbs outputs``-style listings."""
    return [{"pattern": e.pattern, "kind": e.kind, "unit": e.unit, "quantity": e.quantity,
             "body": e.body, "source": e.source, "engines": sorted(e.engines)}
            for e in entries() if kind is None or e.kind == kind]

