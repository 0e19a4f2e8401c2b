"""Slab track (mbs.physics.slab): the window against references it does not share code with.

* its block structure against the dense window and dense solves;
* the static rail deflection under the vehicle's four wheel loads against the closed-form
  continuous double beam (rail on the fasteners smeared to Kfs/lfs, on the slab beam on Kca);
* the receptance at rest (point and transfer, at and between fasteners, 0-500 Hz) against a
  finite-element model of the same layers written here (Hermite beam elements for rail and slab,
  discrete fastener springs, consistent Winkler matrices for the CA mortar), solved directly in
  the frequency domain;
* the window shift against the deflection fields it moves;
* Newmark against Exudyn on slab track.
"""
from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp
import scipy.linalg as sla
import scipy.sparse.linalg as spla

from mbs import Parameters, ParameterError, Scenario, simulate
from mbs.util.blas import single_thread
from mbs.physics.scenario import build, scenario_track, wheel_schedule
from mbs.physics.slab import build_slab
from mbs.physics.track_basis import apply_inverse, rail_flexibility

P = Parameters()
DT, BETA, GAMMA = 5e-4, 0.25, 0.5
A0, A1 = 1 / (BETA * DT**2), GAMMA / (BETA * DT)


@pytest.fixture(scope="module", params=["rigid", "elastic"])
def window(request):
    return build_slab(P, 60, 180, 120, request.param)


# --- block structure -------------------------------------------------------------------------
def test_blocks_reproduce_the_window_and_its_inverse(window):
    b = window.basis
    for phys, blocks in ((window.K, b.K()), (window.C, b.C())):
        assert np.abs(phys - blocks).max() <= 1e-13 * np.abs(phys).max()
    assert b.size.max() == (7 if window.base else 5)     # 3 rail + 2 slab (+ 2 base) modes
    A = window.K + A0 * window.M + A1 * window.C
    rng = np.random.default_rng(3)
    r = rng.standard_normal(window.n)
    out = np.empty(b.n_work)
    inv = b.inverse(A0, A1)
    apply_inverse(inv, b.pack(r), out)
    assert np.allclose(b.unpack(out), np.linalg.solve(A, r), rtol=1e-10, atol=0)
    # the 4 x 4 flexibility at the wheels, the quantity the contact solve needs
    x = np.array([3.1, 10.0, 20.475, 33.3])
    Zp = window.modes_at(x)
    Z = np.zeros((4, window.n))
    Z[:, :window.NM] = Zp
    Hr = np.empty((4, 4))
    rail_flexibility(inv, b.pack(Z), np.zeros((4, inv.tau.shape[0])), Hr, np.empty((4, 2)))
    ref = Z @ np.linalg.solve(A, Z.T)
    assert np.allclose(Hr, ref, rtol=1e-10, atol=0)


def test_shift_moves_rail_and_slab_fields(window):
    """After the shift by lfs the fields at x equal the old ones at x + lfs (away from the front
    end, where a bay at rest enters)."""
    # a realistic state: the static deflection under a load at mid-window, which decays long
    # before the ends (the projection is exact for fields that vanish over the bay that leaves)
    Z = window.modes_at([window.L / 2])[0]
    f = np.zeros(window.n)
    f[:window.NM] = 1e5 * Z
    u = np.linalg.solve(window.K, f)
    u2 = window.shift(u)
    x = np.linspace(2.0, window.L - 6.0, 401)
    # measured 4e-7 (rail) and 4e-6 (slab: the shifted field's projection onto the NS modes)
    for fld, bound in ((window.rail_deflection, 1e-6), (window.slab_deflection, 1e-5)):
        ref = fld(u, x + window.ls)
        assert np.abs(fld(u2, x) - ref).max() < bound * np.abs(ref).max()


