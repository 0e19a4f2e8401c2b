"""Measured track geometry: a vertical profile read from a file, for every engine.

File: CSV (comma, semicolon, tab or blank separated; ``#`` comment lines skipped), an optional
header line, then a position column and one level column, or two level columns (left and right
rail), which are averaged (the model is one rail's half of a symmetric vehicle; the summary says
so). The file ``mbs irregularity`` writes (header ``x_m,z_m``, or ``#`` comment lines stating the
units, e.g. ``x: track position [m]``, and a header ``x,z``) is such a file; so is an .npz with arrays ``x`` and ``z`` (m, or as a
JSON ``units`` entry says). (Row numbers in messages are sample numbers for an .npz.)

Units and sign: positions in m; levels in m unless the header labels the column in mm
(``z_mm``, ``z [mm]``, ``level (mm)``), then converted. Sign: positive = rail lower (a dip),
the convention of ``mbs irregularity``, of the rail dips of mbs.excitation.defects and of the model's z_v;
a header naming the level column ``..._up`` or ``... (positive up)`` is flipped (and says so).
Levels varying by more than 50 mm (not labelled mm) are refused as "looks like millimetres".

Placement: the file's positions become track positions by a shift; by default its first sample
lies under the last wheelset at t = 0 (track position -2 (Lc + Lt); the leading wheel starts at
0). ``profile_start`` (m) places the first sample elsewhere: a file of ``mbs irregularity``
(whose positions are track positions) is placed as written with ``profile_start`` = its first x.

Sampling: an irregular spacing is resampled to its median spacing (cubic spline); the wheels read
the profile by cubic spline at their positions every time step, each at its own lag. The
spacing must be at most a quarter of the shortest wavelength of the band. With a band given
(``Scenario.wavelengths``) the profile is band-pass filtered to it: an ideal (sharp, zero-phase)
band-pass by FFT of its even extension (the built-in spectra are cut sharply at the band too);
without one it is used as measured. The mean level is always removed (a constant offset only
moves the static state).

Spectral engine: the profile's own one-sided PSD (as measured, the band being the integration
range) by Welch's method (scipy.signal.welch, Hann
window, 50 % overlap, segments of the power of two of samples covering at least 4 times the
band's longest wavelength, or the whole profile if shorter; mean removed per segment), log-log
interpolated at the quadrature nodes over the band.
"""
from __future__ import annotations

import functools
import math
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..util.errors import ParameterError

MM_LOOKING = 0.05          # m: unlabelled levels beyond this look like millimetres
# m: unlabelled positions spaced this far or more look like millimetres (track recording cars
# sample every 0.25-0.5 m, and a 1 m spacing resolves no wavelength under 4 m)
MM_LOOKING_SPACING = 1.0
MAX_GAP = 100              # spacings: a larger gap between two positions is a typo, not a record
MIN_SAMPLES = 16
SAMPLES_PER_WAVELENGTH = 4


@dataclass(frozen=True, eq=False)          # hashed by identity (read() caches it per file)
class MeasuredProfile:
    """A vertical profile on a regular grid: x (m, file positions), z (m, positive = rail lower)."""
    path: str
    x: np.ndarray
    z: np.ndarray
    notes: tuple

    @property
    def dx(self) -> float:
        return float(self.x[1] - self.x[0])

    @property
    def length(self) -> float:
        return float(self.x[-1] - self.x[0])


_SPLIT = re.compile(r"[,;\t ]+")


def _is_number(tok: str) -> bool:
    try:
        float(tok)
        return True
    except ValueError:
        return False


def _column_unit(name: str) -> str | None:
    n = name.lower()
    if re.search(r"(^|[_\[\( ])mm([_\]\) ]|$)", n):
        return "mm"
    if re.search(r"(^|[_\[\( ])m([_\]\) ]|$)", n):
        return "m"
    return None


def _positive_up(name: str) -> bool:
    return bool(re.search(r"(^|[_ (])(positive )?up([_ )]|$)", name.lower()))


