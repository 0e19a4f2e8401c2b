"""A scenario (what to simulate) and the coupled model assembled from it (what engines solve).

The coupled model is linear except for the four Hertz contacts:

    M_v qdd_v + C_v qd_v + K_v q_v = f_g + f_u cos(w t) - W^T P          (vehicle, q_v)
    M_t qdd_t + C_t qd_t + K_t q_t = Phi(xi(t))^T P                      (track window, q_t)
    P_n = hertz(delta_n),  delta_n = W_n q_v - Phi_n(xi_n) q_t - z_v,n(t)

W picks the wheelset bounce coordinates, Phi_n the rail mode shapes at wheel n's position xi_n in
the track window. Everything here is shared by the engines: matrices, contact constant, wheel
positions and window shifts per time step, irregularity seen by each wheel, static equilibrium.
"""
from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, fields

import numpy as np

from . import contact, rubber
from ..excitation import defects, irregularity
from ..util.checks import choice, in_range
from ..util.errors import ParameterError
from .parameters import Parameters
from .rail import DEFAULT_RAIL, RAIL_OPTIONS
from .slab import DEFAULT_SLAB_BAYS, DEFAULT_SLAB_MODES_PER_BAY, SLAB_BASES, SlabWindow, slab_window
from .track import TRACK_OPTIONS, TrackWindow, track_window
from .vehicle import (MOTOR_OPTIONS, ROTOR_OPTIONS, VehicleModel, build_vehicle,
                      carbody_bending_modes, check_rotor, check_rotor_ignored, check_support)

ROTOR_SPEED_AT_200 = 392.0  # rad/s at 200 km/h (paper, Section 3); proportional to speed
DEFAULT_SLEEPERS = 60       # ballasted track, chosen by the convergence study in docs/model.md
DEFAULT_MODES_PER_SLEEPER = 3
MIN_STATISTICS_SAMPLES = 10  # samples after discard: RMS, maxima and the ride indices need a record


