"""P2 force over a dipped weld or joint against speed: the model against Jenkins et al. (1974).

    python -m studies.rail_dip_p2 --out docs/excitations

Each case runs the Newmark engine over one rail dip (``mbs.excitation.defects``: a cosine dip, or a
V-shaped dipped joint) on the ballasted track, smooth otherwise (irregularity none, rotor unbalance off), and once without the dip. The
dip's effect on wheel 1 is the difference of the two wheel-force histories (this removes the
sleeper-passing ripple, which is there with or without the dip); P1 is its largest value, P2 the
largest value after a zero-phase low-pass at LOWPASS x the P2 resonance (P1 rides on the contact
resonance, hundreds of Hz, P2 on the unsprung mass bouncing on the track). Both are reported
with the static load P0 added.

Jenkins et al. (1974) for a slope change 2 alpha at speed V::

    P2 = P0 + 2 alpha V sqrt(Mu / (Mu + Mt)) [1 - Ct pi / (4 sqrt(Kt (Mu + Mt)))] sqrt(Kt Mu)

with Mu the unsprung mass (one wheel's share, the model's Mw) and Kt, Ct, Mt the equivalent
track stiffness, damping and mass at the wheel, derived here from this track model's
moving-load receptance R(w) at the wheel (``mbs.engines.spectral.track_receptance``): Kt the
static stiffness 1 / R(0); the P2 resonance w2, the peak below 150 Hz of the wheel's motion per
unit rail-level input |D / (D - Mu w^2)| with D = 1 / R in series with the linearised Hertz
spring (the wheel mass bouncing on the track); then
Mt = Kt / w2^2 - Mu and Ct = Im D(w2) / w2. The dip angle: a dipped joint of depth d and
length l has flanks of slope 2 d / l, 2 alpha = 4 d / l (exactly the formula's input when the
flanks are long against the P2 response's decay, l / 2 >> V / (zeta w2)); a cosine dip's
flank has the largest slope pi d / l, 2 alpha = 2 pi d / l, reached gradually over l / 2.
Writes p2.csv, p2.md and p2.png in --out.
"""
from __future__ import annotations

import argparse
import csv
import math
import os

import numpy as np
from tqdm import tqdm

from mbs import Scenario, simulate
from mbs.physics.contact import contact_constant, linearised_stiffness
from mbs.engines import spectral
from studies.report import markdown_table

LOWPASS = 2.0          # x the P2 resonance frequency
DIP_X = 3.0            # m, dip centre (the leading wheel starts at 0)
DT = 1e-4              # s: a short dip at 350 km/h takes a few ms


def equivalent_track(sc: Scenario) -> dict:
    """Kt (N/m), Ct (N s/m), Mt (kg) and the P2 resonance (Hz) of this track at the wheel."""
    p = sc.params
    rec = spectral.track_receptance(sc, 2 * np.pi * 400.0)
    f = np.linspace(1.0, 150.0, 3000)
    w = 2 * np.pi * f
    D = 1.0 / rec.at(w)[:, 0, 0]
    kH = linearised_stiffness(p.static_wheel_load, contact_constant(p.R, sc.tread))
    Deff = 1.0 / (1.0 / D + 1.0 / kH)
    Mu = p.Mw
    trans = np.abs(Deff / (Deff - Mu * w**2))      # wheel motion per unit rail-level input
    k = int(np.argmax(trans))
    w2 = w[k]
    Kt = float(1.0 / rec.at(np.array([0.0]))[0, 0, 0].real)
    return {"Kt": Kt, "Mt": Kt / w2**2 - Mu, "Ct": float(Deff[k].imag / w2), "f_P2": w2 / (2 * np.pi),
            "Mu": Mu}


def jenkins_p2(P0: float, two_alpha: float, V: float, Mu: float, Kt: float, Ct: float, Mt: float) -> float:
    return P0 + two_alpha * V * math.sqrt(Mu / (Mu + Mt)) * (
        1.0 - Ct * math.pi / (4.0 * math.sqrt(Kt * (Mu + Mt)))) * math.sqrt(Kt * Mu)


