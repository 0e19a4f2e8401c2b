"""Impact force of a wheel flat against speed, fresh (sharp) and worn (rounded) (``mbs.excitation.defects``).

    python -m studies.wheel_flat_impact --out docs/excitations

A flat of chord LENGTH on wheelset 1, the ballasted track otherwise smooth (irregularity none,
rotor unbalance off), Newmark engine. Each speed runs until wheel 1 has met the flat IMPACTS
times (once per revolution, the first half a revolution after the start); reported: the largest
wheel-1 force (the impact), the smallest (unloading as the wheel drops into the flat, 0 when the
contact opens), the time the contact is open (ms, all impacts), and the same largest force at half the time step
for the convergence check of the impact peak; for the sharp chord flat and for the rounded
(haversine) flat of the same length (half its depth). Writes flat.csv, flat.md and flat.png.

    python -m studies.wheel_flat_impact --rails --out docs/excitations

runs the flats on both rails (``rail="euler-bernoulli"`` and ``"timoshenko"``, undamped as the
paper's) and splits the force into its P1 and P2 parts with the definition of the dip study
(``studies.rail_dip_p2``, after Jenkins et al. 1974), on the flat's effect dP, the wheel-1
force less that of the same run without the flat (the sleeper-passing ripple out), with the
static load P0 added back: P1, the largest P0 + dP (the high-frequency peak on the wheel-rail
contact resonance just after the wheel lands); P2, the largest value of P0 + dP after a
zero-phase 4th-order Butterworth low-pass at LOWPASS x the P2 resonance f_P2, from 5 ms before
that P1 to 1.5 P2 periods after it (the unsprung mass bouncing on the track, from the track's moving-load
receptance at that speed and rail: ``rail_dip_p2.equivalent_track``), with its time after P1.
Writes flat_rails.csv, flat_rails.md and flat_rails.png.
"""
from __future__ import annotations

import argparse
import csv
import math
import os

from tqdm import tqdm

from mbs import Scenario, simulate
from mbs.excitation.defects import flat_depth
from studies.report import markdown_table

IMPACTS = 3


def run(speed_kmh: float, length: float, dt: float, engine: str, shape: str = "sharp") -> dict:
    sc0 = Scenario()
    R = sc0.params.R
    s_end = math.pi * R + (IMPACTS - 1) * 2 * math.pi * R + 0.5       # m, past the last impact
    sc = Scenario(speed_kmh=speed_kmh, duration=s_end / (speed_kmh / 3.6), dt=dt,
                  irregularity="none", rotor_speed=0.0, wheel_flats=((1, length, shape),))
    res = simulate(sc, engine, progress=False)
    P = res.signal("wheel1_force")
    return {"max_kN": P.max() / 1e3, "min_kN": P.min() / 1e3,
            "contact_loss_ms": res.metrics()["contact_loss_steps"] * dt * 1e3,
            "P0_kN": res.static_wheel_load / 1e3}


def run_p1_p2(speed_kmh: float, length: float, shape: str, rail: str, dt: float = 1e-4) -> dict:
    """P1 and P2 (kN) of the flat on one rail (module docstring), the time of P2 after P1 (ms),
    the smallest force and the P2 resonance used (Hz)."""
    import numpy as np
    import scipy.signal

    from studies.rail_dip_p2 import LOWPASS, equivalent_track
    R = Scenario().params.R
    s_end = math.pi * R + (IMPACTS - 1) * 2 * math.pi * R + 0.5
    sc = Scenario(speed_kmh=speed_kmh, duration=s_end / (speed_kmh / 3.6), dt=dt,
                  irregularity="none", rotor_speed=0.0, wheel_flats=((1, length, shape),),
                  rail=rail)
    f_p2 = equivalent_track(sc)["f_P2"]
    res = simulate(sc, "newmark", progress=False)
    smooth = simulate(sc.replace(wheel_flats=()), "newmark", progress=False)
    P0 = res.static_wheel_load
    dP = res.signal("wheel1_force") - smooth.signal("wheel1_force")   # the sleeper ripple out
    sos = scipy.signal.butter(4, LOWPASS * f_p2, fs=1.0 / dt, output="sos")
    low = scipy.signal.sosfiltfilt(sos, dP)
    k1 = int(np.argmax(dP))
    # P2: the low-passed response to that impact, from 5 ms before P1 to 1.5 P2 periods after
    near = (res.t >= res.t[k1] - 5e-3) & (res.t <= res.t[k1] + 1.5 / f_p2)
    k2 = int(np.flatnonzero(near)[np.argmax(low[near])])
    return {"shape": shape, "speed_kmh": speed_kmh, "rail": rail, "P1_kN": (P0 + dP[k1]) / 1e3,
            "P2_kN": (P0 + low[k2]) / 1e3, "t_P2_after_P1_ms": (res.t[k2] - res.t[k1]) * 1e3,
            "min_kN": res.signal("wheel1_force").min() / 1e3, "f_P2_Hz": f_p2,
            "lowpass_Hz": LOWPASS * f_p2, "P0_kN": P0 / 1e3}