@dataclass(frozen=True)
class Scenario:
    """Everything that defines one run. Units: km/h, s, rad/s, m.

    ``irregularity=None`` picks the paper's class for the speed; ``wavelengths=None`` (m) the
    spectrum's validity band (cn-hsr: 2-200 m), else 1-80 m; ``rotor_speed=None`` scales
    392 rad/s at 200 km/h with speed; ``n_modes=None`` takes 3 rail modes per sleeper bay.
    ``carbody="flexible"`` makes the car body the free-free beam of mbs.physics.carbody with
    ``carbody_modes`` bending modes (1-6); the default ``"rigid"`` is the paper's.
    ``n_sleepers=None`` takes the track's default window: 60 sleepers on the ballasted track.
    ``track="slab"`` is the slab track of mbs.physics.slab: ``n_sleepers`` then counts fastener bays
    (None: ``DEFAULT_SLAB_BAYS`` of the base, the window whose receptance is within 1 % of a long
    track's), ``slab_modes`` (None: 2 per bay) the slab beam's modes, ``slab_base`` "rigid" or
    "elastic".
    ``irregularity_scale`` multiplies the random profile. Local defects (``mbs.excitation.defects``):
    ``rail_dips`` ((x m, depth m, length m[, "cosine" | "joint"]), ...), ``wheel_flats`` ((wheelset 1-4, chord m[, "sharp" | "rounded"]), ...),
    ``wheel_polygons`` ((wheelset, order, amplitude m[, phase rad]), ...).
    ``profile``: a measured track profile file (mbs.excitation.measured) instead of the random profile;
    ``profile_start`` the track position (m) of its first sample (default: under the last
    wheelset at t = 0); ``profile_filter`` band-filters it to ``wavelengths`` (default: only
    when ``wavelengths`` is given).
    ``motor_rotor="separate"`` gives each motor a rotor body on its bearings, with the drive
    coupling and the unbalanced magnetic pull (mbs.physics.vehicle, docs/motor-rotor.md); the
    default ``"lumped"`` is the paper's rotor, part of the wheelset mass.
    ``rail`` the rail's beam theory on either track (mbs.physics.rail): ``"euler-bernoulli"``
    (default, the paper's Eq. 19) or ``"timoshenko"`` (shear and rotary inertia; docs/rail.md).
    ``mount_model="hysteretic"`` makes each motor hanger rubber, Km_i (1 + i eta_i) with the loss
    factors eta1, eta2 of ``params``, in parallel with Cm_i (mbs.physics.rubber: exact on the
    spectral engine, a fitted Maxwell ladder in the time domain); the default ``"viscous"`` is
    the paper's Kelvin-Voigt hanger Km_i, Cm_i, and refuses a loss factor it would ignore.
    """
    params: Parameters = field(default_factory=Parameters)
    speed_kmh: float = 250.0
    duration: float = 10.0
    dt: float = 5e-4
    track: str = "ballasted"
    irregularity: str | None = None
    seed: int = 0
    wavelengths: tuple | None = None
    motor: str = "elastic"
    rotor_speed: float | None = None
    tread: str = "worn"
    discard: float = 0.0
    n_sleepers: int | None = None
    n_modes: int | None = None
    recycle_track: bool = True
    newmark_beta: float = 0.25
    newmark_gamma: float = 0.5
    carbody: str = "rigid"
    carbody_modes: int = 2
    irregularity_scale: float = 1.0
    rail_dips: tuple = ()
    wheel_flats: tuple = ()
    wheel_polygons: tuple = ()
    slab_modes: int | None = None
    slab_base: str = "rigid"
    profile: str | None = None
    profile_start: float | None = None
    profile_filter: bool | None = None
    motor_rotor: str = "lumped"
    rail: str = DEFAULT_RAIL
    mount_model: str = "viscous"

    def __post_init__(self):
        in_range("speed_kmh", self.speed_kmh, 0.0, 600.0)
        in_range("duration", self.duration, 0.0, 3600.0, lo_open=True)
        in_range("dt", self.dt, 0.0, 0.01, lo_open=True)
        in_range("discard", self.discard, 0.0, self.duration, hi_open=True)
        choice("track", self.track, TRACK_OPTIONS)
        choice("motor", self.motor, MOTOR_OPTIONS)
        choice("motor_rotor", self.motor_rotor, ROTOR_OPTIONS)
        self._check_mount_model()
        choice("tread", self.tread, contact.TREADS)
        choice("rail", self.rail, RAIL_OPTIONS)
        carbody_bending_modes(self.carbody, self.carbody_modes)
        if self.irregularity is not None:
            choice("irregularity", self.irregularity, irregularity.IRREGULARITY_OPTIONS)
        if self.rotor_speed is not None:
            in_range("rotor_speed", self.rotor_speed, 0.0, 5000.0)
        in_range("newmark_beta", self.newmark_beta, 0.0, 0.5, lo_open=True)
        in_range("newmark_gamma", self.newmark_gamma, 0.5, 1.0)
        if not isinstance(self.seed, (int, np.integer)) or self.seed < 0:
            raise ParameterError(f"seed must be a non-negative integer, got {self.seed!r}")
        if not isinstance(self.params, Parameters):
            raise ParameterError("params must be an mbs.Parameters instance")
        self._check_ignored()
        choice("slab_base", self.slab_base, SLAB_BASES)
        if self.n_sleepers is None:
            object.__setattr__(self, "n_sleepers", default_window(self.track, self.slab_base))
        check_support(self.params, self.motor, self.motor_rotor)
        check_rotor_ignored(self.params, self.motor_rotor)
        if self.motor_rotor == "separate":
            check_rotor(self.params)
        if self.profile is not None:
            self._check_profile()
        if self.wavelengths is None:     # the spectrum's validity band, else 1-80 m
            object.__setattr__(self, "wavelengths", irregularity.default_band(self.spectrum))
        object.__setattr__(self, "wavelengths", irregularity.check_band(self.wavelengths))
        if self.profile is None:
            irregularity.check_spectrum_band(self.spectrum, self.wavelengths)
        in_range("irregularity_scale", self.irregularity_scale, 0.0, 100.0)
        self._check_defects()
        if self.steps < 1:
            raise ParameterError(f"duration / dt must give at least one step, got {self.steps}")
        kept = self.steps + 1 - math.ceil(self.discard / self.dt - 1e-9)
        if kept < MIN_STATISTICS_SAMPLES:
            raise ParameterError(
                f"discard = {self.discard!r} s leaves {max(kept, 0)} samples of the {self.duration:g} s "
                f"run for the statistics, fewer than {MIN_STATISTICS_SAMPLES}: discard must be at "
                f"most duration - {MIN_STATISTICS_SAMPLES - 1} dt = "
                f"{self.duration - (MIN_STATISTICS_SAMPLES - 1) * self.dt:g} s")
        name = "lfs" if self.track == "slab" else "ls"
        if self.speed * self.dt >= self.spacing:
            raise ParameterError(
                f"speed * dt = {self.speed * self.dt:.3f} m must be below the "
                f"{'fastener' if name == 'lfs' else 'sleeper'} spacing "
                f"{name} = {self.spacing} m (reduce dt)")
        if self.track == "slab" and not (isinstance(self.slab_modes_resolved, (int, np.integer))
                                         and 1 <= self.slab_modes_resolved <= 8000):
            raise ParameterError(
                f"slab_modes must be an integer in [1, 8000], got {self.slab_modes!r}")
        if self.track == "ballasted":
            zero = [k for k in ("Kp", "Kb", "Kf") if getattr(self.params, k) == 0]
            if zero:        # the rail - pad - sleeper - ballast - subgrade chain is broken
                raise ParameterError(f"{', '.join(zero)} = 0 on the ballasted track: a zero "
                                     "stiffness leaves a body unsupported (the rail, sleepers or "
                                     "ballast would fall); give a positive value")
        if self.track == "slab":
            chain = ("Kfs", "Kca") + (("Ksg",) if self.slab_base == "elastic" else ())
            zero = [k for k in chain if getattr(self.params, k) == 0]
            if zero:        # the rail - fastener - slab - mortar (- base - subgrade) chain is broken
                raise ParameterError(f"{', '.join(zero)} = 0 on the slab track: a zero stiffness "
                                     "leaves a layer unsupported (the rail, slab or base would "
                                     "fall); give a positive value")
        if self.track in ("ballasted", "slab"):
            n_min = math.ceil(self.span / self.spacing) + 3
            if not isinstance(self.n_sleepers, (int, np.integer)) or not n_min <= self.n_sleepers <= 2000:
                raise ParameterError(
                    f"n_sleepers must be an integer in [{n_min}, 2000] (the window must hold the "
                    f"vehicle, {self.span:.1f} m, plus margins), got {self.n_sleepers!r}")
            if not isinstance(self.modes, (int, np.integer)) or not 1 <= self.modes <= 8000:
                raise ParameterError(f"n_modes must be an integer in [1, 8000], got {self.n_modes!r}")

    def _check_mount_model(self):
        rubber.check_mount_model(self.mount_model)
        etas = {k: getattr(self.params, k) for k in ("eta1", "eta2")}
        if self.mount_model == "viscous":
            given = [k for k, v in etas.items() if v != 0.0]
            if given:
                raise ParameterError(
                    f"{', '.join(given)} (hanger loss factor) acts with mount_model='hysteretic' "
                    f"only; the viscous hangers would ignore it (give mount_model='hysteretic', or "
                    f"map the loss factor to Cm with mount='elastomer', mbs.physics.mounts)")
            if self.params.f_Km != 0.0:
                raise ParameterError(
                    f"f_Km = {self.params.f_Km!r} Hz (the rubber's reference frequency) acts with "
                    f"mount_model='hysteretic' only; the viscous hangers would ignore it")
        for k, v in etas.items():
            rubber.check_loss_factor(k, v)
        rubber.check_reference_hz("f_Km", self.params.f_Km)
        if self.params.f_Km != 0.0 and not any(etas.values()):
            raise ParameterError(
                f"f_Km = {self.params.f_Km!r} Hz (the rubber's reference frequency) anchors the "
                f"rubber's loss; with eta1 = eta2 = 0 the hangers are plain springs and would "
                f"ignore it (give eta1, eta2, or leave f_Km at 0)")

    def _check_profile(self):
        """A measured profile (mbs.excitation.measured): read, placed, checked against the run; filtered to
        the band only if one is given (else used as measured over the band it resolves)."""
        from ..excitation import measured
        if self.irregularity is not None:
            raise ParameterError(f"give irregularity ({self.irregularity!r}) or profile, not both: "
                                 "the measured profile replaces the random one")
        object.__setattr__(self, "profile", str(self.profile))
        prof = measured.read(self.profile)
        given = self.wavelengths is not None
        band = irregularity.check_band(self.wavelengths if given else measured.resolvable_band(prof))
        measured.check_band(prof, band)
        filt = given if self.profile_filter is None else bool(self.profile_filter)
        start = -self.span if self.profile_start is None else float(self.profile_start)
        if not math.isfinite(start):
            raise ParameterError(f"profile_start must be a finite track position (m), got {start}")
        object.__setattr__(self, "wavelengths", band)
        object.__setattr__(self, "profile_filter", filt)
        object.__setattr__(self, "profile_start", start)
        self.placed_profile()         # refuses a profile too short for the run

    def placed_profile(self):
        """The measured profile on the track (mbs.excitation.measured.Placed), or None."""
        if self.profile is None:
            return None
        from ..excitation import measured
        return measured.place(self.profile, self.profile_start,
                              self.wavelengths if self.profile_filter else None, -self.span,
                              self.speed * self.duration, self.speed_kmh, self.duration)

    def _check_defects(self):
        """Validate the local defects and store them as plain tuples (hashable, JSON-able)."""
        R = self.params.R
        dips = defects.rail_dips(self.rail_dips, (-self.span, self.speed * self.duration))
        flats = defects.wheel_flats(self.wheel_flats, R)
        polys = defects.wheel_polygons(self.wheel_polygons, R)
        defects.check_resolution(dips, flats, polys, self.speed * self.dt, R)
        object.__setattr__(self, "rail_dips", tuple((d.x, d.depth, d.length, d.shape) for d in dips))
        object.__setattr__(self, "wheel_flats", tuple((f.wheelset, f.length, f.shape) for f in flats))
        object.__setattr__(self, "wheel_polygons",
                           tuple((q.wheelset, q.order, q.amplitude, q.phase) for q in polys))

    @property
    def defects(self) -> tuple:
        """(RailDip, ...), (WheelFlat, ...), (WheelPolygon, ...)."""
        return (tuple(defects.RailDip(*d) for d in self.rail_dips),
                tuple(defects.WheelFlat(*f) for f in self.wheel_flats),
                tuple(defects.WheelPolygon(*q) for q in self.wheel_polygons))

    # --- resolved values ---------------------------------------------------------------
    @property
    def speed(self) -> float:
        """m/s"""
        return self.speed_kmh / 3.6

    @property
    def span(self) -> float:
        """Distance (m) from the first to the last wheelset, 2 (Lc + Lt)."""
        return 2 * (self.params.Lc + self.params.Lt)

    @property
    def steps(self) -> int:
        return int(round(self.duration / self.dt))

    @property
    def spectrum(self) -> str:
        if self.profile is not None:
            import os
            return f"measured profile {os.path.basename(self.profile)}"
        return self.irregularity or irregularity.default_class(self.speed_kmh)

    @property
    def omega(self) -> float:
        """Rotor speed (rad/s)."""
        if self.rotor_speed is not None:
            return float(self.rotor_speed)
        return ROTOR_SPEED_AT_200 * self.speed_kmh / 200.0

    RPM_LIKE = 3.0      # rotor_speed this many times the speed-proportional value: a note

    def plausibility_warnings(self) -> list[str]:
        """Values outside what real vehicles have, said (the run goes on with them): the
        parameters' plausible ranges, and a rotor speed far above the one the gear ratio gives
        at this speed (392 rad/s at 200 km/h), as a value in rpm would be (x 60 / 2 pi)."""
        from .parameters import plausibility_warnings
        out = plausibility_warnings(self.params)
        geared = ROTOR_SPEED_AT_200 * self.speed_kmh / 200.0
        if self.rotor_speed is not None and geared > 0 and self.rotor_speed > self.RPM_LIKE * geared:
            out.append(f"rotor_speed = {self.rotor_speed:g} rad/s is {self.rotor_speed / geared:.3g} x "
                       f"the {geared:.4g} rad/s of the gear ratio at {self.speed_kmh:g} km/h "
                       f"(392 rad/s at 200 km/h); if it is in rpm, that is "
                       f"{self.rotor_speed * 2 * math.pi / 60:.4g} rad/s; it is used as given")
        return out

    @property
    def unbalance_force(self) -> float:
        """Amplitude (N) of the rotor unbalance force per motor: Mm e w^2 as the paper has it
        (on the motor), Mr e w^2 on a separate rotor."""
        mass = self.params.Mr if self.motor_rotor == "separate" else self.params.Mm
        return mass * self.params.e * self.omega ** 2

    @property
    def bending_modes(self) -> int:
        """Car body bending modes in the model: carbody_modes if flexible, 0 if rigid."""
        return carbody_bending_modes(self.carbody, self.carbody_modes)

    @property
    def spacing(self) -> float:
        """The track window's shift (m): the fastener spacing lfs on slab track, else ls."""
        return self.params.lfs if self.track == "slab" else self.params.ls

    @property
    def slab_modes_resolved(self):
        """Slab beam modes of the slab window (slab_modes, or 2 per fastener bay)."""
        if self.slab_modes is not None:
            return self.slab_modes
        return DEFAULT_SLAB_MODES_PER_BAY * self.n_sleepers

    @property
    def modes(self) -> int:
        return self.n_modes if self.n_modes is not None else DEFAULT_MODES_PER_SLEEPER * self.n_sleepers

    def _check_ignored(self) -> None:
        """Refuse an input this scenario would ignore (IGNORED_INPUTS: one line naming it). Here
        an input counts as given when it differs from the field's default."""
        refuse_ignored(vars(self), lambda rule: not rule.is_unset(getattr(self, rule.field)))

    # the parameter symbols __post_init__ never reads (with motor_rotor="lumped"): the motor
    # suspension a design search varies
    PARAMS_UNCHECKED = frozenset({"Km1", "Km2", "Cm1", "Cm2"})
    LOSS_FACTORS = frozenset({"eta1", "eta2"})  # unchecked too with mount_model="hysteretic"
    RUBBER = LOSS_FACTORS | {"f_Km"}

    def with_params(self, params: "Parameters", changed) -> "Scenario":
        """This scenario on ``params``, which differ from its own only in the symbols
        ``changed``. Where those are suspension values no check of the scenario reads
        (PARAMS_UNCHECKED; motor_rotor "lumped") it is a copy with the new params, else a
        validated rebuild, as replace(params=params)."""
        import copy
        import dataclasses
        unchecked = self.PARAMS_UNCHECKED | (self.RUBBER if self.mount_model == "hysteretic"
                                             else frozenset())
        if (self.motor_rotor != "separate" and isinstance(params, Parameters)
                and unchecked.issuperset(changed)
                and all(0.0 <= getattr(params, k) <= 1.0 for k in self.LOSS_FACTORS & set(changed))
                and ("f_Km" not in changed or rubber.reference_ok(params.f_Km))):
            check_support(params, self.motor)      # Km1 = 0 or Km2 = 0: an unsupported motor
            new = copy.copy(self)
            object.__setattr__(new, "params", params)
            return new
        return dataclasses.replace(self, params=params)

    def replace(self, **changes) -> "Scenario":
        """A copy with some fields changed. A band that is the default of the current spectrum
        follows a change of spectrum (german-low -> cn-hsr: 1-80 m -> 2-200 m); so does a window
        that is the default of the current track and base (slab, rigid -> elastic base:
        120 -> 180 bays)."""
        import dataclasses
        if ("n_sleepers" not in changes
                and self.n_sleepers == default_window(self.track, self.slab_base)):
            changes["n_sleepers"] = None
        if ("wavelengths" not in changes and self.profile is None and "profile" not in changes
                and tuple(self.wavelengths) == irregularity.default_band(self.spectrum)):
            changes["wavelengths"] = None
        return dataclasses.replace(self, **changes)

    def inputs(self) -> dict:
        """Every value actually used, for the JSON record."""
        d = {f.name: getattr(self, f.name) for f in fields(self)}   # shallow: asdict deep-copies
        d["params"] = self.params.as_dict()
        # the placeholder defaults no source gave (g0): a record read back keeps them placeholders
        d["params_placeholders"] = self.params.placeholders()
        d.update(irregularity=self.spectrum, rotor_speed=self.omega, n_modes=self.modes,
                 wavelengths=list(self.wavelengths), steps=self.steps,
                 rail_dips=[list(d) for d in self.rail_dips],
                 wheel_flats=[list(f) for f in self.wheel_flats],
                 wheel_polygons=[list(q) for q in self.wheel_polygons])
        if self.profile is not None:
            from ..excitation import measured
            d["profile_summary"] = measured.describe(self.placed_profile(), self.wavelengths,
                                                     -self.span, self.speed * self.duration)
        if self.track == "rigid":
            d.update(n_sleepers=None, n_modes=None, rail=None)
        if self.track == "slab":
            d.update(slab_modes=self.slab_modes_resolved)
        else:
            d.update(slab_modes=None, slab_base=None)
        if self.carbody == "rigid":
            d.update(carbody_modes=None)
        return d


