"""Motor health indices: the stator-rotor air gap and the forces in the motor suspension.
Definitions and limits: docs/indices.md.

* Air-gap ratio |zm - zw| / g0: the vertical stator-rotor displacement (from the static
  equilibrium) over the nominal air gap g0. At 1 the stator would touch the rotor; the magnetic
  field becomes uneven (unbalanced magnetic pull) long before.
* Connector forces k (w . x) + c (w . v) of the motor hangers Km1, Km2 and the bearing Kmb, from
  the connectors of ``mbs.physics.vehicle.connectors`` (w over the full coordinates): the dynamic force
  about the static preload, for the fatigue of the motor suspension.
* Damage-equivalent loads of the hanger forces, ``motor{i}_{km1,km2}_force_del`` (Wöhler
  exponent 5) and ``_del_m3`` (exponent 3), 1 equivalent cycle per second (mbs.analysis.fatigue).
* Mount travel: the static sag of the motor on each hanger (the elongation under gravity, from
  the unloaded springs) and the dynamic relative displacement across it, w . x
  (``motor{i}_{km1,km2}_travel``): a soft mount runs out of travel, a stiff one transmits.

A connector a motor option does not have (``lumped``: the motor is part of its frame, so its
hangers do not deform and it has no bearing) gives None, not zero: the model says nothing there.
"""
from __future__ import annotations

import numpy as np

from . import fatigue
from ..util.errors import ParameterError
from ..physics.parameters import GRAVITY, Parameters
from ..physics.vehicle import COORDS, body_names, build_vehicle, connectors

MOTOR_CONNECTORS = (("km1", "km1"), ("km2", "km2"), ("bearing", "kmb"))   # metric tag, connector kind
HANGERS = ("km1", "km2")            # the connectors whose fatigue (DEL) and travel are reported
# the hanger force signals by name: a table, so that no signal name is taken apart
HANGER_FORCES = frozenset(f"{motor}_{tag}_force" for motor, (kind, _) in body_names(False).items()
                          if kind == "motor" for tag in HANGERS)
DEL_SUFFIX = {5.0: "_del", 3.0: "_del_m3"}   # Wöhler exponent -> key suffix of the force's DEL
assert tuple(DEL_SUFFIX) == fatigue.WOHLER_EXPONENTS


def is_hanger_force(name: str) -> bool:
    """True for the force signals ``motor{i}_km1_force`` and ``motor{i}_km2_force``."""
    return name in HANGER_FORCES


def travel_name(force_name: str) -> str:
    """'motor1_km1_force' -> 'motor1_km1_travel' (the relative displacement across the mount)."""
    return force_name[:-len("_force")] + "_travel"


