"""Mount technologies as design spaces (mbs.physics.mounts) in the env and envs.evaluate: the
elastomer design is its equivalent viscous design, loss factors are refused outside (0, 1], the
hydraulic damper's cost and limit, the rubber-damped baseline, check_env per design space."""
import math

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import envs  # noqa: F401  (registers MotorSuspension-v0)
from envs import base_design
from envs.motor_suspension import DesignConditions, MotorSuspensionEnv, evaluate
from mbs import Parameters, ParameterError
from mbs.physics import mounts

P = Parameters()


def spectral(**kw):
    return DesignConditions(engine="spectral", **kw)


@pytest.mark.parametrize("mount,k", [("viscous", 4), ("elastomer", 4), ("hydraulic", 6)])
def test_check_env_passes_in_every_design_space(mount, k):
    env = gym.make("MotorSuspension-v0", engine="spectral", mount=mount).unwrapped
    check_env(env, skip_render_check=True)
    assert env.action_space.shape == (k,)
    assert env.actions == mounts.VARIABLES[mount]


def test_elastomer_design_equals_its_equivalent_viscous_design():
    """The done-when test: Cm = eta K / omega_ref, omega_ref computed here from its definition
    (the motor's pitch on its mounts, frame held), gives the same objective."""
    d = {"Km1": 6.0e5, "Km2": 4.5e5, "eta1": 0.25, "eta2": 0.15}
    w = math.sqrt((d["Km1"] * P.L1 ** 2 + d["Km2"] * P.L2 ** 2) / P.Jm)
    assert 2 * math.pi * 3 < w < 2 * math.pi * 60
    viscous = {"Km1": d["Km1"], "Km2": d["Km2"], "Cm1": 0.25 * d["Km1"] / w, "Cm2": 0.15 * d["Km2"] / w}
    e = evaluate(d, conditions=spectral(mount="elastomer"))
    v = evaluate(viscous, conditions=spectral())
    assert e.objective == pytest.approx(v.objective, rel=1e-10)
    assert e.sigmas == pytest.approx(v.sigmas, rel=1e-10)
    assert e.inputs["params"]["Cm1"] == pytest.approx(viscous["Cm1"], rel=1e-12)
    assert e.inputs["params"]["Cm2"] == pytest.approx(viscous["Cm2"], rel=1e-12)
    assert e.inputs["mount"]["reference_hz"] == pytest.approx(w / (2 * math.pi), rel=1e-12)
    # a fixed reference frequency and the bounce reference likewise
    e20 = evaluate(d, conditions=spectral(mount="elastomer", mount_reference=20.0))
    w20 = 2 * math.pi * 20.0
    v20 = evaluate({**viscous, "Cm1": 0.25 * d["Km1"] / w20, "Cm2": 0.15 * d["Km2"] / w20},
                   conditions=spectral())
    assert e20.objective == pytest.approx(v20.objective, rel=1e-10)
    assert e20.objective != pytest.approx(e.objective, rel=1e-3)     # the reference matters
    wb = math.sqrt((d["Km1"] + d["Km2"]) / P.Mm)
    eb = evaluate(d, conditions=spectral(mount="elastomer", mount_reference="bounce"))
    assert eb.inputs["params"]["Cm1"] == pytest.approx(0.25 * d["Km1"] / wb, rel=1e-12)


def test_hydraulic_adds_its_damper_and_its_cost_and_limit():
    d = {"Km1": 6.0e5, "Km2": 4.5e5, "eta1": 0.1, "eta2": 0.1, "Ch1": 5e3, "Ch2": 3e3}
    h = evaluate(d, conditions=spectral(mount="hydraulic"))
    el = evaluate({k: d[k] for k in ("Km1", "Km2", "eta1", "eta2")}, conditions=spectral(mount="elastomer"))
    assert h.inputs["params"]["Cm1"] == pytest.approx(el.inputs["params"]["Cm1"] + 5e3, rel=1e-12)
    v = evaluate({"Km1": d["Km1"], "Km2": d["Km2"], "Cm1": h.inputs["params"]["Cm1"],
                  "Cm2": h.inputs["params"]["Cm2"]}, conditions=spectral())
    assert h.objective == pytest.approx(v.objective, rel=1e-10) and h.cost == 0.0
    priced = evaluate(d, conditions=spectral(mount="hydraulic", damper_cost=0.02, damper_limit=4e3))
    assert priced.cost == pytest.approx(0.02 * 8.0)
    assert priced.objective == pytest.approx(h.objective, rel=1e-12)
    assert priced.constraints["damper_Ch1"]["satisfied"] is False
    assert priced.constraints["damper_Ch2"]["satisfied"] is True
    assert priced.penalty == pytest.approx(10.0 * (5e3 / 4e3 - 1.0))
    assert priced.total == pytest.approx(priced.objective + priced.penalty + priced.cost)
    assert not priced.feasible


