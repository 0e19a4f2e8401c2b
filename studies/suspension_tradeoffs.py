"""The motor suspension as a whole design question: motor, frame, hanger fatigue, track forces.

    python -m studies.suspension_tradeoffs --out docs/tradeoffs [--quick] [--workers 2]

Over Km1, Km2, Cm1, Cm2 (the environment's action box, log scale) at 200, 250, 300 and 350 km/h
(default German spectrum of each speed, ballasted track), on the spectral engine:

1. Pareto front (pymoo NSGA-II) of four objectives, each normalised by the Table 1 design at the
   same speed: motor = (s1 + s2 + s3) / 3, the paper's three sigmas of motor 1; frame = the
   largest frame-1 vertical acceleration RMS over its centre and the four hanger points; DEL =
   the largest hanger DEL (m = 5) of motors 1 and 2; wheel = wheel 1's force std.
2. The constrained optimum (CMA-ES, ``cma``): minimise the motor objective subject to
   CONSTRAINTS (envs.objective: the frame and the hanger DELs no worse than Table 1 by the
   stated ratios, the static sag and the dynamic mount travel within stated limits), with the
   environment's penalty. It is the recommended design of each speed; whether it sits on a bound
   of the action box is reported (envs.motor_suspension.on_bound).
3. The motor-only optimum (the paper's objective, no constraints) beside it, for contrast.
4. Den Hartog's tuning of the motor as a vibration absorber of the frame (bounce and pitch).
5. One-at-a-time sensitivities about Table 1 (the paper's Fig. 7 / Section 5 check).
6. The Table 1 and recommended designs in the time domain (Newmark and Exudyn, several seeds)
   and through the shock cases (mbs.shock: 40 mm wheel flat, dipped joint).

Writes results.json, recommended.md, pareto.png, landscape.png, sensitivity.png in --out.
``--quick`` is a smoke run (small populations, one seed, Newmark only in the time domain).
"""
from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor

import numpy as np
from tqdm import tqdm

from envs.motor_suspension import DEFAULT_BOUNDS, SIGMA_METRICS, DesignConditions, on_bound
from envs.objective import Objective, score_arrays
from mbs import Parameters, shock, simulate
from mbs.engines import spectral
from mbs.physics.parameters import GRAVITY
from studies.report import markdown_table

SYMBOLS = ("Km1", "Km2", "Cm1", "Cm2")
SPEEDS = (200.0, 250.0, 300.0, 350.0)
FRAME_KEYS = ("frame1_z_acc_rms", "frame1_motor1_km1_z_acc_rms", "frame1_motor1_km2_z_acc_rms",
              "frame1_motor2_km1_z_acc_rms", "frame1_motor2_km2_z_acc_rms")
DEL_KEYS = ("motor1_km1_force_del", "motor1_km2_force_del", "motor2_km1_force_del", "motor2_km2_force_del")
OTHER_KEYS = ("frame1_pitch_acc_rms", "motor1_km1_force_del_m3", "motor1_km2_force_del_m3",
              "motor1_km1_force_std", "motor1_km2_force_std", "motor1_bearing_force_std",
              "wheel1_force_std", "motor1_km1_travel_rms", "motor1_km2_travel_rms",
              "motor1_km1_static_sag", "motor1_km2_static_sag", "motor2_km1_travel_rms",
              "motor2_km2_travel_rms", "carbody_z_acc_rms", "carbody_bogie1_z_acc_rms")
KEYS = tuple(SIGMA_METRICS) + FRAME_KEYS + DEL_KEYS + OTHER_KEYS
# The design rules of the constrained optimum. Ratios are to Table 1 at the same speed; the
# travel limits are assumptions of this study: a rubber mount's static deflection of a few mm
# (5 mm) and a dynamic travel whose 3-sigma stays within +-3 mm of it (RMS 1 mm).
CONSTRAINTS = {**{k: 1.1 for k in FRAME_KEYS}, **{k: 1.0 for k in DEL_KEYS},
               "wheel1_force_std": 1.05,
               "motor1_km1_static_sag": "5 mm", "motor1_km2_static_sag": "5 mm",
               **{f"motor{i}_{t}_travel_rms": "1 mm" for i in (1, 2) for t in ("km1", "km2")}}
