"""Exudyn engine: cross-validation of both Newton paths against the in-house Newmark engine,
the model as Exudyn items (extension by a user, sensors, solution file), failure, zero speed
(docs/exudyn.md).

Both engines integrate the same model with the same Newmark scheme and solve each step's contact
to convergence. With ``kinematics="small-angle"`` (the model's own kinematics) every signal agrees
to AGREEMENT; with the default ``kinematics="exact"`` (native Cartesian spring-dampers between
markers of geometrically exact rigid bodies) the model differs from the small-angle one by
O(pitch^2), tested to fall with the square of the amplitude, and every signal agrees to
AGREEMENT_EXACT.
"""
from __future__ import annotations

import warnings

import numpy as np
import pytest

from mbs import Parameters, Scenario, SolverError, simulate
from mbs.physics.scenario import build

exu = pytest.importorskip("exudyn")
from mbs.engines import exudyn as exudyn_engine  # noqa: E402
from mbs.engines.exudyn import build_system  # noqa: E402

AGREEMENT = 1e-6        # normalised RMS difference of histories, small-angle kinematics
AGREEMENT_EXACT = 3e-5  # ... native connectors (the pitch signals differ by O(pitch^2))
SIGNALS = ("motor1_z_acc", "carbody_z_acc", "wheel1_force")


def nrms(x, ref):
    """RMS of x - ref over the RMS of ref's fluctuation about its mean."""
    scale = np.sqrt(np.mean((ref - ref.mean()) ** 2))
    d = np.sqrt(np.mean((x - ref) ** 2))
    return d / scale if scale > 0 else (0.0 if d == 0 else np.inf)


def check_against(ref, res, floor=0.0, bound=None):
    """Every signal of res against ref; floor (absolute, in the signal's unit) for signals
    that are zero up to roundoff (at rest). The bound follows res's kinematics."""
    assert ref.signal_names() == res.signal_names()
    if bound is None:
        bound = AGREEMENT if res.inputs.get("kinematics", "small-angle") == "small-angle" \
            else AGREEMENT_EXACT
    bad = {}
    for name in ref.signal_names():
        x, r = res.signal(name), ref.signal(name)
        if floor and np.sqrt(np.mean((x - r) ** 2)) <= floor:
            continue
        d = nrms(x, r)
        if not d < bound:
            bad[name] = d
    assert not bad, bad


CASES = [(motor, track) for motor in ("elastic", "lumped", "isolated")
         for track in ("ballasted", "rigid")]


@pytest.mark.parametrize("motor,track", CASES)
def test_both_newton_paths_agree_with_newmark(motor, track):
    """Irregularity (German low at 250 km/h) and rotor unbalance; the Exudyn-Newton path is
    ~15x slower on the ballasted track, so it runs a shorter time there."""
    sc = Scenario(duration=0.3, motor=motor, track=track, seed=2)
    ref = simulate(sc, "newmark", progress=False)
    res = simulate(sc, "exudyn", progress=False)
    assert res.inputs["kinematics"] == "exact"
    check_against(ref, res)
    check_against(ref, simulate(sc, "exudyn", progress=False, kinematics="small-angle"))
    short = sc.replace(duration=0.1) if track == "ballasted" else sc
    ref_s = simulate(short, "newmark", progress=False) if short is not sc else ref
    check_against(ref_s, simulate(short, "exudyn", progress=False, newton="exudyn"))
    if track == "rigid":
        check_against(ref_s, simulate(short, "exudyn", progress=False, newton="exudyn",
                                      kinematics="small-angle"))
    for name in SIGNALS[:2]:
        if np.any(ref.signal(name)):
            assert nrms(res.signal(name), ref.signal(name)) < AGREEMENT


@pytest.mark.parametrize("case", ["flexible", "contact-loss"])
def test_flexible_carbody_and_contact_loss(case):
    """The flexible car body (3 bending modes); loss of contact (400 km/h, German high, soft
    pads: wheel 1 first leaves the rail at 0.066 s). Exudyn's Newton over 0.1 s."""
    if case == "flexible":
        sc = Scenario(duration=0.3, carbody="flexible", carbody_modes=3)
    else:
        sc = Scenario(speed_kmh=400.0, duration=0.3, irregularity="german-high", seed=7,
                      wavelengths=(0.1, 80.0), params=Parameters().replace(Kp=2e8))
    for newton, duration, kinematics in (("accelerated", 0.3, "exact"),
                                         ("accelerated", 0.3, "small-angle"),
                                         ("exudyn", 0.1, "exact")):
        run = sc.replace(duration=duration)
        res = simulate(run, "exudyn", progress=False, newton=newton, kinematics=kinematics)
        check_against(simulate(run, "newmark", progress=False), res)
        if case == "contact-loss":
            assert np.sum(res.P == 0.0) > 0          # the wheels did lose contact


