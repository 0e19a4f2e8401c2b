"""The track's point receptance at rest (``mbs receptance``): the rail's deflection per unit
harmonic force over a support and at mid-span, with the track's resonances.

The window is the scenario's own (``mbs.physics.scenario.scenario_track``: track, base, rail
theory, window and modes as a run uses them), solved standing still by
``mbs.physics.track_receptance``. The points are a support near the window's middle,
x = (N/2 + 1/2) ls, and the mid-span next to it, x + ls/2.

Resonances (refined by a bounded 1-D search on |H|, to 0.01 Hz):

* ``pinned_pinned``: the largest |H_mid_span| within 0.7-1.3 times the first frequency of one
  simply supported span of the rail (``mbs.physics.rail.rail_modal`` over L = ls), where the
  wavelength is twice the support spacing and the supports sit at the nodes;
* ``full_track``: the largest |H_over_support| below 0.7 times that span frequency (the track
  mass on its foundation); every other maximum of |H_over_support| there is listed in
  ``over_support_maxima``.

At speed (``mbs receptance --speed KMH``; ``with_moving_load``): the moving-load receptance the
spectral engine uses (``mbs.engines.spectral.receptance``: impulse runs of the travelling window,
averaged over RECEPTANCE_POSITIONS impulse positions across a bay), the leading wheel's own entry
R_11, added beside the points at rest as ``moving_load``. As the speed tends to zero it tends to
the at-rest point receptance averaged over those positions (the wheel barely moves while the
track's response dies out); tests/test_rail.py checks that limit.

Validity: the Euler-Bernoulli rail's band is ``mbs.physics.rail.EB_RAIL_BAND_HZ`` (docs/rail.md); a receptance asked
above it with the Euler-Bernoulli rail warns and sets ``outside_validity``.
"""
from __future__ import annotations

import json
from dataclasses import dataclass, field

import numpy as np

from ..physics.rail import EB_RAIL_BAND_HZ, eb_rail_warning, rail_modal  # noqa: F401
from ..physics.scenario import Scenario, scenario_track
from ..util.errors import ParameterError

POINTS = ("over_support", "mid_span")          # JSON keys; the CLI spells them over-support, mid-span
SPAN_SEARCH = (0.7, 1.3)        # pinned-pinned search band, times the span's first frequency


@dataclass
class PointReceptance:
    """Receptances H (m/N, complex) at the points, on the grid f (Hz)."""
    f: np.ndarray
    H: dict                       # point -> (nf,) complex
    x: dict                       # point -> window position (m)
    resonances: dict              # name -> Hz (and the list of over-support maxima)
    setting: dict                 # track, slab_base, rail, spacing, window, modes, eta_r
    warnings: list = field(default_factory=list)

    def to_dict(self) -> dict:
        return {"f": self.f.tolist(), "units": {"f": "Hz", "magnitude": "m/N", "phase": "rad",
                                                "x": "m", "resonances": "Hz"},
                **{p: {"x": self.x[p], "magnitude": np.abs(h).tolist(),
                       "phase": np.angle(h).tolist()} for p, h in self.H.items()},
                "resonances": self.resonances, **self.setting,
                "warnings": list(self.warnings), "outside_validity": bool(self.warnings)}

    def to_json(self, path) -> None:
        from ..util.fileio import atomic_write
        with atomic_write(path, "w") as fh:
            json.dump(self.to_dict(), fh, indent=1)

    def plot(self, path) -> None:
        """Magnitude and phase on log frequency axes, the resonances marked."""
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        from ..util.fileio import atomic_path
        fig, (ax, axp) = plt.subplots(2, 1, sharex=True, figsize=(7.5, 6.5),
                                      gridspec_kw={"height_ratios": (2, 1)})
        for p, h in self.H.items():
            label = p.replace("_", " ")
            if p == "moving_load":
                label += f", {self.setting['speed_kmh']:g} km/h (bay average)"
            ax.loglog(self.f, np.abs(h), label=label)
            axp.semilogx(self.f, np.angle(h), label=label)
        for name, style in (("full_track", "--"), ("pinned_pinned", ":")):
            fr = self.resonances.get(name)
            if fr is not None and self.f[0] <= fr <= self.f[-1]:
                for a in (ax, axp):
                    a.axvline(fr, color="k", ls=style, lw=0.8)
                ax.annotate(f"{name.replace('_', '-')} {fr:.1f} Hz", (fr, ax.get_ylim()[1]),
                            rotation=90, va="top", ha="right", fontsize=8)
        s = self.setting
        ax.set_title(f"{s['track']} track{', ' + s['slab_base'] + ' base' if s['slab_base'] else ''}"
                     f", {s['rail']} rail, eta_r = {s['eta_r']:g}", fontsize=10)
        ax.set_ylabel("|H| (m/N)")
        axp.set_ylabel("phase (rad)")
        axp.set_xlabel("frequency (Hz)")
        axp.set_ylim(-np.pi, 0.2)
        ax.legend()
        for a in (ax, axp):
            a.grid(True, which="both", lw=0.3)
        fig.tight_layout()
        with atomic_path(path) as tmp:
            fig.savefig(tmp, dpi=120, format=str(path).rsplit(".", 1)[-1])
        plt.close(fig)


