"""The vehicle, linear in its suspension parameters: M, and K, C affine in the suspension
symbols, its output rows, and its complex modes."""
from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from ...analysis import motor_health, outputs, rotor_health
from ...physics.scenario import Scenario
from ...physics.parameters import Parameters
from ...util.cache import BoundedCache
from ...physics.vehicle import COORDS, build_vehicle, symmetry_basis


def output_rows(p: Parameters, coords: tuple = COORDS) -> dict:
    """{signal name: (w over the full coordinates, derivative order)}: the spectral engine's
    outputs that are fixed combinations of the coordinates, the catalogue's spectral subset of
    ``mbs.analysis.outputs.linear_signals``. The motor suspension forces k (w.x) + c (w.v) and
    the hanger travel w.x are added per design from the same connectors (LinearVehicle.forces,
    LinearSystem)."""
    return {name: row for name, row in outputs.linear_signals(p, coords).items()
            if outputs.is_spectral_signal(name)}


# eta1, eta2 enter neither K nor C (their dK, dC are zero): with mount_model="hysteretic" they
# scale the hangers' stiffness patterns into the hysteretic damping D (system.LinearSystem), so a
# design search over them shares one vehicle too
LINEAR_SYMBOLS = ("Km1", "Km2", "Kmb", "Kpz", "Ksz", "Cm1", "Cm2", "Cpz", "Csz", "eta1", "eta2")


@dataclass(frozen=True)
class LinearVehicle:
    """M, and K, C affine in the suspension symbols: K = K0 + sum_s value_s dK_s (exact)."""
    motor: str
    symbols: tuple
    M: np.ndarray
    K0: np.ndarray
    C0: np.ndarray
    dK: np.ndarray          # (n_s, n, n)
    dC: np.ndarray
    T: np.ndarray
    wheel: np.ndarray
    f_unbalance: np.ndarray
    has_wheels: bool
    coords: tuple = COORDS      # the full coordinates (rows of T)
    forces: tuple = ()      # (output name, w over q, k0, c0, dk (n_s,), dc (n_s,)): k = k0 + values dk
    symmetry: tuple | None = None   # (Q, n_plus) of vehicle.symmetry_basis, for every design

    def force_coefficients(self, values: np.ndarray, names=None) -> dict:
        """{output name: (k (n_d,), c (n_d,))} of the motor suspension connectors for designs
        values (only those in ``names`` if given)."""
        return {name: (k0 + values @ dk, c0 + values @ dc) for name, _, k0, c0, dk, dc in self.forces
                if names is None or name in names}

    def matrices(self, values: np.ndarray):
        """Stacked K, C for designs values (n_d, n_s) in the order of ``symbols``."""
        K = self.K0 + np.einsum("ds,sij->dij", values, self.dK)
        C = self.C0 + np.einsum("ds,sij->dij", values, self.dC)
        return K, C


def linear_vehicle(p: Parameters, motor: str, symbols: tuple, carbody_modes: int = 0,
                   motor_rotor: str = "lumped") -> LinearVehicle:
    zero = p.replace(**{s: 0.0 for s in symbols})
    base = build_vehicle(zero, motor, carbody_modes, motor_rotor)
    dK, dC = [], []
    for s in symbols:
        v = build_vehicle(zero.replace(**{s: 1.0}), motor, carbody_modes, motor_rotor)
        dK.append(v.K - base.K)
        dC.append(v.C - base.C)
    n = base.n
    shape = (len(symbols), n, n)
    # the connector forces are affine in the symbols as well: k = k0 + sum_s value_s dk_s
    cons0 = motor_health.motor_force_connectors(zero, motor, base.coords)
    cons1 = [motor_health.motor_force_connectors(zero.replace(**{s: 1.0}), motor, base.coords)
             for s in symbols]
    forces = [(name, base.T.T @ con.w, con.k, con.c,
               np.array([c1[name].k - con.k for c1 in cons1]),
               np.array([c1[name].c - con.c for c1 in cons1])) for name, con in cons0.items()]
    # the separate rotors' bearings, coupling and magnetic pull (no suspension symbol in them)
    forces += [(name, base.T.T @ con.w, con.k, con.c, np.zeros(len(symbols)), np.zeros(len(symbols)))
               for name, con in rotor_health.force_connectors(zero, base.coords).items()]
    # fore-aft symmetric for every design if M, the wheel springs and each affine part commute
    # with the mirror map: the complex modes then split into two half-size problems
    symmetry = symmetry_basis(base.names, base.M, base.K, base.C, base.wheel.T @ base.wheel, *dK, *dC)
    return LinearVehicle(motor, tuple(symbols), base.M, base.K, base.C,
                         np.array(dK).reshape(shape), np.array(dC).reshape(shape), base.T,
                         base.wheel, base.f_unbalance, base.has_wheels, coords=base.coords,
                         forces=tuple(forces), symmetry=symmetry)



