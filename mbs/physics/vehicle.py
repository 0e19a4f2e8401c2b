"""Half vehicle with four frame-mounted traction motors: bodies, connectors, matrices.

Coordinates (the 18 "full" coordinates, z positive DOWN, pitch beta positive nose-up so that a
point at longitudinal offset x ahead of a body's centre moves by z - x*beta):

    zc, bc, zt1, bt1, zt2, bt2, zw1, zw2, zw3, zw4, zm1, bm1, zm2, bm2, zm3, bm3, zm4, bm4

Bogie 1 is the leading bogie (at +Lc), wheelset 1 the leading wheelset of bogie 1 (at +Lt).
Motor i sits next to wheelset i: motors 1 and 3 at +(Lb - L1) ahead of their frame centre,
motors 2 and 4 mirrored behind. Each motor hangs on Km1/Cm1 at the frame end beam (motor point
L1 outboard of its centre, frame point Lb) and on Km2/Cm2 at the crossbeam (motor point L2
inboard, frame point Lb - L1 - L2), and on its rotor through the bearing stiffness Kmb.

Every connector is stored as its elongation, a linear combination of the full coordinates, so the
stiffness and damping matrices are k w w^T summed: symmetric by construction. The three motor
options of the paper are coordinate reductions x_full = T q of the same connector set:

* ``elastic``  - the paper's model, T = I.
* ``lumped``   - each motor rigidly part of its frame (zm = zt - d bt, bm = bt); the bearing
  Kmb, which is what couples stator and rotor, is left out.
* ``isolated`` - the motors alone on fixed supports (car body, frames, wheelsets held at zero).

Flexible car body (``carbody_modes`` N > 0): the car body is the free-free beam of
``mbs.physics.carbody``; its rigid bounce zc and pitch bc keep the paper's Mc and Jc, and N bending
coordinates ``qc1 .. qcN`` (modal mass Mc each) are appended AFTER the 18 rigid coordinates, so
``coords(N)[:18] == COORDS`` and everything indexed by those names is unchanged. A car body point
moves by zc - x bc + sum_k phi_k(x) qc_k (``carbody_point_weights``, the one definition used for
the secondary suspension points and the floor outputs). Each bending mode's stiffness
omega_k^2 Mc and damping 2 zeta_c omega_k Mc is a connector over its own coordinate, so every
engine that consumes the connectors (or K and C) has it.

Separate rotor (``motor_rotor="separate"``, docs/motor-rotor.md): each motor's rotor is a body of
its own, bounce zr_i and pitch br_i (mass Mr, pitch inertia Jr), coordinates ``zr1, br1, ..,
zr4, br4`` appended LAST (after any bending coordinates), so again ``coords(..)[:18] == COORDS``.
The rotor sits in its stator on two bearings Kbr/Cbr at +-Lbr, is tied to its wheelset (the
gearbox pinion) by the coupling Kcp/Ccp, and is pulled towards the stator by the unbalanced
magnetic pull, a negative stiffness k_ump = pi Rr Lr B0^2 / (2 mu0 g0) split over two points at
the Gauss abscissae +-Lr/(2 sqrt 3): exact for a pull uniform along the core, bounce -k_ump and
relative pitch -k_ump Lr^2/12. The paper's bearing Kmb is then left out (the bearings replace
it) and the wheelset keeps Mw - Mr where Mw holds the rotor (the paper's Table 1,
``Mw_includes_rotor``), Mw where it is the wheelset alone (``Parameters.wheelset_mass``).
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from . import carbody
from .assembly import stamp
from ..util.errors import ParameterError
from .parameters import GRAVITY, Parameters

COORDS = ("zc", "bc", "zt1", "bt1", "zt2", "bt2", "zw1", "zw2", "zw3", "zw4",
          "zm1", "bm1", "zm2", "bm2", "zm3", "bm3", "zm4", "bm4")
IDX = {name: i for i, name in enumerate(COORDS)}
MOTOR_OPTIONS = ("elastic", "lumped", "isolated")
ROTOR_OPTIONS = ("lumped", "separate")     # the paper's rotor in the wheelset, or its own body
# the parameters only a separate rotor reads (g0 and e are read by the lumped rotor too)
SEPARATE_ROTOR_SYMBOLS = ("Mr", "Jr", "Kbr", "Cbr", "Lbr", "Kcp", "Ccp", "Rr", "Lr", "B0")
ROTOR_COORDS = tuple(f"{d}r{i}" for i in range(1, 5) for d in ("z", "b"))
MU0 = 4e-7 * math.pi        # vacuum permeability, H/m
CARBODY_OPTIONS = ("rigid", "flexible")
MAX_CARBODY_MODES = 6       # bending modes of the flexible car body (the 6th: 186 Hz by default)

# Which frame each wheelset/motor belongs to, and on which side (+1 leading, -1 trailing).
WHEEL_FRAME = (1, 1, 2, 2)
WHEEL_SIDE = (+1, -1, +1, -1)


BODY_KINDS = ("carbody", "frame", "wheelset", "motor", "rotor")


def body_names(rotors: bool = True) -> dict:
    """{body name: (kind, index)} of every body the model may have (index 0 for the car body,
    1-2 for the frames, 1-4 for wheelsets, motors and rotors; the rotors with ``rotors``)."""
    out = {"carbody": ("carbody", 0)}
    out.update({f"frame{j}": ("frame", j) for j in (1, 2)})
    out.update({f"wheelset{i}": ("wheelset", i) for i in range(1, 5)})
    out.update({f"motor{i}": ("motor", i) for i in range(1, 5)})
    if rotors:
        out.update({f"rotor{i}": ("rotor", i) for i in range(1, 5)})
    return out


_BODY_NAMES = body_names()


def _body_entry(name: str) -> tuple:
    try:
        return _BODY_NAMES[name]
    except KeyError:
        raise ParameterError(f"unknown body {name!r}; bodies: {', '.join(_BODY_NAMES)}") from None


def body_kind(name: str) -> str:
    """The kind of a body by its name ('frame2' -> 'frame'), from the table of ``body_names``."""
    return _body_entry(name)[0]


def body_index(name: str) -> int:
    """The index of a body by its name ('frame2' -> 2, 'carbody' -> 0), from ``body_names``."""
    return _body_entry(name)[1]


@dataclass(frozen=True)
class Body:
    """A rigid body of the vehicle: its coordinates in the full vector and its inertia."""
    name: str
    mass: float                 # kg
    inertia: float | None       # kg m^2 (None: bounce only)
    z: int                      # index of the bounce coordinate
    beta: int | None            # index of the pitch coordinate (None: bounce only)
    kind: str = ""              # BODY_KINDS
    index: int = 0              # 0 car body, 1-2 frames, 1-4 wheelsets, motors, rotors


@dataclass(frozen=True)
class Connector:
    """A linear spring-damper; its elongation is ``sum(w[i] * x[i])`` over the full coordinates.

    ``ends`` keeps the same information in multibody form, for engines that build connectors
    between bodies: ((body_name, x_offset_m), (body_name or None for ground, x_offset_m)).
    ``kind`` (CONNECTOR_KINDS), ``index`` (the frame j, wheelset or motor i, or bending mode k
    it belongs to) and ``tag`` ("outer" / "inner" for a rotor's bearing and pull point, else
    "") say what it is, so that no user of a connector parses its name.
    """
    name: str
    k: float                    # N/m
    c: float                    # N s/m
    w: np.ndarray               # (len(coords),)
    ends: tuple                 # for a bending mode's own spring: (("carbody", "qck"),)
    kind: str = ""
    index: int = 0
    tag: str = ""


# secondary{j}, primary{i}, motor{i}_Km1, motor{i}_Km2, motor{i}_Kmb, rotor{i}_bearing_{tag},
# rotor{i}_coupling, rotor{i}_ump_{tag}, carbody_bending{k}
CONNECTOR_KINDS = ("secondary", "primary", "km1", "km2", "kmb", "rotor_bearing", "coupling", "ump",
                   "carbody_bending")


def coords(carbody_modes: int = 0, motor_rotor: str = "lumped") -> tuple:
    """The full coordinates: the 18 rigid-body ones (COORDS), then the car body's bending
    coordinates qc1 .. qcN of a flexible car body (N = carbody_modes, 0 for the rigid one), then
    with a separate rotor the rotor coordinates zr1, br1, .., zr4, br4."""
    if motor_rotor not in ROTOR_OPTIONS:
        raise ParameterError(f"motor_rotor must be one of {ROTOR_OPTIONS}, got {motor_rotor!r}")
    if (not isinstance(carbody_modes, (int, np.integer)) or isinstance(carbody_modes, bool)
            or not 0 <= carbody_modes <= MAX_CARBODY_MODES):
        raise ParameterError(f"carbody_modes must be an integer in [0, {MAX_CARBODY_MODES}] "
                             f"(0: rigid car body), got {carbody_modes!r}")
    return (COORDS + tuple(f"qc{k}" for k in range(1, carbody_modes + 1))
            + (ROTOR_COORDS if motor_rotor == "separate" else ()))


def has_rotor(coords_: tuple) -> bool:
    """Whether the coordinates hold separate rotors (motor_rotor="separate")."""
    return "zr1" in coords_


def ump_stiffness(p: Parameters) -> float:
    """Unbalanced magnetic pull stiffness (N/m) of one rotor, k_ump = pi Rr Lr B0^2 / (2 mu0 g0):
    the linear (small eccentricity e << g0), unsaturated pull of a sinusoidal air-gap field of
    peak B0 over a rotor of radius Rr and core length Lr, with no damping of the pull by
    parallel paths or rotor currents (an upper bound; valid for pole pairs >= 2, where the
    eccentricity's field harmonics p +- 1 do not reach the fundamental's order). docs/motor-rotor.md."""
    return math.pi * p.Rr * p.Lr * p.B0 ** 2 / (2 * MU0 * p.g0)


def check_rotor(p: Parameters) -> None:
    """Refuse a separate rotor the model cannot hold: Mr >= Mw where Mw includes the rotor (the
    wheelset would keep no mass), or a magnetic pull at or above the bearings' stiffness in bounce (k_ump >= 2 Kbr) or in
    relative pitch (k_ump Lr^2/12 >= 2 Kbr Lbr^2): the rotor would be pulled onto the stator."""
    if p.Mw_includes_rotor and p.Mr >= p.Mw:
        raise ParameterError(
            f"Mr = {p.Mr:g} kg (rotor mass) must be smaller than Mw = {p.Mw:g} kg: with a separate "
            "rotor the wheelset keeps Mw - Mr (Mw_includes_rotor = true: the paper's Mw holds the "
            "rotor; set it false if Mw is the wheelset alone)")
    k = ump_stiffness(p)
    kb = 2 * p.Kbr
    if k >= kb:
        raise ParameterError(
            f"unbalanced magnetic pull k_ump = {k:.4g} N/m (pi Rr Lr B0^2 / (2 mu0 g0)) is at or "
            f"above the bearing stiffness 2 Kbr = {kb:.4g} N/m (margin {kb - k:.4g} N/m, "
            f"{(kb - k) / kb:+.1%}): the rotor would be pulled onto the stator; raise Kbr or g0, "
            "or lower B0")
    kp, kbp = k * p.Lr ** 2 / 12, kb * p.Lbr ** 2
    if kp >= kbp:
        raise ParameterError(
            f"unbalanced magnetic pull in relative pitch k_ump Lr^2/12 = {kp:.4g} N m/rad is at "
            f"or above the bearing pitch stiffness 2 Kbr Lbr^2 = {kbp:.4g} N m/rad (margin "
            f"{kbp - kp:.4g} N m/rad): the rotor would tilt onto the stator; raise Kbr or Lbr")


def check_rotor_ignored(p: Parameters, motor_rotor: str) -> None:
    """Refuse parameters of the separate rotor (SEPARATE_ROTOR_SYMBOLS) changed from Table 1
    with the lumped rotor, which would ignore them."""
    if motor_rotor == "separate":
        return
    table1 = Parameters()
    changed = [k for k in SEPARATE_ROTOR_SYMBOLS if getattr(p, k) != getattr(table1, k)]
    if changed:
        raise ParameterError(
            f"{', '.join(f'{k}={getattr(p, k):g}' for k in changed)}: parameters of the separate "
            "rotor, ignored by the lumped rotor (the paper's, part of Mw); give "
            "motor_rotor='separate' (--motor-rotor separate) or leave them out")


def check_support(p: Parameters, motor: str, motor_rotor: str = "lumped") -> None:
    """Refuse a zero stiffness that leaves a body of the vehicle statically unsupported, by name:
    Km1 or Km2 = 0 with hung motors ("elastic", "isolated": the motor would pivot about its
    other hanger, its pitch held by nothing but the weak bearing Kmb), Kpz = 0 on wheels (the
    frames would rest on the motors' bearings Kmb, or on nothing with lumped motors), Kbr = 0
    with a separate rotor (checked before check_rotor, whose margins divide by it)."""
    if motor_rotor == "separate" and not p.Kbr > 0:
        raise ParameterError(
            f"Kbr = {p.Kbr:g} N/m: with a separate rotor (motor_rotor='separate') the rotor rests "
            "on its two bearings alone; a zero bearing stiffness leaves it unsupported (the "
            "magnetic pull would draw it onto the stator); give a positive value")
    if motor in ("elastic", "isolated"):
        zero = [k for k in ("Km1", "Km2") if not getattr(p, k) > 0]
        if zero:
            other = {"Km1": "Km2", "Km2": "Km1"}
            why = (f"each motor would hang on {other[zero[0]]} alone and pivot about it, its "
                   f"pitch held only by the bearing Kmb = {p.Kmb:g} N/m" if len(zero) == 1
                   else "the motors would hang on nothing but the bearing Kmb")
            raise ParameterError(
                f"a statically unsupported motor (zero: {', '.join(zero)}): {why}, metres of "
                "sag; give positive hanger stiffnesses (--motor lumped takes each motor as part "
                "of its frame, without hangers)")
    if motor != "isolated" and not p.Kpz > 0:
        raise ParameterError(
            f"Kpz = {p.Kpz:g} N/m: with no primary suspension the bogie frames would rest on "
            f"{'the motor bearings Kmb = ' + format(p.Kmb, 'g') + ' N/m' if motor == 'elastic' else 'nothing'}"
            " (statically unsupported: metres of sag); give a positive value")


def carbody_bending_modes(carbody: str, carbody_modes) -> int:
    """Bending coordinates of a car body option: carbody_modes (1..MAX_CARBODY_MODES, checked
    whatever the option) for "flexible", 0 for "rigid"."""
    if carbody not in CARBODY_OPTIONS:
        raise ParameterError(f"carbody must be one of {CARBODY_OPTIONS}, got {carbody!r}")
    if (not isinstance(carbody_modes, (int, np.integer)) or isinstance(carbody_modes, bool)
            or not 1 <= carbody_modes <= MAX_CARBODY_MODES):
        raise ParameterError(f"carbody_modes must be an integer in [1, {MAX_CARBODY_MODES}], "
                             f"got {carbody_modes!r}")
    return int(carbody_modes) if carbody == "flexible" else 0


def floor_points(p: Parameters) -> dict:
    """{signal prefix: x (m)} of the car body floor points above the bogies (x = +-Lc)."""
    return {"carbody_bogie1": p.Lc, "carbody_bogie2": -p.Lc}


# the car body points the ride indices are evaluated at: its centre and the floor points
CARBODY_POINTS = ("carbody", "carbody_bogie1", "carbody_bogie2")


def hanger_frame_points(p: Parameters) -> dict:
    """{signal prefix ``frame{j}_motor{i}_{km1|km2}``: (frame j, x m)}: the points of the bogie
    frames where the motor hangers Km1 (end beam, x = +-Lb) and Km2 (crossbeam) attach, x + ahead
    of the frame centre; the same points the connectors of ``connectors`` use."""
    out = {}
    for i in range(1, 5):
        j, s = WHEEL_FRAME[i - 1], WHEEL_SIDE[i - 1]
        out[f"frame{j}_motor{i}_km1"] = (j, s * p.Lb)
        out[f"frame{j}_motor{i}_km2"] = (j, s * p.crossbeam_offset)
    return out


def frame_point_weights(j: int, x: float, coords=COORDS) -> np.ndarray:
    """Weights over ``coords`` giving the vertical displacement (m, + down) of frame j's point
    at x (m, + ahead of its centre): zt_j - x bt_j."""
    w = np.zeros(len(coords))
    w[IDX[f"zt{j}"]] = 1.0
    w[IDX[f"bt{j}"]] = -x
    return w


def bending_modes(coords_: tuple) -> list[tuple[int, int]]:
    """(index in coords_, mode number k) of each car body bending coordinate qck."""
    return [(i, int(c[2:])) for i, c in enumerate(coords_) if c.startswith("qc")]


def carbody_point_weights(p: Parameters, x: float, coords=COORDS) -> np.ndarray:
    """Weights over ``coords`` giving the car body's vertical displacement (m, + down) at the
    longitudinal offset x (m, + ahead of its centre, |x| <= Lcar/2): zc - x bc for the rigid
    body, plus sum_k phi_k(x) qc_k for the bending coordinates present (mbs.physics.carbody)."""
    if not abs(x) <= p.Lcar / 2:
        raise ParameterError(f"a car body point must lie within +-Lcar/2 = +-{p.Lcar / 2} m, got x = {x}")
    w = np.zeros(len(coords))
    w[IDX["zc"]] = 1.0
    w[IDX["bc"]] = -x
    for i, k in bending_modes(coords):
        w[i] = carbody.mode_shape(k, x, p.Lcar)
    return w


def bodies(p: Parameters, coords: tuple = COORDS) -> list[Body]:
    """The rigid bodies over the full coordinates ``coords``: with separate rotors (rotor
    coordinates in ``coords``) the four rotors too, and the wheelsets keep
    ``p.wheelset_mass(True)`` (Mw - Mr where Mw includes the rotor)."""
    rotor = has_rotor(coords)
    mw = p.wheelset_mass(rotor)
    out = [Body("carbody", p.Mc, p.Jc, IDX["zc"], IDX["bc"], "carbody", 0)]
    out += [Body(f"frame{j}", p.Mt, p.Jt, IDX[f"zt{j}"], IDX[f"bt{j}"], "frame", j) for j in (1, 2)]
    out += [Body(f"wheelset{i}", mw, None, IDX[f"zw{i}"], None, "wheelset", i) for i in range(1, 5)]
    out += [Body(f"motor{i}", p.Mm, p.Jm, IDX[f"zm{i}"], IDX[f"bm{i}"], "motor", i)
            for i in range(1, 5)]
    if rotor:
        out += [Body(f"rotor{i}", p.Mr, p.Jr, coords.index(f"zr{i}"), coords.index(f"br{i}"),
                     "rotor", i) for i in range(1, 5)]
    return out


def _point(p: Parameters, body: Body | None, x: float, coords: tuple) -> np.ndarray:
    """Weights giving the vertical displacement of a point at offset x (m) ahead of a body's centre."""
    if body is not None and body.name == "carbody":
        return carbody_point_weights(p, x, coords)
    w = np.zeros(len(coords))
    if body is not None:
        w[body.z] = 1.0
        if body.beta is not None:
            w[body.beta] = -x
    return w


def connectors(p: Parameters, coords: tuple = COORDS) -> list[Connector]:
    b = {body.name: body for body in bodies(p, coords)}
    rotor = has_rotor(coords)

    def link(name, k, c, upper, xu, lower, xl, kind, index, tag=""):
        w = _point(p, b[upper], xu, coords) - _point(p, b[lower], xl, coords)
        return Connector(name, k, c, w, ((upper, xu), (lower, xl)), kind, index, tag)

    out = []
    for j, side in ((1, +1), (2, -1)):
        out.append(link(f"secondary{j}", p.Ksz, p.Csz, "carbody", side * p.Lc, f"frame{j}", 0.0,
                        "secondary", j))
    for i in range(1, 5):
        j, s = WHEEL_FRAME[i - 1], WHEEL_SIDE[i - 1]
        out.append(link(f"primary{i}", p.Kpz, p.Cpz, f"frame{j}", s * p.Lt, f"wheelset{i}", 0.0,
                        "primary", i))
    for i in range(1, 5):
        j, s = WHEEL_FRAME[i - 1], WHEEL_SIDE[i - 1]
        out.append(link(f"motor{i}_Km1", p.Km1, p.Cm1, f"frame{j}", s * p.Lb,
                        f"motor{i}", s * p.L1, "km1", i))
        out.append(link(f"motor{i}_Km2", p.Km2, p.Cm2, f"frame{j}", s * p.crossbeam_offset,
                        f"motor{i}", -s * p.L2, "km2", i))
        if not rotor:
            out.append(link(f"motor{i}_Kmb", p.Kmb, 0.0, f"motor{i}", 0.0, f"wheelset{i}", 0.0,
                            "kmb", i))
    if rotor:
        out += rotor_connectors(p, link)
    for i, k in bending_modes(coords):
        # the beam's own modal spring and damper, omega_k^2 m_k and 2 zeta_c omega_k m_k (m_k = Mc)
        w_k = carbody.omega(k, p.Lcar, p.EIc, p.Mc)
        e = np.zeros(len(coords))
        e[i] = 1.0
        out.append(Connector(f"carbody_bending{k}", w_k**2 * p.Mc, 2 * p.zeta_c * w_k * p.Mc, e,
                             (("carbody", coords[i]),), "carbody_bending", k))
    return out


ROTOR_BEARINGS = ("outer", "inner")   # the bearing towards the frame end beam (+s Lbr), the other


def rotor_connectors(p: Parameters, link) -> list[Connector]:
    """Per motor i: the bearings ``rotor{i}_bearing_{outer,inner}`` (Kbr, Cbr; stator at s Lbr,
    -s Lbr, s = +1 for motors 1, 3, -1 for the mirrored 2, 4), the coupling ``rotor{i}_coupling``
    (Kcp, Ccp; rotor centre to wheelset) and the magnetic pull ``rotor{i}_ump_{outer,inner}``
    (-k_ump/2 each at +-Lr/(2 sqrt 3), no damping). ``link`` as in ``connectors``."""
    out = []
    k_half = -ump_stiffness(p) / 2
    xg = p.Lr / (2 * math.sqrt(3.0))
    for i in range(1, 5):
        s = WHEEL_SIDE[i - 1]
        m, r = f"motor{i}", f"rotor{i}"
        for tag, sign in zip(ROTOR_BEARINGS, (+1, -1)):
            x = sign * s * p.Lbr
            out.append(link(f"{r}_bearing_{tag}", p.Kbr, p.Cbr, m, x, r, x, "rotor_bearing", i, tag))
        out.append(link(f"{r}_coupling", p.Kcp, p.Ccp, r, 0.0, f"wheelset{i}", 0.0, "coupling", i))
        for tag, sign in zip(ROTOR_BEARINGS, (+1, -1)):
            x = sign * s * xg
            out.append(link(f"{r}_ump_{tag}", k_half, 0.0, m, x, r, x, "ump", i, tag))
    return out


def motor_positions(p: Parameters) -> list[float]:
    """Offset (m) of each motor's centre of mass from its frame centre (+ ahead)."""
    return [WHEEL_SIDE[i] * p.motor_offset for i in range(4)]


# Heights (m) of the body reference points above the wheel centres, for drawings only: the model
# has no vertical lever arms (every element acts vertically), so these change no force.
DRAWING_HEIGHTS = {"wheelset": 0.0, "motor": 0.0, "rotor": 0.0, "frame": 0.35, "carbody": 1.9}


def body_positions(p: Parameters, rotors: bool = False) -> dict:
    """{body name: longitudinal position (m) of its centre, + ahead of the car body centre};
    with ``rotors`` the separate rotors' too (at their motors' centres)."""
    x = {"carbody": 0.0, "frame1": p.Lc, "frame2": -p.Lc}
    for i in range(1, 5):
        xf = x[f"frame{WHEEL_FRAME[i - 1]}"]
        x[f"wheelset{i}"] = xf + WHEEL_SIDE[i - 1] * p.Lt
        x[f"motor{i}"] = xf + motor_positions(p)[i - 1]
    if rotors:
        for i in range(1, 5):
            x[f"rotor{i}"] = x[f"motor{i}"]      # the rotor turns in its stator, centred
    return x


@dataclass(frozen=True)
class ReducedConnector:
    """A connector active in a motor option: elongation w . q over the independent coordinates."""
    name: str
    k: float
    c: float
    w: np.ndarray
    kind: str = ""              # Connector.kind
    index: int = 0
    tag: str = ""


@dataclass(frozen=True)
class VehicleModel:
    """Vehicle matrices in the independent coordinates q of one motor option (x_full = T q)."""
    option: str
    T: np.ndarray               # (18, n)
    names: tuple                # names of q
    M: np.ndarray               # (n, n)
    C: np.ndarray
    K: np.ndarray
    f_gravity: np.ndarray       # (n,) N or N m
    f_unbalance: np.ndarray     # (n,) unit-amplitude unbalance load shape: times F_u cos(w t)
    #                             (on the motors, F_u = Mm e w^2; on separate rotors Mr e w^2)
    wheel: np.ndarray           # (4, n) rows give z_w of each wheelset; zero rows when absent
    has_wheels: bool
    connectors: tuple           # ReducedConnector, the springs K and C are made of
    nodes: tuple                # (body name, indices into q): the bodies that remain
    coords: tuple = COORDS      # names of the full coordinates x_full (rows of T)
    motor_rotor: str = "lumped"  # ROTOR_OPTIONS
    preloads: tuple = ()        # (connector name, N): static preloads in f_gravity (coupling_alignment)

    @property
    def n(self) -> int:
        return self.T.shape[1]


def full_matrices(p: Parameters, coords: tuple = COORDS):
    """M of the elastic vehicle over the full coordinates, gravity and unbalance load shapes.

    A bending coordinate has the modal mass Mc and no gravity load (its mode shape is orthogonal
    to the rigid translation)."""
    n = len(coords)
    M = np.zeros((n, n))
    for body in bodies(p, coords):
        M[body.z, body.z] = body.mass
        if body.beta is not None:
            M[body.beta, body.beta] = body.inertia
    for i, _ in bending_modes(coords):
        M[i, i] = p.Mc
    f_g = np.zeros(n)
    for body in bodies(p, coords):
        f_g[body.z] = GRAVITY * body.mass
    f_u = np.zeros(n)
    where = "zr" if has_rotor(coords) else "zm"       # the unbalance acts on the rotor
    for i in range(1, 5):
        f_u[coords.index(f"{where}{i}")] = 1.0
    return M, f_g, f_u


def reduction(p: Parameters, option: str, coords: tuple = COORDS) -> tuple[np.ndarray, tuple]:
    """T (len(coords) x n) and the names of the independent coordinates for a motor option."""
    if option not in MOTOR_OPTIONS:
        raise ParameterError(f"motor option must be one of {MOTOR_OPTIONS}, got {option!r}")
    n = len(coords)
    if option == "elastic":
        return np.eye(n), coords
    rotor = [i for i, c in enumerate(coords) if c in ROTOR_COORDS]   # always independent
    if option == "isolated":       # the car body, bending included, is held at zero
        keep = [IDX[c] for c in COORDS if c.startswith(("zm", "bm"))] + rotor
        T = np.zeros((n, len(keep)))
        T[keep, range(len(keep))] = 1.0
        return T, tuple(coords[k] for k in keep)
    # lumped: the motor follows its frame as a rigid attachment
    keep = list(range(IDX["zm1"])) + [i for i, _ in bending_modes(coords)] + rotor
    T = np.zeros((n, len(keep)))
    T[keep, range(len(keep))] = 1.0
    for i, d in enumerate(motor_positions(p), start=1):
        j = WHEEL_FRAME[i - 1]
        T[IDX[f"zm{i}"], IDX[f"zt{j}"]] = 1.0
        T[IDX[f"zm{i}"], IDX[f"bt{j}"]] = -d
        T[IDX[f"bm{i}"], IDX[f"bt{j}"]] = 1.0
    return T, tuple(coords[k] for k in keep)


def build_vehicle(p: Parameters, option: str = "elastic", carbody_modes: int = 0,
                  motor_rotor: str = "lumped") -> VehicleModel:
    """The vehicle of a motor option, with a rigid car body (carbody_modes = 0) or a flexible one
    with that many bending modes, and the rotors lumped into the wheelsets (the paper) or
    separate bodies (``motor_rotor="separate"``; refused by ``check_rotor``)."""
    full = coords(carbody_modes, motor_rotor)
    if motor_rotor == "separate":
        check_rotor(p)
    T, names = reduction(p, option, full)
    M, f_g, f_u = full_matrices(p, full)
    n = T.shape[1]
    active = []
    for con in connectors(p, full):
        if option == "lumped" and con.kind == "kmb":
            continue  # the stator-rotor coupling is what the lumped option leaves out
        w = T.T @ con.w
        if np.any(np.abs(w) > 1e-12):  # a spring inside a rigid attachment does not deform
            active.append(ReducedConnector(con.name, con.k, con.c, w, con.kind, con.index, con.tag))
    K = np.zeros((n, n))
    C = np.zeros((n, n))
    for con in active:
        stamp(K, C, range(n), con.w, con.k, con.c)
    f_gravity = T.T @ f_g
    preloads = ()
    if motor_rotor == "separate":
        preloads = coupling_alignment(active, K, f_gravity, names)
        for con, force in zip(active, [dict(preloads).get(c.name, 0.0) for c in active]):
            f_gravity = f_gravity + force * con.w
    wheel_full = np.zeros((4, len(full)))
    for i in range(4):
        wheel_full[i, IDX[f"zw{i + 1}"]] = 1.0
    groups: dict[str, list[int]] = {}
    for i, name in enumerate(names):
        groups.setdefault(body_of(name), []).append(i)
    return VehicleModel(
        option=option, T=T, names=names, M=T.T @ M @ T, C=C, K=K,
        f_gravity=f_gravity, f_unbalance=T.T @ f_u,
        wheel=wheel_full @ T, has_wheels=(option != "isolated"),
        connectors=tuple(active), nodes=tuple((b, tuple(ix)) for b, ix in groups.items()),
        coords=full, motor_rotor=motor_rotor, preloads=preloads,
    )


def motors_on_frame(j: int) -> list[int]:
    """The motors i (1-4) that hang on frame j (1, 2)."""
    return [i for i in range(1, 5) if WHEEL_FRAME[i - 1] == j]


def reduced_bodies(p: Parameters, veh: VehicleModel) -> list[Body]:
    """The bodies that stay bodies in ``veh``'s motor option (those of ``veh.nodes``), each with
    the mass (kg) and pitch inertia (kg m^2, about its centre) it moves with. A ``lumped`` motor
    is a rigid part of its frame, so the frame carries Mt + sum Mm and Jt + sum (Jm + Mm d^2),
    d (m) each motor's offset from the frame centre (motor_positions): the diagonal the
    reduction T^T M T gives it (equal to rounding; the off-diagonal mass-pitch term cancels, as
    the two motors sit at +-d). For engines that build bodies rather than take M."""
    kept = {name for name, _ in veh.nodes}
    full = {body.name: body for body in bodies(p, veh.coords)}
    out = []
    for body in full.values():
        if body.name not in kept:
            continue
        if veh.option == "lumped" and body.kind == "frame":
            mass, inertia = body.mass, body.inertia
            for i in motors_on_frame(body.index):
                motor, d = full[f"motor{i}"], motor_positions(p)[i - 1]
                mass += motor.mass
                inertia += motor.inertia + motor.mass * d * d
            body = dataclasses.replace(body, mass=mass, inertia=inertia)
        out.append(body)
    return out


def coupling_alignment(active, K: np.ndarray, f_g: np.ndarray, names) -> tuple:
    """((coupling connector name, preload N), ...): the drive couplings installed aligned at the
    static ride height. The model's springs are unloaded at zero coordinates, so without this
    the coupling (Kcp, rotor to wheelset) would carry Kcp times the frame's whole static sag on
    the primary suspension (5e5 N/m x 64 mm = 32 kN) and tilt the motor by ~9 mrad. The preload
    is its elongation at the equilibrium of the vehicle without the couplings and with the
    wheelsets at zero (on a rigid rail), times Kcp: at that equilibrium the couplings carry no
    force; on a track the wheelsets' static settlement (~0.1 mm) leaves them Kcp times that."""
    cps = [c for c in active if c.kind == "coupling" and c.k != 0.0]
    if not cps:
        return ()
    Kf = K.copy()
    for c in cps:
        Kf -= c.k * np.outer(c.w, c.w)
    free = [i for i, n in enumerate(names) if not n.startswith("zw")]
    q = np.zeros(len(names))
    try:
        q[free] = np.linalg.solve(Kf[np.ix_(free, free)], f_g[free])
    except np.linalg.LinAlgError:
        # a motor held by its coupling alone (zero hangers or bearings): nothing to align it
        # against, the coupling stays unloaded at zero like the other springs (the spectral
        # engine's affine parts, built with the suspension symbols at zero, land here; they
        # need no static load)
        return ()
    if not np.all(np.isfinite(q)):
        return ()
    return tuple((c.name, float(c.k * (c.w @ q))) for c in cps)


def body_of(coord: str) -> str:
    """'zt1' -> 'frame1', 'bc' -> 'carbody', 'qc1' (car body bending 1) -> 'carbody', 'zr2' ->
    'rotor2'."""
    body = {"c": "carbody", "t": "frame", "w": "wheelset", "m": "motor", "r": "rotor"}[coord[1]]
    return body if coord[0] == "q" else body + coord[2:]


def mirror(names) -> np.ndarray | None:
    """The fore-aft mirror map R over coordinates ``names`` (q -> R q, R @ R = I): car body pitch
    and bending mode k change sign as (-1)^(k+1) and -1; frame 1 <-> 2, wheelset and motor
    1 <-> 4, 2 <-> 3, each pitch with a sign change (a point at x moves by z - x beta). None if
    a partner is missing from ``names``."""
    partner = {"c": {"": ""}, "t": {"1": "2", "2": "1"},
               "w": {"1": "4", "2": "3", "3": "2", "4": "1"},
               "m": {"1": "4", "2": "3", "3": "2", "4": "1"},
               "r": {"1": "4", "2": "3", "3": "2", "4": "1"}}
    index = {n: i for i, n in enumerate(names)}
    R = np.zeros((len(names), len(names)))
    for i, n in enumerate(names):
        if n.startswith("qc"):                              # free-free bending mode k
            j, sign = i, (-1.0) ** (int(n[2:]) + 1)
        else:
            other = n[:2] + partner[n[1]][n[2:]]
            if other not in index:
                return None
            j, sign = index[other], (-1.0 if n[0] == "b" else 1.0)
        R[j, i] = sign
    return R


def symmetry_basis(names, *matrices):
    """(Q, n_plus): an orthogonal Q (n, n) whose first n_plus columns span the mirror-symmetric
    and the others the antisymmetric coordinate combinations, if the mirror map R of ``names``
    commutes with every matrix given (then Q^T A Q is block diagonal for each); else None."""
    R = mirror(names)
    if R is None:
        return None
    for A in matrices:
        if np.abs(R @ A @ R - A).max() > 1e-9 * max(np.abs(A).max(), 1e-300):
            return None
    val, vec = np.linalg.eigh(R)
    order = np.argsort(-val, kind="stable")          # +1 (symmetric) first
    return vec[:, order], int(np.sum(val > 0))
