"""The vehicle's M, K, C and static equilibrium against references written here from the sources.

Nothing here uses the project's connectors, reduction matrices or stamping: the equations of
motion are typed below from the paper (Eqs. 1-18 of the reference paper on frame-mounted traction
motors), as generalised forces F(x, xdot) over the 18 coordinates of mbs.physics.vehicle.COORDS, and
every column of K and C is read off as K e_j = -F(e_j, 0), C e_j = -F(0, e_j). The car body's
bending modes come from the free-free beam written here (Blevins' roots, the textbook shape).

Where the printed equations are wrong (typesetting), the derived form is used; each place is
marked "PRINTED:" below. The same list is in docs/model.md ("Departures from the printed
equations"):
* Eqs. (3)-(6), (12), (16), (18): dots missing in damping terms, e.g. Eq. (3)
  C_pz(z_t1 + L_t beta_t1' - z_w2'), Eq. (5) C_m2[z_t2 - (..) beta_t2 - z_m3' ..] and
  C_sz(z_t2 - z_c' - L_c beta_c'), Eq. (16) C_m2[z_m3 + L_2 beta_m3' - z_t2 ..]: damping acts
  on velocities.
* Eq. (13): the bracket of the K_m2 term closes after -K_mb(z_m2 - z_w2), which would multiply
  the bearing force by K_m2; it is a separate term.
* Eq. (15): K_mb(z_m3 - z_w1); motor 3 sits on wheelset 3: K_mb(z_m3 - z_w3).
* Eqs. (7)-(10): K_H(z_w - z_v) beside the Hertz force P(t) would count the contact twice; the
  contact is not part of the vehicle's K (mbs.physics.contact), and neither is P0 (gravity is a load).
"""
import math

import numpy as np
import pytest

from mbs import Parameters, Scenario, build
from mbs.physics.parameters import GRAVITY
from mbs.physics.vehicle import COORDS, build_vehicle

P = Parameters()


