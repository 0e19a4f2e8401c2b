"""Health indices of a separate motor rotor (Scenario(motor_rotor="separate"), docs/motor-rotor.md):
the dynamic air gap, the bearing, coupling and magnetic-pull forces.

* Eccentricity at the bearing planes, ``motor{i}_eccentricity_{outer,inner}`` (m, + rotor below
  its stator centre): the rotor's vertical displacement relative to the stator at each bearing
  (x = +-Lbr), from the static equilibrium. The dynamic air gap there is g0 - |e| on the
  narrowing side: ``motor{i}_air_gap_min`` = g0 - max |e| and ``motor{i}_eccentricity_ratio_max``
  = max |e| / g0 over both planes (then also the motor's ``air_gap_ratio_max``, with a real g0).
* Forces (N, about the static preload): the bearings ``motor{i}_bearing_{outer,inner}_force``,
  the drive coupling ``motor{i}_coupling_force`` and the total unbalanced magnetic pull
  ``motor{i}_ump_force`` (+ pulling the rotor down, towards the narrowed gap below it).
* Bearing fatigue: the DEL of each bearing force (rainflow, Wöhler exponents 5 and 3, 1 cycle
  per second, mbs.analysis.motor_health.force_dels) and the ISO 281 dynamic equivalent load of a fluctuating
  load at constant speed, P_eq = (mean |F_static + F(t)|^p)^(1/p), p = 10/3 (roller bearings;
  ISO 281:2007, "variable load and speed", time-weighted at constant speed), with the static
  share F_static = Mr g Kbr / (2 Kbr - k_ump) per bearing (``static_bearing_load``). Its L10 life
  is (C / P_eq)^p million revolutions for a bearing of dynamic load rating C;
  ``motor{i}_bearing_P_eq`` is the larger of the motor's two, the one its life is set by.

Steady state: a run starts from the static equilibrium at rest, and the unbalance, switched on
at t = 0, sets the rotor ringing on its bearings. The maxima, DELs, P_eq and the rub and
stability checks of a separate rotor are therefore taken from ``steady_state_from`` =
max(discard, ``settling_time``) on, the time for that free transient to decay to 1 %:
ln(100) / sigma with sigma the slower decay rate of the rotor's bounce (Cbr/Mr) and tilt
(Cbr Lbr^2/Jr) on its bearings, the stator held (lightly damped: the coupling's damping, left
out, only shortens it). RMS values keep the run's statistics window (discard).

Magnetic stability: the pull of an eccentric rotor is nonlinear, F = k_ump e (1 - eps^2)^-1.5
(eps = e/g0; the same Maxwell stress with the permeance 1/(g0 - e cos theta)), whose tangent
stiffness k_ump (1 + 2 eps^2)(1 - eps^2)^-2.5 reaches the bearings' 2 Kbr at
``critical_eccentricity_ratio``: beyond it the rotor is pulled onto the stator whatever the
linear model says (eps* = 0.625 at Kbr 1e8 N/m, k_ump 3.24e7 N/m).
"""
from __future__ import annotations

import math

import numpy as np

from . import motor_health
from ..physics.parameters import GRAVITY, Parameters
from ..physics.vehicle import ROTOR_BEARINGS, Connector, connectors, has_rotor, ump_stiffness

ROLLER_EXPONENT = 10.0 / 3.0        # ISO 281 life exponent of roller bearings (3 for ball bearings)


def force_connectors(p: Parameters, coords: tuple) -> dict:
    """{force signal name: Connector} of the separate rotors over the full coordinates ``coords``
    (empty without rotors): bearings, coupling, and the magnetic pull as one connector (its two
    Gauss-point springs share k = -k_ump/2, so their force is k (w_outer + w_inner) . x)."""
    if not has_rotor(coords):
        return {}
    cons = {c.name: c for c in connectors(p, coords)}
    out = {}
    for i in range(1, 5):
        r = f"rotor{i}"
        for tag in ROTOR_BEARINGS:
            out[f"motor{i}_bearing_{tag}_force"] = cons[f"{r}_bearing_{tag}"]
        out[f"motor{i}_coupling_force"] = cons[f"{r}_coupling"]
        a, b = (cons[f"{r}_ump_{tag}"] for tag in ROTOR_BEARINGS)
        out[f"motor{i}_ump_force"] = Connector(f"{r}_ump", a.k, 0.0, a.w + b.w, a.ends)
    return out


