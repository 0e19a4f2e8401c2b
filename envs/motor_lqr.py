"""The clipped LQR's design model: each motor's equations of motion, cut from the linear vehicle.

The vehicle is the spectral engine's (``mbs.engines.spectral.linear.linear_vehicle``, elastic
motors, affine in Cm1 and Cm2): M, K and C over its coordinates q with the hanger dampers
taken out (Cm1 = Cm2 = 0 in C), because the semi-active dampers are the inputs. Their rows are
the hanger connectors' (``LinearVehicle.forces``, from
``mbs.analysis.motor_health.motor_force_connectors``): stroke s_h = w_h . q, and a damper force
u_h (N, positive in elongation, the force c ds/dt the damper puts on the motor) enters the
equations as -w_h u_h. For motor i, with m its coordinates (zm_i, bm_i) and r all the others,

    M_mm q_m'' + C_mm q_m' + K_mm q_m = -W_m^T u - K_mr q_r - C_mr q_r'
    s = W_m q_m + W_r q_r                       (W: the motor's two hanger rows, 2 x n)

and with the state x = (s, q_m') (its strokes, its absolute bounce and pitch velocities: what
the controller measures or integrates) q_m = W_m^-1 (s - W_r q_r), so

    x' = A x + B u + E d,   d = (q_r, q_r'),
    A = [[0, W_m], [-M_mm^-1 K_mm W_m^-1, -M_mm^-1 C_mm]],   B = [[0], [-M_mm^-1 W_m^T]].

This is exact: the rest of the vehicle (frame, wheelset, car body) enters only through the
disturbance d. The LQR takes d as exogenous (its gains do not depend on it), so what the
design leaves out is the motor's feedback on the frame through d. The bearing Kmb is in K_mm;
the part of its force that depends on the wheelset rather than on the strokes is in E.
"""
from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from mbs.engines.newmark_stepper import HANGERS
from mbs.engines.spectral.linear import linear_vehicle
from mbs.physics.parameters import GRAVITY, Parameters

DAMPER_SYMBOLS = ("Cm1", "Cm2")     # the hanger dampers: the inputs, out of the design's C


@dataclass(frozen=True)
class MotorModel:
    """One motor's design model x' = A x + B u + E d (module docstring), x = (s1, s2, zm',
    bm') in m and m/s, rad/s; u the two hanger damper forces (N), Cm1's then Cm2's; d = (q_r,
    q_r') over the other coordinates ``rest`` (indices into the vehicle's q)."""
    A: np.ndarray               # (4, 4)
    B: np.ndarray               # (4, 2)
    E: np.ndarray               # (4, 2 len(rest))
    motor: tuple                # indices of zm_i, bm_i in q
    rest: tuple                 # indices of the other coordinates
    mass: float                 # kg, the motor's (M_mm[0, 0])
    from_points: np.ndarray     # (2, 2): q_m' from the two hanger (motor) points' velocities


@functools.lru_cache(maxsize=8)
def motor_models(p: Parameters, carbody_modes: int = 0, motor_rotor: str = "lumped") -> tuple:
    """(MotorModel of motors 1-4) of the vehicle with parameters ``p`` (its Cm1, Cm2 unused:
    the dampers are the inputs)."""
    lv = linear_vehicle(p, "elastic", DAMPER_SYMBOLS, carbody_modes, motor_rotor)
    names = lv.coords           # elastic motors: q is the full coordinates (T = I)
    rows = {name: w for name, w, *_ in lv.forces}
    M, K, C = lv.M, lv.K0, lv.C0
    out = []
    for i in range(1, 5):
        W = np.array([rows[f"motor{i}_{h}_force"] for j, h in HANGERS if j == i])     # (2, n)
        m = [names.index(f"zm{i}"), names.index(f"bm{i}")]
        r = [k for k in range(len(names)) if k not in m]
        Wm_inv = np.linalg.inv(W[:, m])
        Minv = np.linalg.inv(M[np.ix_(m, m)])
        Kmm, Cmm = K[np.ix_(m, m)], C[np.ix_(m, m)]
        A = np.zeros((4, 4))
        A[:2, 2:] = W[:, m]
        A[2:, :2] = -Minv @ Kmm @ Wm_inv
        A[2:, 2:] = -Minv @ Cmm
        B = np.zeros((4, 2))
        B[2:] = -Minv @ W[:, m].T
        nr = len(r)
        E = np.zeros((4, 2 * nr))
        E[:2, nr:] = W[:, r]
        E[2:, :nr] = -Minv @ (K[np.ix_(m, r)] - Kmm @ Wm_inv @ W[:, r])
        E[2:, nr:] = -Minv @ C[np.ix_(m, r)]
        # the motor points move by -W_m q_m (a hanger's elongation is frame minus motor point)
        out.append(MotorModel(A, B, E, tuple(m), tuple(r), float(M[m[0], m[0]]), -Wm_inv))
    return tuple(out)


def lqr_gains(models, normalisation: dict, weights: dict, rho: float) -> np.ndarray:
    """(4, 2, 4) gains, u = -gain x per motor, of the LQR on the env's motor cost:
    w_z zm''^2 / J_z0 + w_b bm''^2 / J_b0 (J·0 the passive episode's mean squares,
    ``normalisation``; w the env's ``weights``) plus ``rho`` u^2 / (Mm g)^2 per force.
    The accelerations are the design model's, q_m'' = A[2:] x + B[2:] u."""
    Wy = np.diag([np.sqrt(weights["motor_z"] / normalisation["motor_z"]),
                  np.sqrt(weights["motor_pitch"] / normalisation["motor_pitch"])])
    gains = []
    for mod in models:
        Cy, Dy = Wy @ mod.A[2:], Wy @ mod.B[2:]
        Q = Cy.T @ Cy
        R = Dy.T @ Dy + rho * np.eye(2) / (mod.mass * GRAVITY) ** 2
        N = Cy.T @ Dy
        P = scipy.linalg.solve_continuous_are(mod.A, mod.B, Q, R, s=N)
        gains.append(np.linalg.solve(R, mod.B.T @ P + N.T))
    return np.array(gains)