@pytest.mark.parametrize("eta", [0.0, -0.1, 1.2, math.nan])
def test_loss_factors_outside_0_1_are_refused(eta):
    with pytest.raises(ParameterError, match=r"eta2.*\(0, 1\]"):
        evaluate({"Km1": P.Km1, "Km2": P.Km2, "eta1": 0.1, "eta2": eta}, conditions=spectral(mount="elastomer"))
    with pytest.raises(ParameterError, match=r"eta1.*\(0, 1\]"):
        MotorSuspensionEnv(engine="spectral", mount="elastomer", bounds={"eta1": (0.05, 1.5)})


@pytest.mark.parametrize("kw,design,fragment", [
    ({"mount": "elastomer"}, {"Km1": 1e6, "Cm1": 500.0}, "follow from the loss factors"),
    ({"mount": "elastomer"}, {"Ch1": 500.0}, "belong to mount='hydraulic'"),
    ({}, {"eta1": 0.1}, "not of mount='viscous'"),
    ({"mount": "hydraulic"}, {"Km1": 1e6, "Km2": 1e6, "eta1": 0.1, "eta2": 0.1, "Ch1": -1.0, "Ch2": 0.0},
     "Ch1.*>= 0"),
])
def test_designs_outside_their_space_are_refused(kw, design, fragment):
    with pytest.raises(ParameterError, match=fragment):
        evaluate(design, conditions=spectral(**kw))


@pytest.mark.parametrize("kw,fragment", [
    ({"mount": "rubber"}, "mount must be one of"),
    ({"mount": "elastomer", "mount_reference": 2.0}, r"mount_reference.*\[3, 60\]"),
    ({"mount": "elastomer", "mount_reference": "roll"}, "mount_reference"),
    ({"mount": "elastomer", "damper_cost": 1.0}, "apply to mount='hydraulic'"),
    ({"mount": "hydraulic", "damper_limit": -5.0}, "damper_limit"),
])
def test_bad_design_space_settings_are_refused(kw, fragment):
    with pytest.raises(ParameterError, match=fragment):
        DesignConditions(engine="spectral", **kw)
    with pytest.raises(ParameterError, match=fragment):
        MotorSuspensionEnv(engine="spectral", **kw)


def test_env_info_and_on_bound_use_the_design_spaces_variables():
    env = MotorSuspensionEnv(engine="spectral", mount="elastomer")
    env.reset(seed=0)
    _, r, *_, info = env.step(np.array([0.0, 0.0, -1.0, 1.0], dtype=np.float32))
    assert set(info["design"]) == {"Km1", "Km2", "eta1", "eta2"}
    assert info["design"]["eta1"] == pytest.approx(0.05) and info["design"]["eta2"] == pytest.approx(0.3)
    assert info["on_bound"] == {"eta1": "lower", "eta2": "upper"}
    assert info["params"]["Cm1"] == pytest.approx(info["mount"]["Cm1"])
    ev = evaluate(info["design"], conditions=env.conditions)
    assert r == pytest.approx(-ev.total)
    with pytest.raises(ParameterError, match="actions of mount='elastomer'"):
        MotorSuspensionEnv(engine="spectral", mount="elastomer", actions=("Km1", "Cm1"))


def test_both_baselines():
    """Table 1 scores the sum of the weights; the rubber-damped Table 1 (eta = 0.1) is an
    elastomer design, lies between Table 1 and the damped optima, and scores a gain of 0
    against itself."""
    t1 = evaluate(base_design(spectral()), conditions=spectral())
    assert t1.references["table1"] == pytest.approx(3.0) and t1.objective == pytest.approx(3.0)
    rub = evaluate(mounts.rubber_baseline(P), conditions=spectral(mount="elastomer"))
    assert rub.gains["rubber"] == pytest.approx(0.0, abs=1e-12)
    assert rub.references["rubber"] == pytest.approx(t1.references["rubber"], rel=1e-12)
    assert 2.0 < rub.objective < 3.0          # rubber damping alone gains over Table 1's 100 N s/m


def test_a_reference_outside_3_60_hz_is_clamped_and_flagged():
    ev = evaluate({"Km1": 1e8, "Km2": 1e8, "eta1": 0.1, "eta2": 0.1}, conditions=spectral(mount="elastomer"))
    assert ev.inputs["mount"]["reference_clamped"] and ev.inputs["mount"]["reference_hz"] == 60.0
    assert any("reference frequency" in w for w in ev.warnings)


