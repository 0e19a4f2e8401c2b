"""The track's 4 x 4 moving-load receptance at the wheels: impulse runs of the travelling
window alone, Fourier transformed, cached in memory and on disk (independent of the vehicle design)."""
from __future__ import annotations

import hashlib
import json
import math
import os
from dataclasses import dataclass
from pathlib import Path

import numba
import numpy as np

from ...util.cache import BoundedCache
from ...util.errors import ParameterError
from ...util.kernel_cache import cache_root, kernel_key, package_version
from ...physics.scenario import Scenario, scenario_track, wheel_schedule
from ...physics.slab import SLAB_SYMBOLS
from ...physics.track import TRACK_SYMBOLS, rail_modes
from ...physics.track_basis import apply_inverse, newmark_predict, shift_structured, shift_work
from ..newmark import newmark_constants, newmark_update

RECEPTANCE_VERSION = 3      # 3: the rail's beam theory (Scenario.rail) and RAIL_SYMBOLS in the key; part of the disk-cache key (with the constants, the package version and
                            # a digest of the code, see _receptance_key)
RECEPTANCE_DT = 1e-4        # s, integration step of the track-only impulse runs
RECEPTANCE_LENGTH = 0.5     # s of response recorded after each impulse
RECEPTANCE_POSITIONS = 8    # impulse start positions averaged over a sleeper bay
RECEPTANCE_RESOLUTION = 0.05   # Hz, grid of the stored receptance (zero-padded transform)


@dataclass(frozen=True)
class Receptance:
    """R(w) (m/N) on a uniform grid of the impulse runs' DTFT, with the trapezoidal warping
    undone in ``at``. R[k, i, j]: rail deflection under wheel i per unit force at wheel j."""
    omega: np.ndarray       # (nf,) rad/s, uniform from 0, of the discrete (warped) transform
    R: np.ndarray           # (nf, 4, 4) complex
    dt: float               # s, step of the impulse runs
    tail: float             # largest |h| in the last 10 % of the record over the largest |h|

    @property
    def step(self) -> float:
        """rad/s, spacing of the uniform grid ``omega``."""
        return float(self.omega[1] - self.omega[0])

    def rotated(self, U: np.ndarray) -> np.ndarray:
        """The grid in the wheels' orthonormal basis U (4 x 4): U^T R U, (nf, 4, 4) (the most
        recent basis kept)."""
        cache = self.__dict__.setdefault("_rotated", {})
        key = U.tobytes()
        if key not in cache:
            cache.clear()
            cache[key] = np.ascontiguousarray(np.einsum("ia,kij,jb->kab", U, self.R, U))
        return cache[key]

    def check_range(self, w) -> None:
        """Refuse frequencies w (rad/s) above the grid (the receptance was built for less)."""
        w_max = float(np.max(w, initial=0.0))
        if (2.0 / self.dt) * math.atan(w_max * self.dt / 2.0) > self.omega[-1]:
            raise ParameterError(f"receptance asked at {w_max:.1f} rad/s, above its grid "
                                 f"({self.omega[-1]:.1f} rad/s)")

    def at(self, w) -> np.ndarray:
        """R at angular frequencies w (rad/s), shape w.shape + (4, 4)."""
        w = np.asarray(w, dtype=float)
        self.check_range(w)
        x = np.ascontiguousarray(w.ravel())
        out = np.empty((x.size, 4, 4), dtype=complex)
        _interpolate(self.R, self.step, self.dt, x, out)
        return out.reshape(w.shape + (4, 4))


@numba.njit(cache=True)
def interpolate_at(R, step, dt, w, out):
    """out (4, 4) = the receptance grid R (nf, 4, 4) (uniform, spacing ``step`` rad/s from 0, of
    the impulse runs' discrete transform at step dt) at the continuous frequency w (rad/s): the
    trapezoidal warping undone, w -> (2/dt) atan(w dt/2), then linear interpolation."""
    x = (2.0 / dt) * math.atan(w * dt / 2.0) / step
    k = min(int(x), R.shape[0] - 2)
    frac = x - k
    for i in range(4):
        for j in range(4):
            out[i, j] = (1.0 - frac) * R[k, i, j] + frac * R[k + 1, i, j]