class Spelling:
    """How a refusal names the inputs: here as the Scenario's fields (``slab_base``,
    ``track='slab'``); the command line spells them as its options (``--slab-base``,
    ``--track slab``)."""

    def name(self, field: str) -> str:
        return field

    def setting(self, field: str, value) -> str:
        return f"{field}={value!r}"

    def value(self, value) -> str:
        return repr(value)


@dataclass(frozen=True)
class Ignored:
    """An input that a run would ignore, refused: ``field`` when it is given and
    ``ignored(values)`` holds (values: the run's inputs by field). ``why(spelling, values)``:
    the reason, naming other inputs through the spelling. ``unset``: the field's values that
    mean "not given" to a Scenario, which cannot tell a default from a value given."""
    field: str
    ignored: Callable[[Mapping], bool]
    why: Callable[[Spelling, Mapping], str]
    unset: tuple = (None,)

    def is_unset(self, value) -> bool:
        return any(value is u if u is None else (np.ndim(value) == 0 and value == u)
                   for u in self.unset)


def _other_track(s: Spelling, v: Mapping) -> str:
    return f"applies to {s.setting('track', 'slab')} only, not {s.value(v['track'])}"


def _no_random_profile(v: Mapping) -> bool:
    return v["profile"] is None and v["irregularity"] == "none"


