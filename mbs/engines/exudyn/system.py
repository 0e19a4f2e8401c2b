"""ExudynSystem: the Exudyn model of one scenario, kept between runs, and its solver loop."""
from __future__ import annotations

import contextlib
import dataclasses
import os
import time
import warnings

import numpy as np

from ...physics.contact import hertz_forces, hertz_stiffnesses
from ...util.errors import ParameterError, SolverError
from ...util.progress import progress_bar
from . import checks
from . import newton as kn
from .items import ModelItems
from .items import HEIGHT
from ...physics.vehicle import body_kind, body_of

NEWTON_OPTIONS = ("accelerated", "exudyn")
# the wheel-rail contact: one generic object over [rail modes, wheels] whose forceVector the
# engine sets (default; the accelerated path), or Exudyn connectors (a constraint to contact
# points on the rail and a Hertz spring per wheel; Exudyn's own Newton only)
CONTACT_OPTIONS = ("object", "connector")
CONNECTOR_RELATIVE_TOLERANCE = 1e-9
KINEMATICS = ("exact", "small-angle")   # suspension elements: native connectors between
                                        # markers (default), or the model's small-angle matrix
PROGRESS_EVERY = 500          # steps between progress-bar updates
RELATIVE_TOLERANCE = 1e-8     # Exudyn's Newton test: |r| <= 1e-8 |r_0| (r_0: the step's predictor)
# newton="exudyn": Exudyn's modified Newton, allowed 20 iterations on one Jacobian before it
# refactorises (its default 8 made it refactorise every 1.5 steps): with the relative tolerance
# 1e-8 the same agreement with Newmark as 1e-10 with the default, at 0.54 x the wall time
# (docs/exudyn.md, "Speed")
EXUDYN_RELATIVE_TOLERANCE = 1e-8
EXUDYN_MODIFIED_ITERATIONS = 20
SOLUTION_PERIOD = 1e-3              # s between rows of the solution file
SOLUTION_DIGITS = 8                 # digits of its numbers (1e-8 relative: far below the drawing)
ABSOLUTE_TOLERANCE = 1e-10    # ... or |r| <= this (N), raised to the residual's resolution
# a run from t = 0 starts from the scenario's initial state: initial values a call changed by more
# than this (m, rad, m/s; a static solve's roundoff is 1e-13) are refused
INITIAL_STATE_TOLERANCE = 1e-9
OUTPUT_SENSORS = ("carbody", "frame1", "frame2", "motor1", "motor2", "motor3", "motor4")


class _StateViews:
    """Exudyn's current ODE2 coordinates, velocities and accelerations as numpy views
    (``copy=False``), fetched once per run instead of three calls in each user function: Exudyn
    allocates these vectors when a solver initialises and keeps them for the run (the post-step
    function checks the address of a fresh view every PROGRESS_EVERY steps and at the end, and
    fails the run if it moved)."""

    def __init__(self, sd, configuration):
        self._sd, self._cfg = sd, configuration
        self.q = self.v = self.a = None
        self.address = 0

    def refresh(self) -> "_StateViews":
        sd, cfg = self._sd, self._cfg
        self.q = sd.GetODE2Coordinates(cfg, copy=False)
        self.v = sd.GetODE2Coordinates_t(cfg, copy=False)
        self.a = sd.GetODE2Coordinates_tt(cfg, copy=False)
        self.address = self.q.ctypes.data
        return self

    def current(self) -> "_StateViews":
        return self if self.q is not None else self.refresh()


class AcceleratedNewtonUnavailable(RuntimeError):
    """The system is not what the accelerated update assumes (a user changed it)."""