@pytest.mark.parametrize("newton", ["accelerated", "exudyn"])
def test_exact_kinematics_differs_by_the_geometry_alone(newton):
    """Cartesian spring-dampers between body markers: geometrically exact rotations against
    the model's small-angle kinematics. The relative difference is O(pitch^2) in the total
    pitch, static beta0 (<= 3e-4 rad, the reference rotation) plus dynamic: ~3e-6 on the
    motors' pitch at full amplitude (dynamic pitch ~1 mrad, lightly damped); at 10 x smaller
    amplitude the dynamic part falls 100 x and the cross term beta0 * pitch (~1e-7) is what
    stays (a modelling error would stay the same relative). The bounce signals the project
    reports stay within AGREEMENT."""
    rel = []
    for scale in (1.0, 0.1):
        sc = Scenario(duration=0.3, track="rigid",
                      irregularity_scale=scale, rotor_speed=0.0)
        ref = simulate(sc, "newmark", progress=False)
        system = build_system(sc, kinematics="exact")
        assert system.mbs.GetObject(system.items["motor3_Km1"])["objectType"] == \
            "ConnectorCartesianSpringDamper"
        res = system.solve(newton=newton, progress=False)
        system.release()
        rel.append(nrms(res.signal("motor3_pitch_disp"), ref.signal("motor3_pitch_disp")))
        if scale == 1.0:
            assert 1e-8 < rel[0] < 1e-4
            for name in SIGNALS:
                assert nrms(res.signal(name), ref.signal(name)) < AGREEMENT, name
    assert rel[0] > 10 * rel[1] and rel[1] < 3e-7


def test_accelerated_path_factorises_once_and_converges_in_few_iterations():
    """... and the kept system runs again from its initial state (same histories)."""
    sc = Scenario(duration=0.3)
    system = build_system(sc)
    first = system.solve(progress=False)
    st = system.last_stats
    assert st["newton"] == "accelerated"
    assert st["jacobians"] == 1 and st["contact_fallbacks"] == 0
    assert st["newton_iterations"] <= 1.05 * st["steps"]
    again = system.solve(progress=False)
    assert np.array_equal(first.x, again.x) and np.array_equal(first.P, again.P)
    system.release()


def test_named_items():
    system = build_system(Scenario(duration=0.01, carbody="flexible"))
    it = system.items
    for name in ("carbody", "frame1", "frame2", "wheelset4", "motor3", "motor3_Km1", "motor3_Km2",
                 "motor3_Kmb", "primary2", "secondary1_upper", "carbody_bending1", "gravity_motor1",
                 "unbalance_motor1", "track", "rail_modes", "wheel_rail_contact"):
        assert name in it, name
    mbs = system.mbs
    assert mbs.GetObject(it["motor3"])["objectType"] == "RigidBody2D"
    assert mbs.GetMarker(it["motor3_Km1_lower"])["markerType"] == "BodyPosition"
    assert mbs.GetObject(it["wheelset4"])["objectType"] == "Mass1D"
    for element in ("motor3_Km1", "motor3_Km2", "motor3_Kmb", "primary2"):
        assert mbs.GetObject(it[element])["objectType"] == "ConnectorCartesianSpringDamper"
    # the flexible car body's floor attachments: the one assembled matrix object
    assert "secondary1" not in it and mbs.GetObject(it["suspension"])["objectType"] == "GenericODE2"
    assert system.build.matrix_elements == ["secondary1", "secondary2"]
    assert mbs.GetLoad(it["gravity_motor1"])["loadType"] == "MassProportional"
    assert mbs.GetObject(it["carbody_bending1"])["objectType"] == "ConnectorCoordinateSpringDamper"
    gfx = system.build.rail_graphics(mbs, it["rail_line"])
    assert len(gfx) == 1
    assert len(system.build.graphics["suspension"](mbs, it["suspension"])) == 2
    assert set(system.build.graphics) == {"suspension", "rail_line"}    # no drawing per element
    system.release()


def test_small_angle_suspension_is_one_matrix_object():
    system = build_system(Scenario(duration=0.01), kinematics="small-angle")
    mbs, it = system.mbs, system.items
    assert mbs.GetObject(it["suspension"])["objectType"] == "GenericODE2"
    assert len(system.build.matrix_elements) == 18
    assert not any(name in it for name in system.build.matrix_elements)
    assert "motor3_Km1_upper" in it                      # the attachment markers stay
    system.release()


