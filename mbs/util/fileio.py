"""Files a later run reads: written atomically, read defensively.

Writing: ``atomic_write(path)`` hands out a temporary file next to ``path`` with a name unique to
the process and call (``.<name>.<pid>.<random>.tmp``); when the block ends without an
exception its content is flushed, fsynced and moved over ``path`` with ``os.replace`` (atomic on POSIX and
Windows within one file system), so a reader sees the old file or the new one, never a part;
on an exception (full disk, Ctrl-C, a failed writer) the temporary file is removed and ``path``
is left as it was. A process killed with SIGKILL inside the block can leave only its own
``*.tmp`` file behind, never a torn ``path``.

Targets that are not regular files (``output_kind``): a character device (``/dev/null``,
``/dev/stdout`` on a terminal, ``/dev/tty``) or a FIFO with a reader (``/dev/stdout`` into a
pipe) is written *through*: the content goes to a temporary file elsewhere, then is copied
into the device, which stays a device (``--json /dev/null`` discards). A FIFO without a
reader is refused at once (opened without blocking), never waited on; a block device, a
socket or a folder is refused (OSError naming it). Nothing here ever replaces a device node.

Inputs: ``check_input(path, what)`` refuses, before it is opened, an input that is not a
regular file (a FIFO would block its reader forever, a device would stream without end).

Reading: ``read_or_none(path, load, what)`` runs ``load(path)`` and turns *any* failure to read
(missing file aside) into ``None`` with one message on stderr naming the file, so that the
caller rebuilds or skips it; a bad file never becomes an error that persists from run to run.
"""
from __future__ import annotations

import contextlib
import errno
import os
import secrets
import shutil
import stat
import sys
import tempfile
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


def output_kind(path) -> str:
    """How an output ``path`` is written: "file" (a regular file or a new name: atomically
    replaced), "through" (an existing character device or FIFO: written into, not replaced),
    or "refused" (a block device, a socket, a folder)."""
    try:
        mode = os.stat(path).st_mode
    except OSError:
        return "file"
    if stat.S_ISREG(mode):
        return "file"
    if stat.S_ISCHR(mode) or stat.S_ISFIFO(mode):
        return "through"
    return "refused"


def _kind_name(mode: int) -> str:
    for test, name in ((stat.S_ISDIR, "a folder"), (stat.S_ISFIFO, "a FIFO (named pipe)"),
                       (stat.S_ISCHR, "a character device"), (stat.S_ISBLK, "a block device"),
                       (stat.S_ISSOCK, "a socket")):
        if test(mode):
            return name
    return "not a regular file"


def check_input(path, what: str) -> None:
    """ParameterError, before ``path`` is opened, if it exists and is not a regular file (a FIFO
    would block the reader forever, a device stream without end). A missing file is left to
    the reader's own message."""
    from .errors import ParameterError
    try:
        mode = os.stat(path).st_mode
    except OSError:
        return
    if not stat.S_ISREG(mode):
        raise ParameterError(f"{what}: {str(path)!r} is {_kind_name(mode)}, not a regular file; "
                             "give a file")


def _write_through(src: Path, path: Path) -> None:
    """Copy ``src`` into the existing device or FIFO ``path``, which stays what it is. A FIFO
    nobody reads is refused (ENXIO from the non-blocking open), not waited on."""
    try:
        fd = os.open(path, os.O_WRONLY | os.O_NONBLOCK)
    except OSError as exc:
        if exc.errno == errno.ENXIO:
            raise OSError(exc.errno, f"{path} is a FIFO that nobody reads") from None
        raise
    os.set_blocking(fd, True)
    with os.fdopen(fd, "wb") as out, open(src, "rb") as f:
        shutil.copyfileobj(f, out)


@contextlib.contextmanager
def atomic_path(path, keep_suffix: bool = True, cache: bool = False):
    """``with atomic_path(path) as tmp: writer(tmp)``, for writers that take a file name; ``path``
    appears complete when the block ends (fsynced, then ``os.replace``), or not at all (the
    temporary file is removed on any exception). A character device or a FIFO is written
    through, never replaced; a block device, socket or folder is refused (module docstring).
    ``cache``: the file is the package's own (a cache entry), and whatever stands in its place
    that is not a folder is replaced."""
    path = Path(path)
    kind = "file" if cache and not path.is_dir() else output_kind(path)
    if kind == "refused":
        raise OSError(f"{path} is {_kind_name(os.stat(path).st_mode)}; it is not replaced")
    if kind == "through":
        fd, name = tempfile.mkstemp(suffix=path.suffix if keep_suffix else ".tmp", prefix=".mbs.")
        os.close(fd)
        tmp = Path(name)
        try:
            yield tmp
            _write_through(tmp, path)
        finally:
            with contextlib.suppress(OSError):
                os.unlink(tmp)
        return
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
def atomic_write(path, mode: str = "wb", cache: bool = False):
    """``with atomic_write(path) as f: f.write(...)``: ``path`` appears complete or not at all.
    ``mode`` is "wb" or "w" (text, UTF-8); ``cache`` as in atomic_path."""
    with atomic_path(path, keep_suffix=False, cache=cache) as tmp:
        with open(tmp, mode, **({} if "b" in mode else {"encoding": "utf-8"})) as f:
            yield f


def atomic_save(path, write, cache: bool = False) -> None:
    """``write(file_object)`` into ``path`` atomically (binary): for writers that take a file
    object (np.savez, np.savetxt, json.dump on a text wrapper, matplotlib's savefig)."""
    with atomic_write(path, "wb", cache=cache) as f:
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


def same_file(a, b) -> bool:
    """Whether two names reach one file: by device and inode where both exist (symlinks, hard
    links, sub/../), else by their resolved paths."""
    try:
        return os.path.samefile(a, b)
    except OSError:
        return os.path.realpath(a) == os.path.realpath(b)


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