def paper_forces(p, x, v, bend=None):
    """Generalised forces (N, N m) of the suspension on each coordinate, Eqs. (1)-(18).

    x, v: displacements and velocities over COORDS (z down, pitch nose-up). ``bend``: optional
    (u_front, u_rear, ud_front, ud_rear, phi_front, phi_rear, qk, qkd, mass_k, omega_k) of a
    flexible car body; then the car body points over the secondary suspensions move by
    z_c -/+ L_c beta_c + sum_k phi_k(+-L_c) q_k instead of z_c -/+ L_c beta_c.
    """
    X = dict(zip(COORDS, x))
    V = dict(zip(COORDS, v))
    zc, bc = X["zc"], X["bc"]
    zt1, bt1, zt2, bt2 = X["zt1"], X["bt1"], X["zt2"], X["bt2"]
    zw1, zw2, zw3, zw4 = X["zw1"], X["zw2"], X["zw3"], X["zw4"]
    zm1, bm1, zm2, bm2 = X["zm1"], X["bm1"], X["zm2"], X["bm2"]
    zm3, bm3, zm4, bm4 = X["zm3"], X["bm3"], X["zm4"], X["bm4"]
    dzc, dbc = V["zc"], V["bc"]
    dzt1, dbt1, dzt2, dbt2 = V["zt1"], V["bt1"], V["zt2"], V["bt2"]
    dzw1, dzw2, dzw3, dzw4 = V["zw1"], V["zw2"], V["zw3"], V["zw4"]
    dzm1, dbm1, dzm2, dbm2 = V["zm1"], V["bm1"], V["zm2"], V["bm2"]
    dzm3, dbm3, dzm4, dbm4 = V["zm3"], V["bm3"], V["zm4"], V["bm4"]
    Kpz, Cpz, Ksz, Csz = p.Kpz, p.Cpz, p.Ksz, p.Csz
    Km1, Cm1, Km2, Cm2, Kmb = p.Km1, p.Cm1, p.Km2, p.Cm2, p.Kmb
    Lc, Lt, Lb, L1, L2 = p.Lc, p.Lt, p.Lb, p.L1, p.L2
    D = Lb - L1 - L2                       # (L_b - L_1 - L_2), crossbeam point

    # car body points over the secondary suspensions (front bogie at +Lc, rear at -Lc)
    uf, ur = zc - Lc * bc, zc + Lc * bc
    duf, dur = dzc - Lc * dbc, dzc + Lc * dbc
    if bend is not None:
        uf, ur, duf, dur = uf + bend[0], ur + bend[1], duf + bend[2], dur + bend[3]

    F = {}
    # (1) car body bounce
    F["zc"] = (-Ksz * (uf - zt1) - Csz * (duf - dzt1)
               - Ksz * (ur - zt2) - Csz * (dur - dzt2))
    # (2) car body pitch
    F["bc"] = (Ksz * (uf - zt1) + Csz * (duf - dzt1)
               - Ksz * (ur - zt2) - Csz * (dur - dzt2)) * Lc
    # (3) front frame bounce; PRINTED: C_pz(z_t1 + L_t beta_t1' - z_w2') etc. without dots
    F["zt1"] = (-Kpz * (zt1 + Lt * bt1 - zw2) - Cpz * (dzt1 + Lt * dbt1 - dzw2)
                - Km1 * (zt1 - Lb * bt1 - zm1 + L1 * bm1) - Kpz * (zt1 - Lt * bt1 - zw1)
                - Cm1 * (dzt1 - Lb * dbt1 - dzm1 + L1 * dbm1) - Cpz * (dzt1 - Lt * dbt1 - dzw1)
                - Csz * (dzt1 - duf) - Km2 * (zt1 - D * bt1 - zm1 - L2 * bm1)
                - Cm2 * (dzt1 - D * dbt1 - dzm1 - L2 * dbm1)
                - Km2 * (zt1 + D * bt1 - zm2 + L2 * bm2)
                - Cm2 * (dzt1 + D * dbt1 - dzm2 + L2 * dbm2)
                - Km1 * (zt1 + Lb * bt1 - zm2 - L1 * bm2) - Ksz * (zt1 - uf)
                - Cm1 * (dzt1 + Lb * dbt1 - dzm2 - L1 * dbm2))
    # (4) front frame pitch; PRINTED: dots missing in the C terms
    F["bt1"] = (Kpz * (zt1 - Lt * bt1 - zw1) * Lt + Cpz * (dzt1 - Lt * dbt1 - dzw1) * Lt
                - Kpz * (zt1 + Lt * bt1 - zw2) * Lt - Cpz * (dzt1 + Lt * dbt1 - dzw2) * Lt
                + Km1 * (zt1 - Lb * bt1 - zm1 + L1 * bm1) * Lb
                + Cm1 * (dzt1 - Lb * dbt1 - dzm1 + L1 * dbm1) * Lb
                - Km1 * (zt1 + Lb * bt1 - zm2 - L1 * bm2) * Lb
                - Cm1 * (dzt1 + Lb * dbt1 - dzm2 - L1 * dbm2) * Lb
                + Km2 * (zt1 - D * bt1 - zm1 - L2 * bm1) * D
                + Cm2 * (dzt1 - D * dbt1 - dzm1 - L2 * dbm1) * D
                - Km2 * (zt1 + D * bt1 - zm2 + L2 * bm2) * D
                - Cm2 * (dzt1 + D * dbt1 - dzm2 + L2 * dbm2) * D)
    # (5) rear frame bounce; PRINTED: C_m1(z_t2 - L_b beta_t2' ..), C_m2[z_t2 - (..) beta_t2 ..],
    # C_sz(z_t2 - z_c' - L_c beta_c') without dots
    F["zt2"] = (-Kpz * (zt2 - Lt * bt2 - zw3) - Cpz * (dzt2 - Lt * dbt2 - dzw3)
                - Km1 * (zt2 - Lb * bt2 - zm3 + L1 * bm3) - Kpz * (zt2 + Lt * bt2 - zw4)
                - Cm1 * (dzt2 - Lb * dbt2 - dzm3 + L1 * dbm3) - Cpz * (dzt2 + Lt * dbt2 - dzw4)
                - Km2 * (zt2 - D * bt2 - zm3 - L2 * bm3)
                - Cm2 * (dzt2 - D * dbt2 - dzm3 - L2 * dbm3)
                - Km2 * (zt2 + D * bt2 - zm4 + L2 * bm4)
                - Cm2 * (dzt2 + D * dbt2 - dzm4 + L2 * dbm4)
                - Km1 * (zt2 + Lb * bt2 - zm4 - L1 * bm4) - Ksz * (zt2 - ur)
                - Csz * (dzt2 - dur) - Cm1 * (dzt2 + Lb * dbt2 - dzm4 - L1 * dbm4))
    # (6) rear frame pitch
    F["bt2"] = (Kpz * (zt2 - Lt * bt2 - zw3) * Lt + Cpz * (dzt2 - Lt * dbt2 - dzw3) * Lt
                - Kpz * (zt2 + Lt * bt2 - zw4) * Lt - Cpz * (dzt2 + Lt * dbt2 - dzw4) * Lt
                + Km1 * (zt2 - Lb * bt2 - zm3 + L1 * bm3) * Lb
                + Cm1 * (dzt2 - Lb * dbt2 - dzm3 + L1 * dbm3) * Lb
                - Km1 * (zt2 + Lb * bt2 - zm4 - L1 * bm4) * Lb
                - Cm1 * (dzt2 + Lb * dbt2 - dzm4 - L1 * dbm4) * Lb
                + Km2 * (zt2 - D * bt2 - zm3 - L2 * bm3) * D
                + Cm2 * (dzt2 - D * dbt2 - dzm3 - L2 * dbm3) * D
                - Km2 * (zt2 + D * bt2 - zm4 + L2 * bm4) * D
                - Cm2 * (dzt2 + D * dbt2 - dzm4 + L2 * dbm4) * D)
    # (7)-(10) wheelsets, the suspension part (PRINTED: K_H(z_w - z_v) and P0 - P(t) are the
    # contact and the static load, not the vehicle's K)
    F["zw1"] = (-Kpz * (zw1 - zt1 + Lt * bt1) - Cpz * (dzw1 - dzt1 + Lt * dbt1)
                - Kmb * (zw1 - zm1))
    F["zw2"] = (-Kpz * (zw2 - zt1 - Lt * bt1) - Cpz * (dzw2 - dzt1 - Lt * dbt1)
                - Kmb * (zw2 - zm2))
    F["zw3"] = (-Kpz * (zw3 - zt2 + Lt * bt2) - Cpz * (dzw3 - dzt2 + Lt * dbt2)
                - Kmb * (zw3 - zm3))
    F["zw4"] = (-Kpz * (zw4 - zt2 - Lt * bt2) - Cpz * (dzw4 - dzt2 - Lt * dbt2)
                - Kmb * (zw4 - zm4))
    # (11) motor 1 bounce (the unbalance M_m e w^2 cos(w t) is a load, not in K)
    F["zm1"] = (-Km1 * (zm1 - L1 * bm1 - zt1 + Lb * bt1)
                - Km2 * (zm1 + L2 * bm1 - zt1 + D * bt1) - Kmb * (zm1 - zw1)
                - Cm2 * (dzm1 + L2 * dbm1 - dzt1 + D * dbt1)
                - Cm1 * (dzm1 - L1 * dbm1 - dzt1 + Lb * dbt1))
    # (12) motor 1 pitch; PRINTED: C_m1(z_m1 - L_1 beta_m1' ..) without the dot on z_m1
    F["bm1"] = (Km1 * (zm1 - L1 * bm1 - zt1 + Lb * bt1) * L1
                + Cm1 * (dzm1 - L1 * dbm1 - dzt1 + Lb * dbt1) * L1
                - Km2 * (zm1 + L2 * bm1 - zt1 + D * bt1) * L2
                - Cm2 * (dzm1 + L2 * dbm1 - dzt1 + D * dbt1) * L2)
    # (13) motor 2 bounce; PRINTED: -K_mb(z_m2 - z_w2) inside the K_m2 bracket
    F["zm2"] = (-Km1 * (zm2 + L1 * bm2 - zt1 - Lb * bt1)
                - Km2 * (zm2 - L2 * bm2 - zt1 - D * bt1) - Kmb * (zm2 - zw2)
                - Cm2 * (dzm2 - L2 * dbm2 - dzt1 - D * dbt1)
                - Cm1 * (dzm2 + L1 * dbm2 - dzt1 - Lb * dbt1))
    # (14) motor 2 pitch
    F["bm2"] = (-Km1 * (zm2 + L1 * bm2 - zt1 - Lb * bt1) * L1
                + Cm2 * (dzm2 - L2 * dbm2 - dzt1 - D * dbt1) * L2
                + Km2 * (zm2 - L2 * bm2 - zt1 - D * bt1) * L2
                - Cm1 * (dzm2 + L1 * dbm2 - dzt1 - Lb * dbt1) * L1)
    # (15) motor 3 bounce; PRINTED: K_mb(z_m3 - z_w1)
    F["zm3"] = (-Km1 * (zm3 - L1 * bm3 - zt2 + Lb * bt2)
                - Km2 * (zm3 + L2 * bm3 - zt2 + D * bt2) - Kmb * (zm3 - zw3)
                - Cm2 * (dzm3 + L2 * dbm3 - dzt2 + D * dbt2)
                - Cm1 * (dzm3 - L1 * dbm3 - dzt2 + Lb * dbt2))
    # (16) motor 3 pitch; PRINTED: C_m2[z_m3 + L_2 beta_m3' - z_t2 ..], C_m1(z_m3 ..) without dots
    F["bm3"] = (Km1 * (zm3 - L1 * bm3 - zt2 + Lb * bt2) * L1
                - Cm2 * (dzm3 + L2 * dbm3 - dzt2 + D * dbt2) * L2
                - Km2 * (zm3 + L2 * bm3 - zt2 + D * bt2) * L2
                + Cm1 * (dzm3 - L1 * dbm3 - dzt2 + Lb * dbt2) * L1)
    # (17) motor 4 bounce
    F["zm4"] = (-Km1 * (zm4 + L1 * bm4 - zt2 - Lb * bt2)
                - Km2 * (zm4 - L2 * bm4 - zt2 - D * bt2) - Kmb * (zm4 - zw4)
                - Cm2 * (dzm4 - L2 * dbm4 - dzt2 - D * dbt2)
                - Cm1 * (dzm4 + L1 * dbm4 - dzt2 - Lb * dbt2))
    # (18) motor 4 pitch; PRINTED: C terms without dots
    F["bm4"] = (-Km1 * (zm4 + L1 * bm4 - zt2 - Lb * bt2) * L1
                + Km2 * (zm4 - L2 * bm4 - zt2 - D * bt2) * L2
                - Cm1 * (dzm4 + L1 * dbm4 - dzt2 - Lb * dbt2) * L1
                + Cm2 * (dzm4 - L2 * dbm4 - dzt2 - D * dbt2) * L2)
    return np.array([F[c] for c in COORDS])


