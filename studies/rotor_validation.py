"""The separate rotor's spectral engine against the Newmark engine on the ballasted track
(docs/motor-rotor.md, "Validation").

    python -m studies.rotor_validation --out docs/motor_rotor [--seeds 48] [--duration 60]

1. Ensemble (the protocol of tests/test_motor_rotor.py's rigid-track check, on the ballasted
   track): the spectral engine's expected RMS (std for forces) against the mean over ``--seeds``
   Newmark realisations of 8 s (statistics after 2 s) at 250 km/h, default German spectrum, the
   default rotor: per output the deviation, the standard error of the ensemble mean and their
   ratio; the same at 160 and 350 km/h.
2. Paired: the spectral engine's linear response to one seed's own lines (spectral.paired_rms,
   the lines warped to the trapezoidal rule's frequencies and not) against Newmark's RMS of that
   seed, ballasted track: what is left is the linearisation, sleeper passing and the moving-load
   receptance's averaging; warped against plain is the time step's own effect.
3. Bearing DELs: the spectral engine's Dirlik DEL of the rotor bearing forces (m = 5 and 3, 1
   cycle per second) against rainflow counting of (a) the same linear model's response
   synthesised in time for one seed (the method alone) and (b) the Newmark run of that seed
   (the engine's own ``motor{i}_bearing_{outer,inner}_force_del``, in steady state), records of
   ``--duration`` s, for the rotor cases of DEL_CASES.

Writes rotor_validation.json, rotor_validation.md and rotor_validation.png in --out.
"""
from __future__ import annotations

import argparse
import json
import os

import numpy as np
from tqdm import tqdm

from mbs import Parameters, Scenario, simulate
from mbs.analysis import fatigue
from mbs.engines import spectral
from studies.report import markdown_table

ENSEMBLE_OUTPUTS = ("motor1_z_acc", "motor1_pitch_acc", "rotor1_z_acc", "rotor1_pitch_acc",
                    "motor1_eccentricity_outer", "motor4_eccentricity_inner",
                    "motor1_bearing_outer_force", "motor1_bearing_inner_force",
                    "motor1_coupling_force", "motor1_ump_force", "frame1_z_acc",
                    "frame1_pitch_acc", "carbody_z_acc", "wheel1_force", "wheel4_force")
SPEEDS = (160.0, 250.0, 350.0)
BEARINGS = ("motor1_bearing_outer_force", "motor1_bearing_inner_force",
            "motor4_bearing_outer_force")
# rotor cases of the DEL check (250 km/h unless said): the defaults; no unbalance (the bearing
# force then random alone); a well-balanced rotor (G2.5, e = 5 um: sine and noise comparable);
# soft and stiff bearings; the old stiff coupling; 350 km/h
DEL_CASES = {
    "defaults": ({}, 250.0),
    "e = 0": ({"e": 0.0}, 250.0),
    "e = 5 um (G2.5)": ({"e": 5e-6}, 250.0),
    "Kbr = 5e7": ({"Kbr": 5e7}, 250.0),
    "Kbr = 1e9": ({"Kbr": 1e9}, 250.0),
    "Kcp = 5e5": ({"Kcp": 5e5}, 250.0),
    "350 km/h": ({}, 350.0),
}


def ensemble_scenario(speed: float = 250.0, **kw) -> Scenario:
    """The ensemble protocol: separate rotor, ballasted track, 8 s, statistics after 2 s."""
    return Scenario(motor_rotor="separate", track="ballasted", speed_kmh=speed, duration=8.0,
                    discard=2.0, **kw)


def time_statistic(res, name: str) -> float:
    """Newmark's statistic of ``name`` over the statistics window, as the spectral engine's:
    the standard deviation of a force, the RMS of everything else."""
    w = res.signal(name)[res.window]
    return float(np.std(w)) if name.endswith("_force") else float(np.sqrt(np.mean(w ** 2)))


def ensemble(sc: Scenario, seeds, names=ENSEMBLE_OUTPUTS, progress: bool = True) -> dict:
    """{output: {spectral, mean, rel_se, deviation, z}} of the spectral expected value against
    the mean over Newmark runs of ``seeds`` (z = |deviation| / relative standard error)."""
    expected = simulate(sc, "spectral").metrics()
    samples = {n: [] for n in names}
    for seed in tqdm(list(seeds), desc=f"ensemble {sc.speed_kmh:g} km/h", disable=not progress):
        res = simulate(sc.replace(seed=seed), "newmark", progress=False)
        for n in names:
            samples[n].append(time_statistic(res, n))
    out = {}
    for n in names:
        key = f"{n}_std" if n.endswith("_force") else f"{n}_rms"
        mean = float(np.mean(samples[n]))
        se = float(np.std(samples[n], ddof=1) / np.sqrt(len(samples[n])))
        dev = expected[key] / mean - 1
        out[n] = {"spectral": expected[key], "mean": mean, "rel_se": se / mean,
                  "deviation": dev, "z": abs(dev) / (se / mean)}
    return out


