"""recommended.md from the typed results: per design space the recommended designs against both
baselines, the robust optima, the hysteretic check, the time-domain check, every output of each
recommended design."""
from __future__ import annotations

import numpy as np

from envs.motor_suspension import SIGMA_METRICS
from studies.report import markdown_table
from studies.tradeoffs.common import DEL_KEYS, FRAME_KEYS, KEYS, QUICK_NOTE, SPACES, damping_ratios
from studies.tradeoffs.hysteretic import HYST_NAMES
from studies.tradeoffs.schema import DesignResult, Results, TimeDomainRun
from studies.tradeoffs.time_domain import engine_agreement


def _fmt(d: dict) -> str:
    return ", ".join(f"{k} = {x:.3g}" for k, x in d.items())


def _active(r: DesignResult) -> str:
    """The constraints within 1 % of their limit or violated."""
    act = [k for k, m in r.margins.items() if m < 0.01]
    return ", ".join(act) if act else "none"


def space_table(res: Results, m: str) -> str:
    """One table of a design space: per speed its recommended design, gains against both
    baselines, the main outputs."""
    rows = []
    for v, r in res.speeds.items():
        rec, t1, rub = r.recommended[m], r.table1, r.baselines.rubber
        md = rec.metrics
        row = {"speed": f"{v} km/h"}
        row.update(rec.design)
        if m != "viscous":
            row.update({"Cm1": rec.physical["Cm1"], "Cm2": rec.physical["Cm2"],
                        "f_ref Hz": rec.mount.reference_hz})
        zb, zp = damping_ratios(rec.physical)
        row.update({"ζ bounce": zb, "ζ pitch": zp})
        row.update({"motor": rec.objective, "gain vs T1": 1.0 - rec.objective,
                    "gain vs rubber": 1.0 - rec.objective / rub.objective,
                    "σ2 pitch": md["motor1_pitch_acc_rms"] / t1["motor1_pitch_acc_rms"],
                    "frame worst": max(md[k] / t1[k] for k in FRAME_KEYS),
                    "DEL worst": max(md[k] / t1[k] for k in DEL_KEYS),
                    "wheel": md["wheel1_force_std"] / t1["wheel1_force_std"]})
        if m == "hydraulic":
            row["cost"] = rec.cost
        row.update({"feasible": rec.feasible, "on bound": ", ".join(rec.on_bound) or "no",
                    "active limits": _active(rec)})
        rows.append(row)
    return markdown_table(rows, list(rows[0]), 3)


def baseline_table(res: Results) -> str:
    rows = []
    for v, r in res.speeds.items():
        rub, t1 = r.baselines.rubber, r.table1
        zb, zp = damping_ratios(rub.physical)
        rows.append({"speed": f"{v} km/h", "rubber Cm1 = Cm2 [N s/m]": rub.physical["Cm1"],
                     "ζ bounce": zb, "ζ pitch": zp,
                     "rubber motor": rub.objective,
                     "rubber σ2 pitch": rub.metrics["motor1_pitch_acc_rms"] / t1["motor1_pitch_acc_rms"],
                     "rubber feasible": rub.feasible, "rubber active limits": _active(rub)})
    return markdown_table(rows, list(rows[0]), 3)


def robust_table(res: Results) -> str:
    rows = []
    for m, r in res.robust.per_space.items():
        def add(label, d, s, c):
            rows.append({"space": m, "design": label, "variables": _fmt(d) if d else "",
                         "mean": s.mean, "std": s.std, "worst": s.worst,
                         "mean+2std": s.robust, "feasible share": s.feasible_fraction,
                         "check set mean": c.mean, "check set worst": c.worst,
                         "check mean+2std": c.robust})
        add("Table 1", None, r.table1, r.table1_check)
        add("rubber T1", None, r.rubber, r.rubber_check)
        for v, n in r.nominal.items():
            add(f"nominal {v} km/h", n.design, n.all, n.check)
        for lab, st_ in r.start_spreads.items():
            add(f"start: {lab}", st_.design, st_.all, st_.check)
        add("robust", r.robust_design, r.robust_spread, r.robust_check)
        ph = r.robust_physical
        rows[-1]["variables"] += (f" (Cm1 = {ph['Cm1']:.3g}, Cm2 = {ph['Cm2']:.3g}; "
                                  f"ζ pitch {damping_ratios(ph)[1]:.3f})")
    return markdown_table(rows, list(rows[0]), 3)