def dip_angle(shape: str, depth: float, length: float) -> float:
    """2 alpha (rad) of a dip (see the module docstring)."""
    return (4.0 if shape == "joint" else 2 * math.pi) * depth / length


def measure(speed_kmh: float, shape: str, depth: float, length: float, f_p2: float,
            engine: str, track: str = "ballasted") -> dict:
    import scipy.signal
    v = speed_kmh / 3.6
    x = DIP_X + length / 2
    duration = (x + length / 2) / v + 0.12
    base = Scenario(speed_kmh=speed_kmh, duration=duration, dt=DT, irregularity="none",
                    rotor_speed=0.0, track=track)
    smooth = simulate(base, engine, progress=False)
    dipped = simulate(base.replace(rail_dips=((x, depth, length, shape),)), engine, progress=False)
    P0 = smooth.static_wheel_load
    dP = dipped.signal("wheel1_force") - smooth.signal("wheel1_force")
    sos = scipy.signal.butter(4, LOWPASS * f_p2, fs=1.0 / DT, output="sos")
    # the joint's entry kink (at x - l/2) rings too: take the peaks from a quarter of the dip
    # length before its bottom on
    after = dipped.t * v >= x - length / 4
    m = dipped.metrics()
    return {"P1_kN": (P0 + dP[after].max()) / 1e3,
            "P2_kN": (P0 + scipy.signal.sosfiltfilt(sos, dP)[after].max()) / 1e3,
            "max_force_kN": m["wheel1_force_max"] / 1e3,
            "contact_loss_steps": m["contact_loss_steps"]}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0],
                                 formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    ap.add_argument("--out", default="out/excitations", help="output folder (the shipped results in docs/excitations are regenerated with --out docs/excitations)")
    ap.add_argument("--speeds", type=float, nargs="+", default=[100, 150, 200, 250, 300, 350],
                    metavar="KMH")
    ap.add_argument("--cosine", type=float, nargs="+", default=[0.2e-3, 0.25, 0.8e-3, 1.0],
                    metavar="DEPTH_OR_LENGTH",
                    help="pairs DEPTH LENGTH (m) of cosine dips (2 alpha = 2 pi d / l = 5 mrad by default)")
    ap.add_argument("--joint", type=float, nargs="+", default=[5e-3, 4.0, 25e-3, 20.0],
                    metavar="DEPTH_OR_LENGTH",
                    help="pairs DEPTH LENGTH (m) of dipped joints (2 alpha = 4 d / l = 5 mrad by default)")
    ap.add_argument("--engine", default="newmark", choices=("newmark", "exudyn"))
    ap.add_argument("--quick", action="store_true", help="two speeds, one dip (smoke test)")
    args = ap.parse_args(argv)
    if len(args.cosine) % 2 or len(args.joint) % 2:
        ap.error("--cosine and --joint take pairs DEPTH LENGTH")
    dips = ([("cosine", d, l) for d, l in zip(args.cosine[::2], args.cosine[1::2])]
            + [("joint", d, l) for d, l in zip(args.joint[::2], args.joint[1::2])])
    speeds = args.speeds
    if args.quick:
        speeds, dips = speeds[:2], dips[-1:]
    os.makedirs(args.out, exist_ok=True)
    track = equivalent_track(Scenario(speed_kmh=200.0))
    P0 = Scenario().params.static_wheel_load
    rows = []
    cases = [(shape, d, l, s) for shape, d, l in dips for s in speeds]
    for shape, d, l, s in tqdm(cases, desc="rail dip P2", unit="case"):
        tr = equivalent_track(Scenario(speed_kmh=s))     # the moving-load receptance at s
        two_alpha = dip_angle(shape, d, l)
        row = {"shape": shape, "depth_mm": d * 1e3, "length_m": l, "two_alpha_mrad": two_alpha * 1e3,
               "speed_kmh": s, **measure(s, shape, d, l, tr["f_P2"], args.engine),
               "jenkins_P2_kN": jenkins_p2(P0, two_alpha, s / 3.6, tr["Mu"], tr["Kt"], tr["Ct"],
                                           tr["Mt"]) / 1e3,
               "Kt_MN_per_m": tr["Kt"] / 1e6, "Mt_kg": tr["Mt"], "Ct_kNs_per_m": tr["Ct"] / 1e3,
               "f_P2_Hz": tr["f_P2"]}
        row["P2_over_jenkins"] = (row["P2_kN"] - P0 / 1e3) / (row["jenkins_P2_kN"] - P0 / 1e3)
        rows.append(row)
    keys = list(rows[0])
    with open(os.path.join(args.out, "p2.csv"), "w", newline="") as f:
        wr = csv.DictWriter(f, fieldnames=keys)
        wr.writeheader()
        wr.writerows(rows)
    _markdown(rows, track, P0, os.path.join(args.out, "p2.md"))
    _plot(rows, P0, os.path.join(args.out, "p2.png"))
    print(open(os.path.join(args.out, "p2.md")).read())