def reference_matrices(p):
    """K and C (18 x 18) of the elastic vehicle from the hand-typed equations of motion."""
    n = len(COORDS)
    K = np.zeros((n, n))
    C = np.zeros((n, n))
    zero = np.zeros(n)
    for j in range(n):
        e = np.zeros(n)
        e[j] = 1.0
        K[:, j] = -paper_forces(p, e, zero)
        C[:, j] = -paper_forces(p, zero, e)
    return K, C


def reference_mass(p):
    return np.diag([p.Mc, p.Jc, p.Mt, p.Jt, p.Mt, p.Jt, p.Mw, p.Mw, p.Mw, p.Mw,
                    p.Mm, p.Jm, p.Mm, p.Jm, p.Mm, p.Jm, p.Mm, p.Jm])


def test_vehicle_parameters_are_table_1():
    """The defaults are the paper's Table 1 (its J_c, J_t, J_m printed as I_c, I_t, I_m, K_mb as
    K_mh and L_b as L_h)."""
    table = {"Mc": 17000.0, "Mt": 1500.0, "Mw": 700.0, "Mm": 220.0, "Jc": 1138500.0,
             "Jt": 1355.0, "Jm": 13.7, "Cpz": 30000.0, "Csz": 40000.0, "Cm1": 100.0, "Cm2": 100.0,
             "Kpz": 275000.0, "Ksz": 200000.0, "Kmb": 1.0e4, "Km1": 1.0e6, "Km2": 1.0e6,
             "Lc": 9.0, "Lt": 1.2, "L1": 0.3, "L2": 0.5, "Lb": 1.8, "R": 0.4575, "e": 1.5e-4}
    assert {s: getattr(P, s) for s in table} == table
    assert GRAVITY == 9.81