class ExudynSystem:
    """The coupled model of one scenario as named Exudyn items, ready to solve any way.

    ``SC`` (SystemContainer), ``mbs`` (MainSystem), ``items`` (item name -> Exudyn index of its
    object, node, marker, load or sensor), ``model`` (mbs.physics.scenario.CoupledModel),
    ``settings`` (the exudyn.SimulationSettings of the scenario: step, Newmark beta and gamma,
    Newton tolerances). Everything a run needs is installed when the system is built: the pre-
    step function that moves the track window, the pre-residual function that sets the contact
    force at the wheel positions of the time it is called at, and the post-step function that
    records the histories. So

        system.mbs.SolveDynamic(system.settings)        # or exudyn.solver.SolveDynamic(...)
        res = system.result()                           # the Result of the last run

    gives what ``system.solve(newton="exudyn")`` gives. Add bodies, connectors, loads or sensors
    through ``mbs`` as in any Exudyn model (the reference configuration is the static
    equilibrium); the system is kept after a run (its sensors hold their data).
    """

    def __init__(self, model, kinematics: str = "exact", contact: str = "object"):
        import exudyn as exu
        if kinematics not in KINEMATICS:
            raise ParameterError(f"kinematics must be one of {KINEMATICS}, got {kinematics!r}")
        if contact not in CONTACT_OPTIONS:
            raise ParameterError(f"contact must be one of {CONTACT_OPTIONS}, got {contact!r}")
        if contact == "connector" and model.track is None:
            raise ParameterError('contact="connector" needs a flexible track (the rigid track '
                                 'has no rail coordinates to connect to); use contact="object"')
        self.contact = contact
        self.exu, self.model, self.scenario = exu, model, model.scenario
        self.SC = exu.SystemContainer()
        self.mbs = self.SC.AddSystem()
        self.build = ModelItems(exu, self.mbs, model, kinematics, contact)
        self.kinematics = kinematics
        self.items = self.build.items
        _side_view(self.SC, model.scenario.params)
        self.mbs.Assemble()
        self._maps()
        self._contact_f = np.zeros(self.build.NM + 4)
        self._contact_state = "initial"
        self._contact_at_initial_state()
        self._interrupt = False
        self._bar = None
        self._shift_done = 0
        self._reached = -1                  # last step recorded by the current/last run
        n = self.scenario.steps
        nv = model.vehicle.n
        self._hist = {"q": np.empty((n + 1, nv)), "v": np.empty((n + 1, nv)),
                      "a": np.empty((n + 1, nv)), "P": np.zeros((n + 1, 4)),
                      "zr": np.zeros((n + 1, 4))}
        self.mbs.sys = checks.SolverCalls(self.mbs.sys, self.build.set_static)
        self._install_step_functions()
        self.settings = self.simulation_settings("exudyn")
        self.last_stats: dict = {}
        # what a user may change through Exudyn (checks.py): the solver call running, the
        # engine's items, the initial state
        self._run_settings = None           # (settings, call) of a run system.solve started
        self._run_info = None               # checks.describe of the last run's settings
        self._seen_generation = 0
        self._written = np.zeros(n + 1, dtype=bool)     # rows the last run recorded
        self._resampled = {}                # step multiple -> the model at that step
        sd = self.mbs.systemData
        INIT = exu.ConfigurationType.Initial
        self._n_engine = self.n_ode2        # the engine's coordinates come first
        self._initial_state = (sd.GetODE2Coordinates(INIT).copy(),
                               sd.GetODE2Coordinates_t(INIT).copy())
        contact = self.items.get("wheel_rail_contact")
        self._item_skip = {("object", int(contact)): ("forceVector",)} if contact is not None else {}
        if self.build.contact == "connector" and self.build.has_contact:
            # the per-step contact data: the mode shapes under the wheels, the offsets
            self._item_skip[("object", int(self.items["rail_contact_constraint"]))] = ("scalingMarker0",)
            for con in self.build.contact_connectors:
                self._item_skip[("object", int(con))] = ("offset",)
        self._items0 = checks.item_snapshot(self.mbs, self._item_skip)
        self._varied_notes: list[str] = []
        self._released = False

    # --- outputs ----------------------------------------------------------------------------
    def add_output_sensors(self, directory: str | None = None) -> dict:
        """Exudyn sensors for the reported outputs: vertical acceleration (Exudyn y, up: minus
        the model's z) of car body, frames and motors at their centres, a Force SensorObject on
        every suspension connector (N, Exudyn's [x, y, z]: k (elongation - unloaded length) +
        c elongation rate, the static preload included), and the four wheel-rail forces (N,
        a user sensor: the contact is no connector). Written to ``directory/<name>.txt`` if
        given. Returns {name: sensor}."""
        from exudyn.itemInterface import SensorBody, SensorObject, SensorUserFunction
        exu, mbs, b = self.exu, self.mbs, self.build
        out = {}
        if directory is not None:
            os.makedirs(directory, exist_ok=True)

        def target(name):
            return dict(writeToFile=directory is not None, storeInternal=True,
                        fileName=os.path.join(directory, f"{name}.txt") if directory else "")
        for body in OUTPUT_SENSORS:
            if body in b.body_item:
                name = f"sensor_{body}_acc"
                out[name] = mbs.AddSensor(SensorBody(
                    name=name, bodyNumber=b.body_item[body], localPosition=[0, 0, 0],
                    outputVariableType=exu.OutputVariableType.Acceleration, **target(name)))
        for element in self.connector_names():
            name = f"sensor_{element}_force"
            out[name] = mbs.AddSensor(SensorObject(
                name=name, objectNumber=self.items[element],
                outputVariableType=exu.OutputVariableType.Force, **target(name)))
        if b.has_contact:
            def wheel_forces(mbs_, t, sensor_numbers, factors, configuration):
                x = np.asarray(mbs_.systemData.GetODE2Coordinates(configuration=configuration))
                b.at(mbs_.systemData.GetTime(configuration))
                return list(hertz_forces(self.compressions(x), self.model.G))
            # a user sensor needs a sensor to hang on (its value is not used)
            name = "sensor_wheel_forces"
            first = next(iter(out.values())) if out else None
            out[name] = mbs.AddSensor(SensorUserFunction(
                name=name, sensorNumbers=[first] if first is not None else [],
                factors=[1.0] if first is not None else [], sensorUserFunction=wheel_forces,
                **target(name)))
        self.items.update(out)
        return out

    def connector_names(self) -> list:
        """The suspension elements that are Exudyn connectors (a Force SensorObject works on
        each): all of them with kinematics="exact", except a flexible car body's floor
        attachments (held in the assembled ``suspension`` object)."""
        held = set(getattr(self.build, "matrix_elements", ()))
        return [c.name for c in self.model.vehicle.connectors
                if c.name in self.items and c.name not in held
                and c.kind != "carbody_bending"]

    def compressions(self, x: np.ndarray) -> np.ndarray:
        """Contact compressions (m) for the global coordinate vector x at the cached step."""
        c = self.build.cache
        return kn.compressions(x, self._wheel_g, self.build.wsign, self._rail_g, c["zv"], c["Z"])

    def result(self):
        """The Result (as ``mbs.simulate`` gives it) of the last completed run, whichever call
        ran it: ``solve()``, ``mbs.SolveDynamic`` or ``exudyn.solver.SolveDynamic``. A run at a
        multiple of the scenario's step gives the Result at the steps taken (its dt in the
        inputs); ``inputs["exudyn_settings"]`` says what ran. Refused (ParameterError) if an item
        the engine built was changed (its forces in the Result would be the scenario's) or the
        settings of the run are unknown (a direct SolveSystem call)."""
        from ...analysis.results import make_result
        self._check_alive()
        n = self.scenario.steps
        if self._reached != n:
            raise SolverError(
                "no complete run to report: " + ("the system has not been solved yet, or the last "
                                                 "call was refused before its first step" if
                                                 self._reached < 0 else
                                                 f"the last run stopped at t = {self._reached * self.scenario.dt:g} s "
                                                 f"of {n * self.scenario.dt:g} s"),
                max(self._reached, 0) * self.scenario.dt)
        if self._run_info is None:
            raise ParameterError(
                "the last run was started by a direct SolveSystem call, whose settings this "
                "system cannot see: run it by mbs.SolveDynamic(settings), "
                "exudyn.solver.SolveDynamic(mbs, settings) or system.solve()")
        changed = checks.changed_items(self.mbs, self._items0, self._item_skip)
        if changed:
            raise ParameterError(
                "items the engine built were changed (" + checks.listed(changed, "; ", 4)
                + "): the run "
                "honoured them but the Result's forces and metrics use the scenario's "
                "parameters; build the system from a Scenario with the values wanted "
                "(Parameters(...)), or read Exudyn's own sensors")
        written = np.flatnonzero(self._written)
        m = int(written[1] - written[0]) if written.size > 1 else 1
        if not np.array_equal(written, np.arange(0, n + 1, m)):
            raise SolverError(
                f"the last run recorded {written.size} of the {n + 1} steps irregularly "
                "(timeIntegration.numberOfSteps/startTime changed between calls?): no Result",
                self._reached * self.scenario.dt)
        model = self.model if m == 1 else self._model_at(m)
        res = make_result(model, "exudyn", *self._histories(model, m), self._started)
        res.inputs["kinematics"] = self.kinematics
        res.inputs["contact"] = self.contact
        info = self._run_info
        res.inputs["exudyn_settings"] = dict(info)
        res.inputs["newmark_beta"], res.inputs["newmark_gamma"] = info["newmarkBeta"], info["newmarkGamma"]
        res.inputs["integrator"] = info["integrator"]
        if info["spectralRadius"] is not None:
            res.inputs["spectral_radius"] = info["spectralRadius"]
        res.warnings.extend(self._varied_notes)
        return res

    def declare_varied(self, names, field: str, why: str) -> None:
        """Items ``names`` (of ``items``) whose ``field`` the caller sets during runs on purpose
        (a semi-active damper's coefficient, say): result() accepts the change and says in its
        warnings that the Result's signals of those items use the scenario's values (``why``)."""
        for name in names:
            key = ("object", int(self.items[name]))
            self._item_skip[key] = tuple(self._item_skip.get(key, ())) + (field,)
        self._items0 = checks.item_snapshot(self.mbs, self._item_skip)
        self._varied_notes.append(f"{', '.join(names)}: {field} varied during the run ({why}); "
                                  "their force signals in this Result use the scenario's values")

    def _model_at(self, m: int):
        """The model of this scenario at m times its step, for a run Exudyn took at that step:
        its wheel positions, irregularity and window shifts must be this model's at every m-th
        step (those the run used), else the run is refused."""
        if m not in self._resampled:
            from ...physics.scenario import build
            sc, dt = self.scenario, self.scenario.dt * m
            why = None
            try:
                model = build(dataclasses.replace(sc, dt=dt))
            except ParameterError as exc:
                why = str(exc)
            else:
                ref = self.model
                if not (np.allclose(model.xi, ref.xi[::m], rtol=0, atol=1e-12)
                        and np.allclose(model.zv, ref.zv[::m], rtol=0, atol=1e-15)
                        and np.array_equal(model.shifts, ref.shifts[::m])):
                    why = "its excitation is not this one's sampled at every step taken"
            if why is not None:
                raise ParameterError(
                    f"the last run took steps of {dt:g} s (timeIntegration.numberOfSteps = "
                    f"{sc.steps // m}) on a system built at dt = {sc.dt:g} s, and the scenario "
                    f"is not valid at that step ({why}): build the system from a Scenario "
                    "with the dt wanted")
            self._resampled[m] = model
        return self._resampled[m]

    def _check_alive(self) -> None:
        if self._released:
            raise RuntimeError("this ExudynSystem was released (system.release()); build a new "
                               "one with build_system")

    def _continue_run(self) -> None:
        """The first post-step call of a SolveDynamic call continuing the last run from its
        startTime: its solver checked, its settings added to the run's."""
        calls = self.mbs.sys
        self._seen_generation = calls.generation
        s = calls["simulationSettings"]
        checks.refuse_solver(s)
        if self._run_info is not None:
            self._run_info.setdefault("continuations", []).append(checks.describe(s, "SolveDynamic"))

    def _begin_run(self) -> None:
        """The first post-step call of a run from t = 0: which call runs with which settings
        (an explicit solver is refused here, before its first step), and the initial state
        (changed initial values, e.g. by updateInitialValues=True of the last call, refused)."""
        self._reached = -1
        self._written[:] = False
        self._run_info = None
        if self._run_settings is not None:
            s, call = self._run_settings
        else:
            calls = self.mbs.sys
            s, call = None, "SolveDynamic"
            if calls.generation != self._seen_generation and "simulationSettings" in calls:
                s = calls["simulationSettings"]
                self._seen_generation = calls.generation
        if s is not None:
            checks.refuse_solver(s)
            info = checks.describe(s, call)
        sd, INIT = self.mbs.systemData, self.exu.ConfigurationType.Initial
        ne = self._n_engine
        for now, then, what in ((sd.GetODE2Coordinates(INIT), self._initial_state[0], "coordinates"),
                                (sd.GetODE2Coordinates_t(INIT), self._initial_state[1], "velocities")):
            dev = float(np.max(np.abs(np.asarray(now)[:ne] - then), initial=0.0))
            if dev > INITIAL_STATE_TOLERANCE:
                raise SolverError(
                    f"the initial {what} of the engine's items differ from the scenario's by "
                    f"{dev:.3g} (updateInitialValues=True in the last call?): a run from t = 0 "
                    "starts from the scenario's initial state; continue a run with "
                    "timeIntegration.startTime = its end time instead, or build a new system", 0.0)
        if s is not None:
            self._run_info = info

    # --- solving ----------------------------------------------------------------------------
    def simulation_settings(self, newton: str = "exudyn", solution_file: str | None = None,
                            solution_period: float = SOLUTION_PERIOD):
        """A fresh exudyn.SimulationSettings for this scenario and Newton path (``settings``
        holds the "exudyn" one). solution_file: write Exudyn's solution file there (every
        ``solution_period`` s, coordinates only, SOLUTION_DIGITS digits)."""
        exu, sc = self.exu, self.scenario
        s = exu.SimulationSettings()
        ti = s.timeIntegration
        ti.numberOfSteps = sc.steps
        ti.endTime = sc.steps * sc.dt
        ti.verboseMode = 0
        ti.adaptiveStep = False
        ti.automaticStepSize = False
        ga = ti.generalizedAlpha
        ga.useNewmark = True
        ga.newmarkBeta = sc.newmark_beta
        ga.newmarkGamma = sc.newmark_gamma
        ga.computeInitialAccelerations = True
        nt = ti.newton
        nt.useModifiedNewton = True
        nt.absoluteTolerance = max(ABSOLUTE_TOLERANCE, residual_resolution(self.model))
        if newton == "accelerated":
            nt.relativeTolerance = RELATIVE_TOLERANCE
            nt.maxIterations = 30
        else:
            # the connectors' modified Newton contracts slowly (the constraint's weights, the
            # mode shapes under the wheels, change every step): 1e-8 left 2.3e-6 nRMS on the
            # wheelset accelerations over 0.1 s; at 1e-9 and 1e-10 the worst signal is the
            # same 6.9e-7 (car body bounce), so it is iterated to 1e-9
            nt.relativeTolerance = (CONNECTOR_RELATIVE_TOLERANCE if self.contact == "connector"
                                    else EXUDYN_RELATIVE_TOLERANCE)
            nt.maxIterations = 50
            nt.maxModifiedNewtonIterations = EXUDYN_MODIFIED_ITERATIONS
        s.linearSolver.solverType = exu.LinearSolverType.EigenSparse
        s.solution.file.write = solution_file is not None
        if solution_file is not None:
            d = os.path.dirname(os.path.abspath(solution_file))
            os.makedirs(d, exist_ok=True)
            s.solution.file.name = solution_file
            # a multiple of the step, at least one, a hair short of it: Exudyn adds the period to the time of
            # the last row, and an exact multiple misses rows by roundoff
            s.solution.file.writePeriod = max(1, round(solution_period / sc.dt)) * sc.dt * (1 - 1e-9)
            s.solution.file.writeInitialValues = True
            s.solution.file.export.velocities = False
            s.solution.file.export.accelerations = False
            s.solution.precision = SOLUTION_DIGITS
        s.solution.sensors.writePeriod = 0.5 * sc.dt
        s.show.statistics = False
        s.show.computationTime = False
        return s

    def solve(self, newton: str | None = None, progress: bool | None = None,
              solution_file: str | None = None, sensors_dir: str | None = None,
              solution_period: float = SOLUTION_PERIOD):
        """Integrate the model; returns the same Result as ``mbs.simulate``.

        newton: "accelerated" (the default with the contact object; the contact solved exactly
        in each Newton update on Exudyn's assembled iteration matrix, one factorisation per
        run) or "exudyn" (Exudyn's own modified Newton with the analytic contact Jacobian: what
        ``mbs.SolveDynamic(system.settings)`` runs; the default, and the only path, with
        contact="connector"); None: the contact's own (newton_path). If the accelerated
        update's check of the system fails (a user changed the track or added constraints),
        the run is repeated on "exudyn" with a warning. solution_file: Exudyn's solution file for its SolutionViewer (every
        solution_period s, default 1 ms). sensors_dir: add the output sensors, written there.
        """
        from ...util.progress import PROGRESS_MIN_STEPS
        newton = newton_path(newton, self.contact)     # before any sensor is added
        self._check_alive()
        changed = checks.settings_changes(self.settings, self.simulation_settings("exudyn"))
        if changed and newton == "accelerated":
            raise ParameterError(
                "system.settings was changed (" + checks.listed(changed, ", ", 5) + "): "
                "solve(newton='accelerated') runs its own settings (its Newton update is made "
                "for the scenario's Newmark step); run the changed settings with "
                "system.solve(newton='exudyn') or system.mbs.SolveDynamic(system.settings)")
        if progress is None:
            progress = self.scenario.steps >= PROGRESS_MIN_STEPS
        if sensors_dir is not None:
            self.add_output_sensors(sensors_dir)
        self._run_checked(newton, progress, solution_file, solution_period)
        return self.result()

    def run(self, newton=None, progress=False, solution_file=None):
        """Integrate; returns (q, qd, qdd, P, zr) in the model's vehicle coordinates."""
        newton = newton_path(newton, self.contact)
        self._check_alive()
        self._run_checked(newton, progress, solution_file, SOLUTION_PERIOD)
        return self._histories()

    def _histories(self, model=None, m: int = 1):
        """Copies of the recorded (q, qd, qdd, P, zr) at every m-th step (a run Exudyn took at m
        times the step); the initial accelerations the model's own (Exudyn's post-step call at
        t = 0 comes before it computes them)."""
        model = self.model if model is None else model
        rows = slice(0, None, m)
        h = self._hist
        a = h["a"][rows].copy()
        a[0] = model.initial_vehicle_acceleration()
        return h["q"][rows].copy(), h["v"][rows].copy(), a, h["P"][rows].copy(), h["zr"][rows].copy()

    def _run_checked(self, newton, progress, solution_file, solution_period):
        if newton == "accelerated":
            try:
                return self._run(True, progress, solution_file, solution_period)
            except AcceleratedNewtonUnavailable as exc:
                warnings.warn(f"newton='accelerated' is not applicable to this system ({exc}); "
                              "solving with newton='exudyn'", RuntimeWarning, stacklevel=4)
        return self._run(False, progress, solution_file, solution_period)

    def _maps(self):
        mbs, b, veh = self.mbs, self.build, self.model.vehicle
        self.n_ode2 = mbs.systemData.GetODE2Coordinates().size
        self._veh_ltg = np.empty(veh.n, dtype=np.int64)
        self._veh_sign = np.empty(veh.n)
        self._veh_offset = np.zeros(veh.n)
        for i, name in enumerate(veh.names):
            nd, j, s = b.coord_map[name]
            self._veh_ltg[i] = mbs.GetNodeODE2Index(nd) + j
            self._veh_sign[i] = s
            self._veh_offset[i] = b.coord_offset.get(name, 0.0)
        self._trk_ltg = b.track.ltg(mbs) if b.track is not None else np.zeros(0, dtype=np.int64)
        self._rail_g = np.ascontiguousarray(self._trk_ltg[:b.NM])
        if b.has_contact:
            self._wheel_g = np.array([mbs.GetNodeODE2Index(b.coord_map[n][0]) + b.coord_map[n][1]
                                      for n in b.wheel_names], dtype=np.int64)
        else:
            self._wheel_g = np.zeros(0, dtype=np.int64)

    def reset_contact(self) -> None:
        """Make the system ready for Exudyn's own solver calls after one of them stopped inside
        a step (an error, a post-step function returning False): the contact force held for the
        next run's initial accelerations is that of the initial state again."""
        self._contact_at_initial_state()

    def _contact_at_initial_state(self):
        """Set the contact object's forceVector to the contact force of the initial state at
        t = 0: what Exudyn's initial accelerations (computed before the first step, without
        the pre-residual function) see. Kept so between runs."""
        b = self.build
        if not b.has_contact:
            return
        if b.contact == "connector":
            # the connectors take the data of t = 0 (what the initial accelerations see) and
            # keep them until the next run's first step
            b.load_step(0)
            self._contact_state = "initial"
            return
        k = b.cache["k"]
        b.at(0.0)
        c = b.cache
        x = self.mbs.systemData.GetODE2Coordinates(configuration=self.exu.ConfigurationType.Initial)
        kn.contact_force_global(x, self._wheel_g, b.wsign, self._rail_g, c["zv"], c["Z"],
                                self.model.G, self._contact_f)
        self.mbs.SetObjectParameter(self.items["wheel_rail_contact"], "forceVector", self._contact_f)
        self._contact_state = "initial"
        if k > 0:
            b.load_step(k)          # the step's data again (sensors of the last step read them)

    def _install_step_functions(self):
        """The pre-step function (window shift, the step's contact data), the pre-residual
        function (the contact force) and the post-step function (histories, progress), for
        every solver call on this MainSystem. A run starts at t = 0 from the initial state, so
        the post-step call at t = 0 resets the window.

        The contact force is the contact object's forceVector, set from Exudyn's current state
        by the pre-residual function (``SetPreNewtonResidualUserFunction``: Exudyn calls it
        before every Newton residual) instead of a force user function, whose q and q_t lists
        and returned vector Exudyn converts element by element (184 values each way, twice per
        step on the default path): the same numbers in the residual, at a fraction of the
        cost (docs/exudyn.md, "Speed")."""
        exu, b, model = self.exu, self.build, self.model
        sd = self.mbs.systemData
        CUR, SOS = exu.ConfigurationType.Current, exu.ConfigurationType.StartOfStep
        trk, shifts, G = b.track, model.shifts, model.G
        hist = self._hist
        out_q, out_v, out_a, out_P, out_zr = hist["q"], hist["v"], hist["a"], hist["P"], hist["zr"]
        wsign = b.wsign if b.has_contact else np.zeros(0)
        n_steps = self.scenario.steps
        contact = self.items.get("wheel_rail_contact")
        f_contact = self._contact_f
        views = self._views = _StateViews(sd, CUR)
        calls = self.mbs.sys

        def begin_step(t):
            """The window shift and the contact data of the step ending at t (s)."""
            k = b.step_of(t)
            if trk is not None and shifts[k] > self._shift_done:
                ltg = self._trk_ltg
                for cfg in (CUR, SOS):
                    # Exudyn's own state vectors (copy=False: views), shifted in place
                    xs = [sd.GetODE2Coordinates(cfg, copy=False),
                          sd.GetODE2Coordinates_t(cfg, copy=False),
                          sd.GetODE2Coordinates_tt(cfg, copy=False)]
                    us = [x[ltg] for x in xs]
                    for _ in range(shifts[k] - self._shift_done):
                        trk.shift(*us)
                    for x, u in zip(xs, us):
                        x[ltg] = u
                self._shift_done = int(shifts[k])
            b.load_step(k)

        def pre_step(mbs_, t):
            if b.mode["static"]:            # SolveStatic: the window stands at t = 0
                return True
            begin_step(t)
            return not self._interrupt

        def post_step(mbs_, t):
            if b.mode["static"]:            # a static load step: nothing to record
                self._contact_at_initial_state()
                return True
            k = b.step_of(t)
            if k and self._run_settings is None and calls.generation != self._seen_generation:
                self._continue_run()        # a call continuing from startTime > 0
            if k == 0:                      # a new run, from the initial (unshifted) state
                self._begin_run()
                if self._contact_state != "initial":
                    raise SolverError(
                        "the previous solver call on this system stopped inside a step, so the "
                        "initial accelerations of this call saw its last contact force; call "
                        "system.solve() (it resets the contact), or system.reset_contact() before "
                        "mbs.SolveDynamic", 0.0)
                self._shift_done = 0
                self._started = time.perf_counter()
                self._maps()                # a user may have added nodes since the last run
                views.refresh()             # this run's state vectors
            elif ((k % PROGRESS_EVERY == 0 or k == n_steps)
                  and sd.GetODE2Coordinates(CUR, copy=False).ctypes.data != views.address):
                # checked at the progress cadence (a fresh view costs 2.5 us): a move, never seen,
                # would fail the run loudly, not leave it silently wrong
                views.q = None
                raise SolverError("Exudyn moved its state vectors during the run (the user "
                                  "functions wrote to the old ones); the run is not valid",
                                  max(k - 1, 0) * self.scenario.dt)
            if b.has_contact:
                b.at(t)
            c = b.cache
            kn.record(k, views.q, views.v, views.a, self._veh_ltg, self._veh_sign,
                      self._veh_offset, out_q, out_v, out_a, self._wheel_g, wsign,
                      self._rail_g, c["zv"], c["Z"], G, out_P, out_zr)
            self._reached = k
            self._written[k] = True
            if k == n_steps and contact is not None:
                self._contact_at_initial_state()        # for the next run's initial accelerations
            if self._bar is not None and k % PROGRESS_EVERY == 0 and k:
                self._bar.update(PROGRESS_EVERY)
            return not self._interrupt

        def pre_residual(mbs_, t, newton_it, discontinuous_it):
            b.at(t)
            c = b.cache
            kn.contact_force_global(views.current().q, self._wheel_g, wsign, self._rail_g,
                                    c["zv"], c["Z"], G, f_contact)
            mbs_.SetObjectParameter(contact, "forceVector", f_contact)
            self._contact_state = "running"

        self.mbs.SetPreStepUserFunction(pre_step)
        self.mbs.SetPostStepUserFunction(post_step)
        self._pre_step, self._begin_step = pre_step, begin_step
        self._pre_residual = pre_residual
        if contact is not None:
            self.mbs.SetPreNewtonResidualUserFunction(pre_residual)

    def _run(self, accelerated: bool, progress: bool, solution_file, solution_period):
        exu, mbs, model, b = self.exu, self.mbs, self.model, self.build
        sc = model.scenario
        mbs.Assemble()                      # items a user added since the last run
        self._maps()
        self._contact_at_initial_state()
        sd = mbs.systemData
        cache, trk = b.cache, b.track
        h, beta, gamma = sc.dt, sc.newmark_beta, sc.newmark_gamma
        s_scale = beta * h * h
        g_prime = gamma / (beta * h)
        b_prime = 1.0 / (beta * h * h)
        wheel_g, rail_g, wsign, trk_ltg = self._wheel_g, self._rail_g, b.wsign if b.has_contact else None, self._trk_ltg
        has_contact, G = b.has_contact, model.G
        CUR = exu.ConfigurationType.Current
        lin = {"Xv": None, "jac": -1}
        guard = {}
        counts = {"updates": 0, "fallbacks": 0}
        contact_tol = 1e-12 * G * model.P0 ** (2 / 3)
        P_work = np.zeros(4)
        contact, f_contact = self.items.get("wheel_rail_contact"), self._contact_f
        n_ode2 = self.n_ode2
        nontrack = np.setdiff1d(np.arange(n_ode2), trk_ltg)
        views = self._views
        views.q = None                      # this run's vectors: fetched at its first call
        no_wheels = np.zeros(0)
        begin_step = self._begin_step

        def init_contact_basis(solver):
            """Xv = J0_v^-1 A_v^T and Hv = A_v Xv from Exudyn's iteration matrix: the non-track
            block as Exudyn assembled it; the track block checked against the track basis, whose
            inverse then stands for it (track_newton_update)."""
            if solver.GetAEsize() > 0 or solver.GetODE1size() > 0:
                raise AcceleratedNewtonUnavailable("algebraic or first-order coordinates present")
            J = np.asarray(solver.GetSystemJacobian())[:n_ode2, :n_ode2]
            if trk is not None:
                ref = trk.iteration_matrix(h, beta, gamma)
                Jt = J[np.ix_(trk_ltg, trk_ltg)]
                scale = np.abs(ref).max()
                if (np.abs(Jt - ref).max() > 1e-9 * scale
                        or np.abs(J[np.ix_(trk_ltg, nontrack)]).max(initial=0.0) > 1e-12 * scale
                        or np.abs(J[np.ix_(nontrack, trk_ltg)]).max(initial=0.0) > 1e-12 * scale):
                    raise AcceleratedNewtonUnavailable(
                        "Exudyn's iteration matrix on the track coordinates is not the track "
                        "window's M + gamma h C + beta h^2 K alone")
                inv = trk.inverse(1.0 / s_scale, g_prime)
                n_work = inv.Ut.shape[1]
                lin["track"] = (inv, np.zeros((4, n_work)), np.zeros((4, inv.tau.shape[0])),
                                np.zeros((4, 4)), np.ascontiguousarray(trk_ltg), 1.0 / s_scale)
                lin["work"] = (np.zeros(n_work), np.zeros(n_work))
            Jr = J[np.ix_(nontrack, nontrack)]
            E = np.zeros((nontrack.size, wheel_g.size))
            pos = {g: i for i, g in enumerate(nontrack)}
            for w, g in enumerate(wheel_g):
                E[pos[g], w] = wsign[w]
            Xv = np.zeros((n_ode2, wheel_g.size))
            Xv[nontrack] = np.linalg.solve(Jr, E)
            lin["Xv"] = Xv
            lin["Hv"] = np.ascontiguousarray(wsign[:, None] * Xv[wheel_g])
            lin["jac"] = int(solver.it.newtonJacobiCount)

        def newton_update(solver, mbs_, settings, initial):
            # Exudyn's current state vectors as views, updated in place: no copy back
            st = views.current()
            q, v, a = st.q, st.v, st.a
            if initial:
                # the pre-step function's work (not installed for this run: one Python call per
                # step fewer), then the Newmark predictor (accelerations from zero), its contact
                begin_step(sd.GetTime(CUR))
                kn.predict(q, v, a, h, beta, gamma, wheel_g, wsign if has_contact else no_wheels,
                           rail_g, cache["zv"], cache["Z"], G, f_contact)
            else:
                counts["updates"] += 1
                y = np.asarray(solver.GetNewtonSolution())[:n_ode2]
                if has_contact:
                    if lin["Xv"] is None or lin["jac"] != solver_it.newtonJacobiCount:
                        try:
                            init_contact_basis(solver)
                        except AcceleratedNewtonUnavailable as exc:
                            guard["reason"] = str(exc)
                            raise
                    if b.NM:
                        inv, Zw, E, Hr, ltg, inv_scale = lin["track"]
                        it = kn.track_newton_update(
                            y, q, v, a, lin["Xv"], lin["Hv"], inv, cache["Z"], Zw, E, Hr, ltg,
                            inv_scale, wheel_g, wsign, rail_g, cache["zv"], G, s_scale, g_prime,
                            b_prime, contact_tol, P_work, *lin["work"], f_contact)
                    else:
                        it = kn.newton_update(y, q, v, a, lin["Xv"], lin["Hv"], cache["Z"], wheel_g,
                                              wsign, rail_g, cache["zv"], G, s_scale, g_prime,
                                              b_prime, contact_tol, P_work)
                        kn.contact_force_global(q, wheel_g, wsign, rail_g, cache["zv"],
                                                cache["Z"], G, f_contact)
                    if it < 0:
                        counts["fallbacks"] += 1
                else:
                    kn.apply_increment(y, q, v, a, g_prime, b_prime)
            if has_contact:     # what the pre-residual function would set, without its call
                mbs_.SetObjectParameter(contact, "forceVector", f_contact)
                self._contact_state = "running"
            return True

        n = sc.steps
        settings = self.simulation_settings("accelerated" if accelerated else "exudyn",
                                            solution_file, solution_period)
        if not accelerated and checks.settings_changes(self.settings, self.simulation_settings("exudyn")):
            # a user's system.settings: run as given, the solution file as asked
            file_part = settings.solution.GetDictionary()
            settings = exu.SimulationSettings()
            settings.SetDictionary(self.settings.GetDictionary())
            if solution_file is not None:
                settings.solution.SetDictionary(file_part)
        solver = exu.MainSolverImplicitSecondOrder()
        solver_it = solver.it               # a live reference: 0.4 us a read against 1.1 us
        if accelerated:
            solver.SetUserFunctionComputeNewtonUpdate(mbs, newton_update)
            mbs.SetPreStepUserFunction(0)   # its work is done by the update's initial call
            if has_contact:             # the update sets the contact force itself
                mbs.SetPreNewtonResidualUserFunction(0)
        b.mode["jacobian"] = not accelerated
        b.set_static(False)
        self._reached = -1
        self._run_settings = (settings, f"system.solve(newton={'accelerated' if accelerated else 'exudyn'!r})")
        try:
            with _quiet(exu), progress_bar(n, "exudyn", progress) as bar, _deferred_sigint(self):
                self._bar = bar if progress else None
                try:
                    ok = solver.SolveSystem(mbs, settings)
                except Exception as exc:
                    if self._interrupt or "KeyboardInterrupt" in str(exc):
                        raise KeyboardInterrupt from None
                    if guard:
                        raise AcceleratedNewtonUnavailable(guard["reason"]) from None
                    raise SolverError(f"Exudyn solver failed: {_first_line(exc)}",
                                      _time_reached(solver, h)) from None
                if self._interrupt:
                    raise KeyboardInterrupt
                if not ok:
                    msg = solver.GetErrorString() or "Newton did not converge"
                    raise SolverError(f"Exudyn solver failed: {msg}", _time_reached(solver, h))
                bar.update(n % PROGRESS_EVERY)
        finally:
            self._bar = None
            self._run_settings = None
            b.mode["jacobian"] = True       # what Exudyn's own calls (SolveDynamic) need
            mbs.SetPreStepUserFunction(self._pre_step)
            if contact is not None:         # the contact object's (connectors need none)
                mbs.SetPreNewtonResidualUserFunction(self._pre_residual)
            self._contact_at_initial_state()
        it = solver.it
        self.last_stats = dict(newton=("accelerated" if accelerated else "exudyn"),
                               newton_iterations=int(it.newtonStepsCount),
                               jacobians=int(it.newtonJacobiCount), steps=n,
                               corrected_updates=counts["updates"],
                               contact_fallbacks=counts["fallbacks"])

    def release(self) -> None:
        """Drop the Exudyn system and its Python user functions (closures over this object,
        held by Exudyn's C++ items: a cycle Python's collector cannot see). Afterwards
        ``system.mbs`` and ``system.SC`` raise a clear error on any use (checks.Released), and
        so do solve(), run() and result()."""
        if self._released:
            return
        self.SC.Reset()
        self._released = True
        self.mbs = checks.Released("Exudyn MainSystem (system.mbs)")
        self.SC = checks.Released("Exudyn SystemContainer (system.SC)")