_OTHERS = BoundedCache(1)


def other_values(p: Parameters, symbols: tuple) -> tuple:
    """The values of every parameter of ``p`` but ``symbols``, in field order: the key of what
    a design search over ``symbols`` shares between designs (the vehicle, its outputs, its
    keys). The last answer is kept, by identity of ``p`` (held alive), as three lookups per
    evaluation ask for it."""
    return _OTHERS.get_for(p, lambda: tuple(v for k, v in p.__dict__.items() if k not in symbols),
                           key=symbols)


_MASS_BLOCKS = BoundedCache(32)


def _mass_blocks(M: np.ndarray, symmetry) -> list:
    """[(Q_b^T M Q_b, its inverse)] of the symmetry's blocks: the same for every design of a
    vehicle, so kept (by identity of M and the basis, which the entry holds alive)."""
    def compute():
        Q, n_plus = symmetry
        out = []
        for B in (Q[:, :n_plus], Q[:, n_plus:]):
            if B.shape[1]:
                Mb = B.T @ M @ B
                out.append((Mb, np.linalg.inv(Mb)))
        return out
    return _MASS_BLOCKS.get_for(M, compute, others=(symmetry,))


def _modal(Kp: np.ndarray, C: np.ndarray, M: np.ndarray, symmetry=None, Minv=None):
    """Complex modes of the stacked systems (n_d, n, n): eigenvalues (n_d, 2n), right
    eigenvectors' displacement part (n_d, n, 2n) and left projections of a force (n_d, 2n, n).

    With ``symmetry`` = (Q, n_plus) (vehicle.symmetry_basis) the system is block diagonal in the
    symmetric / antisymmetric coordinates Q^T q, and each block is solved on its own: two
    eigenproblems of half the size, about a quarter of the cost."""
    if symmetry is not None:
        Q, n_plus = symmetry
        blocks = [B for B in (Q[:, :n_plus], Q[:, n_plus:]) if B.shape[1]]
        parts = [_modal(B.T @ Kp @ B, B.T @ C @ B, Mb, Minv=Mb_inv)
                 for B, (Mb, Mb_inv) in zip(blocks, _mass_blocks(M, symmetry))]
        lam = np.concatenate([l for l, _, _ in parts], axis=-1)
        V = np.concatenate([B @ v for B, (_, v, _) in zip(blocks, parts)], axis=-1)
        L = np.concatenate([l @ B.T for B, (_, _, l) in zip(blocks, parts)], axis=-2)
        return lam, V, L
    n_d, n, _ = Kp.shape
    Minv = np.linalg.inv(M) if Minv is None else Minv
    A = np.zeros((n_d, 2 * n, 2 * n))
    A[:, :n, n:] = np.eye(n)
    A[:, n:, :n] = -Minv @ Kp
    A[:, n:, n:] = -Minv @ C
    lam, V = np.linalg.eig(A)
    Vinv = np.linalg.inv(V)
    return lam, V[:, :n, :], Vinv[:, :, n:] @ Minv



@functools.lru_cache(maxsize=16)
def _linear_cached(p: Parameters, motor: str, symbols: tuple, carbody_modes: int = 0,
                   motor_rotor: str = "lumped") -> LinearVehicle:
    return linear_vehicle(p, motor, symbols, carbody_modes, motor_rotor)


def _design_split(sc: Scenario):
    """The vehicle affine in all LINEAR_SYMBOLS (cached on everything else, so a design search
    over suspension values builds it once) and this scenario's values of them."""
    p = sc.params
    rest = p.replace(**{s: 0.0 for s in LINEAR_SYMBOLS})
    values = np.array([[getattr(p, s) for s in LINEAR_SYMBOLS]])
    return _linear_cached(rest, sc.motor, LINEAR_SYMBOLS, sc.bending_modes, sc.motor_rotor), values
