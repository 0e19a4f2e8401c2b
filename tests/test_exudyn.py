"""Exudyn engine: cross-validation of both Newton paths against the in-house Newmark engine,
the model as Exudyn items (extension by a user, sensors, solution file), failure, zero speed
(docs/exudyn.md).

Both engines integrate the same model with the same Newmark scheme and solve each step's contact
to convergence: every signal agrees to AGREEMENT. With ``kinematics="exact"`` (Cartesian
spring-dampers between markers of geometrically exact rigid bodies) the model differs from the
small-angle one by O(pitch^2): tested to fall with the square of the amplitude.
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

AGREEMENT = 1e-6        # normalised RMS difference of histories
SIGNALS = ("motor1_z_acc", "carbody_z_acc", "wheel1_force")


def nrms(x, ref):
    """RMS of x - ref over the RMS of ref's fluctuation about its mean."""
    scale = np.sqrt(np.mean((ref - ref.mean()) ** 2))
    d = np.sqrt(np.mean((x - ref) ** 2))
    return d / scale if scale > 0 else (0.0 if d == 0 else np.inf)


def check_against(ref, res, floor=0.0):
    """Every signal of res against ref; floor (absolute, in the signal's unit) for signals
    that are zero up to roundoff (at rest)."""
    assert ref.signal_names() == res.signal_names()
    bad = {}
    for name in ref.signal_names():
        x, r = res.signal(name), ref.signal(name)
        if floor and np.sqrt(np.mean((x - r) ** 2)) <= floor:
            continue
        d = nrms(x, r)
        if not d < AGREEMENT:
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
    check_against(ref, simulate(sc, "exudyn", progress=False))
    short = sc.replace(duration=0.1) if track == "ballasted" else sc
    ref_s = simulate(short, "newmark", progress=False) if short is not sc else ref
    check_against(ref_s, simulate(short, "exudyn", progress=False, newton="exudyn"))
    for name in SIGNALS[:2]:
        if np.any(ref.signal(name)):
            assert nrms(simulate(sc, "exudyn", progress=False).signal(name),
                        ref.signal(name)) < AGREEMENT


@pytest.mark.parametrize("case", ["flexible", "contact-loss"])
def test_flexible_carbody_and_contact_loss(case):
    """The flexible car body (3 bending modes); loss of contact (400 km/h, German high, soft
    pads: wheel 1 first leaves the rail at 0.066 s). Exudyn's Newton over 0.1 s."""
    if case == "flexible":
        sc = Scenario(duration=0.3, carbody="flexible", carbody_modes=3)
    else:
        sc = Scenario(speed_kmh=400.0, duration=0.3, irregularity="german-high", seed=7,
                      wavelengths=(0.1, 80.0), params=Parameters().replace(Kp=2e8))
    for newton, duration in (("accelerated", 0.3), ("exudyn", 0.1)):
        run = sc.replace(duration=duration)
        res = simulate(run, "exudyn", progress=False, newton=newton)
        check_against(simulate(run, "newmark", progress=False), res)
        if case == "contact-loss":
            assert np.sum(res.P == 0.0) > 0          # the wheels did lose contact


@pytest.mark.parametrize("newton", ["accelerated", "exudyn"])
def test_exact_kinematics_differs_by_the_geometry_alone(newton):
    """Cartesian spring-dampers between body markers: geometrically exact rotations against
    the model's small-angle kinematics. The relative difference is O(pitch^2): ~1e-5 on the
    motors' pitch (dynamic pitch ~1 mrad, lightly damped) and 10 x smaller amplitudes make it
    ~100 x smaller (relative; a modelling error would stay the same). The bounce signals the
    project reports stay within AGREEMENT."""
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
    assert rel[0] > 30 * rel[1]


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
                 "motor3_Kmb", "primary2", "secondary1", "carbody_bending1", "gravity_motor1",
                 "unbalance_motor1", "track", "rail_modes", "wheel_rail_contact"):
        assert name in it, name
    mbs = system.mbs
    assert mbs.GetObject(it["motor3"])["objectType"] == "RigidBody2D"
    assert mbs.GetMarker(it["motor3_Km1_lower"])["markerType"] == "BodyPosition"
    assert mbs.GetObject(it["wheelset4"])["objectType"] == "Mass1D"
    assert mbs.GetObject(it["motor3_Km1"])["objectType"] == "GenericODE2"
    assert mbs.GetLoad(it["gravity_motor1"])["loadType"] == "MassProportional"
    assert mbs.GetObject(it["carbody_bending1"])["objectType"] == "ConnectorCoordinateSpringDamper"
    gfx = system.build.rail_graphics(mbs, it["rail_line"])
    assert len(gfx) == 1
    line = system.build.connector_graphics["motor3_Km1"](mbs, it["motor3_Km1"])
    assert len(line) == 1
    system.release()