def paired(sc: Scenario, seed: int, names=ENSEMBLE_OUTPUTS) -> dict:
    """{"warped" | "plain": {output: spectral paired RMS / Newmark statistic - 1}} for one seed,
    the lines at the trapezoidal rule's warped frequencies or at their own (the linear response
    has no static part, Newmark's forces are taken about their mean)."""
    res = simulate(sc.replace(seed=seed), "newmark", progress=False)
    td = {n: time_statistic(res, n) for n in names}
    out = {}
    for label, warp in (("warped", True), ("plain", False)):
        lin = spectral.paired_rms(sc, seed, names, warp=warp)
        out[label] = {n: lin[n] / td[n] - 1 for n in names}
    return out


def bearing_dels(case: str, duration: float, seed: int) -> list:
    """Rows of the bearing DEL check for DEL_CASES[case]: Dirlik against rainflow of the linear
    response (paired_signals) and of the Newmark run, one seed, ``duration`` s after 1 s."""
    design, speed = DEL_CASES[case]
    sc = Scenario(params=Parameters().replace(**design), motor_rotor="separate", speed_kmh=speed,
                  duration=duration + 1.0, discard=1.0, seed=seed)
    m_sp = simulate(sc, "spectral").metrics()
    t, y = spectral.paired_signals(sc, seed, BEARINGS)
    res = simulate(sc, "newmark", progress=False)
    m_td = res.metrics()
    rows = []
    for f in BEARINGS:
        for suffix, m in (("_del", 5.0), ("_del_m3", 3.0)):
            d = m_sp[f + suffix]
            lin = fatigue.del_rainflow(y[f], m, t[-1] - t[0])
            nm = m_td[f + suffix]
            rows.append({"case": case, "force": f, "m": f"{m:g}", "Dirlik N": d,
                         "rainflow linear N": lin, "rainflow Newmark N": nm,
                         "Dirlik/linear - 1 %": 100 * (d / lin - 1),
                         "Dirlik/Newmark - 1 %": 100 * (d / nm - 1),
                         "std spectral/Newmark - 1 %": 100 * (m_sp[f + "_std"] / float(
                             np.std(res.signal(f)[res.window])) - 1),
                         "line/noise RMS": _line_to_noise(sc, f)})
    return rows


def _line_to_noise(sc: Scenario, name: str) -> float:
    """RMS of the force's harmonic lines (the unbalance) over the RMS of its random part."""
    r = spectral.solve(sc)
    noise = float(np.sqrt(np.dot(r.weights, r.spectra[name])))
    return float(np.sqrt(r.variance(name) - noise ** 2) / noise) if noise > 0 else float("inf")


def _summary(values) -> dict:
    a = np.abs(np.asarray(values, dtype=float))
    return {"median_abs_pct": float(np.median(a)), "max_abs_pct": float(a.max())}


