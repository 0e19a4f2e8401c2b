"""The ballasted track against its source table, a closed-form beam and a finite-element rail.

* Parameters: pinned to Zhai, Wang & Lin, J. Sound Vib. 270 (2004) 673-683 (per rail, per half
  sleeper), the table the defaults come from (the reference data file of this project).
* Static rail deflection: the rail on discrete supports smeared into a Winkler foundation,
  k = k_s / ls with k_s = (1/Kp + 1/Kb + 1/Kf)^-1 the support's series stiffness, has the closed
  form (Hetenyi) w(x) = P beta / (2 k) e^(-beta |x|) (cos beta |x| + sin beta |x|),
  beta = (k / (4 E Iy))^(1/4). It has no shear coupling between ballast blocks, so these tests
  set Kw = 0. Smearing supports at beta ls = 0.69 errs by +0.35 % mid-bay and -0.22 % over a
  sleeper (measured against the discrete model); the tolerance is 1 %.
* Point and transfer receptance at rest: a finite-element rail written here (cubic Hermite
  Euler-Bernoulli elements, consistent mass, 4 per bay, pinned at both ends like the modal
  window) on the same pads, sleepers, ballast blocks, subgrade and shear springs (the end blocks'
  outer neighbours fixed, Eq. 21), solved in the frequency domain. It shares nothing with the
  modal window but the parameters. Mesh error below 2e-4 to 1 kHz (4 vs 8 elements per bay); the
  modal window's truncation at 3 modes per bay, 0.5 % at 1 kHz and 0.1 % below 300 Hz.
"""

import numpy as np
import pytest

from mbs import Parameters, Scenario, build
from mbs.physics.track import build_track

P = Parameters()


def test_track_parameters_are_the_source_table():
    table = {"E": 2.059e11, "Iy": 3.217e-5, "mr": 60.64, "ls": 0.6, "Ms": 125.5, "Mb": 531.4,
             "Kp": 6.5e7, "Cp": 7.5e4, "Kb": 1.3775e8, "Cb": 5.88e4, "Kw": 7.84e7, "Cw": 8.0e4,
             "Kf": 7.75e7, "Cf": 3.115e4}
    assert {s: getattr(P, s) for s in table} == table


# --- static deflection -------------------------------------------------------------------
def winkler(p, x, load=1.0):
    ks = 1.0 / (1.0 / p.Kp + 1.0 / p.Kb + 1.0 / p.Kf)
    k = ks / p.ls
    beta = (k / (4.0 * p.E * p.Iy)) ** 0.25
    x = np.abs(np.asarray(x, dtype=float))
    return load * beta / (2 * k) * np.exp(-beta * x) * (np.cos(beta * x) + np.sin(beta * x))


@pytest.mark.parametrize("x_load", [18.0, 18.3], ids=["mid-bay", "over-sleeper"])
def test_static_deflection_under_one_wheel_against_beam_on_smeared_supports(x_load):
    p = P.replace(Kw=0.0)
    tr = build_track(p, 60, 180)
    f = np.zeros(tr.n)
    f[:tr.NM] = tr.modes_at([x_load])[0] * 1e5          # 100 kN
    u = np.linalg.solve(tr.K, f)
    dx = np.array([0.0, 0.6, 1.2, 2.4, 3.0, -1.5])
    w = tr.rail_deflection(u, x_load + dx)
    ref = winkler(p, dx, 1e5)
    assert w[0] == pytest.approx(ref[0], rel=0.01)
    np.testing.assert_allclose(w, ref, atol=0.01 * ref[0])
    # the sleepers carry it all: the pad forces add up to the load
    zs = u[tr.sleepers]
    pad = p.Kp * (tr.rail_deflection(u, (np.arange(tr.N) + 0.5) * p.ls) - zs)
    assert pad.sum() == pytest.approx(1e5, rel=1e-3)


def test_static_rail_deflection_under_the_four_wheels():
    """The coupled static equilibrium (vehicle on the track) against the superposition of the
    closed form for the four wheel loads; the wheel loads add up to the vehicle's weight."""
    p = P.replace(Kw=0.0)
    model = build(Scenario(params=p, speed_kmh=0.0, irregularity="none", duration=0.01,
                           rotor_speed=0.0))
    x = model.xi[0]
    Pw = model.P_init
    zr = model.rail_modes(0) @ model.u0[:model.track.NM]
    ref = np.array([sum(winkler(p, xi - xj, Pj) for xj, Pj in zip(x, Pw)) for xi in x])
    np.testing.assert_allclose(zr, ref, rtol=0.01)
    assert Pw.sum() == pytest.approx(9.81 * (p.Mc + 2 * p.Mt + 4 * p.Mw + 4 * p.Mm), rel=1e-9)
    np.testing.assert_allclose(Pw, p.static_wheel_load, rtol=2e-3)