@pytest.mark.parametrize("newton", ["accelerated", "exudyn"])
def test_user_adds_a_mass_on_a_spring_to_the_car_body(newton):
    """A 500 kg mass point on a vertical spring-damper under a car body marker, and a sensor
    on it: its bounce must follow the car body's as the single-degree-of-freedom transfer
    with the car body motion as base input (checked on the run itself: the residual of
    m y'' + c (y' - yb') + k (y - yb) = -m g, yb the marker's displacement)."""
    from exudyn.itemInterface import (LoadMassProportional, MarkerBodyMass, MarkerBodyPosition,
                                      NodePoint2D, ObjectConnectorCartesianSpringDamper,
                                      ObjectMassPoint2D, SensorBody, SensorMarker)
    sc = Scenario(duration=0.2 if newton == "accelerated" else 0.05, track="rigid")
    system = build_system(sc)
    mbs, it = system.mbs, system.items
    m, k, c = 500.0, 2e6, 2e3
    y_ref = mbs.GetNodeParameter(it["carbody_node"], "referenceCoordinates")[1] - 1.0
    nd = mbs.AddNode(NodePoint2D(referenceCoordinates=[3.0, y_ref],
                                 initialCoordinates=[0.0, -m * 9.81 / k - system.model.q0[0]]))
    mass = mbs.AddObject(ObjectMassPoint2D(name="payload", nodeNumber=nd, mass=m))
    m_car = mbs.AddMarker(MarkerBodyPosition(bodyNumber=it["carbody"], localPosition=[3.0, 0.0, 0.0]))
    m_pay = mbs.AddMarker(MarkerBodyPosition(bodyNumber=mass, localPosition=[0.0, 0.0, 0.0]))
    mbs.AddObject(ObjectConnectorCartesianSpringDamper(
        markerNumbers=[m_pay, m_car], stiffness=[k, k, 0], damping=[c, c, 0], offset=[0, 1.0, 0]))
    mbs.AddLoad(LoadMassProportional(markerNumber=mbs.AddMarker(MarkerBodyMass(bodyNumber=mass)),
                                     loadVector=[0, -9.81, 0]))
    s_pos = mbs.AddSensor(SensorBody(bodyNumber=mass, storeInternal=True,
                                     outputVariableType=exu.OutputVariableType.Displacement))
    s_acc = mbs.AddSensor(SensorBody(bodyNumber=mass, storeInternal=True,
                                     outputVariableType=exu.OutputVariableType.Acceleration))
    s_vel = mbs.AddSensor(SensorBody(bodyNumber=mass, storeInternal=True,
                                     outputVariableType=exu.OutputVariableType.Velocity))
    s_car = mbs.AddSensor(SensorMarker(markerNumber=m_car, storeInternal=True,
                                       outputVariableType=exu.OutputVariableType.Displacement))
    s_carv = mbs.AddSensor(SensorMarker(markerNumber=m_car, storeInternal=True,
                                        outputVariableType=exu.OutputVariableType.Velocity))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        res = system.solve(newton=newton, progress=False)
    assert system.last_stats["newton"] == newton        # no fallback needed: not a track item
    assert not [w for w in caught if "accelerated" in str(w.message)]
    y = mbs.GetSensorStoredData(s_pos)
    a = mbs.GetSensorStoredData(s_acc)
    v = mbs.GetSensorStoredData(s_vel)
    yb = mbs.GetSensorStoredData(s_car)
    vb = mbs.GetSensorStoredData(s_carv)
    assert y.shape[0] == sc.steps + 1
    # the car body's reference rotation is its static pitch beta0 (docs/exudyn.md): the marker
    # at local x = 3 m sits 3 sin(beta0) above the centre in the reference configuration
    b0 = system.build.pitch0["carbody"]
    resid = (m * a[1:, 2] + c * (v[1:, 2] - vb[1:, 2])
             + k * (y[1:, 2] - yb[1:, 2] - 3.0 * np.sin(b0)) + m * 9.81)
    assert np.abs(resid).max() < 1e-6 * m * 9.81
    assert np.ptp(y[:, 2]) > 1e-6                        # it does move with the car body
    # the marker follows the car body signal of the Result (y = -z + 3 m * pitch)
    zc, bc = res.x[:, 0] + system.model.q_ref[0], res.x[:, 1] + system.model.q_ref[1]
    assert np.abs(yb[:, 2] - (-zc + 3.0 * (np.sin(bc) - np.sin(b0)))).max() < 1e-9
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
    assert data["data"].shape[0] == sc.steps + 1
    assert data["nRows"] == sc.steps + 1
    n_ode2 = data["columnsExported"][0]
    assert n_ode2 == system.n_ode2
    q = data["data"][:, 1:1 + n_ode2]
    zm1 = res.x[:, 10] + system.model.q_ref[10]
    assert np.abs(-q[:, system._veh_ltg[10]] - zm1).max() < 1e-12
    acc = np.loadtxt(tmp_path / "s" / "sensor_motor1_acc.txt", comments="#", delimiter=",")
    assert acc.shape[0] == sc.steps + 1
    assert np.abs(-acc[1:, 2] - res.signal("motor1_z_acc")[1:]).max() < 1e-9 * np.abs(acc[:, 2]).max()
    P = np.loadtxt(tmp_path / "s" / "sensor_wheel_forces.txt", comments="#", delimiter=",")
    assert np.abs(P[:, 1:5] - res.P).max() < 1e-6 * res.P.max()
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