def _markdown(rows, track, P0, path):
    cols = ["shape", "depth_mm", "length_m", "two_alpha_mrad", "speed_kmh", "P1_kN", "P2_kN",
            "jenkins_P2_kN", "P2_over_jenkins", "contact_loss_steps", "Kt_MN_per_m", "Mt_kg",
            "Ct_kNs_per_m", "f_P2_Hz"]
    with open(path, "w") as f:
        f.write("# P2 force over rail dips and dipped joints: model vs Jenkins et al. (1974)\n\n"
                "Generated by `python -m studies.rail_dip_p2` (Newmark engine, dt = 0.1 ms, "
                "ballasted track, no random irregularity, no unbalance). P0 = "
                f"{P0 / 1e3:.2f} kN. Equivalent track at the wheel (200 km/h): Kt = "
                f"{track['Kt'] / 1e6:.1f} MN/m, Mt = {track['Mt']:.0f} kg, Ct = "
                f"{track['Ct'] / 1e3:.1f} kN s/m, P2 resonance {track['f_P2']:.1f} Hz, Mu = "
                f"{track['Mu']:.0f} kg. `P2_over_jenkins` = (P2 - P0) / (P2_Jenkins - P0).\n\n")
        f.write(markdown_table(rows, cols))


def _plot(rows, P0, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(7, 4.5), constrained_layout=True)
    key = lambda r: (r["shape"], r["depth_mm"], r["length_m"])
    dips = list(dict.fromkeys(key(r) for r in rows))
    for j, dip in enumerate(dips):
        sel = [r for r in rows if key(r) == dip]
        s = [r["speed_kmh"] for r in sel]
        c = f"C{j}"
        lab = f"{dip[0]} {dip[1]:g} mm / {dip[2]:g} m"
        ax.plot(s, [r["P2_kN"] for r in sel], "o-", color=c, label=f"model P2, {lab}")
        ax.plot(s, [r["P1_kN"] for r in sel], "^:", color=c, alpha=0.5, label=f"model peak, {lab}")
    sel = [r for r in rows if key(r) == dips[0]]
    ax.plot([r["speed_kmh"] for r in sel], [r["jenkins_P2_kN"] for r in sel], "ks--", mfc="none",
            label=f"Jenkins P2, 2α = {sel[0]['two_alpha_mrad']:.1f} mrad")
    ax.axhline(P0 / 1e3, color="0.5", lw=0.8)
    ax.set_xlabel("speed [km/h]")
    ax.set_ylabel("wheel 1 force [kN]")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title("Wheel 1 force over rail dips (Jenkins: line for 2α = 5 mrad)")
    fig.savefig(path, dpi=110)
    plt.close(fig)


if __name__ == "__main__":
    main()