def rails_main(args) -> None:
    rails = ("euler-bernoulli", "timoshenko")
    speeds = [60.0, 300.0] if args.quick else args.speeds
    rows = [run_p1_p2(v, args.length, sh, rl, args.dt)
            for sh, v, rl in tqdm([(sh, v, rl) for sh in args.shapes for v in speeds for rl in rails],
                                  desc="wheel flat P1/P2, both rails", unit="run")]
    for r in rows:                       # the Timoshenko rail's change against the Euler rail's
        eb = next(e for e in rows if e["rail"] == rails[0] and e["shape"] == r["shape"]
                  and e["speed_kmh"] == r["speed_kmh"])
        r["P1_change_pct"] = 100 * (r["P1_kN"] / eb["P1_kN"] - 1)
        r["P2_change_pct"] = 100 * (r["P2_kN"] / eb["P2_kN"] - 1)
    keys = list(rows[0])
    from mbs.util.fileio import atomic_write
    with atomic_write(os.path.join(args.out, "flat_rails.csv"), "w") as f:
        wr = csv.DictWriter(f, fieldnames=keys)
        wr.writeheader()
        wr.writerows(rows)
    with atomic_write(os.path.join(args.out, "flat_rails.md"), "w") as f:
        f.write(f"# Wheel flat P1 and P2 forces on the Euler-Bernoulli and Timoshenko rails\n\n"
                f"Generated by `python -m studies.wheel_flat_impact --rails` (newmark, dt = "
                f"{args.dt:g} s): flat {args.length * 1e3:g} mm on wheelset 1, ballasted track, no "
                f"random irregularity, no unbalance, undamped rail (eta_r = 0); {IMPACTS} impacts. "
                "dP: wheel-1 force less the run's without the flat. P1: largest P0 + dP; P2: "
                "largest P0 + dP after a zero-phase 4th-order Butterworth low-pass at "
                "`lowpass_Hz` = 2 f_P2, within 5 ms before to 1.5 / f_P2 after P1; `min_kN` the "
                "smallest raw force; changes: Timoshenko against Euler-Bernoulli.\n\n")
        f.write(markdown_table(rows, keys))
    _plot_rails(rows, args.length, os.path.join(args.out, "flat_rails.png"))
    print(open(os.path.join(args.out, "flat_rails.md")).read())


