"""Issue 39: no output replaces an input or a device, no input blocks, every zero is refused by
name, failed writes say so, the sweep store is tamper-evident, compare's table stays aligned.
All cheap: the command line in-process, the spectral engine, no time-domain runs."""
import json
import os

import numpy as np
import pytest

from mbs import ParameterError, Parameters, Scenario
from mbs.cli import main


def cli(capsys, *args):
    """(exit status, stdout, stderr) of ``mbs ARGS`` run in this process."""
    code = main([str(a) for a in args])
    out = capsys.readouterr()
    return code, out.out, out.err


@pytest.fixture
def profile(tmp_path, capsys):
    path = tmp_path / "irr.csv"
    assert cli(capsys, "irregularity", "--output", path, "--length", "300")[0] == 0
    return path


@pytest.fixture
def param_file(tmp_path, capsys):
    path = tmp_path / "p.json"
    path.write_text(json.dumps({"params": {"Km1": 2e6}}))
    return path


# --- 1. outputs never replace inputs -----------------------------------------------------------
def _names_of(path, tmp_path, how):
    """Another name of ``path``: itself, a symlink, a hard link, or through sub/../."""
    if how == "same":
        return path
    if how == "symlink":
        link = tmp_path / ("link" + path.suffix)
        link.symlink_to(path)
        return link
    if how == "hardlink":
        link = tmp_path / ("hard" + path.suffix)
        os.link(path, link)
        return link
    (tmp_path / "sub").mkdir(exist_ok=True)
    return tmp_path / "sub" / ".." / path.name


@pytest.mark.parametrize("how", ["same", "symlink", "hardlink", "dotdot"])
@pytest.mark.parametrize("option", ["--output", "--json"])
def test_simulate_output_that_is_the_profile_is_refused(tmp_path, capsys, profile, how, option):
    before = profile.read_bytes()
    code, out, err = cli(capsys, "simulate", "--engine", "spectral", "--profile", profile,
                         option, _names_of(profile, tmp_path, how))
    assert code == 2 and "is the input --profile" in err and "Traceback" not in err, err
    assert profile.read_bytes() == before and out == ""


@pytest.mark.parametrize("command", [("simulate", "--engine", "spectral"), ("modes",)])
def test_json_over_the_params_file_is_refused(capsys, param_file, command):
    before = param_file.read_bytes()
    code, out, err = cli(capsys, *command, "--params", param_file, "--json", param_file)
    assert code == 2 and "is the input --params" in err, err
    assert param_file.read_bytes() == before


def test_params_export_over_its_input_is_refused(tmp_path, capsys):
    src = tmp_path / "p.toml"
    assert cli(capsys, "params", "--export", src)[0] == 0
    before = src.read_bytes()
    code, _, err = cli(capsys, "params", "--params", src, "--export", src)
    assert code == 2 and "is the input --params" in err and src.read_bytes() == before


def test_compare_json_over_the_record_is_refused(tmp_path, capsys):
    rec = tmp_path / "rec.csv"
    t = np.arange(0, 2, 1e-3)
    np.savetxt(rec, np.column_stack([t, np.sin(50 * t)]), delimiter=",", header="t,acc",
               comments="")
    run = tmp_path / "run.npz"
    np.savez(run, t=t, motor1_z_acc=np.sin(50 * t))
    before = rec.read_bytes()
    for target, name in ((rec, "MEASURED"), (run, "RUN")):
        code, _, err = cli(capsys, "compare", rec, run, "--json", target)
        assert code == 2 and f"is the input {name}" in err, err
    assert rec.read_bytes() == before


def test_animate_output_over_its_run_is_refused(tmp_path, capsys):
    run = tmp_path / "run.gif"          # a name the --out check accepts
    run.write_bytes(b"not a run")
    code, _, err = cli(capsys, "animate", run, "--out", run)
    assert code == 2 and "is the input NPZ" in err and run.read_bytes() == b"not a run"


# --- 1. devices and FIFOs ----------------------------------------------------------------------
def test_json_to_dev_null_discards_and_keeps_the_device(capsys):
    code, _, err = cli(capsys, "simulate", "--engine", "spectral", "--quiet", "--json", os.devnull)
    import stat
    assert code == 0 and stat.S_ISCHR(os.stat(os.devnull).st_mode), err


