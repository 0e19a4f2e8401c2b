"""A measured acceleration (or any) record against a run's signal: band RMS and maxima, octave-band
PSD ratios, an overlay plot. ``python -m mbs compare MEASURED.csv RUN.npz --signal motor1_z_acc``.

Measured record: CSV (comma, semicolon, tab or blank separated, ``#`` comments skipped), an
optional header, columns time (s) and value; a file with more columns (e.g. a run's own CSV
output, header ``t_s,<signal names>``) gives the column named like ``--signal``. Values are in
the signal's SI unit (m/s^2 for accelerations); a header labelling the value column in
another unit of the output catalogue (``acc_g``, ``a [g]`` with g = 9.81 m/s^2, ``acc [mm/s2]``,
``v (mm/s)``, ``F [kN]``) is converted, and a time column in ms or us too; the output says so.
A unit of another quantity (``acc [mm]``) is refused.

Run: the ``--output`` of ``mbs simulate`` (.npz arrays by signal name with ``t``, or .csv with
``t_s``). ``discard`` leading seconds of the run are left out (its start-up transient).

Statistics, both records treated alike:
* per band (Hz; default: the whole common band, and 1-10, 10-100, 100-400 Hz where they fit
  below 0.8 of the lower Nyquist frequency): RMS and max |.| of the record band-pass filtered by
  an ideal zero-phase band-pass (FFT of the record's even extension, so that the same band is
  cut at any sampling rate); the whole band is filtered too;
* octave bands (centres 2^k Hz, edges at centre / sqrt 2 and centre sqrt 2, within the common
  band): the ratio measured / run of the band power from Welch PSDs (Hann window, 2 s segments or
  the shorter record, 50 % overlap), i.e. the PSD ratio averaged over the octave; its square root
  is the band RMS ratio.

Every RMS is stated with its band (``band_hz`` in the JSON, the first column of the table; each
octave's edges as ``band_hz``); a band the user did not ask for (no ``bands``: the common band
and the standard ones) is marked ``asked: false`` and, in the table, with a ``*`` and a line
saying how compare chose it.
"""
from __future__ import annotations

import json
import math
import re
from pathlib import Path

import numpy as np

from ..util.errors import ParameterError
from .results import signal_unit
from .outputs import display
from .runfile import read_run

DEFAULT_BANDS = ((1.0, 10.0), (10.0, 100.0), (100.0, 400.0))
NYQUIST_USE = 0.8
SEGMENT_S = 2.0
MIN_ROWS = 16              # samples a record needs (a PSD segment, a band)


def _read_csv(path: Path, signal: str):
    name = str(path)
    try:
        text = path.read_text(encoding="utf-8-sig")
    except (OSError, UnicodeDecodeError) as exc:
        raise ParameterError(f"compare: cannot read {name!r}: {getattr(exc, 'strerror', None) or exc}") from None
    header, rows = None, []
    for no, line in enumerate(text.splitlines(), 1):
        s = line.strip()
        if not s or s.startswith("#"):
            continue
        toks = [t for t in re.split(r"[,;\t ]+", s) if t] if not re.search(r"[,;\t]", s) else \
            [t.strip() for t in re.split(r"[,;\t]", s)]
        try:
            rows.append([float(t) for t in toks])
        except ValueError:
            if header is None and not rows:
                header = toks
                continue
            raise ParameterError(f"compare: {name}, line {no}: not a number in {s[:60]!r}") from None
    if len(rows) < MIN_ROWS or len({len(r) for r in rows}) != 1 or len(rows[0]) < 2:
        raise ParameterError(f"compare: {name} must hold at least {MIN_ROWS} rows of time (s) and value "
                             "columns, all of the same length")
    data = np.array(rows)
    col, label = 1, None
    time_label = header[0] if header else None
    scale = _time_scale(name, time_label, text)
    data[:, 0] *= scale
    if data.shape[1] > 2:
        if header is None or signal not in header:
            import difflib
            close = difflib.get_close_matches(signal, header or [], n=3)
            if close:
                raise ParameterError(f"compare: no signal {signal!r} in {name}; did you mean "
                                     f"{', '.join(close)}?")
            raise ParameterError(f"compare: {name} has {data.shape[1]} columns; it needs a header "
                                 f"naming a column {signal!r} (or only time and value)")
        col = header.index(signal)
    if header is not None and len(header) == data.shape[1]:
        label = header[col]
    return data[:, 0], data[:, col], label, (time_label, scale)


