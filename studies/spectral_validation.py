"""Validation of the spectral engine against the Newmark time-domain engine (docs/spectral.md).

    python -m studies.spectral_validation --out docs/spectral [--seeds 48]

* paired: the linear response to one seed's own spectral lines (mbs.engines.spectral.paired_rms)
  against that seed's time-domain RMS, at 160/250/350 km/h, both German spectra, three designs
  (Table 1; soft mounts with motor modes at 5-7 Hz in the band; stiff mounts with a motor mode near
  the unbalance frequency); 16 s, statistics after 6 s; with and without the trapezoidal warping;
* ensemble: expected RMS against the mean of N seeds of 10 s (statistics after 1 s), Table 1;
* what the moving load does: the same solve with the receptance of standing wheels;
* a plot of spectral PSDs against averaged periodograms.
Writes validation.json, validation.md and psd.png to --out. ``--rail timoshenko`` runs every
check on the Timoshenko rail (docs/rail.md); ``--only`` picks checks, e.g.

    python -m studies.spectral_validation --rail timoshenko --only ensemble --out docs/rail/spectral
"""
from __future__ import annotations

import argparse
import functools
import json
import time
from pathlib import Path

import numpy as np
from tqdm import tqdm

from mbs import Parameters, Scenario, simulate
from mbs.engines import spectral

DESIGNS = {"table1": Parameters(),
           "soft": Parameters().replace(Km1=2e5, Km2=2e5, Cm1=200.0, Cm2=200.0),
           "stiff": Parameters().replace(Km1=3e7, Km2=1e7, Cm1=1e4, Cm2=3e3)}
SPEEDS = (160.0, 250.0, 350.0)
SPECTRA = ("german-low", "german-high")
CHECKS = ("paired", "ensemble", "moving_load", "psd")


def td_stats(res, names):
    m = res.metrics()
    return {n: (float(np.std(res.signal(n)[res.window])) if n.endswith("_force") else m[f"{n}_rms"])
            for n in names}


