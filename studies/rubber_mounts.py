"""Rubber motor hangers: the causal rubber of K (1 + i eta), its Maxwell-ladder fit, and what they
do to the responses.

    python -m studies.rubber_mounts --fit --eta 0.3             # print one fit and its errors
    python -m studies.rubber_mounts --out docs/mounts           # the whole study (about a minute)

``--fit`` prints the fitted ladder of each ``--eta`` (mbs.physics.rubber.fit: the elastic
spring a0 and the branches a_j, tau_j, per unit K, anchored at the Table 1 design's pitch
frequency) and its largest errors over 1-500 Hz against the causal constant-loss rubber it
stands for, and how far that rubber's magnitude departs from the constant |K (1 + i eta)|.

``--out`` writes fit.png (storage stiffness and loss factor of the ladders, of the causal rubber
and of K (1 + i eta), eta 0.05, 0.1, 0.2, 0.3), fit.json, and engines.md / engines.json: for the
hysteretic elastomer design (Table 1's stiffness, eta = 0.3, no damper) at 250 km/h on the
rigid and the ballasted track, the RMS of the motor, frame and hanger forces

* on the spectral engine with K (1 + i eta) (``exact``), the causal rubber (``causal``) and its
  fitted ladder (``fitted``, the time-domain model in the frequency domain, exactly);
* the viscous stand-in Cm = eta K / omega_ref (``viscous``, the elastomer mapping);
* on the Newmark engine (the fitted ladder as internal variables), against the spectral
  engine's response to the same realisation with the fitted ladder (paired, warped to the
  time step: the time integration alone) and against the exact K (1 + i eta);
* and the anchor: the causal rubber's responses over K (1 + i eta)'s for storage Km at
  10-40 Hz (the parameter f_Km).
"""
from __future__ import annotations

import argparse
import json
import math
import os

import numpy as np

from mbs import ParameterError, Parameters, Scenario, simulate
from mbs.engines.spectral.api import paired_rms, solve as spectral_solve
from mbs.physics import mounts, rubber
from mbs.util.fileio import writable_folder
from mbs.util.progress import progress_bar
from studies.report import markdown_table

ETAS = (0.05, 0.1, 0.2, 0.3)
SPEED = 250.0
ETA_DESIGN = 0.3
SIGNALS = ("motor1_z_acc", "motor1_pitch_acc", "frame1_z_acc", "motor1_km1_force", "motor1_km2_force")
SPECTRAL_KEYS = {"motor1_km1_force": "motor1_km1_force_std", "motor1_km2_force": "motor1_km2_force_std"}


def _anchor_hz() -> float:
    """The Table 1 design's pitch frequency on its hangers: where the rubber's storage is Km."""
    return float(mounts.rubber_reference_hz(Parameters()))


def fit_table(etas=ETAS) -> list[dict]:
    """One row per eta: the fit's errors over 1-500 Hz against the causal rubber, its static
    stiffness, and the causal rubber's departure from the constant |K (1 + i eta)|."""
    rows = []
    for eta in etas:
        e = rubber.fit_errors(rubber.fit(eta), _anchor_hz())
        e["causal_storage_rise"] = rubber.causal_storage_rise(eta)
        e["magnitude_vs_constant_min"], e["magnitude_vs_constant_max"] = e.pop("magnitude_vs_constant")
        rows.append(e)
    return rows


def print_fit(eta: float) -> None:
    f_ref = _anchor_hz()
    lad = rubber.hanger_ladder(eta, f_ref)
    e = rubber.fit_errors(lad, f_ref)
    print(f"Maxwell ladder for eta = {eta:g} (per unit K, storage K at {f_ref:.4g} Hz), fitted over "
          f"{rubber.FIT_BAND_HZ[0]:g}-{rubber.FIT_BAND_HZ[1]:g} Hz to the causal constant-loss rubber:")
    print(f"  elastic spring a0 = {lad.a0:.4f} (static stiffness / K)")
    for a, tau in zip(lad.a, lad.tau):
        print(f"  branch a = {a:.4f}, tau = {tau:.4e} s (relaxation frequency {1 / (2 * math.pi * tau):.3g} Hz)")
    print(f"  largest errors against the causal rubber: magnitude {100 * e['magnitude_error']:.2g} % "
          f"(at {e['magnitude_error_at_hz']:.3g} Hz), loss factor {100 * e['loss_factor_error']:.2g} % "
          f"(at {e['loss_factor_error_at_hz']:.3g} Hz)")
    lo, hi = e["magnitude_vs_constant"]
    print(f"  its magnitude against the constant |K (1 + i eta)|: {100 * lo:+.1f} % to {100 * hi:+.1f} % "
          f"over the band (Kramers-Kronig: a loss eta K held over the band makes the storage rise by "
          f"about (2 eta / pi) ln(f2/f1) = {rubber.causal_storage_rise(eta):.3f} K across it)")