def connector_force(con, x: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Dynamic force (N) of connector ``con`` over histories x, v (n, n_full) from the static
    equilibrium: k (w . x) + c (w . v), positive in elongation of w."""
    return con.k * (x @ con.w) + con.c * (v @ con.w)


def active_motor_connectors(p: Parameters, motor: str, coords: tuple = COORDS) -> dict:
    """{connector name: Connector} of the motor suspension that deforms in motor option ``motor``
    (names ``motor{i}_Km1``, ``motor{i}_Km2``, ``motor{i}_Kmb``), weights over ``coords``."""
    active = {c.name for c in build_vehicle(p, motor).connectors}
    kinds = {kind for _, kind in MOTOR_CONNECTORS}
    return {c.name: c for c in connectors(p, coords) if c.kind in kinds and c.name in active}


def motor_force_connectors(p: Parameters, motor: str, coords: tuple = COORDS) -> dict:
    """{force signal name ``motor{i}_{km1|km2|bearing}_force``: Connector} of the motor
    suspension active in motor option ``motor`` (the names every engine reports them by)."""
    tags = {kind: tag for tag, kind in MOTOR_CONNECTORS}
    return {f"motor{con.index}_{tags[con.kind]}_force": con
            for con in active_motor_connectors(p, motor, coords).values()}


def air_gap_ratio(clearance, g0: float) -> np.ndarray:
    """|zm - zw| / g0 for a stator-rotor displacement history (m) and nominal air gap g0 (m)."""
    if not (np.isfinite(g0) and g0 > 0):
        raise ParameterError(f"nominal air gap g0 must be in (0, inf) m, got {g0!r}")
    return np.abs(np.asarray(clearance, dtype=float)) / g0


def motor_metrics(g0: float, clearances, forces: dict) -> dict:
    """motor{i}_air_gap_ratio_max and motor{i}_{km1,km2,bearing}_force_{max,std} from the
    stator-rotor displacement histories of motors 1-4 (m) and the connector force histories (N)
    by signal name ``motor{i}_{tag}_force`` (connector_force); a connector missing from
    ``forces`` (not in this motor option) gives None."""
    m = {}
    for i, clearance in enumerate(clearances, start=1):
        m[f"motor{i}_air_gap_ratio_max"] = float(np.max(air_gap_ratio(clearance, g0)))
        for tag, _ in MOTOR_CONNECTORS:
            force = forces.get(f"motor{i}_{tag}_force")
            m[f"motor{i}_{tag}_force_max"] = None if force is None else float(np.max(np.abs(force)))
            m[f"motor{i}_{tag}_force_std"] = None if force is None else float(np.std(force))
    return m


def static_sag(p, Km1=None, Km2=None, separate_rotor: bool = False) -> dict:
    """Static sag (m) of each motor on its hangers, ``motor{i}_{km1,km2}_static_sag``: the
    hanger's deflection under its share of the motor's weight Mm g, which two supports fix by
    the lever arms alone, F1 = Mm g L2 / (L1 + L2) on Km1 and F2 = Mm g L1 / (L1 + L2) on Km2,
    so sag = F / K. The bearing is taken as centred at rest (the rotor centred in the stator
    carries no static load; with the model's unloaded-spring datum the weak bearing Kmb would
    otherwise hang the motor on the wheelset by the primary suspension's ~0.2 m sag). ``p``: the
    Parameters (or anything with their attributes Mm, L1, L2, Km1, Km2); Km1, Km2 default to p's
    values; arrays give arrays (a batch of designs). With a separate rotor (``separate_rotor``)
    the hangers carry the rotor too, on its bearings: (Mm + Mr) g."""
    k1 = p.Km1 if Km1 is None else np.asarray(Km1, dtype=float)
    k2 = p.Km2 if Km2 is None else np.asarray(Km2, dtype=float)
    weight = (p.Mm + (p.Mr if separate_rotor else 0.0)) * GRAVITY
    f1, f2 = weight * p.L2 / (p.L1 + p.L2), weight * p.L1 / (p.L1 + p.L2)
    m = {}
    for i in range(1, 5):
        m[f"motor{i}_km1_static_sag"] = f1 / k1
        m[f"motor{i}_km2_static_sag"] = f2 / k2
    return m


def hanger_del_metrics(forces: dict, duration: float) -> dict:
    """motor{i}_{km1,km2}_force_del and _del_m3 (N) of the hanger force histories ``forces``
    {signal name: (n,) N} over a record of ``duration`` s (rainflow, 1 cycle per second)."""
    m = {}
    for name, force in forces.items():
        if is_hanger_force(name):
            m.update(force_dels(name, force, duration))
    return m


def force_dels(name: str, force: np.ndarray, duration: float) -> dict:
    """``{name}_del`` and ``{name}_del_m3`` (N): the damage-equivalent loads of one force history
    over a record of ``duration`` s (rainflow, 1 cycle per second, DEL_SUFFIX's exponents)."""
    cycles = fatigue.rainflow_cycles(force)
    return {name + suffix: fatigue.del_from_cycles(*cycles, exponent, duration)
            for exponent, suffix in DEL_SUFFIX.items()}


def rms_max_metrics(signals: dict) -> dict:
    """``{name}_rms`` and ``{name}_max`` (max |.|) of histories {signal name: (n,)}."""
    m = {}
    for name, x in signals.items():
        m[f"{name}_rms"] = float(np.sqrt(np.mean(x ** 2)))
        m[f"{name}_max"] = float(np.max(np.abs(x)))
    return m


def travel_metrics(travels: dict) -> dict:
    """``{name}_rms`` and ``{name}_max`` (m) of the mount travel histories {signal name: (n,)}."""
    return rms_max_metrics(travels)