def _value_unit(label: str, si_unit: str, name: str):
    """(unit, factor to si_unit) a value column's label names (``acc [mm/s2]``, ``a_g``,
    ``v (mm/s)``; the units of the output catalogue, mbs.analysis.outputs.UNITS), or None. A
    label naming a unit of another quantity (``acc [mm]`` for an acceleration) is refused."""
    from . import outputs

    def named(unit):
        return re.search(r"(^|[\s_\[\(])" + re.escape(unit.lower()) + r"([\s_\]\)]|$)", label.lower())
    own = sorted((u for u in outputs.UNITS.get(si_unit, {}) if u), key=len, reverse=True)
    for unit in own:
        if named(unit):
            return unit, outputs.UNITS[si_unit][unit]
    for other, units in outputs.UNITS.items():
        for unit in sorted((u for u in units if u and u != "-"), key=len, reverse=True):
            if other != si_unit and len(unit) > 1 and named(unit):
                raise ParameterError(
                    f"compare: {name}: the column {label!r} is in {unit} ({other}), the signal "
                    f"in {outputs.display(si_unit)}; give the record of that signal, in one of "
                    f"{', '.join(outputs.display(u) for u in own)}")
    return None


# what a time column's label may say, and the factor to seconds
TIME_UNITS = (("ms", 1e-3), ("us", 1e-6), ("µs", 1e-6), ("s", 1.0))


def _time_scale(name: str, label: str | None, text: str) -> float:
    """Seconds per unit of the first column, read from its label (``t``, ``t_s``, ``time [s]``,
    ``t_ms``, ``time (ms)``); a record whose first column is a position (``x``, ``x [m]``, a
    ``track position`` comment: a track profile) is refused, it is no time record."""
    if "track position" in text[:2000].lower():
        raise ParameterError(f"compare: {name} is a track profile (positions in m), not a time "
                             "record; compare takes a time history (time, value)")
    if label is None:
        return 1.0
    low = label.strip().lower()
    words = [w for w in re.split(r"[\s_\[\]\(\)/]+", low) if w]
    if not words or words[0] not in ("t", "time"):
        raise ParameterError(f"compare: {name}: the first column is labelled {label!r}, not a time "
                             "(t, time, t_s, t_ms); compare takes a time history (time, value)")
    for unit, factor in TIME_UNITS:
        if unit in words[1:]:
            return factor
    return 1.0


def read_record(path, signal: str):
    """(t s, y SI, note): a measured record or a run's output file (.npz / .csv)."""
    p = Path(path)
    note = ""
    if p.suffix.lower() == ".npz":
        t, data, _ = read_run(p, "compare", [signal], MIN_ROWS)
        y = data[signal]
    else:
        t, y, label, (time_label, scale) = _read_csv(p, signal)
        notes = []
        if scale != 1.0:
            notes.append(f"times of column {time_label!r} converted to s (x {scale:g})")
        from .outputs import unit_of
        si = unit_of(signal)            # None: an unknown signal, refused by the caller
        found = _value_unit(label, si, str(p)) if label and si else None
        if found and found[1] != 1.0:
            y = y * found[1]
            notes.append(f"column {label!r} converted from {display(found[0])} to "
                         f"{display(si)} (x {found[1]:g})")
        note = "; ".join(notes)
    if not (np.isfinite(t).all() and np.isfinite(y).all()):
        raise ParameterError(f"compare: {p} holds NaN or infinite values")
    dt = np.diff(t)
    if (dt <= 0).any():
        raise ParameterError(f"compare: {p}: times must increase")
    if dt.max() > 1.01 * dt.min():
        raise ParameterError(f"compare: {p}: the sampling is not uniform ({dt.min():g}-{dt.max():g} s)")
    return t, y, note


def _bandpass(y, fs, lo, hi):
    """Ideal zero-phase band-pass by FFT of the even extension (no jump where the record's two
    ends meet, and the same band edges at any sampling rate)."""
    y = y - y.mean()
    ye = np.concatenate([y, y[::-1]])
    Y = np.fft.rfft(ye)
    f = np.fft.rfftfreq(ye.size, 1 / fs)
    Y[(f < lo) | (f > hi)] = 0.0
    return np.fft.irfft(Y, ye.size)[:y.size]