# a design far from the defaults, with every length and stiffness distinct, so that a swapped
# symbol or a sign cannot hide behind a coincidence (Km1 = Km2, Cm1 = Cm2 by default)
ODD = Parameters().replace(Km1=1.3e6, Km2=0.7e6, Cm1=170.0, Cm2=90.0, Kmb=2.3e4, Kpz=3.1e5,
                           Cpz=2.7e4, Ksz=2.2e5, Csz=3.3e4, L1=0.27, L2=0.55, Lb=1.85, Lt=1.25,
                           Lc=9.3)


def _rows_agree(A, B, names, what, rtol=1e-12):
    scale = np.abs(B).max(axis=1, keepdims=True)
    bad = np.abs(A - B) > rtol * scale
    rows = sorted({names[i] for i in np.argwhere(bad)[:, 0]})
    assert not rows, f"{what}: rows {rows} differ from the paper's equations"


@pytest.mark.parametrize("p", [P, ODD], ids=["paper", "odd"])
def test_elastic_vehicle_every_row_of_K_C_M_against_the_paper(p):
    veh = build_vehicle(p, "elastic")
    assert veh.names == COORDS
    K, C = reference_matrices(p)
    assert np.abs(K - K.T).max() <= 1e-9 * np.abs(K).max()      # a check on the typing above
    _rows_agree(veh.K, K, COORDS, "K")
    _rows_agree(veh.C, C, COORDS, "C")
    np.testing.assert_array_equal(veh.M, reference_mass(p))
    # loads: gravity on every body's bounce, the unbalance shape on every motor's bounce
    g = np.array([p.Mc, 0, p.Mt, 0, p.Mt, 0, p.Mw, p.Mw, p.Mw, p.Mw,
                  p.Mm, 0, p.Mm, 0, p.Mm, 0, p.Mm, 0]) * 9.81
    np.testing.assert_allclose(veh.f_gravity, g, rtol=1e-15)
    np.testing.assert_array_equal(veh.f_unbalance, [0] * 10 + [1, 0] * 4)


