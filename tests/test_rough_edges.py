"""Rough edges found when the project was tried as a new user would (issue 10, the parts done)."""
import subprocess
import sys

import pytest

from mbs import ParameterError, Parameters


def run(*args):
    return subprocess.run([sys.executable, "-m", "mbs", *args], capture_output=True, text=True)


@pytest.mark.parametrize("option,value", [("--json", "/nonexistent-folder/run.json"),
                                          ("--output", "/tmp/run.txt"),
                                          ("--plot", "/nonexistent-folder/run.png")])
def test_output_paths_are_checked_before_the_run(option, value):
    r = run("simulate", "--engine", "newmark", "--duration", "60", option, value)
    assert r.returncode == 2 and option in r.stderr and "Traceback" not in r.stderr
    assert "quantity" not in r.stdout            # refused before simulating a minute


def test_written_files_are_reported(tmp_path):
    out = tmp_path / "run.json"
    r = run("simulate", "--engine", "newmark", "--duration", "0.2", "--quiet", "--json", str(out))
    assert r.returncode == 0 and f"wrote {out}" in r.stderr and out.exists()


def test_isolated_summary_names_no_track():
    r = run("simulate", "--engine", "newmark", "--duration", "0.2", "--motor", "isolated", "--quiet")
    assert r.returncode == 0
    header = r.stdout.splitlines()[0]
    assert "isolated" in header and "ballasted" not in header and "german" not in header
    assert not any("wheel" in line for line in r.stdout.splitlines()[1:])


@pytest.mark.parametrize("symbol,value,names", [("Lc", 0.5, "Lb"), ("Lb", 100.0, "Lc"), ("Lt", 5.0, "Lt")])
def test_inconsistent_geometry_is_refused(symbol, value, names):
    with pytest.raises(ParameterError, match=names):
        Parameters().replace(**{symbol: value})


def test_short_env_episode_needs_no_discard():
    from envs import MotorSuspensionEnv
    env = MotorSuspensionEnv(engine="newmark", duration=0.5)
    env.reset(seed=0)
    _, reward, terminated, _, info = env.step(env.action_space.sample())
    assert terminated and "error" not in info
    assert info["metrics"]["motor1_z_acc_rms"] > 0


def test_psd_axis_labels(tmp_path, monkeypatch):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from mbs import Scenario, simulate
    labels = []
    real = plt.Figure.savefig

    def spy(fig, *a, **k):
        labels.extend(ax.get_ylabel() for ax in fig.axes)
        return real(fig, *a, **k)
    monkeypatch.setattr(plt.Figure, "savefig", spy)
    simulate(Scenario(duration=0.3), "newmark", progress=False).plot(tmp_path / "p.png")
    psd = [l for l in labels if "PSD" in l]
    assert psd and all("²²" not in l for l in psd) and any("(m/s²)²/Hz" in l for l in psd)


@pytest.mark.parametrize("engine", ["newmark", "exudyn"])
def test_ctrl_c_stops_cleanly(engine):
    """SIGINT once the run is under way (its progress bar has appeared on stderr; a fixed sleep
    could fire before the handler exists on a loaded machine) stops it with rc 130."""
    import re
    import signal
    import threading
    p = subprocess.Popen([sys.executable, "-m", "mbs", "simulate", "--engine", engine,
                          "--duration", "600"], stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True)
    err = []
    started = threading.Event()

    def read_stderr():
        while True:
            ch = p.stderr.read(1)
            if not ch:
                break
            err.append(ch)
            if not started.is_set() and re.search(r"\d+%\|", "".join(err[-200:])):
                started.set()
        started.set()                 # the process ended: let the test see why

    reader = threading.Thread(target=read_stderr, daemon=True)
    reader.start()
    try:
        assert started.wait(timeout=300), "no progress bar within 300 s"
        assert p.poll() is None, (p.returncode, "".join(err)[-500:])
        p.send_signal(signal.SIGINT)
        p.wait(timeout=60)
    finally:
        if p.poll() is None:
            p.kill()
    reader.join(timeout=10)
    out = p.stdout.read()
    err = "".join(err)
    assert p.returncode == 130, (p.returncode, err[-500:])
    assert "interrupted" in err and "Traceback" not in err


