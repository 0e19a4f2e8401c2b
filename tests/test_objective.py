"""The environment's objective= and constraints= (envs.objective): parsing, refusal of bad keys,
normalisation, penalty, margins, the bound flag."""
import gymnasium as gym
import numpy as np
import pytest

import envs  # noqa: F401  (registers MotorSuspension-v0)
from envs.motor_suspension import DesignConditions, evaluate, make_objective
from envs.objective import Objective, key_unit
from mbs import ParameterError

SPECTRAL = DesignConditions(engine="spectral")


def test_limits_parse_as_ratios_or_absolute_values_with_units():
    obj = Objective.parse({"motor1_z_acc_rms": 1.0},
                          {"frame1_z_acc_rms": 1.1, "motor1_km1_force_del": "1.0x",
                           "motor1_km1_travel_rms": "0.5 mm", "motor1_km2_force_std": "2 kN",
                           "frame1_pitch_acc_rms": "3 rad/s2"})
    assert dict((k, (kind, v)) for k, kind, v in obj.constraints) == {
        "frame1_z_acc_rms": ("ratio", 1.1), "motor1_km1_force_del": ("ratio", 1.0),
        "motor1_km1_travel_rms": ("absolute", 5e-4), "motor1_km2_force_std": ("absolute", 2000.0),
        "frame1_pitch_acc_rms": ("absolute", 3.0)}
    assert key_unit("frame1_motor1_km1_z_acc_rms") == "m/s2"
    assert key_unit("motor1_km1_static_sag") == "m"


@pytest.mark.parametrize("constraints,fragment", [
    ({"motor1_km1_travel_rms": "5 kN"}, "not a unit of its quantity"),
    ({"motor1_km1_travel_rms": "five mm"}, "cannot read"),
    ({"motor1_km1_travel_rms": -1.0}, "positive"),
    ({"motor1_km1_travel_rms": None}, "must be a number"),
])
def test_bad_limits_are_refused(constraints, fragment):
    with pytest.raises(ParameterError, match=fragment):
        Objective.parse(None, constraints)


def test_unknown_keys_are_refused_at_construction_naming_the_valid_ones():
    with pytest.raises(ParameterError, match=r"unknown or undefined.*'frame1_acc'.*valid keys.*frame1_z_acc_rms"):
        gym.make("MotorSuspension-v0", engine="spectral", objective={"frame1_acc": 1.0})
    with pytest.raises(ParameterError, match=r"constraints.*motor1_km1_force_max"):
        # a maximum: not defined by the spectral engine
        gym.make("MotorSuspension-v0", engine="spectral", constraints={"motor1_km1_force_max": 1.0})
    with pytest.raises(ParameterError, match=r"motor1_km1_force_del"):
        # the lumped motor's hangers do not deform: no DEL (time-domain key list, no simulation)
        gym.make("MotorSuspension-v0", engine="newmark", motor="lumped",
                 objective={"motor1_km1_force_del": 1.0})
    with pytest.raises(ParameterError, match="objective= or weights="):
        gym.make("MotorSuspension-v0", engine="spectral", weights=(1, 1, 1), objective={"motor1_z_acc_rms": 1})
    with pytest.raises(ParameterError, match="weight of 'motor1_z_acc_rms'"):
        make_objective({"motor1_z_acc_rms": -1.0})


def test_default_objective_is_the_papers_and_table1_scores_the_sum_of_weights():
    ev = evaluate(SPECTRAL.base_design(), conditions=SPECTRAL)
    assert ev.objective == pytest.approx(3.0, rel=1e-12)
    weighted = evaluate(SPECTRAL.base_design(), conditions=SPECTRAL, objective={"frame1_z_acc_rms": 2.0, "motor1_km1_force_del": 0.5},
                        constraints={"frame1_z_acc_rms": 1.0})
    assert weighted.objective == pytest.approx(2.5, rel=1e-12)
    assert weighted.penalty == 0.0 and weighted.feasible          # on the limit: margin 0
    assert weighted.constraints["frame1_z_acc_rms"]["margin"] == pytest.approx(0.0, abs=1e-12)


def test_penalty_margins_terms_and_bound_flag_in_info():
    """A stiff design (action +1 on Km1, the box's upper bound) against a frame limit of 1.1x
    Table 1 and an absolute travel limit: info names each term, each margin, the penalty and the
    bound; the reward is -(objective + penalty)."""
    env = gym.make("MotorSuspension-v0", engine="spectral",
                   objective={"motor1_z_acc_rms": 1.0, "motor1_km1_force_del": 1.0},
                   constraints={"frame1_z_acc_rms": 1.1, "motor1_km1_travel_rms": "0.1 mm"},
                   constraint_penalty=10.0)
    env.reset(seed=0)
    _, reward, _, _, info = env.step(np.array([1.0, 0.0, 0.0, 0.0], dtype=np.float32))
    assert info["on_bound"] == {"Km1": "upper"}
    terms = info["objective_terms"]
    assert set(terms) == {"motor1_z_acc_rms", "motor1_km1_force_del"}
    for key, t in terms.items():
        assert t["normalised"] == pytest.approx(info["metrics"][key] / info["baseline"][key])
    cons = info["constraints"]
    frame = cons["frame1_z_acc_rms"]
    assert frame["limit"] == pytest.approx(1.1 * info["baseline"]["frame1_z_acc_rms"])
    assert frame["margin"] == pytest.approx((frame["limit"] - frame["value"]) / frame["limit"])
    travel = cons["motor1_km1_travel_rms"]
    assert travel["limit"] == pytest.approx(1e-4) and travel["unit"] == "m"
    violation = sum(max(0.0, c["value"] / c["limit"] - 1) for c in cons.values())
    assert info["penalty"] == pytest.approx(10.0 * violation)
    assert info["feasible"] == (violation == 0.0)
    assert reward == pytest.approx(-(info["objective"] + info["penalty"]))
    assert frame["value"] > frame["limit"] and not info["feasible"]     # the stiff mount shakes the frame
    _, _, _, _, inner = env.step(np.zeros(4, dtype=np.float32))
    assert inner["on_bound"] == {}


def test_fast_spectral_path_gives_the_same_numbers():
    """all_metrics=False computes only the keys asked for, with the same values."""
    design = {"Km1": 3e6, "Km2": 4e5, "Cm1": 500.0, "Cm2": 2e3}
    kw = dict(conditions=SPECTRAL, objective={"motor1_pitch_acc_rms": 1.0, "motor2_km2_force_del_m3": 1.0,
                                              "frame2_motor3_km1_z_acc_rms": 1.0},
              constraints={"motor1_km2_static_sag": "2 mm"})
    full, fast = evaluate(design, all_metrics=True, **kw), evaluate(design, **kw)   # fast: the default
    assert fast.objective == pytest.approx(full.objective, rel=1e-9)
    assert fast.constraints["motor1_km2_static_sag"]["value"] == pytest.approx(
        full.constraints["motor1_km2_static_sag"]["value"], rel=1e-12)
    assert set(fast.metrics) < set(full.metrics)