# The one list of ignored inputs: the Scenario applies it (an input given = not at its
# default), the command line too (an input given = its option given), in the options' words.
IGNORED_INPUTS = (
    Ignored("slab_modes", lambda v: v["track"] != "slab", _other_track),
    Ignored("slab_base", lambda v: v["track"] != "slab", _other_track, ("rigid",)),
    Ignored("n_modes", lambda v: v["track"] == "rigid", lambda s, v: "the rigid track has no rail modes"),
    Ignored("n_sleepers", lambda v: v["track"] == "rigid",
            lambda s, v: "the rigid track has no sleepers", (None, DEFAULT_SLEEPERS)),
    Ignored("seed", lambda v: v["profile"] is not None,
            lambda s, v: f"{s.name('profile')} replaces the random profile, so no realisation "
                         "is drawn", (0,)),
    Ignored("profile_start", lambda v: v["profile"] is None,
            lambda s, v: f"places a measured profile ({s.name('profile')}), and none is given"),
    Ignored("profile_filter", lambda v: v["profile"] is None,
            lambda s, v: f"filters a measured profile ({s.name('profile')}), and none is given"),
    Ignored("rail", lambda v: v["track"] == "rigid", lambda s, v: "the rigid track has no rail beam",
            (DEFAULT_RAIL,)),
    Ignored("recycle_track", lambda v: v["track"] == "rigid",
            lambda s, v: "the rigid track has no window to recycle", (True,)),
    Ignored("wavelengths", _no_random_profile,
            lambda s, v: f"{s.setting('irregularity', 'none')} has no random profile to band-limit"),
    Ignored("irregularity_scale", _no_random_profile,
            lambda s, v: f"{s.setting('irregularity', 'none')} has no random profile to scale",
            (1.0,)),
)


