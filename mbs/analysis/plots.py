"""Plots of a run: time histories and PSDs of a Result, PSDs of a SpectralResult.

The engines give numbers; drawing them is this module's job (``Result.plot`` and
``SpectralResult.plot`` call it). Axis units come from the output catalogue
(mbs.analysis.outputs): each row below names the unit it is shown in, and the factor from the
signal's SI unit follows.
"""
from __future__ import annotations

import math

import numpy as np

from . import outputs
from ..physics.vehicle import CARBODY_POINTS

# (signal patterns, unit shown, PSD band in Hz, when): forces in kN, small displacements in mm,
# each PSD over the band its signal is read in (the car body's ride band 0.5-40 Hz, the motors
# up to 300 Hz, the wheel-rail contact to 400 Hz); "{m}" is the motor plotted
ROWS = (
    (("motor{m}_z_acc",), "m/s2", (0.0, 300.0), "always"),
    (("motor{m}_pitch_acc",), "rad/s2", (0.0, 300.0), "always"),
    (("motor{m}_clearance",), "mm", (0.0, 300.0), "always"),
    (("carbody_z_acc",), "m/s2", (0.5, 40.0), "vehicle"),
    (("carbody_bogie1_z_acc",), "m/s2", (0.5, 40.0), "vehicle"),
    (("carbody_bogie2_z_acc",), "m/s2", (0.5, 40.0), "vehicle"),
    (tuple(f"wheel{i}_force" for i in range(1, 5)), "kN", (0.0, 400.0), "wheels"),
    (tuple(f"rail{i}_deflection" for i in range(1, 5)), "mm", (0.0, 400.0), "wheels"),
)
# the spectral engine's plot: one PSD per row (its outputs have no rail deflection)
SPECTRAL_ROWS = ("motor{m}_z_acc", "motor{m}_pitch_acc", "motor{m}_clearance", "carbody_z_acc",
                 "carbody_bogie1_z_acc", "wheel{m}_force")
_BANDS = {name: (unit, band) for names, unit, band, _ in ROWS for name in names}
_BANDS["wheel{m}_force"] = ("kN", (0.0, 400.0))


def scale(signal: str, unit: str) -> float:
    """Factor from the signal's SI unit (the catalogue's) to ``unit``: 1e3 for m -> mm."""
    return 1.0 / outputs.factor(outputs.unit_of(signal), unit)


def _save(fig, path) -> None:
    import matplotlib.pyplot as plt
    from ..util.fileio import atomic_path
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110)
    plt.close(fig)


def _pyplot():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def plot_result(res, path, motor: int = 1) -> None:
    """Time histories and PSDs of motor ``motor``, the car body and, on wheels, the four
    wheel-rail forces and the rail deflections under the wheels; as a PNG (or PDF, SVG)."""
    plt = _pyplot()
    when = {"always": True, "vehicle": res.inputs["motor"] != "isolated", "wheels": res.P is not None}
    rows = [([n.format(m=motor) for n in names], unit, band)
            for names, unit, band, cond in ROWS if when[cond]]
    fig, axes = plt.subplots(len(rows), 2, figsize=(12, 2.6 * len(rows)), squeeze=False)
    comfort = res.comfort_metrics()
    for (names, unit, band), (ax_t, ax_f) in zip(rows, axes):
        _history_row(res, names, unit, band, ax_t, ax_f, comfort)
    fig.tight_layout(rect=(0, 0, 1, 0.98))
    from .summary import setting
    fig.suptitle(f"{res.engine}: {res.inputs['speed_kmh']} km/h, {setting(res.inputs)}", fontsize=10)
    _save(fig, path)


