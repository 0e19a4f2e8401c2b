"""Sweeps run on a Dask LocalCluster and resume after being killed without redoing cases."""
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

from studies.sweep import case_key, load_store, one_at_a_time, run_sweep

ROOT = Path(__file__).resolve().parents[1]


def test_sweep_on_local_dask_cluster(tmp_path):
    base = {"speed_kmh": 250.0, "duration": 0.2, "track": "rigid", "seed": 1}
    cases = one_at_a_time(base, "Km1", [5e5, 2e6, 8e6])
    recs = run_sweep(cases, tmp_path / "s.jsonl", workers=2, dask="local", progress=False)
    assert [r["case"]["params"]["Km1"] for r in recs] == [5e5, 2e6, 8e6]
    assert all("metrics" in r for r in recs)
    assert len(set(r["metrics"]["motor1_z_acc_rms"] for r in recs)) == 3
    # the same cases again: nothing runs, same records
    again = run_sweep(cases, tmp_path / "s.jsonl", workers=2, dask="local", progress=False)
    assert again == recs
    assert len((tmp_path / "s.jsonl").read_text().splitlines()) == 3


def test_killed_sweep_resumes_without_redoing(tmp_path):
    store = tmp_path / "kill.jsonl"
    values = [2e5 * 1.6**i for i in range(8)]
    cmd = [sys.executable, "-m", "studies.sweep", "--param", "Km1", "--values", *map(str, values),
           "--store", str(store), "--duration", "20", "--workers", "1"]
    proc = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)
    deadline = time.time() + 240
    while time.time() < deadline and len(load_store(store)) < 2:
        time.sleep(0.2)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    before = load_store(store)
    assert 2 <= len(before) < len(values), "the sweep should have been killed part-way"
    base = {"speed_kmh": 250.0, "duration": 20.0, "seed": 0, "engine": "newmark"}
    cases = one_at_a_time(base, "Km1", values)
    assert set(before) <= {case_key(c) for c in cases}
    recs = run_sweep(cases, store, workers=1, progress=False)
    lines = [json.loads(l) for l in store.read_text().splitlines() if l.strip().endswith("}")]
    keys = [l["key"] for l in lines]
    assert len(keys) == len(set(keys)) == len(values)  # each case stored once: none redone
    for k, rec in before.items():                      # finished cases kept as they were
        assert next(r for r in recs if r["key"] == k) == rec


def test_failed_cases_are_retried_and_the_failure_kept(tmp_path):
    store = tmp_path / "fail.jsonl"
    bad = {"speed_kmh": 250.0, "duration": 0.1, "engine": "nonexistent", "params": {"Km1": 1e6}}
    first = run_sweep([bad], store, workers=1, progress=False)
    assert "error" in first[0]
    again = run_sweep([bad], store, workers=1, progress=False)
    assert "error" in again[0]
    assert len(store.read_text().splitlines()) == 2     # retried; the first failure stays on record


def test_sweep_cli_checks_cases_and_exits_nonzero(tmp_path):
    for argv, fragment in ((["--param", "Foo", "--values", "1"], "Foo"),
                           (["--param", "Km1", "--values", "nan"], "finite"),
                           (["--param", "Km1", "--values", "1e6", "--engine", "foo"], "engine")):
        r = subprocess.run([sys.executable, "-m", "studies.sweep", *argv, "--store",
                            str(tmp_path / "s.jsonl")], cwd=ROOT, capture_output=True, text=True)
        assert r.returncode != 0 and fragment in r.stderr and "Traceback" not in r.stderr
    assert not (tmp_path / "s.jsonl").exists()          # nothing ran
    r = subprocess.run([sys.executable, "-m", "studies.sweep", "--param", "Km1", "--values", "1e6",
                        "--store", str(tmp_path / "ok.jsonl"), "--duration", "0.1", "--workers", "1"],
                       cwd=ROOT, capture_output=True, text=True)
    assert r.returncode == 0 and "motor1_z_acc_rms" in r.stdout.splitlines()[0]


def test_grid_cases_and_scenario_options():
    from studies.sweep import base_case, _parser, grid
    import pytest
    from mbs import ParameterError
    # one axis: the same cases (and keys) as one_at_a_time, so old stores resume
    base = {"speed_kmh": 250.0, "duration": 5.0, "seed": 0, "engine": "newmark"}
    assert grid(base, [("Km1", [1e6, 2e6])]) == one_at_a_time(base, "Km1", [1e6, 2e6])
    args = _parser().parse_args(["--param", "Km1", "--values", "1e6", "4e6", "--param", "speed_kmh",
                                 "--values", "200", "300", "--set", "Mm=600", "--motor", "lumped",
                                 "--irregularity", "german-high", "--discard", "0.5",
                                 "--engine", "spectral", "--store", "x.jsonl"])
    cases = grid(base_case(args), list(zip(args.param, args.values)))
    assert [(c["params"]["Km1"], c["speed_kmh"]) for c in cases] == \
        [(1e6, 200.0), (1e6, 300.0), (4e6, 200.0), (4e6, 300.0)]
    assert all(c["params"]["Mm"] == 600.0 and c["motor"] == "lumped" and c["discard"] == 0.5
               and c["irregularity"] == "german-high" and c["engine"] == "spectral" for c in cases)
    with pytest.raises(ParameterError, match="Foo"):
        grid(base, [("Foo", [1.0])])
    with pytest.raises(ParameterError, match="once"):
        grid(base, [("Km1", [1.0]), ("Km1", [2.0])])