# --- a design lacks none of its space's variables: nothing is filled in silently ---------------
@pytest.mark.parametrize("mount,design,missing", [
    ("viscous", {}, "Km1, Km2, Cm1, Cm2"),
    ("viscous", {"Km1": 1e6, "Km2": 1e6, "Cm1": 300.0}, "Cm2"),
    ("elastomer", {"Km1": 1e6, "Km2": 1e6, "eta1": 0.2}, "eta2"),
    ("hydraulic", {"Km1": 1e6, "Km2": 1e6, "eta1": 0.2, "eta2": 0.2, "Ch1": 500.0}, "Ch2"),
])
def test_a_design_that_lacks_a_variable_of_its_space_is_refused(mount, design, missing):
    fragment = rf"lacks {missing} of mount='{mount}'.*base_design"
    with pytest.raises(ParameterError, match=fragment):
        evaluate(design, conditions=spectral(mount=mount))
    with pytest.raises(ParameterError, match=fragment):
        mounts.to_parameters(mount, design, P)
    with pytest.raises(ParameterError, match=fragment):
        spectral(mount=mount).scenario(design, 0)


def test_the_base_design_is_asked_for_by_name_in_every_space():
    """base_design gives every variable: the base vehicle's Km, Cm; eta 0.1; no damper. The
    viscous one is Table 1 (objective = the sum of the weights), the elastomer one the
    rubber-damped baseline, the hydraulic one the same with Ch = 0."""
    p = P.replace(Km1=7e5)                     # a base vehicle that is not Table 1
    assert mounts.base_design("viscous", p) == {"Km1": 7e5, "Km2": P.Km2, "Cm1": P.Cm1, "Cm2": P.Cm2}
    assert mounts.base_design("elastomer", p) == {"Km1": 7e5, "Km2": P.Km2, "eta1": 0.1, "eta2": 0.1}
    assert mounts.base_design("hydraulic", p) == {"Km1": 7e5, "Km2": P.Km2, "eta1": 0.1, "eta2": 0.1,
                                                  "Ch1": 0.0, "Ch2": 0.0}
    cond = spectral(params=(("Km1", 7e5),))
    assert base_design(cond) == mounts.base_design("viscous", p) == cond.base_design()
    assert evaluate(base_design(cond), conditions=cond).objective == pytest.approx(3.0, rel=1e-12)
    el = evaluate(base_design(spectral(mount="elastomer")), conditions=spectral(mount="elastomer"))
    hy = evaluate(base_design(spectral(mount="hydraulic")), conditions=spectral(mount="hydraulic"))
    assert el.gains["rubber"] == pytest.approx(0.0, abs=1e-12)
    assert hy.objective == pytest.approx(el.objective, rel=1e-12)
    with pytest.raises(ParameterError, match="mount must be one of"):
        mounts.base_design("rubber", P)


@pytest.mark.parametrize("mount,actions,fixed", [
    ("elastomer", ("Km1",), {"Km2": P.Km2, "eta1": 0.1, "eta2": 0.1}),
    ("viscous", ("Kpz",), {"Km1": P.Km1, "Km2": P.Km2, "Cm1": P.Cm1, "Cm2": P.Cm2}),
])
def test_env_with_an_action_subset_holds_the_base_design_and_says_so(mount, actions, fixed):
    env = MotorSuspensionEnv(engine="spectral", mount=mount, actions=actions,
                             bounds={"Kpz": (1e5, 1e7)})
    assert env.fixed == pytest.approx(fixed)
    env.reset(seed=0)
    _, r, *_, info = env.step(np.array([0.5], dtype=np.float32))
    assert info["fixed"] == pytest.approx(fixed)
    assert set(info["design"]) == set(actions) | set(mounts.VARIABLES[mount])
    assert r == pytest.approx(-evaluate(info["design"], conditions=env.conditions).total, rel=1e-12)


def test_mount_defaults_are_stated_where_the_command_line_uses_them(capsys):
    p, record = mounts.apply("hydraulic", P, {"eta1": 0.2, "Ch2": 400.0})
    assert record["defaults"] == {"eta2": 0.1, "Ch1": 0.0}
    assert "defaults" not in mounts.apply("elastomer", P, {"eta1": 0.2, "eta2": 0.3})[1]
    from mbs.cli import main
    assert main(["simulate", "--engine", "spectral", "--quiet", "--mount", "elastomer",
                 "--mount-set", "eta1=0.2"]) == 0
    out = capsys.readouterr().out
    assert "not given by --mount-set, so the base design's eta2 0.1" in out


def test_the_sweep_states_the_mount_defaults_it_holds(tmp_path, capsys):
    from studies.sweep import main
    assert main(["--param", "eta1", "--values", "0.1", "0.3", "--mount", "hydraulic",
                 "--mount-set", "Ch1=300", "--engine", "spectral", "--workers", "1",
                 "--store", str(tmp_path / "m.jsonl")]) == 0
    err = capsys.readouterr().err
    assert "base design's eta2 0.1, Ch2 0 in every case" in err and "eta1 0.1" not in err
