"""The traction motor's rotor as a body of its own (motor_rotor="separate", docs/motor-rotor.md).

    python -m studies.motor_rotor --out docs/motor_rotor [--quick]

1. What the separate rotor changes against the paper's model (rotor lumped into the wheelset,
   stator on Kmb = 1e4 N/m): motor, frame, wheel and car body responses at 250 km/h (spectral
   engine, expected RMS), and their PSDs.
2. The air-gap margin over speed and track class: the eccentricity at the bearing planes
   (spectral expected RMS, and the Newmark maximum over a short run), as a share of g0.
3. How the magnetic pull (B0) and the bearing stiffness (Kbr) shift the rotor modes (the
   vehicle's eigen analysis, mbs.analysis.modes, beside the closed form with the stator held).
4. The motor suspension design of studies.tradeoffs with the separate rotor at 250 km/h:
   the Table 1 and the trade-off study's recommended designs under both rotor models, and the
   constrained optimum (the study's objective and constraints, CMA-ES) rerun with the rotor.

5. Attribution and sensitivity (``--tables`` alone: a few seconds): the lumped -> separate
   changes one step at a time, and the rotor defaults over their plausible ranges (tables.md).

Writes results.json, tables.md, responses.png, air_gap.png, rotor_modes.png in --out. ``--quick``: fewer
points, a short time-domain run, a small CMA-ES budget.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import time

import numpy as np
from tqdm import tqdm

from mbs import Parameters, Scenario, simulate
from mbs.analysis.modes import modal_table
from mbs.physics.vehicle import SEPARATE_ROTOR_SYMBOLS, ump_stiffness

RESPONSE_KEYS = ("motor1_z_acc_rms", "motor1_pitch_acc_rms", "frame1_z_acc_rms", "frame1_pitch_acc_rms",
                 "frame1_motor1_km1_z_acc_rms", "wheel1_force_std", "carbody_z_acc_rms",
                 "carbody_bogie1_z_acc_rms", "motor1_km1_force_std", "motor1_km2_force_std",
                 "motor1_clearance_rms")
ROTOR_KEYS = ("rotor1_z_acc_rms", "rotor1_pitch_acc_rms", "motor1_eccentricity_outer_rms",
              "motor1_eccentricity_inner_rms", "motor1_bearing_outer_force_std",
              "motor1_coupling_force_std", "motor1_ump_force_std")
CLASSES = ("german-low", "german-high")
# the results attribution and sensitivity report (spectral expected RMS at 250 km/h)
HEADLINE = {"motor1_z_acc_rms": "motor 1 vertical acc [m/s²]",
            "frame1_z_acc_rms": "frame 1 vertical acc [m/s²]",
            "carbody_z_acc_rms": "car body vertical acc [m/s²]",
            "wheel1_force_std": "wheel 1 force std [N]"}
# the separate rotor's defaults before they were sourced (Mr 48 % of the motor, the coupling 1.8 Kpz)
OLD_ROTOR_DEFAULTS = {"Mr": 200.0, "Jr": 4.0, "Cbr": 2.0e3, "Kcp": 5.0e5}
RIGID_BEARING = 1e10        # N/m: the rotor as part of its stator (bearing mode ~1.5 kHz)
# (symbol, low, high): the plausible range of each rotor default the results depend on
SENSITIVITY = (("Mr", 94.0, 147.0), ("Kcp", 1e4, 5e5), ("Kbr", 5e7, 1e9), ("B0", 0.7, 1.0))


def attribution_steps(p: Parameters) -> list:
    """(label, motor_rotor, parameters) from the paper's lumped rotor to the separate rotor, one
    step switched on at a time (cumulative): the rotor's mass leaving the wheelset (the rotor
    rigid in its stator, the stator on the paper's Kmb to the wheelset, the same unbalance force
    Mm e w^2), the coupling Kcp/Ccp instead of Kmb, the unbalance Mr e w^2 on the rotor, the
    bearings Kbr/Cbr and the pull B0."""
    moved = p.replace(Kcp=p.Kmb, Ccp=0.0, Kbr=RIGID_BEARING, Cbr=0.0, B0=0.0, e=p.e * p.Mm / p.Mr)
    coupled = moved.replace(Kcp=p.Kcp, Ccp=p.Ccp)
    unbalanced = coupled.replace(e=p.e)
    return [("lumped rotor (the paper's model)", "lumped", p),
            ("+ the rotor's mass off the wheelset (rigid in its stator, stator on Kmb)", "separate", moved),
            (f"+ the coupling Kcp = {p.Kcp:.3g} N/m instead of Kmb", "separate", coupled),
            ("+ the unbalance on the rotor, Mr e w² (not Mm e w²)", "separate", unbalanced),
            (f"+ the bearings Kbr = {p.Kbr:.3g} N/m and the pull B0 = {p.B0:g} T "
             "(the separate rotor)", "separate", p)]


def frame_pitch_mode(p: Parameters, motor_rotor: str) -> tuple:
    """(frequency Hz, damping ratio) of the lowest frame pitch mode (the vehicle's eigen analysis)."""
    modes = [m for m in modal_table(p, motor_rotor=motor_rotor)["modes"]
             if m["label"].startswith("frames pitch")]
    m = min(modes, key=lambda m: m["frequency_hz"])
    return m["frequency_hz"], m["damping_ratio"]


def for_rotor(p: Parameters, motor_rotor: str) -> Parameters:
    """``p`` as a run with ``motor_rotor`` takes it: the lumped rotor has none of the separate
    rotor's parameters (a Scenario refuses them changed), so they go back to Table 1's there."""
    if motor_rotor == "separate":
        return p
    table1 = Parameters()
    return p.replace(**{k: getattr(table1, k) for k in SEPARATE_ROTOR_SYMBOLS})


def headline(p: Parameters, motor_rotor: str, speed: float = 250.0) -> dict:
    p = for_rotor(p, motor_rotor)
    m = simulate(Scenario(speed_kmh=speed, motor_rotor=motor_rotor, params=p), "spectral").metrics()
    out = {k: m[k] for k in HEADLINE}
    out["frame_pitch_hz"], out["frame_pitch_zeta"] = frame_pitch_mode(p, motor_rotor)
    return out


def attribution(p: Parameters | None = None, speed: float = 250.0) -> list:
    """Each attribution step's headline results (spectral expected RMS, frame pitch mode)."""
    p = p or Parameters()
    return [{"step": label, "motor_rotor": rotor, **headline(q, rotor, speed)}
            for label, rotor, q in attribution_steps(p)]


def sensitivity(p: Parameters | None = None, speed: float = 250.0) -> dict:
    """The separate rotor's headline results at the low and high end of each rotor default's
    plausible range (SENSITIVITY; Jr follows Mr at the same radius of gyration), the others at
    their defaults."""
    p = p or Parameters()
    out = {"default": headline(p, "separate", speed)}
    for sym, lo, hi in SENSITIVITY:
        rows = {}
        for v in (lo, hi):
            q = p.replace(**{sym: v}, **({"Jr": p.Jr * v / p.Mr} if sym == "Mr" else {}))
            rows[f"{v:g}"] = headline(q, "separate", speed)
        out[sym] = rows
    return out


def _pct(a, b) -> str:
    return f"{100 * (a / b - 1):+.0f} %"


def tables_markdown(att: list, sens: dict) -> str:
    """The attribution and sensitivity tables of docs/motor-rotor.md."""
    keys = list(HEADLINE)
    lines = ["| step | " + " | ".join(HEADLINE[k] for k in keys) + " | frame pitch mode |",
             "|---" * (len(keys) + 2) + "|"]
    base = att[0]
    for row in att:
        cells = [f"{row[k]:.4g} ({_pct(row[k], base[k])})" if row is not base else f"{row[k]:.4g}"
                 for k in keys]
        lines.append(f"| {row['step']} | " + " | ".join(cells)
                     + f" | {row['frame_pitch_hz']:.2f} Hz, ζ {row['frame_pitch_zeta']:.2f} |")
    lines += ["", "| symbol = value | " + " | ".join(HEADLINE[k] for k in keys)
              + " | frame pitch mode |", "|---" * (len(keys) + 2) + "|"]
    d = sens["default"]
    lines.append("| defaults | " + " | ".join(f"{d[k]:.4g}" for k in keys)
                 + f" | {d['frame_pitch_hz']:.2f} Hz, ζ {d['frame_pitch_zeta']:.2f} |")
    for sym, _, _ in SENSITIVITY:
        for v, row in sens[sym].items():
            lines.append(f"| {sym} = {v} | " + " | ".join(_pct(row[k], d[k]) for k in keys)
                         + f" | {row['frame_pitch_hz']:.2f} Hz, ζ {row['frame_pitch_zeta']:.2f} |")
    return "\n".join(lines) + "\n"


def responses(speed: float) -> dict:
    out = {}
    for rotor in ("lumped", "separate"):
        res = simulate(Scenario(speed_kmh=speed, motor_rotor=rotor), "spectral")
        m = res.metrics()
        out[rotor] = {k: m.get(k) for k in RESPONSE_KEYS + ROTOR_KEYS}
        out[rotor]["_psd"] = {n: [list(map(float, a)) for a in res.psd(n)]
                              for n in ("motor1_z_acc", "frame1_z_acc", "wheel1_force")}
    return out


def eccentricity_rms(m: dict) -> float:
    """The largest expected eccentricity RMS (m) over the four motors and both bearing planes."""
    return max(m[f"motor{i}_eccentricity_{t}_rms"] for i in range(1, 5) for t in ("outer", "inner"))


def air_gap(speeds, duration: float) -> dict:
    g0 = Parameters().g0
    out = {}
    for cls in CLASSES:
        rows = []
        for v in tqdm(speeds, desc=f"air gap, {cls}", file=os.sys.stderr):
            sc = Scenario(speed_kmh=v, irregularity=cls, motor_rotor="separate", duration=duration,
                          discard=min(1.0, duration / 4))
            spec = simulate(sc, "spectral").metrics()
            td = simulate(sc, "newmark", progress=False).metrics()
            rows.append({"speed_kmh": v, "ecc_rms_m": eccentricity_rms(spec),
                         "ecc_rms_ratio": eccentricity_rms(spec) / g0,
                         "ecc_ratio_max_td": max(td[f"motor{i}_eccentricity_ratio_max"] for i in range(1, 5)),
                         "air_gap_min_mm_td": 1e3 * min(td[f"motor{i}_air_gap_min"] for i in range(1, 5)),
                         "bearing_Peq_N_td": max(td[f"motor{i}_bearing_{t}_equivalent_load"]
                                                 for i in range(1, 5) for t in ("outer", "inner")),
                         "ump_force_max_N_td": max(td[f"motor{i}_ump_force_max"] for i in range(1, 5))})
        out[cls] = rows
    return out


def rotor_frequencies(p: Parameters) -> dict:
    """Mean natural frequency (Hz) of the four rotor bounce and the four rotor pitch modes."""
    modes = modal_table(p, motor_rotor="separate")["modes"]
    f = {}
    for kind in ("bounce", "pitch"):
        sel = [m["frequency_hz"] for m in modes if m["label"].startswith("rotor") and kind in m["label"]]
        f[kind] = float(np.mean(sel)) if sel else None
    return f


def rotor_modes(n: int) -> dict:
    p0 = Parameters()
    out = {"B0": [], "Kbr": []}
    for B0 in np.linspace(0.0, 1.3, n):
        p = p0.replace(B0=float(B0))
        k = ump_stiffness(p)
        out["B0"].append({"B0": float(B0), "k_ump": k, **rotor_frequencies(p),
                          "held_bounce_hz": math.sqrt((2 * p.Kbr - k) / p.Mr) / (2 * math.pi)})
    for Kbr in np.logspace(math.log10(2.5e7), 9.0, n):
        p = p0.replace(Kbr=float(Kbr))
        k = ump_stiffness(p)
        out["Kbr"].append({"Kbr": float(Kbr), "k_ump": k, **rotor_frequencies(p),
                           "held_bounce_hz": math.sqrt((2 * p.Kbr - k) / p.Mr) / (2 * math.pi),
                           "held_bounce_no_ump_hz": math.sqrt(2 * p.Kbr / p.Mr) / (2 * math.pi)})
    return out


def tradeoffs(speed: float, budget: int, seed: int) -> dict:
    """The trade-off study's objective and constraints with the separate rotor (its recommended
    viscous design read from docs/tradeoffs/results.json)."""
    from envs.objective import Objective
    from studies.tradeoffs import common as st
    from studies.tradeoffs.schema import Results
    keys = [k for k in st.KEYS if "bearing_force" not in k]      # the rotor has no Kmb
    rec25 = None
    path = os.path.join(os.path.dirname(__file__), "..", "docs", "tradeoffs", "results.json")
    if os.path.exists(path):
        at_speed = Results.load(path).speeds.get(f"{speed:g}")   # a run without this speed: none
        rec25 = at_speed.recommended["viscous"].design if at_speed else None
    out = {"recommended_issue25": rec25}
    obj = Objective.parse(st.MOTOR_OBJECTIVE, st.CONSTRAINTS, st.PENALTY)
    from mbs.engines import spectral
    for rotor in ("lumped", "separate"):
        ev = st.Evaluator(speed)
        ev.sc = ev.sc.replace(motor_rotor=rotor)
        ev.metrics = (lambda sc: (lambda values: spectral.evaluate_batch(sc, values, st.SYMBOLS,
                                                                         keys=keys)))(ev.sc)
        ev.baseline = {k: float(v[0]) for k, v in ev.metrics(st.TABLE1).items()}
        row = {}
        if rec25:
            v = np.array([[rec25[s] for s in st.SYMBOLS]])
            F, _ = ev.objectives(v)
            row["issue25_design_objectives"] = dict(zip(("motor", "frame", "DEL", "wheel"), map(float, F[0])))
        row["optimum"] = st.cma_optimum(ev, st.Space("viscous"), obj, budget, seed).to_dict()
        row["optimum"].pop("metrics", None)
        out[rotor] = row
    return out


def plot(res: dict, out: str) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(1, 3, figsize=(14, 4))
    units = {"motor1_z_acc": "(m/s²)²/Hz", "frame1_z_acc": "(m/s²)²/Hz", "wheel1_force": "N²/Hz"}
    for ax, name in zip(axes, units):
        for rotor, ls in (("lumped", "-"), ("separate", "--")):
            f, S = (np.array(a) for a in res["responses"][rotor]["_psd"][name])
            keep = (f > 0.5) & (f < 400)
            ax.semilogy(f[keep], S[keep], ls, lw=0.9, label=f"rotor {rotor}")
        ax.set_xlabel("f [Hz]")
        ax.set_ylabel(f"PSD {name} [{units[name]}]")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle("250 km/h, default spectrum: the paper's lumped rotor against the separate rotor")
    fig.tight_layout()
    fig.savefig(os.path.join(out, "responses.png"), dpi=110)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(7, 4))
    for cls, mk in zip(CLASSES, ("o", "s")):
        rows = res["air_gap"][cls]
        v = [r["speed_kmh"] for r in rows]
        ax.plot(v, [100 * r["ecc_rms_ratio"] for r in rows], "-" + mk, label=f"{cls}: RMS (spectral)")
        ax.plot(v, [100 * r["ecc_ratio_max_td"] for r in rows], ":" + mk, label=f"{cls}: max (Newmark)")
    ax.set_xlabel("speed [km/h]")
    ax.set_ylabel("eccentricity / g0 [%]")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(os.path.join(out, "air_gap.png"), dpi=110)
    plt.close(fig)

    fig, axes = plt.subplots(1, 2, figsize=(12, 4))
    b = res["rotor_modes"]["B0"]
    axes[0].plot([r["B0"] for r in b], [r["bounce"] for r in b], "-o", label="rotor bounce (vehicle)")
    axes[0].plot([r["B0"] for r in b], [r["pitch"] for r in b], "-s", label="rotor pitch (vehicle)")
    axes[0].plot([r["B0"] for r in b], [r["held_bounce_hz"] for r in b], "k--",
                 label="bounce, stator held (closed form)")
    axes[0].set_xlabel("B0 [T]")
    axes[0].set_ylabel("natural frequency [Hz]")
    k = res["rotor_modes"]["Kbr"]
    axes[1].semilogx([r["Kbr"] for r in k], [r["bounce"] for r in k], "-o", label="rotor bounce (vehicle)")
    axes[1].semilogx([r["Kbr"] for r in k], [r["pitch"] for r in k], "-s", label="rotor pitch (vehicle)")
    axes[1].semilogx([r["Kbr"] for r in k], [r["held_bounce_hz"] for r in k], "k--",
                     label="bounce, stator held")
    axes[1].semilogx([r["Kbr"] for r in k], [r["held_bounce_no_ump_hz"] for r in k], "k:",
                     label="bounce, stator held, no pull")
    axes[1].set_xlabel("Kbr [N/m]")
    axes[1].set_ylabel("natural frequency [Hz]")
    for ax in axes:
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(os.path.join(out, "rotor_modes.png"), dpi=110)
    plt.close(fig)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="docs/motor_rotor")
    ap.add_argument("--quick", action="store_true", help="smoke run")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--tables", action="store_true",
                    help="only the attribution and sensitivity tables (tables.md, a few seconds)")
    args = ap.parse_args(argv)
    os.makedirs(args.out, exist_ok=True)
    t0 = time.time()
    att, sens = attribution(), sensitivity()
    from mbs.util.fileio import atomic_write
    with atomic_write(os.path.join(args.out, "tables.md"), "w") as f:
        f.write(tables_markdown(att, sens))
    if args.tables:
        print(tables_markdown(att, sens))
        return
    cfg = ({"speeds": (200.0, 300.0), "duration": 1.0, "n": 3, "budget": 32} if args.quick else
           {"speeds": (160.0, 200.0, 250.0, 300.0, 350.0, 400.0), "duration": 4.0, "n": 7,
            "budget": 320})
    res = {"config": cfg, "responses": responses(250.0), "attribution_250": att,
           "sensitivity_250": sens}
    res["air_gap"] = air_gap(cfg["speeds"], cfg["duration"])
    res["rotor_modes"] = rotor_modes(cfg["n"])
    res["tradeoffs_250"] = tradeoffs(250.0, cfg["budget"], args.seed)
    res["wall_s"] = time.time() - t0
    plot(res, args.out)
    with atomic_write(os.path.join(args.out, "results.json"), "w") as f:
        json.dump(res, f, indent=1, default=float)
    print(json.dumps({k: v for k, v in res.items() if k not in ("responses",)}, indent=1,
                     default=float)[:6000])


if __name__ == "__main__":
    main()