MOTOR_OBJECTIVE = {k: 1.0 / 3.0 for k in SIGMA_METRICS}
PENALTY = 10.0


# --- the design space ---------------------------------------------------------------------
def box():
    lo = np.log10([DEFAULT_BOUNDS[s][0] for s in SYMBOLS])
    hi = np.log10([DEFAULT_BOUNDS[s][1] for s in SYMBOLS])
    return lo, hi


def to_values(u: np.ndarray) -> np.ndarray:
    """Unit-cube coordinates (n, 4) -> physical Km1, Km2 (N/m), Cm1, Cm2 (N s/m)."""
    lo, hi = box()
    return 10 ** (lo + np.clip(u, 0.0, 1.0) * (hi - lo))


def to_unit(values: np.ndarray) -> np.ndarray:
    lo, hi = box()
    return (np.log10(values) - lo) / (hi - lo)


TABLE1 = np.array([[getattr(Parameters(), s) for s in SYMBOLS]])


class Evaluator:
    """Spectral metrics of designs at one speed, normalised by Table 1 (one cached vehicle)."""

    def __init__(self, speed: float):
        self.speed = speed
        self.sc = DesignConditions(engine="spectral", speed_kmh=speed).scenario({}, 0)
        self.baseline = {k: float(v[0]) for k, v in self.metrics(TABLE1).items()}
        self.count = 0

    def metrics(self, values: np.ndarray) -> dict:
        return spectral.evaluate_batch(self.sc, values, SYMBOLS, keys=list(KEYS))

    def objectives(self, values: np.ndarray) -> tuple[np.ndarray, dict]:
        """(n, 4) [motor, frame, DEL, wheel] normalised, and the metrics."""
        self.count += len(values)
        m = self.metrics(values)
        b = self.baseline
        motor = sum(m[k] / b[k] for k in SIGMA_METRICS) / 3.0
        frame = np.max([m[k] / b[k] for k in FRAME_KEYS], axis=0)
        dels = np.max([m[k] / b[k] for k in DEL_KEYS], axis=0)
        wheel = m["wheel1_force_std"] / b["wheel1_force_std"]
        return np.column_stack([motor, frame, dels, wheel]), m


# --- 1. Pareto front ----------------------------------------------------------------------
def pareto_front(ev: Evaluator, pop: int, gens: int, seed: int) -> dict:
    from pymoo.algorithms.moo.nsga2 import NSGA2
    from pymoo.core.problem import Problem
    from pymoo.optimize import minimize

    class P(Problem):
        def __init__(self):
            super().__init__(n_var=4, n_obj=4, xl=0.0, xu=1.0)

        def _evaluate(self, x, out, *args, **kwargs):
            out["F"] = ev.objectives(to_values(x))[0]

    res = minimize(P(), NSGA2(pop_size=pop), ("n_gen", gens), seed=seed, verbose=False)
    X = np.atleast_2d(res.X)
    return {"values": to_values(X), "F": np.atleast_2d(res.F)}


# --- 2./3. single-objective optima (CMA-ES) ---------------------------------------------------
def cma_optimum(ev: Evaluator, obj: Objective, budget: int, seed: int) -> dict:
    import cma
    x0 = to_unit(TABLE1)[0]
    es = cma.CMAEvolutionStrategy(x0, 0.25, {"bounds": [0.0, 1.0], "seed": seed + 1, "verbose": -9,
                                             "maxfevals": budget, "popsize": 16})
    best = (math.inf, None)
    while not es.stop():
        X = np.array(es.ask())
        V = to_values(X)
        s = score_arrays(obj, ev.metrics(V), ev.baseline)
        ev.count += len(V)
        es.tell(list(X), s["total"].tolist())
        k = int(np.argmin(s["total"]))
        if s["total"][k] < best[0]:
            best = (float(s["total"][k]), V[k])
    v = best[1][None, :]
    m = {k: float(x[0]) for k, x in ev.metrics(v).items()}
    s = score_arrays(obj, {k: np.array([x]) for k, x in m.items()}, ev.baseline)
    design = dict(zip(SYMBOLS, map(float, v[0])))
    return {"design": design, "total": best[0], "objective": float(s["objective"][0]),
            "penalty": float(s["penalty"][0]), "feasible": bool(s["feasible"][0]),
            "margins": {k: float(x[0]) for k, x in s["margins"].items()},
            "on_bound": on_bound(design, DEFAULT_BOUNDS), "metrics": m}


