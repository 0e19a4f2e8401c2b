"""Simulation results: time histories, metrics, PSDs, plots, JSON and time-history files.

Conventions: z positive down, pitch positive nose-up. Displacements (and the stator-rotor
clearance zm - zw) are measured from the static equilibrium on the smooth track, so their RMS is
that of the dynamic response; accelerations are absolute. ``rail{i}_deflection`` is the total rail
deflection under wheel i, measured from the unloaded rail (static part included).

With a flexible car body (``coords`` longer than the 18 rigid coordinates) the ``carbody_z_*``
signals are the motion of the floor at the car body centre, zc + sum_k phi_k(0) qc_k (identical
to zc for the rigid body), ``carbody_bending{k}_*`` the modal coordinates, and
``carbody_bogie{1,2}_z_acc`` the floor above each bogie (x = +-Lc); all from
``vehicle.carbody_point_weights``.
"""
from __future__ import annotations

import json
import math
import time
from dataclasses import dataclass, field

import numpy as np

from . import comfort, motor_health, outputs, rotor_health, safety
from .outputs import coordinate_signal_name  # noqa: F401  (its old place, kept for importers)
from ..physics.discretisation import discretisation_warnings
from ..util.errors import ParameterError
from ..physics.parameters import Parameters
from ..physics.scenario import MIN_STATISTICS_SAMPLES
from ..physics.vehicle import CARBODY_POINTS, COORDS, hanger_frame_points, has_rotor

def signal_unit(name: str) -> str:
    """SI unit of a signal by its name ('t' is the time): 'motor1_pitch_acc' -> 'rad/s2' (the
    output catalogue, mbs.analysis.outputs)."""
    unit = outputs.unit_of(name)
    if unit is None:
        raise ParameterError(f"unknown signal {name!r}: the output catalogue has no entry for it")
    return unit


FILE_CONVENTIONS = ("z positive down (rail below its design level, bodies moving down), pitch "
                    "positive nose-up; displacements from the static equilibrium, rail deflection "
                    "from the unloaded rail")