def _parse(path: Path):
    name = str(path)
    try:
        text = path.read_text(encoding="utf-8-sig")
    except (OSError, UnicodeDecodeError) as exc:
        raise ParameterError(f"--profile: cannot read {name!r}: {getattr(exc, 'strerror', None) or exc}") from None
    header, rows, lines_no = None, [], []
    for no, line in enumerate(text.splitlines(), 1):
        s = line.strip()
        if not s or s.startswith("#"):
            continue
        toks = [t for t in _SPLIT.split(s) if t]
        if header is None and not rows and not all(_is_number(t) for t in toks):
            header = [t.strip() for t in re.split(r"[,;\t]", s)] if re.search(r"[,;\t]", s) else toks
            continue
        try:
            rows.append([float(t) for t in toks])
        except ValueError:
            bad = next(t for t in toks if not _is_number(t))
            raise ParameterError(f"--profile: {name}, line {no}: {bad!r} is not a number") from None
        lines_no.append(no)
    if len(rows) < MIN_SAMPLES:
        raise ParameterError(f"--profile: {name} has {len(rows)} data rows; at least {MIN_SAMPLES} needed")
    if header and _column_unit(header[0]) is None:
        # a unit stated in a comment line, as `mbs irregularity` writes it: "# ...; x: ... [m], ..."
        comments = "\n".join(l for l in text.splitlines() if l.strip().startswith("#"))
        stated = re.search(rf"\b{re.escape(header[0])}: [^,;\[\]]*\[(mm|m)\]", comments)
        if stated:
            header[0] = f"{header[0]} [{stated.group(1)}]"
    ncol = {len(r) for r in rows}
    if len(ncol) != 1:
        no = lines_no[next(i for i, r in enumerate(rows) if len(r) != len(rows[0]))]
        raise ParameterError(f"--profile: {name}, line {no}: a different number of columns than line "
                             f"{lines_no[0]}")
    ncol = ncol.pop()
    if ncol not in (2, 3):
        raise ParameterError(f"--profile: {name} must have 2 columns (position m, level) or 3 "
                             f"(position, left level, right level), found {ncol}")
    data = np.array(rows)
    if header is not None and len(header) != ncol:
        header = None
    return data, header, np.array(lines_no)


def _parse_npz(path: Path):
    """An .npz with arrays x and z (m; a JSON ``units`` entry may say {"units": {"z": "mm"}})."""
    import json
    try:
        with np.load(path) as d:
            if "x" not in d.files or "z" not in d.files:
                raise ParameterError(f"--profile: {path} must hold arrays x and z, has {d.files}")
            x, z = np.asarray(d["x"], float), np.asarray(d["z"], float)
            meta = str(d["units"]) if "units" in d.files else None
    except ParameterError:
        raise
    except Exception as exc:          # empty, truncated, not a zip, pickled or non-numeric arrays
        raise ParameterError(f"--profile: cannot read {str(path)!r} as an .npz of arrays x and z "
                             f"({type(exc).__name__}: {exc})") from None
    units = {}
    if meta is not None:
        try:
            units = json.loads(meta).get("units", {})
            if not (isinstance(units, dict) and all(units.get(k, "m") in ("m", "mm") for k in "xz")):
                raise ValueError(f"units of x and z must be 'm' or 'mm', got {units!r}")
        except (ValueError, AttributeError) as exc:
            raise ParameterError(f"--profile: {path}: its 'units' entry must be JSON like "
                                 f'{{"units": {{"x": "m", "z": "mm"}}}} ({exc})') from None
    if x.ndim != 1 or z.shape != x.shape or x.size < MIN_SAMPLES:
        raise ParameterError(f"--profile: {path}: x and z must be 1-d of one length >= {MIN_SAMPLES}")
    header = [f"x_{units.get('x', 'm')}", f"z_{units.get('z', 'm')}"]
    return np.column_stack([x, z]), header, np.arange(x.size) + 1


