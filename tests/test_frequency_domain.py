"""Unbalance-only steady state on the rigid track against the frequency response of the
linearised model (contact springs 1.5 P0^(1/3)/G), solved here independently of the engine.

The average-acceleration Newmark scheme is the trapezoidal rule, whose steady state under a
sampled harmonic load is exactly the continuous FRF evaluated at the warped frequency
w~ = (2/dt) tan(w dt / 2): that comparison is tight. At a fine step the scheme must also approach
the continuous FRF at w itself.
"""
import numpy as np
import pytest

from mbs import Parameters, Scenario, simulate
from mbs.physics.contact import contact_constant, linearised_stiffness
from mbs.physics.vehicle import IDX, build_vehicle


def frf_acceleration(p, motor, omega_eval):
    veh = build_vehicle(p, motor)
    K = veh.K.copy()
    if veh.has_wheels:
        K += linearised_stiffness(p.static_wheel_load, contact_constant(p.R)) * veh.wheel.T @ veh.wheel
    F = p.Mm * p.e * veh.f_unbalance  # amplitude per unit omega^2
    X = np.linalg.solve(K - omega_eval**2 * veh.M + 1j * omega_eval * veh.C, F)
    return -omega_eval**2 * (veh.T @ X)  # full coordinates, complex acceleration per unit omega^2


def steady_amplitude(res, name, omega, last):
    """Complex amplitude at omega by least squares over the last ``last`` seconds."""
    w = res.t >= res.t[-1] - last
    t, y = res.t[w], res.signal(name)[w]
    A = np.column_stack([np.cos(omega * t), -np.sin(omega * t), np.ones_like(t)])
    c = np.linalg.lstsq(A, y, rcond=None)[0]
    return c[0] + 1j * c[1]


@pytest.mark.parametrize("engine", ["newmark", "exudyn"])
@pytest.mark.parametrize("motor", ["elastic", "lumped", "isolated"])
@pytest.mark.parametrize("omega", [300.0, 490.0])
def test_steady_state_equals_warped_frf(motor, omega, engine):
    p = Parameters()
    dt = 5e-4
    res = simulate(Scenario(params=p, track="rigid", irregularity="none", motor=motor,
                            rotor_speed=omega, duration=14.0, dt=dt), engine=engine, progress=False)
    w_tilde = 2 / dt * np.tan(omega * dt / 2)
    expect = frf_acceleration(p, motor, w_tilde) * omega**2
    for coord, name in [("zm1", "motor1_z_acc"), ("bm1", "motor1_pitch_acc"),
                        ("zt1", "frame1_z_acc"), ("zc", "carbody_z_acc")]:
        got = steady_amplitude(res, name, omega, 2.0)
        ref = expect[IDX[coord]]
        if abs(ref) < 1e-9:
            assert abs(got) < 1e-6
            continue
        assert abs(got - ref) / abs(ref) < 1e-5, (name, got, ref)


def test_fine_step_approaches_continuous_frf():
    p = Parameters()
    omega, dt = 490.0, 1e-4
    res = simulate(Scenario(params=p, track="rigid", irregularity="none", rotor_speed=omega,
                            duration=12.0, dt=dt), engine="newmark", progress=False)
    expect = frf_acceleration(p, "elastic", omega) * omega**2
    got = steady_amplitude(res, "motor1_z_acc", omega, 1.0)
    assert abs(got - expect[IDX["zm1"]]) / abs(expect[IDX["zm1"]]) < 2e-3