@pytest.mark.parametrize("p", [P, ODD], ids=["paper", "odd"])
def test_lumped_vehicle_against_hand_matrices(p):
    """Motors rigidly part of their frames (no motor springs, no bearing): a frame carries
    Mt + 2 Mm and Jt + 2 (Jm + Mm d^2), d = Lb - L1 (the two motors at +-d cancel the
    bounce-pitch coupling); K and C are the paper's with Km1 = Km2 = Kmb = Cm1 = Cm2 = 0."""
    veh = build_vehicle(p, "lumped")
    assert veh.names == COORDS[:10]
    d = p.Lb - p.L1
    Mf, Jf = p.Mt + 2 * p.Mm, p.Jt + 2 * (p.Jm + p.Mm * d**2)
    M = np.diag([p.Mc, p.Jc, Mf, Jf, Mf, Jf, p.Mw, p.Mw, p.Mw, p.Mw])
    np.testing.assert_allclose(veh.M, M, rtol=1e-14, atol=1e-9)
    no_motor = p.replace(Km1=0.0, Km2=0.0, Kmb=0.0, Cm1=0.0, Cm2=0.0)
    K, C = reference_matrices(no_motor)
    _rows_agree(veh.K, K[:10, :10], COORDS[:10], "K (lumped)")
    _rows_agree(veh.C, C[:10, :10], COORDS[:10], "C (lumped)")
    g = 9.81 * np.array([p.Mc, 0, Mf, 0, Mf, 0, p.Mw, p.Mw, p.Mw, p.Mw])
    np.testing.assert_allclose(veh.f_gravity, g, rtol=1e-14, atol=1e-9)
    np.testing.assert_allclose(veh.f_unbalance, [0, 0, 2, 0, 2, 0, 0, 0, 0, 0], atol=1e-15)


