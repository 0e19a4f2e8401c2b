"""Study 2, viscous hangers only, as context: the Pareto front (pymoo NSGA-II) of motor, frame,
hanger DEL and wheel force; the Km1 x Km2 landscape at the recommended damping; Den Hartog's
tuning; one-at-a-time sensitivities about Table 1 (the paper's Fig. 7 / Section 5 check); and
their plots."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from envs.motor_suspension import SIGMA_METRICS
from envs.objective import Objective, score_arrays
from mbs import Parameters
from mbs.physics import mounts
from mbs.physics.parameters import GRAVITY
from studies.tradeoffs.common import (CONSTRAINTS, DEFAULT_BOUNDS, DEL_KEYS, FRAME_KEYS, SYMBOLS, TABLE1,
                                      Evaluator, Space, pyplot)
from studies.tradeoffs.schema import (DenHartogCheck, DenHartogTuning, DesignResult, ParetoFront,
                                      Sensitivity)

# The landscape's constraint groups: each line is where the group's smallest margin is 0
LANDSCAPE_GROUPS = {"frame (1.1x)": FRAME_KEYS, "hanger DEL (1.0x)": DEL_KEYS,
                    "wheel force std (1.05x)": ("wheel1_force_std",),
                    "static sag (5 mm)": ("motor1_km1_static_sag", "motor1_km2_static_sag"),
                    "travel RMS (1 mm)": tuple(k for k in CONSTRAINTS if "travel" in k)}


def pareto_front(ev: Evaluator, pop: int, gens: int, seed: int) -> ParetoFront:
    from pymoo.algorithms.moo.nsga2 import NSGA2
    from pymoo.core.problem import Problem
    from pymoo.optimize import minimize
    space = Space("viscous")

    class P(Problem):
        def __init__(self):
            super().__init__(n_var=4, n_obj=4, xl=0.0, xu=1.0)

        def _evaluate(self, x, out, *args, **kwargs):
            out["F"] = ev.objectives(space.to_values(x))[0]

    res = minimize(P(), NSGA2(pop_size=pop), ("n_gen", gens), seed=seed, verbose=False)
    X = np.atleast_2d(res.X)
    return ParetoFront(values=space.to_values(X).tolist(), F=np.atleast_2d(res.F).tolist())


def objectives_of(ev: Evaluator, r: DesignResult) -> np.ndarray:
    """[motor, frame, DEL, wheel] normalised of a design's Km, Cm under ev."""
    return ev.objectives(np.array([[r.physical[s] for s in SYMBOLS]]))[0][0]


def den_hartog(p: Parameters) -> dict[str, DenHartogTuning]:
    """Den Hartog's optimum absorber (f_a = f_p / (1 + mu), zeta_a = sqrt(3 mu / (8 (1 + mu)^3)))
    of the two motors of a frame against the frame's bounce and pitch as single-degree-of-
    freedom primaries on the primary and secondary springs (wheelsets and car body held), the
    motor's bounce decoupled from its pitch (Km1 L1 = Km2 L2). The frame's modes in the full
    model are (super)critically damped by Cpz (mbs.analysis.modes), so the tuning has little to act on."""
    d = p.motor_offset
    out = {}
    for mode, (k_p, m_p, mu) in {
            "bounce": (2 * p.Kpz + p.Ksz, p.Mt, 2 * p.Mm / p.Mt),
            "pitch": (2 * p.Kpz * p.Lt ** 2, p.Jt, 2 * p.Mm * d ** 2 / p.Jt)}.items():
        w_p = math.sqrt(k_p / m_p)
        w_a = w_p / (1 + mu)
        zeta = math.sqrt(3 * mu / (8 * (1 + mu) ** 3))
        k_tot, c_tot = p.Mm * w_a ** 2, 2 * zeta * p.Mm * w_a
        share1 = p.L2 / (p.L1 + p.L2)
        design = {"Km1": k_tot * share1, "Km2": k_tot * (1 - share1),
                  "Cm1": c_tot * share1, "Cm2": c_tot * (1 - share1)}
        zeta_p = (2 * p.Cpz * (1 if mode == "bounce" else p.Lt ** 2) + (p.Csz if mode == "bounce" else 0.0)) \
            / (2 * math.sqrt(k_p * m_p))
        out[mode] = DenHartogTuning(
            frame_hz=w_p / (2 * math.pi), frame_damping_ratio=zeta_p, mass_ratio=mu,
            absorber_hz=w_a / (2 * math.pi), absorber_damping_ratio=zeta, design=design,
            static_sag_mm=1e3 * p.Mm * GRAVITY / k_tot,
            on_bound_or_outside={s: ("below" if v < DEFAULT_BOUNDS[s][0] else
                                     "above" if v > DEFAULT_BOUNDS[s][1] else "inside")
                                 for s, v in design.items()})
    return out


