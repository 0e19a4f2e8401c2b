"""Inputs a run would ignore are refused with one line naming them (issue 27, item 2): on the
command line (exit 2), in the Scenario that the sweep and the environment build."""
import pytest

from mbs import ParameterError, Scenario
from mbs.cli import main

CLI = [
    (["--track", "ballasted", "--slab-base", "elastic"], "--slab-base"),
    (["--track", "ballasted", "--slab-base", "rigid"], "--slab-base"),
    (["--track", "rigid", "--slab-modes", "4"], "--slab-modes"),
    (["--track", "rigid", "--sleepers", "40"], "--sleepers"),
    (["--track", "rigid", "--modes", "30"], "--modes"),
    (["--track", "rigid", "--rail", "timoshenko"], "--rail"),
    (["--profile", "p.csv", "--seed", "3"], "--seed"),
    (["--profile-start", "5"], "--profile-start"),
    (["--irregularity", "none", "--wavelengths", "1", "50"], "--wavelengths"),
    (["--irregularity", "none", "--irregularity-scale", "2"], "--irregularity-scale"),
]


@pytest.mark.parametrize("argv,option", CLI, ids=[c[1] for c in CLI])
def test_command_line_refuses_ignored_options(argv, option, capsys):
    assert main(["simulate", "--engine", "newmark", "--duration", "0.01", *argv]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and option in err[0] and "leave it out" in err[0]


SCENARIO = [
    (dict(track="ballasted", slab_modes=4), "slab_modes"),
    (dict(track="rigid", slab_base="elastic"), "slab_base"),
    (dict(track="rigid", n_sleepers=40), "n_sleepers"),
    (dict(track="rigid", n_modes=30), "n_modes"),
    (dict(track="rigid", rail="timoshenko"), "rail"),
    (dict(profile_start=5.0), "profile_start"),
    (dict(irregularity="none", wavelengths=(1.0, 50.0)), "wavelengths"),
    (dict(irregularity="none", irregularity_scale=2.0), "irregularity_scale"),
]


@pytest.mark.parametrize("kw,name", SCENARIO, ids=[c[1] for c in SCENARIO])
def test_scenario_refuses_ignored_inputs(kw, name):
    with pytest.raises(ParameterError, match=rf"^{name}: .*leave it out"):
        Scenario(**kw)


def test_seed_with_a_measured_profile_is_refused(tmp_path):
    f = tmp_path / "p.csv"
    f.write_text("x,z\n" + "".join(f"{0.25 * i},0.0\n" for i in range(4000)))
    Scenario(profile=str(f))
    with pytest.raises(ParameterError, match="^seed: "):
        Scenario(profile=str(f), seed=2)


def test_what_is_used_still_runs():
    Scenario(track="slab", slab_base="elastic", slab_modes=120)
    Scenario(track="rigid")
    Scenario(irregularity="none")
    sc = Scenario(irregularity="cn-hsr")
    assert sc.replace(irregularity="none").wavelengths == sc.replace(irregularity="none").wavelengths


def test_environment_refuses_a_scale_without_a_random_profile():
    from envs import DesignConditions
    with pytest.raises(ParameterError, match="^irregularity_scale: "):
        DesignConditions(irregularity="none", irregularity_scale=2.0).base_scenario(seed=0)
