"""The clipped LQR's design model (envs.motor_lqr) against what it was not built from: the hand
derivation of a motor on its two hangers, the vehicle's own equations of motion, the isolated
motors' modes; and its gains following a change of the vehicle."""
import types

import gymnasium as gym
import numpy as np
import pytest

import envs  # noqa: F401  (registers the envs)
from envs.controllers import ClippedLQR, run_episode
from envs.motor_lqr import lqr_gains, motor_models
from mbs import Parameters
from mbs.physics.vehicle import build_vehicle

NORM = {"motor_z": 12.0, "motor_pitch": 80.0}       # m2/s4, rad2/s4: passive-sized mean squares
WEIGHTS = {"motor_z": 1.0, "motor_pitch": 1.0}


def hand_model(p, i):
    """Motor i (0-3) on its two hangers without the bearing, derived by hand: the end beam
    hanger's motor point at x1 = s L1, the crossbeam one's at x2 = -s L2 (s = +1 for motors 1,
    3 at the leading side of their frames), a point moving by z - x beta; strokes frame minus
    motor point, ds/dt = v_frame - G v, M v' = G^T (K s + u)."""
    s = (1, -1, 1, -1)[i]
    G = np.array([[1.0, -s * p.L1], [1.0, s * p.L2]])
    K = np.diag([p.Km1, p.Km2])
    Minv = np.diag([1 / p.Mm, 1 / p.Jm])
    A = np.zeros((4, 4))
    A[:2, 2:] = -G
    A[2:, :2] = Minv @ G.T @ K
    B = np.zeros((4, 2))
    B[2:] = Minv @ G.T
    return A, B


def test_without_the_bearing_the_design_model_is_the_hand_derivation():
    p = Parameters().replace(Kmb=0.0)
    for i, mod in enumerate(motor_models(p)):
        A, B = hand_model(p, i)
        assert np.abs(mod.A - A).max() <= 1e-12 * np.abs(A).max()
        assert np.abs(mod.B - B).max() <= 1e-12 * np.abs(B).max()


def test_design_model_is_the_vehicle_given_the_disturbance():
    """For any state of the whole vehicle and any damper forces, each motor's x' = A x + B u +
    E d equals the strokes' rates and the motor's accelerations of the vehicle's own equations
    M q'' = -K q - C q' - sum_h w_h u_h (dampers out of C), bearing Kmb included."""
    p = Parameters()
    veh = build_vehicle(p.replace(Cm1=0.0, Cm2=0.0))
    W = {(c.index, c.kind): c.w for c in veh.connectors if c.kind in ("km1", "km2")}
    rng = np.random.default_rng(0)
    q, v, u = rng.normal(size=veh.n) * 1e-3, rng.normal(size=veh.n) * 1e-2, rng.normal(size=8) * 1e3
    Wh = np.array([W[(i, h)] for i in range(1, 5) for h in ("km1", "km2")])
    qdd = np.linalg.solve(veh.M, -veh.K @ q - veh.C @ v - Wh.T @ u)
    for i, mod in enumerate(motor_models(p)):
        Wi = Wh[2 * i:2 * i + 2]
        m, r = list(mod.motor), list(mod.rest)
        assert [veh.names[k] for k in m] == [f"zm{i + 1}", f"bm{i + 1}"]
        x = np.concatenate([Wi @ q, v[m]])
        d = np.concatenate([q[r], v[r]])
        got = mod.A @ x + mod.B @ u[2 * i:2 * i + 2] + mod.E @ d
        want = np.concatenate([Wi @ v, qdd[m]])
        assert np.abs(got - want).max() <= 1e-10 * np.abs(want).max()


def test_design_model_modes_are_the_isolated_motors_with_their_bearing():
    """With the rest of the vehicle held (d = 0) the design model is the ``isolated`` option's
    motor on its hangers and bearing: the same natural frequencies. Kmb = 1e4 N/m moves the
    bounce mode's (14.5 Hz) by 0.5 %, far above the tolerance, so a model without the bearing
    fails."""
    p = Parameters()
    iso = build_vehicle(p, "isolated")
    for i, mod in enumerate(motor_models(p)):
        ix = [iso.names.index(f"zm{i + 1}"), iso.names.index(f"bm{i + 1}")]
        w2 = np.sort(np.linalg.eigvals(np.linalg.solve(iso.M[np.ix_(ix, ix)],
                                                       iso.K[np.ix_(ix, ix)])).real)
        lam = np.linalg.eigvals(mod.A)
        assert np.abs(lam.real).max() <= 1e-9 * np.abs(lam).max()     # undamped
        got = np.sort(np.abs(lam) ** 2)[::2]
        assert np.allclose(got, w2, rtol=1e-9, atol=0)
        bare = np.sort(np.abs(np.linalg.eigvals(hand_model(p, i)[0])) ** 2)[::2]
        assert np.abs(bare / w2 - 1).max() > 1e-3


def test_gains_follow_the_vehicle():
    """Km1 doubled in the parameters: the gains are those of the hand model with Km1 doubled,
    and differ from Table 1's."""
    p = Parameters().replace(Kmb=0.0)
    stiff = p.replace(Km1=2 * p.Km1)
    g_stiff = lqr_gains(motor_models(stiff), NORM, WEIGHTS, 1.0)
    hand = [types.SimpleNamespace(A=A, B=B, mass=stiff.Mm)
            for A, B in (hand_model(stiff, i) for i in range(4))]
    g_hand = lqr_gains(hand, NORM, WEIGHTS, 1.0)
    assert np.abs(g_stiff - g_hand).max() <= 1e-8 * np.abs(g_hand).max()
    g_table1 = lqr_gains(motor_models(p), NORM, WEIGHTS, 1.0)
    change = np.abs(g_stiff[:, :, :2] - g_table1[:, :, :2]).max() / np.abs(g_table1[:, :, :2]).max()
    assert change > 0.1


def test_clipped_lqr_in_the_env_follows_its_parameters():
    """The controller takes its gains from the episode's vehicle (Km1 doubled: the stiff
    vehicle's), converts hanger-point velocities to the motor's as the geometry says, keeps
    its actions in the box and beats the passive design on a short episode."""
    p = Parameters()
    stiff = p.replace(Km1=2 * p.Km1)
    env = gym.make("MotorSuspensionControl-v0", settle_s=0.1, episode_s=0.2, params=stiff)
    u = env.unwrapped
    ctl = ClippedLQR(rho=1.0)
    env.reset(seed=3)
    ctl.reset(u)
    want = lqr_gains(motor_models(stiff), u.normalisation, u.weights, 1.0)
    assert np.array_equal(ctl.gains, want)
    other = lqr_gains(motor_models(p), u.normalisation, u.weights, 1.0)
    assert np.abs(ctl.gains - other).max() > 0.1 * np.abs(other).max()
    zb = np.array([0.3, -1.7])
    for i, mod in enumerate(motor_models(stiff)):
        s = (1, -1, 1, -1)[i]                  # hand_model's geometry
        points = zb[0] - np.array([s * stiff.L1, -s * stiff.L2]) * zb[1]
        assert np.allclose(mod.from_points @ points, zb, rtol=1e-12, atol=0)
    r = run_episode(env, ctl, seed=3)
    assert r["cost"] < 1.0
