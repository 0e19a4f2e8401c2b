"""`mbs animate`: a side-view animation from a saved run (any time-domain engine)."""
from __future__ import annotations

import numpy as np
import pytest

from mbs.cli import main


def test_animate_gif_from_a_newmark_run(tmp_path, capsys):
    npz, gif = tmp_path / "run.npz", tmp_path / "run.gif"
    assert main(["simulate", "--engine", "newmark", "--duration", "0.1", "--quiet",
                 "--output", str(npz)]) == 0
    assert "inputs_json" in np.load(npz).files
    assert main(["animate", str(npz), "--out", str(gif), "--length", "0.05", "--fps", "10",
                 "--slowdown", "10"]) == 0
    from PIL import Image
    im = Image.open(gif)
    assert im.n_frames == 5 and im.size[0] >= 1200          # motors (0.7 m) a few dozen px long
    frame = np.asarray(im.convert("RGB"))
    # the motors' green (alpha 0.9 on white): four boxes of ~27 x 17 px, not hidden by the wheels
    motor_green = np.all(np.abs(frame.astype(int) - [89, 191, 111]) < 30, axis=-1)
    assert motor_green.sum() > 4 * 150
    legend_side = frame[:, int(0.85 * frame.shape[1]):]
    assert (legend_side.min(axis=-1) < 100).any()            # the legend's text
    assert "displacements x" in capsys.readouterr().err
    # a stated factor is used as given
    from mbs.analysis.animate import animate
    assert animate(npz, tmp_path / "b.gif", exaggeration=200.0, fps=2, slowdown=1, length=0.05) == 200.0


def test_animate_refuses_bad_input(tmp_path, capsys):
    bad = tmp_path / "x.npz"
    np.savez(bad, a=np.zeros(3))
    assert main(["animate", str(bad), "--out", str(tmp_path / "x.gif")]) == 2
    assert "missing" in capsys.readouterr().err
    assert main(["animate", str(bad), "--out", str(tmp_path / "x.avi")]) == 2


def test_newton_options_are_for_the_exudyn_engine(tmp_path, capsys):
    assert main(["simulate", "--engine", "newmark", "--newton", "exudyn", "--duration", "0.01"]) == 2
    assert "--newton applies to the exudyn engine only" in capsys.readouterr().err
    assert main(["simulate", "--engine", "newmark", "--exudyn-sensors", str(tmp_path),
                 "--duration", "0.01"]) == 2


def test_exudyn_cli_writes_sensors_and_solution(tmp_path):
    pytest.importorskip("exudyn")
    sol, sens = tmp_path / "sol.txt", tmp_path / "sensors"
    assert main(["simulate", "--engine", "exudyn", "--newton", "accelerated", "--duration", "0.02",
                 "--track", "rigid", "--quiet", "--exudyn-solution", str(sol),
                 "--exudyn-sensors", str(sens)]) == 0
    from exudyn.utilities import LoadSolutionFile
    assert LoadSolutionFile(str(sol))["nRows"] == 21          # a row per 1 ms of the 20 ms run
    assert (sens / "sensor_carbody_acc.txt").stat().st_size > 0
    assert (sens / "sensor_wheel_forces.txt").stat().st_size > 0