@dataclass
class Result:
    """Time histories of one run (vehicle in the full coordinates ``coords``) and how they were made."""
    inputs: dict
    engine: str
    t: np.ndarray           # (n,) s
    x: np.ndarray           # (n, len(coords)) m or rad, from the static equilibrium
    v: np.ndarray           # (n, len(coords)) m/s or rad/s
    a: np.ndarray           # (n, len(coords)) m/s^2 or rad/s^2
    P: np.ndarray | None    # (n, 4) wheel-rail forces, N (None without wheels)
    zr: np.ndarray | None   # (n, 4) rail deflection under the wheels, m
    zv: np.ndarray | None   # (n, 4) irregularity under the wheels, m
    static_wheel_load: float | None
    discard: float = 0.0
    wall_time_s: float = math.nan
    _signals: dict = field(default_factory=dict, repr=False)
    _connectors: dict | None = field(default=None, repr=False)
    _rotor_cache: tuple | None = field(default=None, repr=False)
    coords: tuple = COORDS  # names of the columns of x, v, a (vehicle.coords)
    warnings: list = field(default_factory=list)   # settings outside the converged range, in words
    # {hanger force signal: (n,) N} beyond k (w . x) + c (w . v): rubber hangers' branch forces
    force_corrections: dict = field(default_factory=dict, repr=False)

    # --- signals -------------------------------------------------------------------------
    def signal_names(self) -> list[str]:
        """Every signal of this run, in the order files list them (catalogue: mbs.analysis.outputs)."""
        linear = list(self._linear())
        eccentricities = list(self._rotor()[0])
        names = [n for n in linear if n not in eccentricities]
        names += list(self._connector_forces())
        names += [motor_health.travel_name(n) for n in self._connector_forces()
                  if motor_health.is_hanger_force(n)]
        names += eccentricities + list(self._rotor()[1])
        if self.P is not None:
            names += [f"wheel{i}_force" for i in range(1, 5)]
            names += [f"rail{i}_deflection" for i in range(1, 5)]
            names += [f"irregularity{i}" for i in range(1, 5)]
        return names

    def signal(self, name: str) -> np.ndarray:
        """A time history by name, e.g. 'motor1_z_acc', 'carbody_pitch_acc', 'wheel1_force'."""
        if not self._signals:
            self._signals = self._all_signals()
        try:
            return self._signals[name]
        except KeyError:
            raise ParameterError(f"unknown signal {name!r}; known: {', '.join(self.signal_names())}") from None

    def _linear(self) -> dict:
        """{name: (w, order)} of the signals that are fixed combinations of the coordinates."""
        return outputs.linear_signals(self.params, self.coords)

    def _all_signals(self) -> dict:
        histories = (self.x, self.v, self.a)
        out = {name: outputs.evaluate_linear(w, histories[order])
               for name, (w, order) in self._linear().items()}
        for name, con in self._connector_forces().items():
            out[name] = motor_health.connector_force(con, self.x, self.v)
            if name in self.force_corrections:
                out[name] = out[name] + self.force_corrections[name]
            if motor_health.is_hanger_force(name):
                out[motor_health.travel_name(name)] = self.x @ con.w
        for name, con in self._rotor()[1].items():
            out[name] = motor_health.connector_force(con, self.x, self.v)
        if self.P is not None:
            for i in range(4):
                out[f"wheel{i + 1}_force"] = self.P[:, i]
                out[f"rail{i + 1}_deflection"] = self.zr[:, i]
                out[f"irregularity{i + 1}"] = self.zv[:, i]
        return out

    @property
    def params(self) -> Parameters:
        """The parameters of the run (from ``inputs``)."""
        return Parameters.from_record(self.inputs["params"], self.inputs.get("params_placeholders", ()))

    @property
    def fs(self) -> float:
        """Sampling rate (Hz) of the histories."""
        return 1.0 / (self.t[1] - self.t[0])

    def _connector_forces(self) -> dict:
        """{signal name: Connector} of the motor suspension active in this run's motor option
        (built once per result: it builds the vehicle)."""
        if self._connectors is None:
            self._connectors = motor_health.motor_force_connectors(self.params, self.inputs["motor"],
                                                                   self.coords)
        return self._connectors

    def _rotor(self) -> tuple:
        """({eccentricity signal: w}, {rotor force signal: Connector}) of separate rotors
        (mbs.analysis.rotor_health), empty dicts without; built once per result."""
        if self._rotor_cache is None:
            p = self.params
            self._rotor_cache = (rotor_health.eccentricity_weights(p, self.coords),
                                 rotor_health.force_connectors(p, self.coords))
        return self._rotor_cache

    @property
    def separate_rotor(self) -> bool:
        return has_rotor(self.coords)

    @property
    def window(self) -> np.ndarray:
        """Boolean mask of the samples used for statistics (t >= discard)."""
        return self.t >= self.discard - 1e-12

    @property
    def rotor_window(self) -> np.ndarray:
        """Boolean mask of the samples of a separate rotor's maxima, DELs, P_eq and rub and
        stability checks: in steady state (rotor_health.steady_state_from), or the statistics
        window when the run is too short to leave the rotor's start-up transient behind."""
        return _rotor_window(self.t, self.params, self.discard)[0]

    # --- statistics ----------------------------------------------------------------------
    def rms(self, name: str) -> float:
        s = self.signal(name)[self.window]
        return float(np.sqrt(np.mean(s**2)))

    def max_abs(self, name: str) -> float:
        return float(np.max(np.abs(self.signal(name)[self.window])))

    def metrics(self) -> dict:
        m = {}
        for i in range(1, 5):
            m[f"motor{i}_z_acc_rms"] = self.rms(f"motor{i}_z_acc")
            m[f"motor{i}_z_acc_max"] = self.max_abs(f"motor{i}_z_acc")
            m[f"motor{i}_pitch_acc_rms"] = self.rms(f"motor{i}_pitch_acc")
            m[f"motor{i}_pitch_acc_max"] = self.max_abs(f"motor{i}_pitch_acc")
            m[f"motor{i}_clearance_rms"] = self.rms(f"motor{i}_clearance")
        m["carbody_z_acc_rms"] = self.rms("carbody_z_acc")
        m["carbody_z_acc_max"] = self.max_abs("carbody_z_acc")
        m["carbody_pitch_acc_rms"] = self.rms("carbody_pitch_acc")
        for j in (1, 2):
            m[f"carbody_bogie{j}_z_acc_rms"] = self.rms(f"carbody_bogie{j}_z_acc")
            m[f"carbody_bogie{j}_z_acc_max"] = self.max_abs(f"carbody_bogie{j}_z_acc")
        m.update(self.comfort_metrics())
        for j in (1, 2):
            m[f"frame{j}_z_acc_rms"] = self.rms(f"frame{j}_z_acc")
            m[f"frame{j}_pitch_acc_rms"] = self.rms(f"frame{j}_pitch_acc")
        w = self.window
        for i in range(1, 5):
            force = None if self.P is None else self.P[w, i - 1]
            m[f"wheel{i}_force_max"] = None if force is None else float(force.max())
            m[f"wheel{i}_force_min"] = None if force is None else float(force.min())
            m[f"wheel{i}_force_std"] = None if force is None else float(force.std())
        m["static_wheel_load"] = self.static_wheel_load
        m["contact_loss_steps"] = 0 if self.P is None else int(np.sum(np.any(self.P[w] <= 0.0, axis=1)))
        for i in range(1, 5):
            m[f"wheel{i}_unloading_max"] = (None if self.P is None else
                                            safety.unloading_ratio_max(self.P[w, i - 1], self.static_wheel_load))
        cons = self._connector_forces()
        if self.separate_rotor:     # the stator-rotor gap is the eccentricity at the bearing planes
            wr, start = _rotor_window(self.t, self.params, self.discard)
            gaps = [np.maximum(np.abs(self.signal(f"motor{i}_eccentricity_outer")[wr]),
                               np.abs(self.signal(f"motor{i}_eccentricity_inner")[wr]))
                    for i in range(1, 5)]
        else:
            gaps = [self.signal(f"motor{i}_clearance")[w] for i in range(1, 5)]
        m.update(motor_health.motor_metrics(self.params.g0, gaps,
                                            {name: self.signal(name)[w] for name in cons}))
        if self.separate_rotor:
            ecc, forces = self._rotor()

            def rotor_metrics(mask):
                record = float(self.t[mask][-1] - self.t[mask][0]) if mask.sum() > 1 else 0.0
                return rotor_health.rotor_metrics(
                    self.params, {n: self.signal(n)[mask] for n in ecc},
                    {n: self.signal(n)[mask] for n in forces},
                    {f"rotor{i}_z_acc": self.signal(f"rotor{i}_z_acc")[mask] for i in range(1, 5)},
                    record)
            # RMS over the statistics window; maxima, DELs and P_eq in the rotor's steady state
            steady = rotor_metrics(wr)
            full = rotor_metrics(w) if start > self.discard else steady
            m.update({k: (full if k.endswith("_rms") else steady)[k] for k in steady})
            m["rotor_steady_state_from"] = start
            m["rotor_critical_eccentricity_ratio"] = rotor_health.critical_eccentricity_ratio(self.params)
        else:
            m["rotor_steady_state_from"] = None
            m["rotor_critical_eccentricity_ratio"] = None
        m.update(self.design_metrics())
        m.update(outputs.extra_metrics(self, outputs.TIME))
        return m

    def design_metrics(self) -> dict:
        """What the motor suspension does to the frame and its own mounts (docs/indices.md):
        frame acceleration at the hanger points, hanger DELs (rainflow, 1 cycle per second of
        the statistics window), mount travel and static sag; None for a hanger that does not
        deform in this motor option."""
        m = {}
        for point in hanger_frame_points(self.params):
            m[f"{point}_z_acc_rms"] = self.rms(f"{point}_z_acc")
            m[f"{point}_z_acc_max"] = self.max_abs(f"{point}_z_acc")
        w = self.window
        cons = self._connector_forces()
        hangers = {n: self.signal(n)[w] for n in cons if motor_health.is_hanger_force(n)}
        record = float(self.t[w][-1] - self.t[w][0]) if w.sum() > 1 else 0.0
        m.update(motor_health.hanger_del_metrics(hangers, record) if record > 0 else {})
        m.update(motor_health.travel_metrics({motor_health.travel_name(n): self.signal(
            motor_health.travel_name(n))[w] for n in hangers}))
        if hangers:
            m.update({k: float(v) for k, v in motor_health.static_sag(
                self.params, separate_rotor=self.separate_rotor).items()})
        for i in range(1, 5):          # a hanger that does not deform: the model says nothing
            for tag in motor_health.HANGERS:
                base = f"motor{i}_{tag}"
                for key in ([base + "_force" + s for s in motor_health.DEL_SUFFIX.values()]
                            + [base + "_travel_rms", base + "_travel_max", base + "_static_sag"]):
                    m.setdefault(key, None)
        return m

    def comfort_metrics(self) -> dict:
        """Sperling index and ISO 2631-1 Wk weighted RMS (m/s^2) at the car body centre and the
        floor points above the bogies, over the statistics window (mbs.analysis.comfort)."""
        m = {}
        for point in CARBODY_POINTS:
            acc = self.signal(f"{point}_z_acc")[self.window]
            m[f"{point}_sperling_z"], m[f"{point}_iso2631_z"] = comfort.ride_indices(acc, self.fs)
        return m

    def psd(self, name: str, nperseg: int | None = None):
        """One-sided PSD (Welch, Hann window) of a signal over the statistics window.

        Returns (f in Hz, PSD in unit^2/Hz). Default segment: 2 s or the whole window.
        """
        s = self.signal(name)[self.window]
        fs = 1.0 / (self.t[1] - self.t[0])
        if nperseg is None:
            nperseg = min(len(s), int(round(2.0 * fs)))
        import scipy.signal    # here, not at import: a plain simulation needs no PSD
        return scipy.signal.welch(s, fs=fs, nperseg=nperseg)

    # --- output --------------------------------------------------------------------------
    def to_dict(self) -> dict:
        metrics = self.metrics()
        return {"engine": self.engine, "inputs": self.inputs, "metrics": metrics,
                "units": outputs.units(metrics), "wall_time_s": self.wall_time_s, "warnings": list(self.warnings),
                "outside_validity": bool(self.warnings)}

    def to_json(self, path) -> None:
        from ..util.fileio import atomic_write
        text = json.dumps(self.to_dict(), indent=2, default=_json_default)
        with atomic_write(path, "w") as f:
            f.write(text)

    def save(self, path) -> None:
        """Time histories to .npz (arrays by signal name) or .csv (one column per signal).

        Both files name the time ``t`` and give every column's SI unit: the .npz in its
        ``units`` entry (a JSON object, name -> unit, with ``conventions``), the .csv in
        '#' comment lines above the header row (``np.genfromtxt(path, delimiter=",",
        names=True, skip_header=2)`` or ``pandas.read_csv(path, comment="#")`` reads it back)."""
        from ..util.fileio import atomic_path  # a full disk or a kill leaves no torn file at path
        path = str(path)
        if not path.endswith((".npz", ".csv")):
            raise ParameterError(f"output file must end in .npz or .csv, got {path!r}")
        names = ["t"] + self.signal_names()
        units = {n: signal_unit(n) for n in names}
        with atomic_path(path) as tmp:
            if path.endswith(".npz"):
                meta = json.dumps({"units": units, "conventions": FILE_CONVENTIONS,
                                   "engine": self.engine})
                # inputs as JSON text: what the animation needs to draw the vehicle
                inputs = json.dumps({"engine": self.engine, "inputs": self.inputs},
                                    default=_json_default)
                np.savez_compressed(tmp, t=self.t, units=np.array(meta), inputs_json=np.array(inputs),
                                    **{n: self.signal(n) for n in names[1:]})
            else:
                data = np.column_stack([self.t] + [self.signal(n) for n in names[1:]])
                header = (f"# mbs {self.engine} time histories; {FILE_CONVENTIONS}\n"
                          f"# units: {','.join(units[n] for n in names)}\n" + ",".join(names))
                np.savetxt(tmp, data, delimiter=",", header=header, comments="", fmt="%.9e")

    def plot(self, path, motor: int = 1) -> None:
        """Time histories and PSDs of motor ``motor``, the car body and, on wheels, the four
        wheel-rail forces and the rail deflections under the wheels (mbs.analysis.plots)."""
        from .plots import plot_result
        plot_result(self, path, motor)

    def summary(self) -> str:
        """A readable table of the main metrics (mbs.analysis.summary: the layout every engine shares)."""
        from . import summary
        i = self.inputs
        return "\n".join([summary.header(self.engine, i, self.wall_time_s),
                          *([i["profile_summary"]] if i.get("profile_summary") else [])]
                         + summary.table(self.metrics(), i, self.params))