def test_help_shows_defaults():
    r = run("simulate", "--help")
    assert r.returncode == 0 and "(default: 250.0)" in r.stdout and "(default: exudyn)" in r.stdout


@pytest.mark.parametrize("argv,fragment", [(["--budget", "0"], "--budget"), (["--speed", "900"], "speed_kmh"),
                                           (["--actions", "Foo"], "actions"), (["--agents", "foo"], "--agents")])
def test_design_search_checks_its_input_before_any_work(argv, fragment):
    r = subprocess.run([sys.executable, "-m", "studies.design_search", *argv], capture_output=True,
                       text=True, timeout=60)
    assert r.returncode == 2 and fragment in r.stderr and "Traceback" not in r.stderr


def test_modal_table_undamped_frequencies_and_overdamped_modes(tmp_path):
    """Undamped eigenfrequencies against an eigen solution written here (numpy's general eig of
    M^-1 K' with K' = K + kH W^T W); overdamped modes apart, with decay rates, not frequencies."""
    import json
    import numpy as np
    from mbs.physics.contact import contact_constant, linearised_stiffness
    from mbs.physics.vehicle import build_vehicle
    out = tmp_path / "modes.json"
    r = run("modes", "--json", str(out))
    assert r.returncode == 0, r.stderr
    table = json.loads(out.read_text())
    p = Parameters()
    veh = build_vehicle(p, "elastic")
    K = veh.K + linearised_stiffness(p.static_wheel_load, contact_constant(p.R)) * veh.wheel.T @ veh.wheel
    w2 = np.sort(np.linalg.eigvals(np.linalg.solve(veh.M, K)).real)
    expect = np.sqrt(w2) / (2 * np.pi)
    assert np.allclose(table["undamped_frequencies_hz"], expect, rtol=1e-8)
    assert len(table["undamped_frequencies_hz"]) == veh.n
    assert table["overdamped"] and all(m["decay_rate_per_s"] > 0 for m in table["overdamped"])
    assert len(table["frequencies_hz"]) == len(table["modes"])
    assert all(0 < m["damping_ratio"] < 1 for m in table["modes"])
    labels = [m["label"] for m in table["modes"]]
    assert any(l.startswith("motors bounce (") and "in phase" in l for l in labels)


def test_closed_stdout_stops_quietly():
    """`mbs simulate | head` with the reader gone: no BrokenPipeError traceback, exit 141 (the
    status of a process killed by SIGPIPE, as Unix tools report it)."""
    import os
    r, w = os.pipe()
    os.close(r)                                      # nobody will read the summary
    p = subprocess.run([sys.executable, "-m", "mbs", "simulate", "--engine", "newmark",
                        "--duration", "0.2", "--quiet"], stdout=w, stderr=subprocess.PIPE,
                       text=True, timeout=120)
    os.close(w)
    assert p.returncode == 141, p.stderr[-500:]
    assert "Traceback" not in p.stderr


@pytest.mark.parametrize("motor", ["elastic", "lumped", "isolated"])
def test_modes_split_by_fore_aft_symmetry(motor):
    """Near-equal pairs (a bogie's local mode, twice) are no longer arbitrary mixtures: every mode
    is symmetric or antisymmetric under the fore-aft mirror, the eigenvalues are those of the
    whole system, and the two members of each pair carry different labels."""
    import numpy as np
    import scipy.linalg

    from mbs.analysis.modes import _system, eigen_analysis
    from mbs.physics.vehicle import mirror
    modes = eigen_analysis(motor=motor)
    veh, K = _system(None, motor, "worn")
    R = mirror(veh.names)
    # the whole system's eigenvalues, solved here without the split
    n = veh.n
    Minv = np.linalg.inv(veh.M)
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-Minv @ K, -Minv @ veh.C]])
    lam = scipy.linalg.eigvals(A)
    ref = np.sort(np.abs(lam[lam.imag >= -1e-9 * np.abs(lam)]))
    got = np.sort([2 * np.pi * m["frequency_hz"] for m in modes])
    assert np.allclose(got, ref, rtol=1e-9)
    assert {m["symmetry"] for m in modes} == {"symmetric", "antisymmetric"}
    assert np.allclose(R @ R, np.eye(n))
    osc = [m for m in modes if not m["overdamped"]]
    for a, b in zip(osc, osc[1:]):
        if abs(a["frequency_hz"] - b["frequency_hz"]) < 1e-3 * a["frequency_hz"] and \
                a["symmetry"] != b["symmetry"]:
            assert a["label"] != b["label"], (a["label"], a["frequency_hz"])