@pytest.mark.parametrize("newton", ["accelerated", "exudyn"])
def test_user_adds_a_mass_on_a_spring_to_the_car_body(newton):
    """A 300 kg mass point hung 1 m below a car body point on a 3e5 N/m spring-damper, built
    from reference positions with Exudyn's own Create functions, and sensors on it. The
    reference configuration is the static equilibrium, so the spring starts unloaded (with the
    unloaded drawing as reference it started 0.6 m stretched: 60 x the mass's weight). Its
    bounce must then follow m y'' + c (y' - yb') + k (y - yb) = -m g, yb the car body point's
    displacement (checked on the run itself)."""
    from exudyn.itemInterface import MarkerBodyPosition, SensorBody, SensorMarker, SensorObject
    sc = Scenario(duration=0.2 if newton == "accelerated" else 0.05, track="rigid")
    system = build_system(sc)
    mbs, it = system.mbs, system.items
    m, k, c = 300.0, 3e5, 2e3
    Ref, Pos = exu.ConfigurationType.Reference, exu.OutputVariableType.Position
    p_car = mbs.GetObjectOutputBody(it["carbody"], Pos, localPosition=[3.0, 0, 0], configuration=Ref)
    payload = mbs.CreateMassPoint(referencePosition=p_car - [0, 1.0, 0], mass=m,
                                  gravity=[0, -9.81, 0], create2D=True)
    mount = mbs.CreateCartesianSpringDamper(itemNumbers=[payload, it["carbody"]],
                                            localPosition1=[3.0, 0, 0], stiffness=[k, k, 0],
                                            damping=[c, c, 0], offset=[0, 1.0, 0])
    m_car = mbs.AddMarker(MarkerBodyPosition(bodyNumber=it["carbody"], localPosition=[3.0, 0.0, 0.0]))
    sensor = {}
    for var in ("Displacement", "Velocity", "Acceleration"):
        sensor[var] = mbs.AddSensor(SensorBody(bodyNumber=payload, storeInternal=True,
                                               outputVariableType=getattr(exu.OutputVariableType, var)))
    for var in ("Displacement", "Velocity"):
        sensor["car" + var] = mbs.AddSensor(SensorMarker(
            markerNumber=m_car, storeInternal=True,
            outputVariableType=getattr(exu.OutputVariableType, var)))
    s_force = mbs.AddSensor(SensorObject(objectNumber=mount, storeInternal=True,
                                         outputVariableType=exu.OutputVariableType.Force))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        res = system.solve(newton=newton, progress=False)
    assert system.last_stats["newton"] == newton        # no fallback needed: not a track item
    assert not [w for w in caught if "accelerated" in str(w.message)]
    F = mbs.GetSensorStoredData(s_force)
    assert np.abs(F[0, 1:]).max() < 1e-9 * m * 9.81      # unloaded at t = 0
    assert np.abs(F[:, 2]).max() > 0.5 * m * 9.81        # ... and loaded by the fall
    y, v, a = (mbs.GetSensorStoredData(sensor[n]) for n in ("Displacement", "Velocity", "Acceleration"))
    yb, vb = mbs.GetSensorStoredData(sensor["carDisplacement"]), mbs.GetSensorStoredData(sensor["carVelocity"])
    assert y.shape[0] == sc.steps + 1
    resid = m * a[1:, 2] + c * (v[1:, 2] - vb[1:, 2]) + k * (y[1:, 2] - yb[1:, 2]) + m * 9.81
    assert np.abs(resid).max() < 1e-6 * m * 9.81
    # the car body point follows the Result: displacement -(zc - zc0) + 3 (sin bc - sin bc0)
    q0 = system.model.q0
    zc, bc = res.x[:, 0] + system.model.q_ref[0], res.x[:, 1] + system.model.q_ref[1]
    assert np.abs(yb[:, 2] - (-(zc - q0[0]) + 3.0 * (np.sin(bc) - np.sin(q0[1])))).max() < 1e-9
    system.release()


def test_reference_configuration_is_the_static_equilibrium():
    """Body nodes: reference = equilibrium (drawing height - z0, static pitch), initial
    displacements zero; the Result still starts at the model's equilibrium."""
    from mbs.physics.vehicle import DRAWING_HEIGHTS
    sc = Scenario(duration=0.01)
    system = build_system(sc)
    mbs, it, p, q0 = system.mbs, system.items, sc.params, system.model.q0
    names = list(system.model.vehicle.names)
    ref = mbs.GetNodeParameter(it["carbody_node"], "referenceCoordinates")
    assert ref[1] == pytest.approx(DRAWING_HEIGHTS["carbody"] + p.R - q0[names.index("zc")], abs=1e-12)
    assert ref[2] == pytest.approx(q0[names.index("bc")], abs=1e-15)
    for body in ("carbody", "frame1", "motor3", "wheelset2"):
        assert not np.any(mbs.GetNodeParameter(it[f"{body}_node"], "initialCoordinates"))
    res = system.solve(progress=False)
    assert np.abs(res.x[0] + system.model.q_ref - q0).max() < 1e-12
    system.release()