def den_hartog_checks(ev: Evaluator, tunings: dict[str, DenHartogTuning],
                      obj: Objective) -> dict[str, DenHartogCheck]:
    """Each Den Hartog tuning under ev: its normalised objectives and whether it meets ``obj``."""
    out = {}
    for mode, d in tunings.items():
        F, m = ev.objectives(np.array([[d.design[s] for s in SYMBOLS]]))
        s = score_arrays(obj, m, ev.baseline)
        out[mode] = DenHartogCheck(F=F[0].tolist(), feasible=bool(s["feasible"][0]),
                                   metrics={k: float(x[0]) for k, x in m.items()})
    return out


@dataclass
class Landscape:
    """The motor objective over a Km1 x Km2 grid at fixed damping (a plot's input, not saved)."""
    km1: np.ndarray                 # (g,) N/m
    km2: np.ndarray                 # (g,) N/m
    motor: np.ndarray               # (g, g) normalised [-], indexed [km1, km2]
    margins: dict                   # {group: (g, g) smallest margin of its constraints [-]}
    table1: tuple                   # (Km1, Km2) of Table 1, N/m
    recommended: tuple              # (Km1, Km2) of the viscous recommended design, N/m
    cm: tuple                       # (Cm1, Cm2) held, N s/m


def landscape(ev: Evaluator, rec: DesignResult, obj: Objective, g: int, p: Parameters) -> Landscape:
    """The landscape over the viscous box's Km1 x Km2 (g x g, log) at ``rec``'s damping."""
    space = Space("viscous")
    lo, hi = space.lo, space.hi
    km1, km2 = np.logspace(lo[0], hi[0], g), np.logspace(lo[1], hi[1], g)
    K1, K2 = np.meshgrid(km1, km2, indexing="ij")
    rv = rec.design
    V = np.column_stack([K1.ravel(), K2.ravel(), np.full(g * g, rv["Cm1"]), np.full(g * g, rv["Cm2"])])
    Fg, mg = ev.objectives(V)
    sg = score_arrays(obj, mg, ev.baseline)
    return Landscape(km1=km1, km2=km2, motor=Fg[:, 0].reshape(g, g),
                     margins={name: np.min([sg["margins"][k] for k in keys], axis=0).reshape(g, g)
                              for name, keys in LANDSCAPE_GROUPS.items()},
                     table1=(p.Km1, p.Km2), recommended=(rv["Km1"], rv["Km2"]), cm=(rv["Cm1"], rv["Cm2"]))


def sensitivity(ev: Evaluator, n: int) -> dict[str, Sensitivity]:
    """Each of Km1, Km2, Cm1, Cm2 varied alone over its box (n points, log) about Table 1."""
    out = {}
    lo, hi = Space("viscous").lo, Space("viscous").hi
    for i, s in enumerate(SYMBOLS):
        V = np.repeat(TABLE1, n, axis=0)
        V[:, i] = np.logspace(lo[i], hi[i], n)
        F, m = ev.objectives(V)
        out[s] = Sensitivity(values=V[:, i].tolist(), motor=F[:, 0].tolist(), frame=F[:, 1].tolist(),
                             del_=F[:, 2].tolist(), wheel=F[:, 3].tolist(),
                             sigmas=[(m[k] / ev.baseline[k]).tolist() for k in SIGMA_METRICS])
    return out


