"""Shock load cases (mbs.shock): the defects they contain, the time step's convergence of the
peak outputs, and the spectral engine refused."""
import pytest

from mbs import Parameters, shock
from mbs.util.errors import ParameterError


def test_cases_are_the_stated_defects():
    p = Parameters()
    flat = shock.shock_scenario(p, "flat", 250.0)
    assert flat.wheel_flats == ((1, 0.04, "sharp"),) and flat.irregularity == "none"
    assert flat.rotor_speed == 0.0 and flat.dt == 1e-4
    joint = shock.shock_scenario(p, "joint", 250.0)
    (x, depth, length, shape), = joint.rail_dips
    assert (depth, length, shape) == (5e-3, 2.0, "joint") and 4 * depth / length == pytest.approx(0.01)
    with pytest.raises(ParameterError, match="shock case must be one of"):
        shock.shock_scenario(p, "crack", 250.0)
    with pytest.raises(ParameterError, match="time-domain engine"):
        shock.run(p, "joint", 250.0, engine="spectral")


@pytest.mark.parametrize("case", shock.CASES)
def test_peak_hanger_force_and_motor_acceleration_converged_at_the_default_step(case):
    """Halving dt from 0.1 ms moves the peak hanger forces and motor accelerations by < 1 %."""
    change = shock.convergence(Parameters(), case, 300.0)
    for key in (f"{case}_km1_force_peak", f"{case}_km2_force_peak", f"{case}_motor_z_acc_peak"):
        assert abs(change[key]) < 0.01, (key, change[key])
