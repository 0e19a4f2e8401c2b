"""Mount technologies of the traction-motor suspension: what a design's variables mean physically.

Every engine models each motor hanger as a spring Km in parallel with a viscous damper Cm
(mbs.physics.vehicle). A mount technology is a design space over that: its own variables, mapped
here, once, to the Km1, Km2, Cm1, Cm2 every engine uses.

``viscous``
    Km1, Km2 (N/m), Cm1, Cm2 (N s/m): the paper's Kelvin-Voigt hangers, any damping.
``elastomer``
    Km1, Km2 (N/m) and the loss factors eta1, eta2 (-) of a rubber mount. Rubber's damping is
    hysteretic: a complex stiffness K (1 + i eta), a loss per cycle independent of frequency. The
    engines take it as its **equivalent viscous damping at a reference frequency**:

        Cm_i = eta_i Km_i / omega_ref

    which gives the same dissipation per cycle as the hysteretic mount at omega_ref, exactly,
    and 1/omega times too much (below) or too little (above) elsewhere. omega_ref is by default
    the motor's own **pitch** frequency on its mounts with the frame held,
    sqrt((Km1 L1^2 + Km2 L2^2) / Jm) (Table 1: 25.1 Hz), because motor pitch is what the design
    objective is most sensitive to: the pitch mode then gets the damping ratio eta / 2 a
    hysteretic mount gives it at resonance. ``reference="bounce"`` uses the bounce frequency
    sqrt((Km1 + Km2) / Mm) (Table 1: 15.2 Hz; with one omega_ref for both hangers the damping
    is proportional to the stiffness, so a mode at omega_j gets zeta_j = eta omega_j / (2
    omega_ref): the pitch mode then 1.65 x too much); a number is a fixed frequency in Hz.
    The reference must lie in REFERENCE_RANGE_HZ (3-60 Hz: between the frame's modes and the
    band where the rotor unbalance and the wheel-rail forces dominate); a design whose own
    frequency falls outside is mapped at the nearest end of the range and flagged
    (``reference_clamped``), a method used outside its validity.
    Loss factors are refused outside (0, 1] (ParameterError): filled natural rubber reaches
    0.05-0.3, highly damped elastomers about 1.
    With ``mount_model="hysteretic"`` (a Scenario field, mbs.physics.rubber) the loss factors
    reach the engines as what they are, the hangers' eta1, eta2: the spectral engine takes
    K (1 + i eta) exactly, the time-domain engines the causal rubber whose storage stiffness is
    Km at the same reference frequency (mbs.physics.rubber; the parameter f_Km); Cm1 = Cm2 = 0.
``hydraulic``
    the elastomer mount plus a hydraulic damper of free coefficient Ch1, Ch2 (N s/m) in
    parallel: Cm_i = eta_i Km_i / omega_ref + Ch_i (hysteretic: Cm_i = Ch_i beside the rubber's
    eta_i). What a damper costs is the user's to set
    (envs.motor_suspension: ``damper_cost``, ``damper_limit``).
"""
from __future__ import annotations

import math

from ..util.errors import ParameterError
from . import rubber

MOUNTS = ("viscous", "elastomer", "hydraulic")
VARIABLES = {"viscous": ("Km1", "Km2", "Cm1", "Cm2"),
             "elastomer": ("Km1", "Km2", "eta1", "eta2"),
             "hydraulic": ("Km1", "Km2", "eta1", "eta2", "Ch1", "Ch2")}
UNITS = {"Km1": "N/m", "Km2": "N/m", "Cm1": "N s/m", "Cm2": "N s/m", "eta1": "-", "eta2": "-",
         "Ch1": "N s/m", "Ch2": "N s/m"}
# the design box of each variable (log scale in the env and the studies)
BOUNDS = {"Km1": (1e5, 1e8), "Km2": (1e5, 1e8), "Cm1": (10.0, 1e5), "Cm2": (10.0, 1e5),
          "eta1": (0.05, 0.3), "eta2": (0.05, 0.3), "Ch1": (10.0, 1e5), "Ch2": (10.0, 1e5)}