def _plot_rails(rows, length, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from mbs.util.fileio import atomic_path
    fig, axes = plt.subplots(1, 2, figsize=(10, 4.2), constrained_layout=True, sharey=True)
    for ax, shape in zip(axes, dict.fromkeys(r["shape"] for r in rows)):
        for rail, c in (("euler-bernoulli", "C0"), ("timoshenko", "C3")):
            sel = [r for r in rows if r["shape"] == shape and r["rail"] == rail]
            s = [r["speed_kmh"] for r in sel]
            ax.plot(s, [r["P1_kN"] for r in sel], "o-", color=c, label=f"P1, {rail}")
            ax.plot(s, [r["P2_kN"] for r in sel], "s--", color=c, label=f"P2, {rail}")
        ax.axhline(rows[0]["P0_kN"], color="0.5", lw=0.8, label="static load P0")
        ax.set_title(f"{shape} flat, {length * 1e3:g} mm", fontsize=10)
        ax.set_xlabel("speed [km/h]")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("wheel 1 force [kN]")
    axes[0].legend(fontsize=7)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110, format="png")
    plt.close(fig)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0],
                                 formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    ap.add_argument("--out", default="out/excitations", help="output folder (the shipped results in docs/excitations are regenerated with --out docs/excitations)")
    ap.add_argument("--length", type=float, default=0.04, metavar="M", help="flat chord length (m)")
    ap.add_argument("--speeds", type=float, nargs="+",
                    default=[5, 10, 15, 20, 25, 30, 40, 50, 60, 80, 100, 130, 160, 200, 250, 300],
                    metavar="KMH")
    ap.add_argument("--dt", type=float, default=1e-4, metavar="S", help="time step (s)")
    ap.add_argument("--engine", default="newmark", choices=("newmark", "exudyn"))
    ap.add_argument("--shapes", nargs="+", default=["sharp", "rounded"], choices=("sharp", "rounded"),
                    help="flat shapes to run")
    ap.add_argument("--quick", action="store_true", help="three speeds (smoke test)")
    ap.add_argument("--rails", action="store_true",
                    help="P1 and P2 on both rails (flat_rails.*; default speeds 60 160 300)")
    args = ap.parse_args(argv)
    if args.rails:
        if args.speeds == ap.get_default("speeds"):
            args.speeds = [60.0, 160.0, 300.0]
        os.makedirs(args.out, exist_ok=True)
        return rails_main(args)
    speeds = [20.0, 60.0, 200.0] if args.quick else args.speeds
    os.makedirs(args.out, exist_ok=True)
    rows = []
    for shape, s in tqdm([(sh, v) for sh in args.shapes for v in speeds], desc="wheel flat impact",
                         unit="run"):
        r = run(s, args.length, args.dt, args.engine, shape)
        r_half = run(s, args.length, args.dt / 2, args.engine, shape)
        rows.append({"shape": shape, "speed_kmh": s, **r, "max_kN_half_dt": r_half["max_kN"]})
    keys = list(rows[0])
    with open(os.path.join(args.out, "flat.csv"), "w", newline="") as f:
        wr = csv.DictWriter(f, fieldnames=keys)
        wr.writeheader()
        wr.writerows(rows)
    R = Scenario().params.R
    with open(os.path.join(args.out, "flat.md"), "w") as f:
        f.write(f"# Wheel flat impact force vs speed\n\nGenerated by `python -m studies.wheel_flat_impact`"
                f" ({args.engine}, dt = {args.dt:g} s): length {args.length * 1e3:g} mm, depth "
                f"{flat_depth(args.length, R) * 1e3:.3f} mm (sharp) and "
                f"{flat_depth(args.length, R, 'rounded') * 1e3:.3f} mm (rounded), R = {R} m, wheelset 1, ballasted "
                f"track, no random irregularity, no unbalance; {IMPACTS} impacts per speed.\n\n")
        f.write(markdown_table(rows, keys))
    _plot(rows, args.length, os.path.join(args.out, "flat.png"))
    print(open(os.path.join(args.out, "flat.md")).read())


def _plot(rows, length, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    shapes = list(dict.fromkeys(r["shape"] for r in rows))
    fig, ax = plt.subplots(figsize=(7.5, 4.8), constrained_layout=True)
    ax2 = ax.twinx()
    for k, shape in enumerate(shapes):
        sel = [r for r in rows if r["shape"] == shape]
        s = [r["speed_kmh"] for r in sel]
        c = f"C{2 * k}"
        ax.plot(s, [r["max_kN"] for r in sel], "o-", color=c, label=f"{shape}: largest wheel force (impact)")
        ax.plot(s, [r["max_kN_half_dt"] for r in sel], "x", color=c, label=f"{shape}: same, dt / 2")
        ax.plot(s, [r["min_kN"] for r in sel], "s--", color=c, ms=4, label=f"{shape}: smallest wheel force")
        ax2.bar([v + (k - 0.5) * 3 for v in s], [r["contact_loss_ms"] for r in sel], width=3, color=c,
                alpha=0.25)
    ax.axhline(rows[0]["P0_kN"], color="0.5", lw=0.8, label="static load P0")
    ax2.set_ylabel(f"contact open, ms over {IMPACTS} impacts (bars)")
    ax.set_xlabel("speed [km/h]")
    ax.set_ylabel("wheel 1 force [kN]")
    ax.set_title(f"Wheel flat of {length * 1e3:g} mm: sharp (fresh) and rounded (worn)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="upper left")
    fig.savefig(path, dpi=110)
    plt.close(fig)


if __name__ == "__main__":
    main()