def _read(path: Path) -> MeasuredProfile:
    name = str(path)
    data, header, line_no = _parse_npz(path) if path.suffix.lower() == ".npz" else _parse(path)
    x, levels = data[:, 0], data[:, 1:]
    notes = []
    bad = ~np.isfinite(data).all(axis=1)
    if bad.any():
        raise ParameterError(f"--profile: {name}, line {line_no[bad][0]}: NaN or infinite value "
                             f"({int(bad.sum())} such rows); fill or cut the gaps first")
    d = np.diff(x)
    if (d == 0).any():
        i = int(np.argmax(d == 0)) + 1
        raise ParameterError(f"--profile: {name}, line {line_no[i]}: duplicate position x = {x[i]:g} m")
    if (d < 0).any():
        i = int(np.argmax(d < 0)) + 1
        raise ParameterError(f"--profile: {name}, line {line_no[i]}: positions must increase, x = "
                             f"{x[i]:g} m follows {x[i - 1]:g} m")
    names = header or [None] * data.shape[1]
    x_unit = _column_unit(names[0]) if names[0] is not None else None
    if x_unit == "mm":
        x = x * 1e-3
        notes.append("positions converted from mm")
    spacing = float(np.median(np.diff(x)))
    if x_unit is None and spacing >= MM_LOOKING_SPACING:
        raise ParameterError(
            f"--profile: {name}: positions spaced {spacing:g} apart ({x[-1] - x[0]:g} in all) look "
            f"like millimetres: in metres that is a {(x[-1] - x[0]) / 1e3:g} km track sampled every "
            f"{spacing:g} m; label the position column with its unit (e.g. header x_mm,z_m or x_m,z_m)")
    gap = np.diff(x)
    if gap.max() > MAX_GAP * spacing:
        i = int(np.argmax(gap)) + 1
        raise ParameterError(
            f"--profile: {name}, line {line_no[i]}: x = {x[i] / (1e-3 if x_unit == 'mm' else 1):g} "
            f"follows {x[i - 1] / (1e-3 if x_unit == 'mm' else 1):g}, a gap of {gap.max():g} m, more "
            f"than {MAX_GAP} times the spacing ({spacing:g} m): a mistyped position? Cut the file "
            "at the gap or fill it")
    for k in range(levels.shape[1]):
        col = names[k + 1]
        unit = _column_unit(col) if col else None
        if unit == "mm":
            levels[:, k] *= 1e-3
            notes.append(f"column {col!r} converted from mm")
        elif np.max(np.abs(levels[:, k] - levels[:, k].mean())) > MM_LOOKING:
            big = float(np.max(np.abs(levels[:, k])))
            raise ParameterError(
                f"--profile: {name}: levels up to {big:g} look like millimetres, not metres; give "
                f"them in m or label the column in mm (e.g. header x_m,z_mm)")
        if col and _positive_up(col):
            levels[:, k] *= -1
            notes.append(f"column {col!r} is positive up: flipped to positive = rail lower")
    if levels.shape[1] == 2:
        z = levels.mean(axis=1)
        notes.append("left and right levels averaged (the model is one rail of a symmetric vehicle)")
    else:
        z = levels[:, 0]
    d = np.diff(x)
    dx = float(np.median(d))
    if d.max() > 1.01 * d.min():
        from scipy.interpolate import CubicSpline
        n = int(math.floor((x[-1] - x[0]) / dx + 1e-9)) + 1
        xr = x[0] + dx * np.arange(n)
        z = CubicSpline(x, z)(xr)
        x = xr
        notes.append(f"irregular spacing ({d.min():g}-{d.max():g} m) resampled to {dx:g} m")
    return MeasuredProfile(name, x, z, tuple(notes))


@functools.lru_cache(maxsize=8)
def _read_cached(path: str, mtime_ns: int, size: int) -> MeasuredProfile:
    return _read(Path(path))


def read(path) -> MeasuredProfile:
    """The profile in ``path`` (checked, cached on the file's path, mtime and size)."""
    from ..util.fileio import check_input
    p = Path(path)
    check_input(p, "--profile")        # a FIFO would block the reader forever
    try:
        st = p.stat()
    except OSError as exc:
        raise ParameterError(f"--profile: cannot read {str(path)!r}: {exc.strerror or exc}") from None
    return _read_cached(str(p.resolve()), st.st_mtime_ns, st.st_size)


def resolvable_band(prof: MeasuredProfile) -> tuple:
    """The band (m) a profile used as measured resolves: 4 samples per wavelength up to an
    eighth of its length (at most 200 m, the longest band of the built-in spectra)."""
    lo = max(SAMPLES_PER_WAVELENGTH * prof.dx, 0.1)
    return lo, max(min(200.0, prof.length / 8), 1.01 * lo)


def check_band(prof: MeasuredProfile, band) -> None:
    lo, hi = band
    if prof.dx > lo / SAMPLES_PER_WAVELENGTH * (1 + 1e-9):
        raise ParameterError(
            f"--profile: {prof.path}: spacing {prof.dx:g} m is too coarse for the shortest "
            f"wavelength {lo:g} m (at most {lo / SAMPLES_PER_WAVELENGTH:g} m, "
            f"{SAMPLES_PER_WAVELENGTH} samples per wavelength); raise the band's minimum")


@functools.lru_cache(maxsize=8)
def _filtered(prof: MeasuredProfile, band) -> np.ndarray:
    z = prof.z - prof.z.mean()
    if band is None:
        return z
    # ideal band-pass (the band of the built-in spectra is sharp too) on the even extension, so
    # that the profile's two ends do not meet in a jump that would leak into every wavelength
    lo, hi = band
    ze = np.concatenate([z, z[::-1]])
    Z = np.fft.rfft(ze)
    f = np.fft.rfftfreq(ze.size, prof.dx)
    Z[(f < 1.0 / hi) | (f > 1.0 / lo)] = 0.0
    return np.fft.irfft(Z, ze.size)[:z.size]