@pytest.mark.parametrize("p", [P, ODD], ids=["paper", "odd"])
def test_isolated_motors_against_hand_matrices(p):
    """Each motor alone on Km1 (at L1 ahead of its centre for motors 1 and 3, behind for 2 and 4),
    Km2 (L2 on the other side) and its bearing Kmb to a wheelset held fixed:
    K = [[Km1 + Km2 + Kmb, s (Km2 L2 - Km1 L1)], [., Km1 L1^2 + Km2 L2^2]], s = +1 for motors
    1, 3 and -1 for 2, 4; C alike without a bearing damper."""
    veh = build_vehicle(p, "isolated")
    assert veh.names == COORDS[10:]
    K = np.zeros((8, 8))
    C = np.zeros((8, 8))
    for m, s in enumerate((+1, -1, +1, -1)):
        i = 2 * m
        K[i:i + 2, i:i + 2] = [[p.Km1 + p.Km2 + p.Kmb, s * (p.Km2 * p.L2 - p.Km1 * p.L1)],
                               [s * (p.Km2 * p.L2 - p.Km1 * p.L1), p.Km1 * p.L1**2 + p.Km2 * p.L2**2]]
        C[i:i + 2, i:i + 2] = [[p.Cm1 + p.Cm2, s * (p.Cm2 * p.L2 - p.Cm1 * p.L1)],
                               [s * (p.Cm2 * p.L2 - p.Cm1 * p.L1), p.Cm1 * p.L1**2 + p.Cm2 * p.L2**2]]
    np.testing.assert_allclose(veh.K, K, rtol=1e-13, atol=1e-9)
    np.testing.assert_allclose(veh.C, C, rtol=1e-13, atol=1e-12)
    np.testing.assert_array_equal(veh.M, np.diag([p.Mm, p.Jm] * 4))
    # and it is the elastic vehicle's motor block (everything else held at zero)
    Ke, Ce = reference_matrices(p)
    np.testing.assert_allclose(veh.K, Ke[10:, 10:], rtol=1e-13, atol=1e-9)
    np.testing.assert_allclose(veh.C, Ce[10:, 10:], rtol=1e-13, atol=1e-12)


# --- flexible car body: the free-free beam written here --------------------------------
BETA_L = (4.73004074486, 7.85320462410, 10.9956078380)   # roots of cos x cosh x = 1 (Blevins, Table 8-1)


def beam_mode(k, x, L):
    """Free-free bending mode k at offset x from the centre (s = x + L/2 from the rear end),
    the textbook form cosh + cos - sigma (sinh + sin), scaled to mean square 1 (modal mass =
    the beam's mass)."""
    B = BETA_L[k - 1]
    sigma = (math.cosh(B) - math.cos(B)) / (math.sinh(B) - math.sin(B))
    b = B * (np.asarray(x) / L + 0.5)
    return np.cosh(b) + np.cos(b) - sigma * (np.sinh(b) + np.sin(b))


def test_free_free_beam_reference_is_normalised_and_orthogonal():
    L = P.Lcar
    s = np.linspace(-L / 2, L / 2, 20001)
    modes = [beam_mode(k, s, L) for k in (1, 2, 3)]
    for k, f in enumerate(modes):
        assert abs(np.trapezoid(f * f, s) / L - 1.0) < 1e-6
        assert abs(np.trapezoid(f, s)) < 1e-6 * L and abs(np.trapezoid(f * s, s)) < 1e-6 * L**2
        for g in modes[k + 1:]:
            assert abs(np.trapezoid(f * g, s)) < 1e-6 * L