def _side_view(SC, p) -> None:
    """Visualization settings for a 2-D side view (x forward, y up) of the half vehicle, as
    SolutionViewer and the renderer use them."""
    v = SC.visualizationSettings
    v.general.autoFitScene = True
    v.view0.scene.drawWorldBasis = False
    v.general.showSolverInformation = True
    v.nodes.show = False
    v.markers.show = False
    v.loads.show = False
    v.sensors.show = False
    v.connectors.showJointAxes = False
    v.openGL.lineWidth = 2
    v.view0.window.renderWindowSize = [1600, 600]
    adv = v.openGL.advanced
    adv.initialModelRotation = [[1, 0, 0], [0, 1, 0], [0, 0, 1]]     # looking along -z
    adv.initialCenterPoint = [0.0, 1.0, 0.0]
    adv.initialZoom = 0.6 * p.Lcar


def newton_path(newton: str | None, contact: str) -> str:
    """The Newton path a run takes: ``newton`` as given, or (None) the contact's own. The
    connectors' constraint (contact="connector", which needs a flexible track) has Lagrange
    multipliers, which the accelerated update does not treat: they run on Exudyn's Newton, and
    'accelerated' with them is refused rather than silently replaced."""
    if newton is not None and newton not in NEWTON_OPTIONS:
        raise ParameterError(f"newton must be one of {NEWTON_OPTIONS}, got {newton!r}")
    if contact == "connector":
        if newton == "accelerated":
            raise ParameterError(
                "newton='accelerated' with contact='connector': the connectors' coordinate "
                "constraint has Lagrange multipliers, which the accelerated update does not "
                "treat; they run on Exudyn's own Newton (newton='exudyn', the default with "
                "them), or use contact='object'")
        return "exudyn"
    return newton or "accelerated"