def test_mistyped_option_gets_a_suggestion(capsys):
    from mbs.cli import main
    with pytest.raises(SystemExit) as info:
        main(["simulate", "--sped", "300"])
    assert info.value.code == 2
    assert "--sped: did you mean --speed" in capsys.readouterr().err


def test_exudyn_progress_counts_each_step_once(monkeypatch):
    """The bar ends at the number of steps (it counted the initial state as 500 steps: 20500
    of 20000)."""
    import contextlib
    pytest.importorskip("exudyn")
    from mbs import Scenario
    from mbs.engines.exudyn import build_system, system as exudyn_system
    counted = []

    class Bar:
        def update(self, n=1):
            counted.append(n)

    @contextlib.contextmanager
    def fake_bar(total, desc, enabled=True, unit="step"):
        counted.append(-total)
        yield Bar()
    monkeypatch.setattr(exudyn_system, "progress_bar", fake_bar)
    sc = Scenario(duration=0.6, track="rigid")          # 1200 steps, not a multiple of 500
    system = build_system(sc)
    system.solve(progress=True)
    system.release()
    assert counted[0] == -sc.steps and sum(counted[1:]) == sc.steps


@pytest.mark.parametrize("engine", ["newmark", "spectral"])
def test_plots_read_in_units_and_bands(engine, tmp_path, monkeypatch):
    """PSDs over each signal's band (the car body's 0.5-40 Hz), forces in kN, the clearance in
    mm, units in the titles (issue 27, item 8)."""
    import matplotlib.figure
    from mbs import Scenario, simulate
    figures = []
    saved = matplotlib.figure.Figure.savefig
    monkeypatch.setattr(matplotlib.figure.Figure, "savefig",
                        lambda self, *a, **kw: (figures.append(self), saved(self, *a, **kw))[1])
    res = simulate(Scenario(duration=2.0), engine, progress=False)
    res.plot(str(tmp_path / "p.png"))
    axes = figures[0].axes
    labels = {ax.get_ylabel(): ax for ax in axes}
    if engine == "spectral":           # one PSD per signal, its name in the label
        car = next(ax for y, ax in labels.items() if y.startswith("carbody_z_acc"))
    else:                              # rows of (history, PSD)
        car = next(axes[i + 1] for i in range(0, len(axes), 2)
                   if axes[i].get_ylabel().startswith("carbody_z_acc"))
    assert car.get_xlim()[0] == pytest.approx(0.5) and car.get_xlim()[1] <= 40.0
    assert any("kN" in y for y in labels) and not any("[N]" in y or "(N)" in y for y in labels)
    assert any("clearance" in y and "mm" in y for y in labels)
    assert all(any(u in ax.get_title() for u in ("m/s²", "rad/s²", "mm", "kN"))
               for ax in axes if ax.get_title())


def test_run_file_messages_name_what_is_wrong(tmp_path, capsys):
    """animate on a CSV says what it needs (not numpy's allow_pickle text); a mistyped signal
    gets the close names, not a complaint about the file (issue 27, item 9)."""
    from mbs.cli import main
    csv, npz = tmp_path / "run.csv", tmp_path / "run.npz"
    assert main(["simulate", "--engine", "newmark", "--duration", "0.1", "--quiet",
                 "--output", str(csv)]) == 0
    assert main(["simulate", "--engine", "newmark", "--duration", "0.1", "--quiet",
                 "--output", str(npz)]) == 0
    capsys.readouterr()
    assert main(["animate", str(csv), "--out", str(tmp_path / "a.gif")]) == 2
    err = capsys.readouterr().err
    assert "not a run's .npz" in err and "allow_pickle" not in err
    assert main(["compare", str(csv), str(npz), "--signal", "motor1_z_ac"]) == 2
    assert "did you mean motor1_z_acc" in capsys.readouterr().err
