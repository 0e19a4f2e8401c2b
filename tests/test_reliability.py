"""Faults and bad input: caches, stores and output files are never left unusable, nothing runs
far outside its validity without saying so, and bad input is refused before work."""
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from mbs import ParameterError, Scenario
from mbs.engines.spectral import receptance as rc
from mbs.util.fileio import atomic_write, read_or_none

ROOT = Path(__file__).resolve().parents[1]


# --- the receptance cache ---------------------------------------------------------------------
def _fake(calls):
    def compute(sc, omega_max):
        calls.append(omega_max)
        w = np.linspace(0.0, omega_max, 50)
        return rc.Receptance(w, np.ones((50, 4, 4), complex) * (1e-9 + len(calls)), 1e-4, 0.01)
    return compute


@pytest.fixture
def cache(tmp_path, monkeypatch):
    """An empty cache folder, and a cheap stand-in for the impulse runs that counts calls."""
    monkeypatch.setenv("MBS_CACHE", str(tmp_path / "cache"))
    monkeypatch.setattr(rc, "_MEMORY", type(rc._MEMORY)(rc.MEMORY_ENTRIES))
    calls = []
    monkeypatch.setattr(rc, "_compute_receptance", _fake(calls))
    return tmp_path / "cache", calls


def _damage(path: Path, how: str):
    data = path.read_bytes()
    if how == "empty":
        path.write_bytes(b"")
    elif how == "truncated":
        path.write_bytes(data[: len(data) // 2])
    elif how == "bitflip":
        b = bytearray(data)
        b[len(b) // 2] ^= 0xFF
        path.write_bytes(bytes(b))
    elif how == "garbage":
        path.write_bytes(b"not a zip file at all")


@pytest.mark.parametrize("how", ["empty", "truncated", "bitflip", "garbage"])
def test_a_corrupt_receptance_file_is_rebuilt(cache, how, capsys):
    folder, calls = cache
    sc = Scenario()
    first = rc.track_receptance(sc, 600.0)
    files = list(folder.glob("receptance-*.npz"))
    assert len(files) == 1 and len(calls) == 1
    _damage(files[0], how)
    rc._MEMORY.clear()
    again = rc.track_receptance(sc, 600.0)            # no EOFError / BadZipFile
    assert len(calls) == 2
    assert "unreadable receptance cache file" in capsys.readouterr().err
    rc._MEMORY.clear()
    third = rc.track_receptance(sc, 600.0)            # the rebuilt file reads back
    assert len(calls) == 2 and np.array_equal(third.R, again.R)
    assert not np.array_equal(first.R, again.R)


def test_receptance_key_holds_every_constant_and_the_version(cache, monkeypatch):
    folder, calls = cache
    key = rc._receptance_key(Scenario(), 1024.0)
    assert {"resolution", "dt", "length", "positions", "package", "code", "version"} <= set(key)
    rc.track_receptance(Scenario(), 600.0)
    monkeypatch.setattr(rc, "RECEPTANCE_RESOLUTION", 0.1)
    rc._MEMORY.clear()
    rc.track_receptance(Scenario(), 600.0)             # another constant: another entry
    assert len(calls) == 2 and len(list(folder.glob("receptance-*.npz"))) == 2
    monkeypatch.setattr(rc, "package_version", lambda: "99.0")
    rc._MEMORY.clear()
    rc.track_receptance(Scenario(), 600.0)
    assert len(calls) == 3


def test_receptance_caches_are_bounded(cache, monkeypatch):
    folder, calls = cache
    monkeypatch.setattr(rc._MEMORY, "maxsize", 3)
    for v in range(100, 160, 10):
        rc.track_receptance(Scenario(speed_kmh=float(v)), 600.0)
    assert len(rc._MEMORY) == 3
    one = next(folder.glob("receptance-*.npz")).stat().st_size
    n = len(list(folder.glob("receptance-*.npz")))
    assert rc.prune_disk(2.5 * one) == n - 2
    assert len(list(folder.glob("receptance-*.npz"))) == 2


def test_unique_temp_names_and_a_failed_write_leaves_the_old_file(tmp_path):
    target = tmp_path / "f.bin"
    target.write_bytes(b"old")
    with pytest.raises(RuntimeError):
        with atomic_write(target) as f:
            f.write(b"half of the new")
            raise RuntimeError("disk full")
    assert target.read_bytes() == b"old" and list(tmp_path.iterdir()) == [target]
    with atomic_write(target) as a, atomic_write(target) as b:   # two writers at once
        assert a.name != b.name
        a.write(b"A")
        b.write(b"B")
    assert target.read_bytes() in (b"A", b"B")
    assert read_or_none(tmp_path / "missing", lambda p: 1 / 0) is None


def test_empty_mbs_cache_is_the_default_folder(monkeypatch):
    monkeypatch.setenv("MBS_CACHE", "")
    assert rc.cache_dir() == Path.home() / ".cache" / "mbs"


def test_a_read_only_cache_says_so_once(cache, monkeypatch, capsys):
    folder, calls = cache
    monkeypatch.setattr(rc, "_save", lambda *a: (_ for _ in ()).throw(PermissionError("read-only")))
    from mbs.util import fileio
    monkeypatch.setattr(fileio, "_WARNED", set())
    rc.track_receptance(Scenario(speed_kmh=100.0), 600.0)
    rc.track_receptance(Scenario(speed_kmh=110.0), 600.0)
    err = capsys.readouterr().err
    assert err.count("not writable") == 1 and "memory only" in err


def test_cache_command_info_and_clear(tmp_path):
    env = {**os.environ, "MBS_CACHE": str(tmp_path), "PYTHONPATH": str(ROOT)}
    (tmp_path / "receptance-0123456789abcdef.npz").write_bytes(b"x" * 1000)
    r = subprocess.run([sys.executable, "-m", "mbs", "cache", "info"], capture_output=True,
                       text=True, env=env)
    assert r.returncode == 0 and str(tmp_path) in r.stdout and "1 file" in r.stdout
    r = subprocess.run([sys.executable, "-m", "mbs", "cache", "clear"], capture_output=True,
                       text=True, env=env)
    assert r.returncode == 0 and not list(tmp_path.glob("receptance-*"))


def test_cli_spectral_run_survives_a_corrupt_cache_file(tmp_path):
    """End to end: the CLI with an empty file where its receptance should be."""
    env = {**os.environ, "MBS_CACHE": str(tmp_path), "PYTHONPATH": str(ROOT)}
    cmd = [sys.executable, "-m", "mbs", "simulate", "--engine", "spectral", "--speed", "160",
           "--sleepers", "44", "--modes", "44"]
    r = subprocess.run(cmd, capture_output=True, text=True, env=env)
    assert r.returncode == 0, r.stderr
    (f,) = tmp_path.glob("receptance-*.npz")
    f.write_bytes(b"")
    r2 = subprocess.run(cmd, capture_output=True, text=True, env=env)
    assert r2.returncode == 0 and "unreadable" in r2.stderr and "Traceback" not in r2.stderr
    assert r2.stdout.splitlines()[2:] == r.stdout.splitlines()[2:]


def test_output_file_is_not_left_torn_when_writing_fails(tmp_path, monkeypatch):
    """A full disk during --output: nothing at the final path (before: a partial .npz there)."""
    from mbs import simulate
    res = simulate(Scenario(duration=0.05, track="rigid"), engine="newmark", progress=False)
    out = tmp_path / "run.npz"
    real = np.savez_compressed

    def full_disk(file, *a, **kw):
        real(file, *a, **kw)
        with open(file, "r+b") as f:                   # what reached the disk: a truncated file
            f.truncate(100)
        raise OSError(28, "No space left on device")
    monkeypatch.setattr(np, "savez_compressed", full_disk)
    with pytest.raises(OSError):
        res.save(out)
    assert list(tmp_path.iterdir()) == []
    monkeypatch.setattr(np, "savez_compressed", real)
    res.save(out)
    res.to_json(tmp_path / "run.json")
    with np.load(out) as d:
        assert "motor1_z_acc" in d
    assert json.loads((tmp_path / "run.json").read_text())["engine"] == "newmark"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.json", "run.npz"]


# --- the sweep store and its pool ------------------------------------------------------------
import signal
import time

from studies import sweep

QUICK = {"speed_kmh": 250.0, "duration": 0.1, "track": "rigid"}


def _record_line(case):
    return json.dumps(sweep.run_case(case))


def test_store_lines_that_are_not_records_are_skipped_with_a_warning(tmp_path, capsys):
    store = tmp_path / "s.jsonl"
    good = {**QUICK, "seed": 3}
    store.write_bytes(b"42\n{}\nnull\n[1,2]\n\xff\xfe not utf-8\n" + _record_line(good).encode()
                      + b"\n{\"key\": 1}\n")
    recs = sweep.load_store(store)
    err = capsys.readouterr().err
    assert list(recs) == [sweep.case_key(good)]
    assert "skipped 6 lines" in err and "line 1, 2, 3, 4, 5, 7" in err
    out = sweep.run_sweep([good, {**QUICK, "seed": 4}], store, workers=1, progress=False)
    assert all("metrics" in r for r in out)


def test_numpy_values_in_cases_are_keyed_and_stored_as_plain_numbers(tmp_path):
    assert sweep.case_key({"seed": np.int64(1)}) == sweep.case_key({"seed": 1})
    assert sweep.case_key({"params": {"Km1": np.float32(2e6)}}) == sweep.case_key({"params": {"Km1": 2e6}})
    store = tmp_path / "np.jsonl"
    cases = [{**QUICK, "seed": np.int64(2), "params": {"Km1": np.float64(2e6)}}]
    first = sweep.run_sweep(cases, store, workers=1, progress=False)
    assert "metrics" in first[0], first[0].get("error")
    again = sweep.run_sweep([{**QUICK, "seed": 2, "params": {"Km1": 2e6}}], store, workers=1,
                            progress=False)
    assert again == first and len(store.read_text().splitlines()) == 1
    assert first[0]["mbs_version"] == sweep.package_version()


def test_store_from_another_version_warns(tmp_path, capsys):
    store = tmp_path / "v.jsonl"
    rec = json.loads(_record_line(QUICK))
    rec["mbs_version"] = "0.0.1"
    store.write_text(json.dumps(rec) + "\n")
    assert sweep.case_key(QUICK) in sweep.load_store(store)
    assert "mbs 0.0.1" in capsys.readouterr().err


def test_unwritable_stores_are_refused_before_any_work(tmp_path, monkeypatch):
    monkeypatch.setattr(sweep, "run_case", lambda c: pytest.fail("a case ran"))
    for store in (tmp_path, Path("/proc/mbs-store.jsonl")):   # a folder; a place none can write
        with pytest.raises(sweep.StoreError, match="store"):
            sweep.run_sweep([QUICK], store, workers=1, progress=False)


def test_a_store_in_a_folder_that_cannot_be_written_is_refused_up_front(tmp_path, monkeypatch):
    # the store itself is writable, its folder not (as for a non-root user in a read-only folder):
    # prune_store's atomic rewrite would fail there after all the work
    from mbs.util import fileio
    store = tmp_path / "s.jsonl"
    store.write_bytes(b"")
    monkeypatch.setattr(fileio, "writable_folder",
                        lambda folder: "PermissionError: denied" if Path(folder) == tmp_path else None)
    monkeypatch.setattr(sweep, "run_case", lambda c: pytest.fail("a case ran"))
    with pytest.raises(sweep.StoreError, match="its folder is not writable"):
        sweep.run_sweep([QUICK], store, workers=1, progress=False)


def test_a_second_sweep_on_the_same_store_is_refused(tmp_path):
    store = tmp_path / "busy.jsonl"
    held = sweep._lock_store(store)
    try:
        with pytest.raises(sweep.StoreError, match="in use by another sweep"):
            sweep.run_sweep([QUICK], store, workers=1, progress=False)
        r = subprocess.run([sys.executable, "-m", "studies.sweep", "--param", "Km1", "--values",
                            "1e6", "--store", str(store), "--duration", "0.1"], cwd=ROOT,
                           capture_output=True, text=True, timeout=120)
        assert r.returncode == 2 and "in use" in r.stderr and "Traceback" not in r.stderr
    finally:
        held.close()
    assert "metrics" in sweep.run_sweep([QUICK], store, workers=1, progress=False)[0]


@pytest.mark.parametrize("name", ["symlink", "hardlink", "relative"])
def test_the_lock_is_on_the_store_itself_whatever_its_name(tmp_path, monkeypatch, name):
    store = tmp_path / "real.jsonl"
    held = sweep._lock_store(store)
    other = tmp_path / "other.jsonl"
    if name == "symlink":
        other.symlink_to(store)
    elif name == "hardlink":
        os.link(store, other)
    else:
        monkeypatch.chdir(tmp_path)
        other = Path("sub/../real.jsonl")
        (tmp_path / "sub").mkdir()
    monkeypatch.setattr(sweep, "run_case", lambda c: pytest.fail("a case ran twice"))
    try:
        assert not Path(f"{store}.lock").exists()     # no lock file whose removal lets one in
        with pytest.raises(sweep.StoreError, match=rf"in use by another sweep \(process {os.getpid()}\)"):
            sweep.run_sweep([QUICK], other, workers=1, progress=False)
        with pytest.raises(sweep.StoreError, match="in use"):
            sweep.prune_store(other, set())
    finally:
        held.close()
    assert store.read_bytes() == b""


def test_two_sweeps_through_other_names_store_each_case_once(tmp_path):
    store = tmp_path / "s.jsonl"
    store.touch()
    (tmp_path / "sym.jsonl").symlink_to(store)
    os.link(store, tmp_path / "hard.jsonl")
    values = [2e5 * 1.3 ** i for i in range(6)]
    cmd = [sys.executable, "-m", "studies.sweep", "--param", "Km1", "--values", *map(str, values),
           "--duration", "0.5", "--workers", "1", "--store"]
    procs = [subprocess.Popen(cmd + [str(tmp_path / n)], cwd=ROOT, stdout=subprocess.DEVNULL,
                              stderr=subprocess.PIPE, text=True)
             for n in ("s.jsonl", "sym.jsonl", "hard.jsonl")]
    results = [(p.wait(timeout=240), p.stderr.read()) for p in procs]
    assert sum(rc == 0 for rc, _ in results) >= 1
    assert all(rc == 0 or (rc == 2 and "in use" in err) for rc, err in results), results
    keys = [json.loads(line)["key"] for line in store.read_text().splitlines()]
    assert len(keys) == len(set(keys)) == len(values)           # run and stored exactly once


def test_pruning_keeps_a_symlinked_store_and_leaves_hard_links_alone(tmp_path, capsys):
    store = tmp_path / "s.jsonl"
    recs = sweep.run_sweep([QUICK, {**QUICK, "seed": 5}], store, workers=1, progress=False)
    link = tmp_path / "link.jsonl"
    link.symlink_to(store)
    assert sweep.prune_store(link, {recs[0]["key"]}) == 1
    assert link.is_symlink() and len(store.read_text().splitlines()) == 1
    os.link(store, tmp_path / "hard.jsonl")
    assert sweep.prune_store(store, set()) == 0 and "hard link" in capsys.readouterr().err
    assert len(store.read_text().splitlines()) == 1


def test_a_torn_last_line_is_ended_before_new_records(tmp_path):
    store = tmp_path / "torn.jsonl"
    store.write_bytes(_record_line({**QUICK, "seed": 7}).encode() + b"\n" + b'{"key": "abc", "ca')
    recs = sweep.run_sweep([QUICK], store, workers=1, progress=False)
    lines = store.read_bytes().split(b"\n")
    assert lines[1] == b'{"key": "abc", "ca' and json.loads(lines[2])["key"] == recs[0]["key"]


def test_a_full_disk_under_the_store_is_one_line(tmp_path, monkeypatch):
    store = tmp_path / "full.jsonl"
    def full(store, data):
        raise OSError(28, "No space left on device")
    monkeypatch.setattr(sweep.os, "fsync", lambda fd: full(None, None))
    with pytest.raises(sweep.StoreError, match="No space left on device.*resume"):
        sweep.run_sweep([QUICK], store, workers=1, progress=False)


def _killing_run_case(case):
    """Kills its own worker the first time (as the OOM killer would), then runs normally."""
    marker = Path(os.environ["MBS_TEST_KILL_MARKER"])
    try:
        os.close(os.open(marker, os.O_CREAT | os.O_EXCL))
    except FileExistsError:
        return sweep.normalise(_REAL_RUN_CASE(case))
    os.kill(os.getpid(), signal.SIGKILL)


_REAL_RUN_CASE = sweep.run_case


def test_a_killed_pool_worker_restarts_the_pool(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("MBS_TEST_KILL_MARKER", str(tmp_path / "killed"))
    monkeypatch.setattr(sweep, "run_case", _killing_run_case)
    store = tmp_path / "k.jsonl"
    cases = [{**QUICK, "seed": s} for s in range(4)]
    recs = sweep.run_sweep(cases, store, workers=2, progress=False)
    assert all("metrics" in r for r in recs)
    assert "worker died" in capsys.readouterr().err
    keys = [json.loads(line)["key"] for line in store.read_text().splitlines()]
    assert sorted(keys) == sorted(sweep.case_key(c) for c in cases)    # each stored once


def _children(pid):
    out = []
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                if int((d / "stat").read_text().rsplit(")", 1)[1].split()[1]) == pid:
                    out.append(int(d.name))
            except (OSError, IndexError, ValueError):
                pass
    return out


def _alive(pid):
    try:
        return (Path("/proc") / str(pid) / "stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


def _long_sweep(store, workers):
    values = [2e5 * 1.3 ** i for i in range(12)]
    return subprocess.Popen([sys.executable, "-m", "studies.sweep", "--param", "Km1", "--values",
                             *map(str, values), "--store", str(store), "--duration", "200",
                             "--workers", str(workers)], cwd=ROOT, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, start_new_session=True)


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_pool_workers_end_when_the_sweep_is_killed(tmp_path):
    proc = _long_sweep(tmp_path / "orphans.jsonl", 2)
    workers = []
    try:
        deadline = time.time() + 120
        while time.time() < deadline and len(workers) < 2:
            time.sleep(0.2)
            workers = [c for c in _children(proc.pid)
                       if "studies.sweep" in (Path("/proc") / str(c) / "cmdline").read_text()]
        assert len(workers) == 2, "the pool did not start"
        os.kill(proc.pid, signal.SIGKILL)                 # the parent only, not its group
        proc.wait(timeout=30)
        deadline = time.time() + 30
        while time.time() < deadline and any(map(_alive, workers)):
            time.sleep(0.2)
        assert not any(map(_alive, workers)), "orphaned workers still running"
    finally:
        for pid in [proc.pid] + workers:
            try:
                os.kill(pid, signal.SIGKILL)
            except (ProcessLookupError, PermissionError):
                pass


@pytest.mark.parametrize("workers", [1, 2])
def test_ctrl_c_during_a_sweep_exits_130_and_keeps_the_store(tmp_path, workers):
    store = tmp_path / f"int{workers}.jsonl"
    proc = _long_sweep(store, workers)
    try:
        deadline = time.time() + 120                      # wait for the cases to be under way
        while time.time() < deadline and not (sweep.store_holder(store) == proc.pid and
                                               (workers == 1 or len(_children(proc.pid)) >= workers)):
            time.sleep(0.2)
        time.sleep(1.0)
        os.killpg(proc.pid, signal.SIGINT)                # as a terminal's Ctrl-C does
        out, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    assert proc.returncode == 130, err
    assert "interrupted" in err and "Traceback" not in err


# --- validity of the spectral engine, discretisation --------------------------------------------
from mbs import simulate
from mbs.engines import spectral


def run(*args, **kw):
    return subprocess.run([sys.executable, "-m", "mbs", *args], capture_output=True, text=True,
                          cwd=ROOT, env={**os.environ, "PYTHONPATH": str(ROOT)}, **kw)


def test_spectral_contact_loss_probability_and_warning(tmp_path):
    from scipy.stats import norm
    res = simulate(Scenario(), engine="spectral")
    m = res.metrics()
    p = m["wheel1_contact_loss_probability"]
    assert p == pytest.approx(norm.cdf(-m["static_wheel_load"] / m["wheel1_force_std"]), rel=1e-9)
    assert p < 1e-6 and res.warnings == [] and res.to_dict()["outside_validity"] is False
    rough = simulate(Scenario(irregularity_scale=30.0), engine="spectral")
    assert max(rough.metrics()[f"wheel{i}_contact_loss_probability"] for i in range(1, 5)) > 0.1
    assert rough.warnings and "time-domain" in rough.warnings[0]
    js = tmp_path / "r.json"
    r = run("simulate", "--engine", "spectral", "--irregularity-scale", "30", "--quiet", "--json", str(js))
    assert r.returncode == 0 and "contact loss" in r.stderr and "--engine newmark" in r.stderr
    d = json.loads(js.read_text())
    assert d["outside_validity"] is True and "contact loss" in d["warnings"][0]


def test_env_info_carries_the_validity_flag():
    from envs.motor_suspension import MotorSuspensionEnv
    env = MotorSuspensionEnv(engine="spectral", irregularity_scale=30.0)
    env.reset(seed=0)
    *_, info = env.step(np.zeros(4, dtype=np.float32))
    assert info["outside_validity"] is True and "contact loss" in info["warnings"][0]
    with pytest.raises(ParameterError, match="irregularity_seed"):
        env.reset(options={"irregularity_seed": -1})


def test_coarse_discretisation_warns_naming_outputs_and_what_to_use():
    from mbs.physics.discretisation import discretisation_warnings as dw
    assert dw(Scenario(), "newmark") == [] and dw(Scenario(), "spectral") == []
    (w,) = dw(Scenario(n_sleepers=37), "spectral")
    assert "wheel-rail forces" in w and "--sleepers 60" in w
    (w,) = dw(Scenario(n_modes=1), "newmark")
    assert "n_modes = 1" in w and "--modes 180" in w
    (w,) = dw(Scenario(dt=0.008), "newmark")
    assert "dt = 0.008" in w and "motor pitch" in w
    assert dw(Scenario(dt=0.008), "spectral") == []      # no time step there
    # on the Timoshenko rail: on the Euler rail a sharp flat also warns of the rail's band
    # (tests/test_rail.py)
    (w,) = dw(Scenario(speed_kmh=100.0, wheel_flats=((1, 0.04),), rail="timoshenko"), "newmark")
    assert "fewer than the 10" in w and "--dt" in w
    assert dw(Scenario(speed_kmh=100.0, wheel_flats=((1, 0.04),), dt=1e-4, rail="timoshenko"),
              "newmark") == []
    res = simulate(Scenario(duration=0.05, dt=0.002, track="rigid"), engine="newmark", progress=False)
    assert res.warnings and res.to_dict()["outside_validity"] is True


def test_slab_track_outside_its_converged_range_warns_and_flags():
    from mbs.physics.discretisation import discretisation_warnings as dw
    slab = Scenario(track="slab")
    for base in ("rigid", "elastic"):
        assert dw(slab.replace(slab_base=base), "newmark") == []
        assert dw(slab.replace(slab_base=base), "spectral") == []
    (w,) = dw(slab.replace(n_modes=10), "newmark")
    assert "n_modes = 10" in w and "--modes 360" in w and "per fastener bay" in w
    (w,) = dw(slab.replace(n_sleepers=36, n_modes=180, slab_modes=120), "spectral")
    assert "n_sleepers = 36" in w and "rigid base" in w and "--sleepers 120" in w
    # the window length from which the receptance at the wheels is within 1 % of a long
    # track's (docs/reliability.md): 90 bays on the rigid base, 150 on the elastic base
    assert dw(slab.replace(n_sleepers=90), "newmark") == []
    (w,) = dw(slab.replace(n_sleepers=89), "newmark")
    assert "rigid base (>= 90" in w and "receptance" in w
    assert dw(slab.replace(n_sleepers=150, slab_base="elastic"), "newmark") == []
    (w,) = dw(slab.replace(n_sleepers=120, slab_base="elastic"), "newmark")
    assert "elastic base (>= 150" in w and "--sleepers 180" in w
    (w,) = dw(slab.replace(slab_modes=1), "newmark")
    assert "slab_modes = 1" in w and "--slab-modes 240" in w
    res = simulate(slab.replace(slab_modes=1, duration=0.2), engine="newmark", progress=False)
    assert any("slab_modes = 1" in w for w in res.warnings)
    assert res.to_dict()["outside_validity"] is True


def test_spectral_engine_refuses_local_defects_without_asking_for_a_smaller_dt():
    r = run("simulate", "--engine", "spectral", "--wheel-flat", "1", "0.04", "--quiet")
    assert r.returncode == 2 and "reduce dt" not in r.stderr and "--engine newmark" in r.stderr


# --- evaluate_batch ---------------------------------------------------------------------------
def test_evaluate_batch_refuses_a_repeated_symbol_and_malformed_designs():
    sc = Scenario()
    with pytest.raises(ParameterError, match="distinct"):
        spectral.evaluate_batch(sc, np.full((1, 2), 3.5e6), ("Km1", "Km1"))
    for designs, symbols in (([], ("Km1",)), (np.zeros((0, 1)), ("Km1",)),
                             (np.ones((2, 1, 1)), ("Km1",)), ([{"Km1": 1e6}, [2e6]], None),
                             ([], None)):
        with pytest.raises(ParameterError, match="evaluate_batch"):
            spectral.evaluate_batch(sc, designs, symbols)


def test_evaluate_batch_gives_nan_and_an_error_for_a_bad_design_only():
    sc = Scenario()
    designs = [{"Km1": 2e6}, {"Km1": 1e300}, {"Km1": 0.0, "Km2": 0.0}, {"Km1": 3e6}]
    out = spectral.evaluate_batch(sc, designs)
    alone = spectral.evaluate_batch(sc, [designs[0], designs[3]])
    m = out["motor1_z_acc_rms"]
    assert np.isnan(m[1]) and np.isnan(m[2])
    np.testing.assert_allclose(m[[0, 3]], alone["motor1_z_acc_rms"], rtol=1e-12)
    assert [i for i, _ in out.errors] == [1, 2] and alone.errors == []
    assert "Km1=1e+300" in out.errors[0][1] and "Km1, Km2" in out.errors[1][1]


# --- clear errors -------------------------------------------------------------------------------
@pytest.mark.parametrize("engine", ["newmark", "spectral"])
@pytest.mark.parametrize("sets,names", [(("Km1=0", "Km2=0"), "Km1, Km2"), (("Ksz=0",), "Ksz"),
                                        (("Kp=0",), "Kp")])
def test_zero_stiffness_is_a_clear_parameter_error(engine, sets, names):
    from mbs import Parameters
    p = Parameters().replace(**{s.split("=")[0]: 0.0 for s in sets})
    with pytest.raises(ParameterError, match=f"unsupported.*|{names}") as exc:
        simulate(Scenario(params=p, duration=0.05), engine=engine, progress=False)
    assert names in str(exc.value) and "unsupported" in str(exc.value)


def test_extreme_designs_name_the_input_and_the_env_truncates():
    from mbs import Parameters
    for kw, name in (({"Km1": 1e300}, "Km1=1e+300"), ({"Mm": 1e-9}, "Mm=1e-09")):
        with pytest.raises(ParameterError, match=name.replace("+", r"\+")):
            simulate(Scenario(params=Parameters().replace(**kw)), engine="spectral")
    from envs.motor_suspension import MotorSuspensionEnv
    env = MotorSuspensionEnv(engine="spectral", actions=("Km1",), bounds={"Km1": (1e5, 1e300)})
    env.reset(seed=0)
    _, reward, terminated, truncated, info = env.step(np.ones(1, dtype=np.float32))
    assert truncated and not terminated and reward == env.failure_penalty and "Km1" in info["error"]


def test_memory_is_estimated_before_the_run(monkeypatch):
    from mbs import simulation
    monkeypatch.setattr(simulation, "available_memory", lambda: 10**6)
    with pytest.raises(ParameterError, match=r"duration 2 s at dt 0.0005 s .* GB"):
        simulate(Scenario(duration=2.0), engine="newmark", progress=False)
    monkeypatch.setattr(simulation, "available_memory", lambda: 10**12)
    simulate(Scenario(duration=0.05, track="rigid"), engine="newmark", progress=False)


def test_memory_check_honours_cgroup_limits(tmp_path):
    from mbs.util.memory import cgroup_headroom
    v2 = tmp_path / "v2"
    (v2 / "job" / "step").mkdir(parents=True)
    (v2 / "job" / "memory.max").write_text("3000000000\n")      # the parent's limit applies too
    (v2 / "job" / "memory.current").write_text("1000000000\n")
    (v2 / "job" / "step" / "memory.max").write_text("max\n")
    assert cgroup_headroom("0::/job/step\n", v2) == 2_000_000_000
    v1 = tmp_path / "v1"
    (v1 / "memory").mkdir(parents=True)                          # a container: its own at the root
    (v1 / "memory" / "memory.limit_in_bytes").write_text("1500000000\n")
    (v1 / "memory" / "memory.usage_in_bytes").write_text("500000000\n")
    assert cgroup_headroom("4:memory:/elsewhere/abc\n1:cpu:/\n", v1) == 1_000_000_000
    (v1 / "memory" / "memory.limit_in_bytes").write_text("9223372036854771712\n")   # no limit
    assert cgroup_headroom("4:memory:/\n", v1) is None


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_memory_check_honours_the_address_space_limit():
    prog = ("import resource, sys\n"
            "from mbs import Scenario, ParameterError, simulation\n"
            "from mbs.util.memory import _status_kib\n"
            "mapped = _status_kib('VmSize') * 1024\n"
            "resource.setrlimit(resource.RLIMIT_AS, (mapped + 400 * 2**20, resource.RLIM_INFINITY))\n"
            "print(simulation.available_memory() <= 400 * 2**20)\n"
            "try:\n"
            "    simulation.check_memory(Scenario(duration=100.0, dt=1e-4))\n"
            "except ParameterError as exc:\n"
            "    print('refused', 'ulimit -v' in str(exc))\n")
    r = subprocess.run([sys.executable, "-c", prog], capture_output=True, text=True, timeout=120)
    assert r.stdout.split() == ["True", "refused", "True"], r.stderr


def test_small_cli_inputs_are_named():
    r = run("simulate", "--engine", "newmark", "--duration", "1", "--discard", "0.9999", "--quiet")
    assert r.returncode == 2 and "discard" in r.stderr and "quantity" not in r.stdout
    r = run("simulate", "--engine", "newmark", "--dt", "-1e-3", "--quiet")
    assert r.returncode == 2 and "dt must be in (0, 0.01]" in r.stderr
    from mbs import simulation
    big = Scenario(duration=3600.0, dt=1e-4)
    if (simulation.available_memory() or 0) < simulation.memory_estimate(big):   # not on a huge machine
        r = run("simulate", "--engine", "newmark", "--duration", "3600", "--dt", "1e-4", "--quiet",
                timeout=120)
        assert r.returncode == 2 and "duration 3600 s at dt 0.0001 s" in r.stderr


def test_dask_sweep_says_it_waits_for_workers_and_ends_clearly_when_the_scheduler_dies(tmp_path):
    import select

    from dask.distributed import LocalCluster
    cluster = LocalCluster(n_workers=0, processes=True, protocol="tcp", dashboard_address=None,
                           scheduler_port=0)
    proc = subprocess.Popen([sys.executable, "-m", "studies.sweep", "--param", "Km1", "--values",
                             "1e6", "2e6", "--store", str(tmp_path / "d.jsonl"), "--duration", "0.1",
                             "--dask", cluster.scheduler_address], cwd=ROOT, stderr=subprocess.PIPE,
                            stdout=subprocess.DEVNULL, text=True, start_new_session=True)
    try:
        seen, deadline = "", time.time() + 90
        while time.time() < deadline and "waiting" not in seen:
            if select.select([proc.stderr], [], [], 1.0)[0]:
                seen += proc.stderr.readline()
        assert "waiting: no Dask worker" in seen
        cluster.close()                                   # the scheduler goes away
        err = seen + proc.communicate(timeout=90)[1]
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
        cluster.close()
    assert proc.returncode == 2 and "went away" in err and "Traceback" not in err


_WRITER = """
import sys, numpy as np
from mbs.engines.spectral import receptance as rc
path, key, n = sys.argv[1], sys.argv[2], int(sys.argv[3])
w = np.linspace(0.0, 1000.0, 4000)
rec = rc.Receptance(w, np.ones((w.size, 4, 4), complex) * float(n), 1e-4, 0.01)
from pathlib import Path
for _ in range(25):
    rc._save(Path(path), key, rec)
"""


def test_concurrent_cache_writers_never_leave_a_torn_file(tmp_path):
    """Two processes writing the same entry while a third reads it: every read is complete
    (one fixed temporary name made the writers overwrite each other's half-written files)."""
    path = tmp_path / "receptance-0000000000000000.npz"
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    procs = [subprocess.Popen([sys.executable, "-c", _WRITER, str(path), "k", str(n)], env=env,
                              stderr=subprocess.PIPE, text=True) for n in (1, 2)]
    reads, deadline = 0, time.time() + 120
    while any(p.poll() is None for p in procs) and time.time() < deadline:
        if path.exists():
            rec = rc._load(path, "k")                  # raises on a torn or mixed file
            assert rec is not None and rec.R[0, 0, 0] in (1.0, 2.0)
            reads += 1
    errs = [p.communicate(timeout=60)[1] for p in procs]
    assert all(p.returncode == 0 for p in procs), errs
    assert reads > 0 and not list(tmp_path.glob("*.tmp"))


def test_bad_settings_in_the_environment_are_named(tmp_path, monkeypatch):
    env = {**os.environ, "MBS_CACHE_MAX_MB": "lots", "PYTHONPATH": str(ROOT)}
    r = subprocess.run([sys.executable, "-c", "from mbs.engines.spectral import receptance as r; "
                        "print(r.DISK_LIMIT_BYTES)"], capture_output=True, text=True, env=env)
    assert r.returncode == 0 and "MBS_CACHE_MAX_MB" in r.stderr and r.stdout.strip() == "512000000"
    monkeypatch.setenv("HOME", str(tmp_path))
    monkeypatch.delenv("MBS_DASK_SCHEDULER", raising=False)
    (tmp_path / ".config" / "mbs").mkdir(parents=True)
    (tmp_path / ".config" / "mbs" / "dask.json").write_text("{not json")
    with pytest.raises(sweep.StoreError, match="dask.json"):
        sweep.dask_address(None)


def test_env_baseline_cache_is_bounded(monkeypatch):
    from envs import evaluation as ms
    from mbs.util.cache import BoundedCache
    monkeypatch.setattr(ms, "_BASELINES", BoundedCache(3))      # BASELINES_KEPT = 3
    cond = ms.DesignConditions(engine="newmark", track="rigid", duration=0.05)
    for seed in range(6):
        ms.baseline_metrics(cond, seed)
    assert len(ms._BASELINES) == 3
    assert [s for s in range(6) if ms.baseline_key(cond, s) in ms._BASELINES] == [3, 4, 5]


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
@pytest.mark.parametrize("library", ["numpy", "numba", "scipy"])
@pytest.mark.parametrize("how", ["module", "script"])
def test_ctrl_c_while_the_libraries_load_exits_130_without_a_traceback(library, how):
    import signal
    import time
    cmd = ([sys.executable, "-m", "mbs"] if how == "module"
           else [str(Path(sys.executable).with_name("mbs"))])
    proc = subprocess.Popen(cmd + ["simulate", "--duration", "0.05", "--track", "rigid", "--quiet"],
                            cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    maps = Path(f"/proc/{proc.pid}/maps")
    try:                                 # Ctrl-C once the library's extension modules are loaded
        deadline = time.time() + 30
        while time.time() < deadline and proc.poll() is None and f"/{library}/" not in maps.read_text():
            time.sleep(0.002)
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130 and "Traceback" not in err and "interrupted" in err, err


# --- damaged or odd input files -----------------------------------------------------------------
def _profile_csv(path, x, header="x,z"):
    z = 1e-3 * np.sin(2 * np.pi * np.asarray(x, float) / 7.0)
    path.write_text(header + "\n" + "\n".join(f"{a:.10g},{b:.6g}" for a, b in zip(x, z)) + "\n")
    return path


def test_profile_positions_in_millimetres_or_a_mistyped_position_are_refused(tmp_path):
    from mbs.excitation.measured import read
    mm = _profile_csv(tmp_path / "mm.csv", np.arange(0, 400_000_000, 250.0)[:2000])
    with pytest.raises(ParameterError, match="look like millimetres.*x_mm"):
        read(mm)
    assert read(_profile_csv(tmp_path / "mm_ok.csv", np.arange(0, 500_000, 250.0), "x_mm,z_m")).dx == 0.25
    x = np.arange(0, 400.0, 0.25)
    x[-1] = 1e9                                    # one typo would resample to 4e9 samples
    with pytest.raises(ParameterError, match=r"line 1601: x = 1e\+09 follows 399.5.*mistyped"):
        read(_profile_csv(tmp_path / "typo.csv", x))
    # the file of `mbs irregularity` states its unit in a comment line: a 2 m spacing is metres
    f = tmp_path / "irr.csv"
    from mbs.cli import main
    assert main(["irregularity", "--wavelengths", "8", "200", "--dx", "2", "--length", "2000",
                 "--output", str(f)]) == 0
    assert f.read_text().splitlines()[1] == "x,z" and read(f).dx == 2.0


@pytest.mark.parametrize("how", ["empty", "truncated", "units-not-json", "units-not-dict",
                                 "units-bad-unit", "object-array"])
def test_a_damaged_npz_profile_is_one_line(tmp_path, how):
    from mbs.excitation.measured import read
    f = tmp_path / "p.npz"
    x = np.arange(0, 200.0, 0.25)
    units = {"units-not-json": "{units: m", "units-not-dict": '["m"]',
             "units-bad-unit": '{"units": {"z": "furlong"}}'}.get(how, '{"units": {"x": "m"}}')
    if how == "object-array":
        np.savez(f, x=np.array([object()] * 2, dtype=object), z=x)
    else:
        np.savez(f, x=x, z=1e-3 * np.sin(x), units=np.array(units))
    if how == "empty":
        f.write_bytes(b"")
    elif how == "truncated":
        f.write_bytes(f.read_bytes()[:300])
    with pytest.raises(ParameterError, match="--profile"):
        read(f)
    r = run("simulate", "--engine", "newmark", "--duration", "0.1", "--profile", str(f), "--quiet")
    assert r.returncode == 2 and "Traceback" not in r.stderr and len(r.stderr.strip().splitlines()) == 1


@pytest.mark.parametrize("text,fragment", [('{"Km1": 1' + "0" * 400 + "}", "too large"),
                                           ("[" * 100_000 + "]" * 100_000, "nested too deeply"),
                                           ('{"Km1": 1e6, "Km1": 2e6}', "'Km1' is given twice")])
def test_odd_parameter_files_are_one_line(tmp_path, text, fragment):
    f = tmp_path / "p.json"
    f.write_text(text)
    r = run("params", "--params", str(f))
    assert r.returncode == 2 and fragment in r.stderr and "Traceback" not in r.stderr


def test_a_fifo_in_the_cache_folder_is_skipped_and_replaced(cache, capsys):
    import signal
    folder, calls = cache
    sc = Scenario()
    rc.track_receptance(sc, 600.0)
    (f,) = folder.glob("receptance-*.npz")
    f.unlink()
    os.mkfifo(f)                                       # reading it would block for ever
    rc._MEMORY.clear()
    def blocked(*_):
        raise TimeoutError("the reader blocked on the FIFO")
    previous = signal.signal(signal.SIGALRM, blocked)
    signal.alarm(20)
    try:
        rc.track_receptance(sc, 600.0)
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)
    assert "not a regular file; skipped" in capsys.readouterr().err and f.is_file()
    assert rc.cache_info()["files"] == 1


@pytest.mark.parametrize("part", ["nbi", "nbc"])
def test_a_truncated_numba_kernel_is_rebuilt(tmp_path, part):
    # a tiny kernel cached as numba does it: its index or data file truncated makes numba raise,
    # unless the file is dropped first (what kernel_cache.configure does)
    (tmp_path / "kern.py").write_text("import numba\n@numba.njit(cache=True)\ndef f(x):\n    return 2 * x\n")
    prog = ("import sys, numba; sys.path.insert(0, {d!r}); numba.config.CACHE_DIR = {d!r} + '/nb'\n"
            "{pre}\nimport kern; print(kern.f(21))\n")
    drop = "from mbs.util.kernel_cache import drop_unreadable_kernels as d; print(d({d!r} + '/nb'))"

    def py(pre=""):
        return subprocess.run([sys.executable, "-c", prog.format(d=str(tmp_path), pre=pre.format(d=str(tmp_path)))],
                              capture_output=True, text=True, timeout=120)
    assert py().stdout.split() == ["42"]
    assert py(drop).stdout.split() == ["0", "42"]      # intact files are kept
    (damaged,) = (tmp_path / "nb").rglob(f"*.{part}")
    damaged.write_bytes(damaged.read_bytes()[:-7])
    assert py().returncode != 0                        # numba itself does not recover
    r = py(drop)
    assert r.stdout.split() == ["1", "42"] and "unreadable numba kernel" in r.stderr
    assert py().stdout.split() == ["42"]               # rebuilt


def test_outputs_are_checked_before_the_run_one_file_per_name(tmp_path):
    (tmp_path / "dir").mkdir()
    (tmp_path / "file.txt").write_text("")
    a = str(tmp_path / "a.npz")
    for args, fragment in ((["--output", a, "--json", a], "name the same file"),
                           (["--output", a, "--json", str(tmp_path / "dir/../a.npz")], "name the same file"),
                           (["--output", str(tmp_path / "dir")], "is a folder"),
                           (["--json", str(tmp_path / "dir") + "/"], "is a folder"),
                           (["--output", "/proc/a.npz"], "cannot be written"),
                           (["--engine", "exudyn", "--exudyn-sensors", str(tmp_path / "file.txt")],
                            "not a folder"),
                           (["--engine", "exudyn", "--exudyn-solution", str(tmp_path / "dir") + "/"],
                            "is a folder")):
        r = run("simulate", "--duration", "0.05", "--track", "rigid", "--quiet", *args)
        assert r.returncode == 2 and fragment in r.stderr and "Traceback" not in r.stderr, (args, r.stderr)
        assert "quantity" not in r.stdout                # refused before the run
    assert not Path(a).exists()


@pytest.fixture(scope="module")
def saved_run(tmp_path_factory):
    from mbs import simulate as sim
    path = tmp_path_factory.mktemp("run") / "run.npz"
    sim(Scenario(duration=0.2, track="rigid"), engine="newmark", progress=False).save(path)
    return path


def _variant(src, dst, **change):
    with np.load(src) as d:
        arrays = {k: d[k] for k in d.files}
    arrays.update(change)
    np.savez(dst, **{k: v for k, v in arrays.items() if v is not None})
    return dst


def _damaged_runs(saved_run, tmp_path):
    n = np.load(saved_run)["t"].size
    runs = {"empty": tmp_path / "empty.npz", "truncated": tmp_path / "trunc.npz"}
    runs["empty"].write_bytes(b"")
    runs["truncated"].write_bytes(saved_run.read_bytes()[: saved_run.stat().st_size // 2])
    for name, change in (("zero-length", {"t": np.zeros(0), "carbody_z_disp": np.zeros(0),
                                          "carbody_pitch_disp": np.zeros(0), "motor1_z_acc": np.zeros(0)}),
                         ("scalar-t", {"t": np.array(0.1)}),
                         ("t-of-another-length", {"t": np.arange(n + 7) * 5e-4}),
                         ("nan-signal", {"carbody_z_disp": np.full(n, np.nan), "motor1_z_acc": np.full(n, np.nan)}),
                         ("too-short", {"t": np.zeros(1), "carbody_z_disp": np.zeros(1),
                                        "carbody_pitch_disp": np.zeros(1), "motor1_z_acc": np.zeros(1)}),
                         ("bad-inputs-json", {"inputs_json": np.array("{not json")}),
                         ("odd-inputs-json", {"inputs_json": np.array('{"inputs": {"params": {"Km1": "x"}}}')})):
        runs[name] = _variant(saved_run, tmp_path / f"{name}.npz", **change)
    return runs


def test_compare_and_animate_refuse_damaged_runs_in_one_line(saved_run, tmp_path, capsys):
    from mbs.cli import main                      # in-process: an exception would fail the test
    measured = tmp_path / "measured.csv"
    t = np.arange(400) * 5e-4
    measured.write_text("t,motor1_z_acc\n" + "\n".join(f"{a:g},{np.sin(300 * a):g}" for a in t))
    for name, f in _damaged_runs(saved_run, tmp_path).items():
        if "inputs-json" not in name:
            assert main(["compare", str(measured), str(f), "--signal", "motor1_z_acc"]) == 2, name
            err = capsys.readouterr().err
            assert len(err.strip().splitlines()) == 1 and str(f) in err, (name, err)
        assert main(["animate", str(f), "--out", str(tmp_path / "a.gif")]) == 2, name
        err = capsys.readouterr().err
        assert len(err.strip().splitlines()) == 1 and "animate" in err, (name, err)
        assert not (tmp_path / "a.gif").exists()


def test_animate_says_when_length_runs_past_the_run_and_animates_what_there_is(saved_run, tmp_path):
    import time
    begin = time.perf_counter()
    r = run("animate", str(saved_run), "--out", str(tmp_path / "a.gif"), "--length", "1000",
            "--fps", "10", "--slowdown", "1")
    assert r.returncode == 0 and "runs past the end of the run (0.2 s)" in r.stderr
    assert time.perf_counter() - begin < 60
    from PIL import Image
    assert Image.open(tmp_path / "a.gif").n_frames == 2       # 0.2 s at 10 frames/s


@pytest.mark.parametrize("args,fragment", [(["--set", "Mm=1e-80"], "eigen analysis is inaccurate"),
                                           (["--set", "Km1=1e300"], "static stiffness is singular"),
                                           (["--set", "Km1=0", "--set", "Km2=0"], "zero: Km1, Km2"),
                                           (["--track", "ballasted", "--set", "Kp=0"], "Kp = 0"),
                                           (["--track", "slab", "--set", "Kca=0"], "Kca = 0")])
def test_modes_refuses_what_simulate_refuses(args, fragment):
    r = run("modes", *args)
    assert r.returncode == 2 and fragment in r.stderr and "Traceback" not in r.stderr, r.stderr
    assert "eigenfrequencies" not in r.stdout and "RuntimeWarning" not in r.stderr


def test_the_eigen_check_passes_every_preset_and_car_body():
    from mbs.analysis import modes
    from mbs.physics.paramfiles import load, preset_names
    for name in preset_names():
        p = load(name, (), {}, warn=False).params
        for motor in ("elastic", "lumped", "isolated"):
            for bending in (0, 6):
                assert modes.modal_table(p, motor, "worn", bending)["modes"]