@numba.njit(cache=True)
def _interpolate(R, step, dt, w, out):
    for m in range(w.shape[0]):
        interpolate_at(R, step, dt, w[m], out[m])


@numba.njit(cache=True)
def _impulse_run(c, xi, shifts, k0, j, L, scale, inv, S_rail, S_dst, out):
    """Track window alone, at rest, loaded by a unit impulse (1/dt at step k0) at moving wheel j;
    out[n, i] = rail deflection under moving wheel i at step n (work layout as the Newmark engine)."""
    nt = inv.Ut.shape[1]
    dt = c[6]
    qt = np.zeros(nt)
    vt = np.zeros(nt)
    at = np.zeros(nt)
    xt = np.zeros(nt)
    xc = np.zeros(nt)
    f = np.zeros(nt)
    work = np.zeros((2, nt))
    Z = np.zeros((4, nt))
    p0c = np.array([c[0], c[2], c[3]])
    p1c = np.array([c[1], c[4], c[5]])
    work3 = shift_work(S_rail, S_dst)
    for n in range(out.shape[0] - 1):
        for _ in range(shifts[n + 1] - shifts[n]):
            shift_structured(inv.rail_pos, inv.s_pos, inv.b_pos, S_rail, S_dst, qt, vt, at, work3)
        newmark_predict(inv, p0c, p1c, qt, vt, at, work, xt)
        rail_modes(xi[n + 1], L, scale, Z, inv.rail_pos)
        if n + 1 == k0:
            for i in range(nt):
                f[i] = Z[j, i] / dt
            apply_inverse(inv, f, xc)
            for i in range(nt):
                xt[i] += xc[i]
        newmark_update(xt, qt, vt, at, c)
        for w in range(4):
            acc = 0.0
            for i in range(nt):
                acc += Z[w, i] * qt[i]
            out[n + 1, w] = acc


def _source_digest() -> str:
    """Digest of the code the receptance is computed by (this module, the track windows (ballasted and slab), their
    basis, the rail modes, the Newmark constants and update, the wheel schedule): a change to
    any of it makes new cache entries without anyone bumping a number."""
    import inspect

    from ...physics import scenario as model, rail, slab, track, track_basis
    from .. import newmark
    try:
        parts = [inspect.getsource(m) for m in (track, track_basis, rail, newmark, slab)]
        parts += [inspect.getsource(model.wheel_schedule), inspect.getsource(model.wheel_offsets),
                  inspect.getsource(model.scenario_track),
                  inspect.getsource(_impulse_run), inspect.getsource(_compute_receptance)]
    except (OSError, TypeError):              # installed without sources: the version must do
        return "no-source"
    return hashlib.sha256("\n".join(parts).encode()).hexdigest()[:16]


_DIGEST: list = []


def _receptance_key(sc: Scenario, omega_max: float) -> dict:
    """Everything the receptance depends on: the track's parameters, window and speed, every
    constant of its computation, the package version and a digest of the code."""
    if not _DIGEST:
        _DIGEST.append(_source_digest())
    p = sc.params
    # kernels: the compiled code it runs (mbs.util.kernel_cache, the package version included);
    # code: the Python that sets the runs up
    key = {"version": RECEPTANCE_VERSION, "package": package_version(), "kernels": kernel_key(),
            "code": _DIGEST[0],
            "speed_kmh": float(sc.speed_kmh),
            "track": {s: getattr(p, s) for s in TRACK_SYMBOLS}, "Lc": p.Lc, "Lt": p.Lt,
            "n_sleepers": int(sc.n_sleepers), "n_modes": int(sc.modes), "rail": sc.rail,
            "recycle_track": bool(sc.recycle_track), "dt": RECEPTANCE_DT,
            "length": RECEPTANCE_LENGTH, "positions": RECEPTANCE_POSITIONS,
            "resolution": RECEPTANCE_RESOLUTION, "newmark": [0.25, 0.5],
            "omega_max": float(omega_max)}
    if sc.track == "slab":       # a separate key space; the ballasted keys stay as they were
        key.update(kind="slab", track={s: getattr(p, s) for s in SLAB_SYMBOLS},
                   slab_modes=int(sc.slab_modes_resolved), slab_base=sc.slab_base)
    return key


def cache_dir() -> Path:
    """Where receptances are kept: the project's cache folder (mbs.util.kernel_cache.cache_root)."""
    return cache_root()