REFERENCES = ("pitch", "bounce")
REFERENCE_RANGE_HZ = (3.0, 60.0)
DEFAULT_REFERENCE = "pitch"
RUBBER_ETA = 0.1        # the rubber-damped baseline: Table 1's stiffness with this loss factor
# The base vehicle's value of each variable that is no parameter symbol (base_design): the
# rubber-damped baseline's loss factor and no hydraulic damper. A design handed to
# to_parameters gives every variable of its space; only base_design and apply (the command
# line's --mount-set, which says so) take these.
BASE_VALUES = {"eta1": RUBBER_ETA, "eta2": RUBBER_ETA, "Ch1": 0.0, "Ch2": 0.0}
MOUNT_ONLY = tuple(BASE_VALUES)   # the variables that are no parameter symbol


def check_mount(mount: str) -> str:
    if mount not in MOUNTS:
        raise ParameterError(f"mount must be one of {MOUNTS}, got {mount!r}")
    return mount


def base_design(mount: str, params) -> dict:
    """The base vehicle's design in the variables of ``mount`` (VARIABLES), all of them: Km1,
    Km2 (and the viscous Cm1, Cm2) of ``params`` (a Parameters), the others BASE_VALUES (loss
    factors RUBBER_ETA, no hydraulic damper). What to start a design from when only some of its
    variables change: ``{**base_design(mount, p), "Km1": 2e6}``."""
    check_mount(mount)
    return {k: BASE_VALUES[k] if k in BASE_VALUES else float(getattr(params, k))
            for k in VARIABLES[mount]}


def check_complete(mount: str, design: dict) -> None:
    """Refuses a design that lacks a variable of its space (nothing is filled in silently)."""
    missing = [k for k in VARIABLES[mount] if k not in design]
    if missing:
        raise ParameterError(
            f"the design lacks {', '.join(missing)} of mount={mount!r} (its variables: "
            f"{', '.join(VARIABLES[mount])}); give every one, or start from the base vehicle's "
            f"design: {{**mbs.physics.mounts.base_design({mount!r}, params), ...}} "
            f"(envs.base_design(conditions) for an evaluation)")


def check_reference(reference) -> None:
    if isinstance(reference, str):
        if reference not in REFERENCES:
            raise ParameterError(f"mount_reference must be one of {REFERENCES} or a frequency in "
                                 f"Hz within {REFERENCE_RANGE_HZ}, got {reference!r}")
        return
    lo, hi = REFERENCE_RANGE_HZ
    if isinstance(reference, bool) or not isinstance(reference, (int, float)) or not lo <= reference <= hi:
        raise ParameterError(f"mount_reference must be one of {REFERENCES} or a frequency in Hz "
                             f"within [{lo:g}, {hi:g}], got {reference!r}")


def check_loss_factor(name: str, eta) -> None:
    """Refuses a loss factor outside (0, 1] (arrays: every entry)."""
    try:
        values = [float(x) for x in (eta if hasattr(eta, "__len__") else [eta])]
    except (TypeError, ValueError):
        raise ParameterError(f"{name} (loss factor) must be a number in (0, 1], got {eta!r}") from None
    bad = [x for x in values if not (0.0 < x <= 1.0)]
    if bad:
        raise ParameterError(f"{name} (loss factor of the elastomer mount) must lie in (0, 1], "
                             f"got {bad[0]!r}")


def reference_hz(Km1, Km2, Mm: float, Jm: float, L1: float, L2: float, reference=DEFAULT_REFERENCE):
    """(omega_ref's frequency in Hz, clamped) for hanger stiffnesses Km1, Km2 (numbers or numpy
    arrays): the motor's pitch or bounce frequency on its mounts with the frame held, or the
    fixed frequency given; ``clamped`` is True where it had to be brought into REFERENCE_RANGE_HZ."""
    check_reference(reference)
    lo, hi = REFERENCE_RANGE_HZ
    if not isinstance(reference, str):
        return float(reference), False
    if reference == "pitch":
        w = (Km1 * L1 ** 2 + Km2 * L2 ** 2) / Jm
    else:
        w = (Km1 + Km2) / Mm
    f = w ** 0.5 / (2.0 * math.pi)
    clamped = (f < lo) | (f > hi)
    return (f.clip(lo, hi) if hasattr(f, "clip") else min(max(f, lo), hi)), clamped


