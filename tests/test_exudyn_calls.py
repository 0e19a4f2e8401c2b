"""Exudyn's own settings and calls on a built system: each honoured (the Result says what ran)
or refused with one line naming the setting (docs/exudyn.md, "Exudyn settings and calls"). One
test per row of that table; the failures they guard against are those measured in issue 36
(uninitialised rows at a step of 2 dt, NaN wheel forces under RK44, hanger forces from the
scenario's stiffness after SetObjectParameter, system.settings ignored, a second run from the
end state, an abort after release(), a singular SolveStatic)."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from mbs import Parameters, Scenario, SolverError, simulate
from mbs.util.errors import ParameterError

exu = pytest.importorskip("exudyn")
import exudyn.solver as es  # noqa: E402

from mbs.engines.exudyn import build_system  # noqa: E402

AGREEMENT = 1e-6        # nRMS against the Newmark engine, small-angle kinematics (test_exudyn.py)
SIGNALS = ("motor1_z_acc", "carbody_z_acc", "wheel1_force", "motor3_km1_force")


@pytest.fixture(autouse=True)
def _in_tmp(tmp_path, monkeypatch):
    """Exudyn's solvers write solution/coordinatesSolution.txt into the working folder by
    default (an ordinary call is what these tests make): keep it out of the checkout."""
    monkeypatch.chdir(tmp_path)


def nrms(x, ref):
    return np.sqrt(np.mean((x - ref) ** 2)) / np.std(ref)


def worst(res, ref):
    return max(nrms(res.signal(n), ref.signal(n)) for n in SIGNALS)


@pytest.mark.parametrize("m", [2, 4], ids=["1ms", "2ms"])
def test_a_step_that_is_a_multiple_of_dt_gives_newmark_at_that_step(m):
    """numberOfSteps / m: every row of the Result written (issue: every other row was
    uninitialised memory), at the step taken, equal to the Newmark engine at that dt."""
    sc = Scenario(duration=0.05, seed=3)
    system = build_system(sc, kinematics="small-angle")
    system.settings.timeIntegration.numberOfSteps = sc.steps // m
    # Exudyn's Newton stops at 1e-8 of the step's predictor residual, which grows with the step:
    # at 2 ms that leaves 1.08e-6 nRMS on the wheel force (1.4e-9 at 1e-10, as here)
    system.settings.timeIntegration.newton.relativeTolerance = 1e-10
    assert system.mbs.SolveDynamic(system.settings)
    res = system.result()
    assert res.x.shape[0] == sc.steps // m + 1 and res.inputs["dt"] == pytest.approx(m * sc.dt)
    assert np.isfinite(res.x).all() and np.all(res.P > 1e4)       # no row left unwritten
    assert res.inputs["exudyn_settings"]["stepSize"] == pytest.approx(m * sc.dt)
    ref = simulate(dataclasses.replace(sc, dt=m * sc.dt), engine="newmark", progress=False)
    assert worst(res, ref) < AGREEMENT
    system.release()


def test_exudyn_default_settings_are_run_or_refused_by_name():
    """mbs.SolveDynamic() on Exudyn's default settings (1 s in 100 steps, generalized-alpha):
    10 ms steps, at which this scenario is not valid: result() refuses, naming numberOfSteps."""
    system = build_system(Scenario(duration=1.0))
    assert system.mbs.SolveDynamic()
    with pytest.raises(ParameterError, match="numberOfSteps = 100.*speed \\* dt"):
        system.result()
    system.release()


@pytest.mark.parametrize("solver", ["RK44", "ExplicitEuler", "ExplicitMidpoint", "DOPRI5"])
def test_explicit_solvers_are_refused_before_the_run(solver):
    system = build_system(Scenario(duration=0.01))
    system.solve(progress=False)
    with pytest.raises(Exception, match=f"solverType={solver} is not supported.*explicit solvers never"):
        es.SolveDynamic(system.mbs, system.settings,
                        solverType=getattr(exu.DynamicSolverType, solver))
    with pytest.raises(SolverError, match="no complete run"):     # not the earlier run's Result
        system.result()
    system.release()


@pytest.mark.parametrize("field,value", [("stiffness", 2e6), ("damping", 5000.0)])
def test_set_object_parameter_on_a_hanger_is_refused_at_result(field, value):
    """Doubling Km1 (or Cm1) on every motor is honoured in the motion, but the Result's hanger
    forces would use the scenario's value (issue: force std 281 N where 562 N is right):
    result() refuses, naming the item and the field, and accepts again once the value is back.
    Exudyn's own Force sensor reads the system's value: on the unchanged system it is the
    Result's hanger force; on the changed one it is not."""
    sc = Scenario(duration=0.05, seed=3)
    system = build_system(sc)
    sensor = system.add_output_sensors()["sensor_motor1_Km1_force"]

    def sensor_force():
        data = system.mbs.GetSensorStoredData(sensor)
        keep = np.isclose(data[:, 0] / sc.dt, np.round(data[:, 0] / sc.dt), atol=1e-6)
        return data[keep, 2][-(sc.steps + 1):]
    res = system.solve(newton="exudyn", progress=False)
    f_result = res.signal("motor1_km1_force")
    assert np.std(sensor_force()) == pytest.approx(np.std(f_result), rel=1e-6)
    old = [system.mbs.GetObjectParameter(system.items[f"motor{i}_Km1"], field) for i in range(1, 5)]
    for i in range(1, 5):
        system.mbs.SetObjectParameter(system.items[f"motor{i}_Km1"], field, [0.0, value, 0.0])
    assert system.mbs.SolveDynamic(system.settings)
    with pytest.raises(ParameterError, match=f"object 'motor1_Km1': {field}"):
        system.result()
    assert abs(np.std(sensor_force()) / np.std(f_result) - 1) > 0.1     # the motion changed
    for i in range(1, 5):
        system.mbs.SetObjectParameter(system.items[f"motor{i}_Km1"], field, old[i - 1])
    assert system.mbs.SolveDynamic(system.settings)
    assert np.array_equal(system.result().P, res.P)
    system.release()