def test_atomic_writer_writes_through_a_fifo_and_never_replaces_it(tmp_path):
    from mbs.util.fileio import atomic_path, atomic_write
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    reader = os.open(fifo, os.O_RDONLY | os.O_NONBLOCK)    # a reader (the content fits the pipe)
    try:
        with atomic_write(fifo, "w") as f:
            f.write("hello")
        assert os.read(reader, 100) == b"hello" and fifo.is_fifo()
    finally:
        os.close(reader)
    # nobody reads: refused at once (not blocked on), the FIFO left as it is
    with pytest.raises(OSError, match="nobody reads"):
        with atomic_path(fifo) as tmp:
            tmp.write_text("x")
    assert fifo.is_fifo()


def test_atomic_writer_refuses_a_socket(tmp_path):
    import socket
    from mbs.util.fileio import atomic_write
    path = tmp_path / "s"
    sock = socket.socket(socket.AF_UNIX)
    sock.bind(str(path))
    try:
        with pytest.raises(OSError, match="socket"):
            with atomic_write(path) as f:
                f.write(b"x")
        import stat
        assert stat.S_ISSOCK(os.stat(path).st_mode)
    finally:
        sock.close()


@pytest.mark.parametrize("option", ["--params", "--profile"])
def test_fifo_inputs_are_refused_not_waited_on(tmp_path, capsys, option):
    fifo = tmp_path / "in.csv"
    os.mkfifo(fifo)
    code, _, err = cli(capsys, "simulate", "--engine", "spectral", option, fifo)
    assert code == 2 and "FIFO" in err and option in err, err


def test_python_api_refuses_a_fifo_profile(tmp_path):
    fifo = tmp_path / "in.csv"
    os.mkfifo(fifo)
    with pytest.raises(ParameterError, match="FIFO"):
        Scenario(profile=str(fifo))


# --- 2. every zero refused by name ------------------------------------------------------------
@pytest.mark.parametrize("sets,name", [(("Km1=0",), "Km1"), (("Km2=0",), "Km2"),
                                       (("Kpz=0",), "Kpz")])
@pytest.mark.parametrize("engine", ["spectral", "newmark"])
def test_a_single_zero_hanger_or_primary_stiffness_is_refused(capsys, sets, name, engine):
    args = [a for s in sets for a in ("--set", s)]
    code, out, err = cli(capsys, "simulate", "--engine", engine, "--duration", "0.05", *args)
    assert code == 2 and name in err and "unsupported" in err, err


def test_envs_evaluate_refuses_a_zero_hanger():
    from envs import evaluate
    with pytest.raises(ParameterError, match="zero: Km1"):
        evaluate({"Km1": 0.0, "Km2": 1e6, "Cm1": 200.0, "Cm2": 200.0})


def test_evaluate_batch_lists_a_single_zero_hanger_as_an_error():
    from mbs.engines import spectral
    out = spectral.evaluate_batch(Scenario(), [{"Km1": 0.0}, {"Km2": 0.0}, {"Km1": 2e6}])
    m = out["motor1_z_acc_rms"]
    assert np.isnan(m[:2]).all() and np.isfinite(m[2])
    assert [i for i, _ in out.errors] == [0, 1] and "zero: Km2" in out.errors[1][1]


def test_separate_rotor_with_zero_bearing_stiffness_is_refused_cleanly(capsys):
    code, _, err = cli(capsys, "simulate", "--engine", "spectral", "--motor-rotor", "separate",
                       "--set", "Kbr=0")
    assert code == 2 and "Kbr = 0" in err and "Traceback" not in err, err


# --- 2. tracebacks -----------------------------------------------------------------------------
def test_spectral_engine_on_an_all_zero_profile_is_the_smooth_track(tmp_path):
    from mbs import simulate
    x = np.arange(0.0, 1000.0, 0.25)
    path = tmp_path / "flat.csv"
    np.savetxt(path, np.column_stack([x, 0 * x]), delimiter=",", header="x,z", comments="")
    flat = simulate(Scenario(profile=str(path)), engine="spectral").metrics()
    smooth = simulate(Scenario(irregularity="none"), engine="spectral").metrics()
    assert flat["motor1_z_acc_rms"] == pytest.approx(smooth["motor1_z_acc_rms"], rel=1e-9)
    assert flat["wheel1_force_std"] == pytest.approx(smooth["wheel1_force_std"], rel=1e-9)


