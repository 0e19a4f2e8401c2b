"""Local (discrete) defects: the vertical input each wheel sees from rail dips, wheel flats and
wheel polygons, as a function of the wheels' track positions.

The result is added to the random irregularity z_v under each wheel (``mbs.physics.scenario.build``), so
every time-domain engine sees it through the same model. Sign convention of z_v: positive down,
positive = rail lower = less contact compression (delta = z_w - z_r - z_v). Track positions s (m):
the leading wheel is at s = v t, wheel i at s - offset_i (``mbs.physics.scenario.wheel_offsets``). A wheel
rolls without slip, so its rolling angle is phi = s / R (rad).

* Rail dip or dipped weld/joint (x, depth d, length l), a raised cosine centred at x::

      z_v(s) = (d / 2) (1 + cos(2 pi (s - x) / l))   for |s - x| < l / 2, else 0

  (positive: the rail is lower). Its largest slope is pi d / l on each flank, so the total
  change of slope across the dip's flank, the "dip angle" 2 alpha of the P2 formula, is taken
  as 2 pi d / l (see studies/rail_dip_p2.py).

* Dipped joint (shape "joint"): the classical V of two rail ends each inclined at alpha = 2 d / l
  down to the joint, z_v(s) = d (1 - 2 |s - x| / l) for |s - x| < l / 2: a sudden slope change
  2 alpha = 4 d / l at the joint, the input the P2 formula of Jenkins et al. (1974) is for.

* Wheel flat of chord L on wheelset i: the geometric (sharp-edged, newly formed) flat. The
  wheel pivots about the flat's first edge until the flat lies on the rail, then about its
  second edge; the wheel centre, moving at v, drops by

      z_v = R - sqrt(R^2 - u^2),  u = L/2 - |s_c|,  for |s_c| < L/2

  where s_c is the wheel centre's distance from the point where the flat lies on the rail. The
  largest drop is the flat's depth (sagitta) d = R - sqrt(R^2 - L^2/4) ~ L^2 / (8 R); the
  drop is smooth where the flat begins and ends and has a kink at its middle, where the
  centre's vertical velocity jumps by ~ v L / R (the flat slaps onto the rail): this is what
  makes the impact of a fresh flat rise steeply with speed at low speed. Where the wheel cannot
  follow (at speed the required downward acceleration exceeds what the load gives) the contact
  opens, which the Hertz law and the contact-loss counter of the engines handle. Why this
  model, and not the rounded (haversine) "worn flat" z = (D/2)(1 - cos(2 pi x / L)) with
  D = L^2 / (16 R): the issue asks for the wheel centre following the rolling geometry of the
  flat, and the sharp flat is the case published impact-versus-speed curves (Newton & Clark
  1979, Jergéus 1998) are about. The flat repeats once per revolution: a flat's middle meets
  the rail whenever the wheel's track position s satisfies s = pi R (mod 2 pi R) (the first
  impact of the leading wheel half a revolution after the start). The pivoting advances the
  wheel by L per passage instead of the arc 2 R asin(L / 2R), a difference ~ L^3 / (24 R^2)
  (1e-5 m for a 40 mm flat) neglected in the period.

* Rounded (worn) flat of length L (shape "rounded"): a flat whose edges have worn round, the
  radius deficiency of a haversine over the arc length L, as in Zhai's vehicle-track coupled
  dynamics and most impact studies since Newton & Clark: the wheel centre drops by

      z_v = (D / 2) (1 + cos(2 pi s_c / L)),  D = L^2 / (16 R),  for |s_c| < L/2

  (a fresh flat of chord L0 wears to about L = sqrt(2) L0 at the same depth, since
  L0^2 / (8 R) = L^2 / (16 R)). Smooth, with no kink: its impact comes from the curvature of the
  drop, so at low speed it is far gentler than the sharp flat of the same length.

* Wheel polygon (out-of-roundness) on wheelset i, order n >= 1, amplitude A, phase phi0: the
  radius is R + A cos(n phi + phi0), so the wheel centre is lifted by the radial deviation under
  the contact, z_v = -A cos(n s / R + phi0), a harmonic of frequency n v / (2 pi R). (The
  centre actually follows the envelope of the profile, equal to the radial deviation while the
  profile's curvature radius stays positive, A n^2 < R; larger values are refused.)
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..util.checks import in_range
from ..util.errors import ParameterError

DIPS = "rail_dips (--rail-dip, --dipped-joint)"
FLATS = "wheel_flats (--wheel-flat, --rounded-flat)"
POLYGONS = "wheel_polygons (--wheel-polygon)"
MIN_STEPS_ACROSS = 2       # time steps across a dip or flat: fewer can miss it between samples
MIN_STEPS_PER_WAVE = 4     # time steps per polygon wavelength (2 is the Nyquist limit)
MAX_DIP_DEPTH = 0.05       # m
MAX_DIP_LENGTH = 50.0      # m
MAX_POLYGON_ORDER = 100
MAX_POLYGON_AMPLITUDE = 0.005   # m


DIP_SHAPES = ("cosine", "joint")
FLAT_SHAPES = ("sharp", "rounded")


@dataclass(frozen=True)
class RailDip:
    x: float        # m, track position of the dip's centre
    depth: float    # m
    length: float   # m
    shape: str = "cosine"   # or "joint" (V-shaped dipped joint)


@dataclass(frozen=True)
class WheelFlat:
    wheelset: int   # 1..4
    length: float   # m, chord (sharp) or arc length (rounded)
    shape: str = "sharp"    # or "rounded" (worn, haversine)


@dataclass(frozen=True)
class WheelPolygon:
    wheelset: int   # 1..4
    order: int      # harmonics per revolution
    amplitude: float  # m
    phase: float = 0.0  # rad


def _number(option: str, name: str, value, lo: float, hi: float, lo_open=True, hi_open=False) -> float:
    return in_range(f"{option}: {name}", value, lo, hi, lo_open, hi_open)


def _wheelset(option: str, value) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or not 1 <= value <= 4:
        raise ParameterError(f"{option}: wheelset must be an integer in [1, 4], got {value!r}")
    return int(value)


def _entries(option: str, items, sizes) -> list:
    try:
        items = [tuple(it) for it in items]
    except TypeError:
        raise ParameterError(f"{option} must be a sequence of tuples, got {items!r}") from None
    for it in items:
        if len(it) not in sizes:
            raise ParameterError(f"{option}: each entry needs {' or '.join(map(str, sizes))} values, "
                                 f"got {it!r}")
    return items


def rail_dips(items, s_range: tuple) -> tuple:
    """Validated RailDip tuple; each dip must lie inside the track stretch s_range (m) the
    wheels run over."""
    out = []
    for it in _entries(DIPS, items, (3, 4)):
        x, d, l = it[:3]
        shape = it[3] if len(it) > 3 else "cosine"
        if shape not in DIP_SHAPES:
            raise ParameterError(f"{DIPS}: shape must be one of {DIP_SHAPES}, got {shape!r}")
        depth = _number(DIPS, "depth (m)", d, 0.0, MAX_DIP_DEPTH)
        length = _number(DIPS, "length (m)", l, 0.0, MAX_DIP_LENGTH)
        lo, hi = s_range[0] + length / 2, s_range[1] - length / 2
        if not lo <= hi:
            raise ParameterError(f"{DIPS}: a dip of length {length:g} m does not fit in the "
                                 f"stretch the wheels run over [{s_range[0]:.2f}, {s_range[1]:.2f}] m")
        centre = _number(DIPS, "position x (m) (the whole dip on the track the wheels run over, "
                         f"from {s_range[0]:.2f} to {s_range[1]:.2f} m)", x, lo, hi, lo_open=False)
        out.append(RailDip(centre, depth, length, shape))
    return tuple(out)


def wheel_flats(items, R: float) -> tuple:
    out = []
    for it in _entries(FLATS, items, (2, 3)):
        ws = _wheelset(FLATS, it[0])
        shape = it[2] if len(it) > 2 else "sharp"
        if shape not in FLAT_SHAPES:
            raise ParameterError(f"{FLATS}: shape must be one of {FLAT_SHAPES}, got {shape!r}")
        length = _number(FLATS, "chord length (m)", it[1], 0.0, R, hi_open=True)
        if any(f.wheelset == ws for f in out):
            raise ParameterError(f"{FLATS}: one flat per wheelset, wheelset {ws} given twice")
        out.append(WheelFlat(ws, length, shape))
    return tuple(out)


def wheel_polygons(items, R: float) -> tuple:
    out = []
    for it in _entries(POLYGONS, items, (3, 4)):
        ws = _wheelset(POLYGONS, it[0])
        n = it[1]
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or not 1 <= n <= MAX_POLYGON_ORDER:
            raise ParameterError(f"{POLYGONS}: order must be an integer in [1, "
                                 f"{MAX_POLYGON_ORDER}], got {n!r}")
        a_max = min(MAX_POLYGON_AMPLITUDE, R / n**2)
        amp = _number(POLYGONS, f"amplitude (m) of order {n}", it[2], 0.0, a_max, hi_open=True)
        phase = _number(POLYGONS, "phase (rad)", it[3] if len(it) > 3 else 0.0,
                        -1e6, 1e6, lo_open=False)
        out.append(WheelPolygon(ws, int(n), amp, phase))
    return tuple(out)


def check_resolution(dips, flats, polygons, step: float, R: float) -> None:
    """Refuse defects the time step cannot see: step = v dt (m) travelled per time step."""
    if step <= 0:
        return
    for d in dips:
        if d.length < MIN_STEPS_ACROSS * step:
            raise ParameterError(f"{DIPS}: a dip of length {d.length:g} m spans fewer than "
                                 f"{MIN_STEPS_ACROSS} time steps (v dt = {step:.4g} m): reduce dt")
    for f in flats:
        if f.length < MIN_STEPS_ACROSS * step:
            raise ParameterError(f"{FLATS}: a flat of {f.length:g} m spans fewer than "
                                 f"{MIN_STEPS_ACROSS} time steps (v dt = {step:.4g} m): reduce dt")
    for q in polygons:
        if 2 * math.pi * R / q.order < MIN_STEPS_PER_WAVE * step:
            raise ParameterError(f"{POLYGONS}: order {q.order} has fewer than {MIN_STEPS_PER_WAVE} "
                                 f"time steps per wave (v dt = {step:.4g} m): reduce dt")


def dip_profile(dip: RailDip, s: np.ndarray) -> np.ndarray:
    """Rail depression (m, positive = lower) of one dip at track positions s (m)."""
    u = s - dip.x
    inside = np.abs(u) < dip.length / 2
    if dip.shape == "joint":
        return np.where(inside, dip.depth * (1.0 - 2.0 * np.abs(u) / dip.length), 0.0)
    return np.where(inside, 0.5 * dip.depth * (1.0 + np.cos(2 * np.pi * u / dip.length)), 0.0)


def flat_depth(length: float, R: float, shape: str = "sharp") -> float:
    """Depth (m) of a flat of length (m) on a wheel of radius R (m): the sagitta of the chord
    (sharp), L^2 / (16 R) (rounded)."""
    if shape == "rounded":
        return length * length / (16.0 * R)
    return R - math.sqrt(R * R - 0.25 * length * length)


def flat_drop(flat: WheelFlat, R: float, s: np.ndarray) -> np.ndarray:
    """Wheel-centre drop (m) of a flat at the wheel's track positions s (m)."""
    period = 2 * np.pi * R
    sc = np.mod(s - np.pi * R + period / 2, period) - period / 2      # from the flat's middle
    if flat.shape == "rounded":
        D = flat_depth(flat.length, R, "rounded")
        return np.where(np.abs(sc) < flat.length / 2,
                        0.5 * D * (1.0 + np.cos(2 * np.pi * sc / flat.length)), 0.0)
    u = np.clip(flat.length / 2 - np.abs(sc), 0.0, None)
    return R - np.sqrt(R * R - u * u)


