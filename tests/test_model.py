"""Structure of the model: symmetric matrices, reductions, static equilibrium."""
import numpy as np
import pytest

from mbs import Parameters, Scenario, build, simulate
from mbs.physics.track import build_track, _shift_matrix
from mbs.physics.vehicle import COORDS, IDX, build_vehicle


@pytest.mark.parametrize("motor", ["elastic", "lumped", "isolated"])
def test_vehicle_matrices_symmetric_positive(motor):
    veh = build_vehicle(Parameters(), motor)
    for A in (veh.M, veh.C, veh.K):
        assert np.allclose(A, A.T, rtol=0, atol=1e-9 * np.abs(A).max())
    assert np.all(np.linalg.eigvalsh(veh.M) > 0)
    assert np.all(np.linalg.eigvalsh(veh.K) > -1e-6 * np.abs(veh.K).max())


def test_track_matrices_symmetric_positive_definite():
    trk = build_track(Parameters(), 40, 80)
    for A in (trk.M, trk.C, trk.K):
        assert np.allclose(A, A.T, rtol=0, atol=1e-12 * np.abs(A).max())
    assert np.linalg.eigvalsh(trk.K).min() > 0  # subgrade holds the track


def test_elastic_stiffness_matches_paper_motor_equation():
    """Row zm1 of K is Eq. (11) of the paper (its stiffness terms) with the index slip of Eq. (15) fixed."""
    p = Parameters()
    K = build_vehicle(p, "elastic").K
    row = K[IDX["zm1"]]
    d = p.Lb - p.L1 - p.L2
    expect = np.zeros(len(COORDS))
    # -Km1 (zm1 - L1 bm1 - zt1 + Lb bt1) - Km2 (zm1 + L2 bm1 - zt1 + d bt1) - Kmb (zm1 - zw1)
    expect[IDX["zm1"]] = p.Km1 + p.Km2 + p.Kmb
    expect[IDX["bm1"]] = -p.Km1 * p.L1 + p.Km2 * p.L2
    expect[IDX["zt1"]] = -p.Km1 - p.Km2
    expect[IDX["bt1"]] = p.Km1 * p.Lb + p.Km2 * d
    expect[IDX["zw1"]] = -p.Kmb
    assert np.allclose(row, expect)
    # motor 3 is tied to wheelset 3 (Eq. 15 prints zw1)
    assert K[IDX["zm3"], IDX["zw3"]] == -p.Kmb and K[IDX["zm3"], IDX["zw1"]] == 0


def test_lumped_keeps_total_mass_and_drops_motor_coordinates():
    p = Parameters()
    full = build_vehicle(p, "elastic")
    lumped = build_vehicle(p, "lumped")
    ones_full = np.zeros(18); ones_full[[IDX[c] for c in COORDS if c[0] == "z"]] = 1
    ones_l = np.linalg.lstsq(lumped.T, ones_full, rcond=None)[0]  # rigid vertical translation
    assert ones_l @ lumped.M @ ones_l == pytest.approx(ones_full @ full.M @ ones_full)
    assert lumped.n == 10


@pytest.mark.parametrize("track", ["rigid", "ballasted"])
@pytest.mark.parametrize("motor", ["elastic", "lumped"])
def test_static_equilibrium_wheel_loads(track, motor):
    model = build(Scenario(track=track, motor=motor, irregularity="none", duration=0.01))
    assert np.allclose(model.P_init, model.P0, rtol=1e-8)


@pytest.mark.parametrize("track", ["rigid", "ballasted"])
def test_nothing_moves_without_excitation(track):
    """At standstill (and on the rigid track at speed) without irregularity or unbalance."""
    p = Parameters().replace(e=0.0)
    for speed in ([0.0, 250.0] if track == "rigid" else [0.0]):
        res = simulate(Scenario(params=p, track=track, irregularity="none", speed_kmh=speed,
                                duration=0.3), engine="newmark", progress=False)
        assert np.abs(res.x).max() < 1e-9
        assert np.abs(res.a).max() < 1e-6
        assert np.allclose(res.P, res.static_wheel_load, rtol=1e-7)


def test_shift_matrix_is_the_exact_projection():
    L, d, NM = 24.0, 0.6, 12
    u = np.linspace(0, L - d, 400001)
    Z = lambda x, k: np.sqrt(2 / L) * np.sin(k * np.pi * x / L)
    S = np.array([[np.trapezoid(Z(u, k) * Z(u + d, h), u) for h in range(1, NM + 1)]
                  for k in range(1, NM + 1)])
    assert np.allclose(_shift_matrix(NM, L, d), S, atol=1e-8)
    assert np.allclose(_shift_matrix(NM, L, 0.0), np.eye(NM))


def test_isolated_motor_has_no_wheel_outputs():
    res = simulate(Scenario(motor="isolated", duration=0.2), engine="newmark", progress=False)
    m = res.metrics()
    assert m["wheel1_force_max"] is None and m["static_wheel_load"] is None
    assert m["carbody_z_acc_rms"] == 0.0 and m["motor1_z_acc_rms"] > 1.0


def test_solver_failure_names_time_reached():
    """beta = 0.02 makes Newmark conditionally stable: the stiff rail modes blow up."""
    from mbs import SolverError
    with pytest.raises(SolverError, match=r"simulated time reached: \d+\.\d+ s") as err:
        simulate(Scenario(duration=0.5, newmark_beta=0.02), engine="newmark", progress=False)
    assert 0.0 <= err.value.time_reached < 0.5


def test_modes_plot_on_a_track_and_overdamped_names(tmp_path, capsys):
    """`mbs modes --track slab --plot` draws the on-track modes (not the rigid-track file again),
    and the overdamped car body mode is named apart from the oscillatory one (issue 27, item 5)."""
    from mbs.cli import main
    rigid, slab = tmp_path / "rigid.png", tmp_path / "slab.png"
    assert main(["modes", "--plot", str(rigid)]) == 0
    out = capsys.readouterr().out
    labels = [ln.split("  ")[-1].strip() for ln in out.splitlines() if "carbody bounce" in ln]
    assert len(labels) == 2 and len(set(labels)) == 2, labels
    assert main(["modes", "--track", "slab", "--plot", str(slab)]) == 0
    assert rigid.read_bytes() != slab.read_bytes()


@pytest.mark.parametrize("motor_rotor", ["lumped", "separate"])
@pytest.mark.parametrize("motor", ["elastic", "lumped", "isolated"])
def test_reduced_bodies_move_with_the_reduced_mass_matrix(motor, motor_rotor):
    """vehicle.reduced_bodies (the bodies an engine builds, a lumped motor in its frame) carry
    the mass and pitch inertia the reduction T^T M T gives their coordinates."""
    from mbs.physics.vehicle import reduced_bodies
    p = Parameters()
    veh = build_vehicle(p, motor, 2, motor_rotor)
    got = reduced_bodies(p, veh)
    assert {b.name for b in got} == {name for name, _ in veh.nodes}
    for b in got:
        iz = veh.names.index(veh.coords[b.z])
        assert b.mass == pytest.approx(veh.M[iz, iz], rel=1e-14)
        if b.beta is not None:
            ib = veh.names.index(veh.coords[b.beta])
            assert b.inertia == pytest.approx(veh.M[ib, ib], rel=1e-14)
            assert veh.M[iz, ib] == 0.0