# --- receptance at rest: an FE rail written here ---------------------------------------------
def fe_receptance(p, N, x_load, x_obs, freqs, per_bay=4):
    """Rail deflection (m/N) at x_obs per unit harmonic force at x_load, frequencies in Hz.

    Window of N bays of ls, rail pinned at x = 0 and x = N ls; x_load and x_obs must be nodes
    (multiples of ls / per_bay)."""
    ls = p.ls
    ne = N * per_bay
    h = N * ls / ne
    nr = 2 * (ne + 1)
    n = nr + 2 * N
    K = np.zeros((n, n))
    M = np.zeros((n, n))
    C = np.zeros((n, n))
    EI, m = p.E * p.Iy, p.mr
    ke = EI / h**3 * np.array([[12, 6 * h, -12, 6 * h], [6 * h, 4 * h * h, -6 * h, 2 * h * h],
                               [-12, -6 * h, 12, -6 * h], [6 * h, 2 * h * h, -6 * h, 4 * h * h]])
    me = m * h / 420 * np.array([[156, 22 * h, 54, -13 * h], [22 * h, 4 * h * h, 13 * h, -3 * h * h],
                                 [54, 13 * h, 156, -22 * h], [-13 * h, -3 * h * h, -22 * h, 4 * h * h]])
    for e in range(ne):
        d = slice(2 * e, 2 * e + 4)
        K[d, d] += ke
        M[d, d] += me

    def spring(A, i, j, k):            # j None: to fixed ground
        A[i, i] += k
        if j is not None:
            A[j, j] += k
            A[i, j] -= k
            A[j, i] -= k

    for i in range(N):
        r = 2 * (i * per_bay + per_bay // 2)        # rail node over sleeper i, at (i + 1/2) ls
        s, b = nr + i, nr + N + i
        M[s, s] += p.Ms
        M[b, b] += p.Mb
        for A, kp, kb, kf, kw in ((K, p.Kp, p.Kb, p.Kf, p.Kw), (C, p.Cp, p.Cb, p.Cf, p.Cw)):
            spring(A, r, s, kp)
            spring(A, s, b, kb)
            spring(A, b, None, kf)
            spring(A, b, b + 1 if i + 1 < N else None, kw)   # to the next block, or ground
            if i == 0:
                spring(A, b, None, kw)                    # the first block's outer neighbour
    keep = np.ones(n, bool)
    keep[0] = keep[2 * ne] = False                        # pinned ends: w = 0
    K, C, M = (A[np.ix_(keep, keep)] for A in (K, C, M))
    pos = np.cumsum(keep) - 1

    def dof(x):
        node = int(round(x / h))
        assert abs(node * h - x) < 1e-9, x
        return pos[2 * node]

    rhs = np.zeros(K.shape[0], complex)
    rhs[dof(x_load)] = 1.0
    obs = [dof(x) for x in x_obs]
    out = []
    for f in freqs:
        w = 2 * np.pi * f
        out.append(np.linalg.solve(K + 1j * w * C - w * w * M, rhs)[obs])
    return np.array(out)


FREQS = [0.0, 10.0, 40.0, 100.0, 300.0, 600.0]
TOL = [3e-3, 3e-3, 3e-3, 3e-3, 3e-3, 5e-3]


@pytest.mark.parametrize("x_load", [18.0, 18.3], ids=["mid-bay", "over-sleeper"])
def test_window_receptance_against_fe_rail(x_load):
    """The modal window's own matrices (K - w^2 M + i w C, solved directly) against the FE rail:
    point receptance and the transfer receptance 2.4 m away (the next wheelset)."""
    tr = build_track(P, 60, 180)
    x_obs = [x_load, x_load + 2.4]
    ref = fe_receptance(P, 60, x_load, x_obs, FREQS)
    Zl = tr.modes_at([x_load])[0]
    Zo = tr.modes_at(x_obs)
    for f, r, tol in zip(FREQS, ref, TOL):
        w = 2 * np.pi * f
        rhs = np.zeros(tr.n, complex)
        rhs[:tr.NM] = Zl
        u = np.linalg.solve(tr.K + 1j * w * tr.C - w * w * tr.M, rhs)
        got = Zo @ u[:tr.NM]
        assert abs(got[0] / r[0] - 1) < tol, (f, got[0], r[0])
        assert abs(got[1] - r[1]) < tol * abs(r[0]), (f, got[1], r[1])


def test_spectral_receptance_at_rest_against_fe_rail():
    """The spectral engine's track receptance (impulse runs of the window, Fourier transformed),
    at rest, against the FE rail: point receptance under wheel 1 and the transfer to wheel 2."""
    from mbs.engines import spectral
    sc = Scenario(speed_kmh=0.0, irregularity="none", duration=0.01, rotor_speed=0.0)
    x = build(sc).xi[0]
    assert np.allclose(x / (P.ls / 4), np.round(x / (P.ls / 4)))    # FE nodes
    rec = spectral.track_receptance(sc, 2 * np.pi * 700.0)
    R = rec.at(2 * np.pi * np.array(FREQS))
    ref = fe_receptance(P, sc.n_sleepers, x[0], x[:2], FREQS)
    for f, Rf, r, tol in zip(FREQS, R, ref, TOL):
        assert abs(Rf[0, 0] / r[0] - 1) < tol, (f, Rf[0, 0], r[0])
        assert abs(Rf[1, 0] - r[1]) < tol * abs(r[0]), (f, Rf[1, 0], r[1])
