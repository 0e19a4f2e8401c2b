"""Hysteretic rubber: the complex stiffness K (1 + i eta), and the causal model that stands for it
in the time domain.

``mount_model="hysteretic"`` (Scenario) makes each motor hanger Km_i a rubber element of loss
factor eta_i (Parameters eta1, eta2), in parallel with the viscous Cm_i (a hydraulic damper, or
none). The spectral engine uses K (1 + i eta) itself at every frequency. A time-domain engine
cannot: a loss that does not depend on frequency while the stiffness does not either is not
causal (its impulse response starts before the impulse).

**The causal rubber.** A causal stiffness obeys the Kramers-Kronig relations: its storage part
follows from its loss part. The causal element with the loss factor eta at every frequency is
the constant-loss (constant-Q) element of Kjartansson (1979, J. Geophys. Res. 84(B9),
4737-4748),

    K_c(f) / K = (1 + i eta) (f / f_ref)^n,    n = (2 / pi) arctan(eta),

whose storage stiffness is K at the anchor frequency f_ref and grows as a power of frequency
(about (2 eta / pi) ln(f2 / f1) K across a band: 0.20 K over 1-500 Hz at eta = 0.05, 1.19 K at
0.3), as a filled rubber's dynamic stiffness does. It is K (1 + i eta) exactly at f_ref, the
loss factor exactly eta everywhere; the magnitude cannot also stay at |K (1 + i eta)| away from
f_ref (that is the non-causal idealisation). f_ref is the hangers' ``f_Km`` (Parameters; by
default the motor's pitch frequency on them, the same reference as the elastomer's viscous
mapping, mbs.physics.mounts).

**The time-domain model** is a generalized Maxwell ladder fitted to K_c: an elastic spring a0 K
in parallel with N spring-dashpot branches of stiffness a_j K and relaxation time tau_j,

    K_fit(omega) / K = a0 + sum_j a_j (i omega tau_j) / (1 + i omega tau_j),

with every a >= 0 (each branch dissipates: the ladder is passive, so it cannot make a stable
vehicle unstable), relaxation frequencies on a fixed grid of TAUS_PER_DECADE per decade a
decade beyond FIT_BAND_HZ, the coefficients by a linear programme (the minimax over the band
of the storage and loss errors relative to K_c's). K_c is self-similar in f, so one fit per eta
serves every anchor (``Ladder.anchored`` rescales it); ``fit_errors`` states how close it is
(docs/mounts.md: within 1e-4 in magnitude and loss factor over 1-500 Hz).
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
FIT_POINTS = 240                # log-spaced frequencies the minimax is taken over


def exponent(eta):
    """n of the constant-loss element K_c ~ (i f)^n with the loss factor eta: (2 / pi) arctan(eta)
    (a number or an array)."""
    return 2.0 / np.pi * np.arctan(eta)


def constant_loss(eta, f_hz, f_ref_hz) -> np.ndarray:
    """K_c(f) / K = (1 + i eta) (f / f_ref)^n: the causal rubber of loss factor ``eta`` whose
    storage stiffness is K at ``f_ref_hz`` (arrays broadcast; Hz)."""
    eta = np.asarray(eta, dtype=float)
    return ((1.0 + 1j * eta)
            * (np.asarray(f_hz, dtype=float) / np.asarray(f_ref_hz, dtype=float)) ** exponent(eta))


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

    def anchored(self, f_ref_hz: float) -> "Ladder":
        """This ladder scaled so that its storage stiffness is K at ``f_ref_hz`` (Hz)."""
        s = 1.0 / float(self.stiffness(float(f_ref_hz)).real)
        return Ladder(self.eta, self.a0 * s, tuple(a * s for a in self.a), self.tau)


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


def reference_ok(f_ref_hz) -> bool:
    """f_Km's allowed values: 0 (the motor's pitch frequency) or a frequency within FIT_BAND_HZ."""
    return f_ref_hz == 0.0 or FIT_BAND_HZ[0] <= f_ref_hz <= FIT_BAND_HZ[1]


def check_reference_hz(name: str, f_ref_hz) -> float:
    if isinstance(f_ref_hz, bool) or not isinstance(f_ref_hz, (int, float)) or not reference_ok(f_ref_hz):
        raise ParameterError(f"{name} (the rubber's reference frequency, Hz) must be 0 (the motor's "
                             f"pitch frequency) or lie in [{FIT_BAND_HZ[0]:g}, {FIT_BAND_HZ[1]:g}] "
                             f"Hz, the band the rubber is fitted over, got {f_ref_hz!r}")
    return float(f_ref_hz)


@functools.lru_cache(maxsize=64)
def fit(eta: float) -> Ladder:
    """The passive Maxwell ladder closest to the constant-loss element K_c of ``eta`` over
    FIT_BAND_HZ (anchored at the band's geometric middle; ``Ladder.anchored`` moves it): the
    minimax of max(|Re K_fit / Re K_c - 1|, |Im K_fit / Im K_c - 1|) (branches with no
    stiffness dropped)."""
    from scipy.optimize import linprog
    eta = check_loss_factor("eta", eta)
    if eta == 0.0:
        return Ladder(0.0, 1.0, (), ())
    f1, f2 = FIT_BAND_HZ
    f = np.logspace(math.log10(f1), math.log10(f2), FIT_POINTS)
    target = constant_loss(eta, f, math.sqrt(f1 * f2))
    lo, hi = math.log10(f1) - TAU_MARGIN_DECADES, math.log10(f2) + TAU_MARGIN_DECADES
    fr = np.logspace(lo, hi, int(round((hi - lo) * TAUS_PER_DECADE)) + 1)
    tau = 1.0 / (2 * math.pi * fr)
    x = 2j * math.pi * f[:, None] * tau[None]
    B = np.concatenate([np.ones((f.size, 1)), x / (1 + x)], axis=1)     # (n_f, 1 + N)
    n = B.shape[1]
    ones = np.ones((f.size, 1))
    # the storage and the loss each relative to K_c's (the minimax of the complex error alone
    # would trade the loss, a small part of |K|, for the storage)
    R, I = B.real / target.real[:, None], B.imag / target.imag[:, None]
    rows = [np.hstack([R, -ones]), np.hstack([-R, -ones]), np.hstack([I, -ones]), np.hstack([-I, -ones])]
    rhs = np.concatenate([np.ones(f.size), -np.ones(f.size)] * 2)
    res = linprog(np.r_[np.zeros(n), 1.0], A_ub=np.vstack(rows), b_ub=rhs,
                  bounds=[(0.0, None)] * (n + 1), method="highs")
    if not res.success:
        raise ParameterError(f"the Maxwell ladder fit for eta = {eta} failed: {res.message}")
    a = res.x[:n]
    keep = a[1:] > 1e-9 * a.max()
    return Ladder(eta, float(a[0]), tuple(float(v) for v in a[1:][keep]),
                  tuple(float(v) for v in tau[keep]))


@functools.lru_cache(maxsize=1024)
def hanger_ladder(eta: float, f_ref_hz: float) -> Ladder:
    """The time-domain rubber of a hanger: fit(eta) with its storage stiffness K at f_ref_hz."""
    return fit(eta).anchored(f_ref_hz)


def fit_errors(ladder: Ladder, f_ref_hz: float | None = None, band=FIT_BAND_HZ, n: int = 2000) -> dict:
    """The ladder (anchored at ``f_ref_hz``; None: the band's geometric middle) over ``band``
    (Hz): its largest relative errors against the causal element K_c it stands for (magnitude,
    loss factor, complex stiffness) and where they occur, its static stiffness a0 K, and how
    far its magnitude departs from the constant |K (1 + i eta)|, which no causal model can hold."""
    f_ref = math.sqrt(band[0] * band[1]) if f_ref_hz is None else float(f_ref_hz)
    lad = ladder.anchored(f_ref)
    f = np.logspace(math.log10(band[0]), math.log10(band[1]), n)
    k = lad.stiffness(f)
    target = constant_loss(lad.eta, f, f_ref)
    mag = np.abs(k) / np.abs(target) - 1.0
    loss = (k.imag / k.real) / lad.eta - 1.0 if lad.eta > 0 else np.zeros(n)
    cplx = np.abs(k - target) / np.abs(target)
    flat = np.abs(k) / abs(1.0 + 1j * lad.eta) - 1.0
    return {"eta": lad.eta, "band_hz": list(band), "reference_hz": f_ref, "branches": len(lad.a),
            "magnitude_error": float(np.abs(mag).max()),
            "magnitude_error_at_hz": float(f[np.argmax(np.abs(mag))]),
            "loss_factor_error": float(np.abs(loss).max()),
            "loss_factor_error_at_hz": float(f[np.argmax(np.abs(loss))]),
            "complex_error": float(cplx.max()),
            "static_stiffness_ratio": lad.a0,
            "magnitude_vs_constant": [float(flat.min()), float(flat.max())]}


def causal_storage_rise(eta: float, band=FIT_BAND_HZ) -> float:
    """(2 eta / pi) ln(f2 / f1): the rise of the storage stiffness (per K) across ``band`` that
    a causal stiffness with the loss eta K over the band has (Kramers-Kronig)."""
    return 2.0 * eta / math.pi * math.log(band[1] / band[0])