def eccentricity_weights(p: Parameters, coords: tuple) -> dict:
    """{``motor{i}_eccentricity_{outer,inner}``: w}: the rotor's displacement relative to its
    stator at each bearing plane, w . x (m, + rotor down), minus the bearing's elongation."""
    cons = {c.name: c for c in connectors(p, coords)} if has_rotor(coords) else {}
    return {f"motor{i}_eccentricity_{tag}": -cons[f"rotor{i}_bearing_{tag}"].w
            for i in range(1, 5) for tag in ROTOR_BEARINGS if cons}


def static_bearing_load(p: Parameters) -> float:
    """Static radial load (N) of one rotor bearing: the rotor's weight Mr g shared by its two
    bearings, raised by the magnetic pull of the static sag e_s = Mr g / (2 Kbr - k_ump)
    (the coupling is aligned at the ride height, vehicle.coupling_alignment, and carries none)."""
    return p.Mr * GRAVITY * p.Kbr / (2 * p.Kbr - ump_stiffness(p))


def equivalent_load(force: np.ndarray, static: float, exponent: float = ROLLER_EXPONENT) -> float:
    """ISO 281 dynamic equivalent load (N) of a radial load static + force(t) at constant speed:
    (mean |static + force|^p)^(1/p)."""
    total = np.abs(static + np.asarray(force, dtype=float))
    return float(np.mean(total ** exponent) ** (1.0 / exponent))


def rotor_metrics(p: Parameters, eccentricities: dict, forces: dict, rotor_acc: dict,
                  duration: float) -> dict:
    """The rotor indices from the histories over the statistics window (``duration`` s):
    eccentricities {``motor{i}_eccentricity_{tag}``: m}, forces {signal name: N},
    rotor_acc {``rotor{i}_z_acc``: m/s^2}."""
    m = motor_health.rms_max_metrics(rotor_acc)
    for i in range(1, 5):
        peaks = [float(np.max(np.abs(eccentricities[f"motor{i}_eccentricity_{tag}"])))
                 for tag in ROTOR_BEARINGS]
        for tag, e in zip(ROTOR_BEARINGS, peaks):
            m[f"motor{i}_eccentricity_{tag}_max"] = e
        m[f"motor{i}_eccentricity_ratio_max"] = max(peaks) / p.g0
        m[f"motor{i}_air_gap_min"] = p.g0 - max(peaks)
    m.update(motor_health.rms_max_metrics(forces))
    static = static_bearing_load(p)
    for name, f in forces.items():
        if "_bearing_" in name:
            if duration > 0:
                m.update(motor_health.force_dels(name, f, duration))
            m[name[:-len("_force")] + "_equivalent_load"] = equivalent_load(f, static)
    for i in range(1, 5):       # the motor's life is its weaker bearing's
        m[f"motor{i}_bearing_P_eq"] = max(m[f"motor{i}_bearing_{tag}_equivalent_load"]
                                          for tag in ROTOR_BEARINGS)
    return m


SETTLED = math.log(100.0)       # the free transient decayed to 1 %


def settling_time(p: Parameters) -> float:
    """Time (s) for the rotor's free transient on its bearings to decay to 1 %: ln(100)/sigma,
    sigma = min(Cbr/Mr, Cbr Lbr^2/Jr) (bounce and tilt, the stator held); inf without damping."""
    sigma = min(p.Cbr / p.Mr, p.Cbr * p.Lbr ** 2 / p.Jr)
    return SETTLED / sigma if sigma > 0 else math.inf


def steady_state_from(p: Parameters, discard: float) -> float:
    """Start (s) of the window of the rotor's maxima, DELs, P_eq and rub/stability checks."""
    return max(float(discard), settling_time(p))


def critical_eccentricity_ratio(p: Parameters) -> float:
    """eps* = e/g0 at which the nonlinear pull's tangent stiffness k_ump (1 + 2 eps^2)
    (1 - eps^2)^-2.5 reaches the bearings' bounce stiffness 2 Kbr (1.0: no pull, B0 = 0)."""
    k, kb = ump_stiffness(p), 2 * p.Kbr
    if k <= 0:
        return 1.0
    f = lambda eps: k * (1 + 2 * eps ** 2) * (1 - eps ** 2) ** -2.5 - kb
    from scipy.optimize import brentq    # here: scipy.optimize costs 0.3 s at import mbs
    return float(brentq(f, 0.0, 1.0 - 1e-12)) if f(0.0) < 0 else 0.0