def refuse_ignored(values: Mapping, given: Callable[[Ignored], bool],
                   spelling: Spelling = Spelling()) -> None:
    """ParameterError "<input>: <why>; leave it out" for the first rule of IGNORED_INPUTS whose
    input is ``given`` (a test of the rule) and ignored with ``values`` (the run's inputs by
    Scenario field)."""
    for rule in IGNORED_INPUTS:
        if given(rule) and rule.ignored(values):
            raise ParameterError(f"{spelling.name(rule.field)}: {rule.why(spelling, values)}; "
                                 "leave it out")


@dataclass
class CoupledModel:
    """The assembled system for one scenario, as both engines consume it."""
    scenario: Scenario
    vehicle: VehicleModel
    track: TrackWindow | SlabWindow | None
    G: float                    # contact constant, m/N^(2/3)
    P0: float                   # static wheel load, N
    t: np.ndarray               # (steps + 1,) s
    zv: np.ndarray              # (steps + 1, 4) irregularity under each wheel, m
    xi: np.ndarray              # (steps + 1, 4) wheel positions in the track window, m
    shifts: np.ndarray          # (steps + 1,) window shifts applied up to each step
    unbalance: float            # N, Scenario.unbalance_force (Mm or Mr) e w^2
    q_ref: np.ndarray           # vehicle static equilibrium on the smooth track (reported zero)
    q0: np.ndarray              # initial vehicle state (static equilibrium with zv(0))
    u0: np.ndarray              # initial track state
    P_init: np.ndarray          # initial contact forces

    @property
    def has_contact(self) -> bool:
        return self.vehicle.has_wheels

    def vehicle_force(self, t: float | np.ndarray) -> np.ndarray:
        """External vehicle load (gravity + unbalance) at time(s) t, shape (..., n_v)."""
        t = np.asarray(t, dtype=float)
        cos = np.cos(self.scenario.omega * t)[..., None]
        return self.vehicle.f_gravity + self.unbalance * cos * self.vehicle.f_unbalance

    def initial_vehicle_acceleration(self) -> np.ndarray:
        """Vehicle accelerations at t = 0 from the equations of motion (the state starts at rest)."""
        veh = self.vehicle
        f = self.vehicle_force(0.0) - veh.wheel.T @ self.P_init - veh.K @ self.q0
        return np.linalg.solve(veh.M, f)

    def rail_modes(self, step: int) -> np.ndarray:
        """(4, NM) rail mode shapes under the wheels at a step (empty on the rigid track)."""
        if self.track is None:
            return np.zeros((4, 0))
        return self.track.modes_at(self.xi[step])


