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
