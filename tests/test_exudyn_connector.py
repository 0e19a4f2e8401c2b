"""The wheel-rail contact as Exudyn connectors (build_system(sc, contact="connector"),
docs/exudyn.md): the same model as the generic contact object, so the same Result as the
Newmark engine, and a Force sensor on each wheel's Hertz connector."""
from __future__ import annotations

import numpy as np
import pytest

from mbs import ParameterError, Scenario, simulate

exudyn = pytest.importorskip("exudyn")

from mbs.engines.exudyn import build_system  # noqa: E402
from tests.test_exudyn import check_against  # noqa: E402

SC = Scenario(duration=0.1)


@pytest.fixture(scope="module")
def runs():
    ref = simulate(SC, engine="newmark", progress=False)
    system = build_system(SC, kinematics="small-angle", contact="connector")
    mbs, it = system.mbs, system.items
    sensors = [mbs.AddSensor(exudyn.itemInterface.SensorObject(
        objectNumber=it[f"wheel_rail{w}"], storeInternal=True,
        outputVariableType=exudyn.OutputVariableType.Force)) for w in (1, 2, 3, 4)]
    res = system.solve(progress=False)
    forces = np.column_stack([mbs.GetSensorStoredData(s)[:, 1] for s in sensors])
    stats = dict(system.last_stats)
    system.release()
    return ref, res, forces, stats


def test_connector_contact_agrees_with_newmark(runs):
    ref, res, _, stats = runs
    assert stats["newton"] == "exudyn"        # the constraint's multipliers: Exudyn's Newton
    check_against(ref, res)                   # every signal, <= 1e-6 nRMS (small-angle)


def test_force_sensor_on_each_wheel_rail_connector_is_the_contact_force(runs):
    _, res, forces, _ = runs
    # Exudyn's sensor: the connector's spring force (the Hertz law of its user function);
    # rows per step (the sensor also writes t = 0)
    assert forces.shape[0] == res.P.shape[0]
    np.testing.assert_allclose(forces, res.P, rtol=0, atol=1e-6 * np.abs(res.P).max())


def test_connector_contact_is_checked():
    with pytest.raises(ParameterError, match="contact must be one of"):
        build_system(SC.replace(duration=0.01), contact="spring")
    with pytest.raises(ParameterError, match="flexible track"):
        build_system(SC.replace(duration=0.01, track="rigid"), contact="connector")
    system = build_system(SC.replace(duration=0.01), contact="connector")
    with pytest.raises(ParameterError, match="newton='accelerated' with contact='connector'"):
        system.solve(newton="accelerated")      # refused, not replaced by Exudyn's Newton
    system.release()


def test_solve_dynamic_on_the_connector_system_gives_the_result_of_solve():
    sc = SC.replace(duration=0.02)
    system = build_system(sc, kinematics="small-angle", contact="connector")
    res = system.solve(progress=False)
    assert res.inputs["contact"] == "connector"
    assert res.inputs["exudyn_settings"]["call"] == "system.solve(newton='exudyn')"
    system.mbs.SolveDynamic(system.settings)        # Exudyn's own call: the same run
    again = system.result()
    system.release()
    for name in ("wheel1_force", "motor1_z_acc", "carbody_z_acc"):
        np.testing.assert_array_equal(again.signal(name), res.signal(name))


def test_solve_static_on_the_connector_system_keeps_the_equilibrium():
    system = build_system(SC.replace(duration=0.02), contact="connector")
    sd = system.mbs.systemData
    x0 = sd.GetODE2Coordinates(configuration=exudyn.ConfigurationType.Initial).copy()
    assert exudyn.solver.SolveStatic(system.mbs, showHints=False)
    # the reference configuration is the static equilibrium (1e-9 m / rad, issue 36)
    assert np.abs(sd.GetODE2Coordinates() - x0).max() < 1e-9
    system.release()


def test_simulate_and_the_command_line_run_the_connector_contact(capsys):
    sc = SC.replace(duration=0.02)
    from mbs.util.blas import single_thread
    with single_thread():               # as simulate runs: one BLAS thread, the same roundoff
        ref = build_system(sc, contact="connector").solve(progress=False)
    res = simulate(sc, engine="exudyn", contact="connector", progress=False)
    assert (res.inputs["contact"], res.inputs["newton"]) == ("connector", "exudyn")
    np.testing.assert_array_equal(res.P, ref.P)     # the same items, the same Newton
    np.testing.assert_array_equal(res.x, ref.x)
    assert res.summary().startswith("engine exudyn (connector contact, exudyn Newton path):")
    default = simulate(sc, engine="exudyn", progress=False)
    assert default.inputs["newton"] == "accelerated"
    assert default.summary().startswith("engine exudyn: ")     # the default path: no note
    # the accelerated update cannot treat the constraint's multipliers: refused, not replaced
    with pytest.raises(ParameterError, match="newton='accelerated' with contact='connector'"):
        simulate(sc, engine="exudyn", contact="connector", newton="accelerated")
    with pytest.raises(ParameterError, match="contact= selects the exudyn engine"):
        simulate(sc, engine="newmark", contact="connector")
    from mbs.cli import main
    assert main(["simulate", "--engine", "newmark", "--contact", "connector",
                 "--duration", "0.02"]) == 2
    assert "--contact applies to the exudyn engine only" in capsys.readouterr().err