def test_guard_falls_back_to_exudyn_newton_with_a_warning():
    """A spring from the ground to a sleeper state couples into the track block: the
    accelerated update's check fires and the run is repeated on Exudyn's Newton."""
    from exudyn.itemInterface import MarkerNodeCoordinate, ObjectConnectorCoordinateSpringDamper
    sc = Scenario(duration=0.02)
    system = build_system(sc)
    mbs, it = system.mbs, system.items
    m = mbs.AddMarker(MarkerNodeCoordinate(nodeNumber=it["sleepers_dst"], coordinate=0))
    mbs.AddObject(ObjectConnectorCoordinateSpringDamper(
        markerNumbers=[system.build._ground_coord, m], stiffness=1e7, damping=0.0))
    with pytest.warns(RuntimeWarning, match="newton='exudyn'"):
        system.solve(progress=False)
    assert system.last_stats["newton"] == "exudyn"
    system.release()


def test_sensors_and_solution_file(tmp_path):
    from exudyn.utilities import LoadSolutionFile
    sc = Scenario(duration=0.05)
    system = build_system(sc)
    sol = tmp_path / "run_solution.txt"
    res = system.solve(progress=False, solution_file=str(sol), sensors_dir=str(tmp_path / "s"))
    data = LoadSolutionFile(str(sol))
    every = 2                                            # 1 ms rows at dt = 0.5 ms
    assert data["nRows"] == sc.steps // every + 1 == data["data"].shape[0]
    n_ode2 = data["columnsExported"][0]
    assert n_ode2 == system.n_ode2 and data["columnsExported"][1:3] == [0, 0]   # no v, a
    q = data["data"][:, 1:1 + n_ode2]
    assert np.allclose(data["data"][:, 0], res.t[::every], atol=1e-9)
    zm1 = res.x[::every, 10] + system.model.q_ref[10]
    i = system._veh_ltg[10]
    assert np.abs(system._veh_offset[10] - q[:, i] - zm1).max() < 1e-8 * np.abs(zm1).max()
    # the sensor files share the solution file's SOLUTION_DIGITS (8) significant digits
    acc = np.loadtxt(tmp_path / "s" / "sensor_motor1_acc.txt", comments="#", delimiter=",")
    assert acc.shape[0] == sc.steps + 1
    assert np.abs(-acc[1:, 2] - res.signal("motor1_z_acc")[1:]).max() < 1e-7 * np.abs(acc[:, 2]).max()
    P = np.loadtxt(tmp_path / "s" / "sensor_wheel_forces.txt", comments="#", delimiter=",")
    assert np.abs(P[:, 1:5] - res.P).max() < 1e-6 * res.P.max()
    system.release()


def test_solution_file_of_the_default_run_fits_in_60_mb(tmp_path):
    """Rows of a short run, scaled to the default 10 s run (1 ms rows, coordinates only)."""
    sc = Scenario(duration=0.1)
    system = build_system(sc)
    sol = tmp_path / "sol.txt"
    system.solve(progress=False, solution_file=str(sol))
    lines = sol.read_text().splitlines()
    rows = [ln for ln in lines if ln and not ln.startswith("#")]
    assert len(rows) == 101
    per_row = np.mean([len(r) + 1 for r in rows])
    assert per_row * (10.0 / 1e-3 + 1) < 60e6
    system.release()


@pytest.mark.parametrize("call", ["method", "function", "changed-settings"])
def test_solve_dynamic_gives_the_result_of_solve(call, tmp_path):
    """Exudyn's own calls on the built system run what solve(newton="exudyn") runs: the
    travelling window, the wheel positions and irregularity, the recorded histories."""
    from exudyn.solver import SolveDynamic
    sc = Scenario(duration=0.05, seed=3)
    system = build_system(sc)
    with pytest.raises(SolverError, match="not been solved"):
        system.result()
    ref = system.solve(newton="exudyn", progress=False)
    if call == "method":
        assert system.mbs.SolveDynamic(system.settings)
    elif call == "function":
        assert SolveDynamic(system.mbs, system.settings)
    else:
        system.settings.timeIntegration.verboseMode = 0
        system.settings.solution.file.write = True
        system.settings.solution.file.name = str(tmp_path / "sol.txt")
        system.settings.linearSolver.solverType = exu.LinearSolverType.EigenSparse
        assert system.mbs.SolveDynamic(system.settings)
        assert (tmp_path / "sol.txt").stat().st_size > 0
    res = system.result()
    assert np.array_equal(res.x, ref.x) and np.array_equal(res.P, ref.P)
    assert np.std(res.P[:, 0]) > 1e3             # the window moved under the wheels
    system.release()