def track_receptance(sc: Scenario, omega_max: float) -> Receptance:
    """The moving-load receptance of the scenario's track (ballasted or slab) at its speed (cached)."""
    omega_max = float(2.0 ** math.ceil(math.log2(max(omega_max, 64.0))))  # share between runs
    return _receptance_cached(_key_text(sc, omega_max), sc, omega_max)


def _key_text(sc: Scenario, omega_max: float) -> str:
    """The JSON text of _receptance_key, kept per tuple of the values it reads."""
    p = sc.params
    # the values _receptance_key reads, as a tuple: its JSON text is kept per tuple (a design
    # search asks for the same receptance once per design)
    # every input of _receptance_key: the constants too (a test or a user may change them)
    short = (RECEPTANCE_VERSION, package_version(), kernel_key(), tuple(_DIGEST),
             RECEPTANCE_DT, RECEPTANCE_LENGTH, RECEPTANCE_POSITIONS, RECEPTANCE_RESOLUTION,
             sc.track, float(sc.speed_kmh),
             tuple(getattr(p, s) for s in TRACK_SYMBOLS),
             p.Lc, p.Lt, int(sc.n_sleepers), int(sc.modes), bool(sc.recycle_track), omega_max,
             sc.rail)
    if sc.track == "slab":
        short += (tuple(getattr(p, s) for s in SLAB_SYMBOLS), int(sc.slab_modes_resolved),
                  sc.slab_base)
    return _KEY_TEXT.get(short, lambda: json.dumps(_receptance_key(sc, omega_max), sort_keys=True))


_KEY_TEXT = BoundedCache(256)


MEMORY_ENTRIES = 16          # receptances kept in memory (least recently used go first; ~1 MB each)


def _disk_limit() -> int:
    """$MBS_CACHE_MAX_MB (default 512) in bytes; a value that is not a positive number is
    reported once and the default used."""
    text = os.environ.get("MBS_CACHE_MAX_MB") or "512"
    try:
        mb = float(text)
        if not (mb > 0 and math.isfinite(mb)):
            raise ValueError
    except ValueError:
        from ...util.fileio import warn_once
        warn_once(f"MBS_CACHE_MAX_MB must be a positive number of MB, got {text!r}; using 512")
        mb = 512.0
    return int(mb * 1e6)


DISK_LIMIT_BYTES = _disk_limit()
_MEMORY = BoundedCache(MEMORY_ENTRIES)   # receptances of this process, by key


def _checksum(*arrays) -> str:
    h = hashlib.sha256()
    for a in arrays:
        h.update(np.ascontiguousarray(a).tobytes())
    return h.hexdigest()


def _load(path: Path, key: str) -> Receptance | None:
    """The receptance stored at ``path`` if it is complete and for ``key`` (None if for another
    key: a hash collision of the file name); anything else raises."""
    with np.load(path, allow_pickle=False) as d:
        if str(d["key"]) != key:
            return None
        omega, R = d["omega"], d["R"]
        if str(d["checksum"]) != _checksum(omega, R):
            raise ValueError("checksum mismatch")
        if R.shape != (omega.size, 4, 4) or omega.size < 2:
            raise ValueError(f"inconsistent shapes {omega.shape}, {R.shape}")
        return Receptance(omega, R, float(d["dt"]), float(d["tail"]))


def _save(path: Path, key: str, rec: Receptance) -> None:
    from ...util.fileio import atomic_save
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_save(path, lambda f: np.savez(f, key=key, omega=rec.omega, R=rec.R, dt=rec.dt,
                                          tail=rec.tail, checksum=_checksum(rec.omega, rec.R)),
                cache=True)     # a FIFO or device in its place is replaced, not written into


def _receptance_cached(key: str, sc: Scenario, omega_max: float) -> Receptance:
    """The receptance of ``key``: kept in memory, else read from the cache folder, else
    computed (and stored there)."""
    return _MEMORY.get(key, lambda: _receptance_stored(key, sc, omega_max))