def _json_default(o):
    if isinstance(o, (np.integer,)):
        return int(o)
    if isinstance(o, (np.floating,)):
        return float(o)
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, tuple):
        return list(o)
    raise TypeError(f"not JSON serialisable: {type(o)}")


def make_result(model, engine: str, q, qd, qdd, P, zr, start: float,
                force_corrections: dict | None = None) -> Result:
    """The Result of an engine's histories in the model's vehicle coordinates q (model: a
    mbs.physics.scenario.CoupledModel; start: the perf_counter time the run started, for the
    wall time). Every time-domain engine ends its run here. ``force_corrections``: {hanger
    force signal: (n,) N} added to its k (w . x) + c (w . v), the rubber hangers' internal
    branch forces (mount_model "hysteretic")."""
    scenario = model.scenario
    T = model.vehicle.T
    x, v, a = (q - model.q_ref) @ T.T, qd @ T.T, qdd @ T.T
    has_wheels = model.has_contact
    return Result(
        inputs=scenario.inputs(), engine=engine, t=model.t, x=x, v=v, a=a,
        P=P if has_wheels else None, zr=zr if has_wheels else None,
        zv=model.zv if has_wheels else None,
        static_wheel_load=model.P0 if has_wheels else None,
        discard=scenario.discard, wall_time_s=time.perf_counter() - start,
        coords=model.vehicle.coords, force_corrections=dict(force_corrections or {}),
        warnings=(discretisation_warnings(scenario, engine) + scenario.plausibility_warnings()
                  + air_gap_warnings(x, model.vehicle.coords, scenario.params)
                  + rotor_gap_warnings(x, model.vehicle.coords, scenario.params, model.t,
                                       scenario.discard)),
    )


