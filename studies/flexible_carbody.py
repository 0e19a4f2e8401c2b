"""Car body floor accelerations at 200 km/h (the paper's Fig. 2 conditions), rigid against flexible.

    python -m studies.flexible_carbody --out docs/flexible_carbody

Fig. 2's conditions as studies/reproduce_paper.py runs them: 200 km/h, German high interference
(the paper's class below 250 km/h), wavelengths 1-80 m, 10 s, dt 0.5 ms, seeds 0-4, ballasted
track, elastic motors. Cases: the rigid car body (the paper's model), the flexible one with the
default 2 bending modes (first bending 10 Hz), with 4 and 6 modes, and a softer body (first bending
8 Hz, EIc x 0.64) to show the sensitivity. For each, the vertical floor acceleration at the car
body centre and above bogies 1 and 2 (x = 0, +Lc, -Lc; mbs.physics.vehicle.carbody_point_weights):
maximum and RMS, mean and standard deviation over the seeds, beside the paper's 1.429 m/s²
(simulated) and 1.479 m/s² (measured) maxima. Writes results.json, summary.md and psd.png (floor
acceleration PSD, Welch, averaged over the seeds, with the spectral engine's expected PSD at the
centre) in --out.
"""
from __future__ import annotations

import argparse
import json
import os

import numpy as np
from tqdm import tqdm

from mbs import Parameters, Scenario, simulate
from mbs.engines import spectral

PAPER_MAX = {"simulated": 1.429, "measured": 1.479}    # m/s², Section 3 / Fig. 2
POINTS = {"centre": "carbody_z_acc", "above bogie 1": "carbody_bogie1_z_acc",
          "above bogie 2": "carbody_bogie2_z_acc"}
SOFT_EI = 0.64                   # (8 Hz / 10 Hz)^2: first bending near 8 Hz


def cases(p: Parameters) -> dict:
    """label -> Scenario overrides."""
    return {
        "rigid (paper)": dict(carbody="rigid"),
        "flexible, 2 modes": dict(carbody="flexible", carbody_modes=2),
        "flexible, 4 modes": dict(carbody="flexible", carbody_modes=4),
        "flexible, 6 modes": dict(carbody="flexible", carbody_modes=6),
        "flexible, 2 modes, EIc x 0.64 (8 Hz)": dict(carbody="flexible", carbody_modes=2,
                                                     params=p.replace(EIc=SOFT_EI * p.EIc)),
    }


def run(seeds, duration: float, engine: str):
    base = Scenario(speed_kmh=200.0, duration=duration, dt=5e-4)
    todo = [(label, over, s) for label, over in cases(base.params).items() for s in seeds]
    stats = {label: {pt: {"max": [], "rms": []} for pt in POINTS} for label in cases(base.params)}
    psd = {}
    for label, over, seed in tqdm(todo, desc="flexible car body", unit="run"):
        res = simulate(base.replace(seed=seed, **over), engine, progress=False)
        for pt, name in POINTS.items():
            stats[label][pt]["max"].append(res.max_abs(name))
            stats[label][pt]["rms"].append(res.rms(name))
            f, S = res.psd(name, nperseg=min(res.t.size, int(round(4.0 / base.dt))))  # 0.25 Hz
            acc = psd.setdefault(label, {}).setdefault(pt, np.zeros_like(S))
            acc += S / len(seeds)
    expected = {label: spectral.solve(base.replace(**over)).metrics()["carbody_z_acc_rms"]
                for label, over in cases(base.params).items()}
    f_spec = np.linspace(0.5, 40.0, 400)
    spec_psd = {label: spectral.psd(base.replace(**over), f_spec, ["carbody_z_acc"])["carbody_z_acc"]
                for label, over in cases(base.params).items()}
    return base, stats, f, psd, expected, f_spec, spec_psd


def summarise(stats, expected) -> dict:
    out = {}
    for label, pts in stats.items():
        out[label] = {pt: {k: {"mean": float(np.mean(v)), "std": float(np.std(v, ddof=1)) if len(v) > 1 else 0.0}
                           for k, v in d.items()} for pt, d in pts.items()}
        out[label]["centre"]["rms_expected_spectral"] = expected[label]
    return out