def plot_fit(path: str, etas=ETAS) -> None:
    from studies.tradeoffs.common import pyplot
    plt = pyplot()
    f_ref = _anchor_hz()
    f = np.logspace(-1, math.log10(2000), 600)
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(11, 4), constrained_layout=True)
    for eta, color in zip(etas, ("C0", "C1", "C2", "C3")):
        k = rubber.hanger_ladder(eta, f_ref).stiffness(f)
        kc = rubber.constant_loss(eta, f, f_ref)
        a1.loglog(f, k.real, color=color, label=f"ladder, eta {eta:g}")
        a1.loglog(f, kc.real, color=color, ls="--", lw=0.8)
        a2.semilogx(f, k.imag / k.real, color=color, label=f"ladder, eta {eta:g}")
        a2.axhline(eta, color=color, ls=":", lw=0.8)
    a1.axhline(1.0, color="k", ls=":", lw=0.8, label="K (1 + i eta): storage K")
    a1.axvline(f_ref, color="k", lw=0.6, ls="-.", label=f"anchor {f_ref:.3g} Hz")
    a1.plot([], [], color="k", ls="--", lw=0.8, label="causal constant-loss rubber")
    for ax in (a1, a2):
        ax.axvspan(*rubber.FIT_BAND_HZ, color="0.9", zorder=0)
        ax.set_xlabel("frequency [Hz]")
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=7)
    a1.set_ylabel("storage stiffness / K")
    a2.set_ylabel("loss factor (dotted: eta)")
    fig.suptitle("Passive Maxwell ladders fitted to the causal constant-loss rubber over 1-500 Hz "
                 "(shaded), storage K at the pitch frequency", fontsize=10)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def design_scenarios(track: str, duration: float = 4.0, discard: float = 0.5):
    """(hysteretic scenario, viscous stand-in scenario) of the eta = ETA_DESIGN elastomer design."""
    base = Parameters()
    design = {"Km1": base.Km1, "Km2": base.Km2, "eta1": ETA_DESIGN, "eta2": ETA_DESIGN}
    hyst = mounts.to_parameters("elastomer", design, base, mount_model="hysteretic")[0]
    visc = mounts.to_parameters("elastomer", design, base)[0]
    kw = dict(speed_kmh=SPEED, track=track, duration=duration, discard=discard)
    return (Scenario(params=base.replace(**hyst), mount_model="hysteretic", **kw),
            Scenario(params=base.replace(**visc), **kw))


def _rms(res, names, discard) -> dict:
    keep = res.t >= discard - 1e-12
    return {k: float(np.sqrt(np.mean(res.signal(k)[keep] ** 2))) for k in names}


def engine_table(tracks=("rigid", "ballasted"), duration: float = 4.0, seed: int = 0) -> list[dict]:
    rows = []
    with progress_bar(len(tracks), "rubber_mounts engines", True) as bar:
        for track in tracks:
            hyst, visc = design_scenarios(track, duration)
            m_exact = spectral_solve(hyst).metrics()
            m_causal = spectral_solve(hyst, "causal").metrics()
            m_fit = spectral_solve(hyst, "fitted").metrics()
            m_visc = spectral_solve(visc).metrics()
            res = simulate(hyst, engine="newmark", progress=False)
            nm = _rms(res, SIGNALS, hyst.discard)
            paired = paired_rms(hyst, seed, SIGNALS, warp=True, hysteretic="fitted")
            for s in SIGNALS:
                key = SPECTRAL_KEYS.get(s, s + "_rms")
                rows.append({"track": track, "signal": s, "exact": m_exact[key],
                             "causal / exact": m_causal[key] / m_exact[key],
                             "fitted / causal": m_fit[key] / m_causal[key],
                             "viscous / exact": m_visc[key] / m_exact[key],
                             "newmark / paired fitted": nm[s] / paired[s],
                             "newmark / exact": nm[s] / m_exact[key]})
            bar.update(1)
    return rows