def residual_resolution(model) -> float:
    """Resolution (N) of Exudyn's residual norm at the initial state: eps times the magnitudes
    of the terms each residual row sums (docs/exudyn.md, "Zero speed"). At rest the step's
    initial residual is itself this small, so the relative test has no reference and the
    absolute one decides; it must not lie below this."""
    veh, trk = model.vehicle, model.track
    q = model.q0
    u = trk.basis.to_structured(model.u0) if trk is not None else np.zeros(0)
    NM = trk.NM if trk is not None else 0
    rows_v = np.abs(veh.f_gravity) + abs(model.unbalance) * np.abs(veh.f_unbalance)
    # Exudyn forms each connector's elongation from the markers' absolute heights (the wheel
    # radius plus the drawing height, ~0.5-2.4 m), not from the displacements: its roundoff is
    # eps k (|z| + height), which a stiff element (the rotor bearings, 1e8 N/m) makes the largest
    height = np.array([HEIGHT[body_kind(body_of(n))] + model.scenario.params.R
                       if n[0] == "z" else 0.0 for n in veh.names])
    for con in veh.connectors:      # |k|: the magnetic pull is a negative stiffness
        rows_v = rows_v + abs(con.k) * np.abs(con.w) * (np.abs(con.w) @ (np.abs(q) + height))
    rows_t = np.zeros(u.size)
    if trk is not None:
        b = trk.basis
        rows_t += np.abs(b.dense(b.K_blocks)) @ np.abs(u)
        rows_t += b.kw * np.abs(b.U) @ (np.abs(b.U).T @ np.abs(u))
    if model.has_contact:
        Z = model.rail_modes(0)
        zw = veh.wheel @ q
        delta = zw - model.zv[0] - Z @ u[:NM]
        spread = np.abs(zw) + np.abs(model.zv[0]) + np.abs(Z) @ np.abs(u[:NM])
        per_wheel = hertz_forces(delta, model.G) + hertz_stiffnesses(delta, model.G) * spread
        rows_v = rows_v + np.abs(veh.wheel).T @ per_wheel
        rows_t[:NM] += np.abs(Z).T @ per_wheel
    return float(np.finfo(float).eps * np.linalg.norm(np.concatenate([rows_v, rows_t])))


def _first_line(exc) -> str:
    return str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__


@contextlib.contextmanager
def _quiet(exu):
    """Exudyn prints through its own console hook; switch it off for the run."""
    old = exu.config.printToConsole
    exu.config.printToConsole = False
    try:
        yield
    finally:
        exu.config.printToConsole = old


@contextlib.contextmanager
def _deferred_sigint(system):
    """Turn Ctrl-C during SolveSystem into a request the pre-step function answers (an
    interrupt raised inside a user function reaches Exudyn's C++ loop as a generic error)."""
    import signal
    import threading
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def request(signum, frame):
        system._interrupt = True

    system._interrupt = False
    previous = signal.signal(signal.SIGINT, request)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
        system._interrupt = False


def _time_reached(solver, dt: float) -> float:
    """Time of the last completed step (Exudyn's currentTime is that of the failed step)."""
    try:
        return max(0.0, float(solver.it.currentTime) - dt)
    except Exception:
        return 0.0