def _history_row(res, names, unit, band, ax_t, ax_f, comfort) -> None:
    from matplotlib.ticker import LogFormatter, NullFormatter
    w = res.window
    k = scale(names[0], unit)
    shown = outputs.display(unit)
    peak = 0.0
    for name in names:
        label = name.split("_")[0] if len(names) > 1 else None
        ax_t.plot(*_envelope(res.t[w], k * res.signal(name)[w]), lw=0.5, label=label)
        f, S = res.psd(name)
        inside = (f >= band[0]) & (f <= band[1]) & (f > 0)
        ax_f.semilogy(f[inside], k * k * S[inside], lw=0.8, label=label)
        peak = max(peak, float(np.max(k * k * S[inside], initial=0.0)))
    what = names[0] if len(names) == 1 else names[0].replace("1_", "_", 1).replace("_", " ")
    ax_t.set_ylabel(f"{what}\n[{shown}]")
    ax_t.set_xlabel("t [s]")
    ax_t.grid(alpha=0.3)
    ax_f.set_ylabel(f"PSD [({shown})²/Hz]")
    ax_f.set_xlabel("f [Hz]")
    ax_f.set_xlim(band[0], min(f[-1], band[1]))
    if peak > 0:        # eight decades below the peak: the roundoff floor is not of interest
        ax_f.set_ylim(peak * 1e-8, peak * 3)
    # plain-text decade labels: mathtext ones ($10^{-3}$) took most of the drawing time
    ax_f.yaxis.set_major_formatter(LogFormatter(labelOnlyBase=True))
    ax_f.yaxis.set_minor_formatter(NullFormatter())
    ax_f.grid(alpha=0.3, which="major")
    if len(names) > 1:
        ax_t.legend(fontsize=7, ncol=4, loc="upper right")
        ax_t.set_title(", ".join(f"{n.split('_')[0]} {k * res.signal(n)[w].min():.3g} to "
                                 f"{k * res.signal(n)[w].max():.3g}" for n in names)
                       + f" {shown}", fontsize=8)
        return
    name = names[0]
    title = f"RMS {k * res.rms(name):.4g} {shown}, max |·| {k * res.max_abs(name):.4g} {shown}"
    point = name[:-len("_z_acc")]
    if name.endswith("_z_acc") and point in CARBODY_POINTS:
        title += (f", Sperling {comfort[f'{point}_sperling_z']:.3f}, "
                  f"ISO 2631 a_w {comfort[f'{point}_iso2631_z']:.4g} {shown}")
    ax_t.set_title(title, fontsize=9)


def plot_spectral(res, path, motor: int = 1) -> None:
    """PSDs of a SpectralResult (motor ``motor``, the car body, the wheel force) with each
    output's expected RMS and its unbalance line."""
    plt = _pyplot()
    rows = [(pattern, pattern.format(m=motor)) for pattern in SPECTRAL_ROWS]
    rows = [(p, n) for p, n in rows if n in res.spectra]
    fig, axes = plt.subplots(len(rows), 1, figsize=(8, 2.4 * len(rows)), constrained_layout=True)
    for (pattern, name), ax in zip(rows, np.atleast_1d(axes)):
        unit, band = _BANDS[pattern]
        k, shown = scale(name, unit), outputs.display(unit)
        f, S = res.psd(name)
        inside = (f >= band[0]) & (f <= band[1])
        ax.semilogy(f[inside], k * k * S[inside], lw=0.8)
        peak = float(np.max(k * k * S[inside], initial=0.0))
        if peak > 0:     # eight decades below the peak are readable
            ax.set_ylim(peak * 1e-8, peak * 3)
        if inside.any():                # the frequency grid ends with the input's band
            ax.set_xlim(band[0], min(band[1], float(f[inside].max())))
        ax.set_ylabel(f"{name}\nPSD [({shown})²/Hz]")
        ax.grid(alpha=0.3, which="both")
        line = abs(res.lines[name])
        ax.set_title(f"expected RMS {k * math.sqrt(res.variance(name)):.4g} {shown}; unbalance "
                     f"line: amplitude {k * line:.3g} {shown} at "
                     f"{res.inputs['rotor_speed'] / (2 * np.pi):.1f} Hz", fontsize=9)
    np.atleast_1d(axes)[-1].set_xlabel("f [Hz]")
    from .summary import setting
    fig.suptitle(f"spectral: {res.inputs['speed_kmh']} km/h, {setting(res.inputs)}", fontsize=10)
    _save(fig, path)


def _envelope(t: np.ndarray, y: np.ndarray, buckets: int = 2000):
    """(t, y) for drawing: a long record as the min and max of each of ``buckets`` stretches,
    in time order (every peak stays; drawing 20 000 points per line cost seconds)."""
    n = y.size
    if n <= 2 * buckets:
        return t, y
    edges = np.linspace(0, n, buckets + 1).astype(int)
    lo = np.minimum.reduceat(y, edges[:-1])
    hi = np.maximum.reduceat(y, edges[:-1])
    tt = np.repeat(t[edges[:-1]], 2)
    yy = np.column_stack([lo, hi]).ravel()
    return tt, yy