def _receptance_stored(key: str, sc: Scenario, omega_max: float) -> Receptance:
    from ...util.fileio import read_or_none, warn_once
    path = cache_dir() / f"receptance-{hashlib.sha1(key.encode()).hexdigest()[:16]}.npz"
    rec = read_or_none(path, lambda p: _load(p, key), "receptance cache file")
    if rec is not None:
        try:
            os.utime(path)                     # the disk cap evicts the least recently used
        except OSError:
            pass
    else:
        rec = _compute_receptance(sc, omega_max)
        try:
            _save(path, key, rec)
            prune_disk(DISK_LIMIT_BYTES)
        except OSError as exc:
            warn_once(f"the receptance cache {cache_dir()} is not writable ({exc}); receptances "
                      "are kept in memory only and rebuilt by every process", key="cache-readonly")
    return rec


def cache_files() -> list[Path]:
    """The receptance cache files (and temporary files left by killed writers)."""
    d = cache_dir()
    if not d.is_dir():
        return []
    return sorted(list(d.glob("receptance-*.npz")) + list(d.glob(".receptance-*.tmp")))


def cache_info() -> dict:
    files = cache_files()
    sizes = [f.stat().st_size for f in files if f.exists()]
    return {"folder": str(cache_dir()), "files": len(files), "bytes": int(sum(sizes)),
            "limit_bytes": DISK_LIMIT_BYTES, "memory_entries": len(_MEMORY),
            "memory_limit": _MEMORY.maxsize}


def clear_cache() -> int:
    """Delete every receptance cache file (and the memory entries); returns files deleted."""
    import time
    n = 0
    for f in cache_files():
        try:
            if f.suffix == ".tmp" and time.time() - f.stat().st_mtime < 600:
                continue                       # perhaps a writer at work right now
            f.unlink()
            n += 1
        except FileNotFoundError:
            pass
    _MEMORY.clear()
    return n


def prune_disk(limit_bytes: int) -> int:
    """Delete the least recently used cache files until the rest fit in ``limit_bytes``;
    returns files deleted (other processes may delete the same files at the same time)."""
    entries = []
    for f in cache_dir().glob("receptance-*.npz"):
        try:
            st = f.stat()
            entries.append((st.st_mtime, st.st_size, f))
        except FileNotFoundError:
            pass
    total, n = sum(e[1] for e in entries), 0
    for _, size, f in sorted(entries):
        if total <= limit_bytes:
            break
        try:
            f.unlink()
            n += 1
        except FileNotFoundError:
            pass
        total -= size
    return n


def _compute_receptance(sc: Scenario, omega_max: float) -> Receptance:
    dt = RECEPTANCE_DT
    track = scenario_track(sc)
    c = newmark_constants(dt, 0.25, 0.5)
    inv = track.basis.inverse(c[0], c[1])
    n_imp = int(round(RECEPTANCE_LENGTH / dt))
    if sc.speed > 0:
        bay = track.ls / sc.speed
        starts = [1 + int(round(m * bay / (RECEPTANCE_POSITIONS * dt)))
                  for m in range(RECEPTANCE_POSITIONS)]
    else:
        starts = [1]
    n_total = max(starts) + n_imp + 1
    t = np.arange(n_total) * dt
    xi, shifts = wheel_schedule(sc.replace(dt=dt, duration=t[-1], discard=0.0), track, t)
    n_fft = 1 << int(math.ceil(math.log2(max(2 * n_imp, 1.0 / (dt * RECEPTANCE_RESOLUTION)))))
    omega = 2 * np.pi * np.fft.rfftfreq(n_fft, dt)
    keep = omega <= (2.0 / dt) * math.atan(omega_max * dt / 2.0) * 1.02 + omega[1]
    R = np.zeros((int(keep.sum()), 4, 4), dtype=complex)
    h = np.zeros((n_total, 4))
    hmax, tail = 0.0, 0.0
    for k0 in starts:
        for j in range(4):
            h[:] = 0.0
            _impulse_run(c, xi, shifts, k0, j, track.L, track.mode_scale, inv, track.basis.S_rail,
                         track.basis.S_dst, h)
            seg = h[k0:k0 + n_imp]
            hmax = max(hmax, np.abs(seg).max())
            tail = max(tail, np.abs(seg[-n_imp // 10:]).max())
            R[:, :, j] += dt * np.fft.rfft(seg, n_fft, axis=0)[keep]
    R /= len(starts)
    return Receptance(omega[keep], R, dt, tail / hmax if hmax > 0 else 0.0)