def test_solve_dynamic_with_another_step_or_end_time_is_refused():
    sc = Scenario(duration=0.02)
    system = build_system(sc)
    s = exu.SimulationSettings()
    s.SetDictionary(system.settings.GetDictionary())
    s.timeIntegration.numberOfSteps *= 2
    with pytest.raises(Exception, match=r"runs at dt = 0\.0005 s"):
        system.mbs.SolveDynamic(s)
    with pytest.raises(SolverError, match="stopped at t = 0 s"):
        system.result()
    s.SetDictionary(system.settings.GetDictionary())
    s.timeIntegration.endTime *= 2
    s.timeIntegration.numberOfSteps *= 2
    with pytest.raises(Exception, match=r"from 0 to 0\.02 s"):
        system.mbs.SolveDynamic(s)
    system.release()


def test_solve_dynamic_after_a_call_that_stopped_inside_a_step():
    """The contact force Exudyn's initial accelerations see is held between runs; a call that
    stopped inside a step leaves the last one, and the next call refuses instead of starting
    from wrong accelerations. reset_contact() (or solve()) makes it ready again."""
    system = build_system(Scenario(duration=0.01))
    ref = system.solve(newton="exudyn", progress=False)
    s = system.simulation_settings("exudyn")
    s.timeIntegration.newton.maxIterations = 1           # Newton stops in the first step
    with pytest.raises(Exception, match="SolveDynamic terminated"):
        system.mbs.SolveDynamic(s)
    with pytest.raises(Exception, match="stopped inside a step"):
        system.mbs.SolveDynamic(system.settings)
    system.reset_contact()
    assert system.mbs.SolveDynamic(system.settings)
    res = system.result()
    assert np.array_equal(res.x, ref.x) and np.array_equal(res.P, ref.P)
    system.release()


def test_force_sensor_on_every_suspension_element():
    """A Force SensorObject on each connector: its change from t = 0 is the model's dynamic
    connector force (the Result's motor force signals), and at t = 0 the hangers and the
    bearing of a motor carry its weight."""
    from mbs.analysis.motor_health import motor_force_connectors
    sc = Scenario(duration=0.1, seed=1)
    system = build_system(sc)
    sensors = system.add_output_sensors()
    names = system.connector_names()
    assert len(names) == 18
    res = system.solve(progress=False)
    mbs = system.mbs
    F = {n: mbs.GetSensorStoredData(sensors[f"sensor_{n}_force"])[:, 2] for n in names}
    tags = {"Km1": "km1", "Km2": "km2", "Kmb": "bearing"}
    for signal in motor_force_connectors(sc.params, sc.motor):
        motor, tag = signal.split("_")[:2]
        element = f"{motor}_{next(k for k, v in tags.items() if v == tag)}"
        dyn, ref = F[element] - F[element][0], res.signal(signal) - res.signal(signal)[0]
        assert np.abs(dyn + ref).max() < 1e-4 * np.abs(ref).max(), element
    p = sc.params
    from mbs.physics.vehicle import connectors
    ends = {c.name: c.ends for c in connectors(p, system.model.vehicle.coords)}
    for i in range(1, 5):
        # Exudyn's connector force acts with opposite signs on its two markers [lower, upper]
        weight = sum(F[e][0] * (1 if ends[e][1][0] == f"motor{i}" else -1)
                     for e in (f"motor{i}_{k}" for k in tags))
        assert abs(abs(weight) - p.Mm * 9.81) < 1e-6 * p.Mm * 9.81
    system.release()


def test_rail_is_drawn_under_the_wheels_at_the_state_shown():
    """The rail line's deepest point under each wheel is where that wheel is, for the state
    being shown (the visualization configuration), drawn at the bodies' scale."""
    sc = Scenario(duration=0.2, irregularity="none", rotor_speed=0.0)
    system = build_system(sc)
    system.solve(progress=False)
    mbs, it = system.mbs, system.items
    line = np.array(system.build.rail_graphics(mbs, it["rail_line"])[0]["data"]).reshape(-1, 3)
    x_wheels = [system.build.body_x[f"wheelset{i}"] for i in (1, 2)]
    for xw in x_wheels:                      # the leading bogie's wheels lie in the window
        near = np.abs(line[:, 0] - xw) < 1.0
        assert near.any()
        x_min = line[near][np.argmin(line[near, 1]), 0]
        assert abs(x_min - xw) < 0.15, (x_min, xw)
    # the deflection at the bodies' scale: of the order of the static rail deflection (< 5 mm)
    assert 1e-5 < -line[:, 1].min() < 5e-3
    system.release()


def test_exudyn_is_quiet(capfd):
    simulate(Scenario(duration=0.05), "exudyn", progress=False)
    out, err = capfd.readouterr()
    assert out == "" and err == ""


def test_kinematics_option_is_checked():
    with pytest.raises(Exception, match="kinematics"):
        build_system(Scenario(duration=0.01), kinematics="linear")


def test_newton_option_is_checked():
    with pytest.raises(Exception, match="newton"):
        simulate(Scenario(duration=0.01), "exudyn", newton="full")
    with pytest.raises(Exception, match="newton"):
        simulate(Scenario(duration=0.01), "newmark", newton="exudyn")


