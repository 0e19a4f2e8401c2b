"""The window's point receptance (mbs.analysis.receptance) against an independent calculation:
an infinite Euler-Bernoulli rail on discrete supports by superposition of the free beam's
Green's function (no modes, no window, no simply supported ends), and, for the slab track, the
slab as an infinite Euler beam on the continuous CA layer, likewise by its Green's function.

Also the full-track resonance issue 41 quotes from the peer code (142.2 Hz slab, 128.1 Hz
ballasted): those are the resonances of the foundation the peer code can hold (a rail on pads on
a rigid slab; pads, sleepers and ballast springs on a rigid ground), reproduced here by the
window with the missing layers made rigid, and by the Green's-function track the same way.
docs/rail.md ("Full-track resonance") explains the numbers of the full foundation.
"""
import numpy as np
import pytest

from mbs import Parameters, Scenario
from mbs.analysis.receptance import point_receptance

P = Parameters()
RIGID = 1e13          # N/m or N/m^2: a layer made rigid (the window needs a finite spring)


def beam_green(x, EI, s, m, om):
    """Deflection (m/N) at distance x (m) of an infinite Euler beam (EI, mass m per metre) on a
    Winkler layer s (N/m^2, complex) per unit harmonic point force at angular frequency om.

    EI w'''' + (s - m om^2) w = delta(x): w = e^{-b|x|} (cos b|x| + sin b|x|) / (8 EI b^3),
    b^4 = (s - m om^2) / (4 EI), b the root with Re b > |Im b| (the principal fourth root): both
    waves e^{-(1 +- i) b |x|} decay or travel outward. s = 0 gives the free rail,
    -(i e^{-ik|x|} + e^{-k|x|}) / (4 EI k^3) with k^4 = m om^2 / EI."""
    b = np.power(complex((s - m * om**2) / (4.0 * EI)), 0.25)
    ax = np.abs(x)
    return np.exp(-b * ax) * (np.cos(b * ax) + np.sin(b * ax)) / (8.0 * EI * b**3)


def timoshenko_green(x, p, om):
    """Deflection (m/N) at distance x (m) of the free infinite Timoshenko rail (E Iy, kappa_r Gr Ar,
    mr, rho Iy = mr Iy / Ar) per unit harmonic point force at om (rad/s), both branches.

    With w, psi ~ e^{ikx}: (kGA k^2 - mr om^2) W + i kGA k Psi = P, -i kGA k W + (EI k^2 + c) Psi = 0,
    c = kGA - rho I om^2, so W = P (EI k^2 + c) / (kGA EI (k^2 - k1^2)(k^2 - k2^2)), k1^2, k2^2 the
    roots of kGA EI q^2 - (kGA rho I + mr EI) om^2 q - mr om^2 c = 0. In partial fractions
    A_j / (k^2 - k_j^2), each inverse transform is -i A_j e^{-i k_j |x|} / (2 k_j), k_j the root with
    Im k_j < 0 (decaying), or > 0 if real (outgoing)."""
    kGA, EI, rI = p.kappa_r * p.Gr * p.Ar, p.E * p.Iy, p.mr * p.Iy / p.Ar
    c = kGA - rI * om**2
    q = np.roots([kGA * EI, -(kGA * rI + p.mr * EI) * om**2, -p.mr * om**2 * c]).astype(complex)
    out = 0.0
    for j in range(2):
        A = (EI * q[j] + c) / (kGA * EI * (q[j] - q[1 - j]))
        k = np.sqrt(q[j])
        if k.imag > 0 or (k.imag == 0 and k.real < 0):
            k = -k
        out = out - 1j * A * np.exp(-1j * k * np.abs(x)) / (2 * k)
    return out


def _rail_green(p, rail):
    if rail == "timoshenko":
        return lambda x, om: timoshenko_green(x, p, om)
    return lambda x, om: beam_green(x, p.E * p.Iy, 0.0, p.mr, om)