def rubber_reference_hz(p, Km1=None, Km2=None):
    """The frequency (Hz) at which the hysteretic hangers' Km1, Km2 are the rubber's storage
    stiffness: ``p.f_Km``, or with f_Km = 0 the motor's pitch frequency on its hangers (clamped to
    REFERENCE_RANGE_HZ); ``Km1``, ``Km2`` (numbers or arrays) for designs that override p's."""
    Km1 = p.Km1 if Km1 is None else Km1
    Km2 = p.Km2 if Km2 is None else Km2
    if p.f_Km > 0.0:
        return p.f_Km + 0.0 * (Km1 + Km2)
    return reference_hz(Km1, Km2, p.Mm, p.Jm, p.L1, p.L2)[0]


def damping(mount: str, Km1, Km2, eta1, eta2, Ch1, Ch2, Mm, Jm, L1, L2, reference=DEFAULT_REFERENCE):
    """(Cm1, Cm2, f_ref Hz, clamped) of an elastomer or hydraulic mount (numbers or arrays)."""
    check_loss_factor("eta1", eta1)
    check_loss_factor("eta2", eta2)
    f, clamped = reference_hz(Km1, Km2, Mm, Jm, L1, L2, reference)
    w = 2.0 * math.pi * f
    c1, c2 = eta1 * Km1 / w, eta2 * Km2 / w
    if mount == "hydraulic":
        c1, c2 = c1 + Ch1, c2 + Ch2
    return c1, c2, f, clamped


