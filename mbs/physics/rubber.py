"""Hysteretic rubber: the complex stiffness K (1 + i eta), and the causal model that stands for it
in the time domain.

``mount_model="hysteretic"`` (Scenario) makes each motor hanger Km_i a rubber element of loss
factor eta_i (Parameters eta1, eta2), in parallel with the viscous Cm_i (a hydraulic damper, or
none). The spectral engine uses K (1 + i eta) itself at every frequency. A time-domain engine
cannot: a loss that does not depend on frequency is not causal. It uses a **generalized Maxwell
ladder** fitted here, an elastic spring a0 K in parallel with N spring-dashpot branches of
stiffness a_j K and relaxation time tau_j,

    K_fit(omega) / K = a0 + sum_j a_j (i omega tau_j) / (1 + i omega tau_j),

with every a >= 0 (each branch dissipates: the ladder is passive, so it cannot make a stable
vehicle unstable).

**What the fit can reach.** A causal stiffness obeys the Kramers-Kronig relations: its storage
part is fixed by its loss part. A loss eta K held over a band makes the storage stiffness rise
across it by about (2 eta / pi) ln(f2 / f1) K (the constant-loss causal element, whose storage
grows as ln omega): over 1-500 Hz 0.20 K at eta = 0.05 and 1.19 K at eta = 0.3. So no causal
model, and no passive ladder, keeps both the magnitude and the loss factor of K (1 + i eta)
within 2 % over 1-500 Hz: the fit below (the minimax over FIT_BAND_HZ of the storage and loss
errors relative to K and eta K, a linear programme over a fixed grid of relaxation times, 3 per
decade) is the closest a passive
ladder gets, and ``fit_errors`` states how close (docs/mounts.md: largest magnitude errors
8-34 %, loss factor errors 17-48 % over 1-500 Hz for eta 0.05-0.3, and what that does to the
responses).
"""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from ..util.errors import ParameterError

MOUNT_MODELS = ("viscous", "hysteretic")
FIT_BAND_HZ = (1.0, 500.0)      # the band the ladder is fitted over
ETA_DESIGN_RANGE = (0.05, 0.3)   # the loss factors of filled NR / NBR mounts (mbs.physics.mounts)
TAUS_PER_DECADE = 3
TAU_MARGIN_DECADES = 1.0        # relaxation frequencies reach a decade beyond the band
# the elastic spring's share: at least half the stiffness (the ladder's static stiffness a0 K;
# rubber's dynamic-to-static stiffness ratio is 1.2-2), else the best fit holds the motor on
# slow branches alone and it creeps under its weight
STATIC_MIN = 0.5
FIT_POINTS = 240                # log-spaced frequencies the minimax is taken over


@dataclass(frozen=True)
class Ladder:
    """A fitted Maxwell ladder, per unit stiffness: K_fit / K = a0 + sum a_j iwt_j / (1 + iwt_j)."""
    eta: float
    a0: float                   # elastic spring (static stiffness / K)
    a: tuple                    # branch stiffnesses / K
    tau: tuple                  # branch relaxation times, s

    def stiffness(self, f_hz) -> np.ndarray:
        """K_fit(f) / K (complex) at frequencies f_hz (Hz)."""
        x = 2j * math.pi * np.asarray(f_hz, dtype=float)[..., None] * np.asarray(self.tau)
        return self.a0 + (x / (1.0 + x)) @ np.asarray(self.a)

    def stiffness_at(self, w) -> np.ndarray:
        """K_fit / K at angular frequencies w (rad/s), any shape."""
        return self.stiffness(np.asarray(w, dtype=float) / (2 * math.pi))


def check_mount_model(model: str) -> str:
    if model not in MOUNT_MODELS:
        raise ParameterError(f"mount_model must be one of {MOUNT_MODELS}, got {model!r}")
    return model


def check_loss_factor(name: str, eta) -> float:
    """A hanger loss factor in [0, 1] (0: a plain spring)."""
    try:
        eta = float(eta)
    except (TypeError, ValueError):
        raise ParameterError(f"{name} (hanger loss factor) must be a number in [0, 1], got {eta!r}") from None
    if not 0.0 <= eta <= 1.0:
        raise ParameterError(f"{name} (hanger loss factor) must lie in [0, 1], got {eta!r}")
    return eta