def default_window(track: str, slab_base: str = "rigid") -> int:
    """The default window (sleepers, or fastener bays on slab track) of a track and base."""
    if track == "slab":
        return DEFAULT_SLAB_BAYS[slab_base]
    return DEFAULT_SLEEPERS


def wheel_offsets(p: Parameters) -> np.ndarray:
    """Distance (m) of each wheelset behind the leading one."""
    return np.array([0.0, 2 * p.Lt, 2 * p.Lc, 2 * (p.Lc + p.Lt)])


def wheel_schedule(sc: Scenario, track: TrackWindow, t: np.ndarray):
    """Wheel positions in the travelling window (m) and window shifts done, at times t (s).

    The leading wheel starts at a whole number of sleeper spacings from the window's rear end
    (mid-bay); the window moves forward by ls each time the vehicle has advanced ls, keeping
    equal margins behind the last and ahead of the first wheel. Returns (xi (len(t), 4),
    shifts (len(t),)).
    """
    p = sc.params
    s_front = sc.speed * t
    s_wheels = s_front[:, None] - wheel_offsets(p)[None, :]
    L, ls = track.L, track.ls                  # ls: the window's shift (sleeper or fastener spacing)
    if sc.recycle_track:
        margin = (L - sc.span - ls) / 2        # rear margin at a shift; front margin - ls
        shifts = np.floor(s_front / ls + 1e-9).astype(np.int64)
    else:
        margin = (L - sc.span - s_front[-1]) / 2
        shifts = np.zeros(t.size, dtype=np.int64)
        if margin < 3.0:
            raise ParameterError(
                f"with recycle_track=False the window ({L:.1f} m) must exceed the vehicle span "
                f"plus the distance run ({sc.span + s_front[-1]:.1f} m) by at least 6 m: "
                "raise n_sleepers")
    x_front0 = ls * math.floor((margin + sc.span) / ls)
    return x_front0 + s_wheels - shifts[:, None] * ls, shifts


