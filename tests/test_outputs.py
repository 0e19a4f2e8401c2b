"""The output catalogue (mbs.analysis.outputs): every key an engine reports is declared once,
with its unit; the units reach the objective and the JSON; a metric added through the catalogue
reaches the Result, the summary, the JSON units and an objective."""
import json
import warnings

import numpy as np
import pytest

from envs.objective import Objective, available_keys
from mbs import ParameterError, Scenario, simulate
from mbs.analysis import outputs
from mbs.engines.spectral.linear import output_rows
from mbs.physics.parameters import Parameters
from mbs.physics.vehicle import coords

CONFIGS = [dict(), dict(motor="lumped"), dict(motor="isolated"), dict(motor_rotor="separate"),
           dict(carbody="flexible", carbody_modes=2)]


@pytest.fixture(scope="module")
def runs():
    out = {}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for i, kw in enumerate(CONFIGS):
            out[("spectral", i)] = simulate(Scenario(**kw), engine="spectral", progress=False)
            out[("time", i)] = simulate(Scenario(duration=0.2, **kw), engine="newmark",
                                        progress=False)
    return out


def test_the_rotor_keys_have_their_units_in_an_objective():
    obj = Objective.parse(None, {"motor1_eccentricity_outer_max": "0.3 mm",
                                 "motor1_bearing_P_eq": "5 kN"})
    assert dict((k, v) for k, _, v in obj.constraints) == {
        "motor1_eccentricity_outer_max": pytest.approx(3e-4), "motor1_bearing_P_eq": 5000.0}
    with pytest.raises(ParameterError, match="not a unit of its quantity"):
        Objective.parse(None, {"motor1_bearing_P_eq": "5 mm"})
    with pytest.raises(ParameterError, match="not a unit of its quantity"):
        Objective.parse(None, {"motor1_eccentricity_outer_max": "0.3 kN"})
    with pytest.raises(ParameterError, match="unknown output key"):
        Objective.parse(None, {"motor1_nonsense_max": "1 mm"})


@pytest.mark.parametrize("key,unit", [
    ("motor1_z_acc_rms", "m/s2"), ("motor3_pitch_acc_max", "rad/s2"), ("wheel2_force_std", "N"),
    ("carbody_bogie2_sperling_z", "-"), ("carbody_iso2631_z", "m/s2"),
    ("frame2_motor4_km2_z_acc_rms", "m/s2"), ("motor1_km1_static_sag", "m"),
    ("motor2_km1_force_del_m3", "N"), ("motor4_air_gap_min", "m"), ("rotor1_z_acc_rms", "m/s2"),
    ("carbody_bending2_vel", "m/s"), ("motor1_pitch_disp", "rad"), ("t", "s"),
    ("motor1_eccentricity_inner", "m"), ("wheel1_contact_loss_probability", "-")])
def test_units_of_keys(key, unit):
    assert outputs.unit_of(key) == unit


def test_every_reported_key_is_declared_for_its_engine_kind_and_every_entry_is_reported(runs):
    seen = {outputs.TIME: set(), outputs.SPECTRAL: set()}
    for (kind, _), res in runs.items():
        keys = list(res.metrics())
        keys += res.signal_names() if kind == "time" else list(res.spectra)
        for key in keys:
            entry = outputs.lookup(key)
            assert entry is not None, f"{key} ({kind}) is not in the catalogue"
            if entry.kind == "metric":
                assert kind in entry.engines, f"{key}: the catalogue says {sorted(entry.engines)}"
            seen[kind].add(entry.pattern)
    for entry in outputs.METRICS:
        for kind in entry.engines:
            assert entry.pattern in seen[kind], f"{entry.pattern} is declared for {kind}, never given"


def test_the_spectral_rows_are_the_catalogue_subset_of_the_linear_signals():
    p = Parameters()
    for full in (coords(), coords(2), coords(0, "separate")):
        rows = output_rows(p, full)
        linear = outputs.linear_signals(p, full)
        assert set(rows) == {n for n in linear if outputs.is_spectral_signal(n)}
        for name, (w, order) in rows.items():
            assert order == linear[name][1] and np.array_equal(w, linear[name][0])


def test_the_json_gives_every_metric_its_unit(runs, tmp_path):
    for kind in ("time", "spectral"):
        path = tmp_path / f"{kind}.json"
        runs[(kind, 3)].to_json(path)
        data = json.loads(path.read_text())
        assert set(data["units"]) == set(data["metrics"])
        assert data["units"]["motor1_z_acc_rms"] == "m/s2"


@pytest.fixture
def peak_to_peak():
    def compute(res):
        return {f"motor{i}_z_acc_p2p": float(np.ptp(res.signal(f"motor{i}_z_acc")[res.window]))
                for i in range(1, 5)}
    metric = outputs.register_metric(outputs.Metric(
        "motor{i}_z_acc_p2p", "m/s2", "vertical acceleration", "motor",
        "peak-to-peak over the statistics window", outputs.TIME_ONLY, compute=compute,
        summary=("motor health", "vertical acc peak-to-peak", "m/s2")))
    yield metric
    outputs.unregister_metric(metric.pattern)


def test_a_metric_added_through_the_catalogue_reaches_result_summary_json_and_objective(peak_to_peak, tmp_path):
    sc = Scenario(duration=0.2)
    res = simulate(sc, engine="newmark", progress=False)
    m = res.metrics()
    acc = res.signal("motor2_z_acc")[res.window]
    assert m["motor2_z_acc_p2p"] == pytest.approx(acc.max() - acc.min())
    line = next(l for l in res.summary().splitlines() if "peak-to-peak" in l)
    assert line.split()[-4:] == [f"{m[f'motor{i}_z_acc_p2p']:.4g}" for i in range(1, 5)]
    res.to_json(tmp_path / "r.json")
    assert json.loads((tmp_path / "r.json").read_text())["units"]["motor3_z_acc_p2p"] == "m/s2"
    from envs.motor_suspension import DesignConditions
    keys = available_keys(DesignConditions(engine="newmark", duration=0.2))
    obj = Objective.parse({"motor1_z_acc_p2p": 1.0}, {"motor2_z_acc_p2p": "30 m/s2"},
                          valid_keys=keys)
    assert obj.constraints == (("motor2_z_acc_p2p", "absolute", 30.0),)
    with pytest.raises(ParameterError, match="not a unit"):
        Objective.parse(None, {"motor2_z_acc_p2p": "3 mm"})


def test_a_metric_already_declared_or_without_compute_is_refused():
    with pytest.raises(ParameterError, match="already declared"):
        outputs.register_metric(outputs.Metric("motor{i}_z_acc_rms", "m/s2", "a", "motor", "x",
                                               compute=lambda r: {}))
    with pytest.raises(ParameterError, match="needs compute"):
        outputs.register_metric(outputs.Metric("motor{i}_new", "m/s2", "a", "motor", "x"))