# --- plots ------------------------------------------------------------------------------------
def plot_pareto(path, fronts: dict[float, ParetoFront], marks: dict, tag: str = ""):
    """Per speed, the Pareto set (motor against frame and against hanger DEL) with the marked
    designs ``marks`` {speed: {label: [motor, frame, DEL, wheel]}}."""
    plt = pyplot()
    from matplotlib import ticker
    fig, axes = plt.subplots(2, len(fronts), figsize=(4.2 * len(fronts), 7.5), constrained_layout=True,
                             squeeze=False)
    for c, (v, fr) in enumerate(fronts.items()):
        F = np.asarray(fr.F)
        for r, (j, name) in enumerate(((1, "frame"), (2, "hanger DEL"))):
            ax = axes[r, c]
            other = 2 if j == 1 else 1
            sc = ax.scatter(F[:, 0], F[:, j], c=F[:, other], s=10, cmap="viridis", label="Pareto set")
            fig.colorbar(sc, ax=ax, label=("hanger DEL" if other == 2 else "frame") + " / Table 1")
            ax.plot(1, 1, "ks", ms=8, label="Table 1")
            for label, style in (("recommended", "r*"), ("elastomer", "c*"), ("hydraulic", "y*"),
                                 ("rubber", "gs"), ("motor_only", "bx"), ("den_hartog", "m^")):
                if label in marks[v]:
                    fm = marks[v][label]
                    shown = {"recommended": "viscous recommended", "elastomer": "elastomer recommended",
                             "hydraulic": "hydraulic recommended", "rubber": "rubber Table 1"}.get(label, label)
                    ax.plot(fm[0], fm[j], style, ms=12, label=shown.replace("_", " "))
            ax.set_xscale("log")
            ax.set_yscale("log")
            # decades only: the minor labels of a short log range overlap
            ax.xaxis.set_minor_formatter(ticker.NullFormatter())
            ax.yaxis.set_minor_formatter(ticker.NullFormatter())
            ax.xaxis.set_major_formatter(ticker.LogFormatterSciNotation(labelOnlyBase=False))
            ax.set_xlabel("motor (s1+s2+s3)/3 / Table 1 [-]")
            ax.set_ylabel(f"{name} / Table 1 [-]")
            ax.set_title(f"{v:g} km/h")
            ax.axhline(1.0, color="0.6", lw=0.6)
            ax.axvline(1.0, color="0.6", lw=0.6)
            ax.grid(alpha=0.3, which="both")
            if r == 0 and c == 0:
                ax.legend(fontsize=7)
    fig.suptitle(tag + "Viscous hangers (spectral engine): Pareto set of motor, frame, hanger DEL, wheel force")
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_landscape(path, landscapes: dict[float, Landscape], tag: str = ""):
    plt = pyplot()
    fig, axes = plt.subplots(1, len(landscapes), figsize=(4.6 * len(landscapes), 4.4),
                             constrained_layout=True, squeeze=False)
    for ax, (v, L) in zip(axes[0], landscapes.items()):
        K1, K2 = np.meshgrid(L.km1, L.km2, indexing="ij")
        cs = ax.contourf(K1, K2, np.log10(L.motor), levels=20, cmap="viridis")
        fig.colorbar(cs, ax=ax, label="log10 motor objective / Table 1")
        for (name, M), color in zip(L.margins.items(), ("w", "r", "orange", "c", "m")):
            ax.contour(K1, K2, M, levels=[0.0], colors=color, linewidths=1.2)
            ax.plot([], [], color=color, label=f"{name} limit")
        ax.plot(*L.table1, "ks", ms=8, label="Table 1")
        ax.plot(*L.recommended, "r*", ms=14, label="viscous recommended")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("Km1 [N/m]")
        ax.set_ylabel("Km2 [N/m]")
        ax.set_title(f"{v:g} km/h, Cm1 = {L.cm[0]:.3g}, Cm2 = {L.cm[1]:.3g} N s/m", fontsize=9)
    axes[0, 0].legend(fontsize=7, loc="lower left")
    fig.suptitle(tag + "Viscous hangers: motor objective over Km1 x Km2 at the recommended damping; "
                 "lines: where a constraint group's smallest margin is 0 (its boundary)")
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_sensitivity(path, sens: dict[str, Sensitivity], tag: str = ""):
    plt = pyplot()
    fig, axes = plt.subplots(1, 4, figsize=(16, 3.8), constrained_layout=True)
    for ax, (s, d) in zip(axes, sens.items()):
        for key, ys, style in (("motor", d.motor, "k-"), ("frame", d.frame, "b-"), ("del", d.del_, "r-"),
                               ("wheel", d.wheel, "g-")):
            ax.plot(d.values, ys, style, label=key)
        for k, sig in enumerate(d.sigmas):
            ax.plot(d.values, sig, ":", lw=0.8, label=f"s{k + 1}")
        ax.axvline(getattr(Parameters(), s), color="0.5", lw=0.6)
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel(f"{s} [{mounts.UNITS[s]}]")
        ax.grid(alpha=0.3, which="both")
    axes[0].set_ylabel("output / Table 1 [-]")
    axes[0].legend(fontsize=7)
    fig.suptitle(tag + "One at a time about Table 1 (spectral engine, 250 km/h)")
    fig.savefig(path, dpi=110)
    plt.close(fig)