def test_old_exudyn_is_refused(monkeypatch):
    import importlib.metadata
    monkeypatch.setattr(importlib.metadata, "version", lambda name: "1.11.0")
    with pytest.raises(ImportError, match=r"exudyn >= 1\.13.*installed: 1\.11\.0"):
        exudyn_engine._exudyn()


def test_failure_raises_solver_error_with_time_reached():
    sc = Scenario(duration=0.1)
    model = build(sc)
    model.zv[100:] = np.nan
    with pytest.raises(SolverError) as info:
        exudyn_engine.solve(model, progress=False)
    assert info.value.time_reached == pytest.approx(99 * sc.dt)
    assert "Exudyn" in str(info.value)


@pytest.mark.parametrize("track", ["ballasted", "rigid"])
def test_zero_speed_stays_at_static_equilibrium(track):
    """0 km/h, no excitation: the state must stay at the static equilibrium (1 nm, 1e-6 m/s^2,
    1 mN), one Newton update per step on the accelerated path."""
    sc = Scenario(speed_kmh=0.0, duration=0.3, track=track)
    model = build(sc)
    system = exudyn_engine.ExudynSystem(model)
    q, _, a, P, _ = system.run("accelerated")
    assert system.last_stats["newton_iterations"] <= 1.05 * sc.steps
    assert np.abs(q - model.q0).max() < 1e-9
    assert np.abs(a).max() < 1e-6
    assert np.abs(P - model.P_init).max() < 1e-3
    system.release()


@pytest.mark.parametrize("track", ["ballasted", "rigid"])
def test_zero_speed_rotor_response_agrees_with_newmark(track):
    """0 km/h with the rotors at 392 rad/s; signals at rest are compared with the Newmark
    engine's own resolution as an absolute floor (1e-8 in any unit)."""
    sc = Scenario(speed_kmh=0.0, duration=0.3, track=track, rotor_speed=392.0)
    ref = simulate(sc, "newmark", progress=False)
    check_against(ref, simulate(sc, "exudyn", progress=False), floor=1e-8)
    short = sc.replace(duration=0.1)
    check_against(simulate(short, "newmark", progress=False),
                  simulate(short, "exudyn", progress=False, newton="exudyn"), floor=1e-8)
    assert ref.metrics()["motor1_z_acc_rms"] > 1.0


def test_long_run_350_kmh():
    """10 s at 350 km/h: 972 m, about 1600 window shifts (accelerated path, every signal)."""
    sc = Scenario(speed_kmh=350.0, duration=10.0)
    check_against(simulate(sc, "newmark", progress=False), simulate(sc, "exudyn", progress=False))


# --- the accelerated update on a small system (docs/exudyn.md, "Zero speed") -------------------
def _contact_system(seed=0, wsign=1.0):
    """A small linear system with four Hertz contacts as the update sees it: J0 (N/m),
    A = d delta / d q (wsign on 4 wheel coordinates, -Z on 4 rail coordinates), compressions at
    the static one. beta h^2 k_t H is about 1.4, as on the ballasted track."""
    from mbs.physics import contact
    rng = np.random.default_rng(seed)
    n = 12
    B = rng.normal(size=(n, n))
    J0 = 1e9 * (B @ B.T / n + np.eye(n))
    wheel, rail = np.arange(4), np.arange(4, 8)
    ws = np.full(4, wsign)
    Z = 0.3 * rng.normal(size=(4, 4))
    A = np.zeros((4, n))
    A[np.arange(4), wheel] = ws
    A[:, rail] = -Z
    G, P0 = contact.contact_constant(0.46), 58e3
    q = np.zeros(n)
    q[wheel] = wsign * contact.static_compression(P0, G) * (1.0 + 0.01 * rng.normal(size=4))
    X = np.linalg.solve(J0, A.T)
    return J0, A, X, A @ X, Z, wheel, ws, rail, G, q, 1e-12 * contact.static_compression(P0, G)


