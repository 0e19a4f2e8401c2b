"""Hanger damage-equivalent loads: the spectral engine's Dirlik DEL against rainflow counting of
long time-domain runs.

    python -m studies.del_validation --out docs/indices [--duration 60] [--workers 2]

For each of DESIGNS (Km1, Km2, Cm1, Cm2 spanning soft, Table 1, stiff, damped and the bolted-on
'optimum' of the motor-only objective) at SPEED km/h on the default German spectrum, ballasted
track: the DEL of the Km1 and Km2 hanger forces of motors 1 and 2 (m = 5 and m = 3, 1 cycle per
second) by

* ``dirlik``: the spectral engine (mbs.analysis.fatigue, Dirlik on the force PSD plus its harmonic lines);
* ``rainflow_linear``: rainflow counting of the spectral engine's own response synthesised in time
  for the irregularity seed (``spectral.paired_signals``): the same linear model, so the
  difference is Dirlik's method (and the finite record) alone;
* ``rainflow_newmark``: rainflow counting of the Newmark engine's run of that seed: adds the
  model differences (nonlinear contact, sleeper passing, the moving-load receptance's
  averaging).

Writes del_validation.json and del_validation.md (table of relative differences) in --out.
"""
from __future__ import annotations

import argparse
import json
import os
from concurrent.futures import ProcessPoolExecutor

import numpy as np
from tqdm import tqdm

from mbs import Parameters, Scenario, simulate
from mbs.analysis import fatigue
from mbs.engines import spectral
from studies.report import markdown_table

SPEED = 250.0
DESIGNS = {
    "table1": {},
    "soft": {"Km1": 3e5, "Km2": 3e5},
    "stiff": {"Km1": 1e7, "Km2": 1e7},
    "damped": {"Km1": 5e6, "Km2": 1e6, "Cm1": 2e4, "Cm2": 2e4},
    "bolted": {"Km1": 1e8, "Km2": 6e7, "Cm1": 10.0, "Cm2": 10.0},
    "asymmetric": {"Km1": 2e5, "Km2": 2e6, "Cm1": 1e3, "Cm2": 1e3},
}
FORCES = ("motor1_km1_force", "motor1_km2_force", "motor2_km1_force", "motor2_km2_force")


def scenario(design: dict, duration: float, seed: int) -> Scenario:
    return Scenario(params=Parameters().replace(**design), speed_kmh=SPEED, duration=duration + 1.0,
                    discard=1.0, seed=seed)


def run(name: str, duration: float, seed: int) -> dict:
    sc = scenario(DESIGNS[name], duration, seed)
    m_sp = simulate(sc, engine="spectral").metrics()
    t, y = spectral.paired_signals(sc, seed, FORCES)
    res = simulate(sc, engine="newmark", progress=False)
    w = res.window
    record = float(res.t[w][-1] - res.t[w][0])
    out = {"design": name, "seed": seed, "record_s": record, "newmark_wall_s": res.wall_time_s}
    for f in FORCES:
        for exponent, suffix in (("5", "_del"), ("3", "_del_m3")):
            m = float(exponent)
            out[f"{f}{suffix}_dirlik"] = m_sp[f + suffix]
            out[f"{f}{suffix}_rainflow_linear"] = fatigue.del_rainflow(y[f], m, t[-1] - t[0])
            out[f"{f}{suffix}_rainflow_newmark"] = fatigue.del_rainflow(res.signal(f)[w], m, record)
        out[f"{f}_std_spectral"] = m_sp[f + "_std"]
        out[f"{f}_std_newmark"] = float(np.std(res.signal(f)[w]))
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="docs/indices")
    ap.add_argument("--duration", type=float, default=60.0, help="statistics window per run (s)")
    ap.add_argument("--seed", type=int, default=3)
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args(argv)
    os.makedirs(args.out, exist_ok=True)
    rows = []
    with ProcessPoolExecutor(args.workers) as pool:
        futs = [pool.submit(run, name, args.duration, args.seed) for name in DESIGNS]
        for fut in tqdm(futs, desc="designs", file=None):
            rows.append(fut.result())
    table = []
    for r in rows:
        for f in FORCES:
            for suffix, mname in (("_del", "5"), ("_del_m3", "3")):
                d = r[f"{f}{suffix}_dirlik"]
                lin, nm = r[f"{f}{suffix}_rainflow_linear"], r[f"{f}{suffix}_rainflow_newmark"]
                table.append({"design": r["design"], "force": f, "m": mname, "Dirlik N": d,
                              "rainflow linear N": lin, "rainflow Newmark N": nm,
                              "Dirlik/linear - 1 %": 100 * (d / lin - 1),
                              "Dirlik/Newmark - 1 %": 100 * (d / nm - 1),
                              "std spectral/Newmark - 1 %": 100 * (r[f"{f}_std_spectral"] / r[f"{f}_std_newmark"] - 1)})
    errs_lin = np.array([abs(t["Dirlik/linear - 1 %"]) for t in table])
    errs_nm = np.array([abs(t["Dirlik/Newmark - 1 %"]) for t in table])
    summary = {"max_abs_dirlik_vs_linear_pct": float(errs_lin.max()),
               "median_abs_dirlik_vs_linear_pct": float(np.median(errs_lin)),
               "max_abs_dirlik_vs_newmark_pct": float(errs_nm.max()),
               "median_abs_dirlik_vs_newmark_pct": float(np.median(errs_nm)),
               "speed_kmh": SPEED, "record_s": rows[0]["record_s"], "seed": args.seed}
    tmp = os.path.join(args.out, "del_validation.json.tmp")
    with open(tmp, "w") as fh:
        json.dump({"summary": summary, "runs": rows, "designs": DESIGNS}, fh, indent=1)
    os.replace(tmp, os.path.join(args.out, "del_validation.json"))
    md = (f"Hanger DEL, Dirlik (spectral engine) against rainflow, {SPEED:g} km/h, German spectrum "
          f"(default class), seed {args.seed}, {rows[0]['record_s']:.0f} s records, "
          f"1 cycle per second.\n\n" + markdown_table(table, list(table[0]), 4) +
          "\n" + "\n".join(f"- {k}: {v:.4g}" for k, v in summary.items()) + "\n")
    with open(os.path.join(args.out, "del_validation.md"), "w") as fh:
        fh.write(md)
    print(md)


if __name__ == "__main__":
    main()