def air_gap_warnings(x: np.ndarray, coords: tuple, p: Parameters) -> list[str]:
    """A line for each motor whose stator-rotor displacement |zm - zw| (x: histories over the
    full coordinates, from the equilibrium) reaches the air gap g0 a user gave: the rotor would
    touch the stator, which the model does not represent. The default g0 is a placeholder
    (docs/indices.md): with the paper's soft bearing Kmb the default run moves the stator by
    more than it, so only a g0 that was set (``Parameters.given``, whatever its value) is
    checked."""
    out = []
    g0 = p.g0
    if not p.given("g0") or has_rotor(coords):    # a separate rotor: rotor_gap_warnings
        return out
    for i in range(1, 5):
        zm, zw = f"zm{i}", f"zw{i}"
        if zm not in coords or zw not in coords:
            continue
        peak = float(np.max(np.abs(x[:, coords.index(zm)] - x[:, coords.index(zw)])))
        if peak >= g0:
            out.append(f"motor {i}: the stator-rotor displacement reaches {peak * 1e3:.3g} mm, at "
                       f"or above the air gap g0 = {g0 * 1e3:g} mm (air-gap ratio "
                       f"{peak / g0:.2f} >= 1): the rotor would touch the stator, which the model "
                       "does not represent")
    return out