def worst(a: dict, b: dict):
    k = max(a, key=lambda n: abs(a[n] / b[n] - 1))
    return k, a[k] / b[k] - 1


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0],
                                 formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    ap.add_argument("--out", default="out/spectral", help="output folder (the shipped results in docs/spectral are regenerated with --out docs/spectral)")
    ap.add_argument("--seeds", type=int, default=48, help="realisations of the ensemble check")
    ap.add_argument("--rail", default="euler-bernoulli", choices=("euler-bernoulli", "timoshenko"),
                    help="the rail's beam theory in every check")
    ap.add_argument("--only", nargs="+", default=list(CHECKS), choices=CHECKS,
                    help="the checks to run")
    args = ap.parse_args(argv)
    scenario = functools.partial(Scenario, rail=args.rail)   # every check's, on the chosen rail
    if args.seeds < 2:
        ap.error("--seeds must be at least 2")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    report = {"paired": [], "ensemble": [], "moving_load": []}

    cases = [(v, s, d) for v in SPEEDS for s in SPECTRA for d in DESIGNS] if "paired" in args.only else []
    for v, spec, d in tqdm(cases, desc="paired"):
        sc = scenario(params=DESIGNS[d], speed_kmh=v, irregularity=spec, duration=16.0, discard=6.0)
        td = td_stats(simulate(sc.replace(seed=3), "newmark", progress=False),
                      spectral.paired_rms(sc, 3).keys())
        row = {"speed_kmh": v, "spectrum": spec, "design": d}
        for warp in (False, True):
            name, err = worst(spectral.paired_rms(sc, 3, warp=warp), td)
            row["warped" if warp else "plain"] = {"worst_output": name, "deviation": err}
        report["paired"].append(row)

    for v in tqdm(SPEEDS if "ensemble" in args.only else (), desc="ensemble"):
        sc = scenario(speed_kmh=v, duration=10.0, discard=1.0)
        t0 = time.perf_counter()
        exp = spectral.solve(sc).metrics()
        wall = time.perf_counter() - t0
        names = [k[:-4] for k in exp if k.endswith("_rms")] + [f"wheel{i}_force" for i in range(1, 5)]
        samples = {n: [] for n in names}
        for seed in range(args.seeds):
            s = td_stats(simulate(sc.replace(seed=seed), "newmark", progress=False), names)
            for n in names:
                samples[n].append(s[n])
        rows = {}
        for n in names:
            key = f"{n}_std" if n.endswith("_force") else f"{n}_rms"
            mean = float(np.mean(samples[n]))
            se = float(np.std(samples[n], ddof=1) / np.sqrt(args.seeds))
            rows[key] = {"spectral": exp[key], "mean": mean, "rel_se": se / mean,
                         "deviation": exp[key] / mean - 1}
        report["ensemble"].append({"speed_kmh": v, "seeds": args.seeds, "solve_s": wall, "outputs": rows})

    original = spectral.track_receptance
    for v in SPEEDS if "moving_load" in args.only else ():
        sc = scenario(speed_kmh=v)
        moving = spectral.solve(sc).metrics()
        spectral.track_receptance = lambda s, w: original(s.replace(speed_kmh=0.0), w)
        try:
            standing = spectral.solve(sc).metrics()
        finally:
            spectral.track_receptance = original
        diffs = {k: standing[k] / moving[k] - 1 for k in moving
                 if isinstance(moving[k], float) and k != "static_wheel_load"}
        k = max(diffs, key=lambda n: abs(diffs[n]))
        report["moving_load"].append({"speed_kmh": v, "largest": k, "deviation": diffs[k],
                                      "motor1_pitch_acc_rms": diffs["motor1_pitch_acc_rms"],
                                      "wheel1_force_std": diffs["wheel1_force_std"]})

    report["rail"] = args.rail
    (out / "validation.json").write_text(json.dumps(report, indent=1))
    lines = [f"Rail: {args.rail}.", "", "| speed | spectrum | design | paired, plain: worst output | dev. | warped: worst output | dev. |",
             "|---|---|---|---|---|---|---|"]
    for r in report["paired"]:
        lines.append(f"| {r['speed_kmh']:.0f} | {r['spectrum']} | {r['design']} | {r['plain']['worst_output']} | "
                     f"{100 * r['plain']['deviation']:+.2f} % | {r['warped']['worst_output']} | "
                     f"{100 * r['warped']['deviation']:+.2f} % |")
    lines += ["", "| speed | output with the largest deviation from the ensemble mean | dev. | its s.e. | largest |dev| / s.e. |",
              "|---|---|---|---|---|"]
    for e in report["ensemble"]:
        o = e["outputs"]
        k = max(o, key=lambda n: abs(o[n]["deviation"]))
        z = max(abs(o[n]["deviation"]) / o[n]["rel_se"] for n in o)
        lines.append(f"| {e['speed_kmh']:.0f} | {k} | {100 * o[k]['deviation']:+.2f} % | "
                     f"{100 * o[k]['rel_se']:.2f} % | {z:.2f} |")
    lines += ["", "| speed | standing-wheel receptance instead: largest change | dev. | motor1 pitch | wheel1 force std |",
              "|---|---|---|---|---|"]
    for m in report["moving_load"]:
        lines.append(f"| {m['speed_kmh']:.0f} | {m['largest']} | {100 * m['deviation']:+.2f} % | "
                     f"{100 * m['motor1_pitch_acc_rms']:+.2f} % | {100 * m['wheel1_force_std']:+.2f} % |")
    (out / "validation.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    if "psd" not in args.only:
        return

    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    sc = scenario(duration=36.0, discard=4.0)
    names = ("motor1_pitch_acc", "motor1_clearance", "carbody_z_acc", "wheel1_force")
    runs = [simulate(sc.replace(seed=s), "newmark", progress=False) for s in tqdm(range(8), desc="psd")]
    f_fine = np.geomspace(0.9, 69.0, 3000)
    S_sp = spectral.psd(sc, f_fine, names)
    fig, axes = plt.subplots(len(names), 1, figsize=(8, 10), constrained_layout=True)
    for name, ax in zip(names, axes):
        per = [r.psd(name, nperseg=int(round((sc.duration - sc.discard) / sc.dt))) for r in runs]
        ax.loglog(per[0][0][1:], np.mean([S for _, S in per], axis=0)[1:], lw=0.5, color="0.6",
                  label="Newmark, mean periodogram of 8 × 32 s")
        ax.loglog(f_fine, S_sp[name], lw=1.2, label="spectral engine (expected PSD)")
        ax.set_xlim(0.9, 100)
        ax.set_ylim(bottom=S_sp[name].max() * 1e-9)
        ax.set_ylabel(f"{name}\nPSD [unit²/Hz]")
        ax.grid(alpha=0.3, which="both")
    axes[0].legend(fontsize=8)
    axes[-1].set_xlabel("f [Hz]")
    fig.suptitle("250 km/h, German low interference, Table 1 design (unbalance line at 78 Hz)")
    fig.savefig(out / "psd.png", dpi=110)
    print(f"wrote {out / 'validation.json'}, {out / 'validation.md'}, {out / 'psd.png'}", flush=True)


if __name__ == "__main__":
    main()