# --- 4. Den Hartog --------------------------------------------------------------------------
def den_hartog(p: Parameters) -> dict:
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
        out[mode] = {"frame_hz": w_p / (2 * math.pi), "frame_damping_ratio": zeta_p, "mass_ratio": mu,
                     "absorber_hz": w_a / (2 * math.pi), "absorber_damping_ratio": zeta,
                     "design": design, "static_sag_mm": 1e3 * p.Mm * GRAVITY / k_tot,
                     "on_bound_or_outside": {s: ("below" if v < DEFAULT_BOUNDS[s][0] else
                                                 "above" if v > DEFAULT_BOUNDS[s][1] else "inside")
                                             for s, v in design.items()}}
    return out


# --- 5. one-at-a-time sensitivity ------------------------------------------------------------
def sensitivity(ev: Evaluator, n: int) -> dict:
    out = {}
    lo, hi = box()
    for i, s in enumerate(SYMBOLS):
        V = np.repeat(TABLE1, n, axis=0)
        V[:, i] = np.logspace(lo[i], hi[i], n)
        F, m = ev.objectives(V)
        out[s] = {"values": V[:, i].tolist(), "motor": F[:, 0].tolist(), "frame": F[:, 1].tolist(),
                  "del": F[:, 2].tolist(), "wheel": F[:, 3].tolist(),
                  "sigmas": [(m[k] / ev.baseline[k]).tolist() for k in SIGMA_METRICS]}
    return out


# --- 6. time domain ---------------------------------------------------------------------------
TD_KEYS = tuple(SIGMA_METRICS) + FRAME_KEYS + DEL_KEYS + (
    "motor1_z_acc_max", "motor1_km1_force_max", "motor1_km2_force_max", "wheel1_force_std",
    "motor1_km1_travel_max", "motor1_km2_travel_max", "motor1_km1_travel_rms")


def td_run(job: dict) -> dict:
    p = Parameters().replace(**job["design"])
    if job["kind"] == "random":
        sc = DesignConditions(engine=job["engine"], speed_kmh=job["speed"], duration=job["duration"],
                              discard=job["discard"]).scenario(job["design"], job["seed"])
        m = simulate(sc, engine=job["engine"], progress=False).metrics()
        return {**job, "metrics": {k: m[k] for k in TD_KEYS}}
    return {**job, "metrics": shock.run(p, job["kind"], job["speed"], engine=job["engine"])}


def time_domain(designs: dict, speeds, engines, seeds, duration, discard, workers) -> list:
    jobs = []
    for v in speeds:
        for label, d in designs[v].items():
            for eng in engines:
                for seed in seeds:
                    jobs.append({"kind": "random", "speed": v, "label": label, "design": d,
                                 "engine": eng, "seed": seed, "duration": duration, "discard": discard})
                for case in shock.CASES:
                    jobs.append({"kind": case, "speed": v, "label": label, "design": d, "engine": eng})
    out = []
    with ProcessPoolExecutor(workers) as pool:
        for r in tqdm(pool.map(td_run, jobs), total=len(jobs), desc="time domain", file=sys.stderr):
            out.append(r)
    return out


