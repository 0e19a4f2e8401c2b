"""Study 5: the elastomer as hysteretic (complex stiffness, exact on the spectral engine frequency
by frequency) against its equivalent viscous damping, the engines' common definition; and its
plot."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from envs.evaluation import conditions_of
from mbs.physics import mounts
from studies.tradeoffs.common import pyplot
from studies.tradeoffs.schema import Design, HystereticGap

HYST_NAMES = ("motor1_z_acc", "motor1_pitch_acc", "motor1_clearance")
PSD_UNITS = {"motor1_z_acc": "(m/s²)²/Hz", "motor1_pitch_acc": "(rad/s²)²/Hz", "motor1_clearance": "m²/Hz"}


@dataclass
class HystereticPSD:
    """A gap with the PSDs it was computed from (the plot's input; only ``gap`` is saved)."""
    gap: HystereticGap
    f: np.ndarray                   # (n,) Hz
    viscous: dict                   # {signal: (n,) PSD of the equivalent viscous mount, PSD_UNITS}
    hysteretic: dict                # {signal: (n,) PSD of the hysteretic mount, PSD_UNITS}


def hysteretic_gap(design: Design, speed: float, label: str, n: int = 240) -> HystereticPSD:
    """The elastomer mount as what it is, hysteretic (complex stiffness K (1 + i eta)), against
    its equivalent viscous damping at the reference frequency (what every engine uses): the
    random part's PSD of motor 1 on a grid f_j, the hysteretic one exact at each f_j as the
    viscous hanger with Cm = eta K / (2 pi f_j), which has the same dynamic stiffness there.
    Holds the RMS ratios hysteretic / equivalent viscous (the unbalance line aside: it is
    exact when mapped at the rotor frequency) and the PSDs. ``speed`` km/h."""
    from mbs.engines.spectral.api import psd
    cond = conditions_of(engine="spectral", speed_kmh=speed, mount="elastomer")
    visc_sc = cond.scenario(design, 0)
    top = 0.999 * visc_sc.speed / min(visc_sc.wavelengths)     # the band edge: no input above
    f = np.logspace(np.log10(0.3), np.log10(top), n)
    visc = psd(visc_sc, f, HYST_NAMES)
    hyst = {k: np.zeros(n) for k in HYST_NAMES}
    plain = conditions_of(engine="spectral", speed_kmh=speed)
    for j, fj in enumerate(f):
        w = 2 * math.pi * fj
        d = {"Km1": design["Km1"], "Km2": design["Km2"],
             "Cm1": design["eta1"] * design["Km1"] / w, "Cm2": design["eta2"] * design["Km2"] / w}
        s = psd(plain.scenario(d, 0), fj, HYST_NAMES)
        for k in HYST_NAMES:
            hyst[k][j] = s[k][0]
    ratio = {k: math.sqrt(np.trapezoid(hyst[k], f) / np.trapezoid(visc[k], f)) for k in HYST_NAMES}
    gap = HystereticGap(label=label, design=design, speed=speed, rms_ratio=ratio,
                        reference_hz=mounts.to_parameters("elastomer", design, visc_sc.params)[1]["reference_hz"])
    return HystereticPSD(gap=gap, f=f, viscous=visc, hysteretic=hyst)


def plot_hysteretic(path, gaps: list[HystereticPSD], tag: str = ""):
    plt = pyplot()
    fig, axes = plt.subplots(1, len(HYST_NAMES), figsize=(14, 4.2), constrained_layout=True)
    for ax, k in zip(axes, HYST_NAMES):
        for g, color in zip(gaps, ("C0", "C1", "C2", "C3", "C4")):
            ax.loglog(g.f, g.viscous[k], color=color, lw=1.0,
                      label=f"{g.gap.label}: equivalent viscous")
            ax.loglog(g.f, g.hysteretic[k], color=color, lw=1.0, ls="--",
                      label=f"hysteretic (RMS x {g.gap.rms_ratio[k]:.3f})")
            ax.axvline(g.gap.reference_hz, color=color, lw=0.6, ls=":")
        ax.set_xlabel("frequency [Hz]")
        ax.set_ylabel(f"{k} PSD [{PSD_UNITS[k]}]")
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=6)
    fig.suptitle(tag + "Elastomer mount: hysteretic K(1 + i eta) against its equivalent viscous Cm = eta K / "
                 "omega_ref (dotted: f_ref), random part, spectral engine", fontsize=10)
    fig.savefig(path, dpi=110)
    plt.close(fig)