ANCHORS_HZ = (10.0, 15.0, 20.0, 30.0, 40.0)


def anchor_table(anchors=ANCHORS_HZ, track: str = "rigid") -> list[dict]:
    """The causal rubber's RMS over K (1 + i eta)'s, for storage Km at each anchor (f_Km, Hz)
    and at the pitch frequency (the default)."""
    hyst, _ = design_scenarios(track)
    exact = spectral_solve(hyst).metrics()
    rows = []
    for f in sorted(set(anchors) | {_anchor_hz()}):
        m = spectral_solve(hyst.replace(params=hyst.params.replace(f_Km=f)), "causal").metrics()
        rows.append({"f_Km [Hz]": f, **{s: m[SPECTRAL_KEYS.get(s, s + "_rms")] / exact[SPECTRAL_KEYS.get(s, s + "_rms")]
                                       for s in SIGNALS}})
    return rows


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--fit", action="store_true", help="print the fit of each --eta and its errors")
    ap.add_argument("--eta", type=float, action="append", default=None,
                    help="loss factor(s) to fit (default 0.05 0.1 0.2 0.3)")
    ap.add_argument("--out", default=None, help="folder for fit.png, fit.json, engines.md, engines.json")
    ap.add_argument("--duration", type=float, default=4.0, help="Newmark run length (s)")
    args = ap.parse_args(argv)
    etas = tuple(args.eta or ETAS)
    try:
        mounts.check_loss_factor("--eta", list(etas))
    except ParameterError as exc:
        ap.error(str(exc))
    if not (math.isfinite(args.duration) and args.duration > 0.5):
        ap.error(f"--duration must be a number of seconds above 0.5 (the discarded start), "
                 f"got {args.duration}")
    why = writable_folder(args.out) if args.out else None
    if why:
        ap.error(f"--out {args.out}: cannot write there ({why})")
    if args.fit or not args.out:
        for eta in etas:
            print_fit(eta)
    if args.out:
        os.makedirs(args.out, exist_ok=True)
        rows = fit_table(etas)
        _write(os.path.join(args.out, "fit.json"), json.dumps(rows, indent=1))
        plot_fit(os.path.join(args.out, "fit.png"), etas)
        eng = engine_table(duration=args.duration)
        _write(os.path.join(args.out, "engines.json"), json.dumps(eng, indent=1))
        keys = ["eta", "branches", "magnitude_error", "loss_factor_error", "static_stiffness_ratio",
                "magnitude_vs_constant_min", "magnitude_vs_constant_max", "causal_storage_rise"]
        anchors = anchor_table()
        _write(os.path.join(args.out, "anchors.json"), json.dumps(anchors, indent=1))
        text = (f"## The fit over 1-500 Hz (storage K at {_anchor_hz():.4g} Hz)\n\n"
                + markdown_table(rows, keys, 3)
                + f"\n## The eta = {ETA_DESIGN} elastomer design at {SPEED:g} km/h (RMS; forces: std)\n\n"
                + markdown_table(eng, ["track", "signal", "exact", "causal / exact", "fitted / causal",
                                       "viscous / exact", "newmark / paired fitted", "newmark / exact"], 4)
                + "\n## The anchor: the causal rubber over K (1 + i eta), rigid track\n\n"
                + markdown_table(anchors, ["f_Km [Hz]", *SIGNALS], 4))
        _write(os.path.join(args.out, "engines.md"), text)
        print(text)
    return 0


def _write(path: str, text: str) -> None:
    tmp = path + ".tmp"
    with open(tmp, "w", encoding="utf-8") as fh:
        fh.write(text)
    os.replace(tmp, path)


if __name__ == "__main__":
    raise SystemExit(main())
