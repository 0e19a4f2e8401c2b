"""The car body as a free-free Euler-Bernoulli beam: bending mode shapes and frequencies.

A uniform beam of length L (``Lcar``), mass per length m = Mc / L and bending stiffness EI
(``EIc``), free at both ends. Its bending modes (Rao, *Vibration of Continuous Systems*, 2007,
Sec. 11.5; Blevins, *Formulas for Natural Frequency and Mode Shape*, Table 8-1) are

    phi_k(s) = cosh(b s) + cos(b s) - sigma_k (sinh(b s) + sin(b s)),   s = x + L/2 in [0, L],
    sigma_k = (cosh(b L) - cos(b L)) / (sinh(b L) - sin(b L)),           b = beta_k,

with beta_k L the k-th positive root of cos(beta L) cosh(beta L) = 1 (4.7300, 7.8532, 10.9956,
...) and circular frequency omega_k = (beta_k L)^2 sqrt(EI / (m L^4)).

Normalisation: this form has mean square 1 over the length, so each modal mass
int m phi_k^2 ds is the whole mass Mc, and phi_k = +2 at the rear free end (x = -L/2). The modes
are orthogonal to each other and to the two rigid-body motions (int m phi_k ds = 0 and
int m x phi_k ds = 0, the free-free end conditions), so gravity does no work on them and the mass
matrix stays diagonal: the rigid bounce and pitch keep their own Mc and Jc.

x is the longitudinal offset from the car body centre (m, + ahead), like every offset in
``mbs.physics.vehicle``; with z positive down a positive modal coordinate q_k moves the point at x down by
phi_k(x) q_k.
"""
from __future__ import annotations

import functools
import math

import numpy as np

from ..util.errors import ParameterError


@functools.lru_cache(maxsize=None)
def beta_L(k: int) -> float:
    """k-th root (k >= 1) of cos(x) cosh(x) = 1 other than zero: 4.7300, 7.8532, 10.9956, ..."""
    if not isinstance(k, (int, np.integer)) or k < 1:
        raise ParameterError(f"bending mode number must be an integer >= 1, got {k!r}")
    # cos x - 1/cosh x changes sign exactly once in (k pi, (k + 1) pi) for k >= 1
    f = lambda x: math.cos(x) - 1.0 / math.cosh(x)
    import scipy.optimize     # here, not at import: the rigid car body (the default) needs none
    return float(scipy.optimize.brentq(f, k * math.pi, (k + 1) * math.pi, xtol=1e-14, rtol=1e-15))


def omega(k: int, L: float, EI: float, mass: float) -> float:
    """Circular frequency (rad/s) of bending mode k of the free-free beam of length L (m),
    bending stiffness EI (N m^2) and total mass ``mass`` (kg)."""
    m = mass / L
    return beta_L(k) ** 2 * math.sqrt(EI / (m * L**4))


def mode_shape(k: int, x, L: float):
    """phi_k at offsets x (m from the centre, |x| <= L/2); normalised as in the module doc."""
    x = np.asarray(x, dtype=float)
    if np.any(np.abs(x) > L / 2 * (1 + 1e-12)):
        raise ParameterError(f"a car body point must lie within +-Lcar/2 = {L / 2} m, got x = {x}")
    B = beta_L(k)
    b = B * (x / L + 0.5)                       # beta s, in [0, beta L]
    # the cancelling exponentials written so that no term exceeds O(1):
    # cosh b - sigma sinh b = (e^b (1 - sigma) + e^-b (1 + sigma)) / 2 with
    # 1 - sigma = (cos B - sin B - e^-B) / (sinh B - sin B)
    # 1 - sigma = (cos B - sin B - e^-B) / (sinh B - sin B), here times e^B
    eB = math.exp(-B)
    c = (math.cos(B) - math.sin(B) - eB) / (0.5 * (1.0 - eB * eB) - math.sin(B) * eB)
    sigma = 1.0 - c * eB
    return 0.5 * c * np.exp(b - B) + 0.5 * (1.0 + sigma) * np.exp(-b) + np.cos(b) - sigma * np.sin(b)