# --- static deflection -------------------------------------------------------------------------
def double_beam(x, load, p):
    """Rail deflection of the infinite double beam under a point load at 0 (closed form).

    EI w'''' + kf (w - s) = F delta, EIs s'''' + kf (s - w) + Kca s = 0, kf = Kfs / lfs. In the
    Fourier domain W = F (EIs t + kf + Kca) / (EI EIs t^2 + (EI (kf + Kca) + EIs kf) t + kf Kca),
    t = xi^4: two partial fractions A_i / (t - t_i), each the Winkler beam
    (1/pi) int_0^inf cos(xi x) / (xi^4 + 4 b^4) dxi = e^(-b|x|) (cos b|x| + sin b|x|) / (8 b^3),
    4 b^4 = -t_i.
    """
    EI, EIs, kf, kca = p.E * p.Iy, p.EIs, p.Kfs / p.lfs, p.Kca
    a2, a1, a0 = EI * EIs, EI * (kf + kca) + EIs * kf, kf * kca
    t = np.roots([a2, a1, a0])
    assert np.all(np.isreal(t)) and np.all(t.real < 0)
    X = np.abs(x)
    w = 0.0
    for i in range(2):
        A = (EIs * t[i] + kf + kca) / (a2 * (t[i] - t[1 - i]))
        b = (-t[i].real / 4) ** 0.25
        w = w + load * A.real * np.exp(-b * X) * (np.cos(b * X) + np.sin(b * X)) / (8 * b**3)
    return w


@pytest.mark.parametrize("offset", [0.0, 0.1625, 0.325])
def test_static_deflection_matches_the_continuous_double_beam(offset):
    """Four wheel loads P0 at the vehicle's wheel positions, moved by ``offset`` from the start
    position (wheel 1 mid-bay). The discrete fasteners make the rail sag more between
    fasteners than over them: measured +1.0 % (mid-bay) to -0.6 % (over a fastener) against
    the smeared layer; the bound is 2 %."""
    m = build(Scenario(track="slab", duration=0.01))
    trk = m.track
    xw = m.xi[0] + offset
    Z = trk.modes_at(xw)
    f = np.zeros(trk.n)
    f[:trk.NM] = Z.T @ np.full(4, m.P0)
    num = Z @ np.linalg.solve(trk.K, f)[:trk.NM]
    ref = sum(double_beam(xw - xj, m.P0, P) for xj in xw)
    assert np.all(np.abs(num / ref - 1) < 0.02), num / ref - 1
    assert 0.4e-3 < ref[0] < 0.5e-3                   # 0.44 mm under the default CRTS II values


# --- receptance at rest against a finite-element model -------------------------------------
def hermite(le, EI, m):
    """Euler-Bernoulli beam element (w1, th1, w2, th2): stiffness and consistent mass."""
    k = EI / le**3 * np.array([[12, 6 * le, -12, 6 * le], [6 * le, 4 * le**2, -6 * le, 2 * le**2],
                               [-12, -6 * le, 12, -6 * le], [6 * le, 2 * le**2, -6 * le, 4 * le**2]])
    mm = m * le / 420 * np.array([[156, 22 * le, 54, -13 * le], [22 * le, 4 * le**2, 13 * le, -3 * le**2],
                                  [54, 13 * le, 156, -22 * le], [-13 * le, -3 * le**2, -22 * le, 4 * le**2]])
    return k, mm