def scenario_track(sc: Scenario) -> TrackWindow | SlabWindow | None:
    """The track window a scenario runs on (None: the rigid track)."""
    if sc.track == "ballasted":
        return track_window(sc.params, sc.n_sleepers, sc.modes, sc.rail)
    if sc.track == "slab":
        return slab_window(sc.params, sc.n_sleepers, sc.modes, sc.slab_modes_resolved,
                           sc.slab_base, sc.rail)
    return None


def build(scenario: Scenario) -> CoupledModel:
    sc, p = scenario, scenario.params
    vehicle = build_vehicle(p, sc.motor, sc.bending_modes, sc.motor_rotor)
    G = contact.contact_constant(p.R, sc.tread)
    P0 = p.wheel_load(sc.motor_rotor == "separate")
    n = sc.steps
    t = np.arange(n + 1) * sc.dt
    s_front = sc.speed * t                      # leading wheel's track position, m
    s_wheels = s_front[:, None] - wheel_offsets(p)[None, :]

    if vehicle.has_wheels and sc.profile is not None and sc.irregularity_scale != 0.0:
        zv = sc.irregularity_scale * sc.placed_profile()(s_wheels)
    elif vehicle.has_wheels and sc.spectrum != "none" and sc.irregularity_scale != 0.0:
        prof = irregularity.sample(sc.spectrum, s_front[-1] - irregularity.PROFILE_START + 10.0,
                                   sc.seed, sc.wavelengths)
        zv = sc.irregularity_scale * prof(s_wheels)
    else:
        zv = np.zeros_like(s_wheels)
    if vehicle.has_wheels:
        zv = zv + defects.wheel_input(s_wheels, p.R, *sc.defects)

    track = None
    xi = np.zeros_like(s_wheels)
    shifts = np.zeros(n + 1, dtype=np.int64)
    if sc.track != "rigid" and vehicle.has_wheels:
        track = scenario_track(sc)
        xi, shifts = wheel_schedule(sc, track, t)
    unbalance = sc.unbalance_force

    model = CoupledModel(sc, vehicle, track, G, P0, t, zv, xi, shifts, unbalance,
                         q_ref=np.zeros(vehicle.n), q0=np.zeros(vehicle.n),
                         u0=np.zeros(track.n if track else 0), P_init=np.zeros(4))
    model.q_ref, _, _ = static_equilibrium(model, np.zeros(4))
    model.q0, model.u0, model.P_init = static_equilibrium(model, zv[0])
    return model