@functools.lru_cache(maxsize=64)
def fit(eta: float) -> Ladder:
    """The passive Maxwell ladder closest to 1 + i eta over FIT_BAND_HZ: the minimax of
    max(|Re K_fit/K - 1|, |Im K_fit/K - eta| / eta) (branches with no stiffness dropped)."""
    from scipy.optimize import linprog
    eta = check_loss_factor("eta", eta)
    if eta == 0.0:
        return Ladder(0.0, 1.0, (), ())
    f1, f2 = FIT_BAND_HZ
    f = np.logspace(math.log10(f1), math.log10(f2), FIT_POINTS)
    lo, hi = math.log10(f1) - TAU_MARGIN_DECADES, math.log10(f2) + TAU_MARGIN_DECADES
    fr = np.logspace(lo, hi, int(round((hi - lo) * TAUS_PER_DECADE)) + 1)
    tau = 1.0 / (2 * math.pi * fr)
    x = 2j * math.pi * f[:, None] * tau[None]
    B = np.concatenate([np.ones((f.size, 1)), x / (1 + x)], axis=1)     # (n_f, 1 + N)
    n = B.shape[1]
    ones = np.ones((f.size, 1))
    # |Re - 1| <= t and |Im - eta| <= eta t: the storage stiffness and the loss relative to K
    # (1 + i eta), each within t (the minimax of the complex error alone would trade the loss,
    # a small part of |K|, for the storage, and leave the mount without its damping)
    rows = [np.hstack([B.real, -ones]), np.hstack([-B.real, -ones]),
            np.hstack([B.imag, -eta * ones]), np.hstack([-B.imag, -eta * ones])]
    rhs = [np.full(f.size, 1.0), np.full(f.size, -1.0), np.full(f.size, eta), np.full(f.size, -eta)]
    res = linprog(np.r_[np.zeros(n), 1.0], A_ub=np.vstack(rows), b_ub=np.concatenate(rhs),
                  bounds=[(STATIC_MIN, None)] + [(0.0, None)] * n, method="highs")
    if not res.success:
        raise ParameterError(f"the Maxwell ladder fit for eta = {eta} failed: {res.message}")
    a = res.x[:n]
    keep = a[1:] > 1e-9 * a.max()
    return Ladder(eta, float(a[0]), tuple(float(v) for v in a[1:][keep]),
                  tuple(float(v) for v in tau[keep]))


def fit_errors(ladder: Ladder, band=FIT_BAND_HZ, n: int = 2000) -> dict:
    """The fit against K (1 + i eta) over ``band`` (Hz): the largest relative errors of the
    magnitude, of the loss factor and of the complex stiffness, and where they occur."""
    f = np.logspace(math.log10(band[0]), math.log10(band[1]), n)
    k = ladder.stiffness(f)
    target = 1.0 + 1j * ladder.eta
    mag = np.abs(k) / abs(target) - 1.0
    loss = (k.imag / k.real) / ladder.eta - 1.0 if ladder.eta > 0 else np.zeros(n)
    cplx = np.abs(k - target) / abs(target)
    return {"eta": ladder.eta, "band_hz": list(band), "branches": len(ladder.a),
            "magnitude_error": float(np.abs(mag).max()),
            "magnitude_error_at_hz": float(f[np.argmax(np.abs(mag))]),
            "loss_factor_error": float(np.abs(loss).max()),
            "loss_factor_error_at_hz": float(f[np.argmax(np.abs(loss))]),
            "complex_error": float(cplx.max()),
            "static_stiffness_ratio": ladder.a0}


def causal_storage_rise(eta: float, band=FIT_BAND_HZ) -> float:
    """(2 eta / pi) ln(f2 / f1): the rise of the storage stiffness (per K) across ``band`` that
    a causal stiffness with the loss eta K over the band has (Kramers-Kronig)."""
    return 2.0 * eta / math.pi * math.log(band[1] / band[0])