def fe_slab_track(p, n_bays, per_bay, base):
    """Rail and slab (and base) as FE beams over n_bays fastener bays, simply supported at both
    ends; fasteners as discrete spring-dampers at the fastener nodes; CA mortar (and subgrade)
    as consistent Winkler matrices. Returns (K, C, M) sparse on the free DOFs, the position of
    each interior rail node's deflection among them and the nodes' x."""
    ne = n_bays * per_bay
    le = p.lfs / per_bay
    nn = ne + 1
    layers = [(p.E * p.Iy, p.mr), (p.EIs, p.ms)] + ([(p.EIb, p.mb)] if base else [])
    nd = 2 * nn * len(layers)
    _, unit = hermite(le, 0.0, 1.0)           # the consistent matrix of a unit Winkler layer
    e = np.arange(ne)
    edofs = lambda layer: layer * 2 * nn + np.stack([2 * e, 2 * e + 1, 2 * e + 2, 2 * e + 3], 1)
    trip = {"K": [], "C": [], "M": []}

    def add(name, dr, dc, blocks):            # dr, dc (ne, 4) element DOFs, blocks (4, 4)
        trip[name].append((np.repeat(dr, 4, 1).ravel(), np.tile(dc, (1, 4)).ravel(),
                           np.broadcast_to(blocks.ravel(), (ne, 16)).ravel()))

    for layer, (EI, m) in enumerate(layers):
        ke, me = hermite(le, EI, m)
        add("K", edofs(layer), edofs(layer), ke)
        add("M", edofs(layer), edofs(layer), me)
    # Winkler layers: CA between slab (1) and base (2) or ground, subgrade under the base
    springs = [(1, 2 if base else None, p.Kca, p.Cca)] + ([(2, None, p.Ksg, p.Csg)] if base else [])
    for top, bottom, k, c in springs:
        for name, v in (("K", k), ("C", c)):
            add(name, edofs(top), edofs(top), v * unit)
            if bottom is not None:
                add(name, edofs(bottom), edofs(bottom), v * unit)
                add(name, edofs(top), edofs(bottom), -v * unit)
                add(name, edofs(bottom), edofs(top), -v * unit)
    r = 2 * (np.arange(n_bays) * per_bay + per_bay // 2)      # fastener i at node (i + 1/2) per_bay
    s = r + 2 * nn
    for name, v in (("K", p.Kfs), ("C", p.Cfs)):
        trip[name].append((np.concatenate([r, s, r, s]), np.concatenate([r, s, s, r]),
                           np.concatenate([np.full(2 * n_bays, v), np.full(2 * n_bays, -v)])))
    fixed = [layer * 2 * nn + 2 * node for layer in range(len(layers)) for node in (0, nn - 1)]
    free = np.setdiff1d(np.arange(nd), fixed)

    def matrix(name):
        rows, cols, vals = (np.concatenate(x) for x in zip(*trip[name]))
        return sp.csr_matrix((vals, (rows, cols)), shape=(nd, nd))[free][:, free].tocsc()

    rail_w = np.searchsorted(free, 2 * np.arange(1, nn - 1))
    return matrix("K"), matrix("C"), matrix("M"), free, rail_w, np.arange(1, nn - 1) * le


def _receptances(w, Zw, points, node, Kf, Cf, Mf, free, rail_w, h_win, h_fe):
    for f in np.arange(0.0, 501.0, 20.0):
        om = 2 * np.pi * f
        Uw = np.linalg.solve(w.K - om**2 * w.M + 1j * om * w.C, Zw[:, 1::2])
        h_win.append([Zw[:, 2 * i] @ Uw[:, i] for i in range(len(points))])
        rhs = np.zeros((len(free), len(points)), dtype=complex)
        for i, (_, xb) in enumerate(points):
            rhs[rail_w[node[xb]], i] = 1.0
        Uf = spla.splu((Kf - om**2 * Mf + 1j * om * Cf).tocsc()).solve(rhs)
        h_fe.append([Uf[rail_w[node[xa]], i] for i, (xa, _) in enumerate(points)])


@pytest.mark.parametrize("base", ["rigid", "elastic"])
def test_receptance_at_rest_matches_a_finite_element_model(base):
    """Point and transfer receptances at mid-window, at a fastener and mid-bay, 0-500 Hz.

    Both models are the same length with the same simply supported ends, so they differ only by
    their discretisation (modal truncation of the window, FE mesh); measured worst relative
    difference 0.07 % of the largest value over the band (rigid base) and 0.05 % (elastic base);
    bound 1 %."""
    N, per_bay = 60, 8
    w = build_slab(P, N, 180, 120, base)
    Kf, Cf, Mf, free, rail_w, x_nodes = fe_slab_track(P, N, per_bay, base == "elastic")
    mid = N // 2
    at_fastener = (mid + 0.5) * P.lfs
    mid_bay = mid * P.lfs
    # point at a fastener and mid-bay; transfer fastener -> fastener 4 bays on, mid-bay -> a
    # fastener 3.5 bays on (2.6 m and 2.275 m, about the bogie's wheelbase)
    points = [(at_fastener, at_fastener), (mid_bay, mid_bay), (at_fastener, at_fastener + 4 * P.lfs),
              (mid_bay, mid_bay + 3.5 * P.lfs)]
    node = {x: int(np.argmin(np.abs(x_nodes - x))) for pair in points for x in pair}
    assert max(abs(x_nodes[node[x]] - x) for x in node) < 1e-9
    Zw = np.zeros((w.n, len(points) * 2))
    cols = [x for pair in points for x in pair]
    Zw[:w.NM] = w.modes_at(cols).T
    h_win, h_fe = [], []
    with single_thread():           # small dense solves: threads only contend
        _receptances(w, Zw, points, node, Kf, Cf, Mf, free, rail_w, h_win, h_fe)
    h_win, h_fe = np.array(h_win), np.array(h_fe)
    # relative to each receptance's largest value over the band (a transfer receptance passes
    # near zero at some frequencies, where a pointwise relative error means nothing)
    err = np.abs(h_win - h_fe).max(axis=0) / np.abs(h_fe).max(axis=0)
    assert err.max() < 0.01, err


def fe_receptance_at(p, n_bays, per_bay, base, x, f):
    """The FE track's rail receptance H[k, i, j] (m/N) between the points x (m) at frequencies f
    (Hz): point forces and deflections through the rail elements' Hermite shape functions,
    solved as a banded system (DOFs ordered node by node: half-bandwidth 11)."""
    Kf, Cf, Mf, free, _, _ = fe_slab_track(p, n_bays, per_bay, base)
    le = p.lfs / per_bay
    e = np.floor(x / le + 1e-9).astype(int)
    s = x / le - e
    shape = np.stack([1 - 3 * s**2 + 2 * s**3, le * (s - 2 * s**2 + s**3), 3 * s**2 - 2 * s**3,
                      le * (s**3 - s**2)], 1)
    dofs = np.stack([2 * e, 2 * e + 1, 2 * e + 2, 2 * e + 3], 1)     # rail: layer 0
    cols = np.searchsorted(free, dofs)
    assert np.all(free[cols] == dofs)                  # no point on a supported end
    B = np.zeros((len(free), len(x)))
    for j in range(len(x)):
        B[cols[j], j] = shape[j]
    nn = n_bays * per_bay + 1
    layer, rem = np.divmod(free, 2 * nn)
    order = np.lexsort((rem % 2, layer, rem // 2))    # node, then layer, then (w, theta)
    mats = [A[order][:, order].tocoo() for A in (Kf, Cf, Mf)]
    bw = int(max(np.abs(A.row - A.col).max() for A in mats))
    bands = []
    for A in mats:
        ab = np.zeros((2 * bw + 1, A.shape[0]))
        ab[bw + A.row - A.col, A.col] = A.data        # tocsc summed any duplicates
        bands.append(ab)
    Kb, Cb, Mb = bands
    B = B[order]
    H = np.empty((len(f), len(x), len(x)), dtype=complex)
    for k, fk in enumerate(f):
        om = 2 * np.pi * fk
        U = sla.solve_banded((bw, bw), Kb - om**2 * Mb + 1j * om * Cb, B.astype(complex),
                             check_finite=False)
        H[k] = B.T @ U
    return H


@pytest.mark.parametrize("base", ["rigid", "elastic"])
def test_default_window_receptance_matches_a_track_five_times_longer(base):
    """The default window's 4 x 4 receptance at the wheels (where a run starts), at rest,
    0-500 Hz every 10 Hz, against the FE track of 5 times as many bays (585 m on the elastic
    base) with the wheels at its middle, the same distances from its fasteners: within 1 % of
    the largest point receptance at each frequency. A short window's simply supported ends
    reflect the waves the long track carries away (the rail's above ~200 Hz; on the elastic
    base the base beam's above its cut-on, ~29 Hz) into resonances of its own. Measured: the
    default 120 / 180 bays 0.31 / 0.63 %; the former 60-bay default 4.5 % (240 Hz, rigid) and
    12.1 % (40 Hz, elastic). FE at 4 elements per bay: 0.1 % from the modal window of the same
    length (an even number of elements per bay puts a node on every fastener). The reference
    costs 1.7 / 2.4 s (rigid / elastic base, 2 cores under load)."""
    sc = Scenario(track="slab", slab_base=base, duration=0.01)
    window, N = scenario_track(sc), sc.n_sleepers
    xi = wheel_schedule(sc, window, np.zeros(1))[0][0]
    f = np.arange(0.0, 501.0, 10.0)
    n_ref = 5 * N
    shift = P.lfs * round((n_ref * P.lfs / 2 - xi.mean()) / P.lfs)    # whole bays
    ref = fe_receptance_at(P, n_ref, 4, base == "elastic", xi + shift, f)
    R = window.receptance_at_rest(xi, f)
    scale = np.abs(np.einsum("kii->ki", ref)).max(axis=1)[:, None, None]
    err = np.abs(R - ref) / scale
    k = np.unravel_index(np.argmax(err), err.shape)
    assert err.max() < 0.01, f"{100 * err.max():.2f} % at {f[k[0]]:g} Hz, R[{k[1]}, {k[2]}]"


# --- engines -----------------------------------------------------------------------------------
def nrms(x, ref):
    return np.sqrt(np.mean((x - ref) ** 2)) / np.sqrt(np.mean((ref - ref.mean()) ** 2))


@pytest.mark.parametrize("base", ["rigid", "elastic"])
def test_newmark_and_exudyn_agree_on_slab_track(base):
    """Exudyn's small-angle suspension (the model's equations) to 1e-6, its default native
    connectors to 3e-5 (their O(pitch^2) geometry, docs/exudyn.md)."""
    pytest.importorskip("exudyn")
    sc = Scenario(track="slab", slab_base=base, duration=0.6, speed_kmh=300)
    a = simulate(sc, "newmark", progress=False)
    for kinematics, bound in (("small-angle", 1e-6), ("exact", 3e-5)):
        b = simulate(sc, "exudyn", progress=False, kinematics=kinematics)
        for name in ("x", "a", "P", "zr"):
            A, B = getattr(a, name), getattr(b, name)
            live = np.std(A, axis=0) > 0
            d = np.sqrt(np.mean((A - B)[:, live] ** 2, axis=0)) / np.std(A[:, live], axis=0)
            assert d.max() < bound, (kinematics, name, d.max())
        ma, mb = a.metrics(), b.metrics()
        for k, ref in ma.items():
            if isinstance(ref, float) and ref != 0.0:
                assert abs(mb[k] - ref) <= bound * abs(ref), (kinematics, k)


def test_slab_track_is_stiffer_than_ballasted():
    """Static rail deflection 0.44 mm on slab against 0.67 mm on the ballasted track."""
    zs = build(Scenario(track="slab", duration=0.01))
    zb = build(Scenario(track="ballasted", duration=0.01))
    slab = zs.track.rail_deflection(zs.u0, zs.xi[0])
    ball = zb.track.rail_deflection(zb.u0, zb.xi[0])
    assert np.all(slab < 0.75 * ball)


def test_bad_slab_options_are_refused():
    with pytest.raises(ParameterError, match="slab_base"):
        Scenario(track="slab", slab_base="floating")
    with pytest.raises(ParameterError, match="slab_modes"):
        Scenario(track="slab", slab_modes=0)
    with pytest.raises(ParameterError, match="lfs"):
        Scenario(track="slab", speed_kmh=350, dt=0.008)
    with pytest.raises(ParameterError, match="n_sleepers"):
        Scenario(track="slab", n_sleepers=20)
    with pytest.raises(ParameterError, match="Kca"):
        Scenario(track="slab", params=Parameters().replace(Kca=0.0))
    Scenario(track="slab", params=Parameters().replace(Ksg=0.0))     # unused on a rigid base
    with pytest.raises(ParameterError, match="Ksg"):
        Scenario(track="slab", slab_base="elastic", params=Parameters().replace(Ksg=0.0))


def test_spectral_receptance_at_rest_is_the_static_flexibility():
    """At 0 km/h and zero frequency the impulse-run receptance is Z K^-1 Z^T of the window.

    Looser than the ballasted track's 1e-5 for a reason of the model, not of the slab: the rail
    modes k = 2N, 4N ... (wavelength lfs / m) have nodes at every fastener and mid-bay, touch no
    fastener and carry no damping (the rail has none), so an impulse at a wheel between those
    points sets them ringing for good (4.9 kHz and up). On the ballasted track the bogie
    wheelbase and bogie spacing are whole multiples of ls / 2, every wheel sits on such a node
    and they stay at rest; lfs = 0.65 m puts wheels 2-4 elsewhere. The 0.5 s record then holds
    a little of that ringing (tail 6.2e-4 of the peak; 1.2e-3 with 60 bays) and its DC value
    misses those modes' static share: measured 1.2e-5 of the flexibility with the default 120
    bays (2.4e-5 with 60)."""
    from mbs.engines import spectral
    sc = Scenario(track="slab", speed_kmh=0.0, duration=0.01)
    rec = spectral.track_receptance(sc, 600.0)
    model = build(sc)
    trk = model.track
    Z = trk.modes_at(model.xi[0])
    F = np.zeros((trk.n, 4))
    F[:trk.NM] = Z.T
    static = Z @ np.linalg.solve(trk.K, F)[:trk.NM]
    assert np.abs(rec.at(np.array([0.0]))[0] - static).max() < 1e-4 * np.abs(static).max()
    assert rec.tail < 3e-3


def test_spectral_engine_paired_with_the_time_domain_on_slab_track():
    """A seed's own spectral lines through the linearised model against the Newmark engine's RMS
    of that seed (as tests/test_spectral.py does for the ballasted track): every output within
    1 % (measured 0.35 % at 250 km/h, 0.21 % at 350 km/h, worst on the wheel forces)."""
    from mbs.engines import spectral
    sc = Scenario(track="slab", speed_kmh=350.0, duration=16.0, discard=6.0)
    paired = spectral.paired_rms(sc, 3, warp=True)
    res = simulate(sc.replace(seed=3), "newmark", progress=False)
    m = res.metrics()
    td = {n: (float(np.std(res.signal(n)[res.window])) if n.endswith("_force") else m[f"{n}_rms"])
          for n in paired}
    worst = max(abs(paired[n] / td[n] - 1) for n in paired)
    assert worst < 0.01, {n: round(paired[n] / td[n] - 1, 4) for n in paired}


def fastener_force_amplitude(sc):
    """Amplitude (N) of the wheel-1 force at the fastener-passing frequency v / lfs, smooth track."""
    res = simulate(sc.replace(irregularity="none", discard=0.4), engine="newmark", progress=False)
    w = res.window
    om = 2 * np.pi * sc.speed / sc.params.lfs
    t, y = res.t[w], res.signal("wheel1_force")[w]
    A = np.column_stack([np.cos(om * t), np.sin(om * t), np.ones_like(t)])
    c = np.linalg.lstsq(A, y, rcond=None)[0]
    return np.hypot(c[0], c[1])


def test_slab_window_converged_in_modes_and_length():
    """The default (120 bays, 3 rail and 2 slab modes per bay) against one more rail mode per
    bay, one more slab mode per bay and a window of 40 more bays: the fastener-passing force
    within 1 % (docs/slab/convergence.md has the full study)."""
    sc = Scenario(track="slab", speed_kmh=300, duration=1.0)
    N = sc.n_sleepers
    ref = fastener_force_amplitude(sc)
    assert ref > 50.0                                      # there is something to resolve
    for change in (dict(n_modes=4 * N), dict(slab_modes=3 * N), dict(n_sleepers=N + 40)):
        assert fastener_force_amplitude(sc.replace(**change)) == pytest.approx(ref, rel=0.01), change


def test_environment_accepts_slab_track():
    from envs.motor_suspension import DesignConditions
    sc = DesignConditions(track="slab", engine="newmark", duration=0.5).base_scenario(seed=0)
    assert sc.track == "slab"
    assert simulate(sc, "newmark", progress=False).metrics()["motor1_z_acc_rms"] > 0


def test_cli_runs_slab_track(tmp_path):
    from mbs.cli import main
    out = tmp_path / "r.json"
    assert main(["simulate", "--track", "slab", "--slab-base", "elastic", "--engine", "newmark",
                 "--duration", "0.3", "--json", str(out)]) == 0
    import json
    d = json.loads(out.read_text())
    assert d["inputs"]["track"] == "slab" and d["inputs"]["slab_base"] == "elastic"
    assert d["inputs"]["n_sleepers"] == 180 and d["inputs"]["slab_modes"] == 360   # elastic base


def test_modes_standing_on_slab_track():
    """`mbs modes --track slab`: the vehicle's own modes as on the rigid track, plus the
    wheelsets bouncing on the track (P2 modes, 60.6-63.4 Hz on slab; 42.6-44.6 Hz on the
    ballasted track, not run here)."""
    from mbs.analysis.modes import eigen_analysis, on_track_modes
    on = [m for m in on_track_modes(track="slab") if not m["overdamped"]]
    rigid = [m for m in eigen_analysis() if not m["overdamped"]]
    f_on = lambda key: [m["frequency_hz"] for m in on if key in m["label"]]
    f_rigid = lambda key: [m["frequency_hz"] for m in rigid if key in m["label"]]
    for key in ("carbody bounce", "motors bounce"):
        assert f_on(key)[0] == pytest.approx(f_rigid(key)[0], rel=0.01), key
    p2 = f_on("wheelsets bounce")
    assert len(p2) == 4 and all(55.0 < f < 70.0 for f in p2), p2
    assert all(f < 0.5 * min(f_rigid("wheelsets bounce")) for f in p2)   # 223 Hz on the rigid track