def test_grid_cli_runs_and_refuses_unpaired_values(tmp_path):
    r = subprocess.run([sys.executable, "-m", "studies.sweep", "--param", "Km1", "--values", "1e6", "3e6",
                        "--param", "seed", "--values", "0", "1", "--track", "rigid", "--set", "Cm2=300",
                        "--store", str(tmp_path / "g.jsonl"), "--duration", "0.1", "--workers", "1"],
                       cwd=ROOT, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    rows = r.stdout.splitlines()
    assert rows[0].split()[:2] == ["Km1", "seed"] and len(rows) == 5
    recs = load_store(tmp_path / "g.jsonl")
    assert len(recs) == 4 and all(rec["case"]["track"] == "rigid" and
                                  rec["case"]["params"]["Cm2"] == 300.0 for rec in recs.values())
    for argv, fragment in ((["--param", "Km1", "--values", "1e6", "--param", "Km2"], "--values"),
                           (["--param", "Km1", "--values", "1e6", "--carbody-modes", "3"], "flexible"),
                           (["--param", "Km1", "--values", "1e6", "--set", "Km2=abc"], "--set")):
        r = subprocess.run([sys.executable, "-m", "studies.sweep", *argv, "--store",
                            str(tmp_path / "bad.jsonl")], cwd=ROOT, capture_output=True, text=True)
        assert r.returncode != 0 and fragment in r.stderr and "Traceback" not in r.stderr


def test_bad_sweep_values_exit_2_and_big_grids_or_fractional_integers_are_refused(tmp_path, capsys):
    import pytest
    from mbs import ParameterError
    from studies.sweep import grid, main
    base = {"speed_kmh": 250.0, "duration": 0.1, "seed": 0, "engine": "newmark"}
    for axes, fragment in (([("seed", [0, 1.7])], "seed: the values must be integers, got 1.7"),
                           ([("n_sleepers", [60.9])], "n_sleepers: the values must be integers"),
                           ([("Km1", list(range(200))), ("Km2", list(range(200))),
                             ("Cm1", list(range(200)))], "8,000,000 cases")):
        with pytest.raises(ParameterError, match=fragment):
            grid(base, axes)
    assert [c["seed"] for c in grid(base, [("seed", [0.0, 2.0])])] == [0, 2]
    for argv, fragment in ((["--param", "seed", "--values", "1.7"], "integers"),
                           (["--param", "Km1", "--values", "nan"], "finite"),
                           (["--param", "Foo", "--values", "1"], "Foo"),
                           (["--param", "Km1", "--values", "1e6", "--set", "Km2=abc"], "--set"),
                           (["--param", "Km1", "--values", "1e6", "--carbody-modes", "3"], "flexible")):
        assert main([*argv, "--store", str(tmp_path / "s.jsonl"), "--duration", "0.1"]) == 2, argv
        err = capsys.readouterr().err                # in-process: an exception fails the test
        assert fragment in err and len(err.strip().splitlines()) == 1, (argv, err)
    assert not (tmp_path / "s.jsonl").exists()


def test_sweep_takes_presets_files_and_profiles_as_simulate_does(tmp_path, capsys):
    """--preset, --params and --profile (issue 27, item 9): each stored case holds the vehicle
    they give in full and the profile's path; what a run would ignore is refused."""
    from studies.sweep import main
    mine = tmp_path / "mine.toml"
    mine.write_text("Km2 = 3e6\n")
    prof = tmp_path / "p.csv"
    prof.write_text("x,z\n" + "".join(f"{-30 + 0.25 * i},{1e-3 * ((i % 40) - 20) / 20}\n"
                                      for i in range(2000)))
    store = tmp_path / "s.jsonl"
    assert main(["--param", "Km1", "--values", "1e6", "2e6", "--store", str(store),
                 "--duration", "0.2", "--preset", "ice3-coach", "--params", str(mine),
                 "--profile", str(prof)]) == 0
    recs = list(load_store(store).values())
    assert len(recs) == 2 and all("metrics" in r for r in recs)
    for r in recs:
        case = r["case"]
        assert case["params"]["Km2"] == 3e6 and case["params"]["Mc"] == 47800.0 / 2
        assert case["profile"] == str(prof.resolve()) and "seed" not in case
    capsys.readouterr()
    assert main(["--param", "Km1", "--values", "1e6", "--store", str(tmp_path / "t.jsonl"),
                 "--profile", str(prof), "--seed", "3"]) == 2
    assert "--seed" in capsys.readouterr().err


def test_the_store_is_never_an_input_of_the_sweep(tmp_path, capsys):
    """--store naming a --params file (directly or through a link) is refused before any case
    runs, and the file is left as it was."""
    import os
    from mbs.cli import main as cli_main
    from studies.sweep import main
    params = tmp_path / "p.toml"
    assert cli_main(["params", "--export", str(params)]) == 0
    before = params.read_bytes()
    os.symlink(params, tmp_path / "link.jsonl")
    for store in (params, tmp_path / "link.jsonl"):
        capsys.readouterr()
        assert main(["--param", "Km1", "--values", "1e6", "--engine", "spectral", "--params",
                     str(params), "--store", str(store)]) == 2
        assert "is the input --params" in capsys.readouterr().err
        assert params.read_bytes() == before