# --- plots ------------------------------------------------------------------------------------
def plot_pareto(path, fronts: dict, marks: dict):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(2, len(fronts), figsize=(4.2 * len(fronts), 7.5), constrained_layout=True,
                             squeeze=False)
    for c, (v, fr) in enumerate(fronts.items()):
        F = fr["F"]
        for r, (j, name) in enumerate(((1, "frame"), (2, "hanger DEL"))):
            ax = axes[r, c]
            other = 2 if j == 1 else 1
            sc = ax.scatter(F[:, 0], F[:, j], c=F[:, other], s=10, cmap="viridis", label="Pareto set")
            fig.colorbar(sc, ax=ax, label=("hanger DEL" if other == 2 else "frame") + " / Table 1")
            ax.plot(1, 1, "ks", ms=8, label="Table 1")
            for label, style in (("recommended", "r*"), ("motor_only", "bx"), ("den_hartog", "m^")):
                if label in marks[v]:
                    fm = marks[v][label]
                    ax.plot(fm[0], fm[j], style, ms=12, label=label.replace("_", " "))
            ax.set_xscale("log")
            ax.set_yscale("log")
            ax.set_xlabel("motor (s1+s2+s3)/3")
            ax.set_ylabel(f"{name} / Table 1")
            ax.set_title(f"{v:g} km/h")
            ax.axhline(1.0, color="0.6", lw=0.6)
            ax.axvline(1.0, color="0.6", lw=0.6)
            ax.grid(alpha=0.3, which="both")
            if r == 0 and c == 0:
                ax.legend(fontsize=7)
    fig.suptitle("Motor suspension trade-offs (spectral engine): Pareto set of motor, frame, hanger DEL, wheel force")
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_landscape(path, landscapes: dict):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(1, len(landscapes), figsize=(4.6 * len(landscapes), 4.4),
                             constrained_layout=True, squeeze=False)
    for ax, (v, L) in zip(axes[0], landscapes.items()):
        K1, K2 = np.meshgrid(L["km1"], L["km2"], indexing="ij")
        cs = ax.contourf(K1, K2, np.log10(L["motor"]), levels=20, cmap="viridis")
        fig.colorbar(cs, ax=ax, label="log10 motor objective / Table 1")
        for (name, M), color in zip(L["margins"].items(), ("w", "r", "orange", "c", "m")):
            ax.contour(K1, K2, M, levels=[0.0], colors=color, linewidths=1.2)
            ax.plot([], [], color=color, label=f"{name} limit")
        ax.plot(*L["table1"], "ks", ms=8, label="Table 1")
        ax.plot(*L["recommended"], "r*", ms=14, label="recommended")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("Km1 [N/m]")
        ax.set_ylabel("Km2 [N/m]")
        ax.set_title(f"{v:g} km/h, Cm1 = {L['cm'][0]:.3g}, Cm2 = {L['cm'][1]:.3g} N s/m", fontsize=9)
    axes[0, 0].legend(fontsize=7, loc="lower left")
    fig.suptitle("Motor objective over Km1 x Km2 at the recommended damping; lines: where a constraint "
                 "group's smallest margin is 0 (its boundary)")
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_sensitivity(path, sens: dict):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(1, 4, figsize=(16, 3.8), constrained_layout=True)
    for ax, (s, d) in zip(axes, sens.items()):
        for key, style in (("motor", "k-"), ("frame", "b-"), ("del", "r-"), ("wheel", "g-")):
            ax.plot(d["values"], d[key], style, label=key)
        for k, sig in enumerate(d["sigmas"]):
            ax.plot(d["values"], sig, ":", lw=0.8, label=f"s{k + 1}")
        ax.axvline(getattr(Parameters(), s), color="0.5", lw=0.6)
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel(s)
        ax.grid(alpha=0.3, which="both")
    axes[0].set_ylabel("/ Table 1")
    axes[0].legend(fontsize=7)
    fig.suptitle("One at a time about Table 1 (spectral engine, 250 km/h)")
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _json(o):
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, (np.floating, np.integer)):
        return o.item()
    if isinstance(o, np.bool_):
        return bool(o)
    raise TypeError(type(o))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="docs/tradeoffs")
    ap.add_argument("--quick", action="store_true", help="smoke run (<= 1 min)")
    ap.add_argument("--workers", type=int, default=2, help="processes for the time-domain runs")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    q = args.quick
    cfg = dict(pop=24 if q else 48, gens=8 if q else 30, cma=240 if q else 1200, grid=10 if q else 30,
               sens=12 if q else 40, seeds=(3,) if q else (3, 4, 5), td_duration=3.0 if q else 8.0,
               td_discard=1.0 if q else 3.0, engines=("newmark",) if q else ("newmark", "exudyn"))
    os.makedirs(args.out, exist_ok=True)
    t0 = time.perf_counter()
    p = Parameters()
    results = {"config": {k: v for k, v in cfg.items()}, "constraints": CONSTRAINTS,
               "motor_objective": MOTOR_OBJECTIVE, "penalty": PENALTY, "speeds": {}}
    constrained = Objective.parse(MOTOR_OBJECTIVE, CONSTRAINTS, PENALTY)
    motor_only = Objective.parse(MOTOR_OBJECTIVE, None, PENALTY)
    dh = den_hartog(p)
    results["den_hartog"] = dh
    fronts, marks, landscapes, td_designs = {}, {}, {}, {}
    for v in tqdm(SPEEDS, desc="speeds (spectral)", file=sys.stderr):
        ev = Evaluator(v)
        front = pareto_front(ev, cfg["pop"], cfg["gens"], args.seed)
        rec = cma_optimum(ev, constrained, cfg["cma"], args.seed)
        mot = cma_optimum(ev, motor_only, cfg["cma"], args.seed)
        dh_rows = {}
        for mode, d in dh.items():
            vals = np.array([[d["design"][s] for s in SYMBOLS]])
            F, m = ev.objectives(vals)
            s = score_arrays(constrained, m, ev.baseline)
            dh_rows[mode] = {"F": F[0].tolist(), "feasible": bool(s["feasible"][0]),
                             "metrics": {k: float(x[0]) for k, x in m.items()}}
        F_rec = ev.objectives(np.array([[rec["design"][s] for s in SYMBOLS]]))[0][0]
        F_mot = ev.objectives(np.array([[mot["design"][s] for s in SYMBOLS]]))[0][0]
        fronts[v] = front
        marks[v] = {"recommended": F_rec, "motor_only": F_mot, "den_hartog": np.array(dh_rows["pitch"]["F"])}
        # the landscape over Km1 x Km2 at the recommended damping
        g = cfg["grid"]
        lo, hi = box()
        km1, km2 = np.logspace(lo[0], hi[0], g), np.logspace(lo[1], hi[1], g)
        K1, K2 = np.meshgrid(km1, km2, indexing="ij")
        V = np.column_stack([K1.ravel(), K2.ravel(), np.full(g * g, rec["design"]["Cm1"]),
                             np.full(g * g, rec["design"]["Cm2"])])
        Fg, mg = ev.objectives(V)
        sg = score_arrays(constrained, mg, ev.baseline)
        groups = {"frame (1.1x)": FRAME_KEYS, "hanger DEL (1.0x)": DEL_KEYS,
                  "wheel force std (1.05x)": ("wheel1_force_std",),
                  "static sag (5 mm)": ("motor1_km1_static_sag", "motor1_km2_static_sag"),
                  "travel RMS (1 mm)": tuple(k for k in CONSTRAINTS if "travel" in k)}
        landscapes[v] = {"km1": km1, "km2": km2, "motor": Fg[:, 0].reshape(g, g),
                         "margins": {name: np.min([sg["margins"][k] for k in keys], axis=0).reshape(g, g)
                                     for name, keys in groups.items()},
                         "table1": (p.Km1, p.Km2), "recommended": (rec["design"]["Km1"], rec["design"]["Km2"]),
                         "cm": (rec["design"]["Cm1"], rec["design"]["Cm2"])}
        sens = sensitivity(ev, cfg["sens"]) if v == 250.0 else None
        if sens is not None:
            results["sensitivity_250"] = sens
        results["speeds"][str(int(v))] = {
            "table1": ev.baseline, "recommended": rec, "motor_only": mot, "den_hartog": dh_rows,
            "recommended_objectives": F_rec.tolist(), "motor_only_objectives": F_mot.tolist(),
            "pareto": {"values": front["values"], "F": front["F"]}, "evaluations": ev.count}
        td_designs[v] = {"table1": {}, "recommended": rec["design"]}
    t_spectral = time.perf_counter() - t0
    td = time_domain(td_designs, SPEEDS, cfg["engines"], cfg["seeds"], cfg["td_duration"],
                     cfg["td_discard"], args.workers)
    results["time_domain"] = td
    results["wall_s"] = {"spectral": t_spectral, "total": time.perf_counter() - t0}
    plot_pareto(os.path.join(args.out, "pareto.png"), fronts, marks)
    plot_landscape(os.path.join(args.out, "landscape.png"), landscapes)
    if "sensitivity_250" in results:
        plot_sensitivity(os.path.join(args.out, "sensitivity.png"), results["sensitivity_250"])
    tmp = os.path.join(args.out, "results.json.tmp")
    with open(tmp, "w") as f:
        json.dump(results, f, indent=1, default=_json)
    os.replace(tmp, os.path.join(args.out, "results.json"))
    md = report(results)
    with open(os.path.join(args.out, "recommended.md"), "w") as f:
        f.write(md)
    print(md)
    print(f"wall {results['wall_s']['total']:.0f} s (spectral part {t_spectral:.0f} s)", file=sys.stderr)