def robust_search_table(res: Results) -> str:
    """Per space: the multistart search's runs (start, its mean + 2 std, the run's result)."""
    rows = []
    for m, r in res.robust.per_space.items():
        rs = r.robust_search
        for run in rs.runs:
            rows.append({"space": m, "start": run.start, "start mean+2std": run.start_robust,
                         "run's mean+2std": run.robust, "evaluations": rs.budget_per_start,
                         "kept": run.start == rs.from_start})
    return markdown_table(rows, list(rows[0]), 3) if rows else ""


def spectrum_table(res: Results) -> str:
    """Mean / worst of objective + penalty (+ cost) per spectrum of the scenario set."""
    sc = res.robust.scenarios
    rows = []
    for m, r in res.robust.per_space.items():
        entries = [("Table 1", r.table1), ("rubber T1", r.rubber)]
        entries += [(f"nominal {v} km/h", n.all) for v, n in r.nominal.items()]
        entries += [("robust", r.robust_spread)]
        for label, d in entries:
            T = np.array(d.totals)
            row = {"space": m, "design": label}
            for spec in res.robust.spectra:
                sel = np.array([s.spectrum == spec for s in sc])
                row[f"{spec} mean / worst"] = f"{T[sel].mean():.3g} / {T[sel].max():.3g}"
            rows.append(row)
    return markdown_table(rows, list(rows[0]), 3)


def offnominal_table(res: Results) -> str:
    """Each speed's nominal optimum at its own nominal point and over its speed's scenarios
    (4 spectra x the hypercube), against the robust optimum over the same scenarios."""
    rows = []
    for m, r in res.robust.per_space.items():
        for v, n in r.nominal.items():
            nom = res.speeds[v].recommended[m]
            ro, own, rn = r.robust_own_speed[v], n.own_speed, r.robust_nominal[v]
            rows.append({"space": m, "speed": f"{v} km/h", "nominal opt. at nominal": nom.total,
                         "nominal opt. mean off-nominal": own.mean,
                         "nominal opt. worst": own.worst,
                         "loss (mean / nominal - 1)": own.mean / nom.total - 1.0,
                         "robust opt. at nominal": rn.total, "robust opt. mean": ro.mean,
                         "robust opt. worst": ro.worst})
    return markdown_table(rows, list(rows[0]), 3)


def _spectral_of(res: Results, v: float, label: str):
    """The spectral engine's motor objective of a time-domain design label at speed v."""
    r = res.speeds.get(str(int(v)))
    if r is None:
        return None
    if label == "table1":
        return 1.0
    if label == "rubber":
        return r.baselines.rubber.objective
    m, kind = label.split(" ")
    if kind == "recommended":
        return r.recommended[m].objective
    return res.robust.per_space[m].robust_nominal[str(int(v))].objective


def _td_row(res: Results, td: list[TimeDomainRun], v: float, label: str, eng: str,
            runs: list[TimeDomainRun], t1: list[TimeDomainRun]) -> dict:
    """One row of the time-domain table: the mean over seeds of ``runs`` against Table 1's ``t1``."""
    def mean(k, xs=runs):
        return np.mean([x.metrics[k] for x in xs])

    def ratio(k):
        return float(mean(k) / mean(k, t1))
    row = {"speed": f"{v:g}", "design": label, "engine": eng, "seeds": len(runs),
           "pitch acc RMS rad/s2": float(mean("motor1_pitch_acc_rms")),
           "motor": sum(ratio(k) for k in SIGMA_METRICS) / 3.0, "σ2 pitch": ratio("motor1_pitch_acc_rms"),
           "frame centre": ratio("frame1_z_acc_rms"),
           "frame at Km1": ratio("frame1_motor1_km1_z_acc_rms"),
           "Km1 DEL": ratio("motor1_km1_force_del"), "Km2 DEL": ratio("motor1_km2_force_del"),
           "wheel": ratio("wheel1_force_std"),
           "Km1 travel max mm": 1e3 * float(mean("motor1_km1_travel_max"))}
    spec = _spectral_of(res, v, label)
    if spec is not None:
        row["motor (spectral)"] = spec
    for case in ("flat", "joint"):
        sh = [x for x in td if x.kind == case and x.speed == v and x.label == label and x.engine == eng]
        if sh:
            row[f"{case} Km1 peak N"] = sh[0].metrics[f"{case}_km1_force_peak"]
            row[f"{case} motor acc peak m/s2"] = sh[0].metrics[f"{case}_motor_z_acc_peak"]
    return row