def _welch(y, fs):
    from scipy.signal import welch
    n = min(y.size, int(round(SEGMENT_S * fs)))
    return welch(y, fs=fs, window="hann", nperseg=n, noverlap=n // 2)


def compare(measured, run, signal: str, bands=None, discard: float = 0.0) -> dict:
    """The comparison (module docstring) as a dict; ``bands`` ((lo, hi) Hz, ...)."""
    tm, ym, note = read_record(measured, signal)
    tr, yr, _ = read_record(run, signal)
    if not (math.isfinite(discard) and 0 <= discard < tr[-1] - tr[0]):
        raise ParameterError(f"compare: discard must be in [0, {tr[-1] - tr[0]:g}) s, got {discard}")
    keep = tr >= tr[0] + discard - 1e-12
    tr, yr = tr[keep], yr[keep]
    fs_m, fs_r = 1 / (tm[1] - tm[0]), 1 / (tr[1] - tr[0])
    f_top = NYQUIST_USE * min(fs_m, fs_r) / 2
    f_low = 1.0 / min(SEGMENT_S, tm[-1] - tm[0], tr[-1] - tr[0])
    asked = bands is not None
    if bands is None:
        bands = [(f_low, f_top)] + [(lo, hi) for lo, hi in DEFAULT_BANDS if hi <= f_top * 1.0001]
    rows = []
    for lo, hi in bands:
        lo, hi = float(lo), float(hi)
        if not (0 <= lo < hi <= f_top * 1.0001):
            raise ParameterError(f"compare: band ({lo:g}, {hi:g}) Hz must satisfy 0 <= lo < hi <= "
                                 f"{f_top:.4g} Hz (0.8 of the lower Nyquist frequency)")
        bm, br = _bandpass(ym, fs_m, lo, hi), _bandpass(yr, fs_r, lo, hi)
        rm, rr = float(np.sqrt(np.mean(bm ** 2))), float(np.sqrt(np.mean(br ** 2)))
        xm, xr = float(np.max(np.abs(bm))), float(np.max(np.abs(br)))
        rows.append({"band_hz": [lo, hi], "asked": asked, "measured_rms": rm, "run_rms": rr,
                     "rms_ratio": rm / rr if rr > 0 else math.inf, "measured_max": xm,
                     "run_max": xr, "max_ratio": xm / xr if xr > 0 else math.inf})
    fm, Sm = _welch(ym - ym.mean(), fs_m)
    fr, Sr = _welch(yr - yr.mean(), fs_r)
    from scipy.integrate import trapezoid
    octaves, unresolved = [], []
    k = math.ceil(math.log2(f_low * math.sqrt(2)))
    while 2 ** k * math.sqrt(2) <= f_top * 1.0001:
        c = 2.0 ** k
        lo, hi = c / math.sqrt(2), c * math.sqrt(2)
        # a band needs two Welch bins of each record inside it and power in both
        bins = min(np.count_nonzero((f >= lo) & (f <= hi)) for f in (fm, fr))
        pm = trapezoid(np.interp(np.linspace(lo, hi, 64), fm, Sm), np.linspace(lo, hi, 64))
        pr = trapezoid(np.interp(np.linspace(lo, hi, 64), fr, Sr), np.linspace(lo, hi, 64))
        if bins < 2 or not (pm > 0 and pr > 0):
            unresolved.append(c)
        else:
            octaves.append({"centre_hz": c, "band_hz": [lo, hi], "measured_power": float(pm),
                            "run_power": float(pr),
                            "psd_ratio": float(pm / pr)})
        k += 1
    warnings = []
    dur_m, dur_r = float(tm[-1] - tm[0]), float(tr[-1] - tr[0])
    if not 0.1 <= dur_m / dur_r <= 10.0:
        warnings.append(f"the measured record lasts {dur_m:g} s and the run {dur_r:g} s (ratio "
                        f"{dur_m / dur_r:.3g}): are both in seconds, and of the same event?")
    if not 0.1 <= fs_m / fs_r <= 10.0:
        warnings.append(f"the measured record is sampled at {fs_m:g} Hz and the run at {fs_r:g} Hz: "
                        f"the comparison stops at {f_top:.4g} Hz, 0.8 of the lower Nyquist frequency")
    if unresolved:
        warnings.append("octave bands left out, not resolved by the records (fewer than two PSD "
                        "bins, or no power): " + ", ".join(f"{c:g} Hz" for c in unresolved))
    return {"signal": signal, "unit": signal_unit(signal), "warnings": warnings,
            "measured": str(measured), "run": str(run), "note": note,
            "discard_s": discard, "fs_hz": {"measured": fs_m, "run": fs_r},
            "duration_s": {"measured": float(tm[-1] - tm[0]), "run": float(tr[-1] - tr[0])},
            "common_band_hz": [f_low, f_top], "bands_asked": asked, "bands": rows, "octaves": octaves,
            "psd": {"measured": [fm.tolist(), Sm.tolist()], "run": [fr.tolist(), Sr.tolist()]},
            "_records": (ym, yr)}


def cell(x: float, width: int, digits: int = 4) -> str:
    """``x`` right-aligned in ``width`` characters with at least one blank before it: ``digits``
    significant digits, in scientific notation with fewer digits where that is what fits
    (1e200, a ratio of 26711), so that no two columns ever run together."""
    for d in range(digits, 0, -1):
        for text in (f"{x:.{d}g}", f"{x:.{d - 1}e}"):
            if len(text) < width:
                return text.rjust(width)
    return "#".rjust(width)           # not reached for width >= 8


def summary(c: dict) -> str:
    lines = [f"compare {c['signal']}: measured {Path(c['measured']).name} ({c['duration_s']['measured']:.2f} s "
             f"at {c['fs_hz']['measured']:g} Hz) against run {Path(c['run']).name} "
             f"({c['duration_s']['run']:.2f} s at {c['fs_hz']['run']:g} Hz, first {c['discard_s']:g} s left out)"]
    if c["note"]:
        lines.append(f"  ({c['note']})")
    u = c["unit"]
    lines.append(f"{'band [Hz]':<16}{'RMS meas':>12}{'RMS run':>12}{'ratio':>10}{'max meas':>12}"
                 f"{'max run':>12}{'ratio':>10}   [{display(u)}]")
    for r in c["bands"]:
        lo, hi = r["band_hz"]
        band = f"{lo:.3g}-{hi:.4g}" + ("" if r["asked"] else "*")
        lines.append(f"{band:<16}" + "".join(
            cell(r[k], w) for k, w in (("measured_rms", 12), ("run_rms", 12), ("rms_ratio", 10),
                                       ("measured_max", 12), ("run_max", 12), ("max_ratio", 10))))
    lo, hi = c["common_band_hz"]
    if not c["bands_asked"]:
        lines.append(f"* a band compare chose, none given (--band LO HI): the common band {lo:.3g}-"
                     f"{hi:.4g} Hz (1 / the PSD segment or the shorter record, to {NYQUIST_USE:g} of "
                     f"the lower Nyquist frequency) and the standard bands "
                     f"{', '.join(f'{a:g}-{b:g}' for a, b in DEFAULT_BANDS)} Hz that fit in it")
    lines.append(f"octave band PSD ratio (measured / run; each octave from its centre / √2 to "
                 f"centre × √2, the octaves within the common band {lo:.3g}-{hi:.4g} Hz): "
                 + ", ".join(f"{o['centre_hz']:g} Hz {o['psd_ratio']:.3f}" for o in c["octaves"]))
    lines.append("RMS and max |.| of each row over its band only: ideal zero-phase band-pass (FFT), "
                 "mean removed; PSD: Welch, Hann, 2 s segments, 50 % overlap")
    return "\n".join(lines)


def to_json(c: dict, path) -> None:
    from ..util.fileio import atomic_write
    text = json.dumps({k: v for k, v in c.items() if not k.startswith("_")}, indent=2)
    with atomic_write(path, "w") as f:
        f.write(text)


def plot(c: dict, path) -> None:
    """PSD overlay, octave-band ratios and the histories' amplitude distributions."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, (a1, a2, a3) = plt.subplots(1, 3, figsize=(15, 4.2), constrained_layout=True)
    for key, style in (("measured", "-"), ("run", "--")):
        f, S = (np.asarray(v) for v in c["psd"][key])
        a1.loglog(f[1:], S[1:], style, lw=0.9, label=key)
    a1.set_xlabel("f [Hz]")
    a1.set_ylabel(f"PSD of {c['signal']} [({c['unit']})²/Hz]")
    a1.grid(alpha=0.3, which="both")
    a1.legend()
    oc = c["octaves"]
    a2.loglog([o["centre_hz"] for o in oc], [o["psd_ratio"] for o in oc], "o-")   # ratios: log
    a2.axhline(1.0, color="k", lw=0.6)
    a2.set_xlabel("octave band centre [Hz] (edges centre / √2, centre × √2)")
    a2.set_ylabel("PSD ratio measured / run")
    a2.grid(alpha=0.3, which="both")
    ym, yr = c["_records"]
    lim = max(np.max(np.abs(ym - ym.mean())), np.max(np.abs(yr - yr.mean())))
    bins = np.linspace(-lim, lim, 61)
    a3.hist(ym - ym.mean(), bins=bins, density=True, histtype="step", label="measured")
    a3.hist(yr - yr.mean(), bins=bins, density=True, histtype="step", ls="--", label="run")
    a3.set_xlabel(f"{c['signal']} (mean removed) [{c['unit']}]")
    a3.set_ylabel(f"probability density [1/({c['unit']})]")
    r = c["bands"][0]
    a3.set_title(f"RMS ratio {r['rms_ratio']:.3f}, max ratio {r['max_ratio']:.3f} "
                 f"({r['band_hz'][0]:.3g}-{r['band_hz'][1]:.4g} Hz)", fontsize=9)
    a3.legend()
    fig.suptitle(f"{c['signal']}: {Path(c['measured']).name} against {Path(c['run']).name}")
    from ..util.fileio import atomic_path
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110)
    plt.close(fig)