@pytest.mark.parametrize("wsign", [1.0, -1.0], ids=["down", "up"])
@pytest.mark.parametrize("size", [1e-9, 1e3], ids=["roundoff", "moving"])
def test_contact_update_is_exact_for_small_and_large_residuals(size, wsign):
    """The increment d must zero the step's residual exactly:
    J0 d - A^T [P(delta - A d) - P(delta)] = r, for a residual at roundoff level (at rest: the
    small-change case, answered by Woodbury) and a large one, with the wheel coordinate pointing
    down (the model's z) or up (Exudyn's y)."""
    from mbs.physics import contact
    from mbs.engines.exudyn import newton as kn
    J0, A, X, H, Z, wheel, ws, rail, G, q, tol = _contact_system(wsign=wsign)
    kt = contact.hertz_stiffnesses(A @ q, G)
    assert 1.0 < np.max(np.linalg.eigvals(H * kt).real) < 3.0
    r = size * np.random.default_rng(1).normal(size=q.size)
    y = np.linalg.solve(J0, r)
    qn, v, a = q.copy(), np.zeros_like(q), np.zeros_like(q)
    kn.newton_update(y, qn, v, a, X, H, Z, wheel, ws, rail, np.zeros(4), G, 1.0, 1.0, 1.0, tol,
                     np.zeros(4))
    d = -a                                   # a -= b' d with b' = 1: d without q's rounding
    if size < 1.0:
        ref = np.linalg.solve(J0 + A.T @ np.diag(kt) @ A, r)
        assert np.abs(d - ref).max() <= 1e-9 * np.abs(ref).max()
    else:
        dP = contact.hertz_forces(A @ (q - d), G) - contact.hertz_forces(A @ q, G)
        err = J0 @ d - A.T @ dP - r
        assert np.abs(err).max() <= 1e-6 * np.abs(r).max()


def test_contact_jacobian_is_the_derivative_of_the_force():
    """The Jacobian user function returns factor * A^T diag(k_t) A = -factor d f / d q."""
    from mbs.engines.exudyn import newton as kn
    _, A, _, _, Z, wheel, ws, rail, G, q, _ = _contact_system(wsign=-1.0)
    J = kn.contact_jacobian(q, wheel, ws, rail, np.zeros(4), Z, G, 2.0)
    eps = 1e-9
    num = np.empty_like(J)
    for j in range(q.size):
        dq = np.zeros_like(q)
        dq[j] = eps
        num[:, j] = -(kn.contact_force(q + dq, wheel, ws, rail, np.zeros(4), Z, G)
                      - kn.contact_force(q - dq, wheel, ws, rail, np.zeros(4), Z, G)) / (2 * eps)
    assert np.abs(J - 2.0 * num).max() <= 1e-5 * np.abs(J).max()


@pytest.mark.parametrize("wsign", [1.0, -1.0], ids=["down", "up"])
def test_track_update_equals_the_update_with_X_formed(wsign):
    """track_newton_update never forms X = J0^-1 A^T on the track (H from the basis' block
    structure, the increment's track part one solve): on the ballasted window's own iteration
    matrix it must give the increment of newton_update with X formed column by column (four
    track solves), and that increment must zero the step's residual with the contact exact."""
    from mbs.physics import contact
    from mbs.physics.rail import rail_modes
    from mbs.physics.track_basis import apply_inverse_rail
    from mbs.engines.exudyn import newton as kn
    sc = Scenario(duration=0.01)
    model = build(sc)
    trk, h, beta, gamma = model.track, sc.dt, sc.newmark_beta, sc.newmark_gamma
    NM, nt, nv = trk.NM, trk.basis.n, 12
    s_scale, g_prime = beta * h * h, gamma / (beta * h)
    inv = trk.basis.inverse(1.0 / s_scale, g_prime)
    rng = np.random.default_rng(3)
    n = nv + nt
    trk_ltg = nv + np.arange(nt, dtype=np.int64)       # structured order after the vehicle
    wheel, rail = np.arange(4, dtype=np.int64), trk_ltg[:NM].copy()
    ws = np.full(4, wsign)
    B = rng.normal(size=(nv, nv))
    Jv = 1e9 * s_scale * (B @ B.T / nv + np.eye(nv)) + np.diag(np.full(nv, 2e3))
    Xv = np.zeros((n, 4))
    Xv[:nv] = np.linalg.solve(Jv, np.eye(nv)[:, :4] * ws)
    Hv = np.ascontiguousarray(ws[:, None] * Xv[wheel])
    Z = np.zeros((4, NM))
    rail_modes(np.array([5.0, 7.5, 22.0, 24.5]), trk.L, trk.mode_scale, Z, np.arange(NM))
    A = np.zeros((4, n))
    A[np.arange(4), wheel] = ws
    A[:, rail] = -Z
    X = Xv.copy()
    Xt = np.empty((nt, 4))
    apply_inverse_rail(inv, Z, Xt)
    X[trk_ltg] -= Xt / s_scale
    H = A @ X
    G = model.G
    q = np.zeros(n)
    q[wheel] = ws * contact.static_compression(model.P0, G) * (1.0 + 0.02 * rng.normal(size=4))
    zv = np.zeros(4)
    y = 1e-6 * rng.normal(size=n)
    tol = 1e-12 * G * model.P0 ** (2 / 3)
    ref = [q.copy(), np.zeros(n), np.zeros(n)]
    it_ref = kn.newton_update(y, *ref, X, H, Z, wheel, ws, rail, zv, G, s_scale, 1.0, 1.0, tol,
                              np.zeros(4))
    new = [q.copy(), np.zeros(n), np.zeros(n)]
    n_work = inv.Ut.shape[1]
    f = np.zeros(NM + 4)
    it = kn.track_newton_update(y, *new, Xv, Hv, inv, Z, np.zeros((4, n_work)),
                                np.zeros((4, inv.tau.shape[0])), np.zeros((4, 4)), trk_ltg,
                                1.0 / s_scale, wheel, ws, rail, zv, G, s_scale, 1.0, 1.0, tol,
                                np.zeros(4), np.zeros(n_work), np.zeros(n_work), f)
    assert it == it_ref > 0
    d_ref, d = -ref[2], -new[2]             # a -= b' d with b' = 1
    assert np.abs(d - d_ref).max() <= 1e-9 * np.abs(d_ref).max()
    # the increment is exact: J0 d - A^T [P(delta - A d) - P(delta)] = r, J0 y = r
    J0 = np.zeros((n, n))
    J0[:nv, :nv] = Jv
    b = trk.basis
    J0[np.ix_(trk_ltg, trk_ltg)] = np.diag(b.mass) + gamma * h * b.C() + beta * h * h * b.K()
    r = J0 @ y
    dP = contact.hertz_forces(A @ (q - d), G) - contact.hertz_forces(A @ q, G)
    err = J0 @ d - s_scale * A.T @ dP - r
    assert np.abs(err).max() <= 1e-6 * np.abs(r).max()
    np.testing.assert_allclose(f, kn.contact_force(new[0][np.r_[rail, wheel]],
                                                   np.arange(NM, NM + 4), ws, np.arange(NM),
                                                   zv, Z, G), rtol=0, atol=1e-9 * model.P0)