def td_table(res: Results) -> str:
    td = res.time_domain
    engines = res.config.engines

    def random_runs(v, label, eng):
        return [x for x in td if x.kind == "random" and x.speed == v and x.label == label and x.engine == eng]
    rows = []
    for v in sorted({x.speed for x in td}):
        labels = list(dict.fromkeys(x.label for x in td if x.speed == v))
        t1 = {eng: random_runs(v, "table1", eng) for eng in engines}
        for label in labels:
            for eng in engines:
                runs = random_runs(v, label, eng)
                if runs and t1[eng]:
                    rows.append(_td_row(res, td, v, label, eng, runs, t1[eng]))
    if not rows:
        return "(no time-domain runs)\n"
    agreement = engine_agreement(td)
    keys = list(dict.fromkeys(k for r in rows for k in r))
    for r in rows:
        for k in keys:
            r.setdefault(k, "")
    note = "" if agreement is None else (
        f"\nExudyn against Newmark, same design, speed and seed: largest relative difference over "
        f"{agreement['pairs']} random runs and every output above {agreement['random']:.2e}; over "
        f"{agreement['shock_pairs']} shock runs {agreement['shock']:.2e}.\n")
    return markdown_table(rows, keys, 4) + note


def outputs_table(res: Results, v: str) -> str:
    """Every output at speed ``v`` of Table 1 and, as ratios to it, of the other designs."""
    r = res.speeds[v]
    rows = []
    for k in KEYS:
        t1 = r.table1[k]
        row = {"output": k, "Table 1": t1, "rubber / T1": r.baselines.rubber.metrics[k] / t1}
        for m in SPACES:
            row[f"{m} / T1"] = r.recommended[m].metrics[k] / t1 if t1 else float("nan")
        row["motor-only / T1"] = r.motor_only.metrics[k] / t1 if t1 else float("nan")
        rows.append(row)
    return markdown_table(rows, list(rows[0]), 4)


def report(res: Results) -> str:
    """recommended.md: per design space the recommended designs against both baselines, the
    robust optima, the time-domain check, every output of each recommended design."""
    lines = []
    if res.quick:
        lines.append(f"> **{QUICK_NOTE}**\n")
    lines.append("Constraints (ratios to Table 1 at the same speed, or absolute): "
                 + ", ".join(f"`{k}` <= {v}" for k, v in res.constraints.items())
                 + f". Hydraulic damper cost: {res.damper_cost_per_kNs_per_m} of the motor objective "
                 f"per kN s/m of Ch1 + Ch2. Elastomer damping mapped at the motor's "
                 f"{res.mount_reference} frequency on its mounts (mbs.physics.mounts).\n")
    lines.append("\n## Baselines: the rubber-damped Table 1 (Table 1's stiffness, eta = 0.1)\n")
    lines.append(baseline_table(res))
    for m in SPACES:
        lines.append(f"\n## Design space `{m}`: the recommended (constrained) design per speed\n")
        lines.append("motor = (s1 + s2 + s3) / 3 / Table 1; gains = 1 - motor / the baseline's motor "
                     "objective (Table 1: 1).\n")
        lines.append(space_table(res, m))
    lines.append("\n## Robust design over the scenario set\n")
    rb = res.robust
    lines.append(f"{len(rb.scenarios)} scenarios (speeds x {', '.join(rb.spectra)} x a Latin "
                 f"hypercube of +-{100 * rb.spread:.0f} % on {', '.join(rb.perturbed)}); check set: "
                 f"{len(rb.check_scenarios)} other scenarios. Values: motor objective + penalty (+ cost), "
                 f"each scenario normalised by Table 1 in it.\n")
    lines.append(robust_table(res))
    search = robust_search_table(res)
    if search:
        lines += ["", "Robust searches (CMA-ES from the best starts of each space, mean + 2 std over the set; "
                  "the best point found is kept):", "", search]
    lines.append("\n### Per spectrum (mean / worst over its scenarios)\n")
    lines.append(spectrum_table(res))
    lines.append("\n### What the nominal optimum loses off-nominal (its own speed's scenarios)\n")
    lines.append(offnominal_table(res))
    lines.append("\n## The elastomer as hysteretic, against its equivalent viscous damping\n")
    lines.append("RMS of the random part, hysteretic / equivalent viscous (spectral engine, exact "
                 "hysteretic response frequency by frequency):\n")
    lines.append(markdown_table([{"design": g.label, "f_ref Hz": g.reference_hz,
                                  **{k: g.rms_ratio[k] for k in HYST_NAMES}} for g in res.hysteretic],
                                ["design", "f_ref Hz", *HYST_NAMES], 4))
    lines.append("\n## Time domain (mean over seeds, ratios to Table 1 on the same engine and seeds) "
                 "and shock cases\n")
    lines.append(td_table(res))
    lines.append("\n## Every output of the recommended designs\n")
    for v in res.speeds:
        lines.append(f"\n### {v} km/h\n")
        lines.append(outputs_table(res, v))
    return "\n".join(lines)