def infinite_ballasted(p, f, M=100, rail="euler-bernoulli"):
    """Point receptance (m/N) over the support at x = 0 and at the mid-span x = ls/2 of a rail on
    2M + 1 supports (pad Kp/Cp, half sleeper Ms, ballast Kb/Cb, block Mb, subgrade Kf/Cf, shear
    springs Kw/Cw between neighbouring blocks; the blocks beyond the last ones fixed), the rail free
    and infinite. The supports are condensed to a dynamic stiffness D (pad forces r = D u at the
    rail seats); the rail at the seats: u = G_F - G D u. ``rail``: the rail's beam theory."""
    green = _rail_green(p, rail)
    xs = np.arange(-M, M + 1) * p.ls
    n = xs.size
    eye = np.eye(n)
    chain = 2.0 * eye - np.eye(n, k=1) - np.eye(n, k=-1)
    pts = np.array([0.0, p.ls / 2])
    out = np.empty((len(f), 2), dtype=complex)
    for i, fk in enumerate(f):
        om = 2 * np.pi * fk
        kp, kb, kf, kw = (k + 1j * om * c for k, c in ((p.Kp, p.Cp), (p.Kb, p.Cb),
                                                       (p.Kf, p.Cf), (p.Kw, p.Cw)))
        A = np.block([[(kp + kb - om**2 * p.Ms) * eye, -kb * eye],
                      [-kb * eye, (kb + kf - om**2 * p.Mb) * eye + kw * chain]])
        D = kp * eye - kp**2 * np.linalg.inv(A)[:n, :n]
        G = green(xs[:, None] - xs[None, :], om)
        GF = green(xs[:, None] - pts[None, :], om)
        u = np.linalg.solve(eye + G @ D, GF)
        out[i] = green(0.0, om) - np.einsum("jp,jp->p", GF, D @ u)
    return out


def infinite_slab(p, f, M=100, rigid_slab=False, rail="euler-bernoulli"):
    """The same for the slab track on a rigid base: rail on 2M + 1 fasteners Kfs/Cfs on an
    infinite slab beam (EIs, ms) on the CA layer Kca/Cca (or a rigid slab). Fastener forces
    g = kfs (u - v), u = G_F - Gr g, v = Gs g, so (I / kfs + Gr + Gs) g = G_F."""
    green = _rail_green(p, rail)
    xs = np.arange(-M, M + 1) * p.lfs
    n = xs.size
    pts = np.array([0.0, p.lfs / 2])
    out = np.empty((len(f), 2), dtype=complex)
    for i, fk in enumerate(f):
        om = 2 * np.pi * fk
        Gr = green(xs[:, None] - xs[None, :], om)
        Gs = 0.0 if rigid_slab else beam_green(xs[:, None] - xs[None, :], p.EIs,
                                               p.Kca + 1j * om * p.Cca, p.ms, om)
        GF = green(xs[:, None] - pts[None, :], om)
        g = np.linalg.solve(np.eye(n) / (p.Kfs + 1j * om * p.Cfs) + Gr + Gs, GF)
        out[i] = green(0.0, om) - np.einsum("jp,jp->p", GF, g)
    return out


def test_free_beam_green_function_is_the_textbook_one():
    """s = 0: the closed form of the free infinite beam (derived in beam_green's docstring)."""
    om, EI, m = 2 * np.pi * 300.0, P.E * P.Iy, P.mr
    k = (m * om**2 / EI) ** 0.25
    for x in (0.0, 0.3, 1.7):
        ref = -(1j * np.exp(-1j * k * x) + np.exp(-k * x)) / (4 * EI * k**3)
        assert beam_green(x, EI, 0.0, m, om) == pytest.approx(ref, rel=1e-12)


@pytest.mark.parametrize("track", ["ballasted", "slab"])
def test_window_receptance_matches_the_infinite_track(track):
    """Over a support and at mid-span, 10-500 Hz, magnitude within 0.2 % and phase within
    2 mrad of the infinite track (measured: <= 0.12 % and 1.4 mrad; the rest is the window's 3
    rail modes per bay and its finite length)."""
    f = np.array([10.0, 51.6, 100.0, 146.0, 165.5, 300.0, 500.0])
    ref = (infinite_ballasted if track == "ballasted" else infinite_slab)(P, f)
    rec = point_receptance(Scenario(track=track, duration=0.01), f)
    for j, pt in enumerate(("over_support", "mid_span")):
        H = rec.H[pt]
        np.testing.assert_allclose(np.abs(H), np.abs(ref[:, j]), rtol=2e-3)
        np.testing.assert_allclose(np.angle(H), np.angle(ref[:, j]), atol=2e-3)


def _is_peak(fn, fr, df=0.5):
    """|fn(f)| over the support is larger at fr than 0.5 Hz either side."""
    m = np.abs(fn(np.array([fr - df, fr, fr + df]))[:, 0])
    return m[1] > m[0] and m[1] > m[2]


@pytest.mark.parametrize("track,override,peer", [("slab", {"Kca": RIGID}, 142.2),
                                                 ("ballasted", {"Kf": RIGID}, 128.1)])
