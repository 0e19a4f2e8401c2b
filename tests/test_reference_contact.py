"""The Hertz contact against the published law and hand-worked numbers.

Source: the contact constant of Zhai (W. Zhai, Vehicle-Track Coupled Dynamics, Springer 2020,
Sec. 2.4; also Zhai, Wang & Lin, J. Sound Vib. 270 (2004) 673-683), as the reference paper
prints it under Eq. (21): P = (delta / G)^(3/2) for delta >= 0, else 0, with
G = 3.86 R^-0.115 x 1e-8 m/N^(2/3) for a worn (wear-type) tread and
G = 4.57 R^-0.149 x 1e-8 for a conical tread, R the wheel radius in m (Table 1: R = 0.4575 m,
"the wheel tread type of the train is wear type").

The numbers below are worked by hand (log tables style, four to five digits):
ln 0.4575 = -0.78198; worn: exp(0.115 x 0.78198) = 1.09409, G = 4.2232e-8;
conical: exp(0.149 x 0.78198) = 1.12357, G = 5.1347e-8.
P0 = 9.81 (17000/4 + 1500/2 + 700 + 220) = 58 075.2 N; P0^(2/3) = 1499.66;
delta0 = G P0^(2/3) = 6.3334e-5 m; k_H = 1.5 P0^(1/3) / G = 1.5 x 38.725 / 4.2232e-8 = 1.3755e9 N/m.
P(1e-4 m) = (1e-4 / 4.2232e-8)^1.5 = 2367.9^1.5 = 115 222 N.
"""
import numpy as np
import pytest

from mbs import Scenario, build
from mbs.physics import contact

R = 0.4575


def test_contact_constant_worn_and_conical_tread():
    assert contact.contact_constant(R, "worn") == pytest.approx(4.2232e-8, rel=2e-5)
    assert contact.contact_constant(R, "conical") == pytest.approx(5.1347e-8, rel=2e-5)
    # the law in R, at other radii
    for r in (0.42, 0.43, 0.46, 0.5):
        assert contact.contact_constant(r, "worn") == pytest.approx(3.86e-8 * r ** -0.115, rel=1e-12)
        assert contact.contact_constant(r, "conical") == pytest.approx(4.57e-8 * r ** -0.149, rel=1e-12)


@pytest.mark.parametrize("delta,force", [(1e-5, 3643.65), (5e-5, 40737.2), (1e-4, 115222.3),
                                         (6.3334e-5, 58075.2)])
def test_hertz_force_at_hand_worked_points(delta, force):
    G = 4.2232066e-8
    assert contact.hertz_force(delta, G) == pytest.approx(force, rel=1e-4)
    assert contact.hertz_forces(np.array([delta]), G)[0] == pytest.approx(force, rel=1e-4)


def test_no_tension_and_tangent():
    G = contact.contact_constant(R)
    assert contact.hertz_force(0.0, G) == 0.0 and contact.hertz_force(-1e-4, G) == 0.0
    assert contact.hertz_stiffness(-1e-4, G) == 0.0
    for d in (1e-6, 3e-5, 1e-4, 5e-4):
        h = d * 1e-6
        fd = (contact.hertz_force(d + h, G) - contact.hertz_force(d - h, G)) / (2 * h)
        assert contact.hertz_stiffness(d, G) == pytest.approx(fd, rel=1e-6)
        assert contact.hertz_stiffness(d, G) == pytest.approx(1.5 * d**0.5 / G**1.5, rel=1e-12)


def test_static_compression_and_linearised_stiffness_at_the_paper_wheel_load():
    G = contact.contact_constant(R)
    P0 = 58075.2
    assert contact.static_compression(P0, G) == pytest.approx(6.3334e-5, rel=1e-4)
    assert contact.linearised_stiffness(P0, G) == pytest.approx(1.3755e9, rel=1e-4)
    # and what the model uses: the worn tread of Table 1, the wheel sitting delta0 into the rail
    model = build(Scenario(track="rigid", irregularity="none", duration=0.01))
    assert model.G == pytest.approx(4.2232e-8, rel=2e-5)
    assert model.P0 == pytest.approx(P0, abs=0.01)
    x = dict(zip(model.vehicle.names, model.q_ref))
    for i in (1, 2, 3, 4):
        assert x[f"zw{i}"] == pytest.approx(6.3334e-5, rel=1e-4)
