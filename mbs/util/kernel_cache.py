"""Where numba keeps the compiled kernels: a folder keyed on the sources of every kernel.

numba's ``cache=True`` checks only the source file of the function it compiled: a kernel that
inlines or calls a compiled function from another module (``newmark._march`` inlines
``contact.hertz_force`` through ``contact.solve_compressions``, and calls the track-basis and
rail-mode kernels) would be loaded stale from the cache after that other module changed, by an
edit or an upgrade. So the cache directory is named after a hash of the package version and of
the sources of all its modules that use numba (a kernel can only inline or call compiled code
from those), and any change to any of them gives a fresh directory, so every kernel is compiled
again.

The directory is ``$NUMBA_CACHE_DIR/mbs-<hash>`` when the user set NUMBA_CACHE_DIR, else
``$MBS_CACHE/numba-<hash>`` (``~/.cache/mbs`` without MBS_CACHE); if neither can be created, a
folder under the system's temporary directory. Only ``numba.config.CACHE_DIR`` is set, never
the environment, so a child process nests under the user's folder, not under ours.
``configure()`` must run before any ``@njit(cache=True)`` of the package is decorated: the
package's ``__init__`` calls it first.
"""
from __future__ import annotations

import functools
import hashlib
import os
import tempfile
from pathlib import Path

PACKAGE_DIR = Path(__file__).resolve().parent.parent   # mbs/, whose whole tree is hashed
_configured: str | None = None
_key: str | None = None


def kernel_sources(root: Path = PACKAGE_DIR) -> list[Path]:
    """The package's modules that use numba, sorted by path."""
    out = []
    for path in sorted(root.rglob("*.py")):
        try:
            text = path.read_text(encoding="utf-8")
        except OSError:
            continue
        if "numba" in text:
            out.append(path)
    return out


def source_key(root: Path = PACKAGE_DIR, version: str | None = None) -> str:
    """16 hex digits of SHA-256 over the package version and the kernel sources (path and
    contents of each)."""
    if version is None:
        version = package_version()
    h = hashlib.sha256(version.encode())
    for path in kernel_sources(root):
        h.update(str(path.relative_to(root)).encode())
        h.update(b"\0")
        h.update(path.read_bytes())
        h.update(b"\0")
    return h.hexdigest()[:16]


@functools.cache
def package_version() -> str:
    """The installed distribution's version ("unknown" when run from a source tree), read once
    per process: importlib.metadata parses the distribution's METADATA file on every call, which
    cost about a sixth of a spectral evaluation when every receptance look-up asked for it."""
    try:
        from importlib.metadata import version
        return version("mbs-rail-motor")
    except Exception:       # not installed (a source tree on PYTHONPATH)
        return "unknown"


def kernel_key() -> str:
    """The source key of this installed package (computed once per process); other caches of
    results computed by the kernels (the spectral receptance) include it in their keys."""
    global _key
    if _key is None:
        _key = source_key()
    return _key


def cache_root() -> Path:
    """The project's cache folder: $MBS_CACHE if set and not empty, else ~/.cache/mbs."""
    return Path(os.environ.get("MBS_CACHE") or Path.home() / ".cache" / "mbs")


def cache_dir(key: str | None = None) -> Path:
    """The folder this package's kernels are cached in (not created)."""
    key = key or kernel_key()
    user = os.environ.get("NUMBA_CACHE_DIR")
    if user:
        return Path(user) / f"mbs-{key}"
    return cache_root() / f"numba-{key}"


def configure() -> str:
    """Point numba's cache at ``cache_dir()`` (created); returns it. Idempotent."""
    global _configured
    if _configured is not None:
        return _configured
    import numba
    key = kernel_key()
    target = cache_dir(key)
    try:
        target.mkdir(parents=True, exist_ok=True)
        if not os.access(target, os.W_OK):
            raise OSError(f"{target} is not writable")
    except OSError:
        target = Path(tempfile.gettempdir()) / f"mbs-numba-{os.getuid() if hasattr(os, 'getuid') else 0}" / key
        target.mkdir(parents=True, exist_ok=True)
    numba.config.CACHE_DIR = str(target)
    _configured = str(target)
    return _configured