def markdown(summary: dict, seeds, duration) -> str:
    lines = [f"Floor vertical acceleration, 200 km/h, German high, 1-80 m, {duration:g} s, seeds "
             f"{', '.join(map(str, seeds))} (mean ± std over seeds). Paper (Fig. 2), car body maximum: "
             f"{PAPER_MAX['simulated']} m/s² simulated, {PAPER_MAX['measured']} m/s² measured.", "",
             "| car body | point | max [m/s²] | RMS [m/s²] |", "|---|---|---|---|"]
    for label, pts in summary.items():
        for pt in POINTS:
            d = pts[pt]
            lines.append(f"| {label} | {pt} | {d['max']['mean']:.3f} ± {d['max']['std']:.3f} | "
                         f"{d['rms']['mean']:.4f} ± {d['rms']['std']:.4f} |")
    lines += ["", "Spectral engine, expected RMS at the centre: " + "; ".join(
        f"{label} {pts['centre']['rms_expected_spectral']:.4f} m/s²" for label, pts in summary.items())]
    return "\n".join(lines) + "\n"


def plot(path, f, psd, f_spec, spec_psd):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(1, len(POINTS), figsize=(15, 4.2), constrained_layout=True, sharey=True)
    colours = dict(zip(psd, ("k", "C0", "C2", "C1", "C3")))
    dashes = dict(zip(psd, ("-", "-", "--", ":", "-")))
    for ax, pt in zip(axes, POINTS):
        for label, by_pt in psd.items():
            ax.semilogy(f[1:], by_pt[pt][1:], dashes[label], color=colours[label], lw=0.9, label=label)
        if pt == "centre":
            for label in ("rigid (paper)", "flexible, 2 modes"):
                ax.semilogy(f_spec, spec_psd[label], ":", color=colours[label], lw=1.4,
                            label=f"{label}, spectral engine (expected)")
        ax.set_xlim(0, 40)
        ax.set_ylim(1e-10, 1e-1)
        ax.set_title(f"floor, {pt}")
        ax.set_xlabel("f [Hz]")
        ax.grid(alpha=0.3, which="both")
    axes[0].set_ylabel("PSD of vertical acceleration [(m/s²)²/Hz]")
    axes[0].legend(fontsize=7)
    fig.suptitle("Car body floor acceleration, 200 km/h, German high (Fig. 2 conditions): rigid vs "
                 "flexible (first bending ≈ 10 Hz)")
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0],
                                 formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    ap.add_argument("--out", default="out/flexible_carbody", help="output folder (the shipped results in docs/flexible_carbody are regenerated with --out docs/flexible_carbody)")
    ap.add_argument("--seeds", type=int, default=5, help="irregularity realisations 0 .. N-1")
    ap.add_argument("--duration", type=float, default=10.0, help="simulated time per run (s)")
    ap.add_argument("--engine", default="newmark", choices=("newmark", "exudyn"),
                    help="simulation engine (the two agree to ~1e-8)")
    ap.add_argument("--quick", action="store_true", help="one seed of 2 s (a smoke test)")
    args = ap.parse_args(argv)
    seeds = [0] if args.quick else list(range(args.seeds))
    duration = 2.0 if args.quick else args.duration
    os.makedirs(args.out, exist_ok=True)
    base, stats, f, psd, expected, f_spec, spec_psd = run(seeds, duration, args.engine)
    summary = summarise(stats, expected)
    with open(os.path.join(args.out, "results.json"), "w") as fh:
        json.dump({"conditions": {"speed_kmh": 200.0, "irregularity": base.spectrum,
                                  "wavelengths_m": list(base.wavelengths), "duration_s": duration,
                                  "dt_s": base.dt, "seeds": seeds, "engine": args.engine},
                   "paper_max": PAPER_MAX, "results": summary, "raw": stats}, fh, indent=2)
    md = markdown(summary, seeds, duration)
    with open(os.path.join(args.out, "summary.md"), "w") as fh:
        fh.write(md)
    plot(os.path.join(args.out, "psd.png"), f, psd, f_spec, spec_psd)
    print(md)


if __name__ == "__main__":
    main()
