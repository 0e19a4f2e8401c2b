"""Files a later run reads: written atomically, read defensively.

Writing: ``atomic_write(path)`` hands out a temporary file next to ``path`` with a name unique to
the process and call (``.<name>.<pid>.<random>.tmp``); when the block ends without an
exception its content is flushed, fsynced and moved over ``path`` with ``os.replace`` (atomic on POSIX and
Windows within one file system), so a reader sees the old file or the new one, never a part;
on an exception (full disk, Ctrl-C, a failed writer) the temporary file is removed and ``path``
is left as it was. A process killed with SIGKILL inside the block can leave only its own
``*.tmp`` file behind, never a torn ``path``.

Reading: ``read_or_none(path, load, what)`` runs ``load(path)`` and turns *any* failure to read
(missing file aside) into ``None`` with one message on stderr naming the file, so that the
caller rebuilds or skips it; a bad file never becomes an error that persists from run to run.
"""
from __future__ import annotations

import contextlib
import os
import secrets
import sys
from pathlib import Path

_WARNED: set = set()


def warn_once(message: str, key=None) -> None:
    """Print ``message`` on stderr once per process (per ``key``, default the message)."""
    key = message if key is None else key
    if key not in _WARNED:
        _WARNED.add(key)
        print(f"warning: {message}", file=sys.stderr)


def temp_name(path, keep_suffix: bool = False) -> Path:
    """A temporary name next to ``path``, unique to this process and call: ``.<name>.<pid>.
    <random>.tmp``, or with ``keep_suffix`` ``.<stem>.<pid>.<random>.tmp<suffix>`` (for writers
    that choose the format by the extension)."""
    p = Path(path)
    if keep_suffix:
        return p.with_name(f".{p.stem}.{os.getpid()}.{secrets.token_hex(4)}.tmp{p.suffix}")
    return p.with_name(f".{p.name}.{os.getpid()}.{secrets.token_hex(4)}.tmp")


@contextlib.contextmanager
def atomic_path(path, keep_suffix: bool = True):
    """``with atomic_path(path) as tmp: writer(tmp)``, for writers that take a file name; ``path``
    appears complete when the block ends (fsynced, then ``os.replace``), or not at all (the
    temporary file is removed on any exception)."""
    path = Path(path)
    tmp = temp_name(path, keep_suffix)
    try:
        yield tmp
        fd = os.open(tmp, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise
    _fsync_dir(path.parent)


@contextlib.contextmanager
def atomic_write(path, mode: str = "wb"):
    """``with atomic_write(path) as f: f.write(...)``: ``path`` appears complete or not at all.
    ``mode`` is "wb" or "w" (text, UTF-8)."""
    with atomic_path(path, keep_suffix=False) as tmp:
        with open(tmp, mode, **({} if "b" in mode else {"encoding": "utf-8"})) as f:
            yield f


def atomic_save(path, write) -> None:
    """``write(file_object)`` into ``path`` atomically (binary): for writers that take a file
    object (np.savez, np.savetxt, json.dump on a text wrapper, matplotlib's savefig)."""
    with atomic_write(path, "wb") as f:
        write(f)


def _fsync_dir(folder: Path) -> None:
    """Make the rename itself durable (POSIX; a no-op where folders cannot be opened)."""
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def read_or_none(path, load, what: str = "file"):
    """``load(path)``, or None if the file is missing or cannot be read for any reason (then one
    message on stderr names it: the caller rebuilds or skips it)."""
    path = Path(path)
    if not path.exists():
        return None
    if not path.is_file():              # a FIFO would block the reader forever; a folder, a socket
        warn_once(f"{what} {path} is not a regular file; skipped (rebuilt in its place)",
                  key=("unreadable", str(path)))
        return None
    try:
        return load(path)
    except Exception as exc:            # any form of corruption: EOFError, BadZipFile, ...
        warn_once(f"unreadable {what} {path} ({type(exc).__name__}: {exc}); rebuilding it",
                  key=("unreadable", str(path)))
        return None


def writable_folder(folder) -> str | None:
    """None if files can be created in ``folder`` (made if missing), else the reason."""
    folder = Path(folder)
    try:
        folder.mkdir(parents=True, exist_ok=True)
        probe = temp_name(folder / "probe")
        with open(probe, "wb"):
            pass
        os.unlink(probe)
        return None
    except OSError as exc:
        return f"{type(exc).__name__}: {exc}"