def _rotor_window(t: np.ndarray, p: Parameters, discard: float) -> tuple:
    """(mask, start s) of a separate rotor's steady-state window (rotor_health.steady_state_from);
    the statistics window (t >= discard) when fewer than MIN_STATISTICS_SAMPLES remain."""
    start = rotor_health.steady_state_from(p, discard)
    mask = t >= start - 1e-12
    if mask.sum() < MIN_STATISTICS_SAMPLES:
        return t >= discard - 1e-12, float(discard)
    return mask, float(start)


def rotor_gap_warnings(x: np.ndarray, coords: tuple, p: Parameters, t: np.ndarray | None = None,
                       discard: float = 0.0) -> list[str]:
    """Lines for the separate rotors, in their steady state (``_rotor_window``; t, discard of the
    run): an eccentricity at a bearing plane reaching the air gap g0 (the rotor would rub the
    stator), or reaching the critical ratio of the nonlinear pull
    (rotor_health.critical_eccentricity_ratio: the pull's tangent stiffness reaches the
    bearings', the rotor would be pulled onto the stator); and a run too short to leave the
    start-up transient behind."""
    weights = rotor_health.eccentricity_weights(p, coords)
    if not weights:
        return []
    out = []
    if t is None:
        mask, start = np.ones(len(x), dtype=bool), 0.0
    else:
        mask, start = _rotor_window(t, p, discard)
        settle = rotor_health.settling_time(p)
        if start < settle:
            out.append(f"the run ({t[-1]:g} s) is too short to leave the rotors' start-up "
                       f"transient behind (it decays to 1 % in {settle:.3g} s, "
                       "ln(100) / min(Cbr/Mr, Cbr Lbr^2/Jr)): their maxima, DELs and the rub "
                       f"check include it (from t = {start:g} s)")
    eps_c = rotor_health.critical_eccentricity_ratio(p)
    for name, w in weights.items():
        peak = float(np.max(np.abs(x[mask] @ w)))
        if peak >= p.g0:
            out.append(f"{name}: the rotor's eccentricity reaches {peak * 1e3:.3g} mm, at or above "
                       f"the air gap g0 = {p.g0 * 1e3:g} mm: the rotor would rub the stator, which "
                       "the model (linear pull, linear bearings) does not represent")
        elif peak >= eps_c * p.g0:
            out.append(f"{name}: the rotor's eccentricity reaches {peak / p.g0:.3f} g0, at or above "
                       f"the magnetic stability limit {eps_c:.3f} g0, where the nonlinear pull's "
                       "stiffness k_ump (1 + 2 eps^2)(1 - eps^2)^-2.5 reaches the bearings' "
                       f"2 Kbr = {2 * p.Kbr:.3g} N/m: the rotor would be pulled onto the stator, "
                       "which the linear model does not represent")
    return out

