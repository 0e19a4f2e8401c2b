"""Shock load cases of the motor suspension (time-domain engines only): a design over a standard
wheel flat and over a dipped joint, with the peak hanger forces and motor accelerations.

* ``flat``: a fresh (sharp) 40 mm wheel flat on wheelset 1 (mbs.excitation.defects) over FLAT_REVOLUTIONS
  revolutions of the wheel (an impact once per revolution, the first half a revolution after
  the start): the frame and the motor need several impacts to build up their response.
* ``joint``: a V-shaped dipped joint of depth 5 mm and length 2 m (flanks 1 m, total dip angle
  2 alpha = 4 d / l = 10 mrad) centred 4 m ahead of the leading wheel, until the last wheelset
  has passed it and 0.1 s more.

Both on the ballasted track with no random profile and the rotor unbalance off, so what the
outputs measure is the defect's response alone, from the static equilibrium (no start
transient). The forces are dynamic, about the static preload (mbs.analysis.motor_health). Default time
step 0.1 ms: an impact needs ~10 steps across the flat (docs/excitations.md); ``convergence``
reruns at half the step and reports the relative change of every output.

Outputs (``shock_metrics``), with CASE = flat | joint:
``{CASE}_km1_force_peak``, ``{CASE}_km2_force_peak`` (N, max |F| over the four motors' hangers),
``{CASE}_motor_z_acc_peak`` (m/s^2, max |zm''| over the motors), ``{CASE}_motor_pitch_acc_peak``
(rad/s^2), ``{CASE}_wheel_force_peak`` (N, the largest wheel-rail force, static load included).
(The frame's peak acceleration is left out: it carries the impact through the primary damper,
and its peak changes by 10 % from 0.1 to 0.05 ms.)
"""
from __future__ import annotations

import math

import numpy as np

from .util.errors import ParameterError
from .physics.scenario import Scenario, wheel_offsets
from .physics.parameters import Parameters

CASES = ("flat", "joint")
FLAT_LENGTH = 0.04          # m, chord of the fresh flat, on wheelset 1
FLAT_REVOLUTIONS = 8
JOINT = (5e-3, 2.0)         # m: depth, length of the dipped joint
JOINT_AHEAD = 4.0           # m, joint centre ahead of the leading wheel's start
DEFAULT_DT = 1e-4           # s


def shock_scenario(params: Parameters, case: str, speed_kmh: float, dt: float = DEFAULT_DT,
                   motor: str = "elastic") -> Scenario:
    """The Scenario of shock case ``case`` ('flat' or 'joint') for a design at speed_kmh."""
    if case not in CASES:
        raise ParameterError(f"shock case must be one of {CASES}, got {case!r}")
    if not speed_kmh > 0:
        raise ParameterError(f"a shock case needs a speed > 0 km/h, got {speed_kmh!r}")
    v = speed_kmh / 3.6
    common = dict(params=params, speed_kmh=speed_kmh, dt=dt, irregularity="none", rotor_speed=0.0,
                  motor=motor)
    if case == "flat":
        s_end = 2 * math.pi * params.R * FLAT_REVOLUTIONS
        return Scenario(duration=s_end / v, wheel_flats=((1, FLAT_LENGTH, "sharp"),), **common)
    depth, length = JOINT
    s_end = JOINT_AHEAD + length / 2 + float(wheel_offsets(params)[-1])
    return Scenario(duration=s_end / v + 0.1,
                    rail_dips=((JOINT_AHEAD, depth, length, "joint"),), **common)


def shock_metrics(res, case: str) -> dict:
    """The shock outputs of a time-domain Result of ``shock_scenario(..., case, ...)``."""
    m = {}
    names = res.signal_names()
    for tag in ("km1", "km2"):
        forces = [n for n in (f"motor{i}_{tag}_force" for i in range(1, 5)) if n in names]
        m[f"{case}_{tag}_force_peak"] = (max(float(np.max(np.abs(res.signal(n)))) for n in forces)
                                         if forces else None)
    m[f"{case}_motor_z_acc_peak"] = max(res.max_abs(f"motor{i}_z_acc") for i in range(1, 5))
    m[f"{case}_motor_pitch_acc_peak"] = max(res.max_abs(f"motor{i}_pitch_acc") for i in range(1, 5))
    m[f"{case}_wheel_force_peak"] = None if res.P is None else float(res.P.max())
    return m


def run(params: Parameters, case: str, speed_kmh: float, dt: float = DEFAULT_DT,
        engine: str = "newmark") -> dict:
    """shock_metrics of one design, case and speed on a time-domain engine."""
    if engine == "spectral":
        raise ParameterError("the shock cases are transient: use a time-domain engine "
                             "(newmark or exudyn), not the spectral one")
    from .simulation import simulate
    res = simulate(shock_scenario(params, case, speed_kmh, dt), engine, progress=False)
    return shock_metrics(res, case)


def convergence(params: Parameters, case: str, speed_kmh: float, dt: float = DEFAULT_DT,
                engine: str = "newmark") -> dict:
    """{output: relative change from dt to dt / 2} of a shock case: the time-step check."""
    a = run(params, case, speed_kmh, dt, engine)
    b = run(params, case, speed_kmh, dt / 2, engine)
    return {k: (b[k] / a[k] - 1.0) if a[k] else 0.0 for k in a if a[k] is not None}