def test_changed_system_settings_honoured_or_refused_and_reported():
    """β = 0.3025, γ = 0.6: system.solve(newton="exudyn") and SolveDynamic run them and the
    Result says so (issue: it said 0.25 and 0.5), equal to Newmark with those values; the
    accelerated path refuses a changed setting by name."""
    sc = Scenario(duration=0.05, seed=3)
    system = build_system(sc, kinematics="small-angle")
    assert system.solve(progress=False).inputs["newmark_beta"] == 0.25
    ga = system.settings.timeIntegration.generalizedAlpha
    ga.newmarkBeta, ga.newmarkGamma = 0.3025, 0.6
    with pytest.raises(ParameterError, match="generalizedAlpha.newmarkBeta"):
        system.solve(progress=False)
    ref = simulate(dataclasses.replace(sc, newmark_beta=0.3025, newmark_gamma=0.6),
                   engine="newmark", progress=False)
    for run in ("solve", "SolveDynamic"):
        if run == "solve":
            res = system.solve(newton="exudyn", progress=False)
        else:
            assert system.mbs.SolveDynamic(system.settings)
            res = system.result()
        assert (res.inputs["newmark_beta"], res.inputs["newmark_gamma"]) == (0.3025, 0.6)
        assert worst(res, ref) < AGREEMENT
    ga.useNewmark, ga.spectralRadius = False, 0.7
    assert system.mbs.SolveDynamic(system.settings)
    res = system.result()
    assert res.inputs["integrator"] == "generalized-alpha" and res.inputs["spectral_radius"] == 0.7
    assert res.inputs["newmark_beta"] is None
    system.release()