def plot(report: dict, out: str) -> str:
    """rotor_validation.png: the ensemble deviations per output and speed with three standard
    errors as bars, and the bearing DELs' Dirlik error against rainflow (Newmark and linear)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(13, 5.5), constrained_layout=True,
                                 gridspec_kw={"width_ratios": [1.6, 1]})
    speeds = list(report["ensemble"])
    names = list(report["ensemble"][speeds[0]])
    y = np.arange(len(names))
    for k, v in enumerate(speeds):
        e = report["ensemble"][v]
        ax.errorbar([100 * e[n]["deviation"] for n in names], y + 0.25 * (k - 1),
                    xerr=[300 * e[n]["rel_se"] for n in names], fmt="o", ms=4, capsize=2,
                    label=f"{v} km/h")
    ax.axvline(0, color="0.5", lw=0.8)
    ax.set_yticks(y, names, fontsize=8)
    ax.invert_yaxis()
    ax.set_xlabel("spectral / mean of Newmark - 1 [%]  (bars: 3 standard errors)")
    ax.set_title(f"ballasted track, {report['seeds']} seeds of 8 s")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    cases = list(dict.fromkeys(r["case"] for r in report["dels"]))
    for k, case in enumerate(cases):
        rows = [r for r in report["dels"] if r["case"] == case]
        c = f"C{k}"
        bx.semilogx([r["rainflow Newmark N"] for r in rows], [r["Dirlik/Newmark - 1 %"] for r in rows],
                    "o", ms=5, color=c, label=case)
        bx.semilogx([r["rainflow linear N"] for r in rows], [r["Dirlik/linear - 1 %"] for r in rows],
                    "o", ms=7, mfc="none", color=c)
    bx.axhline(0, color="0.5", lw=0.8)
    bx.set_xlabel("rainflow DEL [N]")
    bx.set_ylabel("Dirlik / rainflow - 1 [%]  (filled: Newmark, open: linear response)")
    bx.set_title(f"rotor bearing DELs (m = 5 and 3), {report['del_record_s']:g} s records")
    bx.legend(fontsize=7)
    bx.grid(alpha=0.3, which="both")
    path = os.path.join(out, "rotor_validation.png")
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="out/motor_rotor")
    ap.add_argument("--seeds", type=int, default=48, help="realisations of the ensemble")
    ap.add_argument("--duration", type=float, default=60.0, help="DEL records (s)")
    ap.add_argument("--seed", type=int, default=3, help="the seed of the paired and DEL runs")
    args = ap.parse_args(argv)
    if args.seeds < 2:
        ap.error("--seeds must be at least 2")
    if args.duration <= 0:
        ap.error("--duration must be positive")
    os.makedirs(args.out, exist_ok=True)
    report = {"ensemble": {}, "paired": {}, "dels": [], "seeds": args.seeds,
              "del_record_s": args.duration, "seed": args.seed}
    for v in SPEEDS:
        sc = ensemble_scenario(v)
        report["ensemble"][f"{v:g}"] = ensemble(sc, range(args.seeds))
        report["paired"][f"{v:g}"] = paired(sc, args.seed)
    for case in tqdm(DEL_CASES, desc="bearing DELs"):
        report["dels"] += bearing_dels(case, args.duration, args.seed)
    report["del_summary"] = {
        "dirlik_vs_linear": _summary([r["Dirlik/linear - 1 %"] for r in report["dels"]]),
        "dirlik_vs_newmark": _summary([r["Dirlik/Newmark - 1 %"] for r in report["dels"]])}

    tmp = os.path.join(args.out, "rotor_validation.json.tmp")
    with open(tmp, "w") as fh:
        json.dump(report, fh, indent=1)
    os.replace(tmp, os.path.join(args.out, "rotor_validation.json"))

    lines = [f"Separate rotor, ballasted track, default German spectrum: spectral expected values "
             f"against the mean of {args.seeds} Newmark runs of 8 s (statistics after 2 s); paired: "
             f"seed {args.seed}, the lines warped to the time step (plain: at their own "
             f"frequencies).", "",
             "| output | " + " | ".join(f"{v:g} km/h: dev. (s.e.)" for v in SPEEDS)
             + " | " + " | ".join(f"paired {v:g} (plain)" for v in SPEEDS) + " |",
             "|---|" + "---|" * (2 * len(SPEEDS))]
    for n in ENSEMBLE_OUTPUTS:
        cells = [f"{100 * report['ensemble'][f'{v:g}'][n]['deviation']:+.2f} % "
                 f"({100 * report['ensemble'][f'{v:g}'][n]['rel_se']:.2f} %)" for v in SPEEDS]
        cells += [f"{100 * report['paired'][f'{v:g}']['warped'][n]:+.2f} % "
                  f"({100 * report['paired'][f'{v:g}']['plain'][n]:+.2f} %)" for v in SPEEDS]
        lines.append(f"| {n} | " + " | ".join(cells) + " |")
    lines += ["", f"Bearing DELs, Dirlik (spectral engine) against rainflow, seed {args.seed}, "
              f"{args.duration:g} s records, 1 cycle per second.", "",
              markdown_table(report["dels"], list(report["dels"][0]), 4)]
    lines += [f"- {k}: median |error| {v['median_abs_pct']:.2f} %, largest {v['max_abs_pct']:.2f} %"
              for k, v in report["del_summary"].items()]
    text = "\n".join(lines) + "\n"
    tmp = os.path.join(args.out, "rotor_validation.md.tmp")
    with open(tmp, "w") as fh:
        fh.write(text)
    os.replace(tmp, os.path.join(args.out, "rotor_validation.md"))
    print(text)
    print(f"wrote {plot(report, args.out)}", flush=True)


if __name__ == "__main__":
    main()
