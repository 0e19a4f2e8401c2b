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

numba names a kernel's cache entries after the absolute folder of its source file and stamps
them with the file's modification time, so a second copy of the same sources (the repository
checkout beside the installed package) would compile everything again into its own entries.
The package therefore gives numba a locator for its own files (``PackageLocator``): entries
named by the module's path inside the package, stamped by the file's contents. Within the
folder keyed on the sources and the version, every copy of one version shares one compiled
cache.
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
    # the folder and the locator first: reading an index can import the package's modules it
    # names, whose kernels then take their cache from numba's settings at that moment
    numba.config.CACHE_DIR = str(target)
    _configured = str(target)
    install_locator()
    drop_unreadable_kernels(target)
    return _configured


def install_locator() -> None:
    """Put ``PackageLocator`` first among numba's cache locators (once)."""
    from numba.core import caching
    impl = getattr(caching, "CacheImpl", None) or getattr(caching, "_CacheImpl")
    if not any(getattr(c, "__name__", "") == "PackageLocator" for c in impl._locator_classes):
        impl._locator_classes.insert(0, _package_locator(caching))


def _package_locator(caching):
    base = (getattr(caching, "UserProvidedCacheLocator", None)
            or getattr(caching, "_UserProvidedCacheLocator"))

    class PackageLocator(base):
        """The cache entries of this package's kernels: under numba's CACHE_DIR (the folder
        keyed on the sources), named by the module's folder inside the package, stamped by the
        file's contents, whichever copy of the sources runs."""

        @classmethod
        def from_function(cls, py_func, py_file):
            if _package_relative(py_file) is None:
                return None         # not ours: numba's own locators decide
            return super().from_function(py_func, py_file)

        @classmethod
        def get_suitable_cache_subpath(cls, py_file):
            rel = _package_relative(py_file)
            return "_".join(("mbs",) + rel.parent.parts)

        def get_source_stamp(self):
            data = Path(self._py_file).read_bytes()
            return hashlib.sha256(data).hexdigest(), len(data)

    return PackageLocator


def _package_relative(py_file) -> Path | None:
    """The path of ``py_file`` inside the package that holds it (a folder with this module's
    ``util/kernel_cache.py`` two levels up, i.e. any copy of mbs), or None."""
    try:
        path = Path(py_file).resolve()
    except (OSError, TypeError):
        return None
    for parent in path.parents:
        if parent.name == "mbs" and (parent / "util" / "kernel_cache.py").is_file():
            return path.relative_to(parent)
    return None


VERIFIED = "verified.json"     # {file: [size, mtime_ns]} of the kernel files found readable


def drop_unreadable_kernels(folder: Path) -> int:
    """Delete the cached kernels in ``folder`` that numba could not read; returns how many files.

    numba raises on a kernel index (``*.nbi``) or data file (``*.nbc``) it cannot unpickle
    (truncated, garbled) instead of compiling again, and blocks on one that is a FIFO. An index
    is read as numba reads it (a version, then the pickled (stamp, overloads)); a data file's
    pickle stream is walked without building its objects (``pickletools.genops``, ~0.5 ms per
    file) and must end in its STOP opcode at the file's end. Without the file, numba compiles
    the kernel and writes it again. One line on stderr names each (``read_or_none``).

    A file found readable is recorded with its size and modification time in ``VERIFIED``
    (written atomically, read defensively) and not read again while both are unchanged: a
    start-up then stats the files instead of unpickling them all (numba rewrites a file it
    changes; a truncated or replaced file has another size or time)."""
    import io
    import json
    import pickle

    from .fileio import atomic_write, read_or_none

    def index(path):
        with open(path, "rb") as f:
            pickle.load(f)
            pickle.loads(f.read())
        return True

    def data(path):
        import pickletools
        raw = path.read_bytes()
        end = None
        for op, _, pos in pickletools.genops(io.BytesIO(raw)):
            end = (op.name, pos)
        if end != ("STOP", len(raw) - 1):
            raise ValueError(f"the pickle stream ends at {end}, the file at byte {len(raw)}")
        return True

    def stamps(path):
        got = json.loads(path.read_text())
        return {str(k): list(v) for k, v in got.items()} if isinstance(got, dict) else {}

    folder = Path(folder)
    known = read_or_none(folder / VERIFIED, stamps, "kernel cache record") or {}
    verified = {}

    def readable(path, load, what):
        try:
            st = path.stat()
        except OSError:
            return True                     # gone meanwhile: numba compiles it again
        rel, stamp = str(path.relative_to(folder)), [st.st_size, st.st_mtime_ns]
        if known.get(rel) == stamp and path.is_file():
            verified[rel] = stamp
            return True
        if read_or_none(path, load, what) is None:
            return False
        verified[rel] = stamp
        return True
    n = 0
    for pattern, load, what in (("*.nbi", index, "numba kernel index"), ("*.nbc", data, "numba kernel")):
        for path in folder.rglob(pattern):
            if not readable(path, load, what):
                try:
                    path.unlink()
                    n += 1
                except OSError:
                    pass
    if verified != known:
        try:
            with atomic_write(folder / VERIFIED, "w", cache=True) as f:
                json.dump(verified, f)
        except OSError:
            pass                            # a read-only cache: every start reads the files
    return n