def test_linear_generic_objects_have_analytic_jacobians():
    """Exudyn's Jacobian of the track window is the basis' M + gamma h C + beta h^2 K to roundoff
    (the objects carry a jacobianUserFunction; without it Exudyn differentiates them
    numerically, 1.7e-10 off and 2.3-3.8 ms per Jacobian)."""
    system = build_system(Scenario(duration=0.01))
    solver = exu.MainSolverImplicitSecondOrder()
    got = {}

    def capture(solver_, mbs_, settings, initial):
        if not initial:
            got["J"] = np.asarray(solver_.GetSystemJacobian()).copy()
            raise RuntimeError("captured")
        return True
    solver.SetUserFunctionComputeNewtonUpdate(system.mbs, capture)
    system.build.mode["jacobian"] = False          # the contact's part aside
    with pytest.raises(Exception):
        solver.SolveSystem(system.mbs, system.settings)
    system.build.mode["jacobian"] = True
    sc, ltg = system.scenario, system._trk_ltg
    ref = system.build.track.iteration_matrix(sc.dt, sc.newmark_beta, sc.newmark_gamma)
    Jt = got["J"][np.ix_(ltg, ltg)]
    assert np.abs(Jt - ref).max() <= 1e-14 * np.abs(ref).max()
    system.release()


def test_absolute_tolerance_is_the_residual_resolution():
    """At rest the absolute test decides; 1e-10 N lies below what double precision resolves
    (one representable step of a wheel coordinate changes its contact force by more), the
    engine's floor covers that jump and stays below 1e-12 of the static wheel load."""
    from mbs.physics import contact
    model = build(Scenario(speed_kmh=0.0, duration=0.01))
    rho = exudyn_engine.residual_resolution(model)
    zw = model.vehicle.wheel @ model.q0
    delta = zw - model.zv[0] - model.rail_modes(0) @ model.u0[:model.track.NM]
    jump = contact.hertz_forces(delta + np.spacing(np.abs(zw)), model.G) - contact.hertz_forces(delta, model.G)
    assert np.max(jump) > exudyn_engine.ABSOLUTE_TOLERANCE
    assert rho >= np.linalg.norm(jump) / 2
    assert rho < 1e-12 * model.P0


def test_docs_code_runs_as_written():
    """Every python code block of docs/exudyn.md, in order, in one namespace; then what the
    extension block promises: the mount unloaded at t = 0 and loaded by the payload's fall."""
    import re
    from pathlib import Path
    text = (Path(__file__).resolve().parents[1] / "docs" / "exudyn.md").read_text(encoding="utf-8")
    blocks = re.findall(r"```python\n(.*?)```", text, flags=re.S)
    assert len(blocks) >= 2
    ns: dict = {}
    for block in blocks:
        exec(compile(block, "docs/exudyn.md", "exec"), ns)
    F = ns["F"]
    assert F.shape[0] == ns["system"].scenario.steps + 1
    assert np.abs(F[0, 1:]).max() < 1e-9 * 300 * 9.81
    assert np.abs(F[:, 2]).max() > 0.5 * 300 * 9.81
    ns["system"].release()