@pytest.mark.parametrize("p", [P, ODD], ids=["paper", "odd"])
def test_flexible_carbody_coupling_rows(p):
    """Three bending modes: the secondary suspensions see the car body at +-Lc move by
    z_c -+ L_c beta_c + sum_k phi_k(+-Lc) q_k; each mode has the modal mass Mc, stiffness
    omega_k^2 Mc and damping 2 zeta_c omega_k Mc, omega_k = (beta_k L)^2 sqrt(EI / (m L^4)),
    m = Mc / Lcar."""
    nb = 3
    veh = build_vehicle(p, "elastic", carbody_modes=nb)
    n = 18 + nb
    assert veh.names == COORDS + ("qc1", "qc2", "qc3")
    L = p.Lcar
    phi_f = np.array([beam_mode(k, p.Lc, L) for k in (1, 2, 3)])
    phi_r = np.array([beam_mode(k, -p.Lc, L) for k in (1, 2, 3)])
    omega = np.array([B**2 * math.sqrt(p.EIc / (p.Mc / L * L**4)) for B in BETA_L])

    def forces(x, v):
        q, qd = x[18:], v[18:]
        bend = (phi_f @ q, phi_r @ q, phi_f @ qd, phi_r @ qd)
        F = np.zeros(n)
        F[:18] = paper_forces(p, x[:18], v[:18], bend)
        # virtual work of the two secondary forces on the bending coordinates, and the beam's
        # own modal spring and damper
        s1 = x[0] - p.Lc * x[1] + bend[0] - x[2]
        s2 = x[0] + p.Lc * x[1] + bend[1] - x[4]
        s1d = v[0] - p.Lc * v[1] + bend[2] - v[2]
        s2d = v[0] + p.Lc * v[1] + bend[3] - v[4]
        F[18:] = (-(p.Ksz * s1 + p.Csz * s1d) * phi_f - (p.Ksz * s2 + p.Csz * s2d) * phi_r
                  - omega**2 * p.Mc * q - 2 * p.zeta_c * omega * p.Mc * qd)
        return F

    K = np.zeros((n, n))
    C = np.zeros((n, n))
    zero = np.zeros(n)
    for j in range(n):
        e = np.zeros(n)
        e[j] = 1.0
        K[:, j] = -forces(e, zero)
        C[:, j] = -forces(zero, e)
    names = veh.names
    # 1e-8: the textbook form cosh + cos - sigma (sinh + sin) cancels to ~1e-11 at beta L = 11,
    # and the roots above have 12 digits
    _rows_agree(veh.K, K, names, "K (flexible car body)", rtol=1e-8)
    _rows_agree(veh.C, C, names, "C (flexible car body)", rtol=1e-8)
    M = np.zeros((n, n))
    M[:18, :18] = reference_mass(p)
    M[18:, 18:] = p.Mc * np.eye(nb)
    np.testing.assert_array_equal(veh.M, M)
    assert not np.any(veh.f_gravity[18:])         # gravity does no work on a bending mode