def static_equilibrium(model: CoupledModel, zv: np.ndarray, tol: float = 1e-9, max_iter: int = 50):
    """Vehicle and track state under gravity with the irregularity zv (m) under the wheels.

    Newton on the whole system, started from the linearised contact at the static load.
    Returns (q_vehicle, q_track, P).
    """
    veh, trk = model.vehicle, model.track
    nv = veh.n
    nt = trk.n if trk is not None else 0
    K = np.zeros((nv + nt, nv + nt))
    K[:nv, :nv] = veh.K
    if trk is not None:
        K[nv:, nv:] = trk.K
    F = np.zeros(nv + nt)
    F[:nv] = veh.f_gravity
    if not model.has_contact:
        x = _solve_static(K, F, model.scenario.params)
        return x[:nv], x[nv:], np.zeros(4)
    # B[:, n]: generalised direction of contact force n; delta = -B^T x - zv
    B = np.zeros((nv + nt, 4))
    B[:nv] = -veh.wheel.T
    if trk is not None:
        B[nv:nv + trk.NM] = model.rail_modes(0).T
    G, P0 = model.G, model.P0
    d0 = contact.static_compression(P0, G)
    kH = contact.linearised_stiffness(P0, G)
    # linearised start: P ~ P0 + kH (delta - d0)
    x = _solve_static(K + kH * B @ B.T, F + B @ (P0 - kH * d0 - kH * zv), model.scenario.params)
    for _ in range(max_iter):
        delta = -B.T @ x - zv
        P = contact.hertz_forces(delta, G)
        kt = contact.hertz_stiffnesses(delta, G)
        r = K @ x - F - B @ P
        if np.linalg.norm(r) <= tol * np.linalg.norm(F):
            return x[:nv], x[nv:], P
        x = x - _solve_static(K + (B * kt) @ B.T, r, model.scenario.params)
    raise ParameterError("static equilibrium not found: check the suspension stiffnesses (a zero "
                         "stiffness leaves a body unsupported, values many orders of magnitude "
                         f"apart make the system too ill-conditioned){_zero_note(model.scenario.params)}")


SUPPORT_RCOND = 1e-12       # smallest singular value / largest of a static stiffness accepted


def well_supported(K: np.ndarray) -> np.ndarray:
    """Whether each static stiffness in ``K`` (n, n) or (designs, n, n) holds every body: finite,
    and its smallest singular value above SUPPORT_RCOND times its largest (a zero stiffness
    makes it singular; values many orders of magnitude apart make it numerically so)."""
    K = np.asarray(K, dtype=float)
    finite = np.all(np.isfinite(K), axis=(-2, -1))
    with np.errstate(all="ignore"):
        sv = np.linalg.svd(np.where(finite[..., None, None], K, 0.0), compute_uv=False)
    return finite & (sv[..., -1] > SUPPORT_RCOND * sv[..., 0])


def zero_stiffnesses(p: Parameters) -> list[str]:
    """The stiffness symbols set to zero."""
    return [f.name for f in fields(p) if f.metadata.get("kind") == "stiffness" and getattr(p, f.name) == 0]


def describe_design(p: Parameters) -> str:
    """The design's values that differ from Table 1, and its zero stiffnesses (for messages)."""
    table1 = Parameters()
    changed = ", ".join(f"{f}={getattr(p, f):g}" for f in p.symbols() if getattr(p, f) != getattr(table1, f))
    zero = zero_stiffnesses(p)
    return (f"the design {changed}" if changed else "the Table 1 design") + (
        f" (zero: {', '.join(zero)})" if zero else "")


def _zero_note(p: Parameters) -> str:
    zero = zero_stiffnesses(p)
    return f"; zero: {', '.join(zero)}" if zero else ""


def _solve_static(A: np.ndarray, b: np.ndarray, p: Parameters) -> np.ndarray:
    """A solve of the static stiffness; a singular one means an unsupported body."""
    try:
        x = np.linalg.solve(A, b)
    except np.linalg.LinAlgError:
        x = None
    if x is None or not np.all(np.isfinite(x)):
        raise ParameterError("static equilibrium: the stiffness matrix is singular, a zero "
                             f"stiffness leaves a body unsupported{_zero_note(p)}")
    return x