def test_irregularity_checks_its_memory_before_sampling(tmp_path, capsys):
    code, _, err = cli(capsys, "irregularity", "--dx", "1e-9", "--output", tmp_path / "x.csv")
    assert code == 2 and "--dx" in err and "GB" in err and not (tmp_path / "x.csv").exists(), err


# --- 4. writes that can fail say so ------------------------------------------------------------
def _fake_exudyn(tmp_path, monkeypatch, damage):
    """cli.simulate replaced by a spectral run that writes the exudyn engine's output files as
    a full disk leaves them (``damage``: "empty", "short", "torn" or None)."""
    import mbs.cli as cli_module
    real = cli_module.simulate

    def fake(sc, engine, progress=None, sensors_dir=None, solution_file=None, **kw):
        rows = "".join(f"{k * 1e-3},{k}\n" for k in range(50))
        os.makedirs(sensors_dir, exist_ok=True)
        for i in range(6):
            text = rows
            if damage == "empty" and i % 2:
                text = ""
            elif damage == "short" and i == 3:
                text = rows[:len(rows) // 2].rsplit("\n", 1)[0] + "\n"
            elif damage == "torn" and i == 3:
                text = rows[:-3]
            (tmp_path / "sens" / f"sensor_{i}.txt").write_text(text)
        (tmp_path / "sol.txt").write_text("" if damage == "empty" else rows)
        return real(sc, engine="spectral")
    monkeypatch.setattr(cli_module, "simulate", fake)


@pytest.mark.parametrize("damage", ["empty", "short", "torn", None])
def test_exudyn_outputs_on_a_full_disk_are_errors_not_wrote(tmp_path, capsys, monkeypatch, damage):
    _fake_exudyn(tmp_path, monkeypatch, damage)
    code, _, err = cli(capsys, "simulate", "--engine", "exudyn", "--duration", "0.05", "--track",
                       "rigid", "--quiet", "--exudyn-sensors", tmp_path / "sens",
                       "--exudyn-solution", tmp_path / "sol.txt")
    if damage is None:
        assert code == 0 and "wrote" in err and "error" not in err, err
        return
    assert code == 1 and f"wrote {tmp_path / 'sens'}" not in err, err
    assert "could not write --exudyn-sensors" in err and "disk may be full" in err
    if damage == "empty":
        assert "could not write --exudyn-solution" in err and "3 of 6 files are empty" in err


# --- 6. compare and animate --------------------------------------------------------------------
def _run_and_record(tmp_path, scale, header, time_factor=1.0):
    t = np.arange(0.0, 4.0, 1e-3)
    y = np.sin(2 * np.pi * 30 * t) + 0.3 * np.sin(2 * np.pi * 150 * t)
    run = tmp_path / "run.npz"
    np.savez(run, t=t, motor1_z_acc=y)
    rec = tmp_path / "rec.csv"
    np.savetxt(rec, np.column_stack([t / time_factor, scale * y]), delimiter=",", header=header,
               comments="")
    return rec, run


@pytest.mark.parametrize("header,scale,time_factor,unit", [
    ("t,acc [mm/s2]", 1e3, 1.0, "mm/s²"), ("t_ms,acc_mm/s^2", 1e3, 1e-3, "mm/s^2"),
    ("t,a [g]", 1 / 9.81, 1.0, "g")])
def test_compare_converts_the_units_the_catalogue_knows(tmp_path, capsys, header, scale,
                                                        time_factor, unit):
    rec, run = _run_and_record(tmp_path, scale, header, time_factor)
    code, out, err = cli(capsys, "compare", rec, run, "--json", tmp_path / "c.json")
    assert code == 0, err
    c = json.loads((tmp_path / "c.json").read_text())
    assert f"converted from {unit}" in c["note"] and f"converted from {unit}" in out
    assert (time_factor == 1.0) == ("converted to s" not in c["note"])
    for band in c["bands"]:
        assert band["rms_ratio"] == pytest.approx(1.0, rel=1e-6)


def test_compare_refuses_a_unit_of_another_quantity(tmp_path, capsys):
    rec, run = _run_and_record(tmp_path, 1.0, "t,acc [mm]")
    code, _, err = cli(capsys, "compare", rec, run)
    assert code == 2 and "'acc [mm]' is in mm" in err, err


@pytest.mark.parametrize("scale", [2000.0, 1e150, 1e-150])
def test_compare_table_columns_never_run_together(tmp_path, capsys, scale):
    rec, run = _run_and_record(tmp_path, scale, "t,acc")
    code, out, err = cli(capsys, "compare", rec, run)
    assert code == 0, err
    lines = out.splitlines()
    head = next(i for i, line in enumerate(lines) if line.startswith("band [Hz]"))
    rows = lines[head + 1:head + 1 + 4]
    rows = [r for r in rows if r[:1].isdigit()]
    assert rows
    for row in rows:
        cells = row.split()
        assert len(cells) == 7, row                       # band and six numbers, apart
        assert float(cells[3]) == pytest.approx(scale, rel=1e-3)
        assert max(len(c) for c in cells[1:]) <= 11
        assert len(row) == len(rows[0])                   # fixed width


def test_animate_states_its_frames_and_refuses_beyond_the_limit(tmp_path, capsys):
    run, gif = tmp_path / "run.npz", tmp_path / "a.gif"
    assert cli(capsys, "simulate", "--engine", "newmark", "--duration", "0.1", "--track", "rigid",
               "--quiet", "--output", run)[0] == 0
    code, _, err = cli(capsys, "animate", run, "--out", gif, "--length", "0.1",
                       "--slowdown", "1000", "--fps", "60")
    assert code == 2 and "6000 frames" in err and "--max-frames 2000" in err, err
    assert not gif.exists()
    code, _, err = cli(capsys, "animate", run, "--out", gif, "--length", "0.02", "--fps", "100",
                       "--slowdown", "2")
    assert code == 0 and "animating 4 frames" in err and "s to draw" in err, err


# --- 5. the sweep store: tamper-evident, bound to its file -------------------------------------
SPECTRAL_CASE = {"speed_kmh": 250.0, "duration": 2.0, "engine": "spectral"}


def test_a_changed_digit_in_a_stored_metric_is_detected_and_recomputed(tmp_path, capsys):
    from studies.sweep import load_store, one_at_a_time, run_sweep
    store = tmp_path / "s.jsonl"
    cases = one_at_a_time(SPECTRAL_CASE, "Km1", [1e6, 2e6])
    first = run_sweep(cases, store, workers=1, progress=False)
    true = first[0]["metrics"]["motor1_z_acc_rms"]
    lines = store.read_text().splitlines()
    rec = json.loads(lines[0])
    rec["metrics"]["motor1_z_acc_rms"] = true + 70.0         # valid JSON, one digit changed
    store.write_text("\n".join([json.dumps(rec)] + lines[1:]) + "\n")
    capsys.readouterr()
    assert first[0]["key"] not in load_store(store)
    again = run_sweep(cases, store, workers=1, progress=False)
    assert "changed since written" in capsys.readouterr().err
    assert again[0]["metrics"]["motor1_z_acc_rms"] == pytest.approx(true, rel=1e-12)
    assert again[1] == first[1]                                # the intact record reused


def test_records_without_a_checksum_are_reused_with_a_warning(tmp_path, capsys):
    from studies.sweep import load_store, run_sweep
    store = tmp_path / "old.jsonl"
    run_sweep([SPECTRAL_CASE], store, workers=1, progress=False)
    rec = json.loads(store.read_text())
    del rec["checksum"]
    store.write_text(json.dumps(rec) + "\n")
    capsys.readouterr()
    assert rec["key"] in load_store(store) and "without a checksum" in capsys.readouterr().err


@pytest.mark.parametrize("how", ["deleted", "replaced"])
def test_a_store_deleted_or_replaced_mid_sweep_stops_it(tmp_path, monkeypatch, how):
    import studies.sweep as sweep
    store = tmp_path / "s.jsonl"
    real = sweep.run_case
    calls = []

    def run_case(case):
        calls.append(case)
        if len(calls) == 2:             # after the first record is stored
            store.unlink()
            if how == "replaced":
                store.write_text("")
        return real(case)
    monkeypatch.setattr(sweep, "run_case", run_case)
    cases = sweep.one_at_a_time(SPECTRAL_CASE, "Km1", [1e6, 2e6, 3e6])
    with pytest.raises(sweep.StoreError, match=f"{store.name}.*was {how} while the sweep ran"):
        sweep.run_sweep(cases, store, workers=1, progress=False)
    assert len(calls) == 2              # stopped at once, the third case not run


def test_fifo_store_is_refused(tmp_path, capsys):
    from studies.sweep import main
    fifo = tmp_path / "s.jsonl"
    os.mkfifo(fifo)
    assert main(["--param", "Km1", "--values", "1e6", "--engine", "spectral", "--store",
                 str(fifo), "--workers", "1"]) == 2
    assert "FIFO" in capsys.readouterr().err


# --- 3. every ignored input refused ------------------------------------------------------------
def test_seed_on_the_spectral_engine_is_refused(capsys, tmp_path):
    code, _, err = cli(capsys, "simulate", "--engine", "spectral", "--seed", "3")
    assert code == 2 and "--seed" in err and "leave it out" in err, err
    from studies.sweep import main
    assert main(["--param", "Km1", "--values", "1e6", "--engine", "spectral", "--seed", "2",
                 "--store", str(tmp_path / "s.jsonl")]) == 2
    assert "--seed" in capsys.readouterr().err and not (tmp_path / "s.jsonl").exists()


@pytest.mark.parametrize("sets", [("Kbr=2e8",), ("B0=2.5",), ("Mr=250", "Jr=5")])
def test_rotor_parameters_without_the_separate_rotor_are_refused(capsys, sets):
    args = [a for s in sets for a in ("--set", s)]
    code, _, err = cli(capsys, "simulate", "--engine", "spectral", *args)
    assert code == 2 and "separate" in err and sets[0].split("=")[0] in err, err
    assert cli(capsys, "simulate", "--engine", "spectral", "--motor-rotor", "separate",
               "--set", "Kbr=2e8")[0] == 0


@pytest.mark.parametrize("workers", ["0", "-3"])
def test_sweep_workers_below_one_are_refused(tmp_path, capsys, workers):
    from studies.sweep import main
    assert main(["--param", "Km1", "--values", "1e6", "--engine", "spectral", "--workers",
                 workers, "--store", str(tmp_path / "s.jsonl")]) == 2
    assert "--workers must be at least 1" in capsys.readouterr().err


def test_sweeping_a_rotor_parameter_needs_the_separate_rotor(tmp_path, capsys):
    from studies.sweep import main
    args = ["--param", "Kbr", "--values", "1e8", "2e8", "--engine", "spectral", "--workers", "1"]
    assert main([*args, "--store", str(tmp_path / "a.jsonl")]) == 2
    assert "separate" in capsys.readouterr().err
    assert main([*args, "--motor-rotor", "separate", "--store", str(tmp_path / "b.jsonl")]) == 0
    out = capsys.readouterr().out.splitlines()
    values = [float(line.split()[1]) for line in out[1:3]]
    assert values[0] != values[1]       # the two cases differ: Kbr reached the model


# --- 8. the command line has what the Python API has -------------------------------------------
def test_mount_option_maps_loss_factors_as_the_hysteretic_mount(tmp_path, capsys):
    """Cm = eta Km / omega_ref with omega_ref the motor's pitch frequency on its mounts,
    sqrt((Km1 L1^2 + Km2 L2^2) / Jm): computed here from Table 1, not by mbs.physics.mounts."""
    p = Parameters()
    w = np.sqrt((p.Km1 * p.L1 ** 2 + p.Km2 * p.L2 ** 2) / p.Jm)
    out = tmp_path / "r.json"
    code, stdout, err = cli(capsys, "simulate", "--engine", "spectral", "--quiet", "--mount",
                            "elastomer", "--mount-set", "eta1=0.2", "--json", out)
    assert code == 0, err
    used = json.loads(out.read_text())["inputs"]["params"]
    assert used["Cm1"] == pytest.approx(0.2 * p.Km1 / w, rel=1e-9)
    assert used["Cm2"] == pytest.approx(0.1 * p.Km2 / w, rel=1e-9)
    assert "--mount elastomer" in stdout


@pytest.mark.parametrize("args,fragment", [
    (["--mount-set", "eta1=0.2"], "applies to --mount elastomer or hydraulic only"),
    (["--mount-reference", "bounce"], "applies to --mount elastomer or hydraulic only"),
    (["--mount", "elastomer", "--set", "Cm1=300"], "follows from the loss factors"),
    (["--mount", "elastomer", "--mount-set", "Ch1=300"], "Ch1, Ch2"),
    (["--mount", "elastomer", "--mount-set", "eta1=2"], "eta1")])
def test_mount_options_refuse_what_they_would_ignore(capsys, args, fragment):
    code, _, err = cli(capsys, "simulate", "--engine", "spectral", *args)
    assert code == 2 and fragment in err, err


def test_sweep_runs_an_elastomer_mount_over_its_loss_factor(tmp_path, capsys):
    from studies.sweep import main, load_store
    store = tmp_path / "m.jsonl"
    assert main(["--param", "eta1", "--values", "0.1", "0.3", "--mount", "elastomer",
                 "--engine", "spectral", "--duration", "2", "--workers", "1", "--store",
                 str(store)]) == 0
    recs = list(load_store(store).values())
    assert [r["case"]["params"]["eta1"] for r in recs] == [0.1, 0.3]
    code, _, err = cli(capsys, "simulate", "--engine", "spectral", "--quiet", "--mount",
                       "elastomer", "--mount-set", "eta1=0.3", "--duration", "2", "--json",
                       tmp_path / "one.json")
    one = json.loads((tmp_path / "one.json").read_text())["metrics"]
    assert recs[1]["metrics"]["motor1_pitch_acc_rms"] == pytest.approx(
        one["motor1_pitch_acc_rms"], rel=1e-9)


# --- 3. the env's reset refuses what it would ignore, and forgets the last episode -------------
@pytest.fixture(scope="module")
def env():
    from envs.motor_suspension import MotorSuspensionEnv
    return MotorSuspensionEnv(engine="spectral")


@pytest.mark.parametrize("options,fragment", [({"speed": 200}, "unknown key 'speed'"),
                                              ([("speed_kmh", 200)], "must be a dict")])
def test_reset_refuses_unknown_or_malformed_options(env, options, fragment):
    with pytest.raises(ParameterError, match=fragment):
        env.reset(seed=0, options=options)


def test_reset_option_not_given_falls_back_to_the_envs_own_conditions(env):
    own = env.conditions.speed_kmh
    env.reset(seed=0, options={"speed_kmh": 160.0})
    assert env._episode.speed_kmh == 160.0
    env.reset(seed=0, options={"irregularity": "fra-5"})
    assert env._episode.speed_kmh == own and own == 250.0


def test_reset_speed_outside_the_speed_range_is_refused():
    from envs.motor_suspension import MotorSuspensionEnv
    ctx = MotorSuspensionEnv(engine="spectral", speed_range=(200, 300))
    with pytest.raises(ParameterError, match="outside the env's speed_range"):
        ctx.reset(seed=0, options={"speed_kmh": 350.0})
    ctx.reset(seed=0, options={"speed_kmh": 250.0})
    assert ctx._episode.speed_kmh == 250.0


# --- 2. plausibility notes ---------------------------------------------------------------------
def test_a_rotor_speed_that_looks_like_rpm_gets_a_note():
    from mbs import simulate
    res = simulate(Scenario(rotor_speed=3750.0), engine="spectral")
    (note,) = [w for w in res.warnings if "rotor_speed" in w]
    assert "rpm" in note and "392.7 rad/s" in note and res.to_dict()["outside_validity"] is True
    assert not [w for w in simulate(Scenario(rotor_speed=500.0), engine="spectral").warnings
                if "rotor_speed" in w]


def test_a_primary_stiffness_in_kn_per_m_gets_a_note():
    from mbs import simulate
    res = simulate(Scenario(params=Parameters().replace(Kpz=275.0)), engine="spectral")
    assert any("Kpz = 275" in w and "kN/m for N/m?" in w for w in res.warnings)


# --- 8. parameter files take units as profiles and records do ----------------------------------
def test_parameter_files_convert_units_of_the_same_quantity(tmp_path):
    from mbs.physics.paramfiles import load
    f = tmp_path / "u.toml"
    f.write_text('Km1 = { value = 2, unit = "MN/m" }\nMm = { value = 0.6, unit = "t" }\n'
                 'Jm = { value = 0.05, unit = "t m^2" }\nL1 = { value = 250, unit = "mm" }\n'
                 'Cm2 = { value = 0.5, unit = "kN s/m" }\n')
    loaded = load(None, [f], warn=False)
    p = loaded.params
    assert (p.Km1, p.Mm, p.Jm, p.L1, p.Cm2) == pytest.approx((2e6, 600.0, 50.0, 0.25, 500.0))
    assert any("L1 250 mm -> 0.25 m" in n for n in loaded.notes)
    f.write_text('Km1 = { value = 2, unit = "mm" }\n')
    with pytest.raises(ParameterError, match="Km1 is in N/m.*'mm'"):
        load(None, [f], warn=False)