# --- static equilibrium, worked by hand -----------------------------------------------------
def hand_static_equilibrium(p, G):
    """On the rigid smooth track, by symmetry beta_c = beta_t = 0, both frames alike, motors 2
    and 4 the mirror images of 1 and 3 (bm2 = -bm1). With a = zm - zt (motor below its frame):
    motor pitch  Km1 (a - L1 bm) L1 = Km2 (a + L2 bm) L2  ->  bm = a (Km1 L1 - Km2 L2) / (Km1 L1^2 + Km2 L2^2)
    motor bounce Fs + Kmb (zm - zw) = Mm g,  Fs = Km1 (a - L1 bm) + Km2 (a + L2 bm)
    frame bounce 2 Kpz (zt - zw) = Mt g + Mc g / 2 + 2 Fs
    car body     2 Ksz (zc - zt) = Mc g
    wheel        P = P0 = g (Mc/4 + Mt/2 + Mw + Mm), zw = delta0 = G P0^(2/3) (Hertz)."""
    g = 9.81
    P0 = g * (p.Mc / 4 + p.Mt / 2 + p.Mw + p.Mm)
    zw = G * P0 ** (2.0 / 3.0)
    r = (p.Km1 * p.L1 - p.Km2 * p.L2) / (p.Km1 * p.L1**2 + p.Km2 * p.L2**2)   # bm = r a
    ks = p.Km1 * (1 - p.L1 * r) + p.Km2 * (1 + p.L2 * r)                      # Fs = ks a
    # unknowns zt, zm:  ks (zm - zt) + Kmb zm = Mm g + Kmb zw
    #                   2 Kpz zt - 2 ks (zm - zt) = (Mt + Mc/2) g + 2 Kpz zw
    A = np.array([[-ks, ks + p.Kmb], [2 * p.Kpz + 2 * ks, -2 * ks]])
    b = np.array([p.Mm * g + p.Kmb * zw, (p.Mt + p.Mc / 2) * g + 2 * p.Kpz * zw])
    zt, zm = np.linalg.solve(A, b)
    bm = r * (zm - zt)
    zc = zt + p.Mc * g / (2 * p.Ksz)
    return dict(P0=P0, zw=zw, zt=zt, zm=zm, bm=bm, zc=zc, Fs=ks * (zm - zt),
                primary=(zt - zw) * p.Kpz, bearing=p.Kmb * (zm - zw))


@pytest.mark.parametrize("p", [P, ODD], ids=["paper", "odd"])
def test_static_equilibrium_by_hand(p):
    model = build(Scenario(params=p, track="rigid", irregularity="none", duration=0.01))
    ref = hand_static_equilibrium(p, model.G)
    x = dict(zip(model.vehicle.names, model.q_ref))
    np.testing.assert_allclose(model.P_init, ref["P0"], rtol=1e-9)
    assert model.P0 == pytest.approx(ref["P0"], rel=1e-15)
    for c, want in (("zc", ref["zc"]), ("zt1", ref["zt"]), ("zt2", ref["zt"]),
                    ("zw1", ref["zw"]), ("zw4", ref["zw"]), ("zm1", ref["zm"]), ("zm2", ref["zm"]),
                    ("zm3", ref["zm"]), ("zm4", ref["zm"]), ("bm1", ref["bm"]), ("bm2", -ref["bm"]),
                    ("bm3", ref["bm"]), ("bm4", -ref["bm"])):
        assert x[c] == pytest.approx(want, rel=1e-8, abs=1e-13), c
    for c in ("bc", "bt1", "bt2"):
        assert abs(x[c]) < 1e-12, c
    # the loads add up: primary + bearing + wheelset weight = the static wheel load
    assert ref["primary"] + ref["bearing"] + 9.81 * p.Mw == pytest.approx(ref["P0"], rel=1e-12)


def test_static_spring_deflections_of_the_paper_vehicle():
    """The numbers, worked by hand for Table 1 (g = 9.81): P0 = 9.81 * 5920 = 58 075.2 N;
    the secondary carries Mc g / 2 = 83 385 N over Ksz = 2e5 N/m: 0.4169 m; with the motors'
    springs 3.4 and 5.9 times stiffer than the bearing, most of Mm g stays on the frame."""
    ref = hand_static_equilibrium(P, 4.2234e-8)
    assert ref["P0"] == pytest.approx(58075.2, abs=0.05)
    assert ref["zc"] - ref["zt"] == pytest.approx(0.416925, rel=1e-5)
    model = build(Scenario(track="rigid", irregularity="none", duration=0.01))
    x = dict(zip(model.vehicle.names, model.q_ref))
    assert x["zc"] - x["zt1"] == pytest.approx(0.416925, rel=1e-5)
    # primary deflection: the frame's own share plus the motors' share through their springs
    primary = (P.Mc / 4 + P.Mt / 2) * 9.81 + ref["Fs"]
    assert (x["zt1"] - x["zw1"]) * P.Kpz == pytest.approx(primary, rel=1e-8)
    assert 0 < ref["bearing"] < 9.81 * P.Mm