def polygon_lift(poly: WheelPolygon, R: float, s: np.ndarray) -> np.ndarray:
    """Radial deviation (m) under the contact at the wheel's track positions s (m)."""
    return poly.amplitude * np.cos(poly.order * s / R + poly.phase)


def wheel_input(s_wheels: np.ndarray, R: float, dips=(), flats=(), polygons=()) -> np.ndarray:
    """z_v contribution (m, positive = rail lower) of all defects under each wheel;
    s_wheels (n, 4) track positions (m) of the wheels."""
    z = np.zeros_like(s_wheels, dtype=float)
    for dip in dips:
        z += dip_profile(dip, s_wheels)
    for f in flats:
        z[:, f.wheelset - 1] += flat_drop(f, R, s_wheels[:, f.wheelset - 1])
    for p in polygons:
        z[:, p.wheelset - 1] -= polygon_lift(p, R, s_wheels[:, p.wheelset - 1])
    return z


def describe(inputs: dict) -> str:
    """Short list of the excitations beyond the random profile, from a run's JSON ``inputs``
    (summary header); empty if none."""
    out = [] if inputs.get("irregularity_scale", 1.0) == 1.0 else [
        f"irregularity x{inputs['irregularity_scale']:g}"]
    out += [f"{'dipped joint' if list(q[3:4]) == ['joint'] else 'dip'} {q[1] * 1e3:g} mm / "
            f"{q[2]:g} m at {q[0]:g} m" for q in inputs.get("rail_dips", ())]
    out += [f"{'rounded ' if list(q[2:3]) == ['rounded'] else ''}flat {q[1] * 1e3:g} mm on wheelset {q[0]}"
            for q in inputs.get("wheel_flats", ())]
    out += [f"polygon n={q[1]} {q[2] * 1e3:g} mm on wheelset {q[0]}"
            for q in inputs.get("wheel_polygons", ())]
    return ", ".join(out)