def report(res: dict) -> str:
    """recommended.md: the recommended design per speed against Table 1, every output."""
    lines = ["Constraints (ratios to Table 1 at the same speed, or absolute): "
             + ", ".join(f"`{k}` <= {v}" for k, v in res["constraints"].items()) + "\n"]
    for v, r in res["speeds"].items():
        rec, mot = r["recommended"], r["motor_only"]
        lines.append(f"\n### {v} km/h\n")
        lines.append("Recommended (constrained CMA-ES): " + ", ".join(f"{s} = {x:.3g}" for s, x in rec["design"].items())
                     + f"; feasible: {rec['feasible']}; on a bound of the action box: {rec['on_bound'] or 'no'}. "
                     f"Motor-only optimum: " + ", ".join(f"{s} = {x:.3g}" for s, x in mot["design"].items())
                     + f" (on bound: {mot['on_bound'] or 'no'}).\n")
        rows = []
        for k in KEYS:
            t1 = r["table1"][k]
            rows.append({"output": k, "Table 1": t1, "recommended": rec["metrics"][k],
                         "rec / T1": rec["metrics"][k] / t1 if t1 else float("nan"),
                         "motor-only": mot["metrics"][k],
                         "motor-only / T1": mot["metrics"][k] / t1 if t1 else float("nan")})
        lines.append(markdown_table(rows, list(rows[0]), 4))
    # time domain: mean over seeds per speed, design, engine; and the shock cases
    td = res["time_domain"]
    rows = []
    for v in res["speeds"]:
        for label in ("table1", "recommended"):
            for eng in res["config"]["engines"]:
                runs = [x for x in td if x["kind"] == "random" and str(int(x["speed"])) == v
                        and x["label"] == label and x["engine"] == eng]
                if not runs:
                    continue
                mean = {k: float(np.mean([x["metrics"][k] for x in runs])) for k in TD_KEYS}
                spec = res["speeds"][v]["table1" if label == "table1" else "recommended"]
                spec = spec if label == "table1" else spec["metrics"]
                row = {"speed": v, "design": label, "engine": eng, "seeds": len(runs)}
                for k in ("motor1_z_acc_rms", "frame1_motor1_km1_z_acc_rms", "motor1_km1_force_del",
                          "motor1_km2_force_del", "wheel1_force_std"):
                    row[k] = mean[k]
                    row[k + " / spectral"] = mean[k] / spec[k]
                row["motor1_km1_force_max"] = mean["motor1_km1_force_max"]
                row["motor1_km1_travel_max"] = mean["motor1_km1_travel_max"]
                for case in ("flat", "joint"):
                    sh = [x for x in td if x["kind"] == case and str(int(x["speed"])) == v
                          and x["label"] == label and x["engine"] == eng]
                    if sh:
                        row[f"{case} km1 peak N"] = sh[0]["metrics"][f"{case}_km1_force_peak"]
                        row[f"{case} motor acc peak"] = sh[0]["metrics"][f"{case}_motor_z_acc_peak"]
                rows.append(row)
    lines.append("\n### Time domain (mean over seeds) and shock cases\n")
    lines.append(markdown_table(rows, list(rows[0]), 4))
    return "\n".join(lines)


if __name__ == "__main__":
    main()
