"""The travelling track window against a track long enough for the whole run."""
import numpy as np

from mbs import Scenario, simulate
from mbs.physics.scenario import DEFAULT_SLEEPERS


def nrms(a, b):
    return np.sqrt(np.mean((a - b) ** 2)) / np.sqrt(np.mean(b**2))


def test_window_matches_long_track():
    base = Scenario(speed_kmh=250, duration=1.0, seed=4)
    run_length = base.speed * base.duration
    long_n = int(np.ceil((base.span + run_length + 2 * 7.5) / base.params.ls))
    win = simulate(base, engine="newmark", progress=False)
    ref = simulate(base.replace(recycle_track=False, n_sleepers=long_n), engine="newmark", progress=False)
    assert ref.inputs["n_sleepers"] > 2.5 * DEFAULT_SLEEPERS
    skip = ref.t > 0.05
    for name in ["wheel1_force", "wheel4_force"]:
        a, b = win.signal(name)[skip], ref.signal(name)[skip]
        assert nrms(a - a.mean(), b - b.mean()) < 0.02, name
    for name in ["motor1_z_acc", "frame1_z_acc", "carbody_z_acc", "rail1_deflection"]:
        assert nrms(win.signal(name)[skip], ref.signal(name)[skip]) < 0.01, name