def test_peer_full_track_resonance_is_the_truncated_foundation(track, override, peer):
    """Issue 41's full-track resonances are those of the peer code's foundation (one layer on
    slab track: the slab held fixed; two on ballasted: the ballast blocks held fixed): the
    window with those layers rigid puts the over-support maximum at 142.2 / 128.1 Hz (0.1 Hz),
    and so does the infinite track; the full foundation's is elsewhere."""
    p = P.replace(**override)
    rec = point_receptance(Scenario(params=p, track=track, duration=0.01),
                           np.array([50.0, 100.0]), ("over_support",))
    assert rec.resonances["full_track"] == pytest.approx(peer, abs=0.1)
    if track == "slab":
        assert _is_peak(lambda f: infinite_slab(P, f, M=60, rigid_slab=True), peer)
    else:
        assert _is_peak(lambda f: infinite_ballasted(P.replace(**override),
                                                     f, M=60), peer)
    full = point_receptance(Scenario(track=track, duration=0.01), np.array([50.0, 100.0]),
                            ("over_support",)).resonances["full_track"]
    assert abs(full - peer) > 10.0


@pytest.mark.parametrize("track,full", [("ballasted", 51.6), ("slab", 165.5)])
def test_full_foundation_resonance_is_a_peak_of_the_infinite_track(track, full):
    """The window's full-track resonance (the ballast blocks on the subgrade at 51.6 Hz; rail
    and slab in phase on the CA layer at 165.5 Hz) is a maximum of the infinite track's
    over-support receptance too."""
    fn = infinite_ballasted if track == "ballasted" else infinite_slab
    assert _is_peak(lambda f: fn(P, f, M=60), full)


def test_no_full_track_resonance_is_reported_as_none():
    """A rail on pads damped beyond critical on a rigid support (Kb, Kf rigid: the pad's damping
    ratio 0.77) has no over-support maximum below the pinned-pinned band: None, not the edge."""
    rec = point_receptance(Scenario(params=P.replace(Kb=RIGID, Kf=RIGID), track="ballasted",
                                    duration=0.01), np.array([50.0, 100.0]), ("over_support",))
    assert rec.resonances["full_track"] is None and rec.resonances["over_support_maxima"] == []


def test_timoshenko_green_function_tends_to_euler_bernoulli():
    """With shear stiffness and rotary inertia made negligible (Ar x 1e6: kappa G A up, rho I =
    mr Iy / Ar down), the Timoshenko Green's function is the Euler beam's."""
    q = P.replace(Ar=P.Ar * 1e6)
    om = 2 * np.pi * 400.0
    for x in (0.0, 0.3, 1.7):
        assert timoshenko_green(x, q, om) == pytest.approx(
            beam_green(x, P.E * P.Iy, 0.0, P.mr, om), rel=1e-5)


@pytest.mark.parametrize("track", ["ballasted", "slab"])
def test_timoshenko_window_converges_to_the_infinite_timoshenko_track(track):
    """The window's Timoshenko rail (bending branch only, NM sine modes) against the infinite
    Timoshenko rail (both branches, no modes) on the same supports. Under a point load the
    omitted modes' shear flexibility, ~ 2 / (pi kappa G A a_max), decays only as 1 / NM (Euler:
    1 / NM^3): at the default 3 modes per bay the window's |H| is within 1.5 % of the infinite
    track's at 10-300 Hz (measured -1.2 to +0.6 %), too low at 10 and 146 Hz, and there 6
    modes per bay leave 0.48-0.67 of that error (1 / NM: 0.5). At 300 Hz other parts of the
    error (the slab's modes, the window) show and the ratio scatters (0.38-1.37; docs/rail.md)."""
    f = np.array([10.0, 146.0, 300.0])
    fn = infinite_ballasted if track == "ballasted" else infinite_slab
    ref = fn(P, f, rail="timoshenko")
    errs = []
    for per_bay in (3, 6):
        sc = Scenario(track=track, rail="timoshenko", duration=0.01)
        sc = sc.replace(n_modes=per_bay * sc.n_sleepers)
        rec = point_receptance(sc, f)
        errs.append(np.array([np.abs(rec.H[p]) / np.abs(ref[:, j]) - 1
                              for j, p in enumerate(("over_support", "mid_span"))]))
    assert np.all(np.abs(errs[0]) < 0.015)
    ratio = errs[1][:, :2] / errs[0][:, :2]          # 10 and 146 Hz: the quasi-static part
    assert np.all(errs[0][:, :2] < 0) and np.all((ratio > 0.4) & (ratio < 0.7)), ratio


def test_infinite_timoshenko_track_pinned_pinned_is_the_windows():
    """The infinite Timoshenko slab track's mid-span maximum sits at the window's pinned-pinned
    frequency (944.9 Hz; the span's closed form 944.8 Hz), not at the peer's 941 Hz."""
    m = np.abs(infinite_slab(P, np.array([944.4, 944.9, 945.4]), M=60, rail="timoshenko")[:, 1])
    assert m[1] > m[0] and m[1] > m[2]