def to_parameters(mount: str, design: dict, base, reference=DEFAULT_REFERENCE,
                  mount_model: str = "viscous") -> tuple[dict, dict]:
    """(parameter overrides for Parameters.replace, the mount's record) of a design in the mount's
    own variables, every one of them (check_complete: a missing one is refused, base_design
    gives the base vehicle's); ``base`` is the Parameters the design is applied to (its Mm, Jm,
    L1, L2 set omega_ref, unless the design overrides them). Other parameter symbols pass through; Cm1,
    Cm2 are refused in an elastomer or hydraulic design (they follow from the loss factors).
    ``mount_model``: the Scenario's; "hysteretic" passes the loss factors on as eta1, eta2."""
    check_mount(mount)
    check_reference(reference)
    rubber.check_mount_model(mount_model)
    if mount == "viscous":
        stray = [k for k in design if k in MOUNT_ONLY]
        if stray:
            raise ParameterError(f"{stray} are variables of mount='elastomer' or 'hydraulic', not of "
                                 f"mount='viscous' (variables {VARIABLES['viscous']})")
        check_complete(mount, design)
        return dict(design), ({"technology": "viscous"} if mount_model == "viscous"
                              else {"technology": "viscous", "mount_model": mount_model})
    own = VARIABLES[mount]
    derived = [k for k in design if k in ("Cm1", "Cm2")]
    if derived:
        raise ParameterError(f"{derived} follow from the loss factors in mount={mount!r} "
                             f"(variables {own}); use mount='viscous' to set them directly")
    if mount == "elastomer" and any(k in design for k in ("Ch1", "Ch2")):
        raise ParameterError(f"Ch1, Ch2 (a hydraulic damper) belong to mount='hydraulic', not to "
                             f"mount='elastomer' (variables {own})")
    check_complete(mount, design)
    for k in ("Ch1", "Ch2"):
        if k in design and not (math.isfinite(float(design[k])) and float(design[k]) >= 0.0):
            raise ParameterError(f"{k} (hydraulic damper, N s/m) must be finite and >= 0, got {design[k]!r}")
    rest = {k: v for k, v in design.items() if k not in own}
    Km1, Km2, eta1, eta2 = (float(design[k]) for k in ("Km1", "Km2", "eta1", "eta2"))
    Ch1, Ch2 = (float(design[k]) for k in ("Ch1", "Ch2")) if mount == "hydraulic" else (0.0, 0.0)
    Mm, Jm, L1, L2 = (float(design.get(k, getattr(base, k))) for k in ("Mm", "Jm", "L1", "L2"))
    if not (Km1 > 0 and Km2 > 0):
        raise ParameterError(f"Km1, Km2 must be positive (N/m), got {Km1!r}, {Km2!r}")
    if mount_model == "hysteretic":
        check_loss_factor("eta1", eta1)
        check_loss_factor("eta2", eta2)
        # the rubber's storage stiffness is Km at the viscous mapping's reference frequency:
        # the two stand-ins then agree there, exactly
        f, clamped = reference_hz(Km1, Km2, Mm, Jm, L1, L2, reference)
        # the pitch reference is the engines' own default (f_Km = 0), computed per design; a
        # reference frequency the base parameters give (f_Km) is kept
        given = float(getattr(base, "f_Km", 0.0))
        f_Km = given if reference == "pitch" else float(f)
        label = reference
        if reference == "pitch" and given:
            f, clamped, label = given, False, "f_Km"
        record = {"technology": mount, "mount_model": "hysteretic", "eta1": eta1, "eta2": eta2,
                  "reference": label, "reference_hz": float(f), "reference_clamped": bool(clamped),
                  "Cm1": Ch1 if mount == "hydraulic" else 0.0, "Cm2": Ch2 if mount == "hydraulic" else 0.0}
        if mount == "hydraulic":
            record.update(Ch1=Ch1, Ch2=Ch2)
        return {**rest, "Km1": Km1, "Km2": Km2, "Cm1": record["Cm1"], "Cm2": record["Cm2"],
                "eta1": eta1, "eta2": eta2, "f_Km": f_Km}, record
    c1, c2, f, clamped = damping(mount, Km1, Km2, eta1, eta2, Ch1, Ch2, Mm, Jm, L1, L2, reference)
    record = {"technology": mount, "reference": reference, "reference_hz": float(f),
              "reference_clamped": bool(clamped), "eta1": eta1, "eta2": eta2,
              "Cm1_elastomer": eta1 * Km1 / (2 * math.pi * f), "Cm2_elastomer": eta2 * Km2 / (2 * math.pi * f),
              "Cm1": float(c1), "Cm2": float(c2)}
    if mount == "hydraulic":
        record.update(Ch1=Ch1, Ch2=Ch2)
    return {**rest, "Km1": Km1, "Km2": Km2, "Cm1": float(c1), "Cm2": float(c2)}, record



def apply(mount: str, params, values: dict | None = None, reference=DEFAULT_REFERENCE,
          mount_model: str = "viscous"):
    """(Parameters, record): ``params`` with the hangers of ``mount`` over its Km1, Km2 and the
    mount's own ``values`` (eta1, eta2, Ch1, Ch2), the ones not given from base_design
    (BASE_VALUES), named in ``record["defaults"]`` so that the run can say so: Cm1, Cm2 follow
    from them (to_parameters). "viscous" takes no values and changes nothing. For the command
    line's --mount and the sweep's; ``mount_model``: the run's (to_parameters)."""
    values = dict(values or {})
    stray = [k for k in values if k not in MOUNT_ONLY]
    if stray:
        raise ParameterError(f"mount values {stray}: the mount's own variables are "
                             f"{', '.join(MOUNT_ONLY)} (Km1, Km2 are parameters: --set)")
    base = base_design(mount, params)
    mapped, record = to_parameters(mount, {**base, **values}, params, reference, mount_model=mount_model)
    defaults = {k: base[k] for k in MOUNT_ONLY if k in base and k not in values}
    if defaults:
        record["defaults"] = defaults
    return params.replace(**mapped), record


def rubber_baseline(base) -> dict:
    """The rubber-damped Table 1 design in elastomer variables: base stiffness, eta = RUBBER_ETA
    (the elastomer's base_design)."""
    return base_design("elastomer", base)