def test_second_run_after_update_initial_values_is_refused_and_continuation_works():
    sc = Scenario(duration=0.04, seed=3)
    system = build_system(sc)
    full = system.solve(newton="exudyn", progress=False)
    s = exu.SimulationSettings()
    s.SetDictionary(system.settings.GetDictionary())
    s.timeIntegration.endTime = sc.duration / 2
    s.timeIntegration.numberOfSteps = sc.steps // 2
    assert es.SolveDynamic(system.mbs, s, updateInitialValues=True)
    with pytest.raises(Exception, match="initial coordinates .*updateInitialValues"):
        system.mbs.SolveDynamic(system.settings)
    # the proper continuation: from the end time on
    s.timeIntegration.startTime = sc.duration / 2
    s.timeIntegration.endTime = sc.duration
    with pytest.raises(SolverError):        # the refused call left no complete run
        system.result()
    system.release()
    system = build_system(sc)
    s.timeIntegration.startTime, s.timeIntegration.endTime = 0.0, sc.duration / 2
    assert es.SolveDynamic(system.mbs, s, updateInitialValues=True)
    s.timeIntegration.startTime, s.timeIntegration.endTime = sc.duration / 2, sc.duration
    assert es.SolveDynamic(system.mbs, s, updateInitialValues=True)
    res = system.result()
    assert worst(res, full) < 1e-6
    assert len(res.inputs["exudyn_settings"]["continuations"]) == 1
    system.release()


def test_release_then_solve_raises_instead_of_aborting():
    system = build_system(Scenario(duration=0.01))
    system.release()
    system.release()                        # twice is harmless
    with pytest.raises(RuntimeError, match="released"):
        system.solve(progress=False)
    with pytest.raises(RuntimeError, match="released"):
        system.mbs.SolveDynamic(system.settings)
    with pytest.raises(RuntimeError, match="released"):
        es.SolveDynamic(system.mbs, system.settings)
    with pytest.raises(RuntimeError, match="released"):
        system.result()


@pytest.mark.parametrize("track", ["ballasted", "rigid"])
def test_solve_static_returns_the_equilibrium(track):
    """Exudyn's SolveStatic in its default forms (issue: singular Jacobian, then a step-size
    message; with a 1 s load step 92.7 rad pitches): the reference configuration, every body
    within 1e-9 m / rad; the dynamic run afterwards is unchanged, bit for bit."""
    sc = Scenario(duration=0.02, seed=3, track=track)
    system = build_system(sc)
    ref = system.solve(newton="exudyn", progress=False)
    sd = system.mbs.systemData
    q0 = sd.GetODE2Coordinates(exu.ConfigurationType.Initial).copy()
    for call in (lambda: es.SolveStatic(system.mbs), lambda: system.mbs.SolveStatic(),
                 lambda: es.SolveStatic(system.mbs, system.settings)):
        assert call()
        assert np.abs(sd.GetODE2Coordinates() - q0).max() < 1e-9
    assert system.mbs.SolveDynamic(system.settings)
    res = system.result()
    assert np.array_equal(res.x, ref.x) and np.array_equal(res.P, ref.P)
    system.release()


def test_every_documented_name_resolves_through_exudyn():
    system = build_system(Scenario(duration=0.01, carbody="flexible"))
    system.add_output_sensors()
    mbs = system.mbs
    lookups = (mbs.GetObjectNumber, mbs.GetNodeNumber, mbs.GetMarkerNumber, mbs.GetLoadNumber,
               mbs.GetSensorNumber)

    def found(name):
        out = []
        for look in lookups:
            try:
                out.append(int(look(name)))
            except Exception:
                out.append(-1)
        return out
    missing = {n: i for n, i in system.items.items() if int(i) not in found(n)}
    assert not missing, missing
    for look, name in ((mbs.GetNodeNumber, "motor3_node"), (mbs.GetMarkerNumber, "motor3_Km1_upper"),
                       (mbs.GetObjectNumber, "motor3_Km1"), (mbs.GetLoadNumber, "gravity_motor1"),
                       (mbs.GetSensorNumber, "sensor_motor3_Km1_force")):
        assert int(look(name)) == int(system.items[name]), name
    system.release()