@dataclass(frozen=True)
class Placed:
    """A profile placed on the track: z at track positions s (m), and the stretch a run uses."""
    prof: MeasuredProfile
    start: float                 # track position of the file's first sample, m
    band: tuple | None           # filter band (m), None: as measured

    def z(self) -> np.ndarray:
        return _filtered(self.prof, self.band)

    def __call__(self, s) -> np.ndarray:
        from scipy.interpolate import CubicSpline
        s = np.asarray(s, dtype=float)
        xf = s - self.start + self.prof.x[0]
        x, z = self.prof.x, self.z()
        if s.size and (xf.min() < x[0] - 1e-9 or xf.max() > x[-1] + 1e-9):
            raise ParameterError("track position outside the measured profile")
        i0 = max(0, int((xf.min() - x[0]) / self.prof.dx) - 40)
        i1 = min(x.size, int((xf.max() - x[0]) / self.prof.dx) + 42)
        return CubicSpline(x[i0:i1], z[i0:i1])(np.clip(xf, x[0], x[-1]))

    def band_rms(self, band) -> float:
        """RMS (m) of the whole file's profile over the band (its ideal band-pass, Parseval)."""
        return float(np.std(_filtered(self.prof, tuple(float(b) for b in band))))

    def welch(self, band):
        """Welch PSD (module docstring): (f 1/m, S m^2/(1/m), one-sided)."""
        from scipy.signal import welch
        z = self.z()
        need = SAMPLES_PER_WAVELENGTH * band[1] / self.prof.dx
        nper = min(z.size, 2 ** int(math.ceil(math.log2(max(need, 16)))))
        return welch(z, fs=1 / self.prof.dx, window="hann", nperseg=nper, noverlap=nper // 2,
                     detrend="constant")

    def psd(self, omega, band) -> np.ndarray:
        """One-sided S_v (m^2/(rad/m)) at omega (rad/m), log-log interpolated from the Welch PSD
        of the profile as measured (the band is the spectral engine's integration range)."""
        f, S = Placed(self.prof, self.start, None).welch(band)
        keep = (f > 0) & (S > 0)
        f, S = f[keep], S[keep] / (2 * np.pi)
        fq = np.asarray(omega, dtype=float) / (2 * np.pi)
        if f.size == 0:         # a profile without undulation in the band (all zero): a smooth
            return np.zeros_like(fq)   # track, as the time-domain engines run on it
        return np.exp(np.interp(np.log(np.maximum(fq, f[0])), np.log(f), np.log(S)))

    def used(self, s_first: float, s_last: float) -> tuple:
        """File positions (m) of the stretch between track positions s_first and s_last."""
        return (s_first - self.start + self.prof.x[0], s_last - self.start + self.prof.x[0])


def place(path, start: float, band, run_from: float, run_to: float, speed_kmh: float,
          duration: float) -> Placed:
    """Read and place a profile for a run whose wheels cover track positions [run_from, run_to]
    (m); refuses a profile too short for it, naming the length needed."""
    prof = read(path)
    placed = Placed(prof, float(start), None if band is None else tuple(float(b) for b in band))
    a, b = placed.used(run_from, run_to)
    if a < prof.x[0] - 1e-9 or b > prof.x[-1] + 1e-9:
        need = run_to - run_from
        raise ParameterError(
            f"--profile: {prof.path} covers {prof.length:.1f} m (x = {prof.x[0]:g} to "
            f"{prof.x[-1]:g} m); at {speed_kmh:g} km/h for {duration:g} s the wheels need "
            f"{need:.1f} m (vehicle span plus distance run) from x = {a:g} to {b:g} m; "
            "give a longer profile, a shorter --duration or another --profile-start")
    return placed


def describe(placed: Placed, band, run_from: float, run_to: float) -> str:
    """One line for the summary: file, length, sampling, band RMS, part used."""
    p = placed.prof
    a, b = placed.used(run_from, run_to)
    rms = f"{placed.band_rms(band) * 1e3:.3f} mm over {band[0]:g}-{band[1]:g} m"
    if placed.band:
        how = f"band-pass filtered to {placed.band[0]:g}-{placed.band[1]:g} m, RMS {rms}"
    else:       # the band's RMS is of a band no one asked for and the run does not apply
        how = (f"as measured, RMS {np.std(placed.z()) * 1e3:.3f} mm over every wavelength it "
               f"holds ({2 * p.dx:g}-{p.length:g} m) and {rms} (the default band, not asked for "
               f"with --wavelengths and not applied to the profile: what the spectral engine and "
               f"the env's track quality take)")
    notes = "; ".join(p.notes)
    return (f"profile {Path(p.path).name}: {p.length:.1f} m, dx {p.dx:g} m, {how}, used x = "
            f"{a:.1f} to {b:.1f} m (positive = rail lower{'; ' + notes if notes else ''})")