def with_moving_load(rec: PointReceptance, H, speed_kmh: float, positions: int) -> PointReceptance:
    """``rec`` with the moving-load receptance H (m/N, complex, on rec.f) of the leading wheel at
    speed_kmh added as the point ``moving_load`` (its x: None, the load moves; averaged over
    ``positions`` impulse positions across a bay), and the speed in the setting."""
    H = np.asarray(H, dtype=complex)
    if H.shape != rec.f.shape:
        raise ParameterError(f"moving-load receptance: {H.shape} values for {rec.f.size} frequencies")
    mag = np.abs(H)
    k = int(np.argmax(mag))
    resonances = dict(rec.resonances,
                      moving_load_maximum=None if k in (0, mag.size - 1) else float(rec.f[k]))
    return PointReceptance(f=rec.f, H={**rec.H, "moving_load": H}, x={**rec.x, "moving_load": None},
                           resonances=resonances,
                           setting={**rec.setting, "speed_kmh": float(speed_kmh),
                                    "moving_load_setting": {"wheel": 1, "bay_positions": int(positions),
                                                    "what": "leading wheel's own moving-load "
                                                            "receptance, averaged over a bay"}},
                           warnings=rec.warnings)


def span_frequency(sc: Scenario) -> float:
    """First frequency (Hz) of one simply supported span (the support spacing) of the rail."""
    mass, k, _ = rail_modal(sc.params, sc.rail, 1, sc.spacing)
    return float(np.sqrt(k[0] / mass[0]) / (2 * np.pi))


def _peak(window, x, lo, hi, step=1.0) -> float | None:
    """The frequency (Hz) of the largest |H(x, x)| in [lo, hi]: a grid, then a bounded search;
    None if that largest value is at an end of the band (no resonance there: e.g. a rail on
    pads damped beyond critical on a rigid support)."""
    from scipy.optimize import minimize_scalar
    grid = np.arange(lo, hi + step / 2, step)
    mag = np.abs(window.receptance_at_rest([x], grid)[:, 0, 0])
    k = int(np.argmax(mag))
    if k in (0, grid.size - 1):
        return None
    a, b = grid[max(k - 1, 0)], grid[min(k + 1, grid.size - 1)]
    res = minimize_scalar(lambda fr: -np.abs(window.receptance_at_rest([x], [fr])[0, 0, 0]),
                          bounds=(a, b), method="bounded", options={"xatol": 1e-3})
    return round(float(res.x), 2)


def _maxima(window, x, lo, hi, step=1.0) -> list:
    from scipy.signal import argrelmax
    grid = np.arange(lo, hi + step / 2, step)
    mag = np.abs(window.receptance_at_rest([x], grid)[:, 0, 0])
    return [float(grid[k]) for k in argrelmax(mag)[0]]


def point_receptance(sc: Scenario, f, points=POINTS) -> PointReceptance:
    """The scenario's track standing still: point receptances at ``points`` (of POINTS) on the
    frequencies f (Hz, positive), with the resonances and validity warnings."""
    if sc.track not in ("ballasted", "slab"):
        raise ParameterError(f"track must be 'ballasted' or 'slab' for a receptance (the rigid "
                             f"track has no rail), got {sc.track!r}")
    f = np.asarray(f, dtype=float)
    if f.ndim != 1 or f.size < 2 or not np.all(np.isfinite(f)) or f.min() <= 0:
        raise ParameterError("frequencies must be at least two finite values > 0 Hz")
    unknown = [p for p in points if p not in POINTS]
    if unknown or not points:
        raise ParameterError(f"points must be among {POINTS}, got {list(points)}")
    window = scenario_track(sc)
    i0 = window.N // 2
    where = {"over_support": (i0 + 0.5) * window.ls, "mid_span": (i0 + 1.0) * window.ls}
    xs = [where[p] for p in points]
    H = window.receptance_at_rest(xs, f)
    f_span = span_frequency(sc)
    lo, hi = SPAN_SEARCH[0] * f_span, SPAN_SEARCH[1] * f_span
    resonances = {"pinned_pinned": _peak(window, where["mid_span"], lo, hi),
                  "full_track": _peak(window, where["over_support"], 5.0, lo),
                  "over_support_maxima": _maxima(window, where["over_support"], 5.0, lo),
                  "span_simply_supported": round(f_span, 2)}
    setting = {"track": sc.track, "slab_base": sc.slab_base if sc.track == "slab" else None,
               "rail": sc.rail, "spacing": window.ls, "n_sleepers": int(window.N),
               "n_modes": int(window.NM), "eta_r": sc.params.eta_r}
    return PointReceptance(f=f, H={p: H[:, i, i] for i, p in enumerate(points)},
                           x={p: float(x) for p, x in zip(points, xs)}, resonances=resonances,
                           setting=setting,
                           warnings=eb_rail_warning(sc.rail, float(f.max()), "the receptance"))
