"""Discretisation convergence: time step and rail modes (see docs/model.md for the full study)."""
import numpy as np
import pytest

from mbs import Scenario, simulate
from mbs.physics.scenario import DEFAULT_MODES_PER_SLEEPER, DEFAULT_SLEEPERS


def sleeper_force_amplitude(sc):
    """Amplitude (N) of the wheel-1 force at the sleeper-passing frequency on a smooth track."""
    res = simulate(sc.replace(irregularity="none", discard=0.4), engine="newmark", progress=False)
    w = res.window
    om = 2 * np.pi * sc.speed / sc.params.ls
    t, y = res.t[w], res.signal("wheel1_force")[w]
    A = np.column_stack([np.cos(om * t), np.sin(om * t), np.ones_like(t)])
    c = np.linalg.lstsq(A, y, rcond=None)[0]
    return np.hypot(c[0], c[1])


def test_time_step_convergence_second_order():
    base = Scenario(duration=1.2, discard=0.2, seed=2)
    vals = {dt: simulate(base.replace(dt=dt), engine="newmark", progress=False).metrics()
            for dt in (1e-3, 5e-4, 2.5e-4)}
    for key in ("motor1_z_acc_rms", "motor1_pitch_acc_rms"):
        a, b, c = (vals[dt][key] for dt in (1e-3, 5e-4, 2.5e-4))
        # halving dt shrinks the change by about four (second order); at least by three
        assert abs(b - c) < abs(a - b) / 3, key
    for key in ("motor1_z_acc_rms", "motor1_pitch_acc_rms", "carbody_z_acc_rms", "wheel1_force_max"):
        b, c = vals[5e-4][key], vals[2.5e-4][key]
        assert abs(b - c) / abs(c) < 0.01, key  # the default step is within 1% of half of it


def test_default_modes_resolve_sleeper_passing():
    n = DEFAULT_SLEEPERS
    sc = Scenario(speed_kmh=250, duration=1.0)
    f = {m: sleeper_force_amplitude(sc.replace(n_modes=m * n)) for m in (1, DEFAULT_MODES_PER_SLEEPER, 4)}
    assert f[DEFAULT_MODES_PER_SLEEPER] == pytest.approx(f[4], rel=0.01)
    assert f[1] < 0.5 * f[4]  # one mode per bay misses the sleeper-passing force


def test_window_length_converged():
    sc = Scenario(speed_kmh=250, duration=1.0)
    a = sleeper_force_amplitude(sc)
    b = sleeper_force_amplitude(sc.replace(n_sleepers=100))
    assert a == pytest.approx(b, rel=0.01)
